"""The wtim_gym environments, registered with Gymnasium when ``wtim_gym`` is imported.

========================================  =====================================  ==================
id                                        class                                  max_episode_steps
========================================  =====================================  ==================
``wtim_gym/SinkageEscape-v0``             :class:`.SinkageEscapeEnv`             600
``wtim_gym/SinkageEscape-v1``             :class:`.SinkageEscapeV1Env`           170
``wtim_gym/SlopeTraversal-v0``            :class:`.SlopeTraversalEnv`            600
``wtim_gym/SlopeTraversal-v1``            :class:`.SlopeTraversalV1Env`          600
``wtim_gym/SlopeTraversal-v2``            :class:`.SlopeTraversalV2Env`          75
``wtim_gym/TractionControl-v0``           :class:`.TractionControlEnv`           1000
``wtim_gym/TractionControl-v1``           :class:`.TractionControlV1Env`         1200
``wtim_gym/HillsideTraversal-v0``         :class:`.HillsideTraversalEnv`         1800
``wtim_gym/HillsideTraversal-v1``         :class:`.HillsideTraversalV1Env`       450
``wtim_gym/SinkageEscapeInching-v0``      :class:`.SinkageEscapeInchingEnv`      3600
========================================  =====================================  ==================

The environment modules (and pybullet) are imported only when an environment is made.
"""

from __future__ import annotations

ENVS: dict[str, tuple[str, int]] = {
    "wtim_gym/SinkageEscape-v0": ("wtim_gym.envs.sinkage_escape:SinkageEscapeEnv", 600),
    "wtim_gym/SinkageEscape-v1": ("wtim_gym.envs.sinkage_escape:SinkageEscapeV1Env", 170),
    "wtim_gym/SlopeTraversal-v0": ("wtim_gym.envs.slope_traversal:SlopeTraversalEnv", 600),
    "wtim_gym/SlopeTraversal-v1": ("wtim_gym.envs.slope_traversal:SlopeTraversalV1Env", 600),
    "wtim_gym/SlopeTraversal-v2": ("wtim_gym.envs.slope_traversal:SlopeTraversalV2Env", 75),
    "wtim_gym/TractionControl-v0": ("wtim_gym.envs.traction_control:TractionControlEnv", 1000),
    "wtim_gym/TractionControl-v1": ("wtim_gym.envs.traction_control:TractionControlV1Env",
                                    1200),
    "wtim_gym/HillsideTraversal-v0": (
        "wtim_gym.envs.hillside_traversal:HillsideTraversalEnv", 1800),
    "wtim_gym/HillsideTraversal-v1": (
        "wtim_gym.envs.hillside_traversal:HillsideTraversalV1Env", 450),
    # MER with an actuated wheelbase (mer_inch) in a trap where full throttle digs in
    "wtim_gym/SinkageEscapeInching-v0": (
        "wtim_gym.envs.sinkage_escape_inching:SinkageEscapeInchingEnv", 3600),
}


def register_envs() -> None:
    """Register every environment with Gymnasium; calling it again changes nothing."""
    import gymnasium

    for env_id, (entry_point, steps) in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)

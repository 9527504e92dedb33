"""An RLlib checkpoint as a policy of ``agents.rollout``: ``act(obs, info)`` (needs Ray).

``RLlibPolicy.load(path)`` reads the RL module of an ``Algorithm.save_to_path`` checkpoint
(``<path>/learner_group/learner/rl_module/default_policy``) and acts as RLlib's env runners do
with exploration off: the action distribution's deterministic action (a Gaussian's mean), mapped
from the module's normalised [-1, 1] range to the env's action bounds (RLlib's
``normalize_actions``, its default) and clipped to them. ``agents.evaluate`` takes it as the policy
spec ``rllib:<checkpoint folder>``, so RLlib models land in the same tables as SB3's.

Observations are fed as they come, as RLlib's default ``env_to_module`` connectors feed them
(the configs in ``configs/rllib/`` add none). A checkpoint whose ``env_to_module`` pipeline has
other pieces (an observation filter, frame stacking) is refused with their names: acting
without them would not be the trained policy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DEFAULT_ENV_TO_MODULE", "RLlibPolicy", "extra_connectors", "module_path"]


def module_path(checkpoint: str | Path) -> Path:
    """The default RL module's folder inside an algorithm checkpoint."""
    from ray.rllib.core import (
        COMPONENT_LEARNER,
        COMPONENT_LEARNER_GROUP,
        COMPONENT_RL_MODULE,
        DEFAULT_MODULE_ID,
    )

    return (Path(checkpoint) / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE
            / DEFAULT_MODULE_ID)


#: RLlib's default env-to-module pieces: they batch the raw observation, nothing else.
DEFAULT_ENV_TO_MODULE = frozenset({"AddObservationsFromEpisodesToBatch",
                                   "AddTimeDimToBatchAndZeroPad", "AddStatesFromEpisodesToBatch",
                                   "BatchIndividualItems", "NumpyToTensor"})


def extra_connectors(checkpoint: str | Path) -> list[str]:
    """Class names of the checkpoint's env-to-module connector pieces beyond RLlib's defaults
    (an observation filter, frame stacking); [] when it has none or saved no pipeline."""
    from ray.rllib.connectors.connector_pipeline_v2 import ConnectorPipelineV2
    from ray.rllib.core import COMPONENT_ENV_RUNNER, COMPONENT_ENV_TO_MODULE_CONNECTOR

    path = Path(checkpoint) / COMPONENT_ENV_RUNNER / COMPONENT_ENV_TO_MODULE_CONNECTOR
    if not path.is_dir():
        return []
    pipeline = ConnectorPipelineV2.from_checkpoint(str(path.resolve()))
    return [type(c).__name__ for c in pipeline.connectors
            if type(c).__name__ not in DEFAULT_ENV_TO_MODULE]


class RLlibPolicy:
    """The RL module of an RLlib checkpoint, acting deterministically (exploration off)."""

    def __init__(self, module: Any, action_space: Any) -> None:
        self.module = module
        self.action_space = action_space
        self._dist = module.get_inference_action_dist_cls()

    @classmethod
    def load(cls, checkpoint: str | Path, action_space: Any | None = None) -> RLlibPolicy:
        """``checkpoint``: a folder written by ``Algorithm.save_to_path``."""
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = module_path(checkpoint)
        if not path.is_dir():
            raise FileNotFoundError(f"no RLlib checkpoint at {checkpoint} (expected {path})")
        extra = extra_connectors(checkpoint)
        if extra:
            raise ValueError(f"{checkpoint}: its env_to_module connectors {extra} change the "
                             "observations, and RLlibPolicy feeds them raw; evaluate it with "
                             "RLlib's own env runners")
        module = RLModule.from_checkpoint(str(path.resolve()))
        return cls(module, action_space if action_space is not None else module.action_space)

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs, info=None) -> np.ndarray:
        import torch
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import clip_action, unsquash_action

        batch = {Columns.OBS: torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])}
        with torch.no_grad():
            out = self.module.forward_inference(batch)
        dist = self._dist.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic()
        action = dist.sample()[0].numpy()
        action = unsquash_action(action, self.action_space)
        return np.asarray(clip_action(action, self.action_space), dtype=self.action_space.dtype)

"""The env's episode metrics in Ray RLlib's results: ``WtimMetricsCallback`` (needs Ray).

At each episode's end it logs, from the last ``info``, into the env runner's metrics (means over
its last 100 episodes; they appear under ``result["env_runners"]``):

The metrics and their info keys are ``agents.rllib_train.METRICS``:

* ``wtim_success``: 1 if the episode reached the goal (``info["is_success"]``), else 0;
* ``wtim_distance_made_good`` [m]: ``info["distance_made_good"]``;
* ``wtim_energy_per_metre`` [J/m]: ``info["episode_energy_per_metre"]`` of successful episodes
  that made good at least :data:`agents.rollout.MIN_DISTANCE` (the rule of ``agents.rollout``).
"""

from __future__ import annotations

import math
from typing import Any

from ray.rllib.callbacks.callbacks import RLlibCallback

from agents.rllib_train import METRICS
from agents.rollout import MIN_DISTANCE

__all__ = ["METRICS", "WtimMetricsCallback"]

WINDOW = 100


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


class WtimMetricsCallback(RLlibCallback):
    """Logs :data:`METRICS` at every episode's end (RLlib's new API stack)."""

    def on_episode_end(self, *, episode, metrics_logger=None, **kwargs: Any) -> None:
        if metrics_logger is None:
            return
        info = episode.get_infos(-1)
        success = bool(info.get("is_success", False))
        metrics_logger.log_value("wtim_success", float(success), reduce="mean", window=WINDOW)
        dmg = _finite(info.get("distance_made_good"))
        if dmg is not None:
            metrics_logger.log_value("wtim_distance_made_good", dmg, reduce="mean",
                                     window=WINDOW)
        epm = _finite(info.get("episode_energy_per_metre"))
        if success and epm is not None and dmg is not None and dmg >= MIN_DISTANCE:
            metrics_logger.log_value("wtim_energy_per_metre", epm, reduce="mean", window=WINDOW)

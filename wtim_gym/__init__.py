"""wtim_gym: the Wheel-Terrain Interaction Model (WTIM) in C with a Python API and Gymnasium
environments of rovers on soft soil.

``import wtim_gym`` registers the environments (``wtim_gym/SinkageEscape-v0``,
``wtim_gym/SlopeTraversal-v0``, ``wtim_gym/TractionControl-v0``) with Gymnasium, idempotently,
and stays light otherwise: pybullet and the environment modules load when an environment is
made, and the terramechanics API on first use of one of its names (``wtim_gym.Soil``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "terramechanics",
    "Soil",
    "Wheel",
    "ModelOptions",
    "SoilMemory",
    "WheelForces",
    "WheelForcesBatch",
    "SteadyState",
    "SlipSweep",
    "WorldState",
    "WorldForces",
    "HeightGrid",
    "wheel_forces",
    "wheel_forces_batch",
    "wheel_forces_world",
    "steady_state",
    "steady_kinematics",
    "slip_sweep",
    "state_from_world",
    "state_from_axle",
    "deform_grid",
    "plate_forces",
    "grouser_ratio",
]

# the names served lazily from wtim_gym.terramechanics (__all__ stays a literal for type checkers)
_TERRAMECHANICS = frozenset(__all__) - {"__version__", "terramechanics"}

if TYPE_CHECKING:  # pragma: no cover
    from . import terramechanics
    from .terramechanics import (
        HeightGrid,
        ModelOptions,
        SlipSweep,
        Soil,
        SoilMemory,
        SteadyState,
        Wheel,
        WheelForces,
        WheelForcesBatch,
        WorldForces,
        WorldState,
        deform_grid,
        grouser_ratio,
        plate_forces,
        slip_sweep,
        state_from_axle,
        state_from_world,
        steady_kinematics,
        steady_state,
        wheel_forces,
        wheel_forces_batch,
        wheel_forces_world,
    )


def _register() -> None:
    try:
        import gymnasium  # noqa: F401
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    from .envs import register_envs

    register_envs()


_register()


def __getattr__(name: str) -> Any:
    if name == "terramechanics" or name in _TERRAMECHANICS:
        import importlib

        tm = importlib.import_module(".terramechanics", __name__)
        return tm if name == "terramechanics" else getattr(tm, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

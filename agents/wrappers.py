"""The training wrappers that ``agents.train`` accepts (rl_zoo3's ``env_wrapper`` key) and the
policies that run a model trained with them on the plain environment (``agents.evaluate``).

==========================================  ==========================================
``env_wrapper`` (training)                  policy on the plain env (evaluation)
==========================================  ==========================================
``agents.residual.ResidualActionWrapper``   :class:`agents.residual.ResidualPolicy`
``agents.setpoint.SetpointActionWrapper``   :class:`agents.setpoint.SetpointPolicy`
==========================================  ==========================================
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

__all__ = ["WRAPPERS", "wrapper_spec", "apply_wrapper", "wrap_policy"]

#: class name -> (module, wrapper class, policy class)
WRAPPERS: dict[str, tuple[str, str, str]] = {
    "ResidualActionWrapper": ("agents.residual", "ResidualActionWrapper", "ResidualPolicy"),
    "SetpointActionWrapper": ("agents.setpoint", "SetpointActionWrapper", "SetpointPolicy"),
}


def wrapper_spec(env_wrapper: Any) -> tuple[str, dict[str, Any]] | None:
    """(class name, kwargs) of the supported wrapper in an rl_zoo3 ``env_wrapper`` value (a class
    path string, a ``{path: kwargs}`` mapping or a list of them); None if there is none.
    Raises ValueError for any other wrapper (agents.train applies only these)."""
    items = env_wrapper if isinstance(env_wrapper, list) else [env_wrapper]
    found: list[tuple[str, dict[str, Any]]] = []
    for item in items:
        entries = item.items() if isinstance(item, Mapping) else [(item, {})]
        for path, kw in entries:
            name = str(path).rsplit(".", 1)[-1]
            if name not in WRAPPERS:
                raise ValueError(f"env_wrapper {path!r}: agents.train supports only "
                                 f"{sorted(WRAPPERS)} (use rl_zoo3 for others)")
            found.append((name, dict(kw or {})))
    if len(found) > 1:
        raise ValueError(f"env_wrapper: one wrapper at most, got {[f[0] for f in found]}")
    return found[0] if found else None


def _cls(name: str, which: int):
    mod, wrapper, policy = WRAPPERS[name]
    return getattr(importlib.import_module(mod), (wrapper, policy)[which])


def apply_wrapper(env, spec: tuple[str, dict[str, Any]] | None):
    """``env`` wrapped as the spec says (unchanged for None)."""
    return env if spec is None else _cls(spec[0], 0)(env, **spec[1])


def wrap_policy(policy, env, spec: tuple[str, dict[str, Any]] | None):
    """A model's policy (over the wrapped observation) as a policy of the plain ``env``."""
    return policy if spec is None else _cls(spec[0], 1)(policy, env, **spec[1])

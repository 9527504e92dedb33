"""Shared fixtures: the benchmark soil/wheel of issue 2, reference model options, and the
perturbation pass's start-pose jitter (``WTIM_TEST_JITTER``)."""

from __future__ import annotations

import hashlib
import inspect
import math
import os

import numpy as np
import pytest

from wtim_gym.terramechanics import ModelOptions, Soil, Wheel


@pytest.fixture
def fjs1() -> Soil:
    """FJS-1 of the smooth-wheel benchmark (issue 2): c, phi, n, kc, kphi, K."""
    return Soil(c=800.0, phi=math.radians(37.2), n=1.0, kc=1.37e3, kphi=8.14e5, K=0.025,
                name="FJS-1 benchmark")


@pytest.fixture
def smooth_wheel() -> Wheel:
    """r = 0.09 m, b = 0.11 m, no grousers."""
    return Wheel(radius=0.09, width=0.11)


@pytest.fixture
def lugged_wheel() -> Wheel:
    """A lugged wheel: r = 0.1 m to the tips, 10 mm grousers, mu = 0.1."""
    return Wheel(radius=0.1, width=0.1, grouser_height=0.01, grouser_ratio=0.1)


@pytest.fixture
def bench_options() -> ModelOptions:
    """Options of the smooth-wheel benchmark: theta_m = (0.4 + 0.15 s) theta_f, fixed lambda 0.9,
    no side walls."""
    return ModelOptions(a0=0.4, a1=0.15, exit_angle="lambda", lam=0.9, side_walls=False)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)


# ----------------------------------------------------------------------------- perturbations
class StartJitter:
    """Moves the start pose of every Simulation made in a test by ``offset`` (x, y [m], yaw
    [rad]); set ``offset`` between episodes to perturb each one differently."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        from wtim_gym.sim.simulation import Simulation

        self.offset = np.zeros(3)
        init = Simulation.__init__
        signature = inspect.signature(init)
        jitter = self

        def jittered(sim: Simulation, *args: object, **kwargs: object) -> None:
            bound = signature.bind(sim, *args, **kwargs)
            bound.apply_defaults()
            x, y, yaw = (float(v) for v in bound.arguments["start"])  # type: ignore[union-attr]
            dx, dy, dyaw = (float(v) for v in jitter.offset)
            bound.arguments["start"] = (x + dx, y + dy, yaw + dyaw)
            init(*bound.args, **bound.kwargs)

        monkeypatch.setattr(Simulation, "__init__", jittered)


@pytest.fixture
def start_jitter(monkeypatch: pytest.MonkeyPatch) -> StartJitter:
    """A :class:`StartJitter` for this test (with the perturbation pass's offset, if any)."""
    jitter = StartJitter(monkeypatch)
    jitter.offset[:] = _pass_offset
    return jitter


#: ``WTIM_TEST_JITTER=<amplitude>`` (e.g. ``1e-12``) moves every Simulation's start pose (x, y
#: [m] and yaw [rad]) by up to that amount, drawn per test from ``WTIM_TEST_JITTER_SEED`` (default
#: 0) and the test's id: the same offset for every Simulation within one test, so that tests of
#: determinism still compare like with like. A physics test whose assertion flips under such a
#: last-bit perturbation asserts a knife-edge outcome, not a property; ``.ci/run``'s perturbation
#: pass runs the suite this way (docs/reproducibility.md).
JITTER = float(os.environ.get("WTIM_TEST_JITTER", "0") or 0.0)
JITTER_SEED = int(os.environ.get("WTIM_TEST_JITTER_SEED", "0") or 0)
_pass_offset = np.zeros(3)


@pytest.fixture(autouse=JITTER > 0.0)
def _jitter_start_pose(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    _pass_offset[:] = 0.0
    if request.node.get_closest_marker("symmetric_start"):
        return  # holds only at its exactly symmetric start (the marker's reason says why)
    if request.node.get_closest_marker("cross_process"):
        return  # worker processes would not see the patch: compare unperturbed with unperturbed
    digest = hashlib.sha256(f"{JITTER_SEED}:{request.node.nodeid}".encode()).digest()
    rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
    _pass_offset[:] = rng.uniform(-1.0, 1.0, 3) * JITTER
    if "start_jitter" not in request.fixturenames:
        StartJitter(monkeypatch).offset[:] = _pass_offset

"""The physics steps inside PyBullet (``Simulation(bullet_loop=...)``, ``_wtim_sim`` as a PyBullet
plugin): the same motion to the bit as the Python loop, the same errors, and a clear refusal
where it cannot run."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from wtim_gym import _wtim_sim
from wtim_gym.sim.simulation import Simulation, SimulationError

HUSKY_ENVS = ["wtim_gym/SinkageEscape-v0", "wtim_gym/SlopeTraversal-v0",
              "wtim_gym/TractionControl-v0"]


def _episode(env_id: str, loop: str, monkeypatch: pytest.MonkeyPatch, steps: int = 40):
    """obs, rewards, flags and every numeric info value of two short episodes."""
    monkeypatch.setenv("WTIM_GYM_BULLET_LOOP", loop)
    env = gym.make(env_id)
    rng = np.random.default_rng(5)
    out = []
    try:
        for seed in (3, 4):  # the second episode in the reused Bullet client
            obs, info = env.reset(seed=seed)
            assert env.unwrapped.sim.bullet_loop is (loop == "1")
            out.append(obs.tobytes())
            for _ in range(steps):
                a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
                obs, r, te, tr, info = env.step(a)
                out += [obs.tobytes(), float(r), te, tr]
                out += [(k, np.asarray(v, float).tobytes()) for k, v in sorted(info.items())
                        if isinstance(v, int | float | np.ndarray | np.floating)]
                if te or tr:
                    break
    finally:
        env.close()
    return out


@pytest.mark.parametrize("env_id", HUSKY_ENVS)
def test_episodes_are_bit_identical_inside_pybullet_and_in_python(env_id, monkeypatch):
    """The plugin issues pybullet's commands in the same order with the same doubles: every
    observation, reward and info value is the same to the bit (it fails if, e.g., the base's
    force and torque go into one command, which pybullet 3.2.7 applies differently)."""
    assert _episode(env_id, "1", monkeypatch) == _episode(env_id, "0", monkeypatch)


def _state(sim: Simulation):
    p, body = sim.p, sim.rover.body
    return (p.getBasePositionAndOrientation(body, sim.cid), p.getBaseVelocity(body, sim.cid),
            [j[:2] for j in p.getJointStates(body, sim._driven, sim.cid)])


def test_simulation_steps_the_same_and_keeps_the_same_books():
    """Two Husky simulations, one per loop, step by step through settling onto the soil and a
    drive: the same Bullet state after every step, and the same time, path and dug volume."""
    sims = [Simulation("husky", dt=0.005, bullet_loop=flag) for flag in (True, False)]
    try:
        assert [s.bullet_loop for s in sims] == [True, False]
        for k in range(300):
            if k == 100:
                for s in sims:
                    s.set_wheel_commands(np.array([6.0, 4.0, 6.0, 4.0]))
            for s in sims:
                s.step(1 if k < 150 else 3)
            assert _state(sims[0]) == _state(sims[1]), k
        a, b = sims
        assert a._coupler.books() == b._coupler.books()  # time, dug volume, path, last position
        sa, sb = a.power.summary(), b.power.summary()
        assert sa == sb
        assert sa["distance"] > 0.1 and sa["propulsion_energy"] > 0.0  # it drove
        assert a.dug_volume > 0.0 and a.terrain.deformation().max() > 0.0  # and made ruts
    finally:
        for s in sims:
            s.close()


class _Counting:
    """A coupler wrapper as a benchmark's: forwards every method, counting the calls."""

    def __init__(self, inner):
        self.inner, self.calls = inner, 0

    def __getattr__(self, name):
        method = getattr(self.inner, name)

        def call(*args, **kwargs):
            self.calls += 1
            return method(*args, **kwargs)

        return call


def test_a_wrapped_coupler_steps_the_same_and_the_loop_comes_back():
    """Simulation.coupler_wrapped: the steps inside the block go through the wrapper, in the
    Python loop, with the same motion to the bit; after the block (also after an error in
    it) the steps run inside PyBullet again."""
    sims = [Simulation("husky", dt=0.005, bullet_loop=True) for _ in range(2)]
    a, b = sims
    try:
        for s in sims:
            s.set_wheel_commands(np.array([6.0, 4.0, 6.0, 4.0]))
        with b.coupler_wrapped(_Counting) as wrapper:
            assert not b.bullet_loop
            for k in range(40):
                a.step(1)
                b.step(1)
                assert _state(a) == _state(b), k
        assert wrapper.calls >= 40 and b.bullet_loop  # one call per step at least; restored
        with pytest.raises(RuntimeError, match="inside the block"):
            with b.coupler_wrapped(_Counting):
                raise RuntimeError("inside the block")
        assert b.bullet_loop
        for _ in range(3):
            a.step(5)
            b.step(5)
        assert _state(a) == _state(b)
        assert a.power.summary() == b.power.summary()
    finally:
        for s in sims:
            s.close()
    with pytest.raises(RuntimeError, match="closed"):
        with b.coupler_wrapped(_Counting):
            pass


def test_a_diverged_step_raises_the_same_error_after_the_same_steps():
    """A command the motor model rejects (NaN, set past the checks) stops both loops at the
    same step with the same SimulationError, and the steps before it are counted."""
    errors, times = [], []
    for flag in (True, False):
        sim = Simulation("husky", dt=0.005, bullet_loop=flag)
        try:
            sim.step(3)
            sim._cmd[2] = math.nan
            with pytest.raises(SimulationError) as exc:
                sim.step(5)
            errors.append(str(exc.value))
            times.append(sim.time)
        finally:
            sim.close()
    assert errors[0] == errors[1] and "motor" in errors[0]
    assert times[0] == times[1] == pytest.approx(3 * 0.005)  # the failing step is not counted


def test_bullet_loop_refuses_what_it_cannot_run(monkeypatch):
    """An articulated rover (MER) has no lumped step to run inside PyBullet: True is a clear
    ValueError, None falls back to the Python loop; WTIM_GYM_BULLET_LOOP=0 turns it off."""
    with pytest.raises(ValueError, match="bullet_loop=True is not possible here: only a rigid"):
        Simulation("mer", dt=0.0025, bullet_loop=True)
    sim = Simulation("mer", dt=0.0025)
    try:
        assert sim.bullet_loop is False
    finally:
        sim.close()
    monkeypatch.setenv("WTIM_GYM_BULLET_LOOP", "0")
    sim = Simulation("husky", dt=0.005)
    try:
        assert sim.bullet_loop is False
    finally:
        sim.close()


def test_the_plugin_runs_nothing_unless_armed():
    """pybullet.executePluginCommand on the loaded plugin without a Coupler's arming does
    nothing and returns -1 (no pointer crosses Python); bullet_run without bullet_attach is a
    ValueError."""
    sim = Simulation("husky", dt=0.005)
    try:
        p = sim.p
        plugin = p.loadPlugin(_wtim_sim.__file__, "_wtim_gym", physicsClientId=sim.cid)
        before = _state(sim)
        assert p.executePluginCommand(plugin, "", [1, 2, 3], [0.5],
                                      physicsClientId=sim.cid) == -1
        assert _state(sim) == before
        assert _wtim_sim.BULLET_API_VERSION == p.getAPIVersion()
    finally:
        sim.close()
    bare = Simulation("husky", dt=0.005, bullet_loop=False)
    try:
        with pytest.raises(ValueError, match="bullet_attach first"):
            bare._coupler.bullet_run(1, bare._cmd, 0, 0.005, True)
    finally:
        bare.close()


def _same_snapshot(a, b) -> bool:
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("loop", [True, False])
def test_step_and_snapshot_is_the_snapshot_a_fresh_read_gives(loop):
    """step_and_snapshot's snapshot (read inside PyBullet at the end of the run with the bullet
    loop) holds the same values as snapshot()'s three Python reads after it, and a
    cached_readout block given it serves it without reading."""
    sim = Simulation("husky", dt=0.005, bullet_loop=loop)
    try:
        sim.step(100)
        sim.set_wheel_commands(np.array([5.0, -2.0, 5.0, -2.0]))
        for _ in range(5):
            snap = sim.step_and_snapshot(10)
            fresh = sim.snapshot()
            assert fresh is not snap and _same_snapshot(snap, fresh)
            with sim.cached_readout(snap):
                assert sim.snapshot() is snap
            with sim.cached_readout():
                assert sim.snapshot() is not snap
        assert abs(snap.angular_velocity[2]) > 1e-3  # it turns: the readout is not trivial
    finally:
        sim.close()

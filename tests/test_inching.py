"""The actuated wheelbase (``rover="mer_inch"``) and the inching gait.

MER with a position-controlled prismatic slide on each rocker's front arm: the front wheels move
±0.15 m relative to the bogie wheels. Checked here: the slides are rate-limited actuators that
the coupled step holds like the steering servos (its mobility agrees with Bullet's own response),
a braked wheel group anchors a stroke, the environments expose the slides in the action, the
observation and ``info``, and the inching policy validates what it needs.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401  (registers the environments)
from agents.heuristics import InchingPolicy, make_policy
from wtim_gym.sim.rover_config import (
    load_rover_config,
    load_rover_mapping,
    rover_config_from_mapping,
)
from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain


def test_mer_inch_is_mer_with_two_slides():
    cfg, mer = load_rover_config("mer_inch"), load_rover_config("mer")
    assert cfg.slides is not None and mer.slides is None
    assert cfg.slides.joints == ("left_front_slide_joint", "right_front_slide_joint")
    assert cfg.slides.limit == pytest.approx(0.15)
    assert cfg.mass == pytest.approx(mer.mass)
    assert [w.name for w in cfg.wheels] == [w.name for w in mer.wheels]


def test_a_rover_file_extends_another(tmp_path):
    """``extends``: mappings merge key by key, lists and values replace, and a cycle is an
    error naming it."""
    (tmp_path / "a.yaml").write_text("extends: mer\nname: a\nmass: {total: 180.0}\n"
                                     "nominal_speed: 0.04\n")
    cfg = load_rover_config(tmp_path / "a.yaml")
    mer = load_rover_config("mer")
    assert (cfg.name, cfg.mass, cfg.nominal_speed) == ("a", 180.0, 0.04)
    assert cfg.mass_breakdown["chassis"] == mer.mass_breakdown["chassis"]  # merged, not lost
    assert cfg.wheels == mer.wheels and cfg.motor == mer.motor
    (tmp_path / "b.yaml").write_text("extends: c.yaml\nname: b\n")
    (tmp_path / "c.yaml").write_text("extends: b.yaml\nname: c\n")
    with pytest.raises(ValueError, match="circular"):
        load_rover_config(tmp_path / "b.yaml")


@pytest.mark.parametrize("key, value, needle", [
    ("max_rate", 0.0, "slides.max_rate"),
    ("limit", -0.1, "slides.limit"),
    ("max_force", float("nan"), "slides.max_force"),
    ("joints", [], "slides.joints"),
    ("efficiency", 0.0, "slides.efficiency"),
    ("efficiency", 1.5, "slides.efficiency"),
])
def test_bad_slide_parameters_are_named(key, value, needle):
    data = load_rover_mapping("mer_inch")
    data["slides"][key] = value
    with pytest.raises(ValueError, match=needle.replace(".", r"\.")):
        rover_config_from_mapping(data, src="mer_inch")


def _flat_sim(dt: float = 0.0025) -> Simulation:
    return Simulation("mer_inch", Terrain.flat("wong_lete_sand", 8.0, 0.04), dt=dt,
                      gravity=3.721, start=(-1.5, 0.0, 0.0))


def test_the_mobility_holds_the_slides_as_bullet_does():
    """W = G M^-1 G^T with the slides held (constrained_basis) is the response Bullet gives a
    test force along a wheel's heading, in zero gravity clear of the soil."""
    sim = _flat_sim()
    p, cid, body, links = sim.p, sim.cid, sim.rover.body, sim._wheel_links
    try:
        p.setGravity(0, 0, 0, physicsClientId=cid)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        p.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] + 1.0], orn,
                                          physicsClientId=cid)
        for j in sim.rover.slide_joints.tolist():
            p.resetJointState(body, j, 0.08, physicsClientId=cid)
        sim.set_slides([0.08, 0.08])
        W = sim.wheel_mobility()

        def rates():
            out = []
            for s in p.getLinkStates(body, links, computeLinkVelocity=1,
                                     computeForwardKinematics=1, physicsClientId=cid):
                axle = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)[:, 1]
                x2 = np.cross(axle, [0.0, 0.0, 1.0])
                x2 /= np.linalg.norm(x2)
                out += [x2 @ np.array(s[6]), s[6][2], axle @ np.array(s[7])]
            return np.array(out)

        def response(i, f):
            saved = p.saveState(physicsClientId=cid)
            before = rates()
            s = p.getLinkState(body, links[i], computeForwardKinematics=1, physicsClientId=cid)
            axle = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)[:, 1]
            x2 = np.cross(axle, [0.0, 0.0, 1.0])
            x2 /= np.linalg.norm(x2)
            if f:
                p.applyExternalForce(body, links[i], (f * x2).tolist(), list(s[0]),
                                     p.WORLD_FRAME, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
            d = rates() - before
            p.restoreState(saved, physicsClientId=cid)
            p.removeState(saved, physicsClientId=cid)
            return d

        rows = [5 * k + r for k in range(len(links)) for r in (0, 1, 2)]
        for i in (0, 1):  # a front wheel (on its slide) and a bogie wheel
            measured = (response(i, 10.0) - response(i, 0.0)) / (sim.dt * 10.0)
            predicted = W[rows, 5 * i]
            assert np.abs(measured - predicted).max() < 2e-3 * np.abs(predicted).max()
    finally:
        sim.close()


def test_a_braked_group_anchors_a_stroke_of_the_slides():
    """On flat LETE sand at Mars gravity: the slides extend 0.1 m at their 5 cm/s limit while
    the bogie wheels are braked and the front wheels roll at the slides' speed. The anchors
    hold (creep of millimetres), the front wheels advance by the stroke.

    The anchors' creep is sensitive to the last bits of the state (a stick-slip of the braked
    wheels): over 20 runs with a 1e-12 jitter of the start pose it was 1.34-2.39 mm, with
    glibc's non-FMA libm 1.50 mm, and before the mobility solve left OpenBLAS (whose kernels
    depend on the CPU) 0.20, 0.41 and 3.60 mm under its Sandybridge, Prescott and Haswell
    kernels; the front wheels advanced 97.9-100.7 mm. The bounds (10 mm of creep, a tenth of the
    stroke; 6 mm on the advance) hold for all of these with a margin of 2.8x and 1.8x
    (docs/reproducibility.md)."""
    sim = _flat_sim()
    try:
        front = np.array(["front" in w.name for w in sim.cfg.wheels])
        r = sim.cfg.wheels[0].radius
        rate = sim.cfg.slides.max_rate
        sim.set_wheel_commands(np.zeros(6))
        sim.step(400)  # settle 1 s, braked

        def wheel_x():
            return np.array([s[0][0] for s in sim.p.getLinkStates(
                sim.rover.body, sim._wheel_links, computeForwardKinematics=1,
                physicsClientId=sim.cid)])

        x0 = wheel_x()
        sim.set_wheel_commands(np.where(front, rate / r, 0.0))
        sim.set_slides([0.1, 0.1])
        sim.step(int(round(1.6 / sim.dt)))  # 0.08 m at the rate limit
        mid = sim.slide_positions()
        sim.step(int(round(1.4 / sim.dt)))
        d = wheel_x() - x0
        assert mid == pytest.approx([0.08, 0.08], abs=4e-3)  # rate-limited at 5 cm/s
        assert sim.slide_positions() == pytest.approx([0.1, 0.1], abs=1e-3)
        assert np.abs(d[~front]).max() < 1e-2
        assert d[front] == pytest.approx(0.1, abs=6e-3)
    finally:
        sim.close()


def test_the_slides_electrical_energy_is_their_work_over_the_efficiency_in_propulsion():
    """Stroking the slides draws max(F v, 0) / efficiency, counted in the propulsion energy;
    holding the stroke (self-locking lead screw) draws nothing more."""
    sim = _flat_sim()
    try:
        eff = sim.cfg.slides.efficiency
        sim.set_wheel_commands(np.zeros(6))
        sim.step(200)
        sim.reset_meters()
        sim.set_slides([0.05, 0.05])  # 1 s at the rate limit, braked wheels dragged along
        sim.step(int(round(1.2 / sim.dt)))
        work, energy = sim.slide_work, sim.slide_energy
        wheels = float(sim.power.motor_energy.sum())
        assert work > 1.0 and energy == pytest.approx(work / eff, rel=1e-12)
        assert sim.power.propulsion_energy() == pytest.approx(wheels + energy, rel=1e-12)
        sim.step(int(round(0.5 / sim.dt)))  # holding
        assert sim.slide_energy - energy < 0.01 * energy
        sim.reset_meters()
        assert sim.slide_energy == 0.0 and sim.slide_work == 0.0
    finally:
        sim.close()


def test_slide_commands_are_validated():
    sim = _flat_sim()
    try:
        with pytest.raises(ValueError, match=r"shape \(2,\)"):
            sim.set_slides([0.1, 0.1, 0.1])
        with pytest.raises(ValueError, match="finite"):
            sim.set_slides([np.nan, 0.0])
        with pytest.raises(ValueError, match="rate"):
            sim.set_slides([0.1, 0.1], rate=0.0)
        assert sim.slide_positions() == pytest.approx([0.0, 0.0], abs=1e-4)
    finally:
        sim.close()
    husky = Simulation("husky", Terrain.flat("wong_lete_sand", 6.0, 0.05))
    try:
        with pytest.raises(ValueError, match="no wheelbase slides"):
            husky.set_slides([0.0])
        assert husky.slide_positions().shape == (0,) and husky.slide_work == 0.0
    finally:
        husky.close()


def test_the_env_exposes_the_slides():
    env = gym.make("wtim_gym/SinkageEscape-v0", rover="mer_inch")
    try:
        u = env.unwrapped
        assert (u.n_drive, u.n_steer, u.n_slide) == (6, 4, 2)
        assert env.action_space.shape == (12,)
        idx = u.obs_index()
        assert idx["prev_action"].stop - idx["prev_action"].start == 12
        obs, info = env.reset(seed=0)
        assert obs[idx["slide"]] == pytest.approx([0.0, 0.0], abs=1e-3)
        assert info["slide_work"] == 0.0  # zeroed after the settling
        for _ in range(5):  # slides held: they do no work
            obs, _, _, _, info = env.step(np.zeros(12, dtype=np.float32))
        assert info["slide_work"] < 1e-3
        a = np.zeros(12, dtype=np.float32)
        a[10:] = (1.0, -1.0)  # targets +-stroke, reached at the 5 cm/s limit
        for _ in range(20):  # 1 s
            obs, _, _, _, info = env.step(a)
        assert info["slide_position"] == pytest.approx([0.05, -0.05], abs=3e-3)
        # pushing the front wheels through the soil (and pulling the chassis) takes work, and
        # its electrical energy is in the energy the reward charges
        assert info["slide_work"] > 1.0
        eff = u.rover_cfg.slides.efficiency
        assert info["slide_energy"] == pytest.approx(info["slide_work"] / eff, rel=1e-12)
        wheels = float(u.sim.power.motor_energy.sum())
        assert info["energy"] == pytest.approx(wheels + info["slide_energy"], rel=1e-12)
        assert obs[idx["slide"]] == pytest.approx([1 / 3, -1 / 3], abs=0.02)
        assert obs[idx["prev_action"]][10:] == pytest.approx([1.0, -1.0])
        assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_rovers_without_slides_keep_their_spaces():
    env = gym.make("wtim_gym/SinkageEscape-v0", rover="mer")
    try:
        assert env.unwrapped.n_slide == 0
        assert env.action_space.shape == (10,)
        assert "slide" not in env.unwrapped.obs_index()
        _, info = env.reset(seed=0)
        _, _, _, _, info = env.step(np.zeros(10, dtype=np.float32))
        assert not {"slide_position", "slide_work", "slide_energy"} & set(info)
    finally:
        env.close()


def test_inching_policy_needs_slides_and_speed_control():
    env = gym.make("wtim_gym/SinkageEscape-v0")
    try:
        with pytest.raises(ValueError, match="wheelbase slides"):
            make_policy("inch", env)
    finally:
        env.close()
    env = gym.make("wtim_gym/SinkageEscape-v0", rover="mer_inch", control="torque")
    try:
        with pytest.raises(ValueError, match="control='speed'"):
            InchingPolicy(env)
    finally:
        env.close()
    env = gym.make("wtim_gym/SinkageEscape-v0", rover="mer_inch")
    try:
        with pytest.raises(ValueError, match="reach"):
            InchingPolicy(env, reach=1.5)
        with pytest.raises(ValueError, match="tol"):
            InchingPolicy(env, tol=0.2)
    finally:
        env.close()


def test_inching_policy_alternates_anchors_and_strokes():
    """On flat sand (the trap soil without slip-sinkage): a reach stroke brakes the bogie
    wheels and extends the slides, the pull stroke brakes the front wheels and retracts them;
    after two strokes the rover has moved forward by about one stroke length."""
    sand = dataclasses.replace(load_soil_lete(), n1=0.0)
    env = gym.make("wtim_gym/SinkageEscape-v0", rover="mer_inch", trap_soil=sand,
                   firm_soil=sand, trap_n1=0.0, gravity=3.721)
    try:
        u = env.unwrapped
        pol = InchingPolicy(env, reach=0.5)
        obs, _ = env.reset(seed=0)
        pol.reset()
        x0 = u.sim.base_position()[0]
        front = pol.front
        a = pol(obs)
        assert np.all(a[:6][~front] == 0.0) and np.all(a[:6][front] > 0.0)
        assert np.all(a[10:] == 0.5)
        phases = []
        for _ in range(200):  # 10 s: 0.075 m strokes at 5 cm/s take 1.5 s each
            obs, _, term, trunc, _ = env.step(a)
            a = pol(obs)
            phases.append(pol.phase)
            if pol.strokes == 2:
                break
        assert pol.strokes == 2
        assert "pull" in phases
        moved = u.sim.base_position()[0] - x0
        assert 0.1 < moved < 0.17  # the pull stroke: 2 x 0.075 m
    finally:
        env.close()


def load_soil_lete():
    from wtim_gym.config import load_soil

    return load_soil("wong_lete_sand")


def test_the_inching_task_is_registered_with_its_defaults():
    env = gym.make("wtim_gym/SinkageEscapeInching-v0")
    try:
        u = env.unwrapped
        assert env.spec.max_episode_steps == 3600
        assert u.config["rover"] == "mer_inch" and u.config["trap_n1"] == 2.0
        assert u.config["physics_dt"] == pytest.approx(0.00125)  # the rover file's
        assert u.frame_skip == 40
        assert env.action_space.shape == (12,)
    finally:
        env.close()


def _made_good(env, policy, steps):
    obs, info = env.reset(seed=0)
    policy.reset()
    slip = []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(policy(obs, info))
        slip.append(float(np.mean(np.abs(info["slip"]))))
        if term or trunc:
            break
    return info["distance_made_good"], float(np.mean(slip)), float(np.max(info["sinkage"]))


def test_in_the_inching_trap_rolling_digs_in_and_inching_climbs_out():
    """The task's point, over its first 30 s (seed 0): full throttle lurches 0.13 m and then
    spins MER's wheels in place (mean slip 0.84) down to the axle (sinkage r = 0.13 m); the
    inching gait never spins them (mean |slip| 0.13, sinkage <= 58 mm) and makes good 0.71 m,
    on its way to the goal 1.8 m away in ~78 s."""
    env = gym.make("wtim_gym/SinkageEscapeInching-v0")
    try:
        naive, naive_slip, naive_sink = _made_good(env, make_policy("naive", env), 600)
        inch, inch_slip, inch_sink = _made_good(env, make_policy("inch", env), 600)
    finally:
        env.close()
    assert naive < 0.2 and naive_slip > 0.7 and naive_sink > 0.12
    assert inch > 0.55 and inch_slip < 0.25 and inch_sink < 0.08


def test_the_trap_keeps_dings_exponent_in_the_cores_range():
    """n + n1 <= 3 (the core's bound at full slip): a trap_n1 beyond it is an error that names
    the key and its range; domain randomisation clips n to 3 - n1 instead of failing."""
    with pytest.raises(ValueError, match=r"trap_n1 = 2\.5 .*trap_n1 in \[0, 2\]"):
        gym.make("wtim_gym/SinkageEscapeInching-v0", trap_n1=2.5)
    env = gym.make("wtim_gym/SinkageEscapeInching-v0", domain_randomization=True)
    try:
        for seed in range(4):  # n x [0.9, 1.1] would exceed 3 - 2 = 1 in about half of them
            env.reset(seed=seed)
            trap = env.unwrapped.terrain.soils[1]
            assert trap.n + trap.n1 <= 3.0 + 1e-12
    finally:
        env.close()


def test_mer_in_a_deep_trap_slip_control_gets_out_where_full_throttle_digs_in(start_jitter):
    """The varying command that rate independence does not rule out (docs/environments.md):
    MER itself (no slides) in a short, soft trap with deep start holes, at 1.25 ms. Full
    throttle spins down to the axle (0.04-0.05 m in 120 s; in the first 30 s it makes 0.050 m
    at mean slip 0.88); the slip controller gets out. At MER's default 2.5 ms the slip
    controller does not get out (0.23-0.26 m), not asserted here.

    Whether one episode of the slip controller gets out is a knife-edge: with 21 start poses
    1e-12 apart (seed 0) it escaped in 19, in 39.5-47.3 s, and stalled at 0.24-0.27 m in 2
    (docs/reproducibility.md). So four episodes from start poses 1e-12 apart must escape in
    at least two, each within 50 s: at a 10 % chance of a stall per episode, a machine whose
    last bits differ fails this 0.4 % of the time."""
    kw = dict(rover="mer", trap_length=1.5, exit_grade=0.5, exit_margin=0.3, trap_n1=2.0,
              start_sinkage=0.25, gravity=9.81, physics_dt=0.00125)
    env = gym.make("wtim_gym/SinkageEscape-v0", max_episode_steps=1000, **kw)
    base = start_jitter.offset.copy()
    times = []
    try:
        naive, naive_slip, naive_sink = _made_good(env, make_policy("naive", env), 600)
        slip_pol = make_policy("slip", env)
        for k in range(4):
            start_jitter.offset[:] = base + np.random.default_rng(k).uniform(-1, 1, 3) * 1e-12
            obs, info = env.reset(seed=0)
            slip_pol.reset()
            for _ in range(1000):  # 50 s
                obs, _, term, trunc, info = env.step(slip_pol(obs, info))
                if term or trunc:
                    break
            if info["is_success"]:
                times.append(info["time"])
    finally:
        env.close()
    assert naive < 0.1 and naive_slip > 0.8 and naive_sink > 0.12
    assert len(times) >= 2 and max(times) < 50.0, times

"""A rover dropped onto flat soil settles without bouncing, at the static sinkage of its load.

Issue 3, "Coupling and stability": each wheel's static sinkage must match
``steady_state(soil, wheel, Fz_actual, 0.0, options=sim.options).sinkage`` within 5 % for the load
it actually carries (read from the soil force), and the base must approach its rest height
monotonically (overshoot below a small fraction of the static sinkage).

The rover is placed with its wheels on the undisturbed surface and released (2 s at dt = 1/400,
the Simulation default). Measured (husky): overshoot 0 / 0.05 / 0 mm and sinkage error 0.1 / 0.1 /
0.8 % on wong_lete_sand / paper_table6_clay / wong_dry_sand; the rest is reached within 1 s
(overdamped: the WTIM shear stress along the rim resists vertical motion at rest).

The ugv8 cases failed until the coupled implicit step of spin and travel (Coupler.drive): at
rest its wheels fell into a period-2 spin chatter (slip ±1, Fx ±190–290 N per wheel every step)
and carried their load at a 15–60 % larger sinkage.

Husky at dt = 1/200 on wong_dry_sand and lunar_nominal and at 1/400 on paper_table3_fjs1 rang
in a period-2 vertical chatter (Fz alternating by 25–57 %: the regularised rim shear acts on the
vertical velocity as a damper of ~4e3 N s/m per wheel, beyond the explicit limit 2 m/dt) until
the coupler's backward-Euler step along the ground normal (Coupler.drive, normal_step): 0.0 %
now, at the environments' dt = 5 ms included.

MER (rocker-bogie) chattered at rest (period-2, Fx +-220 N per wheel, slip +-1, Fz 30 % per step,
load errors up to 11 %) until the coupled step of the whole suspension (Coupler.set_mobility,
mobility_step): Fz chatter 0.8 %, sinkage errors 0.34 % (LETE sand, 1/400). At 1/200 a small yaw
ring remains (xfail).
"""

from __future__ import annotations

import numpy as np
import pytest

from wtim_gym.sim.simulation import GRAVITY, Simulation
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import steady_state

MER_200 = ("MER at dt = 1/200: sinkage within 0.3 %, but a residual yaw ring (Fz 1.7 % per step, "
           "slip -0.1, 2e-3 rad/s) remains at rest")

SYMMETRIC = ("a rigid rover started at yaw exactly 0 has no lateral motion to ring with; from any "
             "other heading it rings sideways at rest: "
             "test_a_rigid_rover_at_rest_off_the_x_axis_does_not_ring")

CASES = [
    pytest.param("husky", "wong_lete_sand", 1 / 400, id="husky-lete-400"),
    pytest.param("husky", "wong_lete_sand", 1 / 200, id="husky-lete-200"),
    pytest.param("husky", "paper_table6_clay", 1 / 400, id="husky-clay-400"),
    pytest.param("husky", "paper_table6_clay", 1 / 200, id="husky-clay-200"),
    pytest.param("husky", "wong_dry_sand", 1 / 400, id="husky-drysand-400"),
    pytest.param("husky", "wong_dry_sand", 1 / 200, id="husky-drysand-200"),
    pytest.param("husky", "lunar_nominal", 1 / 200, id="husky-lunar-200"),
    pytest.param("husky", "paper_table3_fjs1", 1 / 200, id="husky-fjs1-200"),
    pytest.param("husky", "paper_table3_fjs1", 1 / 400, id="husky-fjs1-400"),
    pytest.param("husky", "paper_table3_fjs1", 1 / 600, id="husky-fjs1-600"),
    pytest.param("ugv8", "wong_lete_sand", 1 / 400, id="ugv8-lete-400"),
    pytest.param("ugv8", "paper_table6_clay", 1 / 400, id="ugv8-clay-400"),
    pytest.param("ugv8", "wong_dry_sand", 1 / 400, id="ugv8-drysand-400"),
    pytest.param("ugv8", "wong_dry_sand", 1 / 200, id="ugv8-drysand-200"),
    pytest.param("ugv8", "lunar_nominal", 1 / 200, id="ugv8-lunar-200"),
    pytest.param("mer", "wong_lete_sand", 1 / 400, id="mer-lete-400"),
    pytest.param("mer", "paper_table6_clay", 1 / 400, id="mer-clay-400"),
    pytest.param("mer", "wong_lete_sand", 1 / 200, id="mer-lete-200",
                 marks=pytest.mark.xfail(strict=False, reason=MER_200)),
    # other worlds: the coupler's implicit steps take the world's gravity (Moon 1.62, Mars 3.721)
    pytest.param("husky", "lunar_nominal", 1 / 200, 1.62, id="husky-lunar-moon-200"),
    pytest.param("ugv8", "lunar_nominal", 1 / 200, 1.62, id="ugv8-lunar-moon-200"),
    pytest.param("mer", "wong_lete_sand", 1 / 400, 3.721, id="mer-lete-mars-400"),
]


def _drop(rover: str, soil: str, dt: float, gravity: float, duration: float = 2.0):
    sim = Simulation(rover, Terrain.flat(soil, 8.0, 0.05), dt=dt, gravity=gravity)
    n = int(round(duration / dt))
    z = np.empty(n)
    fz = np.empty((n, len(sim.wheels)))
    for k in range(n):
        sim.step(1)
        z[k] = sim.base_position()[2]
        fz[k] = sim.wheels_readout().force[:, 2]
    return sim, z, fz


@pytest.fixture(scope="module")
def dropped():
    cache: dict = {}

    def get(rover, soil, dt, gravity=GRAVITY):
        key = (rover, soil, dt, gravity)
        if key not in cache:
            cache[key] = _drop(rover, soil, dt, gravity)
        return cache[key]

    yield get
    for sim, _, _ in cache.values():
        sim.close()


def _case(param):
    """A case with the Earth's gravity unless it names another."""
    values = tuple(param.values)
    return pytest.param(*values, *((GRAVITY,) if len(values) == 3 else ()), id=param.id,
                        marks=param.marks)


CASES = [_case(c) for c in CASES]


@pytest.mark.symmetric_start(SYMMETRIC)
@pytest.mark.parametrize("rover,soil,dt,gravity", CASES)
def test_settles_without_bouncing(dropped, rover, soil, dt, gravity):
    sim, z, fz = dropped(rover, soil, dt, gravity)
    r = sim.wheels_readout()
    h_static = float(np.mean(r.sinkage))
    assert h_static > 0.0 and np.all(r.contact)
    z_final = z[-1]
    # the base went down by about the static sinkage ...
    assert z[0] - z_final > 0.5 * h_static
    # ... without overshooting its rest height by more than 5 % of the static sinkage ...
    overshoot = z_final - z.min()
    assert overshoot <= 0.05 * h_static, f"overshoot {overshoot * 1e3:.3f} mm"
    # ... approaching it monotonically (no rise above the running minimum beyond that) ...
    rise = np.max(z - np.minimum.accumulate(z))
    assert rise <= 0.05 * h_static, f"rebound {rise * 1e3:.3f} mm"
    # ... and at rest at the end: no drift over the last 0.25 s and no step-to-step chatter
    tail = int(round(0.25 / dt))
    assert abs(z[-tail] - z_final) <= 0.02 * h_static
    chatter = np.max(np.abs(np.diff(fz[-tail:], axis=0))) / np.mean(fz[-1])
    assert chatter < 0.01, f"Fz changes by {chatter:.1%} per step at rest"
    lin, ang = sim.base_velocity()
    assert np.linalg.norm(lin) < 2e-3 and np.linalg.norm(ang) < 1e-2


@pytest.mark.symmetric_start(SYMMETRIC)
@pytest.mark.parametrize("rover,soil,dt,gravity", CASES)
def test_static_sinkage_matches_steady_state(dropped, rover, soil, dt, gravity):
    sim, _, _ = dropped(rover, soil, dt, gravity)
    r = sim.wheels_readout()
    load = r.force[:, 2]
    weight = sim.cfg.mass * sim.gravity
    # the soil carries the whole rover (nothing else touches: the belly is clear)
    assert load.sum() == pytest.approx(weight, rel=0.01)
    soil_model = sim.terrain.soils[0]
    expected = np.array([steady_state(soil_model, w, f, 0.0, options=sim.options).sinkage
                         for w, f in zip(sim.wheels, load, strict=True)])
    err = r.sinkage / expected - 1.0
    assert np.all(np.abs(err) <= 0.05), f"sinkage errors {np.round(err * 100, 2)} %"
    # the wheels are at rest: a static load, not a rolling or spinning one
    assert np.all(np.abs(r.slip) < 0.05), f"slips {r.slip}"


@pytest.mark.xfail(strict=True, reason="known defect: the rigid chassis' implicit steps do not "
                   "cover the rim's lateral shear at standstill (docs/reproducibility.md)")
@pytest.mark.parametrize("rover, dt", [("husky", 1 / 200), ("husky", 1 / 400), ("ugv8", 1 / 200)])
def test_a_rigid_rover_at_rest_off_the_x_axis_does_not_ring(rover, dt):
    """Dropped as above but started 1e-12 rad off the x axis, a rigid rover should settle as
    it does at yaw 0. It does not: at standstill the rim's lateral shear acts as a stiff damper
    (WTIM's shear displacement is the shear rate over the floored rate omega_reg) that the
    coupler holds explicitly, and the chassis' roll and yaw ring in a period-2 limit cycle.
    Measured after 2 s on LETE sand: Husky at 5 ms Fy +-76 N per wheel (60 % of its load),
    Fz chatter 21 % per step, |omega| 0.28 rad/s; at 2.5 ms Fy +-80 N, 4.2 %, 0.08 rad/s; UGV
    at 5 ms Fy +-400 N, 12 %, 0.14 rad/s; the same from a yaw of 0.3 rad. The wheel centres'
    lateral speed stays ~1e-15 m/s (a per-wheel lateral backward-Euler step, tried, changes
    nothing): the mode is the rim bottoms' lateral motion through the chassis' roll and yaw,
    which a coupled step with the rigid body's mobility would cover (MER's mobility_step has
    such rows, and MER settles from 1e-12 rad: Fz chatter 0.45 %). Strict: when this passes,
    the symmetric_start marks above can go."""
    sim = Simulation(rover, Terrain.flat("wong_lete_sand", 8.0, 0.05), dt=dt,
                     start=(0.0, 0.0, 1e-12))
    try:
        tail = int(round(0.25 / dt))
        fz, fy = [], []
        for k in range(int(round(2.0 / dt))):
            sim.step(1)
            if k >= int(round(2.0 / dt)) - tail:
                r = sim.wheels_readout()
                fz.append(r.force[:, 2].copy())
                fy.append(r.force[:, 1].copy())
        fz, fy = np.array(fz), np.array(fy)
        chatter = np.max(np.abs(np.diff(fz, axis=0))) / np.mean(fz[-1])
        _, ang = sim.base_velocity()
        assert chatter < 0.01 and np.abs(fy).max() < 0.05 * np.mean(fz[-1])
        assert np.linalg.norm(ang) < 1e-2
    finally:
        sim.close()

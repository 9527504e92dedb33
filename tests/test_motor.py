"""Physics of the DC motor + gearbox bank and the power/energy accumulator (wtim_gym.sim)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wtim_gym.sim.motor import (
    MotorBank,
    MotorParams,
    SpeedLoopGains,
    magmotor_s28_like,
    motor_params_from_mapping,
    speed_loop_from_mapping,
)
from wtim_gym.sim.power import PowerMeter

RPM = 2.0 * math.pi / 60.0


def husky_motor(**kw) -> MotorParams:
    base = dict(gear_ratio=28.0, efficiency=0.8, I_max=15.0)
    base.update(kw)
    return magmotor_s28_like(**base)


# ------------------------------------------------------------------------------ datasheet figures
def test_magmotor_preset_matches_datasheet():
    m = magmotor_s28_like()
    assert m.k_t == 0.11 and m.R == 0.32 and m.V_max == 24.0
    assert m.stall_torque == pytest.approx(8.25)                 # datasheet ~8.2 N m
    assert m.no_load_speed / RPM == pytest.approx(2087.0, rel=3e-3)
    assert m.k_e == m.k_t


# ----------------------------------------------------------------------- torque-speed line
@pytest.mark.parametrize("eta", [1.0, 0.8, 0.55])
def test_steady_state_torque_speed_line(eta):
    p = husky_motor(efficiency=eta, I_max=math.inf)
    v = p.V_max
    stall = p.k_t * v / p.R * p.gear_ratio * eta
    w_nl = v / (p.k_e * p.gear_ratio)
    assert p.stall_torque == pytest.approx(stall, rel=1e-12)
    assert p.no_load_speed == pytest.approx(w_nl, rel=1e-12)
    w = np.linspace(0.0, w_nl, 9)                 # one motor per operating point
    bank = MotorBank(p, w.size)
    tau = bank.step_voltage(np.full(w.size, v), w).copy()
    np.testing.assert_allclose(tau, stall * (1.0 - w / w_nl), rtol=1e-12, atol=1e-9)
    assert tau[0] == pytest.approx(stall, rel=1e-12)
    assert tau[-1] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(bank.steady_state_torque(v, w), tau, rtol=1e-12, atol=1e-9)
    # half voltage: half the stall torque and half the no-load speed
    tau_half = bank.step_voltage(np.full(w.size, v / 2), w / 2)
    np.testing.assert_allclose(tau_half, 0.5 * stall * (1.0 - w / w_nl), rtol=1e-12, atol=1e-9)


def test_friction_reduces_torque_and_no_load_speed():
    b, tc = 1e-4, 0.05
    p = husky_motor(I_max=math.inf, viscous=b, coulomb=tc, omega_eps=1e-3)
    bank = MotorBank(p, 1)
    w = 3.0
    wm = w * p.gear_ratio
    tau = bank.step_voltage([p.V_max], [w])[0]
    ts = p.k_t * (p.V_max - p.k_e * wm) / p.R - b * wm - tc
    assert tau == pytest.approx(ts * p.gear_ratio * p.efficiency, rel=1e-12)


# ----------------------------------------------------------------------------- PI speed loop
def _simulate(bank: MotorBank, cmd, load, J, dt=1e-3, t_end=3.0, c_visc=0.0, w0=None):
    """Integrate J dw/dt = tau_motor - load - c w (semi-implicit Euler on each wheel)."""
    n = bank.n
    w = np.zeros(n) if w0 is None else np.array(w0, dtype=float)
    cmd = np.broadcast_to(np.asarray(cmd, dtype=float), (n,))
    peak_current = np.zeros(n)
    for _ in range(int(round(t_end / dt))):
        tau = bank.step_speed(cmd, w, dt)
        peak_current = np.maximum(peak_current, np.abs(bank.current))
        w = w + dt * (tau - load - c_visc * w) / J
    return w, peak_current


def test_speed_loop_reaches_command_without_and_with_load():
    p = husky_motor()
    gains = SpeedLoopGains(kp=3.0, ki=30.0)
    bank = MotorBank(p, 3, gains)
    J = np.array([0.2, 0.5, 0.5])                       # wheel + reflected rotor + vehicle share
    load = np.array([0.0, 10.0, 25.0])                  # N m at the wheel
    cmd = np.array([6.0, 6.0, 4.0])
    w, peak = _simulate(bank, cmd, load, J, c_visc=0.5)
    np.testing.assert_allclose(w, cmd, rtol=1e-3)
    # the integrator carries the load: the steady voltage exceeds the back-EMF by I R
    i_steady = (load + 0.5 * cmd) / (p.k_t * p.gear_ratio * p.efficiency)
    np.testing.assert_allclose(bank.current, i_steady, rtol=2e-3, atol=1e-3)
    assert np.all(peak <= p.I_max * (1 + 1e-12))
    assert not bank.saturated.any()


def test_speed_loop_saturates_and_recovers_without_windup():
    # ask for more than the no-load speed: the voltage limit binds, then a reachable command is
    # tracked without overshoot caused by a wound-up integrator.
    p = husky_motor()
    bank = MotorBank(p, 1, SpeedLoopGains(kp=3.0, ki=30.0))
    J, dt = 0.3, 1e-3
    w, _ = _simulate(bank, 20.0, 0.0, J, dt=dt, t_end=2.0)
    assert bank.saturated.all()
    assert bank.voltage[0] == pytest.approx(p.V_max)
    assert w[0] == pytest.approx(p.no_load_speed, rel=1e-3)
    # tracking anti-windup: the PI output (feed-forward + kp e + integrator) equals the applied
    # voltage up to the last integral increment, so nothing winds up while saturated
    e = 20.0 - w[0]
    v_pi = p.k_e * p.gear_ratio * 20.0 + 3.0 * e + bank.integrator[0]
    assert abs(v_pi - p.V_max) <= 30.0 * abs(e) * dt + 3.0 * abs(e) * 1e-2
    ws = []
    wv = w.copy()
    for _ in range(3000):
        tau = bank.step_speed([5.0], wv, dt)
        wv = wv + dt * tau / J
        ws.append(wv[0])
    assert ws[-1] == pytest.approx(5.0, rel=1e-3)
    assert min(ws) > 5.0 * 0.9                            # no deep undershoot from windup


def test_speed_loop_tracks_reverse_and_braking():
    p = husky_motor()
    bank = MotorBank(p, 2, SpeedLoopGains(kp=3.0, ki=30.0))
    w, _ = _simulate(bank, [-5.0, 0.0], 0.0, 0.3, w0=[5.0, 5.0], t_end=3.0)
    np.testing.assert_allclose(w, [-5.0, 0.0], atol=5e-3)


def test_torque_slope_and_stability_bound():
    p = husky_motor()
    bank = MotorBank(p, 1, SpeedLoopGains(kp=3.0, ki=0.0))
    bank.step_speed([5.0], [4.9], 1e-3)                   # unsaturated
    assert not bank.saturated.any()
    expected = -(p.k_e * p.gear_ratio + 3.0) * p.k_t / p.R * p.gear_ratio * p.efficiency
    assert bank.torque_slope[0] == pytest.approx(expected, rel=1e-12)
    # numerical derivative of the (proportional-only) law
    h = 1e-6
    t1 = bank.copy_params().step_speed([5.0], [4.9 + h], 1e-3)[0]
    t0 = bank.copy_params().step_speed([5.0], [4.9 - h], 1e-3)[0]
    assert (t1 - t0) / (2 * h) == pytest.approx(expected, rel=1e-6)
    J = 0.036 + p.reflected_inertia
    d_drive, d_back = bank.damping("speed")
    assert d_drive[0] == pytest.approx(-expected, rel=1e-12)
    assert d_back[0] == pytest.approx(-expected / p.efficiency ** 2, rel=1e-12)
    assert bank.max_stable_dt(J)[0] == pytest.approx(J * (1 / d_drive[0] + 1 / d_back[0]))
    lossless = MotorBank(husky_motor(efficiency=1.0), 1, SpeedLoopGains(kp=3.0, ki=0.0))
    assert lossless.max_stable_dt(J)[0] == pytest.approx(2 * J / lossless.damping()[0][0])
    assert np.isinf(bank.max_stable_dt(J, mode="torque")[0])
    # on the current limit the torque does not depend on speed
    bank.step_torque([1e4], [1.0])
    assert bank.torque_slope[0] == 0.0
    bank.step_speed([1e3], [1.0], 1e-3)
    assert bank.saturated[0] and bank.torque_slope[0] == 0.0


@pytest.mark.parametrize(("eta", "kp"), [(0.85, 1.0), (0.85, 2.0), (0.6, 40.0), (1.0, 3.0),
                                         (0.3, 5.0)])
def test_max_stable_dt_separates_stable_from_unstable_free_wheel(eta, kp):
    """A free wheel (no load) driven by the speed loop, torque held over each step: just below
    the bound it settles on the command, just above it diverges into a limit cycle."""
    p = magmotor_s28_like(gear_ratio=20.0, efficiency=eta, I_max=math.inf, V_max=1e3)
    J = 0.4
    bound = MotorBank(p, 1, SpeedLoopGains(kp, 0.0)).max_stable_dt(J)[0]
    for factor, stable in ((0.97, True), (1.03, False)):
        bank = MotorBank(p, 1, SpeedLoopGains(kp, 0.0))
        dt = factor * bound
        w = np.array([4.0 * 1.001])                 # a small perturbation of the set point
        for _ in range(3000):
            w = w + dt * bank.step_speed([4.0], w, dt) / J
            if abs(w[0] - 4.0) > 1e3:               # diverged
                break
        assert (abs(w[0] - 4.0) < 1e-6) == stable, (factor, w[0])


# ----------------------------------------------------------------------------- current limit
def test_current_limit_honoured_in_every_mode():
    p = husky_motor()
    n = 5
    bank = MotorBank(p, n, SpeedLoopGains(kp=50.0, ki=500.0))
    w = np.array([0.0, 1.0, -1.0, 3.0, -6.0])
    bank.step_speed(np.array([8.0, -8.0, 8.0, -7.0, 7.0]), w, 1e-3)
    assert np.all(np.abs(bank.current) <= p.I_max * (1 + 1e-12))
    np.testing.assert_allclose(np.abs(bank.current), p.I_max, rtol=1e-12)
    assert bank.saturated.all()
    bank.step_torque(np.array([1e3, -1e3, 1e3, -1e3, 1e3]), w)
    np.testing.assert_allclose(np.abs(bank.current), p.I_max, rtol=1e-12)
    bank.step_current(np.array([40.0, -40.0, 40.0, -40.0, 40.0]), w)
    np.testing.assert_allclose(np.abs(bank.current), p.I_max, rtol=1e-12)
    assert np.all(np.abs(bank.voltage) <= p.V_max)


def test_current_command_limited_by_voltage_at_speed():
    p = husky_motor()
    bank = MotorBank(p, 1)
    w = 0.95 * p.no_load_speed                   # back-EMF 22.8 V: only 1.2 V of headroom
    bank.step_current([p.I_max], [w])
    emf = p.k_e * p.gear_ratio * w
    assert bank.voltage[0] == pytest.approx(p.V_max)
    assert bank.current[0] == pytest.approx((p.V_max - emf) / p.R, rel=1e-12)
    assert bank.current[0] < p.I_max
    assert bank.saturated[0]


def test_torque_command_delivered_exactly_inside_limits():
    p = husky_motor(viscous=2e-4, coulomb=0.02, omega_eps=0.5)
    bank = MotorBank(p, 4)
    w = np.array([2.0, 2.0, -2.0, 0.0])
    tau_cmd = np.array([20.0, -20.0, 20.0, -5.0])      # drive, brake, brake, stall
    tau = bank.step_torque(tau_cmd, w)
    np.testing.assert_allclose(tau, tau_cmd, rtol=1e-12, atol=1e-12)
    assert not bank.saturated.any()
    assert np.all(bank.torque_slope == 0.0)


def test_overspeed_flag_when_back_emf_exceeds_supply():
    p = husky_motor()
    bank = MotorBank(p, 1)
    w = 1.5 * p.no_load_speed                      # terrain drives the wheel downhill
    bank.step_current([0.0], [w])
    emf = p.k_e * p.gear_ratio * w
    assert bank.voltage[0] == pytest.approx(p.V_max)
    assert bank.current[0] == pytest.approx((p.V_max - emf) / p.R)
    assert bank.overspeed[0] and bank.current[0] < -p.I_max
    assert bank.power[0] < 0.0                      # flyback current charges the bus


# ----------------------------------------------------------------------------- energy balance
def test_energy_balance_every_mode():
    rng = np.random.default_rng(7)
    p = husky_motor(viscous=1e-4, coulomb=0.03)
    n = 64
    bank = MotorBank(p, n, SpeedLoopGains(kp=3.0, ki=30.0))
    for step in range(4):
        w = rng.uniform(-12.0, 12.0, n)
        cmd = rng.uniform(-80.0, 80.0, n)
        if step == 0:
            bank.step_voltage(rng.uniform(-30, 30, n), w)
        elif step == 1:
            bank.step_current(rng.uniform(-30, 30, n), w)
        elif step == 2:
            bank.step_torque(cmd, w)
        else:
            bank.step_speed(rng.uniform(-9, 9, n), w, 1e-3)
        i, v = bank.current, bank.voltage
        wm = bank.omega_motor
        np.testing.assert_allclose(bank.power, v * i, rtol=0, atol=1e-12)
        np.testing.assert_allclose(bank.power, i * i * p.R + p.k_e * wm * i, rtol=0, atol=1e-9)
        # mechanical side: wheel power never exceeds what the shaft delivers (losses >= 0)
        shaft = p.k_t * i - p.viscous * wm - p.coulomb * np.clip(wm / p.omega_eps, -1, 1)
        p_shaft = shaft * wm
        p_wheel = bank.torque * w
        drive = p_shaft >= 0
        np.testing.assert_allclose(p_wheel[drive], p.efficiency * p_shaft[drive], rtol=1e-12,
                                   atol=1e-9)
        np.testing.assert_allclose(p.efficiency * p_wheel[~drive], p_shaft[~drive], rtol=1e-12,
                                   atol=1e-9)


# --------------------------------------------------------------------- gearbox efficiency sign
def test_gearbox_efficiency_direction():
    p = husky_motor(I_max=math.inf)
    bank = MotorBank(p, 4)
    i_cmd = np.array([5.0, 5.0, 5.0, -5.0])
    w = np.array([1.0, 0.0, -1.0, 1.0])            # drive, stall, back-driven, back-driven
    tau = bank.step_current(i_cmd, w)
    k = p.k_t * p.gear_ratio
    eta = p.efficiency
    np.testing.assert_allclose(tau, [k * 5 * eta, k * 5 * eta, k * 5 / eta, -k * 5 / eta],
                               rtol=1e-12)
    # braking a forward-rolling wheel: the wheel sees more torque than N tau_m (gear losses add)
    assert abs(tau[3]) > k * 5


# ----------------------------------------------------------------------- power and regeneration
def test_regeneration_credited_only_when_enabled():
    p = husky_motor()
    bank = MotorBank(p, 2)
    w = np.array([5.0, 5.0])
    bank.step_torque(np.array([20.0, -20.0]), w)   # wheel 0 drives, wheel 1 brakes
    assert bank.power[0] > 0.0 > bank.power[1]
    pm = PowerMeter(2, mass=50.0, hotel_power=0.0, regen_efficiency=1.0)
    dt = 0.01
    for _ in range(100):
        pm.update(bank.power, dt, distance=0.01)
    e_drive = bank.power[0] * 1.0
    e_brake = bank.power[1] * 1.0
    assert pm.propulsion_energy() == pytest.approx(e_drive, rel=1e-12)
    assert pm.propulsion_energy(regen=True) == pytest.approx(e_drive + e_brake, rel=1e-12)
    np.testing.assert_allclose(pm.motor_energy, [e_drive, 0.0], rtol=1e-12)
    np.testing.assert_allclose(pm.motor_energy_returned, [0.0, e_brake], rtol=1e-12)
    assert pm.power == pytest.approx(bank.power[0])
    assert pm.power_regen == pytest.approx(bank.power.sum())
    half = PowerMeter(2, mass=50.0, regen_efficiency=0.5)
    half.update(bank.power, 1.0, 1.0)
    assert half.propulsion_energy(True) == pytest.approx(bank.power[0] + 0.5 * bank.power[1])
    # all regenerating: no energy drawn without regeneration, negative with it
    bank.step_torque(np.array([-20.0, -20.0]), w)
    only_regen = PowerMeter(2, mass=50.0)
    only_regen.update(bank.power, 1.0, 1.0)
    assert only_regen.propulsion_energy() == 0.0
    assert only_regen.propulsion_energy(True) < 0.0


def test_power_meter_energy_distance_cost_of_transport():
    pm = PowerMeter(4, mass=50.0, hotel_power=40.0, gravity=9.81)
    dt = 0.001
    power = np.array([30.0, 30.0, 20.0, 20.0])
    for _ in range(2000):                            # 2 s at 1.0 m/s, climbing 0.1 m/s
        pm.update(power, dt, distance=1.0 * dt, dz=0.1 * dt)
        pm.update(np.zeros(4), dt, distance=0.0, dz=-0.05 * dt)   # descending parts ignored
    assert pm.time == pytest.approx(4.0)
    assert pm.distance == pytest.approx(2.0)
    assert pm.ascent == pytest.approx(0.2)
    assert pm.propulsion_energy() == pytest.approx(200.0)
    assert pm.hotel_energy == pytest.approx(160.0)
    assert pm.total_energy() == pytest.approx(360.0)
    assert pm.energy_per_metre() == pytest.approx(100.0)
    assert pm.energy_per_metre(include_hotel=True) == pytest.approx(180.0)
    assert pm.cost_of_transport() == pytest.approx(200.0 / (50.0 * 9.81 * 2.0))
    assert pm.cost_of_transport(include_hotel=True) == pytest.approx(360.0 / (50 * 9.81 * 2))
    assert pm.energy_per_metre_climbed() == pytest.approx(1000.0)
    assert pm.battery_power() == pytest.approx(40.0)
    s = pm.summary()
    assert s["cost_of_transport"] == pytest.approx(pm.cost_of_transport())
    pm.reset()
    assert pm.total_energy() == 0.0 and pm.distance == 0.0 and pm.time == 0.0
    assert math.isnan(pm.cost_of_transport())
    pm.update(power, 1.0, 0.0)
    assert pm.energy_per_metre() == math.inf


def test_power_meter_with_motor_bank_end_to_end():
    """A driven wheel on a plant: energy from the meter equals the integral of V I."""
    p = husky_motor()
    bank = MotorBank(p, 4, SpeedLoopGains(3.0, 30.0))
    pm = PowerMeter(4, mass=50.0, hotel_power=40.0)
    J, dt, r = 0.5, 1e-3, 0.1651
    w = np.zeros(4)
    e = 0.0
    for _ in range(2000):
        tau = bank.step_speed(6.0, w, dt)
        e += float(np.sum(np.maximum(bank.voltage * bank.current, 0.0))) * dt
        pm.update(bank.power, dt, distance=float(np.mean(w)) * r * dt)
        w = w + dt * (tau - 10.0) / J
    assert pm.propulsion_energy() == pytest.approx(e, rel=1e-12)
    assert pm.distance > 1.5
    assert 0.0 < pm.cost_of_transport() < 10.0


def test_power_meter_add_energy_equals_stepwise_updates():
    """Energies integrated elsewhere (the C motor model, step by step) add up as update()'s."""
    rng = np.random.default_rng(7)
    powers = rng.uniform(-20.0, 60.0, (50, 3))
    dt = 0.005
    stepwise = PowerMeter(3, mass=50.0, hotel_power=10.0, regen_efficiency=0.6)
    bulk = PowerMeter(3, mass=50.0, hotel_power=10.0, regen_efficiency=0.6)
    for p in powers:
        stepwise.update(p, dt, distance=0.002, dz=0.001)
    drawn = np.maximum(powers, 0.0).sum(axis=0) * dt
    returned = np.minimum(powers, 0.0).sum(axis=0) * dt
    bulk.add_energy(drawn.tolist(), returned, 50 * dt, 0.1, 0.05, power=powers[-1])
    assert bulk.propulsion_energy() == pytest.approx(stepwise.propulsion_energy(), rel=1e-12)
    assert bulk.propulsion_energy(True) == pytest.approx(stepwise.propulsion_energy(True),
                                                         rel=1e-12)
    assert (bulk.time, bulk.distance, bulk.ascent) == pytest.approx((0.25, 0.1, 0.05))
    assert bulk.hotel_energy == pytest.approx(stepwise.hotel_energy)
    # power: the last step's (as update's), or the interval's mean without one
    assert bulk.power == pytest.approx(stepwise.power)
    assert bulk.power_regen == pytest.approx(stepwise.power_regen)
    mean = PowerMeter(3, mass=50.0, regen_efficiency=0.5)
    mean.add_energy([1.0, 2.0, 0.0], [0.0, 0.0, -0.5], 2.0)
    assert mean.power == 1.5 and mean.power_regen == 1.5 - 0.5 * 0.25
    assert isinstance(mean.power, float)
    idle = PowerMeter(2, mass=50.0)
    idle.add_energy([0.0, 0.0], [0.0, 0.0], 1.0, power=np.zeros(2))
    assert type(idle.power) is float and type(idle.power_regen) is float


def test_power_meter_counts_other_actuators_as_propulsion_drawn_only():
    pm = PowerMeter(2, mass=50.0, hotel_power=5.0, regen_efficiency=0.5)
    pm.add_energy([1.0, 2.0], [-1.0, 0.0], 1.0, 1.0, power=[3.0, -2.0], actuators=(4.0, 6.0))
    assert pm.actuator_energy == 4.0
    assert pm.propulsion_energy() == 3.0 + 4.0
    assert pm.propulsion_energy(True) == 3.0 - 0.5 + 4.0  # nothing of the actuators returned
    assert pm.power == 3.0 + 6.0 and pm.power_regen == 9.0 - 0.5 * 2.0
    assert pm.summary()["actuator_energy"] == 4.0
    assert pm.energy_per_metre() == 7.0
    for bad in ((-1.0, 0.0), (1.0, math.nan), (1.0,), "ab", 3.0):
        with pytest.raises(ValueError, match="actuators"):
            pm.add_energy([0.0, 0.0], [0.0, 0.0], 1.0, actuators=bad)
    assert (pm.actuator_energy, pm.time) == (4.0, 1.0)  # a rejected interval changes nothing
    pm.reset()
    assert pm.actuator_energy == 0.0 and pm.propulsion_energy() == 0.0


@pytest.mark.parametrize(("drawn", "returned", "dt", "words"), [
    ([1.0, -0.1], [0.0, 0.0], 1.0, ">= 0"),
    ([1.0, 0.0], [0.1, 0.0], 1.0, "<= 0"),
    ([math.nan, 0.0], [0.0, 0.0], 1.0, "finite"),
    ([1.0, 0.0], [0.0, -math.inf], 1.0, "finite"),
    ([1.0, 0.0, 0.0], [0.0, 0.0], 1.0, "shape|2 entries"),
    ([1.0], [0.0], 1.0, "shape|2 entries"),  # would broadcast over both motors
    ([1.0, 0.0], [0.0, 0.0], 0.0, "dt"),
])
@pytest.mark.parametrize("method", ["add_energy", "add_energy_floats"])
def test_power_meter_add_energy_rejects_bad_input_and_keeps_state(drawn, returned, dt, words,
                                                                  method):
    pm = PowerMeter(2, mass=50.0, hotel_power=5.0)
    pm.add_energy([1.0, 2.0], [-0.5, 0.0], 1.0, 1.0)
    before = (pm.propulsion_energy(True), pm.time, pm.distance, pm.hotel_energy, pm.power)
    with pytest.raises(ValueError, match=words):
        if method == "add_energy":
            pm.add_energy(drawn, returned, dt)
        else:
            pm.add_energy_floats(drawn, returned, dt, 0.0, 0.0, None)
    assert (pm.propulsion_energy(True), pm.time, pm.distance, pm.hotel_energy,
            pm.power) == before


def test_power_meter_add_energy_floats_is_add_energy_without_conversions():
    """The floats' path (the simulation's readout) books exactly what add_energy books."""
    a, b = (PowerMeter(3, mass=50.0, hotel_power=10.0, regen_efficiency=0.6) for _ in range(2))
    for k in range(3):
        drawn, returned, power = [0.1 * k, 0.2, 0.3], [0.0, -0.05 * k, 0.0], [3.0, -1.0, 2.5]
        a.add_energy(np.array(drawn), np.array(returned), 0.05, 0.01, 0.002, power=power,
                     actuators=(0.5, 1.0))
        b.add_energy_floats(drawn, returned, 0.05, 0.01, 0.002, power, (0.5, 1.0))
    assert a.summary() == b.summary()
    assert (a.power, a.power_regen) == (b.power, b.power_regen)
    assert np.array_equal(a.motor_energy, b.motor_energy)
    assert np.array_equal(a.motor_energy_returned, b.motor_energy_returned)
    with pytest.raises(ValueError, match="power must each have 3 entries"):
        b.add_energy_floats([0.0] * 3, [0.0] * 3, 0.05, 0.0, 0.0, [1.0])


# ------------------------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("field", "value"),
    [("k_t", 0.0), ("k_t", -1.0), ("k_t", math.nan), ("R", 0.0), ("gear_ratio", 0.0),
     ("efficiency", 0.0), ("efficiency", 1.2), ("V_max", -24.0), ("I_max", 0.0),
     ("I_max", math.nan), ("viscous", -1e-3), ("coulomb", -0.1), ("omega_eps", 0.0),
     ("rotor_inertia", -1.0), ("k_t", math.inf)],
)
def test_invalid_motor_params_raise_naming_the_field(field, value):
    kw = dict(k_t=0.11, R=0.32, gear_ratio=28.0, efficiency=0.8, V_max=24.0, I_max=15.0)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        MotorParams(**kw)


@pytest.mark.parametrize(("field", "value"), [("kp", -1.0), ("ki", math.nan), ("k_aw", 1.5)])
def test_invalid_speed_loop_raises(field, value):
    kw = dict(kp=1.0, ki=1.0)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        SpeedLoopGains(**kw)


def test_invalid_commands_and_sizes_raise():
    bank = MotorBank(husky_motor(), 2)
    with pytest.raises(ValueError, match="omega_cmd"):
        bank.step_speed([math.nan, 1.0], [0.0, 0.0], 1e-3)
    with pytest.raises(ValueError, match="omega_wheel"):
        bank.step_torque([1.0, 1.0], [math.inf, 0.0])
    with pytest.raises(ValueError, match="shape"):
        bank.step_current([1.0, 2.0, 3.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="dt"):
        bank.step_speed([1.0, 1.0], [0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="n"):
        MotorBank(husky_motor())
    assert np.all(np.isfinite(bank.integrator))
    pm = PowerMeter(2, mass=1.0)
    with pytest.raises(ValueError, match="finite"):
        pm.update([math.nan, 0.0], 0.1)
    with pytest.raises(ValueError, match="mass"):
        PowerMeter(2, mass=0.0)
    with pytest.raises(ValueError, match="regen_efficiency"):
        PowerMeter(2, mass=1.0, regen_efficiency=2.0)


def test_motor_mapping_loader():
    m = motor_params_from_mapping({"preset": "magmotor_s28_like", "gear_ratio": 28,
                                   "efficiency": 0.8, "I_max": "15"})
    assert m.gear_ratio == 28.0 and m.I_max == 15.0 and m.k_t == 0.11
    with pytest.raises(ValueError, match="motor.torque_const"):
        motor_params_from_mapping({"preset": "magmotor_s28_like", "torque_const": 1.0})
    with pytest.raises(ValueError, match="motor.preset"):
        motor_params_from_mapping({"preset": "nope"})
    with pytest.raises(ValueError, match="efficiency"):
        motor_params_from_mapping({"preset": "magmotor_s28_like", "efficiency": 1.5})
    with pytest.raises(ValueError, match="motor"):
        motor_params_from_mapping({"k_t": 0.1})              # required fields missing
    g = speed_loop_from_mapping({"kp": 2, "ki": 20})
    assert g.kp == 2.0 and g.feedforward is True
    with pytest.raises(ValueError, match="speed_loop.kd"):
        speed_loop_from_mapping({"kp": 1, "ki": 1, "kd": 3})


def test_reset_clears_integrators():
    bank = MotorBank(husky_motor(), 2, SpeedLoopGains(3.0, 30.0))
    for _ in range(10):
        bank.step_speed([5.0, -5.0], [0.0, 0.0], 1e-3)
    assert np.any(bank.integrator != 0.0)
    bank.reset()
    assert np.all(bank.integrator == 0.0) and np.all(bank.torque == 0.0)


def test_bank_accepts_per_motor_parameters():
    a, b = husky_motor(), husky_motor(gear_ratio=40.0, efficiency=0.7)
    bank = MotorBank([a, b])
    assert bank.n == 2
    np.testing.assert_allclose(bank.stall_torque, [a.stall_torque, b.stall_torque], rtol=1e-12)
    np.testing.assert_allclose(bank.no_load_speed, [a.no_load_speed, b.no_load_speed])
    np.testing.assert_allclose(bank.reflected_inertia, [a.reflected_inertia, b.reflected_inertia])


# ------------------------------------------------------- one model: libwtim's, through MotorModel
def test_bank_steps_libwtims_model_and_names_bad_params():
    """MotorBank steps libwtim's model (wtim_motor.h): a MotorModel built from the bank's
    parameters gives the same outputs bit for bit; a bad field is refused by name."""
    from wtim_gym import _wtim_sim

    bank = MotorBank(husky_motor(), 3, SpeedLoopGains(3.0, 30.0))
    model = _wtim_sim.MotorModel(bank.wtim_params())
    state = np.zeros((3, len(_wtim_sim.MOTOR_STATE_FIELDS)))
    w = np.array([0.0, 2.0, -1.0])
    for _ in range(5):
        bank.step_speed([5.0, 1.0, -2.0], w, 1e-3)
        model.step(0, np.array([5.0, 1.0, -2.0]), w, 1e-3, np.zeros(3), state)
    np.testing.assert_array_equal(bank.torque, state[:, 1])
    np.testing.assert_array_equal(bank.integrator, state[:, 0])
    assert set(bank.wtim_params()[0]) == set(_wtim_sim.MOTOR_PARAM_FIELDS)
    bad = bank.wtim_params()
    bad[1]["eta"] = 1.5
    with pytest.raises(ValueError, match=r"params\[1\].*motor\.eta = 1\.5.*\(0, 1\]"):
        _wtim_sim.MotorModel(bad)
    del bad[1]["eta"]
    with pytest.raises(ValueError, match=r"params\[1\] has no field 'eta'"):
        _wtim_sim.MotorModel(bad)


def test_refused_step_leaves_the_state_unchanged():
    from wtim_gym import _wtim_sim

    model = _wtim_sim.MotorModel(MotorBank(husky_motor(), 2).wtim_params())
    state = np.zeros((2, len(_wtim_sim.MOTOR_STATE_FIELDS)))
    model.step(0, np.array([1.0, 1.0]), np.zeros(2), 1e-3, np.zeros(2), state)
    keep = state.copy()
    with pytest.raises(ValueError, match="motor 1: cmd = nan"):
        model.step(0, np.array([1.0, np.nan]), np.zeros(2), 1e-3, np.zeros(2), state)
    with pytest.raises(ValueError, match="dt = 0 is invalid"):
        model.step(0, np.ones(2), np.zeros(2), 0.0, np.zeros(2), state)
    with pytest.raises(ValueError, match="mode = 9 is invalid"):
        model.step(9, np.ones(2), np.zeros(2), 1e-3, np.zeros(2), state)
    with pytest.raises(ValueError, match="state must be"):
        model.step(0, np.ones(2), np.zeros(2), 1e-3, np.zeros(2), np.zeros((2, 3)))
    np.testing.assert_array_equal(state, keep)


def test_semi_implicit_step_is_backward_euler_on_the_wheel():
    """With a wheel inertia the model steps J dw = dt (tau_u + tau_ext - D dw): the returned
    torque makes the wheel's speed change equal to that backward-Euler step, so a stiff speed
    loop holds its command at a step 20x its explicit stability limit."""
    from wtim_gym import _wtim_sim

    p, gains, J = husky_motor(I_max=math.inf), SpeedLoopGains(kp=20.0, ki=0.0), 0.05
    bank = MotorBank(p, 1, gains)
    dt = 20.0 * float(bank.max_stable_dt(J)[0])
    model = _wtim_sim.MotorModel(bank.wtim_params(J))
    state = np.zeros((1, len(_wtim_sim.MOTOR_STATE_FIELDS)))
    w, load = 0.3, -2.0                       # command 0.4 rad/s, inside the linear range
    for _ in range(200):
        model.step(0, np.array([0.4]), np.array([w]), dt, np.array([load]), state)
        w += dt * (state[0, 1] + load) / J
    # proportional-only loop: the load leaves a steady error, load / D (D at the wheel)
    d_drive = float(bank.damping("speed")[0][0])
    assert w == pytest.approx(0.4 + load / d_drive, rel=1e-6)

r"""The DC motor + gearbox of each driven wheel: parameters, presets and :class:`MotorBank`.

The model is libwtim's, ``wtim_motor.h`` (``wtim_motor_step``): one implementation in C, which
the simulation steps at the physics rate (``Coupler.drive``, with the wheel's inertia for the
semi-implicit step) and which :class:`MotorBank` steps for ``n`` motors at once from Python
(explicit: no wheel inertia). This module validates the parameters (:class:`MotorParams`,
:class:`SpeedLoopGains`, presets, YAML mappings), hands them to the C model as named fields
(:meth:`MotorBank.wtim_params`), and gives the analytic helpers (stall torque, damping, stable
step) that size a drive.

Model (per motor; SI units, wheel side quantities carry the subscript w)
------------------------------------------------------------------------
* Gearbox: ratio ``N`` (motor turns per wheel turn), efficiency ``eta`` in (0, 1].
  Motor speed ``omega_m = N * omega_w``.
* Electrical (quasi-static, inductance neglected)::

      V = R I + k_e omega_m,        k_e = k_t   (SI: V s/rad = N m/A)

  The electrical time constant L/R of wheel motors is 0.1-2 ms (for example about 0.3 ms for a
  brushed motor with R = 0.32 ohm and L of order 0.1 mH); at physics steps dt >= 1 ms the current
  settles within one step, so the current follows the voltage instantaneously. A PWM drive is
  modelled by its mean voltage.
* Motor shaft torque after motor friction (viscous ``b`` and Coulomb ``tau_c``, both on the motor
  side; the Coulomb sign is smoothed linearly over ``|omega_m| < omega_eps``)::

      tau_s = k_t I - b omega_m - tau_c sat(omega_m / omega_eps)

* Gearbox losses on the torque, in the direction of power flow::

      tau_w = N eta tau_s     when the motor drives the wheel  (tau_s omega_m >= 0, stall included)
      tau_w = N tau_s / eta   when the wheel back-drives the motor (tau_s omega_m < 0)

  so the wheel always gets less mechanical power than the motor delivers, and the motor gets less
  than the wheel delivers when braking/regenerating.
* Electrical power drawn from the bus, per motor: ``P = V I = I^2 R + k_e omega_m I`` (exact in the
  model); negative P is power returned to the bus (regeneration), see :mod:`wtim_gym.sim.power`.

Limits
------
* Voltage: ``|V| <= V_max`` (bus voltage).
* Current: the driver chooses V inside the window that keeps ``|I| <= I_max``,
  ``V in [k_e omega_m - R I_max, k_e omega_m + R I_max] ∩ [-V_max, V_max]``. When the window is
  empty (the wheel is over-sped by the terrain so that ``|k_e omega_m| > V_max + R I_max``) the
  voltage stays at the bound nearest to the back-EMF and the current, set by the electrical law,
  exceeds I_max (the H-bridge's flyback diodes conduct): ``saturated`` and ``overspeed`` flag it.

Commands
--------
* :meth:`MotorBank.step_speed`: wheel speed command through an inner PI loop on wheel speed that
  produces a voltage (plus back-EMF feed-forward ``k_e N omega_cmd``), then the voltage/current
  limits; tracking anti-windup (the integrator is pulled back by ``k_aw (V_applied - V_pi)``).
* :meth:`MotorBank.step_current`: current command, clipped to ``I_max`` and to what ``V_max``
  allows at the present speed.
* :meth:`MotorBank.step_torque`: wheel torque command, converted to current through the gearbox
  and friction model, then as :meth:`step_current`.
* :meth:`MotorBank.step_voltage`: open-loop voltage (still current-limited).

Every step writes the outputs into the bank's arrays: ``torque`` [N m] (at the wheel, acting on the
wheel about its axle, to be applied by the multibody code), ``current`` [A], ``voltage`` [V],
``power`` [W] (V I), ``omega_motor`` [rad/s], ``saturated`` and ``overspeed`` (bool), and
``torque_slope`` [N m s/rad], the derivative of the wheel torque with respect to wheel speed at
the present operating point (<= 0), for a stable explicit/semi-implicit coupling
(:meth:`MotorBank.max_stable_dt`).

Note on stiffness: the back-EMF damping seen at the wheel, ``k_t k_e N^2 eta / R``, is large for
geared motors; with an explicit coupling a free wheel needs ``dt < J (1/D_d + 1/D_b)``
(:meth:`MotorBank.max_stable_dt`, D_d and D_b the driving and back-driven damping of
:meth:`MotorBank.damping`) with J the wheel's inertia about its axle *including the reflected
rotor inertia* ``J_rotor N^2`` (:attr:`MotorBank.reflected_inertia`), which usually dominates for
high gear ratios. The simulation is not bound by it: it steps each motor semi-implicitly with
its wheel's inertia (``wtimMotor.inertia``; backward Euler on the command law's torque slope and
the soil's), and there a command beyond the limits does not integrate its speed error further
(conditional integration, on top of the tracking anti-windup).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from wtim_gym import _wtim_sim
from wtim_gym.sim.readout import (
    MOTOR_CURRENT,
    MOTOR_FIELDS,
    MOTOR_INTEGRATOR,
    MOTOR_OMEGA,
    MOTOR_POWER,
    MOTOR_SATURATED,
    MOTOR_TORQUE,
    MOTOR_VOLTAGE,
)
from wtim_gym.validation import check_bool, check_real

__all__ = [
    "MOTOR_PRESETS",
    "MotorBank",
    "MotorParams",
    "SpeedLoopGains",
    "magmotor_s28_like",
    "motor_params_from_mapping",
    "speed_loop_from_mapping",
]


def _check(name: str, value: float, lo: float, hi: float, *, lo_open: bool = False,
           hi_open: bool = False, allow_inf: bool = False) -> None:
    """Raise ValueError naming the field unless lo (<|<=) value (<|<=) hi, a real number (not a
    bool) and finite (or infinite, if ``allow_inf``): :func:`wtim_gym.validation.check_real`."""
    check_real(value, name, lo, hi, lo_open=lo_open, hi_open=hi_open, allow_inf=allow_inf)


@dataclass(frozen=True)
class MotorParams:
    """One DC motor with its gearbox (all SI).

    Attributes:
        k_t: torque constant [N m/A], equal to the back-EMF constant k_e [V s/rad]; > 0.
        R: winding (terminal) resistance [ohm]; > 0.
        gear_ratio: N, motor turns per wheel turn [-]; >= 1 is typical, any > 0 accepted.
        efficiency: gearbox efficiency eta [-] in (0, 1], applied on torque in the direction of
            power flow (multiplied when driving, divided when back-driven).
        V_max: supply (bus) voltage limit [V]; > 0.
        I_max: current limit of the driver [A]; > 0 (``math.inf`` for none).
        viscous: motor-side viscous friction b [N m s/rad]; >= 0.
        coulomb: motor-side Coulomb friction torque tau_c [N m]; >= 0.
        omega_eps: motor speed [rad/s] over which the Coulomb friction sign is smoothed; > 0.
        rotor_inertia: rotor (+ first gear stage) inertia J_r [kg m^2]; >= 0. Not used by the
            quasi-static electrical model; the multibody code should add J_r N^2 to the wheel's
            axle inertia (see MotorBank.reflected_inertia).
        name: free text (e.g. the preset it came from).
    """

    k_t: float
    R: float
    gear_ratio: float
    efficiency: float
    V_max: float
    I_max: float
    viscous: float = 0.0
    coulomb: float = 0.0
    omega_eps: float = 1.0
    rotor_inertia: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        _check("k_t", self.k_t, 0.0, math.inf, lo_open=True, hi_open=True)
        _check("R", self.R, 0.0, math.inf, lo_open=True, hi_open=True)
        _check("gear_ratio", self.gear_ratio, 0.0, math.inf, lo_open=True, hi_open=True)
        _check("efficiency", self.efficiency, 0.0, 1.0, lo_open=True)
        _check("V_max", self.V_max, 0.0, math.inf, lo_open=True, hi_open=True)
        _check("I_max", self.I_max, 0.0, math.inf, lo_open=True, allow_inf=True)
        _check("viscous", self.viscous, 0.0, math.inf, hi_open=True)
        _check("coulomb", self.coulomb, 0.0, math.inf, hi_open=True)
        _check("omega_eps", self.omega_eps, 0.0, math.inf, lo_open=True, hi_open=True)
        _check("rotor_inertia", self.rotor_inertia, 0.0, math.inf, hi_open=True)
        if not isinstance(self.name, str):
            raise ValueError(f"name must be text, got {self.name!r}")

    @property
    def k_e(self) -> float:
        """Back-EMF constant [V s/rad] (= k_t in SI)."""
        return self.k_t

    @property
    def stall_torque(self) -> float:
        """Wheel torque at stall with V_max and no current limit [N m]: k_t V_max / R * N * eta."""
        return self.k_t * self.V_max / self.R * self.gear_ratio * self.efficiency

    @property
    def no_load_speed(self) -> float:
        """Wheel speed at V_max without load or friction [rad/s]: V_max / (k_e N)."""
        return self.V_max / (self.k_t * self.gear_ratio)

    @property
    def max_continuous_torque(self) -> float:
        """Wheel torque at the current limit at stall [N m]: k_t I_max N eta (inf if no limit)."""
        return self.k_t * self.I_max * self.gear_ratio * self.efficiency

    @property
    def back_emf_damping(self) -> float:
        """Wheel-side torque slope of the open-loop motor [N m s/rad]: k_t k_e N^2 eta / R."""
        return self.k_t * self.k_t * self.gear_ratio ** 2 * self.efficiency / self.R

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the wheel [kg m^2]: J_r N^2."""
        return self.rotor_inertia * self.gear_ratio ** 2


@dataclass(frozen=True)
class SpeedLoopGains:
    """Gains of the inner PI wheel-speed loop (output: motor voltage).

    Attributes:
        kp: proportional gain [V s/rad] (volts per rad/s of wheel speed error); >= 0.
        ki: integral gain [V/rad] (volts per rad of integrated wheel speed error); >= 0.
        feedforward: add the back-EMF feed-forward k_e N omega_cmd [V] (default True).
        k_aw: tracking anti-windup gain [-] in [0, 1]: each step the integrator is moved by
            k_aw (V_applied - V_pi); 1 makes the integrator track the saturated output exactly.
    """

    kp: float
    ki: float
    feedforward: bool = True
    k_aw: float = 1.0

    def __post_init__(self) -> None:
        _check("kp", self.kp, 0.0, math.inf, hi_open=True)
        _check("ki", self.ki, 0.0, math.inf, hi_open=True)
        _check("k_aw", self.k_aw, 0.0, 1.0)
        check_bool(self.feedforward, "feedforward")


def magmotor_s28_like(**overrides: Any) -> MotorParams:
    """A 24 V brushed DC motor of the Magmotor S28 class (datasheet figures; docs/rovers.md).

    k_t = 0.11 N m/A, R = 0.32 ohm, 24 V: no-load 24 / 0.11 = 218.2 rad/s (2083 rpm; datasheet
    2087 rpm), stall 0.11 * 24 / 0.32 = 8.25 N m at 75 A (datasheet ~8.2 N m). Direct drive
    (gear_ratio 1, efficiency 1) and I_max = 75 A (the stall current) unless overridden. The rotor
    inertia 2.0e-4 kg m^2 is an assumption of the order of 3-inch brushed motors, not a datasheet
    value.
    """
    base = dict(k_t=0.11, R=0.32, gear_ratio=1.0, efficiency=1.0, V_max=24.0, I_max=75.0,
                rotor_inertia=2.0e-4, name="magmotor_s28_like")
    base.update(overrides)
    return MotorParams(**base)


def _maxon_re25_like(**overrides: Any) -> MotorParams:
    """A 20 W, 25 mm graphite-brush DC motor class (MER wheel drive class), 28 V bus.

    Assumed round figures of that class, not a specific datasheet: k_t = 0.0235 N m/A, R = 2.3 ohm,
    rotor 1.05e-6 kg m^2.
    """
    base = dict(k_t=0.0235, R=2.3, gear_ratio=1.0, efficiency=1.0, V_max=28.0, I_max=2.0,
                rotor_inertia=1.05e-6, name="maxon_re25_like")
    base.update(overrides)
    return MotorParams(**base)


def _ugv_48v_like(**overrides: Any) -> MotorParams:
    """A 48 V, ~1 kW class brushed/BLDC-as-DC traction motor (assumed figures)."""
    base = dict(k_t=0.20, R=0.10, gear_ratio=1.0, efficiency=1.0, V_max=48.0, I_max=80.0,
                rotor_inertia=3.0e-4, name="ugv_48v_like")
    base.update(overrides)
    return MotorParams(**base)


#: Named motor presets (direct drive); a rover YAML picks one with ``preset:`` and overrides fields.
MOTOR_PRESETS = {
    "magmotor_s28_like": magmotor_s28_like,
    "maxon_re25_like": _maxon_re25_like,
    "ugv_48v_like": _ugv_48v_like,
}

_MOTOR_FIELDS = frozenset(f.name for f in fields(MotorParams))


def motor_params_from_mapping(data: Mapping[str, Any], *, src: str = "motor") -> MotorParams:
    """Build MotorParams from a YAML mapping: optional ``preset`` plus field overrides.

    Unknown keys raise ValueError naming the key.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"{src}: must be a mapping, got {type(data).__name__}")
    d = dict(data)
    preset = d.pop("preset", None)
    for key in d:
        if key not in _MOTOR_FIELDS:
            raise ValueError(f"{src}.{key}: unknown motor field; expected one of "
                             f"{', '.join(sorted(_MOTOR_FIELDS | {'preset'}))}")
    values: dict[str, Any] = {}
    for key, value in d.items():
        if key == "name":
            values[key] = str(value)
        else:  # a number (YAML: numeric text too; not a bool), its range MotorParams'
            values[key] = check_real(value, f"{src}.{key}", allow_inf=True, strings=True)
    try:
        if preset is not None:
            if preset not in MOTOR_PRESETS:
                raise ValueError(f"{src}.preset: unknown preset {preset!r}; known: "
                                 f"{', '.join(MOTOR_PRESETS)}")
            return MOTOR_PRESETS[preset](**values)
        return MotorParams(**values)
    except TypeError as exc:  # a required field is missing
        raise ValueError(f"{src}: {exc}") from None
    except ValueError as exc:
        if str(exc).startswith(src):
            raise
        raise ValueError(f"{src}.{exc}") from None


def speed_loop_from_mapping(data: Mapping[str, Any], *, src: str = "speed_loop") -> SpeedLoopGains:
    """Build SpeedLoopGains from a YAML mapping (keys kp, ki, feedforward, k_aw)."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{src}: must be a mapping, got {type(data).__name__}")
    allowed = {"kp", "ki", "feedforward", "k_aw"}
    for key in data:
        if key not in allowed:
            raise ValueError(
                f"{src}.{key}: unknown key; expected one of {', '.join(sorted(allowed))}")
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key == "feedforward":
            kw[key] = value
        else:  # a number (YAML: numeric text too; not a bool), its range SpeedLoopGains'
            kw[key] = check_real(value, f"{src}.{key}", allow_inf=True, strings=True)
    try:
        return SpeedLoopGains(**kw)
    except TypeError as exc:
        raise ValueError(f"{src}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"{src}.{exc}") from None


def _as_list(obj, n: int | None, what: str) -> list:
    if isinstance(obj, Sequence) and not isinstance(obj, str):
        items = list(obj)
        if n is not None and len(items) != n:
            raise ValueError(f"{what}: got {len(items)} entries for n = {n}")
        return items
    if n is None:
        raise ValueError(f"{what}: give n when passing a single parameter set")
    return [obj] * n


class MotorBank:
    """``n`` DC motors with gearboxes, stepped together from numpy arrays.

    Args:
        params: one :class:`MotorParams` for all motors (then ``n`` is required) or a sequence of
            ``n`` of them.
        n: number of motors.
        speed_loop: one :class:`SpeedLoopGains` for all, a sequence of ``n``, or None (then
            :meth:`step_speed` uses the feed-forward only: kp = ki = 0).

    The per-motor parameters are exposed as read-only arrays (``k_t``, ``R``, ``N``, ``eta``,
    ``V_max``, ``I_max``, ...). Output arrays (``torque``, ``current``, ``voltage``, ``power``,
    ``omega_motor``, ``saturated``) are preallocated and overwritten in place each step: copy them
    if you keep them. ``overspeed`` and ``torque_slope`` are computed on access from the last step.
    Inputs may be any float array-likes of shape ``(n,)`` (or scalars, broadcast); NaN or inf
    inputs raise ValueError (a NaN would silently poison the integrators).
    """

    def __init__(self, params: MotorParams | Sequence[MotorParams], n: int | None = None,
                 speed_loop: SpeedLoopGains | Sequence[SpeedLoopGains] | None = None) -> None:
        plist = _as_list(params, n, "params")
        if not plist:
            raise ValueError("n must be >= 1")
        for p in plist:
            if not isinstance(p, MotorParams):
                raise ValueError(f"params must be MotorParams, got {type(p).__name__}")
        self.n = n = len(plist)
        self.params: tuple[MotorParams, ...] = tuple(plist)
        gains = _as_list(speed_loop if speed_loop is not None else SpeedLoopGains(0.0, 0.0),
                         n, "speed_loop")
        for g in gains:
            if not isinstance(g, SpeedLoopGains):
                raise ValueError(f"speed_loop must be SpeedLoopGains, got {type(g).__name__}")
        self.speed_loop: tuple[SpeedLoopGains, ...] = tuple(gains)

        def arr(values) -> np.ndarray:
            a = np.array(values, dtype=np.float64)
            a.setflags(write=False)
            return a

        self.k_t = arr([p.k_t for p in plist])
        self.k_e = self.k_t
        self.R = arr([p.R for p in plist])
        self.N = arr([p.gear_ratio for p in plist])
        self.eta = arr([p.efficiency for p in plist])
        self.V_max = arr([p.V_max for p in plist])
        self.I_max = arr([p.I_max for p in plist])
        self.viscous = arr([p.viscous for p in plist])
        self.coulomb = arr([p.coulomb for p in plist])
        self.omega_eps = arr([p.omega_eps for p in plist])
        self.kp = arr([g.kp for g in gains])
        self.ki = arr([g.ki for g in gains])
        self.k_aw = arr([g.k_aw for g in gains])
        #: Rotor inertia reflected to the wheel, J_r N^2 [kg m^2] (add it to the wheel's axle).
        self.reflected_inertia = arr([p.reflected_inertia for p in plist])
        # derived constants of the analytic helpers (damping, torque_slope, stall torque)
        self._kN = arr(self.k_t * self.N)                 # k_e N: back-EMF per wheel rad/s
        self._gain_drive = arr(self.N * self.eta)         # tau_w / tau_s when driving
        self._gain_back = arr(self.N / self.eta)          # tau_w / tau_s when back-driven
        self._bN = arr(self.viscous * self.N)
        self._kt_R = arr(self.k_t / self.R)
        self._inv_R = arr(1.0 / self.R)
        self._IR = arr(self.I_max * self.R)              # inf stays inf
        self._neg_kp = arr(-self.kp)
        self._I_edge = arr(self.I_max * (1.0 - 1e-12))
        self._I_over = arr(self.I_max * (1.0 + 1e-12))
        # the model itself is libwtim's (wtim_motor.h), explicit here: no wheel inertia
        self._model = _wtim_sim.MotorModel(self.wtim_params())
        # (n, 9) state and outputs: rows of libwtim's wtimMotorState (readout.MOTOR_FIELDS)
        self._state = np.zeros((n, len(MOTOR_FIELDS)))
        self._no_load = np.zeros(n)
        self._extra: np.ndarray | float = 0.0     # dV_request/domega_w of the last command mode
        self._exact_torque = False

    # outputs of the last step: views of the state, overwritten in place by each step
    @property
    def torque(self) -> np.ndarray:
        """Wheel torque [N m] of the last step, on the wheel about its axle."""
        return self._state[:, MOTOR_TORQUE]

    @property
    def current(self) -> np.ndarray:
        """Motor current [A] of the last step."""
        return self._state[:, MOTOR_CURRENT]

    @property
    def voltage(self) -> np.ndarray:
        """Terminal voltage [V] of the last step."""
        return self._state[:, MOTOR_VOLTAGE]

    @property
    def power(self) -> np.ndarray:
        """Electrical power V I [W] of the last step; negative: returned to the bus."""
        return self._state[:, MOTOR_POWER]

    @property
    def omega_motor(self) -> np.ndarray:
        """Motor shaft speed N omega_w [rad/s] of the last step."""
        return self._state[:, MOTOR_OMEGA]

    @property
    def saturated(self) -> np.ndarray:
        """Motors whose voltage or current limit bound in the last step (bool, a fresh array)."""
        return self._state[:, MOTOR_SATURATED] != 0.0

    @property
    def integrator(self) -> np.ndarray:
        """PI integrators [V] (speed commands)."""
        return self._state[:, MOTOR_INTEGRATOR]

    def wtim_params(self, inertia: Sequence[float] | float = 0.0) -> list[dict[str, float]]:
        """The motors as libwtim's ``wtimMotor`` fields (``_wtim_sim.MOTOR_PARAM_FIELDS``).

        ``inertia`` [kg m^2]: per motor, its wheel's axle inertia with the reflected rotor
        inertia, for the semi-implicit wheel step; 0 (the default) gives the explicit motor.
        """
        j = np.broadcast_to(np.asarray(inertia, dtype=np.float64), (self.n,))
        return [{"k_t": p.k_t, "R": p.R, "N": p.gear_ratio, "eta": p.efficiency,
                 "v_max": p.V_max, "i_max": p.I_max, "viscous": p.viscous,
                 "coulomb": p.coulomb, "omega_eps": p.omega_eps, "kp": g.kp, "ki": g.ki,
                 "k_aw": g.k_aw, "feedforward": int(g.feedforward), "inertia": float(jk)}
                for p, g, jk in zip(self.params, self.speed_loop, j.tolist(), strict=True)]

    # ------------------------------------------------------------------------------------------
    @classmethod
    def from_rover_config(cls, cfg) -> MotorBank:
        """A bank with one motor per driven wheel of a rover config (``RoverConfig``)."""
        return cls(cfg.motor, len(cfg.driven_wheels), cfg.speed_loop)

    def reset(self) -> None:
        """Zero the PI integrators and the outputs."""
        self._state.fill(0.0)

    @property
    def stall_torque(self) -> np.ndarray:
        """Per-motor wheel stall torque at V_max without current limit [N m]: k_t V/R N eta."""
        return self.k_t * self.V_max * self._inv_R * self._gain_drive

    @property
    def no_load_speed(self) -> np.ndarray:
        """Per-motor wheel no-load speed at V_max, friction neglected [rad/s]: V/(k_e N)."""
        return self.V_max / self._kN

    @property
    def overspeed(self) -> np.ndarray:
        """Motors whose |current| exceeded I_max in the last step because the back-EMF forced it
        (the wheel is driven faster than the supply can hold; flyback conduction)."""
        return np.abs(self.current) > self._I_over

    @property
    def torque_slope(self) -> np.ndarray:
        """d(wheel torque)/d(wheel speed) at the last step's operating point [N m s/rad], <= 0.

        R dI/domega_w is (dV_request/domega_w - k_e N) while the voltage follows the request,
        -k_e N when it is pinned at a supply bound and 0 on the current limit. Use it to choose a
        stable step or for a semi-implicit wheel update (:meth:`max_stable_dt` gives the bound for
        the unsaturated loop).
        """
        free = ~self.saturated
        edge = self.saturated & (np.abs(self.current) >= self._I_edge) & ~self.overspeed
        r_di = np.where(free, self._extra, 0.0) - np.where(edge, 0.0, self._kN)
        gain = np.where(self.torque * self.omega_motor >= 0.0, self._gain_drive,
                        self._gain_back)
        slope = (r_di * self._kt_R - self._bN) * gain
        if self._exact_torque:
            slope = np.where(free, 0.0, slope)
        return slope

    def damping(self, mode: str = "speed") -> tuple[np.ndarray, np.ndarray]:
        """Wheel-side damping D = -d(tau_w)/d(omega_w) [N m s/rad] while no limit binds,
        (driving, back-driven), per motor, for a command ``mode``:

        * ``"speed"``: (k_e N + k_p) k_t / R + b N, times N eta (driving) or N / eta (back-driven);
        * ``"voltage"``: the same with k_p = 0 (back-EMF only);
        * ``"torque"`` / ``"current"``: b N times the gear factor (the current is commanded).
        """
        if mode == "speed":
            d = (self._kN + self.kp) * self._kt_R
        elif mode == "voltage":
            d = self._kN * self._kt_R
        elif mode in ("torque", "current"):
            d = np.zeros(self.n)
        else:
            raise ValueError(
                f"mode must be 'speed', 'voltage', 'torque' or 'current', got {mode!r}")
        d = d + self._bN                          # motor viscous friction, b N per wheel rad/s
        return d * self._gain_drive, d * self._gain_back

    def max_stable_dt(self, wheel_inertia, mode: str = "speed") -> np.ndarray:
        """Largest step [s] per motor for which an explicit coupling of a free wheel is stable.

        The torque is computed from the wheel speed at the start of each step and held over it,
        ``J (w_{k+1} - w_k) / dt = tau(w_k)``. Near the set point the torque changes sign every
        step in the unstable mode, so the motor alternates between driving (damping D_d) and
        back-driven (D_b = D_d / eta^2); with x = dt / J the two-step factor
        (1 - x D_d)(1 - x D_b) must stay below 1, i.e. dt < J (1/D_d + 1/D_b) (= 2 J / D for
        eta = 1). (If x D_d < 1 the error stops alternating once on the driving side and decays
        monotonically, so no other bound arises.) The slow integral action is neglected.

        ``wheel_inertia`` [kg m^2]: the wheel's inertia about its axle including
        :attr:`reflected_inertia` if the multibody model carries it (it should); a wheel on the
        ground also carries part of the rover's mass, which only helps. inf when there is no
        damping (torque/current commands without friction).
        """
        d_d, d_b = self.damping(mode)
        j = np.broadcast_to(np.asarray(wheel_inertia, dtype=float), (self.n,))
        out = np.full(self.n, np.inf)
        pos = d_d > 0.0
        if not pos.any():
            return out
        out[pos] = j[pos] * (1.0 / d_d[pos] + 1.0 / d_b[pos])
        return out

    # ------------------------------------------------------------------------------------------
    def _input(self, x, what: str) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != (self.n,):
            try:
                a = np.broadcast_to(a, (self.n,))
            except ValueError:
                raise ValueError(f"{what} must have shape ({self.n},), got {a.shape}") from None
        if not math.isfinite(sum(a.tolist())):       # NaN and inf propagate through the sum
            raise ValueError(f"{what} must be finite (got NaN or inf)")
        return a

    def _step(self, mode: int, cmd, what: str, omega_wheel, dt: float = 1.0) -> np.ndarray:
        """One step of libwtim's motor model (``MotorModel.step``) for every motor. The
        explicit motor uses ``dt`` for the speed loop's integrator only."""
        w = np.ascontiguousarray(self._input(omega_wheel, "omega_wheel"))
        c = np.ascontiguousarray(self._input(cmd, what))
        self._model.step(mode, c, w, dt, self._no_load, self._state)
        return self.torque

    # ------------------------------------------------------------------------------------------
    def step_voltage(self, voltage, omega_wheel) -> np.ndarray:
        """Open-loop voltage command [V] (clipped to V_max and the current limit).

        Returns the wheel torque array [N m] (a view of the bank's state).
        """
        self._extra, self._exact_torque = 0.0, False
        return self._step(3, voltage, "voltage", omega_wheel)

    def step_current(self, current, omega_wheel) -> np.ndarray:
        """Current command [A], clipped to I_max and to what V_max allows at this speed."""
        self._extra, self._exact_torque = self._kN, False
        return self._step(2, current, "current", omega_wheel)

    def step_torque(self, torque, omega_wheel) -> np.ndarray:
        """Wheel torque command [N m]; delivered exactly unless a voltage/current limit binds."""
        self._extra, self._exact_torque = self._kN, True
        return self._step(1, torque, "torque", omega_wheel)

    def step_speed(self, omega_cmd, omega_wheel, dt: float) -> np.ndarray:
        """Wheel speed command [rad/s] through the PI loop; ``dt`` [s] is the control period."""
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (
                dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite positive number, got {dt!r}")
        self._extra, self._exact_torque = self._neg_kp, False  # dV_pi/domega_w = -kp
        return self._step(0, omega_cmd, "omega_cmd", omega_wheel, float(dt))

    # ------------------------------------------------------------------------------------------
    def steady_state_torque(self, voltage, omega_wheel) -> np.ndarray:
        """Wheel torque [N m] at a fixed voltage and wheel speed (a fresh array; no state).

        The torque-speed line: with V inside the limits, tau_w = N eta k_t (V - k_e N w) / R
        (minus friction) while driving.
        """
        v = np.clip(np.asarray(voltage, dtype=float), -self.V_max, self.V_max)
        w = np.asarray(omega_wheel, dtype=float)
        wm = w * self.N
        emf = wm * self.k_t
        v = np.clip(np.clip(v, emf - self._IR, emf + self._IR), -self.V_max, self.V_max)
        i = (v - emf) / self.R
        ts = self.k_t * i - self.viscous * wm - self.coulomb * np.clip(wm / self.omega_eps, -1, 1)
        return ts * np.where(ts * wm >= 0.0, self._gain_drive, self._gain_back)

    def copy_params(self, **changes: Any) -> MotorBank:
        """A new bank with every motor's parameters changed by ``dataclasses.replace``."""
        return MotorBank([replace(p, **changes) for p in self.params], speed_loop=self.speed_loop)

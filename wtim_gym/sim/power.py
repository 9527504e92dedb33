r"""Electrical power and energy bookkeeping of a rover: a small accumulator with ``reset()``.

Definitions (all SI; P_i = V_i I_i is the electrical power of motor i from
:class:`wtim_gym.sim.motor.MotorBank`, positive when drawn from the bus):

* Propulsion power **without regeneration** (the default; a battery/driver that cannot take charge
  back burns returned power in a brake resistor): ``P_prop = sum_i max(P_i, 0)``.
* Propulsion power **with regeneration credited**: ``P_prop_regen = sum_i (max(P_i, 0) +
  eta_regen * min(P_i, 0))`` with ``eta_regen`` in [0, 1] the fraction of returned power that
  reaches the battery. With ``eta_regen = 1`` this equals netting all motors over a common DC
  bus. Without regeneration no returned power is credited anywhere, not even to another motor on
  the same bus (a conservative figure). Both figures are kept.
* Other actuators (``mer_inch``'s wheelbase slides): their electrical power, drawn only
  (``add_energy(..., actuators=...)``, :attr:`PowerMeter.actuator_energy`), is part of the
  propulsion power and energy in both figures.
* Avionics (hotel) load: a constant ``P_hotel`` [W], reported separately and included in the
  totals.
* Energies are the time integrals (rectangle rule over the step, the power being the one applied
  during the step): ``E = sum P dt`` [J].
* Distance ``d`` [m]: the path length travelled by the chassis (the caller passes the increment per
  step, typically the horizontal displacement of the base). Ascent ``h`` [m]: the sum of positive
  height increments.
* Energy per metre ``E / d`` [J/m]; cost of transport ``CoT = E / (m g d)`` [-]; energy per metre
  climbed ``E / h`` [J/m]. By default these use the propulsion energy without regeneration (the
  hotel load is reported separately, docs/rovers.md); ``include_hotel=True`` uses the total and
  ``regen=True`` credits regeneration. Zero distance gives ``inf`` (``nan`` for zero energy too).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["PowerMeter"]

STANDARD_GRAVITY = 9.80665


def _check_interval(dt: float, distance: float, dz: float) -> None:
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a finite positive number, got {dt!r}")
    if not (distance >= 0.0 and math.isfinite(distance)):
        raise ValueError(f"distance must be finite and >= 0, got {distance!r}")
    if not math.isfinite(dz):
        raise ValueError(f"dz must be finite, got {dz!r}")


class PowerMeter:
    """Accumulates motor and hotel energy, distance and ascent over steps.

    Args:
        n_motors: number of motors (length of the power arrays passed to :meth:`update`).
        mass: rover mass m [kg] for the cost of transport (> 0).
        hotel_power: constant avionics (hotel) load [W] (>= 0).
        gravity: g [m/s^2] for the cost of transport (> 0; Earth 9.80665 by default, Mars 3.721).
        regen_efficiency: fraction of returned (negative) motor power credited to the battery in the
            regenerative figures, in [0, 1].
    """

    def __init__(self, n_motors: int, mass: float, hotel_power: float = 0.0,
                 gravity: float = STANDARD_GRAVITY, regen_efficiency: float = 1.0) -> None:
        if int(n_motors) != n_motors or n_motors < 1:
            raise ValueError(f"n_motors must be an integer >= 1, got {n_motors!r}")
        for name, value, lo_open in (("mass", mass, True), ("hotel_power", hotel_power, False),
                                     ("gravity", gravity, True)):
            v = float(value)
            if not math.isfinite(v) or v < 0.0 or (lo_open and v == 0.0):
                rng = "(0, inf)" if lo_open else "[0, inf)"
                raise ValueError(f"{name} must be in {rng}, got {value!r}")
        r = float(regen_efficiency)
        if not (0.0 <= r <= 1.0):
            raise ValueError(f"regen_efficiency must be in [0, 1], got {regen_efficiency!r}")
        self.n = int(n_motors)
        self.mass = float(mass)
        self.hotel_power = float(hotel_power)
        self.gravity = float(gravity)
        self.regen_efficiency = r
        #: Per-motor energy drawn [J] (positive part of V I only).
        self.motor_energy = np.zeros(self.n)
        #: Per-motor energy returned [J] (integral of the negative part of V I, <= 0, uncredited).
        self.motor_energy_returned = np.zeros(self.n)
        self._pos = np.zeros(self.n)
        self._neg = np.zeros(self.n)
        self.reset()

    def reset(self) -> None:
        """Zero all accumulated quantities."""
        self.motor_energy.fill(0.0)
        self.motor_energy_returned.fill(0.0)
        self.time = 0.0            # [s]
        self.hotel_energy = 0.0    # [J]
        self.distance = 0.0        # [m]
        self.ascent = 0.0          # [m]
        self.power = 0.0           # last propulsion power without regeneration [W]
        self.power_regen = 0.0     # last propulsion power with regeneration credited [W]
        #: Electrical energy of the actuators other than the drive motors (``mer_inch``'s
        #: wheelbase slides) [J], drawn only; part of :meth:`propulsion_energy`.
        self.actuator_energy = 0.0

    def update(self, motor_power, dt: float, distance: float = 0.0, dz: float = 0.0) -> None:
        """Add one step.

        Args:
            motor_power: per-motor electrical power V I [W], shape (n,) (MotorBank.power).
            dt: step duration [s] (> 0).
            distance: path length travelled during the step [m] (>= 0).
            dz: height change of the chassis during the step [m]; positive parts add to ascent.
        """
        _check_interval(dt, distance, dz)
        p = np.asarray(motor_power, dtype=np.float64)
        if p.shape != (self.n,):
            raise ValueError(f"motor_power must have shape ({self.n},), got {p.shape}")
        np.maximum(p, 0.0, out=self._pos)
        np.minimum(p, 0.0, out=self._neg)
        pos = sum(self._pos.tolist())
        neg = sum(self._neg.tolist())
        if not math.isfinite(pos + neg):
            raise ValueError("motor_power must be finite (got NaN or inf)")
        self._pos *= dt
        self.motor_energy += self._pos
        self._neg *= dt
        self.motor_energy_returned += self._neg
        self.power = pos
        self.power_regen = pos + self.regen_efficiency * neg
        self._advance(dt, distance, dz)

    def add_energy(self, drawn, returned, dt: float, distance: float = 0.0, dz: float = 0.0,
                   power=None, actuators: tuple[float, float] | None = None) -> None:
        """Add an interval whose per-motor energies were integrated elsewhere (step by step).

        Args:
            drawn: per-motor energy drawn during the interval [J], shape (n,), >= 0.
            returned: per-motor energy returned [J], shape (n,), <= 0 (uncredited).
            dt: interval duration [s] (> 0); distance, dz: as in :meth:`update`, for the interval.
            power: the last step's per-motor power V I [W] (for :attr:`power`), or None to use
                the interval's mean.
            actuators: (energy [J] >= 0 over the interval, last step's power [W] >= 0) of the
                other actuators (:attr:`actuator_energy`: drawn only), or None.
        """
        _check_interval(dt, distance, dz)
        a_energy, a_power = 0.0, 0.0
        if actuators is not None:
            try:
                a_energy, a_power = (float(v) for v in actuators)
            except (TypeError, ValueError):
                a_energy = math.nan
            if not (a_energy >= 0.0 and a_power >= 0.0 and math.isfinite(a_energy + a_power)):
                raise ValueError(f"actuators = {actuators!r} is invalid: must be (energy [J], "
                                 "power [W]), both finite and >= 0")
        e_pos = np.asarray(drawn, dtype=np.float64)
        e_neg = np.asarray(returned, dtype=np.float64)
        if e_pos.shape != (self.n,) or e_neg.shape != (self.n,):
            raise ValueError(f"drawn and returned must have shape ({self.n},)")
        pw = None if power is None else np.asarray(power, dtype=np.float64).tolist()
        self.add_energy_floats(e_pos.tolist(), e_neg.tolist(), dt, distance, dz, pw,
                               None if actuators is None else (a_energy, a_power))

    def add_energy_floats(self, drawn: Sequence[float], returned: Sequence[float], dt: float,
                          distance: float, dz: float, power: Sequence[float] | None,
                          actuators: tuple[float, float] | None = None) -> None:
        """:meth:`add_energy` for callers whose figures are Python floats already: ``drawn``,
        ``returned`` (and ``power``, if not None) sequences of ``n`` floats, ``actuators`` a
        tuple of two floats or None; the same checks and units, without the conversions (the
        simulation's readout from C, every environment step)."""
        if len(drawn) != self.n or len(returned) != self.n or (
                power is not None and len(power) != self.n):
            raise ValueError(f"drawn, returned and power must each have {self.n} entries (one "
                             f"per motor), got {len(drawn)}, {len(returned)} and "
                             f"{None if power is None else len(power)}")
        _check_interval(dt, distance, dz)
        a_energy, a_power = 0.0, 0.0
        if actuators is not None:
            a_energy, a_power = actuators
            if not (a_energy >= 0.0 and a_power >= 0.0 and math.isfinite(a_energy + a_power)):
                raise ValueError(f"actuators = {actuators!r} is invalid: must be (energy [J], "
                                 "power [W]), both finite and >= 0")
        # scalar checks on the few motors: numpy's per-call overhead dominated an env step
        sum_pos, sum_neg = math.fsum(drawn), math.fsum(returned)
        if not (math.isfinite(sum_pos) and math.isfinite(sum_neg)):
            raise ValueError("drawn and returned energies must be finite")
        if min(drawn, default=0.0) < 0.0 or max(returned, default=0.0) > 0.0:
            raise ValueError("drawn energy must be >= 0 and returned energy <= 0")
        np.add(self.motor_energy, drawn, out=self.motor_energy)
        np.add(self.motor_energy_returned, returned, out=self.motor_energy_returned)
        if power is None:
            pos, neg = sum_pos / dt, sum_neg / dt
        else:
            pos = sum((v for v in power if v > 0.0), 0.0)  # a float also when none is
            neg = sum((v for v in power if v < 0.0), 0.0)
        if actuators is not None:
            self.actuator_energy += a_energy
            pos += a_power
        self.power = pos
        self.power_regen = pos + self.regen_efficiency * neg
        self._advance(dt, distance, dz)

    def _advance(self, dt: float, distance: float, dz: float) -> None:
        self.hotel_energy += self.hotel_power * dt
        self.time += dt
        self.distance += distance
        if dz > 0.0:
            self.ascent += dz

    # ---------------------------------------------------------------------------------- energies
    def propulsion_energy(self, regen: bool = False) -> float:
        """Motor energy [J]: drawn only, or drawn minus credited regeneration (``regen=True``);
        with the other actuators' (:attr:`actuator_energy`, drawn only)."""
        e = float(self.motor_energy.sum())
        if regen:
            e += self.regen_efficiency * float(self.motor_energy_returned.sum())
        if self.actuator_energy:
            e += self.actuator_energy
        return e

    def propulsion_energies(self) -> tuple[float, float]:
        """``(propulsion_energy(), propulsion_energy(True))`` [J] from one sum of each array
        (the same values: an environment step reads both)."""
        drawn = float(self.motor_energy.sum())
        e, e_regen = drawn, drawn + self.regen_efficiency * float(self.motor_energy_returned.sum())
        if self.actuator_energy:
            e += self.actuator_energy
            e_regen += self.actuator_energy
        return e, e_regen

    def total_energy(self, regen: bool = False) -> float:
        """Propulsion + hotel energy [J]."""
        return self.propulsion_energy(regen) + self.hotel_energy

    def energy(self, regen: bool = False, include_hotel: bool = False) -> float:
        """The energy the figures below use [J]."""
        return self.total_energy(regen) if include_hotel else self.propulsion_energy(regen)

    def battery_power(self, regen: bool = False) -> float:
        """Last step's bus power [W]: propulsion (with or without regeneration) + hotel."""
        return (self.power_regen if regen else self.power) + self.hotel_power

    # ------------------------------------------------------------------------------ per distance
    @staticmethod
    def _ratio(num: float, den: float) -> float:
        if den > 0.0:
            return num / den
        return math.nan if num == 0.0 else math.copysign(math.inf, num)

    def energy_per_metre(self, regen: bool = False, include_hotel: bool = False) -> float:
        """E / d [J/m]."""
        return self._ratio(self.energy(regen, include_hotel), self.distance)

    def cost_of_transport(self, regen: bool = False, include_hotel: bool = False) -> float:
        """E / (m g d) [-]."""
        return self._ratio(self.energy(regen, include_hotel),
                           self.mass * self.gravity * self.distance)

    def energy_per_metre_climbed(self, regen: bool = False, include_hotel: bool = False) -> float:
        """E / h [J/m], h the accumulated ascent."""
        return self._ratio(self.energy(regen, include_hotel), self.ascent)

    def summary(self, regen: bool = False, include_hotel: bool = False) -> dict[str, float]:
        """A flat dict of the figures (for an env's ``info``)."""
        return {
            "time": self.time,
            "distance": self.distance,
            "ascent": self.ascent,
            "propulsion_energy": self.propulsion_energy(False),
            "propulsion_energy_regen": self.propulsion_energy(True),
            "actuator_energy": self.actuator_energy,
            "hotel_energy": self.hotel_energy,
            "total_energy": self.total_energy(regen),
            "energy_per_metre": self.energy_per_metre(regen, include_hotel),
            "cost_of_transport": self.cost_of_transport(regen, include_hotel),
            "total_energy_per_metre": self.energy_per_metre(regen, True),
        }

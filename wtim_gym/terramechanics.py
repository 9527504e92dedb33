"""Wheel-terrain interaction (WTIM) terramechanics: the Python API of the C core ``libwtim``.

Units are SI (m, s, N, Pa, rad) everywhere. Forces and torques are those the soil exerts on the
wheel, expressed in the paper's frame Sigma2: origin at the wheel centre, x2 along the ground in the
wheel's heading, y2 along the axle (left), z2 = x2 x y2 (up on level ground); torques are about the
wheel centre. A wheel rolling forward has vx > 0 and wy > 0; a positive slip angle means the wheel
centre moves toward +y2 (vy = vx tan beta), and then Fy < 0.

Parameters are frozen dataclasses (:class:`Soil`, :class:`Wheel`, :class:`ModelOptions`) validated
on construction by the C checks (``ValueError`` naming the field and its valid range). Each one
packs its C struct once; evaluation calls go straight to the C extension ``wtim_gym._wtim``.

Example::

    from wtim_gym.terramechanics import Soil, Wheel, ModelOptions, steady_state
    import math
    fjs1 = Soil(c=800.0, phi=math.radians(37.2), n=1.0, kc=1.37e3, kphi=8.14e5, K=0.025)
    wheel = Wheel(radius=0.09, width=0.11)
    opts = ModelOptions(exit_angle="lambda", lam=0.9, side_walls=False)
    ss = steady_state(fjs1, wheel, load=64.68, slip=0.3, options=opts)
    ss.drawbar_pull, ss.sinkage        # N, m
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import _wtim
from .validation import check_bool, check_int, check_real

__all__ = [
    "Soil",
    "Wheel",
    "ModelOptions",
    "WheelForces",
    "WheelForcesBatch",
    "SteadyState",
    "SlipSweep",
    "WorldState",
    "WorldForces",
    "HeightGrid",
    "wheel_forces",
    "wheel_forces_world",
    "state_from_axle",
    "SoilMemory",
    "deform_grid",
    "plate_forces",
    "plate_forces_implicit",
    "wheel_forces_batch",
    "steady_state",
    "steady_kinematics",
    "slip_sweep",
    "state_from_world",
    "grouser_ratio",
    "pack_options",
    "pack_soils",
    "pack_wheels",
    "FLAGS",
    "c_version",
]

#: Bits of ``WheelForces.flags`` (see wtim.h, ``wtimFlag``).
FLAGS: dict[str, int] = {
    "contact": _wtim.FLAG_CONTACT,
    "sink_clamped": _wtim.FLAG_SINK_CLAMPED,
    "reversed": _wtim.FLAG_REVERSED,
    "blended": _wtim.FLAG_BLENDED,
    "exit_clamped": _wtim.FLAG_EXIT_CLAMPED,
    "sidewall": _wtim.FLAG_SIDEWALL,
    "skid": _wtim.FLAG_SKID,
    "degenerate": _wtim.FLAG_DEGENERATE,
}


def c_version() -> str:
    """Version string of the linked C library."""
    return _wtim.version()


# --------------------------------------------------------------------------------------------
# error messages: the C core names the field at fault (wtimError.field, on _wtim.ModelError);
# the message is prefixed with its Python name.

_C_TO_PY = {
    "soil.kc_r": "Soil.kc_reece",
    "soil.kphi_r": "Soil.kphi_reece",
    "wheel.r": "Wheel.radius",
    "wheel.b": "Wheel.width",
    "wheel.hg": "Wheel.grouser_height",
    "wheel.mu": "Wheel.grouser_ratio",
    "options.exit_model": "ModelOptions.exit_angle",
    "options.shear_mode": "ModelOptions.shear",
    "state.sinkage": "sinkage",
    "state.v": "velocity",
    "state.w": "angular_velocity",
    "state.normal": "normal",
    "state.up_z": "world_up",
    "state.preload": "preload",
    "N0": "normal",
}


_OWNERS = {"soil": "Soil", "wheel": "Wheel", "options": "ModelOptions", "memory": "SoilMemory"}


def _py_field(field: str) -> str | None:
    """The Python name of a C field id (``wtimError.field``: ``soil.phi`` -> ``Soil.phi``)."""
    if field in _C_TO_PY:
        return _C_TO_PY[field]
    obj, _, fld = field.partition(".")
    owner = _OWNERS.get(obj)
    return f"{owner}.{fld}" if owner and fld else None


def _reraise(exc: ValueError, prefix: str = "") -> ValueError:
    """The core's refusal (``_wtim.ModelError``) as a ValueError whose message leads with the
    Python name of the field at fault, taken from the error's field id, not from its text."""
    if not isinstance(exc, _wtim.ModelError):
        return ValueError(f"{prefix}{exc}")
    lead = exc.lead                                    # "wheel <i>: " of a batch, or ""
    body = str(exc)[len(lead):]
    name = _py_field(exc.field)
    if name and not body.startswith(name):
        body = f"{name}: {body}"
    return ValueError(f"{prefix}{lead}{body}")


def _as_float(owner: str, name: str, value: Any) -> float:
    """A real number (not a bool, not text) as a float; its range (NaN and inf included) is
    the core's to check, whose messages give it."""
    return check_real(value, f"{owner}.{name}", allow_inf=True, allow_nan=True)


def _as_int(owner: str, name: str, value: Any) -> int:
    return check_int(value, f"{owner}.{name}", integral_floats=True)


def _choice(owner: str, name: str, value: Any, choices: dict[str, int]) -> int:
    if not isinstance(value, str) or value.lower() not in choices:
        opts = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{owner}.{name} = {value!r} is invalid: must be one of {opts}")
    return choices[value.lower()]


def _freeze(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _reduce(obj: Any) -> tuple[Any, tuple[Any, ...]]:
    # rebuild through __init__ so the packed struct is regenerated (and revalidated)
    return (type(obj), tuple(getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init))


# --------------------------------------------------------------------------------------------
# parameters

_EXIT_CODES = {"linear": _wtim.EXIT_LINEAR, "lambda": _wtim.EXIT_LAMBDA,
               "lambda_slip": _wtim.EXIT_LAMBDA_SLIP}
_SHEAR_CODES = {"isotropic": _wtim.SHEAR_ISOTROPIC, "anisotropic": _wtim.SHEAR_ANISOTROPIC}
_LAW_CODES = {"janosi": _wtim.LAW_JANOSI, "wong": _wtim.LAW_WONG}
_PRESSURE_CODES = {"bekker": _wtim.PRESSURE_BEKKER, "reece": _wtim.PRESSURE_REECE}
_QUAD_CODES = {"gauss": _wtim.QUAD_GAUSS, "simpson": _wtim.QUAD_SIMPSON}

#: The C library's option defaults (wtim_options_default), by wtimOptions field name. The
#: ModelOptions defaults are taken from here so that there is one source of truth.
_CDEF: dict[str, Any] = dict(zip(_wtim.OPTIONS_FIELDS,
                                 _wtim.options_unpack(_wtim.options_default()), strict=True))


def _name_of(table: dict[str, int], code: int) -> str:
    return next(k for k, v in table.items() if v == code)



@dataclass(frozen=True)
class ModelOptions:
    """Model choices and numerical settings (``wtimOptions``).

    Every default is read from the C library (``wtim_options_default``, documented in wtim.h) at
    import time, so Python and C cannot drift apart: Wong-Reece a0 = 0.4, a1 = 0.15,
    exit_angle = "linear" with b0 = b1 = 0 (theta_r = 0), lam = 0.9, lam0 = 0.5, lam1 = 0,
    isotropic Janosi shear, Bekker pressure, side walls on, Gauss quadrature; the numerical
    settings (n_theta, n_y, n_rs, panels, omega_reg, v_eps, v_blend) are the C library's tuned
    defaults (``repr(ModelOptions())`` shows them).

    Attributes:
        a0, a1: theta_m = (a0 + a1 s) theta_f, eq. (19) [-]. Wong-Reece defaults 0.4, 0.15.
        exit_angle: ``"linear"`` theta_r = (b0 + b1 s) theta_f (eq. 32); ``"lambda"`` eq. (12)
            with the fixed rut-recovery ratio ``lam``; ``"lambda_slip"`` eq. (31) (``lam0``,
            ``lam1``).
        b0, b1: coefficients of the linear exit model [-]; b0 in [-1, 0] (0: theta_r = 0).
        lam: fixed rut-recovery ratio lambda in [0, 1] for ``"lambda"``.
        lam0, lam1: coefficients of eq. (31) for ``"lambda_slip"``.
        shear: ``"isotropic"`` (magnitude from |j| along the shear velocity, eqs. 21, 25) or
            ``"anisotropic"`` (separate tangential and lateral laws, eqs. 26, 27).
        shear_law: ``"janosi"`` (Janosi-Hanamoto, eq. 22) or ``"wong"`` (hump law, eq. 24).
        pressure: ``"bekker"`` or ``"reece"`` pressure-sinkage law (eq. 17).
        side_walls: add side-surface bulldozing on both faces (eqs. 37-42).
        quadrature: ``"gauss"`` (Gauss-Legendre, n points per segment) or ``"simpson"``
            (composite Simpson, n even intervals per segment).
        n_theta: points/intervals per theta segment; n_y: points across the width;
        n_rs: radial points on each side wall; panels: sub-panels per segment.
        omega_reg: floor of the shear-rate divisor [rad/s]; v_eps: speed that regularises
            slip and shear direction [m/s]; v_blend: |vx| below which both travel directions are
            blended [m/s].
    """

    a0: float = _CDEF["a0"]
    a1: float = _CDEF["a1"]
    exit_angle: str = _name_of(_EXIT_CODES, _CDEF["exit_model"])
    b0: float = _CDEF["b0"]
    b1: float = _CDEF["b1"]
    lam: float = _CDEF["lam"]
    lam0: float = _CDEF["lam0"]
    lam1: float = _CDEF["lam1"]
    shear: str = _name_of(_SHEAR_CODES, _CDEF["shear_mode"])
    shear_law: str = _name_of(_LAW_CODES, _CDEF["shear_law"])
    pressure: str = _name_of(_PRESSURE_CODES, _CDEF["pressure"])
    side_walls: bool = bool(_CDEF["side_walls"])
    quadrature: str = _name_of(_QUAD_CODES, _CDEF["quadrature"])
    n_theta: int = _CDEF["n_theta"]
    n_y: int = _CDEF["n_y"]
    n_rs: int = _CDEF["n_rs"]
    panels: int = _CDEF["panels"]
    omega_reg: float = _CDEF["omega_reg"]
    v_eps: float = _CDEF["v_eps"]
    v_blend: float = _CDEF["v_blend"]
    _c: bytes = field(init=False, repr=False, compare=False, hash=False, default=b"")


    def __post_init__(self) -> None:
        o = "ModelOptions"
        for name in ("a0", "a1", "b0", "b1", "lam", "lam0", "lam1", "omega_reg", "v_eps",
                     "v_blend"):
            _freeze(self, name, _as_float(o, name, getattr(self, name)))
        for name in ("n_theta", "n_y", "n_rs", "panels"):
            _freeze(self, name, _as_int(o, name, getattr(self, name)))
        if not isinstance(self.side_walls, bool | np.bool_ | int) or self.side_walls not in (0, 1):
            raise ValueError(f"{o}.side_walls must be a bool, got {self.side_walls!r}")
        _freeze(self, "side_walls", bool(self.side_walls))
        codes = {}
        for name, table in (("exit_angle", _EXIT_CODES), ("shear", _SHEAR_CODES),
                            ("shear_law", _LAW_CODES), ("pressure", _PRESSURE_CODES),
                            ("quadrature", _QUAD_CODES)):
            codes[name] = _choice(o, name, getattr(self, name), table)
            _freeze(self, name, getattr(self, name).lower())
        packed = _wtim.options_pack((
            self.a0, self.a1, self.b0, self.b1, self.lam, self.lam0, self.lam1,
            codes["exit_angle"], codes["shear"], codes["shear_law"], codes["pressure"],
            int(self.side_walls), codes["quadrature"], self.n_theta, self.n_y, self.n_rs,
            self.panels, self.omega_reg, self.v_eps, self.v_blend))
        try:
            _wtim.options_check(packed)
        except ValueError as e:
            raise _reraise(e) from None
        _freeze(self, "_c", packed)

    def replace(self, **changes: Any) -> ModelOptions:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    __reduce__ = _reduce


_SOIL_C_NAMES = {"kc_reece": "kc_r", "kphi_reece": "kphi_r"}


@dataclass(frozen=True)
class Soil:
    """One homogeneous soil (``wtimSoil``). SI units.

    Attributes:
        c: cohesion [Pa].
        phi: internal friction angle [rad].
        n: sinkage exponent n0 [-]; the exponent used is n0 + n1 |s| (Ding et al. 2011) when
            driving (s >= 0) and n0 + n2 |s| when skidding (s < 0); both give n0 at s = 0.
        kc: Bekker cohesive modulus [N/m^(n+1)].
        kphi: Bekker frictional modulus [N/m^(n+2)].
        K: Janosi shear deformation modulus [m].
        gamma: unit weight, density x g [N/m^3].
        Kr: Wong hump law, residual / maximum shear stress [-] (None: 1, no hump).
        Kw: Wong hump law, displacement at maximum shear stress [m] (required by
            ``shear_law="wong"``; under ``shear="anisotropic"`` only with ``side_walls``: the rim
            then uses Krt, Kwt, Krl, Kwl, while the side walls' shear, eqs. 37-42, is isotropic
            and uses Kr, Kw).
        n1: slip coefficient of the sinkage exponent [-] (driving; also skidding when n2 is None).
        n2: skid coefficient of the sinkage exponent [-], used for s < 0 (None: n1, the
            symmetric law n0 + n1 |s|, bit for bit). Measured skid sinkage often needs its own
            branch: the CMU single-wheel model uses n0 + 0.01 s driving and n0 + 0.55 |s| skidding
            (Pavlov & Johnson, robomechanics/3d-terramechanics); ``wtim_soil_exponent`` in wtim.h.
        kc_reece, kphi_reece: Reece moduli k'c, k'phi [-] (required by ``pressure="reece"``).
        Kt, Kl: anisotropic tangential / lateral shear moduli [m] (None: K).
        Krt, Kwt, Krl, Kwl: anisotropic hump-law parameters (None: Kr, Kw); a soil may give
            only these (no Kr, Kw) for ``shear="anisotropic", shear_law="wong",
            side_walls=False``.
        name: free text, not used by the model.
    """

    c: float
    phi: float
    n: float
    kc: float
    kphi: float
    K: float
    gamma: float = 15000.0
    Kr: float | None = None
    Kw: float | None = None
    n1: float = 0.0
    kc_reece: float | None = None
    kphi_reece: float | None = None
    Kt: float | None = None
    Kl: float | None = None
    Krt: float | None = None
    Kwt: float | None = None
    Krl: float | None = None
    Kwl: float | None = None
    n2: float | None = None
    name: str = ""
    _c: bytes = field(init=False, repr=False, compare=False, hash=False, default=b"")

    def __post_init__(self) -> None:
        o = "Soil"
        for f in dataclasses.fields(self):
            if f.name in ("name", "_c"):
                continue
            v = getattr(self, f.name)
            if v is None and f.default is None:
                continue
            _freeze(self, f.name, _as_float(o, f.name, v))
        if not isinstance(self.name, str):
            raise ValueError(f"Soil.name must be a str, got {self.name!r}")
        d = self._c_values()
        packed = _wtim.soil_pack(tuple(d[k] for k in _wtim.SOIL_FIELDS))
        # The fields every model needs are checked with the default options; optional groups
        # (Wong, Reece, anisotropic) are checked with the options that use them when given.
        checks = [_DEFAULT_OPTIONS_C]
        wong = self.Kr is not None or self.Kw is not None
        if wong:
            checks.append(_opts_c(shear_law="wong"))
        if self.kc_reece is not None or self.kphi_reece is not None:
            checks.append(_opts_c(pressure="reece"))
        if self.Kt is not None or self.Kl is not None:
            checks.append(_opts_c(shear="anisotropic"))
        if any(getattr(self, k) is not None for k in ("Krt", "Kwt", "Krl", "Kwl")):
            # the rim's anisotropic hump law needs only these; the isotropic Kr, Kw are the
            # side walls' (their shear is isotropic), checked when options with side walls use
            # the soil
            checks.append(_opts_c(shear="anisotropic", shear_law="wong", side_walls=False))
        for oc in checks:
            try:
                _wtim.soil_check(packed, oc)
            except ValueError as e:
                raise _reraise(e) from None
        _freeze(self, "_c", packed)

    def _c_values(self) -> dict[str, float]:
        def opt(v: float | None, default: float) -> float:
            return default if v is None else v

        kr = opt(self.Kr, 1.0)
        kw = opt(self.Kw, 0.0)
        return {
            "c": self.c, "phi": self.phi, "n": self.n, "n1": self.n1,
            "n2": opt(self.n2, math.nan), "kc": self.kc,
            "kphi": self.kphi, "kc_r": opt(self.kc_reece, 0.0),
            "kphi_r": opt(self.kphi_reece, 0.0), "gamma": self.gamma, "K": self.K, "Kr": kr,
            "Kw": kw, "Kt": opt(self.Kt, self.K), "Kl": opt(self.Kl, self.K),
            "Krt": opt(self.Krt, kr), "Kwt": opt(self.Kwt, kw), "Krl": opt(self.Krl, kr),
            "Kwl": opt(self.Kwl, kw),
        }

    def check(self, options: ModelOptions | None = None) -> None:
        """Raise ValueError if this soil lacks a parameter that ``options`` needs."""
        try:
            _wtim.soil_check(self._c, (options or DEFAULT_OPTIONS)._c)
        except ValueError as e:
            raise _reraise(e) from None

    def replace(self, **changes: Any) -> Soil:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    __reduce__ = _reduce


@dataclass(frozen=True)
class Wheel:
    """A rigid wheel, optionally with grousers (``wtimWheel``).

    Attributes:
        radius: shear radius r to the grouser tips [m].
        width: wheel width b [m].
        grouser_height: grouser height hg [m]; r - hg is the concave (rim) radius; in [0, r).
        grouser_ratio: grouser tip area ratio mu in [0, 1], eq. (43) (see :func:`grouser_ratio`).
    """

    radius: float
    width: float
    grouser_height: float = 0.0
    grouser_ratio: float = 0.0
    _c: bytes = field(init=False, repr=False, compare=False, hash=False, default=b"")

    def __post_init__(self) -> None:
        for f in ("radius", "width", "grouser_height", "grouser_ratio"):
            _freeze(self, f, _as_float("Wheel", f, getattr(self, f)))
        packed = _wtim.wheel_pack((self.radius, self.width, self.grouser_height,
                                   self.grouser_ratio))
        try:
            _wtim.wheel_check(packed)
        except ValueError as e:
            raise _reraise(e) from None
        _freeze(self, "_c", packed)

    def replace(self, **changes: Any) -> Wheel:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    __reduce__ = _reduce


@functools.lru_cache(maxsize=16)
def _opts_c(**kw: Any) -> bytes:
    return ModelOptions(**kw)._c


DEFAULT_OPTIONS = ModelOptions()
_DEFAULT_OPTIONS_C = DEFAULT_OPTIONS._c


# --------------------------------------------------------------------------------------------
# results


class WheelForces(NamedTuple):
    """Soil forces on one wheel (immutable; a NamedTuple built directly by the C extension).

    Attributes:
        force: (Fx, Fy, Fz) on the wheel in Sigma2 [N], numpy float64 (3,).
        torque: (Mx, My, Mz) about the wheel centre in Sigma2 [N m], numpy float64 (3,).
        slip: slip ratio s, eq. (20), in [-1, 1].
        slip_angle: atan2(vy, |vx|) [rad].
        theta_f, theta_r, theta_m: entry, exit (negative behind the axle) and maximum-stress
            angles at the mid-plane [rad].
        sinkage: mid-plane sinkage actually used (after clamping) [m].
        flags: OR of :data:`FLAGS` bits.
    """

    force: np.ndarray
    torque: np.ndarray
    slip: float
    slip_angle: float
    theta_f: float
    theta_r: float
    theta_m: float
    sinkage: float
    flags: int


class WheelForcesBatch(NamedTuple):
    """Soil forces on N wheels: the fields of :class:`WheelForces` as arrays.

    force, torque: float64 (N, 3); slip, slip_angle, theta_f, theta_r, theta_m, sinkage:
    float64 (N,); flags: int32 (N,). Preallocate with :meth:`empty` and pass as ``out=``.
    """

    force: np.ndarray
    torque: np.ndarray
    slip: np.ndarray
    slip_angle: np.ndarray
    theta_f: np.ndarray
    theta_r: np.ndarray
    theta_m: np.ndarray
    sinkage: np.ndarray
    flags: np.ndarray

    @classmethod
    def empty(cls, n: int) -> WheelForcesBatch:
        """Preallocated (zeroed) output buffers for ``n`` wheels."""
        z = np.zeros
        return cls(z((n, 3)), z((n, 3)), z(n), z(n), z(n), z(n), z(n), z(n), z(n, np.int32))

    def row(self, i: int) -> WheelForces:
        """Wheel ``i`` as a :class:`WheelForces` (copies)."""
        return WheelForces(self.force[i].copy(), self.torque[i].copy(), float(self.slip[i]),
                           float(self.slip_angle[i]), float(self.theta_f[i]),
                           float(self.theta_r[i]), float(self.theta_m[i]),
                           float(self.sinkage[i]), int(self.flags[i]))


class WorldForces(NamedTuple):
    """Soil forces on N wheels in the world frame (see :func:`wheel_forces_world`).

    force: (N, 3) world-frame force on each wheel [N]; torque: (N, 3) world-frame torque about
    each wheel centre [N m]; local: :class:`WheelForcesBatch` with the Sigma2 details (slip,
    angles, flags, ...), or None when not requested. Preallocate with :meth:`empty`.
    """

    force: np.ndarray
    torque: np.ndarray
    local: WheelForcesBatch | None

    @classmethod
    def empty(cls, n: int, details: bool = True) -> WorldForces:
        """Preallocated (zeroed) output buffers for ``n`` wheels."""
        return cls(np.zeros((n, 3)), np.zeros((n, 3)),
                   WheelForcesBatch.empty(n) if details else None)


_wtim.set_result_types(WheelForces, WheelForcesBatch, WorldForces)


@dataclass(frozen=True)
class SteadyState:
    """Steady state of a wheel under a vertical load (level ground, vx = 1 m/s).

    Attributes:
        sinkage: mid-plane sinkage hf at which Fz = load [m].
        force, torque: Sigma2 force [N] and torque [N m], numpy float64 (3,).
        drawbar_pull: Fx [N]. driving_torque: -My [N m] (the torque the motor must supply).
        slip, slip_angle [rad], theta_f, theta_r, theta_m [rad], flags: as in WheelForces.
    """

    sinkage: float
    force: np.ndarray
    torque: np.ndarray
    drawbar_pull: float
    driving_torque: float
    slip: float
    slip_angle: float
    theta_f: float
    theta_r: float
    theta_m: float
    flags: int


class WorldState(NamedTuple):
    """A wheel state in Sigma2 built from world quantities (eqs. 1-7).

    sinkage [m], velocity [m/s] and angular_velocity [rad/s] (3,) in Sigma2, normal (3,) in
    Sigma2, world_up (3,) in Sigma2, R02 (3, 3) rotation Sigma2 -> Sigma0 (v0 = R02 @ v2).
    """

    sinkage: float
    velocity: np.ndarray
    angular_velocity: np.ndarray
    normal: np.ndarray
    world_up: np.ndarray
    R02: np.ndarray


# --------------------------------------------------------------------------------------------
# evaluation

_Z = (0.0, 0.0, 1.0)
_forces = _wtim.forces
_forces_batch = _wtim.forces_batch


def _params(soil: Any, wheel: Any, options: Any) -> tuple[bytes, bytes, bytes]:
    if not isinstance(soil, Soil):
        raise TypeError(f"soil must be a Soil, got {type(soil).__name__}")
    if not isinstance(wheel, Wheel):
        raise TypeError(f"wheel must be a Wheel, got {type(wheel).__name__}")
    if options is not None and not isinstance(options, ModelOptions):
        raise TypeError(f"options must be ModelOptions or None, got {type(options).__name__}")
    return soil._c, wheel._c, (options or DEFAULT_OPTIONS)._c


def wheel_forces(
    soil: Soil,
    wheel: Wheel,
    sinkage: float,
    velocity: Sequence[float] | np.ndarray,
    angular_velocity: Sequence[float] | np.ndarray,
    options: ModelOptions | None = None,
    normal: Sequence[float] | np.ndarray = _Z,
    world_up: Sequence[float] | np.ndarray = _Z,
    preload: float = 0.0,
) -> WheelForces:
    """Forces and torques of the soil on one wheel (eqs. 8-42), all in Sigma2.

    Args:
        soil, wheel: parameters. options: model options (None: defaults).
        sinkage: hf at the wheel's mid-plane [m]; <= 0 is lift-off (zero force).
        velocity: wheel-centre velocity (vx, vy, vz) in Sigma2 [m/s].
        angular_velocity: wheel angular velocity in Sigma2 [rad/s] (spin is wy, > 0 rolling
            forward).
        normal: ground normal in Sigma2, (0, sin a, cos a) on a side slope a (eqs. 8-10).
        world_up: world up direction in Sigma2 (its z2 component scales gravity in the side-wall
            terms, eq. 38).
        preload: how deep an earlier load compacted the soil below the present surface [m],
            >= 0 (multi-pass: a rut floor). Over the contact the normal stress is measured from
            the surface ``preload`` higher, so the wheel reloads the compacted soil at once to
            the pressure it carried (a rigid unload-reload line) and sinks further only beyond
            it. 0 (default) is the paper's model exactly.

    Returns:
        :class:`WheelForces`. Raises ValueError (with the C message) for invalid input.
    """
    try:
        return _forces(soil._c, wheel._c, None if options is None else options._c, sinkage,
                       velocity, angular_velocity, normal, world_up, preload)
    except AttributeError:
        _params(soil, wheel, options)
        raise
    except ValueError as e:
        raise _reraise(e) from None


def _pack_run(items: Any, cls: type, what: str) -> bytes:
    if isinstance(items, cls):
        return items._c
    if isinstance(items, bytes | bytearray | memoryview):
        return bytes(items)
    try:
        return b"".join([x._c for x in items])
    except AttributeError:
        raise TypeError(f"{what} must be a {cls.__name__} or a sequence of them") from None


def pack_soils(soils: Soil | Sequence[Soil]) -> bytes:
    """Pack soils once for repeated :func:`wheel_forces_batch` calls (pass the bytes as soil)."""
    return _pack_run(soils, Soil, "soil")


def pack_wheels(wheels: Wheel | Sequence[Wheel]) -> bytes:
    """Pack wheels once for repeated :func:`wheel_forces_batch` calls (pass the bytes as wheel)."""
    return _pack_run(wheels, Wheel, "wheel")


def pack_options(options: ModelOptions) -> bytes:
    """The packed ``wtimOptions`` of ``options``, for a C caller such as the simulation's
    coupler (validated when ``options`` was made)."""
    if not isinstance(options, ModelOptions):
        raise TypeError(f"options must be a ModelOptions, got {type(options).__name__}")
    return options._c


def wheel_forces_batch(
    soil: Soil | Sequence[Soil] | bytes,
    wheel: Wheel | Sequence[Wheel] | bytes,
    sinkage: Sequence[float] | np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    options: ModelOptions | None = None,
    normal: Sequence[float] | np.ndarray = _Z,
    world_up: Sequence[float] | np.ndarray = _Z,
    *,
    soil_index: np.ndarray | Sequence[int] | None = None,
    wheel_index: np.ndarray | Sequence[int] | None = None,
    out: WheelForcesBatch | None = None,
) -> WheelForcesBatch:
    """:func:`wheel_forces` for N wheels in one C call (GIL released for large N).

    Args:
        soil, wheel: one object for all wheels, a sequence of N (one per wheel), or a sequence
            of M with ``soil_index``/``wheel_index`` (int arrays (N,) selecting per wheel).
            Packed bytes from :func:`pack_soils`/:func:`pack_wheels` are accepted too.
        sinkage: (N,) [m]. velocity, angular_velocity: (N, 3) in Sigma2 [m/s, rad/s].
        normal, world_up: (3,) for all wheels or (N, 3), in Sigma2.
        out: preallocated :class:`WheelForcesBatch` (see ``WheelForcesBatch.empty``) written in
            place and returned.

    Returns:
        :class:`WheelForcesBatch`. A ValueError names the first invalid wheel (``wheel i: ...``);
        the other wheels' results are still written to ``out``.
    """
    s = _pack_run(soil, Soil, "soil")
    w = _pack_run(wheel, Wheel, "wheel")
    try:
        return _forces_batch(s, soil_index, w, wheel_index,
                             None if options is None else options._c, sinkage, velocity,
                             angular_velocity, normal, world_up, out)
    except AttributeError:
        if options is not None and not isinstance(options, ModelOptions):
            raise TypeError(
                f"options must be ModelOptions or None, got {type(options).__name__}") from None
        raise
    except ValueError as e:
        raise _reraise(e) from None


def steady_state(
    soil: Soil,
    wheel: Wheel,
    load: float,
    slip: float,
    slip_angle: float = 0.0,
    options: ModelOptions | None = None,
    tol: float | None = None,
) -> SteadyState:
    """Steady state under a vertical ``load`` [N] (the paper's Section 4 procedure).

    Solves for the mid-plane sinkage at which Fz = load on level ground for slip ratio ``slip`` in
    (-1, 1) and slip angle ``slip_angle`` [rad] in (-pi/2, pi/2) (vx = 1 m/s,
    vy = vx tan(slip_angle), wy from eq. 20). ``tol`` is the Fz tolerance [N], in
    (0, 0.01 load] (default 1e-6 * max(load, 1), at most 0.01 load). The core checks the
    arguments: a ValueError names ``load`` ((0, 1e8] N), ``slip`` ([-1, 1 - 1e-4 m / r]: closer
    to 1 the wheel would spin faster than the state check's 1e4 rad/s at vx = 1 m/s),
    ``slip_angle`` or ``tol``. Raises ValueError if no sinkage carries the load.
    """
    sc, wc, oc = _params(soil, wheel, options)
    ld = _as_float("steady_state", "load", load)
    if tol is None:
        tol = min(1e-6 * max(ld, 1.0), 1e-2 * ld) if math.isfinite(ld) and ld > 0 else 1e-6
    else:
        tol = _as_float("steady_state", "tol", tol)
    try:
        r = _wtim.steady_state(sc, wc, oc, ld, slip, slip_angle, tol)
    except ValueError as e:
        raise _reraise(e) from None
    return SteadyState(
        sinkage=r.sinkage, force=r.force, torque=r.torque, drawbar_pull=float(r.force[0]),
        driving_torque=float(-r.torque[1]), slip=r.slip, slip_angle=r.slip_angle,
        theta_f=r.theta_f, theta_r=r.theta_r, theta_m=r.theta_m, flags=r.flags)


def steady_kinematics(
    wheel: Wheel, slip: float, slip_angle: float = 0.0, speed: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """(velocity, angular_velocity) in Sigma2 of the steady-state runs (vx = speed,
    vy = speed tan(slip_angle), wy from eq. 20)."""
    _, v, w, _, _ = _wtim.state_steady(wheel._c, 0.0, speed, slip, slip_angle)
    return v, w


@dataclass(frozen=True)
class SlipSweep:
    """Steady-state results over a range of slips (one row per slip); numpy arrays.

    Columns: slip [-], sinkage [m], drawbar_pull (Fx) [N], driving_torque (-My) [N m],
    Fy [N], Fz [N], Mx [N m], Mz [N m], theta_f, theta_r, theta_m [rad]. ``load`` [N] and
    ``slip_angle`` [rad] are the sweep's settings. Rows whose solve failed hold NaN when the sweep
    ran with ``errors="nan"``.
    """

    slip: np.ndarray
    sinkage: np.ndarray
    drawbar_pull: np.ndarray
    driving_torque: np.ndarray
    Fy: np.ndarray
    Fz: np.ndarray
    Mx: np.ndarray
    Mz: np.ndarray
    theta_f: np.ndarray
    theta_r: np.ndarray
    theta_m: np.ndarray
    load: float = 0.0
    slip_angle: float = 0.0

    COLUMNS = ("slip", "sinkage", "drawbar_pull", "driving_torque", "Fy", "Fz", "Mx", "Mz",
               "theta_f", "theta_r", "theta_m")

    def __len__(self) -> int:
        return len(self.slip)

    def as_dict(self) -> dict[str, np.ndarray]:
        """Columns by name (the arrays themselves, not copies)."""
        return {k: getattr(self, k) for k in self.COLUMNS}

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the table as CSV with a header row (SI units, radians)."""
        cols = self.as_dict()
        with open(path, "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow(self.COLUMNS)
            for i in range(len(self)):
                wr.writerow([repr(float(cols[k][i])) for k in self.COLUMNS])


def slip_sweep(
    soil: Soil,
    wheel: Wheel,
    load: float,
    slips: Sequence[float] | np.ndarray,
    slip_angle: float = 0.0,
    options: ModelOptions | None = None,
    errors: str = "raise",
) -> SlipSweep:
    """:func:`steady_state` at each slip of ``slips``; returns a :class:`SlipSweep` table.

    ``errors="raise"`` (default) re-raises the first failure with the slip in the message;
    ``errors="nan"`` fills that row with NaN instead.
    """
    if errors not in ("raise", "nan"):
        raise ValueError(f"errors must be 'raise' or 'nan', got {errors!r}")
    s = np.asarray(slips, dtype=np.float64).reshape(-1)
    cols = {k: np.full(s.shape, np.nan) for k in SlipSweep.COLUMNS}
    cols["slip"] = s.copy()
    for i, si in enumerate(s):
        try:
            r = steady_state(soil, wheel, load, float(si), slip_angle, options)
        except ValueError as e:
            if errors == "raise":
                raise ValueError(f"slip = {si:g}: {e}") from None
            continue
        cols["sinkage"][i] = r.sinkage
        cols["drawbar_pull"][i] = r.drawbar_pull
        cols["driving_torque"][i] = r.driving_torque
        cols["Fy"][i] = r.force[1]
        cols["Fz"][i] = r.force[2]
        cols["Mx"][i] = r.torque[0]
        cols["Mz"][i] = r.torque[2]
        cols["theta_f"][i] = r.theta_f
        cols["theta_r"][i] = r.theta_r
        cols["theta_m"][i] = r.theta_m
    return SlipSweep(**cols, load=float(load), slip_angle=float(slip_angle))


def state_from_world(
    R01: np.ndarray,
    normal: Sequence[float] | np.ndarray,
    velocity: Sequence[float] | np.ndarray,
    carrier_angular_velocity: Sequence[float] | np.ndarray,
    spin: float,
    distance: float,
    radius: float,
) -> WorldState:
    """Wheel state in Sigma2 from world (Sigma0) quantities, eqs. (1-7).

    Args:
        R01: (3, 3) rotation Sigma1 -> Sigma0; its columns are the carrier axes in world
            coordinates, y1 the axle.
        normal: ground normal in Sigma0. velocity: wheel-centre velocity in Sigma0 [m/s].
        carrier_angular_velocity: carrier angular velocity in Sigma0 [rad/s].
        spin: wheel speed about y1 relative to the carrier [rad/s].
        distance: wheel centre to the ground plane along the normal [m] (negative below).
        radius: shear radius r [m].

    Returns:
        :class:`WorldState`; pass its fields to :func:`wheel_forces` and rotate the results
        back with ``R02 @ force``.
    """
    try:
        h, v, w, n, _up_z, R02 = _wtim.state_from_world(
            R01, normal, velocity, carrier_angular_velocity, spin, distance, radius)
    except ValueError as e:
        raise _reraise(e) from None
    # world up (0, 0, 1) of Sigma0 expressed in Sigma2 is the third row of R02
    return WorldState(h, v, w, n, R02[2].copy(), R02)


def state_from_axle(
    axle: Sequence[float] | np.ndarray,
    normal: Sequence[float] | np.ndarray,
    velocity: Sequence[float] | np.ndarray,
    angular_velocity: Sequence[float] | np.ndarray,
    distance: float,
    radius: float,
) -> WorldState:
    """Wheel state in Sigma2 from the wheel link's own world-frame quantities (no carrier frame).

    y2 is the wheel's rotation ``axle``, x2 = normalise(axle x normal) (tangent to the ground,
    forward), z2 = x2 x y2. ``velocity`` [m/s] and ``angular_velocity`` (total: carrier + spin)
    [rad/s] are the link's, in Sigma0; ``distance`` is the wheel centre's height above the
    ground's tangent plane along the normal [m]; ``radius`` the shear radius [m]. An axle
    parallel to the normal gives a no-contact state (sinkage -1e3) rather than an error.
    """
    try:
        h, v, w, n, _up_z, R02 = _wtim.state_from_axle(axle, normal, velocity, angular_velocity,
                                                       distance, radius)
    except ValueError as e:
        raise _reraise(e) from None
    return WorldState(h, v, w, n, R02[2].copy(), R02)


@dataclass(frozen=True, eq=False)
class HeightGrid:
    """A regular height grid in the world frame, the layout of Bullet heightfields.

    ``heights[iy, ix]`` [m] is the ground height at (x0 + ix dx, y0 + iy dy); each cell is split
    along its (ix+1, iy)-(ix, iy+1) diagonal, as Bullet does. The array is referenced, not
    copied: edit it in place (ruts, excavation) and the next call sees the change. It must be a
    C-contiguous float64 array of shape (ny, nx) with nx, ny >= 2.
    """

    heights: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float

    def __post_init__(self) -> None:
        h = self.heights
        if not (isinstance(h, np.ndarray) and h.dtype == np.float64 and h.ndim == 2
                and h.flags.c_contiguous):
            h = np.ascontiguousarray(h, dtype=np.float64)
            _freeze(self, "heights", h)
        for name in ("x0", "y0", "dx", "dy"):
            _freeze(self, name, _as_float("HeightGrid", name, getattr(self, name)))
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise ValueError(f"HeightGrid.heights must have shape (ny, nx) with nx, ny >= 2, "
                             f"got {h.shape}")
        if not (math.isfinite(self.x0) and math.isfinite(self.y0)):
            raise ValueError("HeightGrid.x0 and HeightGrid.y0 must be finite")
        for name in ("dx", "dy"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"HeightGrid.{name} = {v!r} is invalid: must be finite and > 0 m")
        if not np.isfinite(h).all():
            raise ValueError("HeightGrid.heights must be finite")

    def query(
        self, x: float | np.ndarray, y: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(height [m], unit upward normal (..., 3), outside) at the points (x, y); points
        outside the grid are clamped to its border and flagged ``outside``."""
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        if xa.ndim == 1 and xa.shape == ya.shape:  # the common case, without the reshapes
            return _wtim.grid_query(self.heights, self.x0, self.y0, self.dx, self.dy, xa, ya)
        shape = np.broadcast_shapes(xa.shape, ya.shape)
        xb = np.broadcast_to(xa, shape).reshape(-1)
        yb = np.broadcast_to(ya, shape).reshape(-1)
        h, n, o = _wtim.grid_query(self.heights, self.x0, self.y0, self.dx, self.dy, xb, yb)
        return h.reshape(shape), n.reshape(*shape, 3), o.reshape(shape)


def wheel_forces_world(
    grid: HeightGrid,
    soil: Soil | Sequence[Soil] | bytes,
    wheel: Wheel | Sequence[Wheel] | bytes,
    position: np.ndarray,
    axle: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    options: ModelOptions | None = None,
    *,
    soil_index: np.ndarray | Sequence[int] | None = None,
    wheel_index: np.ndarray | Sequence[int] | None = None,
    details: bool = True,
    out: WorldForces | None = None,
    preload: np.ndarray | None = None,
) -> WorldForces:
    """N wheels of a multibody model in one C call, everything in the world frame Sigma0.

    For each wheel: the ground height and normal under its centre come from ``grid``, the soil
    frame from its ``axle`` (:func:`state_from_axle`), and the Sigma2 forces are rotated back.

    Args:
        grid: the terrain. soil, wheel: as in :func:`wheel_forces_batch` (one, N, or M with an
            index array).
        position: (N, 3) wheel centres [m]; axle: (N, 3) rotation axes (any length > 0);
        velocity: (N, 3) wheel-centre velocities [m/s]; angular_velocity: (N, 3) total angular
            velocities of the wheel links [rad/s]; all in Sigma0.
        details: also return the Sigma2 results (``WorldForces.local``).
        out: preallocated :class:`WorldForces` (``WorldForces.empty(n, details)``), written in
            place and returned; its ``local`` decides whether details are written.
        preload: the compaction memory, a C-contiguous float64 array of the grid's shape [m]
            (see :func:`wheel_forces`' ``preload``; :func:`deform_grid` keeps it), read under
            each wheel centre like the heights; None: virgin soil everywhere.

    Returns:
        :class:`WorldForces`: world-frame force and torque about each wheel centre.
    """
    s = _pack_run(soil, Soil, "soil")
    w = _pack_run(wheel, Wheel, "wheel")
    if not isinstance(grid, HeightGrid):
        raise TypeError(f"grid must be a HeightGrid, got {type(grid).__name__}")
    try:
        return _wtim.forces_world(grid.heights, grid.x0, grid.y0, grid.dx, grid.dy, s,
                                  soil_index, w, wheel_index,
                                  None if options is None else options._c, position, axle,
                                  velocity, angular_velocity, out, details, preload)
    except AttributeError:
        if options is not None and not isinstance(options, ModelOptions):
            raise TypeError(
                f"options must be ModelOptions or None, got {type(options).__name__}") from None
        raise
    except ValueError as e:
        raise _reraise(e) from None


_MEM_DEF = _wtim.soil_memory_default()


@dataclass(frozen=True)
class SoilMemory:
    """How wheels change the soil (``wtimSoilMemory``, plastic memory and digging); defaults
    are the C library's. Validated on construction; the ranges are the core's.

    One type for the API (:func:`deform_grid`) and the simulation
    (:class:`~wtim_gym.sim.terrain.Terrain`).

    Attributes:
        dig_rate: depth excavated per metre of slip travel (|ωy r − vx|·t) at slip 1 [m/m], in
            [0, 1]; 0 turns digging off.
        dig_slip0: slip below which nothing is excavated [-], in [0, 1).
        max_dig: deepest excavation below the undisturbed surface [m], in [0, 100].
        spoil_length: the spoil lands over this length behind the patch, in wheel radii [-],
            in (0, 100].
        compaction: keep a compaction memory (multi-pass): soil a wheel compacted by d below
            the present surface reloads rigidly to the pressure it carried and yields along the
            virgin curve beyond it (the core's ``wtimState.preload``; Wong, *Theory of Ground
            Vehicles*, repetitive loading). A :class:`~wtim_gym.sim.terrain.Terrain` then keeps
            its ``preload`` grid; :func:`deform_grid` takes that grid as its ``preload``
            argument. Off (the default) a following wheel sinks into a rut floor as into fresh
            soil.
    """

    dig_rate: float = _MEM_DEF[0]
    dig_slip0: float = _MEM_DEF[1]
    max_dig: float = _MEM_DEF[2]
    spoil_length: float = _MEM_DEF[3]
    compaction: bool = False

    def __post_init__(self) -> None:
        check_bool(self.compaction, "SoilMemory.compaction")
        for f in ("dig_rate", "dig_slip0", "max_dig", "spoil_length"):
            _freeze(self, f, _as_float("SoilMemory", f, getattr(self, f)))
        try:
            _wtim.soil_memory_check(self.astuple())
        except ValueError as e:
            raise _reraise(e) from None

    def astuple(self) -> tuple[float, float, float, float]:
        """The four numbers of the core's ``wtimSoilMemory`` (``compaction`` is whether a
        preload grid is kept, not a field of it)."""
        return (self.dig_rate, self.dig_slip0, self.max_dig, self.spoil_length)


def deform_grid(
    grid: HeightGrid,
    wheel: Wheel | Sequence[Wheel] | bytes,
    position: np.ndarray,
    axle: np.ndarray,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    forces: WorldForces | WheelForcesBatch,
    dt: float,
    memory: SoilMemory | None = None,
    undisturbed: np.ndarray | None = None,
    *,
    wheel_index: np.ndarray | Sequence[int] | None = None,
    preload: np.ndarray | None = None,
) -> float:
    """Update ``grid.heights`` in place after a physics step of ``dt`` [s]: ruts behind each
    wheel's exit line and digging by slipping wheels (spoil put behind the patch).

    The wheels and their states are those passed to :func:`wheel_forces_world` for the step,
    ``forces`` its result (with ``details``). ``undisturbed``: the original surface (same shape
    as the grid), which bounds digging to ``memory.max_dig`` below it; None: no bound.
    ``preload``: the compaction memory to keep (a writable C-contiguous float64 array of the
    grid's shape [m], updated in place: a rut adds the depth it lowers a cell by, spoil resets
    it), to pass to the next :func:`wheel_forces_world`; None: no compaction memory.
    Returns the soil volume excavated [m^3].
    """
    if not isinstance(grid, HeightGrid):
        raise TypeError(f"grid must be a HeightGrid, got {type(grid).__name__}")
    local = forces.local if isinstance(forces, WorldForces) else forces
    if local is None:
        raise ValueError("forces must carry the Sigma2 details (wheel_forces_world(details=True))")
    w = _pack_run(wheel, Wheel, "wheel")
    mem = None if memory is None else memory.astuple()
    try:
        return _wtim.grid_deform(grid.heights, grid.x0, grid.y0, grid.dx, grid.dy, undisturbed,
                                 w, wheel_index, position, axle, velocity, angular_velocity,
                                 local, dt, mem, preload)
    except ValueError as e:
        raise _reraise(e) from None


def plate_forces(
    grid: HeightGrid,
    soil: Soil,
    plate_width: float,
    damping: float,
    position: np.ndarray,
    velocity: np.ndarray,
    area: np.ndarray | Sequence[float],
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Soil pressure on a flat body part (e.g. the chassis belly) sampled at N points.

    Point i at ``position[i]`` [m] moving at ``velocity[i]`` [m/s] (Sigma0) stands for ``area[i]``
    [m^2] of a plate of width ``plate_width`` [m]. Below the surface by z it is pushed out with
    Bekker's plate pressure (kc/b + kphi) z^n plus ``damping`` [Pa s/m] times the normal speed
    (never pulling), and resisted in sliding by at most (c + p tan phi) area, regularised below
    1 cm/s (stateless: a body pushed below that bound creeps at 1 cm/s x push / bound; see
    :func:`plate_forces_implicit` for a shear that holds).
    Returns (world-frame forces (N, 3) [N], number of points in contact).
    """
    if not isinstance(grid, HeightGrid):
        raise TypeError(f"grid must be a HeightGrid, got {type(grid).__name__}")
    if not isinstance(soil, Soil):
        raise TypeError(f"soil must be a Soil, got {type(soil).__name__}")
    f, n = _wtim.plate_forces(grid.heights, grid.x0, grid.y0, grid.dx, grid.dy, soil._c,
                              plate_width, damping, position, velocity, area, out)
    return f, n


def plate_forces_implicit(
    grid: HeightGrid,
    soil: Soil,
    plate_width: float,
    damping: float,
    shear_time: float,
    position: np.ndarray,
    velocity: np.ndarray,
    area: np.ndarray | Sequence[float],
    origin: Sequence[float],
    inertia: np.ndarray,
    wrench: Sequence[float],
    dt: float,
    shear: np.ndarray,
) -> tuple[np.ndarray, int]:
    """The plate of :func:`plate_forces` stepped implicitly with the rigid body carrying it, the
    soil's shear a state (the simulation's belly contact; ``wtim_plate_forces_implicit`` in
    ``wtim.h``, ``docs/physics.md`` "Belly contact").

    Per point the same pressure, and a shear that holds as well as slides: the soil's shear
    displacement ``shear[i]`` [m] (Sigma0; zero to start, advanced in place) loads an
    elastic-perfectly-plastic spring of stiffness (c + p tan phi) area / K with a damper of
    relaxation time ``shear_time`` [s], capped at (c + p tan phi) area. The forces are those at
    the end of a step of ``dt`` [s] of the body (linearised backward Euler): ``origin`` [m] is
    its reference point, ``inertia`` its (6, 6) spatial inertia about it ([[m I, -m [c]x],
    [m [c]x, I_o]], kg, kg m, kg m^2; Sigma0), ``wrench`` the other forces on it (force [N],
    torque about origin [N m]; Sigma0); velocities are those of the points now.

    Args:
        shear: a writeable C-contiguous float64 array (N, 3), the state.
    Returns (world-frame forces (N, 3) [N], number of points in contact).
    """
    if not isinstance(grid, HeightGrid):
        raise TypeError(f"grid must be a HeightGrid, got {type(grid).__name__}")
    if not isinstance(soil, Soil):
        raise TypeError(f"soil must be a Soil, got {type(soil).__name__}")
    f, n = _wtim.plate_forces_implicit(grid.heights, grid.x0, grid.y0, grid.dx, grid.dy,
                                       soil._c, plate_width, damping, shear_time, position,
                                       velocity, area, origin, inertia, wrench, dt, shear)
    return f, n


def grouser_ratio(n_grousers: int, thickness: float, tip_radius: float) -> float:
    """Grouser tip area ratio mu = n_grousers * thickness / (2 pi r_tip), eq. (43) generalised.

    Args:
        n_grousers: number of grousers around the wheel. thickness: grouser (lug) thickness at
        the tip [m]. tip_radius: radius at the grouser tips [m]. Returns mu in [0, 1].
    """
    return _wtim.grouser_ratio(_as_int("grouser_ratio", "n_grousers", n_grousers),
                               thickness, tip_radius)

"""Calibrate WTIM to measured single-wheel data: bounded least squares on steady states.

The measured points are steady single-wheel runs (a testbed carriage at a fixed slip ratio and
slip angle under a vertical load). Each point is predicted by
:func:`wtim_gym.terramechanics.steady_state` (the paper's Section 4 procedure) and chosen fields
of :class:`~wtim_gym.terramechanics.Soil` and :class:`~wtim_gym.terramechanics.ModelOptions` are
fitted so that drawbar pull, lateral force, sinkage (and driving torque when measured) match.

Data (:func:`read_csv`, schema in ``docs/validation.md``, "Calibration on measured data"): one row
per point, columns ``slip_angle_deg, slip, load_N, drawbar_pull_N, lateral_force_N,
sinkage_mm`` and optionally ``driving_torque_Nm``, ``rim_speed_mm_s``, ``weight``. Signs are the
model's frame Sigma2 (``terramechanics`` module docstring): drawbar pull Fx along the heading,
lateral force Fy along the axle to the left (negative for a positive slip angle), driving torque
-My, sinkage the mid-plane sinkage below the undisturbed surface; ``lateral_sign="opposite"``
flips Fy for sources that report it the other way. Further columns named
``<quantity>_<label>_<unit>`` (e.g. ``drawbar_pull_peer_model_N``) are another model's
predictions, scored on the same points for comparison.

Example::

    from wtim_gym.calibration import calibrate, read_csv
    from wtim_gym.terramechanics import Soil, Wheel
    data = read_csv("cmu_smooth_wheel.csv", lateral_sign="opposite")
    res = calibrate(data, soil, Wheel(0.058, 0.05), None, fit=("a0", "a1", "b0", "n1", "n2"),
                    train={"slip_angle_deg": [0, 30]}, holdout={"slip_angle_deg": [15, 45]})
    res.stats["holdout"]["drawbar_pull"]["r2"], res.parameters, res.uncertainty

Needs scipy (``pip install "wtim_gym[calibration]"``).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wtim_gym.terramechanics import ModelOptions, Soil, Wheel, steady_state

__all__ = [
    "CalibrationError",
    "CalibrationResult",
    "CalibrationWarning",
    "MeasuredData",
    "PARAMETERS",
    "QUANTITIES",
    "REQUIRED_COLUMNS",
    "OPTIONAL_COLUMNS",
    "ParameterSpec",
    "calibrate",
    "leave_one_out",
    "predict",
    "read_csv",
    "select_rows",
]


class CalibrationError(ValueError):
    """Bad data, a bad selection, or a parameter the data or the options cannot identify."""


class CalibrationWarning(UserWarning):
    """A fit that ran but deserves a look (a parameter at its bound, excluded rows, ...)."""


# ----------------------------------------------------------------------------------------------
# Schema
# ----------------------------------------------------------------------------------------------

#: Required CSV columns (units in the names: degrees, N, mm).
REQUIRED_COLUMNS: tuple[str, ...] = (
    "slip_angle_deg", "slip", "load_N", "drawbar_pull_N", "lateral_force_N", "sinkage_mm",
)
#: Optional CSV columns.
OPTIONAL_COLUMNS: tuple[str, ...] = ("driving_torque_Nm", "rim_speed_mm_s", "weight")

#: Fitted quantities: name -> (CSV column, factor CSV unit -> SI, CSV unit).
QUANTITIES: dict[str, tuple[str, float, str]] = {
    "drawbar_pull": ("drawbar_pull_N", 1.0, "N"),
    "lateral_force": ("lateral_force_N", 1.0, "N"),
    "sinkage": ("sinkage_mm", 1e-3, "mm"),
    "driving_torque": ("driving_torque_Nm", 1.0, "Nm"),
}

# column stem -> (the schema's unit, other units it might be given in)
_UNITS: dict[str, tuple[str, frozenset[str]]] = {
    "slip_angle": ("deg", frozenset({"rad", "mrad", "degree", "degrees"})),
    "load": ("N", frozenset({"kN", "mN", "kg", "kgf", "lbf", "g"})),
    "drawbar_pull": ("N", frozenset({"kN", "mN", "kgf", "lbf"})),
    "lateral_force": ("N", frozenset({"kN", "mN", "kgf", "lbf"})),
    "sinkage": ("mm", frozenset({"m", "cm", "um", "in"})),
    "driving_torque": ("Nm", frozenset({"N_m", "Nmm", "N_mm", "kNm", "mNm"})),
    "rim_speed": ("mm_s", frozenset({"m_s", "cm_s", "rad_s", "mm_min"})),
}

#: Largest slip angle the steady-state solver accepts [rad] (vx = cos(beta) > 0 in eq. 20).
MAX_SLIP_ANGLE = 1.5


@dataclass(frozen=True)
class MeasuredData:
    """Measured single-wheel points (one per row), as read from the CSV schema.

    ``columns`` holds every CSV column as float64 arrays in the CSV's units and signs (missing
    cells NaN); the properties give the model's quantities in SI units and the model's frame.

    Attributes:
        columns: column name -> values (CSV units).
        lateral_sign: +1 when the source's lateral force is the model's Fy, -1 when opposite.
        source: where the data came from (a path or "").
        header: the CSV's leading ``#`` comment lines.
    """

    columns: Mapping[str, np.ndarray]
    lateral_sign: float = 1.0
    source: str = ""
    header: str = ""

    def __post_init__(self) -> None:
        cols = {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in self.columns.items()}
        object.__setattr__(self, "columns", cols)
        if self.lateral_sign not in (1.0, -1.0):
            raise CalibrationError(f"lateral_sign must be +1 or -1, got {self.lateral_sign!r}")
        _check_schema(cols, self.source)

    def __len__(self) -> int:
        return len(self.columns["slip"])

    @property
    def slip_angle(self) -> np.ndarray:
        """Slip angle beta [rad]."""
        return np.radians(self.columns["slip_angle_deg"])

    @property
    def slip(self) -> np.ndarray:
        """Slip ratio s of eq. (20) [-], in [-1, 1]."""
        return self.columns["slip"]

    @property
    def load(self) -> np.ndarray:
        """Vertical wheel load [N]."""
        return self.columns["load_N"]

    @property
    def weight(self) -> np.ndarray:
        """Row weights [-] (the ``weight`` column, else 1)."""
        w = self.columns.get("weight")
        return np.ones(len(self)) if w is None else w

    def quantities(self) -> list[str]:
        """The fitted quantities this data set measures."""
        return [q for q, (col, _, _) in QUANTITIES.items() if col in self.columns
                and np.isfinite(self.columns[col]).any()]

    def measured(self, quantity: str) -> np.ndarray:
        """A quantity in SI units and the model's frame (Fy sign applied), NaN where missing."""
        col, factor, _ = QUANTITIES[quantity]
        v = self.columns[col] * factor
        return v * self.lateral_sign if quantity == "lateral_force" else v

    def references(self) -> dict[str, dict[str, np.ndarray]]:
        """Other models' predictions in the file: label -> quantity -> values (SI, model frame).

        A column ``<quantity column stem>_<label>_<unit>`` with the schema's unit, e.g.
        ``sinkage_peer_model_mm``, is the prediction of model ``label`` for that quantity.
        """
        out: dict[str, dict[str, np.ndarray]] = {}
        for name, values in self.columns.items():
            for q, (col, factor, unit) in QUANTITIES.items():
                stem = col[: -len(unit) - 1]
                if name != col and name.startswith(stem + "_") and name.endswith("_" + unit):
                    label = name[len(stem) + 1: -len(unit) - 1]
                    if not label:
                        continue
                    v = values * factor
                    if q == "lateral_force":
                        v = v * self.lateral_sign
                    out.setdefault(label, {})[q] = v
        return out

    def subset(self, mask: np.ndarray) -> MeasuredData:
        """The rows where ``mask`` is true."""
        m = np.asarray(mask, dtype=bool)
        return MeasuredData({k: v[m] for k, v in self.columns.items()}, self.lateral_sign,
                            self.source, self.header)


def _check_schema(cols: Mapping[str, np.ndarray], src: str) -> None:
    where = f"{src}: " if src else ""
    # a known quantity given in another unit (sinkage_m, slip_angle_rad, load_kN, ...)
    for stem, (unit, others) in _UNITS.items():
        want = f"{stem}_{unit}"
        for name in cols:
            if name.startswith(stem + "_") and name != want and name[len(stem) + 1:] in others:
                raise CalibrationError(
                    f"{where}column {name!r} has unit {name[len(stem) + 1:]!r}, but the schema "
                    f"wants {want!r} (in {unit}); convert the column and rename it")
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if missing:
        raise CalibrationError(
            f"{where}missing required column(s) {', '.join(missing)}; the schema is "
            f"{', '.join(REQUIRED_COLUMNS)} (optional: {', '.join(OPTIONAL_COLUMNS)})")
    n = len(cols["slip"])
    if n == 0:
        raise CalibrationError(f"{where}no data rows")
    for name, v in cols.items():
        if len(v) != n:
            raise CalibrationError(f"{where}column {name!r} has {len(v)} values, not {n}")
    for name in ("slip_angle_deg", "slip", "load_N"):
        bad = np.flatnonzero(~np.isfinite(cols[name]))
        if bad.size:
            raise CalibrationError(f"{where}column {name!r} is empty or not a number in data "
                                   f"row {bad[0] + 1}")
    s = cols["slip"]
    if np.any(np.abs(s) > 1.0):
        i = int(np.flatnonzero(np.abs(s) > 1.0)[0])
        raise CalibrationError(
            f"{where}slip = {s[i]:g} in data row {i + 1}: the slip ratio of eq. (20) is in "
            "[-1, 1] (a ratio, not a percentage)")
    b = cols["slip_angle_deg"]
    if np.any(np.abs(b) > 90.0):
        i = int(np.flatnonzero(np.abs(b) > 90.0)[0])
        raise CalibrationError(f"{where}slip_angle_deg = {b[i]:g} in data row {i + 1} is "
                               "outside [-90, 90] deg")
    ld = cols["load_N"]
    if np.any(ld <= 0.0):
        i = int(np.flatnonzero(ld <= 0.0)[0])
        raise CalibrationError(f"{where}load_N = {ld[i]:g} in data row {i + 1} must be > 0 N")
    w = cols.get("weight")
    if w is not None and (np.any(~np.isfinite(w)) or np.any(w < 0.0)):
        raise CalibrationError(f"{where}column 'weight' must be finite and >= 0")


def read_csv(path: str | os.PathLike[str], *, lateral_sign: str | float = "model") -> MeasuredData:
    """Read measured points in the CSV schema (``#`` lines are comments).

    Args:
        path: the CSV file.
        lateral_sign: ``"model"`` (or +1) when ``lateral_force_N`` is the model's Fy (negative
            for a positive slip angle), ``"opposite"`` (or -1) when the source reports it the
            other way round.

    Raises :class:`CalibrationError` for a missing column, a column in the wrong unit, a
    non-number or an out-of-range value (naming the column and data row).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"data file not found: {p}")
    sign = _lateral_sign(lateral_sign)
    header: list[str] = []
    with open(p, newline="") as fh:
        lines = []
        for line in fh:
            if line.lstrip().startswith("#"):
                if not lines:
                    header.append(line.rstrip("\n"))
                continue
            if line.strip():
                lines.append(line)
    rows = list(csv.reader(lines))
    if not rows:
        raise CalibrationError(f"{p}: no header row")
    names = [h.strip() for h in rows[0]]
    if len(set(names)) != len(names):
        raise CalibrationError(f"{p}: duplicate column names in {names}")
    cols: dict[str, list[float]] = {n: [] for n in names}
    for i, r in enumerate(rows[1:], start=1):
        if len(r) != len(names):
            raise CalibrationError(f"{p}: data row {i} has {len(r)} cells, the header {len(names)}")
        for n, cell in zip(names, r, strict=True):
            cell = cell.strip()
            if cell == "" or cell.lower() in ("nan", "na"):
                cols[n].append(math.nan)
                continue
            try:
                cols[n].append(float(cell))
            except ValueError:
                raise CalibrationError(f"{p}: column {n!r}, data row {i}: {cell!r} is not a "
                                       "number") from None
    return MeasuredData(cols, sign, str(p), "\n".join(header))


def _lateral_sign(value: str | float) -> float:
    if isinstance(value, str):
        table = {"model": 1.0, "opposite": -1.0}
        if value.lower() not in table:
            raise CalibrationError(f"lateral_sign must be 'model' or 'opposite', got {value!r}")
        return table[value.lower()]
    if value in (1, -1):
        return float(value)
    raise CalibrationError(f"lateral_sign must be 'model', 'opposite', +1 or -1, got {value!r}")


def _as_data(data: MeasuredData | str | os.PathLike[str] | Mapping[str, Any],
             lateral_sign: str | float | None) -> MeasuredData:
    if isinstance(data, MeasuredData):
        if lateral_sign is not None and _lateral_sign(lateral_sign) != data.lateral_sign:
            return dataclasses.replace(data, lateral_sign=_lateral_sign(lateral_sign))
        return data
    sign = "model" if lateral_sign is None else lateral_sign
    if isinstance(data, str | os.PathLike):
        return read_csv(data, lateral_sign=sign)
    if isinstance(data, Mapping):
        return MeasuredData(dict(data), _lateral_sign(sign))
    raise TypeError(f"data must be MeasuredData, a CSV path or a mapping of columns, got "
                    f"{type(data).__name__}")


def select_rows(data: MeasuredData, selection: Mapping[str, Any] | np.ndarray | Sequence[bool],
                *, what: str = "selection") -> np.ndarray:
    """Boolean mask of the rows a selection picks.

    ``selection`` is a boolean array (one per row) or a mapping column -> value(s), in the CSV's
    units, e.g. ``{"slip_angle_deg": [15, 45]}``; a row is selected when, for every key, its
    value equals one of the listed values (within 1e-9 relative). Raises
    :class:`CalibrationError` for an unknown column or a value that matches no row.
    """
    n = len(data)
    if not isinstance(selection, Mapping):
        m = np.asarray(selection)
        if m.dtype != bool or m.shape != (n,):
            raise CalibrationError(f"{what}: a row mask must be a bool array of {n} values")
        return m.copy()
    mask = np.ones(n, dtype=bool)
    if not selection:
        raise CalibrationError(f"{what}: empty selection")
    for col, values in selection.items():
        if col not in data.columns:
            raise CalibrationError(f"{what}: no column {col!r} (columns: "
                                   f"{', '.join(data.columns)})")
        vals = np.atleast_1d(np.asarray(values, dtype=np.float64))
        if vals.size == 0:
            raise CalibrationError(f"{what}: no values for {col!r}")
        have = data.columns[col]
        hit = np.zeros(n, dtype=bool)
        for v in vals:
            h = np.isclose(have, v, rtol=1e-9, atol=1e-9)
            if not h.any():
                present = ", ".join(f"{x:g}" for x in np.unique(have[np.isfinite(have)]))
                raise CalibrationError(f"{what}: {col} = {v:g} matches no row (values: "
                                       f"{present})")
            hit |= h
        mask &= hit
    return mask


# ----------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ParameterSpec:
    """A fittable field: its owner (``"soil"`` or ``"options"``), default bounds in SI units,
    whether it is fitted in log space (moduli spanning decades), its unit."""

    name: str
    owner: str
    lower: float
    upper: float
    log: bool
    unit: str


def _spec(name: str, owner: str, lo: float, hi: float, log: bool, unit: str) -> ParameterSpec:
    return ParameterSpec(name, owner, lo, hi, log, unit)


#: Every fittable field with its default bounds (override with ``calibrate(bounds=...)``).
PARAMETERS: dict[str, ParameterSpec] = {s.name: s for s in (
    _spec("a0", "options", 0.0, 1.0, False, "-"),
    _spec("a1", "options", -1.0, 1.0, False, "-"),
    _spec("b0", "options", -1.0, 0.0, False, "-"),
    _spec("b1", "options", -1.0, 1.0, False, "-"),
    _spec("lam", "options", 0.0, 1.0, False, "-"),
    _spec("lam0", "options", 0.0, 2.0, False, "-"),
    _spec("lam1", "options", -2.0, 2.0, False, "-"),
    _spec("c", "soil", 0.0, 1e5, False, "Pa"),
    _spec("phi", "soil", 0.05, 1.3, False, "rad"),
    _spec("n", "soil", 0.2, 2.5, False, "-"),
    _spec("n1", "soil", -1.5, 1.5, False, "-"),
    _spec("n2", "soil", -1.5, 1.5, False, "-"),
    _spec("kc", "soil", -1e6, 1e7, False, "N/m^(n+1)"),
    _spec("kphi", "soil", 1e3, 1e10, True, "N/m^(n+2)"),
    _spec("K", "soil", 1e-4, 0.2, True, "m"),
    _spec("Kt", "soil", 1e-4, 0.2, True, "m"),
    _spec("Kl", "soil", 1e-4, 0.2, True, "m"),
    _spec("Kr", "soil", 0.05, 1.0, False, "-"),
    _spec("Kw", "soil", 1e-4, 0.2, True, "m"),
    _spec("Krt", "soil", 0.05, 1.0, False, "-"),
    _spec("Kwt", "soil", 1e-4, 0.2, True, "m"),
    _spec("Krl", "soil", 0.05, 1.0, False, "-"),
    _spec("Kwl", "soil", 1e-4, 0.2, True, "m"),
    _spec("kc_reece", "soil", -1e4, 1e4, False, "-"),
    _spec("kphi_reece", "soil", 1.0, 1e5, True, "-"),
    _spec("gamma", "soil", 1e3, 3e4, False, "N/m^3"),
)}

_NOT_FITTABLE = {
    "n_theta": "a numerical setting", "n_y": "a numerical setting", "n_rs": "a numerical setting",
    "panels": "a numerical setting", "omega_reg": "a numerical regularisation",
    "v_eps": "a numerical regularisation", "v_blend": "a numerical regularisation",
    "exit_angle": "a model choice (a string)", "shear": "a model choice (a string)",
    "shear_law": "a model choice (a string)", "pressure": "a model choice (a string)",
    "quadrature": "a model choice (a string)", "side_walls": "a model choice (a bool)",
    "name": "free text", "radius": "wheel geometry (measured, not fitted)",
    "width": "wheel geometry (measured, not fitted)",
    "grouser_height": "wheel geometry (measured, not fitted)",
    "grouser_ratio": "wheel geometry (measured, not fitted)",
}


def _current(name: str, soil: Soil, options: ModelOptions) -> float:
    """A parameter's effective value (None fields resolved as the C core does)."""
    spec = PARAMETERS[name]
    if spec.owner == "options":
        return float(getattr(options, name))
    v = getattr(soil, name)
    if v is not None:
        return float(v)
    fallback = {"n2": soil.n1, "Kt": soil.K, "Kl": soil.K, "Kr": 1.0,
                "Krt": soil.Kr if soil.Kr is not None else 1.0,
                "Krl": soil.Kr if soil.Kr is not None else 1.0,
                "Kw": math.nan, "Kwt": soil.Kw, "Kwl": soil.Kw,
                "kc_reece": math.nan, "kphi_reece": math.nan}
    f = fallback.get(name, math.nan)
    return math.nan if f is None else float(f)


def _relevance(name: str, options: ModelOptions) -> str | None:
    """Why a parameter cannot act under ``options`` (None: it can)."""
    o = options
    linear = (o.exit_angle == "linear", "exit_angle='linear'")
    lam_slip = (o.exit_angle == "lambda_slip", "exit_angle='lambda_slip'")
    aniso_janosi = (o.shear == "anisotropic" and o.shear_law == "janosi",
                    "shear='anisotropic', shear_law='janosi'")
    # the side walls' shear (eqs. 37-42) is isotropic: under shear_law='wong' it uses Kr, Kw
    # in either shear mode, and its compression ramp uses K under either law
    iso_wong = (o.shear_law == "wong" and (o.shear == "isotropic" or o.side_walls),
                "shear_law='wong' and shear='isotropic' or side_walls=True")
    aniso_wong = (o.shear == "anisotropic" and o.shear_law == "wong",
                  "shear='anisotropic', shear_law='wong'")
    reece = (o.pressure == "reece", "pressure='reece'")
    bekker = (o.pressure == "bekker" or o.exit_angle == "lambda_slip", "pressure='bekker'")
    need = {
        "b0": linear, "b1": linear,
        "lam": (o.exit_angle == "lambda", "exit_angle='lambda'"),
        "lam0": lam_slip, "lam1": lam_slip,
        "Kt": aniso_janosi, "Kl": aniso_janosi,
        "Kr": iso_wong, "Kw": iso_wong,
        "Krt": aniso_wong, "Kwt": aniso_wong, "Krl": aniso_wong, "Kwl": aniso_wong,
        "K": (o.shear_law == "janosi" or o.side_walls,
              "shear_law='janosi' or side_walls=True"),
        "kc_reece": reece, "kphi_reece": reece,
        "kc": bekker, "kphi": bekker,
        "gamma": (o.side_walls or o.pressure == "reece", "side_walls=True or pressure='reece'"),
    }
    if name in need and not need[name][0]:
        return f"{name} only acts with {need[name][1]}"
    return None


def _check_fit_names(fit: Sequence[str], options: ModelOptions) -> tuple[str, ...]:
    if isinstance(fit, str):
        fit = tuple(f.strip() for f in fit.split(",") if f.strip())
    names = tuple(fit)
    if not names:
        raise CalibrationError("fit: no parameter to fit")
    if len(set(names)) != len(names):
        raise CalibrationError(f"fit: a parameter is listed twice in {names}")
    for n in names:
        if n in _NOT_FITTABLE:
            raise CalibrationError(f"fit: {n!r} is not fittable ({_NOT_FITTABLE[n]}); fittable: "
                                   f"{', '.join(PARAMETERS)}")
        if n not in PARAMETERS:
            raise CalibrationError(f"fit: unknown parameter {n!r}; fittable: "
                                   f"{', '.join(PARAMETERS)}")
        why = _relevance(n, options)
        if why:
            raise CalibrationError(f"fit: {why} (options: exit_angle={options.exit_angle!r}, "
                                   f"shear={options.shear!r}, shear_law={options.shear_law!r}, "
                                   f"pressure={options.pressure!r}, "
                                   f"side_walls={options.side_walls})")
    return names


def _check_identifiable(names: Sequence[str], slip: np.ndarray, beta: np.ndarray,
                        have_lateral: bool, soil: Soil, n_residuals: int) -> None:
    """Errors for parameters the training points cannot determine."""
    skid_separate = "n2" in names or soil.n2 is not None
    if "n2" in names and not np.any(slip < 0.0):
        raise CalibrationError("fit: n2 (the skid coefficient, s < 0) cannot be identified: the "
                               "training split has no skid points (slip < 0)")
    if "n1" in names:
        side = slip > 0.0 if skid_separate else slip != 0.0
        if not np.any(side):
            raise CalibrationError(
                "fit: n1 cannot be identified: the training split has no "
                + ("driving points (slip > 0)" if skid_separate else "points with slip != 0"))
    for n in ("a1", "b1", "lam1"):
        if n in names and len(np.unique(slip)) < 2:
            raise CalibrationError(f"fit: {n} (a slip coefficient) needs at least two distinct "
                                   "slips in the training split")
    for n in ("Kl", "Krl", "Kwl"):
        if n in names and not (have_lateral and np.any(beta != 0.0)):
            raise CalibrationError(f"fit: {n} (lateral shear) needs training points with a "
                                   "slip angle != 0 and a measured lateral force")
    if n_residuals <= len(names):
        raise CalibrationError(f"fit: {len(names)} parameters but only {n_residuals} measured "
                               "values in the training split")


# ----------------------------------------------------------------------------------------------
# Model evaluation
# ----------------------------------------------------------------------------------------------

def _build(values: Mapping[str, float], soil: Soil, options: ModelOptions
           ) -> tuple[Soil, ModelOptions]:
    s_kw = {k: v for k, v in values.items() if PARAMETERS[k].owner == "soil"}
    o_kw = {k: v for k, v in values.items() if PARAMETERS[k].owner == "options"}
    return (soil.replace(**s_kw) if s_kw else soil,
            options.replace(**o_kw) if o_kw else options)


def predict(data: MeasuredData, soil: Soil, wheel: Wheel, options: ModelOptions | None = None
            ) -> tuple[dict[str, np.ndarray], list[str]]:
    """Steady-state predictions at every row of ``data``.

    Returns (quantity -> values in SI units and the model's frame, NaN where the solve failed;
    per-row status, "ok" or the error). Rows outside the solver's domain (|slip angle| >= 1.5
    rad, slip = 1) are NaN with that status.
    """
    opts = options or ModelOptions()
    n = len(data)
    out = {q: np.full(n, np.nan) for q in QUANTITIES}
    status = ["ok"] * n
    beta, slip, load = data.slip_angle, data.slip, data.load
    for i in range(n):
        try:
            r = steady_state(soil, wheel, float(load[i]), float(slip[i]), float(beta[i]), opts)
        except ValueError as exc:
            status[i] = f"error: {exc}"
            continue
        out["drawbar_pull"][i] = r.drawbar_pull
        out["lateral_force"][i] = float(r.force[1])
        out["sinkage"][i] = r.sinkage
        out["driving_torque"][i] = r.driving_torque
    return out, status


def _metrics(y: np.ndarray, m: np.ndarray) -> dict[str, float]:
    ok = np.isfinite(y) & np.isfinite(m)
    n = int(ok.sum())
    if n == 0:
        return {"r2": math.nan, "rmse": math.nan, "n": 0}
    e = m[ok] - y[ok]
    sst = float(np.sum((y[ok] - y[ok].mean()) ** 2))
    sse = float(np.sum(e ** 2))
    return {"r2": 1.0 - sse / sst if sst > 0.0 else math.nan,
            "rmse": math.sqrt(sse / n), "n": n}


# ----------------------------------------------------------------------------------------------
# Result
# ----------------------------------------------------------------------------------------------

@dataclass
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes:
        parameters: fitted values (SI units, radians), by field name.
        uncertainty: their standard errors (same units); ``uncertainty_method`` says how
            ("jacobian": s^2 (J^T J)^-1 at the optimum; "bootstrap": spread over row resamples).
        start, bounds: the first start and the bounds used.
        soil, wheel, options: the calibrated Soil, the Wheel, the calibrated ModelOptions.
        stats: split ("train", "holdout", "other" when rows are in neither) -> quantity ->
            {"r2", "rmse" (SI units: N, m, N m), "n"}.
        reference_stats: another model's columns in the data (label) -> split -> quantity ->
            the same metrics on the same points.
        table: one dict per row: the CSV's columns, ``split``, ``model_<column>`` in the CSV's
            units and signs, and ``status``.
        quantities: the quantities fitted. cost: final 0.5 sum of squared scaled residuals.
        nfev: model evaluations (all starts). fit_time_s: wall time of the fit.
        starts: per start, its initial values, final cost and nfev.
        warnings: the warnings raised (also issued as :class:`CalibrationWarning`).
    """

    parameters: dict[str, float]
    uncertainty: dict[str, float]
    uncertainty_method: str
    start: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    soil: Soil
    wheel: Wheel
    options: ModelOptions
    stats: dict[str, dict[str, dict[str, float]]]
    reference_stats: dict[str, dict[str, dict[str, dict[str, float]]]]
    table: list[dict[str, Any]]
    quantities: tuple[str, ...]
    cost: float
    nfev: int
    fit_time_s: float
    starts: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    lateral_sign: float = 1.0

    def r2(self, quantity: str, split: str = "holdout") -> float:
        """R^2 of ``quantity`` on ``split``."""
        return self.stats[split][quantity]["r2"]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (no per-point table)."""
        return {
            "parameters": self.parameters,
            "uncertainty": self.uncertainty,
            "uncertainty_method": self.uncertainty_method,
            "units": {k: PARAMETERS[k].unit for k in self.parameters},
            "start": self.start,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "quantities": list(self.quantities),
            "stats": self.stats,
            "reference_stats": self.reference_stats,
            "stats_units": {"drawbar_pull": "N", "lateral_force": "N", "sinkage": "m",
                            "driving_torque": "N m"},
            "cost": self.cost,
            "nfev": self.nfev,
            "fit_time_s": self.fit_time_s,
            "starts": self.starts,
            "warnings": self.warnings,
            "lateral_sign": self.lateral_sign,
            "n_points": {s: sum(1 for r in self.table if r["split"] == s)
                         for s in ("train", "holdout", "other", "excluded")},
        }

    def write_table(self, path: str | os.PathLike[str]) -> Path:
        """Write the per-point table as CSV."""
        p = Path(path)
        keys: list[str] = []
        for r in self.table:
            keys.extend(k for k in r if k not in keys)
        with open(p, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=keys)
            wr.writeheader()
            for r in self.table:
                wr.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in r.items()})
        return p


# ----------------------------------------------------------------------------------------------
# Fit
# ----------------------------------------------------------------------------------------------

def _scale(y: np.ndarray) -> float:
    """The spread a quantity's residuals are divided by (its std over the training points)."""
    y = y[np.isfinite(y)]
    if y.size == 0:
        return 1.0
    sd = float(np.std(y))
    rms = float(np.sqrt(np.mean(y ** 2)))
    big = max(sd, rms)
    if big == 0.0:
        return 1.0
    return sd if sd > 1e-3 * big else big


def calibrate(
    data: MeasuredData | str | os.PathLike[str] | Mapping[str, Any],
    soil: Soil,
    wheel: Wheel,
    options: ModelOptions | None = None,
    fit: Sequence[str] = ("a0", "a1", "b0"),
    holdout: Mapping[str, Any] | np.ndarray | None = None,
    weights: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
    *,
    train: Mapping[str, Any] | np.ndarray | None = None,
    quantities: Sequence[str] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    start: Mapping[str, float] | None = None,
    starts: int = 4,
    seed: int = 0,
    lateral_sign: str | float | None = None,
    bootstrap: int = 0,
    max_nfev: int = 100,
    progress: Callable[[str], None] | None = None,
) -> CalibrationResult:
    """Fit fields of ``soil`` and ``options`` to measured steady single-wheel points.

    Minimises, over the training rows, sum_q sum_i w_i w_q ((model_qi - measured_qi) / S_q)^2
    with bounded least squares (``scipy.optimize.least_squares``, trust-region reflective) from
    ``starts`` starts: the first at the given values, the rest drawn uniformly within the bounds
    (log-uniformly for moduli) by ``numpy.random.default_rng(seed)``; the best is kept. S_q is
    the spread (std) of quantity q over the training points, so that forces [N] and sinkage [m]
    count alike; a failed steady state counts as a residual of 10 S_q.

    Args:
        data: :class:`MeasuredData`, a CSV path (:func:`read_csv`) or a mapping of columns.
        soil, wheel, options: the model to calibrate (options None: defaults).
        fit: field names of Soil / ModelOptions to fit (:data:`PARAMETERS`), e.g.
            ("a0", "a1", "b0", "n1", "n2"); a comma-separated string works too.
        holdout: rows kept out of the fit and scored separately, a mapping column -> values
            (CSV units), e.g. {"slip_angle_deg": [15, 45]}, or a bool mask (:func:`select_rows`).
        weights: a mapping quantity -> factor w_q (e.g. {"sinkage": 2.0}) or one weight per row
            w_i (default: the ``weight`` column, else 1).
        train: rows to fit (same forms as ``holdout``); default every row not held out.
            Rows in neither are predicted and scored as split "other".
        quantities: the quantities to fit (default every measured one of :data:`QUANTITIES`).
        bounds: per-parameter (lower, upper) overriding :data:`PARAMETERS` (SI units).
        start: per-parameter first-start values (default: the given soil / options').
        starts: number of starts (>= 1). seed: seed of the random starts.
        lateral_sign: override the data's lateral-force sign convention ("model"/"opposite").
        bootstrap: when > 0, the uncertainty is the std over this many refits on training rows
            resampled with replacement (each from the optimum); else from the Jacobian.
        max_nfev: evaluation budget per start.
        progress: called with one-line progress messages (e.g. ``print`` to stderr).

    Returns:
        :class:`CalibrationResult`.

    Raises:
        CalibrationError: an unknown or non-fittable field, a parameter the options or the
            training points cannot identify (e.g. n2 without skid points), an empty split, bad
            bounds. Rows outside the solver's domain (|slip angle| >= 1.5 rad, i.e. beyond
            ~86 deg, or slip = 1) are excluded with a :class:`CalibrationWarning`.
    """
    try:
        from scipy.optimize import least_squares
    except ImportError as exc:  # pragma: no cover - scipy is in the test extra
        raise ImportError("wtim_gym.calibration needs scipy: pip install "
                          "'wtim_gym[calibration]'") from exc
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    d = _as_data(data, lateral_sign)
    opts = options if options is not None else ModelOptions()
    if not isinstance(soil, Soil) or not isinstance(wheel, Wheel):
        raise TypeError("soil must be a Soil and wheel a Wheel")
    if not isinstance(opts, ModelOptions):
        raise TypeError(f"options must be ModelOptions or None, got {type(opts).__name__}")
    names = _check_fit_names(fit, opts)
    notes: list[str] = []

    def warn(msg: str) -> None:
        notes.append(msg)
        warnings.warn(msg, CalibrationWarning, stacklevel=3)

    # --- splits
    n = len(d)
    excluded = (np.abs(d.slip_angle) >= MAX_SLIP_ANGLE) | (d.slip >= 1.0)
    hold = (select_rows(d, holdout, what="holdout") if holdout is not None
            else np.zeros(n, dtype=bool))
    if train is not None:
        trn = select_rows(d, train, what="train")
        both = trn & hold
        if both.any():
            raise CalibrationError(f"train and holdout share {int(both.sum())} rows (e.g. data "
                                   f"row {int(np.flatnonzero(both)[0]) + 1})")
    else:
        trn = ~hold
    if excluded.any():
        b = sorted({float(x) for x in d.columns["slip_angle_deg"][excluded]})
        warn(f"{int(excluded.sum())} rows outside the steady-state solver's domain (|slip "
             f"angle| >= {math.degrees(MAX_SLIP_ANGLE):.1f} deg or slip = 1; slip angles "
             f"{', '.join(f'{x:g}' for x in b)} deg) are excluded: eq. (20) has no forward "
             "speed there")
    trn &= ~excluded
    hold &= ~excluded
    if not trn.any():
        raise CalibrationError("the training split is empty (after excluding rows outside the "
                               "model's domain)")
    if holdout is not None and not hold.any():
        raise CalibrationError("the holdout split is empty (after excluding rows outside the "
                               "model's domain)")
    fy = d.measured("lateral_force")
    steer = np.isfinite(fy) & (np.abs(d.slip_angle) > math.radians(2.0)) & (np.abs(fy) > 0.0)
    if steer.sum() >= 3 and np.mean(np.sign(fy[steer]) == np.sign(d.slip_angle[steer])) > 0.8:
        warn("the lateral force has the sign of the slip angle on most steered rows, but the "
             "model's Fy is negative for a positive slip angle: if the source reports it the "
             "other way round, pass lateral_sign='opposite'")
    split = np.where(trn, "train", np.where(hold, "holdout", "other")).astype(object)
    split[excluded] = "excluded"

    # --- quantities, weights, scales
    avail = d.quantities()
    qs = tuple(avail if quantities is None else quantities)
    for q in qs:
        if q not in QUANTITIES:
            raise CalibrationError(f"quantities: unknown {q!r}; known: {', '.join(QUANTITIES)}")
        if q not in avail:
            raise CalibrationError(f"quantities: {q!r} is not measured (no column "
                                   f"{QUANTITIES[q][0]!r} with values)")
    if not qs:
        raise CalibrationError("no measured quantity to fit")
    row_w = d.weight.copy()
    q_w = dict.fromkeys(qs, 1.0)
    if weights is not None:
        if isinstance(weights, Mapping):
            for q, v in weights.items():
                if q not in qs:
                    raise CalibrationError(f"weights: {q!r} is not a fitted quantity ({qs})")
                if not (math.isfinite(float(v)) and float(v) >= 0.0):
                    raise CalibrationError(f"weights: {q} = {v!r} must be finite and >= 0")
                q_w[q] = float(v)
        else:
            row_w = np.asarray(weights, dtype=np.float64).reshape(-1)
            if row_w.shape != (n,) or not np.all(np.isfinite(row_w)) or np.any(row_w < 0):
                raise CalibrationError(f"weights: one finite weight >= 0 per row ({n}) expected")
    meas = {q: d.measured(q) for q in qs}
    scale = {q: _scale(meas[q][trn]) for q in qs}
    idx = np.flatnonzero(trn)
    sub = d.subset(trn)
    y = np.stack([meas[q][idx] for q in qs], axis=1)  # (m, nq)
    fac = np.sqrt(row_w[idx])[:, None] * np.array([math.sqrt(q_w[q]) / scale[q] for q in qs])
    have = np.isfinite(y) & (fac > 0.0)
    n_res = int(have.sum())
    _check_identifiable(names, d.slip[idx], d.slip_angle[idx],
                        "lateral_force" in qs and bool(np.isfinite(meas["lateral_force"][idx])
                                                       .any()), soil, n_res)

    # --- parameter transforms and bounds
    specs = [PARAMETERS[k] for k in names]
    lo = np.empty(len(names))
    hi = np.empty(len(names))
    bnd: dict[str, tuple[float, float]] = {}
    for j, sp in enumerate(specs):
        b_lo, b_hi = (bounds or {}).get(sp.name, (sp.lower, sp.upper))
        b_lo, b_hi = float(b_lo), float(b_hi)
        if not (b_lo < b_hi) or (sp.log and b_lo <= 0.0):
            raise CalibrationError(f"bounds of {sp.name}: ({b_lo:g}, {b_hi:g}) must have lower < "
                                   "upper" + (" and lower > 0 (fitted in log space)"
                                              if sp.log else ""))
        bnd[sp.name] = (b_lo, b_hi)
        lo[j], hi[j] = (math.log(b_lo), math.log(b_hi)) if sp.log else (b_lo, b_hi)
    for k in (bounds or {}):
        if k not in names:
            raise CalibrationError(f"bounds: {k!r} is not fitted ({', '.join(names)})")

    def to_x(vals: Mapping[str, float]) -> np.ndarray:
        return np.array([math.log(vals[sp.name]) if sp.log else vals[sp.name] for sp in specs])

    def to_vals(x: np.ndarray) -> dict[str, float]:
        return {sp.name: float(math.exp(x[j]) if sp.log else x[j]) for j, sp in enumerate(specs)}

    first = {}
    for sp in specs:
        v = (start or {}).get(sp.name, _current(sp.name, soil, opts))
        if not math.isfinite(v):
            v = math.sqrt(bnd[sp.name][0] * bnd[sp.name][1]) if sp.log else \
                0.5 * (bnd[sp.name][0] + bnd[sp.name][1])
        first[sp.name] = float(min(max(v, bnd[sp.name][0]), bnd[sp.name][1]))
    for k in (start or {}):
        if k not in names:
            raise CalibrationError(f"start: {k!r} is not fitted ({', '.join(names)})")

    penalty = 10.0
    counter = [0]

    def residuals(x: np.ndarray, rowfac: np.ndarray = fac) -> np.ndarray:
        counter[0] += 1
        try:
            s_fit, o_fit = _build(to_vals(x), soil, opts)
        except ValueError:  # e.g. n + n1 out of the core's range
            return np.where(have, penalty, 0.0).ravel()
        pred, _ = predict(sub, s_fit, wheel, o_fit)
        m = np.stack([pred[q] for q in qs], axis=1)
        r = (m - y) * rowfac
        r = np.where(np.isfinite(m), r, penalty * np.sign(rowfac))
        return np.where(have, r, 0.0).ravel()

    # --- multi-start least squares
    if starts < 1:
        raise CalibrationError(f"starts must be >= 1, got {starts}")
    rng = np.random.default_rng(seed)
    x_first = np.clip(to_x(first), lo, hi)
    best = None
    runs: list[dict[str, Any]] = []
    probe = sub.subset(np.isin(np.arange(len(sub)),
                               np.linspace(0, len(sub) - 1, min(6, len(sub))).astype(int)))

    def valid(x0: np.ndarray) -> bool:
        """A start off the penalty plateau: the core accepts its soil and options, and most
        of a few training points have a steady state."""
        try:
            s_try, o_try = _build(to_vals(x0), soil, opts)
        except ValueError:
            return False
        _, st = predict(probe, s_try, wheel, o_try)
        return sum(v == "ok" for v in st) * 2 > len(st)

    for k in range(starts):
        x0 = x_first
        if k > 0:
            for _ in range(30):
                x0 = rng.uniform(lo, hi)
                if valid(x0):
                    break
        x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        before = counter[0]
        sol = least_squares(residuals, x0, bounds=(lo, hi), method="trf", x_scale="jac",
                            diff_step=1e-4, max_nfev=max_nfev)
        runs.append({"start": to_vals(x0), "cost": float(sol.cost), "nfev": counter[0] - before,
                     "status": int(sol.status)})
        say(f"calibrate: start {k + 1}/{starts}: cost {sol.cost:.5g} after "
            f"{counter[0] - before} evaluations ({time.perf_counter() - t0:.1f} s)")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    x = best.x
    params = to_vals(x)

    # --- uncertainty
    J = best.jac
    dof = max(n_res - len(names), 1)
    s2 = 2.0 * float(best.cost) / dof
    col = np.linalg.norm(J, axis=0)
    for j, sp in enumerate(specs):
        if not np.isfinite(col[j]) or col[j] <= 1e-10 * max(float(col.max()), 1e-300):
            warn(f"{sp.name} has no effect on the training residuals at the optimum: it is not "
                 "identified by these data (its uncertainty is reported as inf)")
    method = "jacobian"
    if bootstrap > 0:
        method = "bootstrap"
        say(f"calibrate: bootstrap, {bootstrap} refits")
        est = []
        m_rows = len(idx)
        for _ in range(int(bootstrap)):
            cnt = np.bincount(rng.integers(0, m_rows, m_rows), minlength=m_rows)
            rf = fac * np.sqrt(cnt)[:, None]
            sol = least_squares(lambda z, rf=rf: residuals(z, rf), x, bounds=(lo, hi),
                                method="trf", x_scale="jac", diff_step=1e-4,
                                max_nfev=max_nfev)
            est.append([v for v in to_vals(sol.x).values()])
        sd = np.std(np.array(est), axis=0, ddof=1) if len(est) > 1 else np.full(len(names),
                                                                                 math.inf)
        unc = {sp.name: float(sd[j]) for j, sp in enumerate(specs)}
    else:
        try:
            cov = np.linalg.pinv(J.T @ J, rcond=1e-12) * s2
            sd_x = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        except np.linalg.LinAlgError:
            sd_x = np.full(len(names), math.inf)
        unc = {}
        for j, sp in enumerate(specs):
            if col[j] <= 1e-10 * max(float(col.max()), 1e-300):
                unc[sp.name] = math.inf
            else:
                unc[sp.name] = float(params[sp.name] * sd_x[j] if sp.log else sd_x[j])
    for j, sp in enumerate(specs):
        b_lo, b_hi = bnd[sp.name]
        tol = 1e-6 * (hi[j] - lo[j])
        if x[j] - lo[j] <= tol or hi[j] - x[j] <= tol:
            warn(f"{sp.name} = {params[sp.name]:.6g} is at its bound ({b_lo:g}, {b_hi:g}); "
                 "widen bounds= if the physics allows, or fix it")

    soil_fit, opts_fit = _build(params, soil, opts)
    fit_time = time.perf_counter() - t0

    # --- predictions, statistics, table
    pred, status = predict(d, soil_fit, wheel, opts_fit)
    stats: dict[str, dict[str, dict[str, float]]] = {}
    refs = d.references()
    ref_stats: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    for sname in ("train", "holdout", "other"):
        msk = split == sname
        if not msk.any() or (sname == "holdout" and holdout is None):
            continue
        stats[sname] = {}
        for q in avail:
            yq, mq = d.measured(q), pred[q]
            stats[sname][q] = _metrics(yq[msk], mq[msk])
            for label, cols in refs.items():
                if q not in cols:
                    continue
                same = msk & np.isfinite(cols[q]) & np.isfinite(mq)
                ref_stats.setdefault(label, {}).setdefault(sname, {})[q] = _metrics(
                    yq[same], cols[q][same])
    table: list[dict[str, Any]] = []
    for i in range(n):
        row: dict[str, Any] = {"row": i + 1, "split": str(split[i])}
        for c, v in d.columns.items():
            row[c] = float(v[i])
        for q in avail:
            colname, factor, _ = QUANTITIES[q]
            v = pred[q][i] / factor
            v = v * d.lateral_sign if q == "lateral_force" else v
            row["model_" + colname] = float(v) + 0.0  # no -0.0
        row["status"] = status[i]
        table.append(row)
    n_fail = sum(1 for i in range(n) if status[i] != "ok" and split[i] != "excluded")
    if n_fail:
        warn(f"{n_fail} rows have no steady state with the calibrated model (see the table's "
             "status)")
    return CalibrationResult(
        parameters=params, uncertainty=unc, uncertainty_method=method, start=first, bounds=bnd,
        soil=soil_fit, wheel=wheel, options=opts_fit, stats=stats, reference_stats=ref_stats,
        table=table, quantities=qs, cost=float(best.cost), nfev=counter[0],
        fit_time_s=fit_time, starts=runs, warnings=notes, lateral_sign=d.lateral_sign)


def leave_one_out(
    data: MeasuredData | str | os.PathLike[str] | Mapping[str, Any],
    soil: Soil,
    wheel: Wheel,
    options: ModelOptions | None = None,
    fit: Sequence[str] = ("a0", "a1", "b0"),
    column: str = "slip_angle_deg",
    *,
    rows: Mapping[str, Any] | np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Leave-one-group-out cross-validation: for each value g of ``column`` among ``rows``
    (default all in-domain rows), fit on the other groups and predict group g.

    ``kwargs`` go to :func:`calibrate` (not ``train`` / ``holdout``). Returns {"column",
    "folds": [{value, parameters, stats (the held-out group's), reference_stats}], "pooled":
    quantity -> metrics over all held-out points together, "reference_pooled": label ->
    quantity -> the same for the data's other models, "fit_time_s"}.
    """
    for bad in ("train", "holdout"):
        if bad in kwargs:
            raise CalibrationError(f"leave_one_out chooses {bad} itself")
    d = _as_data(data, kwargs.pop("lateral_sign", None))
    if column not in d.columns:
        raise CalibrationError(f"leave_one_out: no column {column!r}")
    base = select_rows(d, rows, what="rows") if rows is not None else np.ones(len(d), bool)
    base &= ~((np.abs(d.slip_angle) >= MAX_SLIP_ANGLE) | (d.slip >= 1.0))
    groups = sorted({float(v) for v in d.columns[column][base]})
    if len(groups) < 2:
        raise CalibrationError(f"leave_one_out: {column} takes {len(groups)} value(s) among the "
                               "rows; at least 2 are needed")
    folds = []
    pooled_y: dict[str, list[float]] = {}
    pooled_m: dict[str, list[float]] = {}
    refs = d.references()
    pooled_ref: dict[str, dict[str, tuple[list[float], list[float]]]] = {}
    t0 = time.perf_counter()
    for k, g in enumerate(groups):
        hold = base & np.isclose(d.columns[column], g, rtol=1e-9, atol=1e-9)
        trn = base & ~hold
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CalibrationWarning)
            res = calibrate(d, soil, wheel, options, fit, holdout=hold, train=trn, **kwargs)
        if progress:
            progress(f"leave-one-out: {column} = {g:g} ({k + 1}/{len(groups)}): holdout R² "
                     + ", ".join(f"{q} {m['r2']:.3f}" for q, m in res.stats["holdout"].items()))
        folds.append({"value": g, "parameters": res.parameters, "stats": res.stats["holdout"],
                      "reference_stats": {lab: s.get("holdout", {})
                                          for lab, s in res.reference_stats.items()},
                      "warnings": res.warnings})
        for q in res.stats["holdout"]:
            col, factor, _ = QUANTITIES[q]
            sign = d.lateral_sign if q == "lateral_force" else 1.0
            rows_h = [r for r in res.table if r["split"] == "holdout"]
            ys = [r[col] * factor * sign for r in rows_h]
            ms = [r["model_" + col] * factor * sign for r in rows_h]
            pooled_y.setdefault(q, []).extend(ys)
            pooled_m.setdefault(q, []).extend(ms)
            for lab, cols in refs.items():
                if q in cols:
                    yy, rr = pooled_ref.setdefault(lab, {}).setdefault(q, ([], []))
                    ok = hold & np.isfinite(cols[q]) & np.isfinite(
                        np.array([r["model_" + col] for r in res.table]))
                    yy.extend(d.measured(q)[ok])
                    rr.extend(cols[q][ok])
    pooled = {q: _metrics(np.array(pooled_y[q]), np.array(pooled_m[q])) for q in pooled_y}
    ref_pooled = {lab: {q: _metrics(np.array(a), np.array(b)) for q, (a, b) in qs.items()}
                  for lab, qs in pooled_ref.items()}
    return {"column": column, "folds": folds, "pooled": pooled, "reference_pooled": ref_pooled,
            "fit_time_s": time.perf_counter() - t0}

"""One loader for the YAML parameter tables under ``configs/``.

Layout (each file is one object; its file stem is its name)::

    configs/soils/<name>.yaml        -> wtim_gym.terramechanics.Soil        (load_soil)
    configs/wheels/<name>.yaml       -> wtim_gym.terramechanics.Wheel       (load_wheel)
    configs/experiments/<name>.yaml  -> Experiment (soil + wheels + ModelOptions + load + grid)

Conventions of the files:

* SI units everywhere, except angles, which are written in degrees under keys ending in ``_deg``
  (``phi_deg: 31.9``) and converted to radians here. A bare angle key (``phi:``) is rejected so
  that nobody writes degrees into a radian field by accident.
* Metadata keys ``name``, ``description``, ``source`` and ``notes`` are free text. Every shipped
  file cites its ``source``.
* Unknown keys raise :class:`ValueError` naming the key; missing required keys raise
  :class:`ValueError` too. Numbers may also be given as numeric strings (PyYAML reads ``1.5e3``
  without a sign in the exponent as a string).

Where the files are found, in order: the directory in the environment variable
``WTIM_GYM_CONFIG_DIR``; the repository's top-level ``configs/`` when running from a source
checkout (editable installs); ``importlib.resources.files("wtim_gym") / "configs"`` (a regular
install ships the tree inside the package, see the top-level CMakeLists.txt).

Wheel files give the shear radius directly (``radius``) or as ``concave_radius`` +
``grouser_height`` (the paper's Table II, r = r0 + hg); the grouser tip area ratio directly
(``grouser_ratio``) or from ``grouser_count`` and ``grouser_thickness`` by eq. (43),
mu = lw * N / (2 pi r).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from wtim_gym.validation import check_bool, check_int, check_real, check_text

if TYPE_CHECKING:  # pragma: no cover - import only for type checkers
    from wtim_gym.terramechanics import ModelOptions, Soil, Wheel

__all__ = [
    "CONFIG_ENV",
    "ConfigNotFoundError",
    "DuplicateKeyError",
    "Experiment",
    "ExperimentCase",
    "config_dir",
    "config_path",
    "experiment_from_mapping",
    "grouser_ratio_eq43",
    "list_configs",
    "list_experiments",
    "list_soils",
    "list_wheels",
    "load_experiment",
    "load_options",
    "load_soil",
    "load_wheel",
    "load_yaml",
    "options_to_mapping",
    "soil_from_mapping",
    "soil_to_mapping",
    "wheel_from_mapping",
    "wheel_to_mapping",
]

#: Environment variable that, when set, overrides where the ``configs/`` tree is looked up.
CONFIG_ENV = "WTIM_GYM_CONFIG_DIR"


class ConfigNotFoundError(FileNotFoundError, ValueError):
    """A config name or path that names no file (its message lists the available names).

    Both a :class:`FileNotFoundError` and a :class:`ValueError`: to an environment's caller an
    unknown ``rover="..."`` or ``soil="..."`` is a bad argument value like any other."""

_META_KEYS = frozenset({"name", "description", "source", "notes"})

# Soil fields of the API contract (issue 2). The dataclass, when importable, is the authority for
# the optional ones; these lists are the fallback and define what is required.
_SOIL_REQUIRED = ("c", "phi", "n", "kc", "kphi", "K")
_SOIL_OPTIONAL = (
    "gamma", "Kr", "Kw", "n1", "n2", "kc_reece", "kphi_reece", "Kt", "Kl", "Krt", "Kwt", "Krl",
    "Kwl",
)
_SOIL_ANGLES = frozenset({"phi"})

_WHEEL_KEYS = frozenset({
    "radius", "concave_radius", "width", "grouser_height", "grouser_ratio", "grouser_count",
    "grouser_thickness",
})

_OPTION_STR = frozenset({"exit_angle", "shear", "shear_law", "pressure", "quadrature"})
_OPTION_BOOL = frozenset({"side_walls"})
_OPTION_INT = frozenset({"n_theta", "n_y", "n_rs", "panels"})
_OPTION_FLOAT = frozenset({
    "a0", "a1", "b0", "b1", "lam", "lam0", "lam1", "omega_reg", "v_eps", "v_blend",
})

_EXPERIMENT_KEYS = frozenset({
    "soil", "load", "slips", "slip_angles", "options", "cases", "reference",
})
_CASE_KEYS = frozenset({"label", "wheel", "options"})

_KINDS = ("soils", "wheels", "experiments", "envs", "rovers")


# ----------------------------------------------------------------------------------------------
# Locating and reading files
# ----------------------------------------------------------------------------------------------

def _source_configs() -> Path | None:
    """The repository's ``configs/`` when this module runs from a source checkout."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file() and (root / "configs").is_dir():
        return root / "configs"
    return None


def config_dir() -> Path:
    """Return the root of the ``configs/`` tree (the folder holding ``soils/``, ``wheels/``...).

    Looks, in order, at ``$WTIM_GYM_CONFIG_DIR``; the repository's top-level ``configs/`` when
    running from a source checkout (editable installs: an editable install also copies the tree
    into site-packages at install time, and that copy goes stale as the repo's files change); the
    package data ``importlib.resources.files("wtim_gym") / "configs"`` of an installed wheel.
    Raises :class:`FileNotFoundError` if none exists.
    """
    env = os.environ.get(CONFIG_ENV)
    if env:
        p = Path(env).expanduser()
        if not p.is_dir():
            raise FileNotFoundError(f"{CONFIG_ENV}={env!r} is not a directory")
        return p
    src = _source_configs()
    if src is not None:
        return src
    try:
        packaged = Path(str(resources.files("wtim_gym") / "configs"))
        if packaged.is_dir():
            return packaged
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - namespace/zip oddities
        pass
    raise FileNotFoundError(
        "no configs/ directory found (looked next to the source and in the installed package); "
        f"set {CONFIG_ENV}"
    )


# PyYAML's safe loader, in C where its wheel has libyaml (~10x faster: an environment loads its
# soils at every reset)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class DuplicateKeyError(ValueError):
    """A YAML mapping that gives one key twice (PyYAML would keep the last silently)."""


class _UniqueKeyLoader(_SAFE_LOADER):  # type: ignore[misc, valid-type]
    """The safe loader, refusing a mapping that repeats a key (``<<`` merges may override)."""

    def construct_mapping(self, node, deep=False):  # noqa: ANN001 - PyYAML's signature
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    if key in seen:
                        raise DuplicateKeyError(f"duplicate key {key!r} (lines {seen[key]} and "
                                                f"{line}): each key may be given once")
                    seen[key] = line
                except TypeError:  # an unhashable key: PyYAML's own error follows
                    continue
        return super().construct_mapping(node, deep=deep)


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read one YAML file whose top level is a mapping and return it as a ``dict``.

    Raises :class:`ValueError` if the document is not a mapping (an empty file is one too) and
    :class:`DuplicateKeyError` (a ValueError) naming the key and the file if a mapping gives a
    key twice.
    """
    p = Path(path)
    with p.open("r", encoding="utf-8") as fh:
        try:
            data = yaml.load(fh, Loader=_UniqueKeyLoader)
        except DuplicateKeyError as exc:
            raise DuplicateKeyError(f"{p}: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: the top level must be a mapping, got {type(data).__name__}")
    return data


def list_configs(kind: str) -> list[str]:
    """Names (file stems, sorted) of the shipped configs of one kind: soils, wheels, experiments,
    envs, rovers."""
    if kind not in _KINDS:
        raise ValueError(f"unknown config kind {kind!r}; expected one of {', '.join(_KINDS)}")
    d = config_dir() / kind
    if not d.is_dir():
        return []
    return sorted(p.stem for p in d.iterdir() if p.suffix in (".yaml", ".yml"))


def list_soils() -> list[str]:
    """Names of the shipped soils (``configs/soils/*.yaml``)."""
    return list_configs("soils")


def list_wheels() -> list[str]:
    """Names of the shipped wheels (``configs/wheels/*.yaml``)."""
    return list_configs("wheels")


def list_experiments() -> list[str]:
    """Names of the shipped experiments (``configs/experiments/*.yaml``)."""
    return list_configs("experiments")


def config_path(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """Resolve a config name (``"paper_table3_fjs1"``) or a path to an existing file.

    Anything that looks like a path (a :class:`os.PathLike`, contains a path separator, or ends in
    ``.yaml``/``.yml``) is taken as a path; otherwise it is looked up as
    ``config_dir()/<kind>/<name>.yaml``. Raises :class:`ConfigNotFoundError` (a
    ``FileNotFoundError`` and a ``ValueError``) listing the available names when it does not
    exist.
    """
    if kind not in _KINDS:
        raise ValueError(f"unknown config kind {kind!r}; expected one of {', '.join(_KINDS)}")
    s = os.fspath(name_or_path)
    looks_like_path = (
        isinstance(name_or_path, os.PathLike)
        or os.sep in s
        or "/" in s
        or s.endswith((".yaml", ".yml"))
    )
    if looks_like_path:
        p = Path(s).expanduser()
        if not p.is_file():
            raise ConfigNotFoundError(f"{kind[:-1]} config file not found: {p}")
        return p
    for ext in (".yaml", ".yml"):
        p = config_dir() / kind / f"{s}{ext}"
        if p.is_file():
            return p
    raise ConfigNotFoundError(
        f"no {kind[:-1]} named {s!r}; available: {', '.join(list_configs(kind)) or '(none)'}"
    )


# ----------------------------------------------------------------------------------------------
# Value checks
# ----------------------------------------------------------------------------------------------

def _where(src: str, key: str) -> str:
    return f"{src}: {key!r}" if src else repr(key)


def _number(value: Any, key: str, src: str) -> float:
    """A finite float from a YAML scalar (numbers or numeric strings; not bools)."""
    return check_real(value, _where(src, key), strings=True)


def _integer(value: Any, key: str, src: str) -> int:
    return check_int(value, _where(src, key), strings=True, integral_floats=True)


def _text(value: Any, key: str, src: str) -> str:
    return check_text(value, _where(src, key), nonempty=False)


def _split_meta(data: Mapping[str, Any], src: str) -> tuple[dict[str, str], dict[str, Any]]:
    """Separate metadata (name, description, source, notes) from parameters."""
    meta: dict[str, str] = {}
    params: dict[str, Any] = {}
    for key, value in data.items():
        if not isinstance(key, str):
            raise ValueError(f"{src}: keys must be text, got {key!r}")
        if key in _META_KEYS:
            meta[key] = _text(value, key, src).strip()
        else:
            params[key] = value
    return meta, params


def _convert_angles(params: Mapping[str, Any], angle_keys: Iterable[str], src: str) -> dict:
    """Turn ``<x>_deg`` keys into radians ``<x>``; reject bare angle keys and unknown ``_deg``."""
    angle_keys = frozenset(angle_keys)
    out: dict[str, Any] = {}
    for key, value in params.items():
        if key.endswith("_deg"):
            base = key[: -len("_deg")]
            if base not in angle_keys:
                raise ValueError(f"{_where(src, key)}: unknown key (no angle named {base!r})")
            if base in params:
                raise ValueError(f"{src}: both {base!r} and {key!r} given; use only {key!r}")
            if isinstance(value, list | tuple):
                out[base] = [math.radians(_number(v, key, src)) for v in value]
            else:
                out[base] = math.radians(_number(value, key, src))
        elif key in angle_keys:
            raise ValueError(
                f"{_where(src, key)}: angles in YAML are written in degrees as {key + '_deg'!r}"
            )
        else:
            out[key] = value
    return out


def _dataclass_fields(cls: Any) -> frozenset[str] | None:
    if dataclasses.is_dataclass(cls):
        return frozenset(f.name for f in dataclasses.fields(cls))
    return None


def _check_keys(params: Mapping[str, Any], allowed: Iterable[str], src: str, what: str) -> None:
    allowed = frozenset(allowed)
    for key in params:
        if key not in allowed:
            raise ValueError(
                f"{_where(src, key)}: unknown {what} key; allowed: {', '.join(sorted(allowed))}"
            )


# ----------------------------------------------------------------------------------------------
# Soils
# ----------------------------------------------------------------------------------------------

def soil_from_mapping(data: Mapping[str, Any], *, src: str = "", default_name: str = "") -> Soil:
    """Build a :class:`~wtim_gym.terramechanics.Soil` from a parsed YAML mapping.

    ``phi_deg`` (degrees) becomes ``phi`` (radians). Required: c, phi_deg, n, kc, kphi, K.
    Optional: every other Soil field (gamma, Kr, Kw, n1, n2, kc_reece, kphi_reece, Kt, Kl, Krt,
    Kwt, Krl, Kwl). Raises ValueError naming an unknown, missing or non-numeric key; range checks
    are the Soil constructor's.
    """
    from wtim_gym.terramechanics import Soil

    meta, params = _split_meta(data, src)
    params = _convert_angles(params, _SOIL_ANGLES, src)
    fields = _dataclass_fields(Soil)
    optional = (fields - {"name", *_SOIL_REQUIRED}) if fields else frozenset(_SOIL_OPTIONAL)
    _check_keys(params, set(_SOIL_REQUIRED) | optional, src, "soil")
    for key in _SOIL_REQUIRED:
        if key not in params:
            shown = key + "_deg" if key in _SOIL_ANGLES else key
            raise ValueError(f"{_where(src, shown)}: missing required soil key")
    kwargs: dict[str, Any] = {}
    for key, value in params.items():
        if value is None and key not in _SOIL_REQUIRED:
            continue  # explicit null = use the default
        kwargs[key] = _number(value, key, src)
    name = meta.get("name") or default_name
    try:
        return Soil(**kwargs, name=name)
    except ValueError as exc:
        raise ValueError(f"{src}: {exc}" if src else str(exc)) from exc


def soil_to_mapping(soil: Soil, **meta: str) -> dict[str, Any]:
    """The YAML mapping of a soil (inverse of :func:`soil_from_mapping`): ``phi_deg`` in degrees,
    None fields left out, ``meta`` (name, description, source, notes) first."""
    out: dict[str, Any] = {k: v for k, v in meta.items() if v}
    if soil.name and "name" not in out:
        out["name"] = soil.name
    for f in dataclasses.fields(soil):
        if f.name in ("name", "_c") or not f.init:
            continue
        v = getattr(soil, f.name)
        if v is None:
            continue
        if f.name in _SOIL_ANGLES:
            out[f.name + "_deg"] = round(math.degrees(v), 10)  # 29, not 29.000000000000004
        else:
            out[f.name] = float(v)
    return out


def load_soil(name_or_path: str | os.PathLike[str]) -> Soil:
    """Load a soil by name (``configs/soils/<name>.yaml``) or from a YAML file path."""
    p = config_path("soils", name_or_path)
    return soil_from_mapping(load_yaml(p), src=str(p), default_name=p.stem)


# ----------------------------------------------------------------------------------------------
# Wheels
# ----------------------------------------------------------------------------------------------

def grouser_ratio_eq43(count: int, thickness: float, tip_radius: float) -> float:
    """Grouser tip area ratio by the paper's eq. (43): mu = thickness * count / (2 pi r_tip).

    For Table II, mu = lw * (360 deg / 15 deg) / (2 pi (r0 + hg)). Delegates to
    :func:`wtim_gym.terramechanics.grouser_ratio`; raises ValueError for invalid input.
    """
    from wtim_gym.terramechanics import grouser_ratio

    return float(grouser_ratio(count, thickness, tip_radius))


def wheel_from_mapping(data: Mapping[str, Any], *, src: str = "") -> Wheel:
    """Build a :class:`~wtim_gym.terramechanics.Wheel` from a parsed YAML mapping.

    Keys: ``width`` (required); ``radius`` (the shear radius, to the grouser tips) and/or
    ``concave_radius`` (r0, then radius = r0 + grouser_height; both must agree if both are given);
    ``grouser_height`` (default 0); ``grouser_ratio`` and/or ``grouser_count`` +
    ``grouser_thickness`` (mu by eq. 43 on the shear radius; must agree with a given ratio).
    """
    from wtim_gym.terramechanics import Wheel

    _meta, params = _split_meta(data, src)
    params = _convert_angles(params, (), src)
    _check_keys(params, _WHEEL_KEYS, src, "wheel")
    if "width" not in params:
        raise ValueError(f"{_where(src, 'width')}: missing required wheel key")
    width = _number(params["width"], "width", src)
    hg = _number(params.get("grouser_height", 0.0), "grouser_height", src)

    radius = _number(params["radius"], "radius", src) if "radius" in params else None
    if "concave_radius" in params:
        r0 = _number(params["concave_radius"], "concave_radius", src)
        r_from_r0 = round(r0 + hg, 12)  # 0.135 + 0.010 -> 0.145, not 0.14500000000000002
        if radius is not None and abs(radius - r_from_r0) > 1e-9:
            raise ValueError(
                f"{src}: radius = {radius} disagrees with concave_radius + grouser_height "
                f"= {r_from_r0}"
            )
        radius = r_from_r0
    if radius is None:
        raise ValueError(f"{_where(src, 'radius')}: missing required wheel key "
                         "(give 'radius' or 'concave_radius')")

    has_count = "grouser_count" in params
    has_thick = "grouser_thickness" in params
    if has_count != has_thick:
        missing = "grouser_thickness" if has_count else "grouser_count"
        raise ValueError(f"{_where(src, missing)}: missing (grouser_count and grouser_thickness "
                         "go together)")
    mu = _number(params["grouser_ratio"], "grouser_ratio", src) if "grouser_ratio" in params \
        else None
    if has_count:
        count = _integer(params["grouser_count"], "grouser_count", src)
        thick = _number(params["grouser_thickness"], "grouser_thickness", src)
        try:
            mu43 = grouser_ratio_eq43(count, thick, radius)
        except ValueError as exc:
            raise ValueError(f"{src}: {exc}") from exc
        if mu is not None and abs(mu - mu43) > 5e-4:
            raise ValueError(
                f"{src}: grouser_ratio = {mu} disagrees with eq. (43) from grouser_count and "
                f"grouser_thickness ({mu43:.4f})"
            )
        mu = mu43
    try:
        return Wheel(radius=radius, width=width, grouser_height=hg,
                     grouser_ratio=0.0 if mu is None else mu)
    except ValueError as exc:
        raise ValueError(f"{src}: {exc}" if src else str(exc)) from exc


def wheel_to_mapping(wheel: Wheel, **meta: str) -> dict[str, Any]:
    """The YAML mapping of a wheel (inverse of :func:`wheel_from_mapping`)."""
    out: dict[str, Any] = {k: v for k, v in meta.items() if v}
    out.update(radius=wheel.radius, width=wheel.width)
    if wheel.grouser_height or wheel.grouser_ratio:
        out.update(grouser_height=wheel.grouser_height, grouser_ratio=wheel.grouser_ratio)
    return out


def load_wheel(name_or_path: str | os.PathLike[str]) -> Wheel:
    """Load a wheel by name (``configs/wheels/<name>.yaml``) or from a YAML file path."""
    p = config_path("wheels", name_or_path)
    return wheel_from_mapping(load_yaml(p), src=str(p))


# ----------------------------------------------------------------------------------------------
# Model options and experiments
# ----------------------------------------------------------------------------------------------

def load_options(data: Mapping[str, Any] | None = None, *, src: str = "") -> ModelOptions:
    """Build :class:`~wtim_gym.terramechanics.ModelOptions` from a mapping of its fields.

    Missing fields keep the ModelOptions defaults; unknown keys raise ValueError.
    """
    from wtim_gym.terramechanics import ModelOptions

    data = dict(data or {})
    fields = _dataclass_fields(ModelOptions)
    known = _OPTION_STR | _OPTION_BOOL | _OPTION_INT | _OPTION_FLOAT
    _check_keys(data, fields if fields else known, src, "model option")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in _OPTION_STR:
            kwargs[key] = _text(value, key, src)
        elif key in _OPTION_BOOL:
            kwargs[key] = check_bool(value, _where(src, key))
        elif key in _OPTION_INT:
            kwargs[key] = _integer(value, key, src)
        elif key in _OPTION_FLOAT:
            kwargs[key] = _number(value, key, src)
        else:  # a field H1 added beyond the contract: pass through unchanged
            kwargs[key] = value
    try:
        return ModelOptions(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{src}: {exc}" if src else str(exc)) from exc


def options_to_mapping(options: ModelOptions, *, all_fields: bool = False) -> dict[str, Any]:
    """ModelOptions fields as a mapping for :func:`load_options` (and an environment's
    ``soil_options``): the fields that differ from the defaults, or every field."""
    from wtim_gym.terramechanics import ModelOptions

    default = ModelOptions()
    out: dict[str, Any] = {}
    for f in dataclasses.fields(options):
        if not f.init:
            continue
        v = getattr(options, f.name)
        if all_fields or v != getattr(default, f.name):
            out[f.name] = v
    return out


@dataclass(frozen=True)
class ExperimentCase:
    """One curve family of an experiment: a wheel with its model options."""

    label: str
    wheel_name: str
    wheel: Wheel
    options: ModelOptions
    options_dict: Mapping[str, Any]


@dataclass(frozen=True)
class Experiment:
    """A paper experiment: soil, load, slip/slip-angle grid and one or more wheel cases.

    ``slip_angles`` is in radians (``slip_angles_deg`` in the YAML). ``load`` is ``None`` when the
    load comes from a vehicle model. ``reference`` holds published numbers, if the file has any.
    """

    name: str
    description: str
    source: str
    soil_name: str
    soil: Soil
    load: float | None
    slips: tuple[float, ...]
    slip_angles: tuple[float, ...]
    cases: tuple[ExperimentCase, ...]
    reference: Mapping[str, Any]
    notes: str = ""

    @property
    def slip_angles_deg(self) -> tuple[float, ...]:
        """The slip angles in degrees (rounded to 1e-9)."""
        return tuple(round(math.degrees(b), 9) for b in self.slip_angles)


def _grid(value: Any, key: str, src: str) -> tuple[float, ...]:
    """A list of numbers or ``{start, stop, step}`` (stop included) as a tuple of floats."""
    if isinstance(value, Mapping):
        _check_keys(value, ("start", "stop", "step"), src, f"{key} range")
        for k in ("start", "stop", "step"):
            if k not in value:
                raise ValueError(f"{_where(src, key + '.' + k)}: missing")
        start = _number(value["start"], key + ".start", src)
        stop = _number(value["stop"], key + ".stop", src)
        step = _number(value["step"], key + ".step", src)
        if step <= 0 or stop < start:
            raise ValueError(f"{_where(src, key)}: need step > 0 and stop >= start")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        return tuple(round(start + i * step, 12) for i in range(count))
    if isinstance(value, Sequence) and not isinstance(value, str):
        if not value:
            raise ValueError(f"{_where(src, key)}: empty list")
        return tuple(_number(v, key, src) for v in value)
    return (_number(value, key, src),)


def experiment_from_mapping(data: Mapping[str, Any], *, src: str = "",
                            default_name: str = "") -> Experiment:
    """Build an :class:`Experiment` from a parsed YAML mapping (see ``configs/experiments``).

    Keys: ``soil`` (a soil name or path), ``load`` [N] (or null), ``slips`` (list or
    ``{start, stop, step}``), ``slip_angles_deg`` (list, default [0]), ``options`` (ModelOptions
    fields shared by all cases), ``cases`` (list of ``{label, wheel, options}``, a case's options
    overriding the shared ones), ``reference`` (free-form published results).
    """
    meta, params = _split_meta(data, src)
    params = _convert_angles(params, ("slip_angles",), src)
    _check_keys(params, _EXPERIMENT_KEYS, src, "experiment")
    for key in ("soil", "slips", "cases"):
        if key not in params:
            raise ValueError(f"{_where(src, key)}: missing required experiment key")
    soil_name = _text(params["soil"], "soil", src)
    soil = load_soil(soil_name)
    load = params.get("load")
    load = None if load is None else _number(load, "load", src)
    slips = _grid(params["slips"], "slips", src)
    betas = params.get("slip_angles", [0.0])
    if not isinstance(betas, list):  # a scalar slip_angles_deg
        betas = [betas]
    shared = params.get("options") or {}
    if not isinstance(shared, Mapping):
        raise ValueError(f"{_where(src, 'options')} must be a mapping")
    raw_cases = params["cases"]
    if not isinstance(raw_cases, Sequence) or isinstance(raw_cases, str) or not raw_cases:
        raise ValueError(f"{_where(src, 'cases')} must be a non-empty list")
    cases = []
    for i, case in enumerate(raw_cases):
        where = f"{src} cases[{i}]"
        if not isinstance(case, Mapping):
            raise ValueError(f"{where}: each case must be a mapping")
        _check_keys(case, _CASE_KEYS, where, "case")
        if "wheel" not in case:
            raise ValueError(f"{where}: missing required key 'wheel'")
        wheel_name = _text(case["wheel"], "wheel", where)
        own = case.get("options") or {}
        if not isinstance(own, Mapping):
            raise ValueError(f"{where}: 'options' must be a mapping")
        merged = {**shared, **own}
        cases.append(ExperimentCase(
            label=_text(case.get("label", wheel_name), "label", where),
            wheel_name=wheel_name,
            wheel=load_wheel(wheel_name),
            options=load_options(merged, src=where),
            options_dict=merged,
        ))
    reference = params.get("reference") or {}
    return Experiment(
        name=meta.get("name") or default_name,
        description=meta.get("description", ""),
        source=meta.get("source", ""),
        soil_name=soil_name,
        soil=soil,
        load=load,
        slips=slips,
        slip_angles=tuple(float(b) for b in betas),
        cases=tuple(cases),
        reference=reference,
        notes=meta.get("notes", ""),
    )


def load_experiment(name_or_path: str | os.PathLike[str]) -> Experiment:
    """Load an experiment by name (``configs/experiments/<name>.yaml``) or from a file path."""
    p = config_path("experiments", name_or_path)
    return experiment_from_mapping(load_yaml(p), src=str(p), default_name=p.stem)

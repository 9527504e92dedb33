"""The ``wtim-gym calibrate`` command: fit WTIM to a measured CSV, write YAML, JSON and PNGs.

``wtim-gym calibrate DATA.csv --soil NAME|FILE --wheel NAME|FILE --fit a0,a1,b0,n1,n2 [--train
slip_angle_deg=0,30] [--holdout slip_angle_deg=15,45] --out DIR`` writes into DIR:
``soil.yaml``, ``wheel.yaml``, ``options.yaml`` (the calibrated model: ``--soil DIR/soil.yaml``
for the testbed, ``soil="DIR/soil.yaml", soil_options=load_yaml("DIR/options.yaml")`` for an
environment such as SlopeTraversal-v0), ``experiment.yaml`` (for ``wtim-gym testbed fig12
--experiment``), ``calibration.json`` (parameters, uncertainties, R² and RMSE per split and
quantity, the data's other models on the same points), ``predictions.csv`` (per point),
``parity_<quantity>.png`` and ``slip_curves.png``. The schema of DATA.csv:
:mod:`wtim_gym.calibration`, ``docs/validation.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wtim_gym.config import (
    load_options,
    load_soil,
    load_wheel,
    load_yaml,
    options_to_mapping,
    soil_to_mapping,
    wheel_to_mapping,
)
from wtim_gym.testbed.commands import parse_override

_DESCRIPTION = (
    "Calibrate WTIM to measured single-wheel data: bounded least squares (several seeded starts) "
    "of chosen Soil / ModelOptions fields through steady states. DATA.csv columns: "
    "slip_angle_deg, slip, load_N, drawbar_pull_N, lateral_force_N, sinkage_mm (optional "
    "driving_torque_Nm, rim_speed_mm_s, weight). Writes the calibrated soil, wheel and options "
    "as YAML, calibration.json, predictions.csv and PNGs into --out."
)


def parse_selection(text: str) -> tuple[str, list[float]]:
    """``"slip_angle_deg=15,45"`` -> ``("slip_angle_deg", [15.0, 45.0])``."""
    key, sep, value = text.partition("=")
    try:
        if not sep or not key.strip():
            raise ValueError
        vals = [float(v) for v in value.split(",") if v.strip()]
        if not vals:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected COLUMN=V1,V2,... (e.g. slip_angle_deg=15,45), got {text!r}") from None
    return key.strip(), vals


def parse_bounds(text: str) -> tuple[str, tuple[float, float]]:
    """``"a0=0:0.8"`` -> ``("a0", (0.0, 0.8))``."""
    key, sep, value = text.partition("=")
    lo, sep2, hi = value.partition(":")
    try:
        if not (sep and sep2 and key.strip()):
            raise ValueError
        return key.strip(), (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH, got {text!r}") from None


def parse_weight(text: str) -> tuple[str, float]:
    """``"sinkage=2"`` -> ``("sinkage", 2.0)``."""
    key, sep, value = text.partition("=")
    try:
        if not sep or not key.strip():
            raise ValueError
        return key.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected QUANTITY=FACTOR, got {text!r}") from None


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``calibrate`` command to a CLI's subparsers."""
    p = subparsers.add_parser("calibrate", help="fit WTIM to measured single-wheel data",
                              description=_DESCRIPTION)
    p.add_argument("data", type=Path, help="measured points (CSV, see the schema above)")
    p.add_argument("--soil", required=True, help="starting soil: a name or a YAML file")
    p.add_argument("--wheel", required=True, help="the wheel: a name or a YAML file")
    p.add_argument("--options", default=None,
                   help="starting ModelOptions as a YAML mapping file (default: the defaults)")
    p.add_argument("--set", dest="overrides", type=parse_override, action="append", default=[],
                   metavar="KEY=VALUE", help="override a starting ModelOptions field (repeatable)")
    p.add_argument("--fit", required=True,
                   help="comma-separated Soil / ModelOptions fields to fit, e.g. a0,a1,b0,n1,n2")
    p.add_argument("--train", type=parse_selection, action="append", default=[],
                   metavar="COLUMN=V1,V2",
                   help="fit only these rows (default: every row not held out); repeat to AND")
    p.add_argument("--holdout", type=parse_selection, action="append", default=[],
                   metavar="COLUMN=V1,V2",
                   help="rows kept out of the fit and scored apart, e.g. slip_angle_deg=15,45")
    p.add_argument("--leave-one-out", dest="leave_one_out", default=None, metavar="COLUMN",
                   help="also cross-validate: for each value of COLUMN among the --train rows "
                   "(default all), fit on the others and predict it (e.g. slip_angle_deg)")
    p.add_argument("--lateral-sign", choices=("model", "opposite"), default="model",
                   help="'model': lateral_force_N is the model's Fy (negative for a positive "
                   "slip angle); 'opposite': the source reports it the other way round")
    p.add_argument("--quantities", default=None,
                   help="comma-separated quantities to fit (default all measured: drawbar_pull, "
                   "lateral_force, sinkage, driving_torque)")
    p.add_argument("--weight", dest="weights", type=parse_weight, action="append", default=[],
                   metavar="QUANTITY=FACTOR", help="weight of a quantity (default 1, repeatable)")
    p.add_argument("--bounds", type=parse_bounds, action="append", default=[],
                   metavar="NAME=LOW:HIGH", help="bounds of a parameter, SI units (repeatable)")
    p.add_argument("--starts", type=int, default=4, help="number of starts (default 4)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    p.add_argument("--bootstrap", type=int, default=0,
                   help="uncertainty from N bootstrap refits (default 0: from the Jacobian)")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default ./wtim_output/calibrate)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.add_argument("--dpi", type=int, default=100, help="PNG resolution (default 100)")
    p.set_defaults(func=cmd_calibrate)
    return p


def _selection(pairs: list[tuple[str, list[float]]]) -> dict[str, list[float]] | None:
    return {k: v for k, v in pairs} if pairs else None


def _curves(result: Any, quantities: list[str]) -> dict[float, dict[str, list[float]]]:
    """The calibrated model against slip at each measured slip angle (its rows' mean load)."""
    from wtim_gym.calibration import QUANTITIES
    from wtim_gym.terramechanics import steady_state

    out: dict[float, dict[str, list[float]]] = {}
    rows = [r for r in result.table if r["split"] != "excluded"]
    for beta in sorted({r["slip_angle_deg"] for r in rows}):
        sel = [r for r in rows if r["slip_angle_deg"] == beta]
        load = float(np.mean([r["load_N"] for r in sel]))
        lo, hi = min(r["slip"] for r in sel), max(r["slip"] for r in sel)
        slips = np.linspace(lo, min(hi, 0.98), 41)
        cur: dict[str, list[float]] = {"slip": []}
        for s in slips:
            try:
                st = steady_state(result.soil, result.wheel, load, float(s), math.radians(beta),
                                  result.options)
            except ValueError:
                continue
            vals = {"drawbar_pull": st.drawbar_pull, "lateral_force": float(st.force[1]),
                    "sinkage": st.sinkage, "driving_torque": st.driving_torque}
            cur["slip"].append(float(s))
            for q in quantities:
                col, factor, _ = QUANTITIES[q]
                v = vals[q] / factor
                cur.setdefault(col, []).append(v * result.lateral_sign
                                               if q == "lateral_force" else v)
        out[beta] = cur
    return out


def _fmt_stats(stats: dict[str, dict[str, dict[str, float]]]) -> list[tuple[Any, ...]]:
    return [(split, q, m["r2"], m["rmse"], m["n"]) for split, qs in stats.items()
            for q, m in qs.items()]


def run_calibration(args: argparse.Namespace) -> dict[str, Any]:
    """Run ``calibrate`` for parsed arguments; write the outputs; return calibration.json."""
    from wtim_gym import calibration as cal
    from wtim_gym.testbed.plots import plot_calibration_curves, plot_parity
    from wtim_gym.testbed.sweep import format_table

    t0 = time.perf_counter()
    say = (lambda msg: None) if args.no_progress else (
        lambda msg: print(msg, file=sys.stderr, flush=True))
    out = args.out if args.out is not None else Path("wtim_output") / "calibrate"
    data = cal.read_csv(args.data, lateral_sign=args.lateral_sign)
    say(f"calibrate: {len(data)} points from {args.data}")
    soil = load_soil(args.soil)
    wheel = load_wheel(args.wheel)
    opts_map: dict[str, Any] = dict(load_yaml(args.options)) if args.options else {}
    for meta in ("name", "description", "source", "notes"):
        opts_map.pop(meta, None)
    opts_map.update(dict(args.overrides))
    options = load_options(opts_map, src=str(args.options or "--set"))
    fit = tuple(f.strip() for f in args.fit.split(",") if f.strip())
    quantities = (None if args.quantities is None else
                  [q.strip() for q in args.quantities.split(",") if q.strip()])
    kw: dict[str, Any] = dict(
        quantities=quantities, bounds=dict(args.bounds) or None, starts=args.starts,
        seed=args.seed, weights=dict(args.weights) or None)
    train, holdout = _selection(args.train), _selection(args.holdout)
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", cal.CalibrationWarning)
        res = cal.calibrate(data, soil, wheel, options, fit, holdout=holdout, train=train,
                            bootstrap=args.bootstrap, progress=say, **kw)
    for w in caught:
        if issubclass(w.category, cal.CalibrationWarning):
            print(f"calibrate: warning: {w.message}", file=sys.stderr)
    say(f"calibrate: fitted {', '.join(fit)} in {res.fit_time_s:.2f} s ({res.nfev} evaluations)")
    loo = None
    if args.leave_one_out:
        loo = cal.leave_one_out(data, soil, wheel, options, fit, args.leave_one_out, rows=train,
                                progress=say, **kw)

    out.mkdir(parents=True, exist_ok=True)
    src = f"wtim-gym calibrate {args.data.name} (fitted: {', '.join(fit)})"
    name = f"{soil.name or Path(str(args.soil)).stem}_calibrated"
    soil_map = soil_to_mapping(res.soil, name=name, source=src,
                               description=f"{soil.name or args.soil} calibrated to "
                               f"{args.data.name}")
    soil_map["name"] = name
    soil_path = out / "soil.yaml"
    soil_path.write_text(yaml.safe_dump(soil_map, sort_keys=False))
    wheel_path = out / "wheel.yaml"
    wheel_path.write_text(yaml.safe_dump(
        wheel_to_mapping(res.wheel, name=Path(str(args.wheel)).stem,
                         source=f"as given to {src}"), sort_keys=False))
    opts_out = options_to_mapping(res.options)
    for k in fit:  # always list the fitted fields
        if k in cal.PARAMETERS and cal.PARAMETERS[k].owner == "options":
            opts_out[k] = getattr(res.options, k)
    (out / "options.yaml").write_text(yaml.safe_dump(opts_out, sort_keys=False))
    betas = sorted({r["slip_angle_deg"] for r in res.table if r["split"] != "excluded"})
    exp = {"name": f"{name}_experiment", "description": f"the model calibrated to "
           f"{args.data.name}, at the data's slip angles and mean load", "source": src,
           "soil": str(soil_path.resolve()),
           "load": round(float(np.mean(data.load)), 6),
           "slips": {"start": -0.9, "stop": 0.9, "step": 0.1},
           "slip_angles_deg": betas, "options": opts_out,
           "cases": [{"label": "calibrated", "wheel": str(wheel_path.resolve())}]}
    (out / "experiment.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    res.write_table(out / "predictions.csv")

    summary = res.to_dict()
    argv = getattr(args, "argv", None)
    summary.update(command=None if argv is None else "wtim-gym " + " ".join(argv),
                   data=str(args.data), soil=str(args.soil), wheel=str(args.wheel),
                   fit=list(fit), train=train, holdout=holdout, leave_one_out=loo)
    pngs = []
    if not args.no_plots:
        qs = [q for q in ("drawbar_pull", "lateral_force", "sinkage", "driving_torque")
              if q in res.stats.get("train", {})]
        for q in qs:
            r2 = {s: m[q]["r2"] for s, m in res.stats.items() if q in m}
            pngs.append(plot_parity(res.table, q, out / f"parity_{q}.png", r2=r2, dpi=args.dpi,
                                    title=f"{q.replace('_', ' ')}: fit {', '.join(fit)}"))
        pngs.append(plot_calibration_curves(
            res.table, _curves(res, qs), qs, out / "slip_curves.png", dpi=args.dpi,
            title=f"{args.data.name}: measured (filled: train, open: held out / other), "
            f"calibrated model (lines)"))
    summary["total_time_s"] = time.perf_counter() - t0
    (out / "calibration.json").write_text(json.dumps(_clean(summary), indent=2,
                                                     allow_nan=False))

    print("parameter      value        std error")
    for k, v in res.parameters.items():
        print(f"{k:<10} {v:>12.6g} {res.uncertainty[k]:>12.3g} {cal.PARAMETERS[k].unit}")
    print(format_table(("split", "quantity", "R2", "RMSE (SI)", "n"), _fmt_stats(res.stats)))
    for label, st in res.reference_stats.items():
        print(f"{label} (from the data file, same points):")
        print(format_table(("split", "quantity", "R2", "RMSE (SI)", "n"), _fmt_stats(st)))
    if loo:
        print(f"leave-one-out over {loo['column']}, pooled held-out points:")
        rows = [("model", q, m["r2"], m["rmse"], m["n"]) for q, m in loo["pooled"].items()]
        for label, st in loo["reference_pooled"].items():
            rows += [(label, q, m["r2"], m["rmse"], m["n"]) for q, m in st.items()]
        print(format_table(("model", "quantity", "R2", "RMSE (SI)", "n"), rows))
    for p in [soil_path, wheel_path, out / "options.yaml", out / "experiment.yaml",
              out / "calibration.json", out / "predictions.csv", *pngs]:
        print(f"calibrate: wrote {p}")
    say(f"calibrate: done in {summary['total_time_s']:.1f} s")
    return summary


def _clean(o: Any) -> Any:
    """JSON-ready: numpy scalars as Python numbers, NaN / inf as null, tuples as lists."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``calibrate``: errors in the data, the selection or the fit are messages, status 2."""
    try:
        import scipy  # noqa: F401
    except ImportError:
        print("error: wtim-gym calibrate needs scipy: pip install 'wtim_gym[calibration]'",
              file=sys.stderr)
        return 2
    run_calibration(args)
    return 0


__all__ = ["cmd_calibrate", "parse_bounds", "parse_selection", "parse_weight", "register",
           "run_calibration"]

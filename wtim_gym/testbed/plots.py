"""Matplotlib figures of the testbed (Agg backend: files only, no window)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from wtim_gym.testbed.sweep import select  # noqa: E402


def _unique(rows: Sequence[dict[str, Any]], key: str) -> list[Any]:
    seen: list[Any] = []
    for r in rows:
        if r[key] not in seen:
            seen.append(r[key])
    return seen


def _xy(rows: Sequence[dict[str, Any]], y: str, sign: float = 1.0) -> tuple[list, list]:
    pts = sorted(rows, key=lambda r: r["slip"])
    return [r["slip"] for r in pts], [sign * r[y] for r in pts]


def _save(fig: Any, path: str | os.PathLike[str], dpi: int) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def plot_fig10(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
               title: str = "", dpi: int = 100) -> Path:
    """Drawbar pull and driving torque vs slip, one line per case (paper Fig. 10)."""
    fig, (ax_dp, ax_t) = plt.subplots(1, 2, figsize=(9.0, 3.6), layout="constrained")
    for case in _unique(rows, "case"):
        sub = select(rows, case=case)
        ax_dp.plot(*_xy(sub, "drawbar_pull_N"), marker="o", ms=3, label=case)
        ax_t.plot(*_xy(sub, "driving_torque_Nm"), marker="o", ms=3, label=case)
    ax_dp.set(xlabel="slip ratio s [-]", ylabel="drawbar pull Fx [N]")
    ax_t.set(xlabel="slip ratio s [-]", ylabel="driving torque -My [N m]")
    for ax in (ax_dp, ax_t):
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi)


def plot_fig12(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
               title: str = "", dpi: int = 100) -> Path:
    """Fx and -Fy vs slip: a column per case (wheel), a line per slip angle (paper Fig. 12).

    Our frame gives Fy < 0 for beta > 0 (the soil pushes the wheel back toward -y); the paper plots
    the magnitude of the lateral force, so the lower row shows -Fy.
    """
    cases = _unique(rows, "case")
    betas = sorted(_unique(rows, "slip_angle_deg"))
    fig, axes = plt.subplots(2, len(cases), figsize=(4.3 * len(cases), 6.2), sharey="row",
                             sharex=True, squeeze=False, layout="constrained")
    cmap = plt.get_cmap("viridis")
    for j, case in enumerate(cases):
        for k, beta in enumerate(betas):
            sub = select(rows, case=case, slip_angle_deg=beta)
            color = cmap(k / max(1, len(betas) - 1) * 0.85)
            lab = f"beta = {beta:g} deg"
            axes[0, j].plot(*_xy(sub, "Fx_N"), marker="o", ms=3, color=color, label=lab)
            axes[1, j].plot(*_xy(sub, "Fy_N", -1.0), marker="o", ms=3, color=color, label=lab)
        axes[0, j].set_title(case, fontsize=10)
        axes[1, j].set_xlabel("slip ratio s [-]")
    axes[0, 0].set_ylabel("drawbar pull Fx [N]")
    axes[1, 0].set_ylabel("lateral force -Fy [N]  (Fy < 0)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)
    axes[0, -1].legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi)


def plot_demo(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str], *,
              title: str = "", dpi: int = 100) -> Path:
    """Sinkage, drawbar pull, driving torque (and -Fy when steering) vs slip for one wheel."""
    specs = [("sinkage_m", 1e3, "sinkage [mm]"), ("drawbar_pull_N", 1.0, "drawbar pull Fx [N]"),
             ("driving_torque_Nm", 1.0, "driving torque -My [N m]")]
    if any(abs(r["Fy_N"]) > 1e-9 for r in rows):
        specs.append(("Fy_N", -1.0, "lateral force -Fy [N]"))
    fig, axes = plt.subplots(1, len(specs), figsize=(3.3 * len(specs), 3.3), layout="constrained")
    for ax, (col, scale, label) in zip(axes, specs, strict=True):
        ax.plot(*_xy(rows, col, scale), marker="o", ms=3)
        ax.set(xlabel="slip ratio s [-]", ylabel=label)
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi)


#: Calibration plots: quantity -> (model-table column, axis label, factor CSV unit -> plotted).
CALIBRATION_AXES: dict[str, tuple[str, str]] = {
    "drawbar_pull": ("drawbar_pull_N", "drawbar pull Fx [N]"),
    "lateral_force": ("lateral_force_N", "lateral force [N] (data's sign)"),
    "sinkage": ("sinkage_mm", "sinkage [mm]"),
    "driving_torque": ("driving_torque_Nm", "driving torque -My [N m]"),
}


def plot_parity(table: Sequence[dict[str, Any]], quantity: str, path: str | os.PathLike[str],
                *, r2: dict[str, float] | None = None, title: str = "",
                dpi: int = 100) -> Path:
    """Model against measurement for one quantity, a marker per split (calibration)."""
    col, label = CALIBRATION_AXES[quantity]
    fig, ax = plt.subplots(figsize=(4.2, 4.0), layout="constrained")
    styles = {"train": ("o", "C0"), "holdout": ("s", "C3"), "other": ("^", "C2")}
    lo, hi = math.inf, -math.inf
    for split, (marker, color) in styles.items():
        pts = [(r[col], r["model_" + col]) for r in table if r["split"] == split
               and math.isfinite(r.get(col, math.nan)) and math.isfinite(r["model_" + col])]
        if not pts:
            continue
        xs, ys = zip(*pts, strict=True)
        lo, hi = min(lo, *xs, *ys), max(hi, *xs, *ys)
        lab = split if not r2 or split not in r2 else f"{split} (R² = {r2[split]:.3f})"
        ax.scatter(xs, ys, marker=marker, s=18, color=color, label=lab,
                   facecolors="none" if split != "train" else color)
    if math.isfinite(lo):
        pad = 0.05 * (hi - lo or 1.0)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="k", lw=0.7)
    ax.set(xlabel=f"measured {label}", ylabel=f"model {label}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, path, dpi)


def plot_calibration_curves(table: Sequence[dict[str, Any]],
                            curves: dict[float, dict[str, Sequence[float]]],
                            quantities: Sequence[str], path: str | os.PathLike[str], *,
                            title: str = "", dpi: int = 100) -> Path:
    """Quantities against slip, a colour per slip angle: measurements as points (filled:
    training, open: held out or other), the calibrated model as lines (``curves``: slip angle
    in degrees -> {"slip": ..., <table column>: ...})."""
    fig, axes = plt.subplots(1, len(quantities), figsize=(3.6 * len(quantities), 3.5),
                             layout="constrained", squeeze=False)
    betas = sorted({r["slip_angle_deg"] for r in table if r["split"] != "excluded"})
    cmap = plt.get_cmap("viridis")
    for ax, q in zip(axes[0], quantities, strict=True):
        col, label = CALIBRATION_AXES[q]
        for k, beta in enumerate(betas):
            color = cmap(k / max(1, len(betas) - 1) * 0.9)
            rows = [r for r in table if r["slip_angle_deg"] == beta
                    and math.isfinite(r.get(col, math.nan))]
            for split, face in (("train", color), ("holdout", "none"), ("other", "none")):
                pts = [(r["slip"], r[col]) for r in rows if r["split"] == split]
                if pts:
                    xs, ys = zip(*pts, strict=True)
                    ax.scatter(xs, ys, s=16, color=color, facecolors=face, lw=0.9)
            if beta in curves and col in curves[beta]:
                ax.plot(curves[beta]["slip"], curves[beta][col], color=color, lw=1.2,
                        label=f"{beta:g} deg")
        ax.set(xlabel="slip ratio s [-]", ylabel=label)
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[0, 0].legend(fontsize=7, title="slip angle (lines: model)", title_fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi)

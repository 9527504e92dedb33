"""The WTIM paper's Section 4.3 experiment: an 8WD skid-steer UGV turning on clay.

Run:  python examples/skid_steer_ugv.py [--left 1.0] [--right 2.0] [--duration 60] [--quick]
                                        [--rover ugv8] [--out DIR]

The paper commands the left and right wheels of an 8WD skid-steering UGV with different, roughly
constant speeds (its Fig. 13, measured) and compares the GPS trajectory of the vehicle centre with
the WTIM + MBS prediction (Fig. 14). The measured speed traces are only given as a figure, so this
script uses constant commands, by default left 1.0 rad/s and right 2.0 rad/s (0.25 / 0.50 m/s at the
rim), stepped on after the vehicle has settled (like the near-constant traces of Fig. 13), on the
paper's Table VI clay (``paper_table6_clay``) with its model options (theta_m = 0.5 theta_f, theta_r
= 0, isotropic Janosi shear). Every wheel's soil force is WTIM's, including the lateral shear and
side-wall forces that resist the wheels' sideways scrubbing; nothing in the coupling knows the
vehicle is turning.

Outputs (into ``--out``): ``<rover>_turn.png`` (trajectory of the vehicle centre with the no-slip
kinematic circle and the fitted circle; left/right wheel speeds vs time as in Fig. 13; yaw rate)
and ``<rover>_turn.csv`` (t, x, y, yaw, left/right wheel speed, yaw rate). Printed: the steady
turning radius (from v/Omega and from a circle fit) and the effective track

    B_eff = r (omega_R - omega_L) / Omega,

the track a no-slip skid-steer vehicle would need to turn at the measured yaw rate Omega with the
measured wheel speeds, against the geometric track B. Measured skid-steer vehicles have
B_eff / B = 1.5-1.9 (Husky 1.875, Jackal 1.5; docs/rovers.md). Here the ratio *emerges* from the
soil's lateral shear on the scrubbing wheels: no fudge factor is applied anywhere.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np

from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain
from wtim_gym.terramechanics import ModelOptions

SOIL = "paper_table6_clay"
# Table VI: a0 = 0.5, a1 = 0 (theta_m = 0.5 theta_f), b0 = b1 = 0 (theta_r = 0); isotropic shear
TABLE6_OPTIONS = ModelOptions(a0=0.5, a1=0.0, b0=0.0, b1=0.0, shear="isotropic",
                              shear_law="janosi")


def circle_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Algebraic (Kasa) least-squares circle: (cx, cy, R)."""
    A = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    (a0, a1, a2), *_ = np.linalg.lstsq(A, b, rcond=None)
    cx, cy = 0.5 * a0, 0.5 * a1
    return float(cx), float(cy), float(math.sqrt(a2 + cx * cx + cy * cy))


def run(rover: str, left: float, right: float, duration: float, settle_frac: float) -> dict:
    size = 36.0
    terrain = Terrain.flat(SOIL, size, 0.1)
    sim = Simulation(rover, terrain, options=TABLE6_OPTIONS, start=(0.0, -0.35 * size, 0.0))
    try:
        cfg = sim.cfg
        sides = np.array([ws.side for ws in cfg.driven_wheels])
        target = np.where(sides == "left", left, right)
        dt = sim.dt
        sim.step(int(round(0.5 / dt)))                     # settle on the clay
        t0 = sim.time
        rec_every = max(1, int(round(0.02 / dt)))
        rows = []
        sim.set_wheel_commands(target)
        while sim.time - t0 < duration:
            sim.step(rec_every)
            if sim.off_terrain(1.0) or sim.is_upside_down():
                break
            x, y, _ = sim.base_position()
            w = sim.wheel_speeds()
            _, ang = sim.base_velocity()
            lin, _ = sim.base_velocity()
            rows.append((sim.time - t0, x, y, sim.roll_pitch_yaw()[2],
                         float(np.mean(w[sides == "left"])), float(np.mean(w[sides == "right"])),
                         float(ang[2]), float(np.hypot(lin[0], lin[1]))))
        a = np.array(rows)
        r = sim.wheels_readout()
        return {"rec": a, "radius": cfg.wheels[0].radius, "track": cfg.geometry["track"],
                "wheelbase": cfg.geometry.get("wheelbase", float("nan")), "mass": cfg.mass,
                "settle_frac": settle_frac, "slip": r.slip, "slip_angle": r.slip_angle,
                "left_right_slip": (float(np.mean(r.slip[[s == "left" for s in
                                                           [ws.side for ws in cfg.wheels]]])),
                                    float(np.mean(r.slip[[s == "right" for s in
                                                           [ws.side for ws in cfg.wheels]]]))),
                "power": sim.power.summary()}
    finally:
        sim.close()


def analyse(d: dict) -> dict:
    a = d["rec"]
    t, x, y, yaw, wl, wr, wz, v = a.T
    steady = t >= d["settle_frac"] * t[-1]
    yaw_u = np.unwrap(yaw)
    omega = float(np.polyfit(t[steady], yaw_u[steady], 1)[0])        # mean yaw rate [rad/s]
    speed = float(np.mean(v[steady]))
    omega_l, omega_r = float(np.mean(wl[steady])), float(np.mean(wr[steady]))
    r, B = d["radius"], d["track"]
    cx, cy, R_fit = circle_fit(x[steady], y[steady])
    R_kin = 0.5 * B * (omega_r + omega_l) / (omega_r - omega_l)
    B_eff = r * (omega_r - omega_l) / omega
    return {"omega": omega, "speed": speed, "R_v_over_omega": speed / omega, "R_fit": R_fit,
            "centre": (cx, cy), "R_kin": R_kin, "B_eff": B_eff, "ratio": B_eff / B,
            "omega_l": omega_l, "omega_r": omega_r, "yaw_total": float(yaw_u[-1] - yaw_u[0]),
            "t_steady": float(t[steady][0]),
            "speed_kin": 0.5 * r * (omega_l + omega_r)}


def plot(rover: str, d: dict, m: dict, path: Path, left: float, right: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, x, y, yaw, wl, wr, wz, v = d["rec"].T
    fig = plt.figure(figsize=(10.0, 4.6), dpi=80)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.15, 1.0))
    a = fig.add_subplot(gs[:, 0])
    a.plot(x, y, color="tab:red", lw=1.8, label="vehicle centre (WTIM + PyBullet)")
    a.plot(x[0], y[0], "o", color="tab:red", ms=4)
    th = np.linspace(0, 2 * np.pi, 200)
    cx, cy = m["centre"]
    a.plot(cx + m["R_fit"] * np.cos(th), cy + m["R_fit"] * np.sin(th), color="tab:gray",
           lw=0.8, ls="--", label=f"fitted circle R = {m['R_fit']:.2f} m")
    # no-slip kinematic circle through the start, centre to the left of the initial heading
    kx, ky = x[0] - m["R_kin"] * math.sin(yaw[0]), y[0] + m["R_kin"] * math.cos(yaw[0])
    a.plot(kx + m["R_kin"] * np.cos(th), ky + m["R_kin"] * np.sin(th), color="tab:blue",
           lw=0.8, ls=":", label=f"no-slip kinematics R = {m['R_kin']:.2f} m")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title(f"{rover} on {SOIL}: B_eff / B = {m['ratio']:.2f}")
    a.legend(fontsize=7, loc="lower right")
    a.grid(alpha=0.3)
    b = fig.add_subplot(gs[0, 1])
    b.plot(t, wl, label=f"left (cmd {left:g})", color="tab:green")
    b.plot(t, wr, label=f"right (cmd {right:g})", color="tab:purple")
    b.set_ylabel("wheel speed [rad/s]")
    b.set_title("wheel angular velocities (cf. paper Fig. 13)", fontsize=9)
    b.legend(fontsize=7)
    b.grid(alpha=0.3)
    c = fig.add_subplot(gs[1, 1], sharex=b)
    c.plot(t, wz, color="tab:orange", lw=0.8, label="yaw rate")
    c.axhline(m["omega"], color="k", lw=0.8, ls="--", label=f"steady mean {m['omega']:.4f}")
    c.axvspan(m["t_steady"], t[-1], color="0.9", zorder=-1)
    c.set_xlabel("t [s]")
    c.set_ylabel("yaw rate [rad/s]")
    c.legend(fontsize=7)
    c.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rover", default="ugv8", choices=("ugv8", "husky"),
                    help="ugv8 (the paper's vehicle) or husky (for comparison)")
    ap.add_argument("--left", type=float, default=1.0, help="left wheel speed [rad/s] (1.0)")
    ap.add_argument("--right", type=float, default=2.0, help="right wheel speed [rad/s] (2.0)")
    ap.add_argument("--duration", type=float, default=60.0, help="drive time [s] (60)")
    ap.add_argument("--out", type=Path, default=Path("wtim_output/skid_steer_ugv"))
    ap.add_argument("--quick", action="store_true", help="15 s drive")
    args = ap.parse_args(argv)
    if args.left == args.right:
        ap.error("--left and --right must differ for a turn")
    duration = 15.0 if args.quick else args.duration
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    d = run(args.rover, args.left, args.right, duration, settle_frac=0.25)
    m = analyse(d)
    if not m["speed"] > 0.1 * abs(m["speed_kin"]):
        print(f"WARNING: the vehicle barely moves ({m['speed']:.3f} m/s vs "
              f"{m['speed_kin']:.3f} m/s no-slip): the wheels are held at a standstill "
              "fixed point of the motor/soil coupling at low commanded speeds (reported to "
              "the lead); the numbers below are meaningless.")
    png = args.out / f"{args.rover}_turn.png"
    plot(args.rover, d, m, png, args.left, args.right)
    csv_path = args.out / f"{args.rover}_turn.csv"
    with csv_path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "x_m", "y_m", "yaw_rad", "omega_left_rad_s", "omega_right_rad_s",
                    "yaw_rate_rad_s", "speed_m_s"])
        w.writerows(np.round(d["rec"], 6).tolist())
    sl, sr = d["left_right_slip"]
    print(f"{args.rover} on {SOIL}, Table VI options; commands left {args.left:g} rad/s, right "
          f"{args.right:g} rad/s; {d['rec'][-1, 0]:.1f} s simulated in "
          f"{time.perf_counter() - t0:.1f} s wall -> {png}, {csv_path}")
    print(f"  steady window t >= {m['t_steady']:.1f} s: wheel speeds L {m['omega_l']:.3f} / "
          f"R {m['omega_r']:.3f} rad/s, yaw rate {m['omega']:.4f} rad/s, speed "
          f"{m['speed']:.3f} m/s (no-slip {m['speed_kin']:.3f} m/s), heading change "
          f"{math.degrees(m['yaw_total']):.0f} deg")
    print(f"  turning radius: v/Omega {m['R_v_over_omega']:.2f} m, circle fit {m['R_fit']:.2f} m; "
          f"no-slip kinematic {m['R_kin']:.2f} m")
    print(f"  effective track B_eff = r (wR - wL) / Omega = {m['B_eff']:.2f} m vs geometric "
          f"{d['track']:.2f} m: ratio {m['ratio']:.2f} (measured skid-steer vehicles: 1.5-1.9; "
          f"wheelbase/track {d['wheelbase'] / d['track']:.2f})")
    print(f"  last step: mean slip left {sl:.2f}, right {sr:.2f}; slip angles "
          f"{np.round(np.degrees(d['slip_angle']), 1).tolist()} deg")
    print("  B_eff emerges from WTIM's lateral shear and side-wall forces on the scrubbing "
          "wheels; no fudge factor.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

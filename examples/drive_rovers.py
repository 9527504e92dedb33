"""Drive each rover over a seeded course of rough firm ground with a soft patch; plot and animate.

Run:  python examples/drive_rovers.py [--rover husky] [--quick] [--out DIR] [--format gif|mp4]

For every rover (husky, mer, ugv8, or the ``--rover`` ones) this builds the default course, a
seeded fractal-rough strip of firm ``wong_lete_sand`` (rms 1 cm) with a round, slightly sunken patch
of soft ``paper_table3_fjs1`` (the FJS-1 lunar simulant) on the path, and drives the rover at its
nominal speed: straight through the patch, then a gentle left turn (skid-steer: right wheels 20 %
faster; MER: corner wheels steered 0.15 rad). It writes into ``--out``:

* ``<rover>.png``: trajectory (x-y over the terrain's height map, soft patch outlined), per-wheel
  slip and sinkage vs time, electrical power (motors, and with the hotel load) and cumulative
  energy vs time;
* ``<rover>.gif`` (Pillow, default) or ``<rover>.mp4`` (needs ``imageio`` + ``imageio-ffmpeg``):
  frames from ``Simulation.render`` (headless TinyRenderer; the ruts show), 160x120 at 10 fps;

and prints a summary: distance, energy, J/m, cost of transport, mean slip. The drive is seeded and
deterministic. ``--terrain flat|rough|soft`` picks a simpler ground. A rover whose drive goes
unphysical (flipped, launched, NaN) is skipped with a note.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.sim.simulation import Simulation, SimulationError
from wtim_gym.sim.terrain import Terrain

ROVERS = ("husky", "mer", "ugv8")
FIRM, SOFT = "wong_lete_sand", "paper_table3_fjs1"
REC_HZ = 50.0          # samples per second of simulated time in the plots


# ------------------------------------------------------------------------------------- course
def course_length(rover: str, duration: float) -> float:
    """Path length [m] the rover covers in ``duration`` at its nominal speed."""
    return load_rover_config(rover).nominal_speed * duration


def build_terrain(kind: str, path: float, seed: int, spacing: float = 0.05
                  ) -> tuple[Terrain, tuple[float, float], tuple[float, float, float] | None]:
    """The terrain, the start (x, y) and the soft patch (cx, cy, radius) or None.

    The strip is ``path + 5`` m long and 6 m wide, centred on the origin; the rover starts 2 m from
    its -x end, and the patch (if any) is centred 40 % along the path.
    """
    length = max(path + 5.0, 6.0)
    size = (length, 6.0)
    start = (-0.5 * length + 2.0, 0.0)
    radius = float(np.clip(0.25 * path, 0.6, 2.0))
    patch = (start[0] + 0.4 * path + 0.5, 0.0, radius)
    if kind == "flat":
        return Terrain.flat(FIRM, size, spacing), start, None
    rough = Terrain.rough(FIRM, rms=0.01, correlation=0.5, hurst=0.8, seed=seed, size=size,
                          spacing=spacing)
    if kind == "rough":
        return rough, start, None
    soft = Terrain.soft_patch(FIRM, SOFT, center=patch[:2], radius=radius, depth=0.03, size=size,
                              spacing=spacing)
    if kind == "soft":
        return soft, start, patch
    # "course": rough firm ground with the sunken soft patch on the path
    heights = rough.heights0 + soft.heights0
    t = Terrain(heights, spacing, soft.soils, soft.soil_map, origin=(rough.x0, rough.y0))
    return t, start, patch


# --------------------------------------------------------------------------------------- drive
def commands(sim: Simulation, turning: bool) -> tuple[np.ndarray, np.ndarray]:
    """(wheel speeds [rad/s] per driven wheel, steering angles [rad]) for straight or turning."""
    cfg = sim.cfg
    w = np.full(len(cfg.driven_wheels), cfg.nominal_wheel_speed)
    steer = np.zeros(len(sim.rover.steer_joints))
    if turning:
        if len(steer):   # Ackermann-like: front corners into the turn, rear corners out of it
            x = np.array([_wheel_x(sim, ws.link) for ws in cfg.steerable_wheels])
            steer = np.where(x > 0, 0.15, -0.15)
        else:            # skid-steer: right side faster turns left
            right = np.array([ws.side == "right" for ws in cfg.driven_wheels])
            w = np.where(right, 1.1 * w, 0.9 * w)
    return w, steer


def _wheel_x(sim: Simulation, link: str) -> float:
    """x of a wheel link in the base frame at the start (front > 0)."""
    p, cid, body = sim.p, sim.cid, sim.rover.body
    j = sim.rover.link_index[link]
    wp = np.asarray(p.getLinkState(body, j, computeForwardKinematics=1, physicsClientId=cid)[0])
    bp, _ = sim.base_pose()
    return float(sim.base_rotation().T.dot(wp - bp)[0])


def drive(rover: str, kind: str, duration: float, seed: int, n_frames: int, size: tuple[int, int]
          ) -> dict:
    path = course_length(rover, duration)
    terrain, start, patch = build_terrain(kind, path, seed)
    sim = Simulation(rover, terrain, start=(start[0], start[1], 0.0))
    try:
        return _drive(sim, duration, n_frames, size, patch)
    finally:
        sim.close()


def _drive(sim: Simulation, duration: float, n_frames: int, size: tuple[int, int],
           patch) -> dict:
    cfg = sim.cfg
    dt = sim.dt
    z0 = sim.base_position()[2]
    sim.step(int(round(0.5 / dt)))             # settle on the soil (not recorded)
    sim.power.reset()
    t_settle = sim.time
    rec_every = max(1, int(round(1.0 / (REC_HZ * dt))))
    n_rec = int(round(duration / (rec_every * dt)))
    frame_at = set(np.linspace(0, n_rec - 1, n_frames).round().astype(int).tolist()) \
        if n_frames > 0 else set()
    geo = cfg.geometry
    cam = 1.6 * max(geo.get("wheelbase", 1.0), geo.get("track", 1.0)) + 1.2
    rec: dict[str, list] = {k: [] for k in ("t", "pos", "yaw", "slip", "sinkage", "e_prop",
                                            "e_total")}
    frames = []
    turning = False
    w, steer = commands(sim, False)
    sim.set_wheel_commands(w)
    for k in range(n_rec):
        if not turning and k >= 0.6 * n_rec:
            turning = True
            w, steer = commands(sim, True)
            sim.set_wheel_commands(w)
            if len(steer):
                sim.set_steering(steer)
        sim.step(rec_every)
        why = sim.drive_problem(z0, edge_margin=0.3)
        if why:
            return {"skip": f"{why} at t = {sim.time - t_settle:.2f} s"}
        r = sim.wheels_readout()
        rec["t"].append(sim.time - t_settle)
        rec["pos"].append(sim.base_position())
        rec["yaw"].append(sim.roll_pitch_yaw()[2])
        rec["slip"].append(r.slip)
        rec["sinkage"].append(np.where(r.contact, r.sinkage, np.nan))   # none when lifted
        rec["e_prop"].append(sim.power.propulsion_energy())
        rec["e_total"].append(sim.power.total_energy())
        if k in frame_at:
            frames.append(sim.render(size[0], size[1], distance=cam, yaw=-60.0, pitch=-25.0))
    out = {k: np.asarray(v) for k, v in rec.items()}
    out["frames"] = frames
    out["summary"] = sim.power.summary()
    out["mass"] = cfg.mass
    out["hotel"] = cfg.avionics_power
    out["driven"] = np.array([sim.rover.wheel_joints.tolist().index(j)
                              for j in sim.rover.driven_joints])
    out["wheel_names"] = [ws.name for ws in cfg.wheels]
    t = sim.terrain
    out["terrain"] = (t.heights0.copy(), t.extent, patch)
    out["dug"] = sim.dug_volume
    out["max_rut"] = float(t.deformation().max())
    return out


# -------------------------------------------------------------------------------------- output
def plot(rover: str, d: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = d["t"]
    fig, ax = plt.subplots(2, 2, figsize=(9.0, 6.4), dpi=80)
    fig.suptitle(f"{rover}: WTIM soil, {d['summary']['distance']:.2f} m in {t[-1]:.1f} s")
    h, (xmin, xmax, ymin, ymax), patch = d["terrain"]
    a = ax[0, 0]
    pos = d["pos"]
    pad = 1.0
    im = a.imshow(h * 100, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap="gray",
                  interpolation="nearest")
    fig.colorbar(im, ax=a, label="height [cm]", shrink=0.8)
    if patch is not None:
        a.add_patch(plt.Circle(patch[:2], patch[2], fill=False, color="tab:orange", ls="--",
                               label="soft patch"))
    a.plot(pos[:, 0], pos[:, 1], color="tab:red", lw=1.5, label="base (CoM)")
    a.plot(pos[0, 0], pos[0, 1], "o", color="tab:red", ms=4)
    a.set_xlim(pos[:, 0].min() - pad, pos[:, 0].max() + pad)
    a.set_ylim(pos[:, 1].min() - pad, pos[:, 1].max() + pad)
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_title("trajectory")
    a.legend(loc="upper left", fontsize=7)
    names = d["wheel_names"]
    for col, (key, scale, label) in enumerate((("slip", 1.0, "slip ratio [-]"),
                                               ("sinkage", 1000.0, "sinkage [mm]"))):
        a = ax[0, 1] if col == 0 else ax[1, 0]
        for i, n in enumerate(names):
            a.plot(t, d[key][:, i] * scale, lw=0.9, label=n)
        a.set_xlabel("t [s]")
        a.set_ylabel(label)
        a.set_title(f"per-wheel {key}" + (" (gaps: wheel off the ground)" if col else ""))
        a.grid(alpha=0.3)
    ax[0, 1].legend(fontsize=6, ncol=2)
    a = ax[1, 1]
    tt = np.r_[0.0, t]
    e = np.r_[0.0, d["e_prop"]]
    p_motor = np.diff(e) / np.diff(tt)
    a.plot(t, p_motor, color="tab:blue", lw=0.9, label="motors (V I)")
    a.plot(t, p_motor + d["hotel"], color="tab:purple", lw=0.9, label="+ hotel load")
    a.set_xlabel("t [s]")
    a.set_ylabel("electrical power [W]")
    a.set_title("power and energy")
    a.grid(alpha=0.3)
    b = a.twinx()
    b.plot(t, d["e_prop"] / 1000, color="tab:green", lw=1.2, ls="--", label="energy, motors")
    b.plot(t, d["e_total"] / 1000, color="tab:olive", lw=1.2, ls=":", label="energy, total")
    b.set_ylabel("cumulative energy [kJ]")
    lines = a.get_lines() + b.get_lines()
    a.legend(lines, [ln.get_label() for ln in lines], fontsize=6, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_animation(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """GIF with Pillow, or MP4 with imageio-ffmpeg when ``path`` ends in .mp4."""
    if path.suffix == ".mp4":
        import imageio.v2 as imageio  # optional: pip install imageio imageio-ffmpeg

        with imageio.get_writer(path, fps=fps, macro_block_size=8) as w:
            for f in frames:
                w.append_data(f)
        return path
    from PIL import Image

    imgs = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE, colors=128)
            for f in frames]
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=int(round(1000 / fps)),
                 loop=0, optimize=True)
    return path


def summarize(rover: str, d: dict) -> str:
    s = d["summary"]
    slip = d["slip"][:, d["driven"]]
    return (f"{rover:<6} distance {s['distance']:6.2f} m  energy {s['propulsion_energy']:8.1f} J "
            f"(total incl. hotel {s['total_energy']:8.1f} J)  {s['energy_per_metre']:7.1f} J/m  "
            f"CoT {s['cost_of_transport']:.3f}  mean slip {float(np.mean(slip)):.3f}  "
            f"max sinkage {1000 * float(np.nanmax(d['sinkage'])):.1f} mm  "
            f"max rut {1000 * d['max_rut']:.1f} mm")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rover", action="append", choices=ROVERS, help="rover(s) (default: all)")
    ap.add_argument("--terrain", choices=("course", "flat", "rough", "soft"), default="course")
    ap.add_argument("--seed", type=int, default=0, help="terrain seed (0)")
    ap.add_argument("--duration", type=float, default=None,
                    help="drive time [s] (default: 8 m at nominal speed, at most 30 s)")
    ap.add_argument("--out", type=Path, default=Path("wtim_output/drive_rovers"))
    ap.add_argument("--format", choices=("gif", "mp4"), default="gif")
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--frames", type=int, default=40, help="animation frames (40 = 4 s at 10 fps)")
    ap.add_argument("--size", default="160x120", help="animation frame size WxH (160x120)")
    ap.add_argument("--quick", action="store_true", help="2 s drives, 10 frames")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    if len(size) != 2 or min(size) < 16:
        ap.error("--size must be WxH, both >= 16")
    if args.quick:
        args.frames = min(args.frames, 10)
    args.out.mkdir(parents=True, exist_ok=True)
    lines = []
    for rover in args.rover or ROVERS:
        cfg = load_rover_config(rover)
        duration = args.duration or (2.0 if args.quick else min(8.0 / cfg.nominal_speed, 30.0))
        t0 = time.perf_counter()
        try:
            d = drive(rover, args.terrain, duration, args.seed, args.frames, size)
        except SimulationError as exc:
            d = {"skip": f"SimulationError: {exc}"}
        if "skip" in d:
            print(f"{rover}: skipped, its drive went unphysical ({d['skip']}); "
                  "rover still being stabilised?", file=sys.stderr)
            continue
        png = args.out / f"{rover}.png"
        plot(rover, d, png)
        anim = write_animation(d["frames"], args.out / f"{rover}.{args.format}", args.fps) \
            if d["frames"] else None
        lines.append(summarize(rover, d))
        print(f"{rover}: {duration:.1f} s drive in {time.perf_counter() - t0:.1f} s wall -> "
              f"{png}" + (f", {anim}" if anim else ""))
    print()
    for ln in lines:
        print(ln)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

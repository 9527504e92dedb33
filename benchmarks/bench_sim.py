"""Physics steps per second of the WTIM coupling against PyBullet's own rigid contact, per rover.

Run:  python benchmarks/bench_sim.py [--quick] [--rover husky] [--steps 2000] [--repeats 3]

For each rover (husky, mer, ugv8), in one run:

* **WTIM**: ``Simulation`` on flat ``wong_lete_sand`` at dt = 1/200 s, wheels speed-commanded to the
  rover's nominal speed, timed over a steady drive (after settling and accelerating). Every
  physics step reads the wheel states, evaluates the soil model for all wheels in C
  (``Coupler.compute``), applies the forces, runs the motor model (``Coupler.drive``), steps
  Bullet and ends the step (``Coupler.after_step``: the soil memory's ruts and digging, and the
  books).
* **soil share**: a second, identical drive with the coupler wrapped so that ``compute`` and
  ``after_step`` are timed (the share of the step spent in the soil model; the wrapper's own
  overhead, calibrated on an empty call, is subtracted). ``drive`` (the motor model) is reported
  separately.
* **PyBullet**: the same URDF loaded the same way (``load_rover``: inertia from file, steering
  held, rocker differential) on a ``GEOM_PLANE``, wheels colliding with it (Bullet's rigid
  contact), PyBullet's velocity motors at the same wheel speed with the stall torque as force
  limit, same dt; only ``stepSimulation`` is timed.

ratio = (WTIM time per step) / (PyBullet time per step); target (issue 3): <= 2.0. Each figure is
the best of ``--repeats`` repeats (the machine is shared and noisy, ±10 % between runs), and all
ratios come from the same run. A rover whose WTIM drive is not sane (flipped, launched, NaN, a
wheel off flat ground, mean slip >= 0.3 on flat firm sand) is skipped with a note. Timing only:
nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
import warnings

import numpy as np

from wtim_gym.sim.bullet_client import connect, quiet_fds
from wtim_gym.sim.rover_assets import load_rover
from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.sim.simulation import Simulation, SimulationError
from wtim_gym.sim.terrain import Terrain

ROVERS = ("husky", "mer", "ugv8")
SOIL = "wong_lete_sand"
TARGET_RATIO = 2.0


class _TimedCoupler:
    """Delegates to the C Coupler, timing ``compute`` (or ``compute_rigid``), ``after_step``
    (the ruts, digging and books) and ``drive``."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self.t_compute = self.t_deform = self.t_drive = 0.0
        self.calls = 0

    def compute(self, states, *want_tuples):
        t0 = time.perf_counter()
        out = self._inner.compute(states, *want_tuples)
        self.t_compute += time.perf_counter() - t0
        self.calls += 1
        return out

    def compute_rigid(self, *args):  # the rigid chassis' compute (wheel states from the base)
        t0 = time.perf_counter()
        out = self._inner.compute_rigid(*args)
        self.t_compute += time.perf_counter() - t0
        self.calls += 1
        return out

    def rigid_step(self, pos, orn, lin, ang, joints, cmd, mode, dt, belly_on):
        """The rigid chassis' one-call step, as its parts (to time them apart)."""
        self.compute_rigid(pos, orn, lin, ang, joints)
        if belly_on and self._inner.belly_near(pos, orn):
            self._inner.belly(pos, orn, lin, ang, False)
        return self.drive(joints, cmd, mode, dt, pos)

    def after_step(self, dt, base_pos):
        t0 = time.perf_counter()
        out = self._inner.after_step(dt, base_pos)
        self.t_deform += time.perf_counter() - t0
        return out

    def drive(self, js, cmd, mode, dt, *com):
        t0 = time.perf_counter()
        out = self._inner.drive(js, cmd, mode, dt, *com)
        self.t_drive += time.perf_counter() - t0
        return out

    def __getattr__(self, name):
        return getattr(self._inner, name)


def _timer_overhead(n: int = 20000) -> float:
    """Cost [s] of one wrapped no-op call with two perf_counter reads (subtracted per call)."""
    class _Null:
        def after_step(self, dt, base_pos):
            return None

    w = _TimedCoupler(_Null())
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            w.after_step(0.0, None)
        best = min(best, (time.perf_counter() - t0) / n)
    # a bare method call on the C object would cost ~0.05 us; the rest is the wrapper
    return max(best - 5e-8, 0.0)


def _terrain(length: float) -> Terrain:
    return Terrain.flat(SOIL, (length, 6.0), 0.05)


def _new_sim(rover: str, dt: float, length: float) -> tuple[Simulation, np.ndarray]:
    with warnings.catch_warnings():
        # dt = 1/200 is above the motor loop's conservative static bound for mer/ugv8
        # (MotorBank.max_stable_dt); the steady drive is stable and checked below.
        warnings.simplefilter("ignore", RuntimeWarning)
        sim = Simulation(rover, _terrain(length), dt=dt, start=(-0.5 * length + 1.5, 0.0, 0.0))
    cmd = np.full(len(sim.cfg.driven_wheels), sim.cfg.nominal_wheel_speed)
    return sim, cmd


def bench_wtim(rover: str, dt: float, steps: int, repeats: int, overhead: float) -> dict:
    cfg = load_rover_config(rover)
    length = 4.0 + repeats * 2 * steps * dt * cfg.nominal_speed * 1.2 + 4.0
    sim, cmd = _new_sim(rover, dt, length)
    try:
        z0 = sim.base_position()[2]
        sim.step(int(round(1.0 / dt)))          # settle 1 s
        sim.set_wheel_commands(cmd)
        sim.step(int(round(1.0 / dt)))          # accelerate 1 s
        why = sim.drive_problem(z0)
        if why:
            return {"skip": why}
        best_full = math.inf
        best_share = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim.step(steps)
            best_full = min(best_full, (time.perf_counter() - t0) / steps)
            # the same drive with the soil model timed, in the Python loop (inside PyBullet,
            # Simulation.bullet_loop, the coupler's calls cannot be wrapped)
            with sim.coupler_wrapped(_TimedCoupler) as timed:
                t0 = time.perf_counter()
                sim.step(steps)
                total = time.perf_counter() - t0
            n = timed.calls
            soil = max(timed.t_compute + timed.t_deform - 2 * n * overhead, 0.0)
            drive = max(timed.t_drive - n * overhead, 0.0)
            total -= 3 * n * overhead
            share = (soil / total, drive / total, timed.t_compute / n, timed.t_deform / n)
            if best_share is None or total < best_share[0]:
                best_share = (total, share)
        why = sim.drive_problem(z0)
        r = sim.wheels_readout()
        if not why and not r.contact.all():
            why = f"wheels off the ground on flat sand: {np.flatnonzero(~r.contact).tolist()}"
        if not why and not abs(float(np.mean(r.slip))) < 0.3:
            why = f"mean slip {float(np.mean(r.slip)):.2f} on flat firm sand at nominal speed"
        if why:
            return {"skip": why}
        _, share = best_share
        return {"step_s": best_full, "soil_share": share[0], "motor_share": share[1],
                "compute_us": share[2] * 1e6 - overhead * 1e6,
                "deform_us": share[3] * 1e6 - overhead * 1e6,
                "slip": float(np.mean(r.slip)), "sinkage": float(np.mean(r.sinkage)),
                "n_wheels": len(sim.wheels)}
    except SimulationError as exc:
        return {"skip": f"SimulationError: {exc}"}
    finally:
        sim.close()


def bench_bullet(rover: str, dt: float, steps: int, repeats: int) -> dict:
    """The same rover on a plane with Bullet's rigid wheel contact and velocity motors."""
    cfg = load_rover_config(rover)
    p, cid = connect()
    try:
        p.setGravity(0.0, 0.0, -9.80665, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=0, physicsClientId=cid)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        p.createMultiBody(0, plane, -1, [0, 0, 0], physicsClientId=cid)
        rv = load_rover(p, cfg, None, physics_client_id=cid)
        from wtim_gym.sim.motor import MotorBank

        stall = MotorBank.from_rover_config(cfg).stall_torque
        driven = [int(j) for j in rv.driven_joints]
        w = cfg.nominal_wheel_speed
        p.setJointMotorControlArray(rv.body, driven, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * len(driven),
                                    forces=stall.tolist(), physicsClientId=cid)
        step = p.stepSimulation
        for _ in range(int(round(1.0 / dt))):
            step(physicsClientId=cid)
        p.setJointMotorControlArray(rv.body, driven, p.VELOCITY_CONTROL,
                                    targetVelocities=[w] * len(driven),
                                    forces=stall.tolist(), physicsClientId=cid)
        for _ in range(int(round(1.0 / dt))):
            step(physicsClientId=cid)
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                step(physicsClientId=cid)
            best = min(best, (time.perf_counter() - t0) / steps)
        lin, _ = p.getBaseVelocity(rv.body, physicsClientId=cid)
        contacts = len(p.getContactPoints(bodyA=rv.body, physicsClientId=cid))
        return {"step_s": best, "speed": float(np.hypot(lin[0], lin[1])), "contacts": contacts}
    finally:
        with quiet_fds():
            p.disconnect(physicsClientId=cid)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rover", action="append", choices=ROVERS,
                    help="rover(s) to time (default: all three)")
    ap.add_argument("--dt", type=float, default=1.0 / 200.0, help="physics step [s] (1/200)")
    ap.add_argument("--steps", type=int, default=2000, help="timed steps per repeat (2000)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats; the best is reported (3)")
    ap.add_argument("--quick", action="store_true", help="300 steps, 2 repeats")
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.repeats = 300, 2
    rovers = args.rover or list(ROVERS)
    overhead = _timer_overhead()
    print(f"bench_sim: dt = {args.dt:g} s, {args.steps} timed steps x best of {args.repeats}, "
          f"flat {SOIL}, nominal wheel speed; python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs ({platform.machine()})")
    print(f"timer wrapper overhead subtracted: {overhead * 1e6:.2f} us per call\n")
    head = (f"{'rover':<6} {'wheels':>6} {'WTIM steps/s':>13} {'us/step':>8} {'soil share':>10} "
            f"{'compute us':>10} {'deform us':>9} {'motor share':>11} {'Bullet steps/s':>15} "
            f"{'us/step':>8} {'ratio':>6}  {'<= 2.0':>6}")
    rows = []
    notes = []
    for rover in rovers:
        wt = bench_wtim(rover, args.dt, args.steps, args.repeats, overhead)
        if "skip" in wt:
            notes.append(f"{rover}: skipped, the WTIM drive is not sane ({wt['skip']}); "
                         "rover still being stabilised?")
            continue
        bl = bench_bullet(rover, args.dt, args.steps, args.repeats)
        ratio = wt["step_s"] / bl["step_s"]
        ok = "yes" if ratio <= TARGET_RATIO else "NO"
        rows.append(
            f"{rover:<6} {wt['n_wheels']:>6d} {1.0 / wt['step_s']:>13,.0f} "
            f"{wt['step_s'] * 1e6:>8.1f} "
            f"{100 * wt['soil_share']:>9.1f}% {wt['compute_us']:>10.1f} {wt['deform_us']:>9.1f} "
            f"{100 * wt['motor_share']:>10.1f}% {1.0 / bl['step_s']:>15,.0f} "
            f"{bl['step_s'] * 1e6:>8.1f} {ratio:>6.2f}  {ok:>6}")
        notes.append(f"{rover}: WTIM mean slip {wt['slip']:.3f}, mean sinkage "
                     f"{1000 * wt['sinkage']:.1f} mm; Bullet-plane drive speed "
                     f"{bl['speed']:.2f} m/s, "
                     f"{bl['contacts']} contact points")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(r)
    print()
    for n in notes:
        print(n)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

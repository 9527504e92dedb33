"""Inching study: MER with an actuated wheelbase (``mer_inch``) in a SinkageEscape trap.

Runs one policy on seeds and prints one JSON line per episode and a summary line:

    python studies/inch/run.py --policy const --seeds 0 1 --set trap_n1=1.6 ...
    python studies/inch/run.py --policy inch --rate 0.03 --seeds 0 ...

Policies:
  const  constant speed command ``--value`` on every wheel (1: full command), steering 0.
  slip   agents.heuristics.SlipControlPolicy (defaults), the slides held at 0.
  inch   the inching gait (class InchGait below): phase "reach": the bogie wheels braked
         (speed 0), the slides extend at ``--rate`` to ``--hi`` while the front wheels roll at
         ``--roll`` x rate / r; phase "pull": the front wheels braked, the slides retract at
         ``--rate`` to ``--lo`` while the bogie wheels roll at ``--roll`` x rate / r.
  pushroll  agents.heuristics.PushRollPolicy (defaults), the slides held at 0.

Measured per episode: success, time, distance made good, per wheel group and role (anchor:
braked; roller: driven) the mean slip and sinkage, the propulsion energy of the wheel motors
(the env's) and the slides' mechanical work (positive part of F v), and, per stroke, how far
the anchors' centres moved in the world (creep).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import gymnasium as gym
import numpy as np

import wtim_gym  # noqa: F401  (registers the envs)
from agents.heuristics import PushRollPolicy, SlipControlPolicy, _group

SHORT_TRAP = dict(trap_length=1.5, exit_grade=0.5, exit_margin=0.3, gravity=3.721)


def parse_set(items):
    out = {}
    for it in items or ():
        k, v = it.split("=", 1)
        try:
            val = json.loads(v)
        except json.JSONDecodeError:
            val = v
        d = out
        keys = k.split(".")
        for kk in keys[:-1]:
            d = d.setdefault(kk, {})
        d[keys[-1]] = val
    return out


class InchGait:
    """Inching with the wheelbase slides (see the module doc). Speeds in wheel commands are
    rad/s; the env's action is command / omega_nom."""

    def __init__(self, env, rate=0.03, lo=-0.15, hi=0.15, roll=1.0, anchor=0.0, tol=0.002,
                 timeout=None, start="reach"):
        u = env.unwrapped
        self.u = u
        self.rate, self.lo, self.hi, self.roll, self.anchor = rate, lo, hi, roll, anchor
        self.tol = tol
        self.timeout = timeout if timeout is not None else 3.0 * (hi - lo) / rate
        cfg = u.rover_cfg
        self.group = np.array([_group(w.name) for w in cfg.driven_wheels])
        self.radius = np.array([w.radius for w in cfg.driven_wheels])
        self.omega_nom = float(u._omega_max)
        self.n_drive, self.n_steer = u.n_drive, u.n_steer
        self.dt = 1.0 / float(u.config["control_rate"])
        self.start = start
        self.reset()

    def reset(self):
        self.phase = self.start
        self.t_phase = 0.0
        self.strokes = []  # (phase, duration, slide travel, anchor creep per wheel)
        self._mark()

    def _wheel_x(self):
        sim = self.u.sim
        st = sim.p.getLinkStates(sim.rover.body, sim._wheel_links, computeForwardKinematics=1,
                                 physicsClientId=sim.cid)
        return np.array([s[0][0] for s in st])

    def _mark(self):
        self._x0 = None if self.u.sim is None else self._wheel_x()
        self._s0 = None if self.u.sim is None else self.u.sim.slide_positions().mean()

    def anchors(self):
        return self.group != "front" if self.phase == "reach" else self.group == "front"

    def act(self, obs, info=None):
        sim = self.u.sim
        if self._x0 is None:
            self._mark()
        x = sim.slide_positions()
        target = self.hi if self.phase == "reach" else self.lo
        done = np.all(np.abs(x - target) <= self.tol) or self.t_phase >= self.timeout
        if done:
            xw = self._wheel_x()
            anchors = self.anchors()
            self.strokes.append(dict(phase=self.phase, duration=self.t_phase,
                                     slide=float(x.mean() - self._s0),
                                     anchor_creep=(xw - self._x0)[anchors].tolist(),
                                     roller_travel=(xw - self._x0)[~anchors].tolist()))
            self.phase = "pull" if self.phase == "reach" else "reach"
            self.t_phase = 0.0
            self._mark()
            target = self.hi if self.phase == "reach" else self.lo
        self.t_phase += self.dt
        # rate-limited servo: target the stroke's end at maxVelocity = rate
        sim.set_slides(np.full(len(x), target), rate=self.rate)
        w = self.roll * self.rate / self.radius
        cmd = np.where(self.anchors(), self.anchor * w, w)
        a = np.zeros(self.n_drive + self.n_steer, dtype=np.float32)
        a[: self.n_drive] = np.clip(cmd / self.omega_nom, -1, 1)
        return a


def run_episode(env, policy, seed, kind, trace=None):
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    u = env.unwrapped
    sim = u.sim
    cfg = u.rover_cfg
    groups = np.array([_group(w.name) for w in cfg.wheels])
    has_slides = len(sim.rover.slide_joints) > 0
    sums = {}
    slide_work = 0.0
    slide_fmax = 0.0
    n = 0
    t0 = time.time()
    x_start = sim.base_position()[0]
    while True:
        a = policy.act(obs, info)
        obs, r, term, trunc, info = env.step(a)
        n += 1
        slip, sink = np.asarray(info["slip"]), np.asarray(info["sinkage"])
        if kind == "inch":
            anchors = policy.anchors()
            # the env's wheel order equals the driven order for MER (all driven)
            roles = np.where(anchors, "anchor", "roller")
        else:
            roles = np.full(len(slip), "all")
        for g in ("front", "middle", "rear"):
            for role in set(roles.tolist()):
                m = (groups == g) & (roles == role)
                if m.any():
                    k = f"{g}_{role}"
                    s = sums.setdefault(k, [0, 0.0, 0.0, 0.0])
                    s[0] += 1
                    s[1] += float(slip[m].mean())
                    s[2] += float(sink[m].mean())
                    s[3] = max(s[3], float(sink[m].max()))
        if has_slides:
            js = sim.p.getJointStates(sim.rover.body, sim.rover.slide_joints.tolist(),
                                      physicsClientId=sim.cid)
            for j in js:
                # the motor force and the joint speed at the end of the control step
                slide_work += max(j[3] * j[1], 0.0) * u.frame_skip * sim.dt
                slide_fmax = max(slide_fmax, abs(j[3]))
        if trace is not None:
            row = [sim.time, sim.base_position()[0], *slip.tolist(), *sink.tolist(),
                   info["energy"]]
            if has_slides:
                js = sim.p.getJointStates(sim.rover.body, sim.rover.slide_joints.tolist(),
                                          physicsClientId=sim.cid)
                row += [j[0] for j in js] + [j[3] for j in js]
            st = sim.p.getLinkStates(sim.rover.body, sim._wheel_links,
                                     computeForwardKinematics=1, physicsClientId=sim.cid)
            row += [s_[0][0] for s_ in st]
            wr = sim.wheels_readout()
            row += wr.force[:, 0].tolist() + wr.force[:, 2].tolist()
            row += [1.0 if kind == "inch" and policy.phase == "reach" else 0.0]
            row += [float(np.asarray(sim.roll_pitch_yaw())[1])]
            bf = sim._coupler.belly_state()[1].sum(axis=0)
            row += [float(bf[0]), float(bf[2])]
            trace.append(row)
        if term or trunc:
            break
    out = dict(seed=seed, success=bool(info["is_success"]), time=round(info["time"], 2),
               made_good=round(info["distance_made_good"], 4),
               dx=round(sim.base_position()[0] - x_start, 4),
               energy=round(info["energy"], 1),
               energy_per_m=(round(info["episode_energy_per_metre"], 1)
                             if math.isfinite(info["episode_energy_per_metre"]) else None),
               wall=round(time.time() - t0, 1))
    if has_slides:
        out["slide_work"] = round(slide_work, 1)
        out["slide_fmax"] = round(slide_fmax, 1)
    out["groups"] = {k: dict(slip=round(v[1] / v[0], 3), sinkage_mm=round(1e3 * v[2] / v[0], 1),
                             max_sinkage_mm=round(1e3 * v[3], 1)) for k, v in sums.items()}
    if kind == "inch":
        st = policy.strokes
        out["strokes"] = len(st)
        if st:
            creep = {ph: [float(np.mean(s["anchor_creep"])) for s in st if s["phase"] == ph]
                     for ph in ("reach", "pull")}
            out["anchor_creep_mm"] = {ph: [round(1e3 * c, 1) for c in v]
                                      for ph, v in creep.items()}
            out["stroke_time"] = [round(s["duration"], 2) for s in st]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--rover", default="mer_inch")
    ap.add_argument("--policy", default="const", choices=("const", "slip", "inch", "pushroll"))
    ap.add_argument("--value", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=0.03)
    ap.add_argument("--lo", type=float, default=-0.15)
    ap.add_argument("--hi", type=float, default=0.15)
    ap.add_argument("--roll", type=float, default=1.0)
    ap.add_argument("--anchor", type=float, default=0.0)
    ap.add_argument("--start", default="reach")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--steps", type=int, default=1200, help="max_episode_steps (20 Hz)")
    ap.add_argument("--no-short", action="store_true", help="do not start from SHORT_TRAP")
    ap.add_argument("--set", nargs="*", default=[], help="env kwargs key=json")
    ap.add_argument("--trace", default=None, help="npz path prefix for per-step traces")
    ap.add_argument("--trap-phi", type=float, default=None, help="trap soil friction [deg]")
    ap.add_argument("--trap-k-scale", type=float, default=1.0, help="trap soil kc, kphi x")
    a = ap.parse_args(argv)
    kw = {} if a.no_short else dict(SHORT_TRAP)
    kw.update(parse_set(a.set))
    if a.trap_phi is not None or a.trap_k_scale != 1.0:
        import dataclasses

        from wtim_gym.envs.base import _soil
        base = _soil(kw.get("trap_soil", "lunar_nominal"))
        ch = dict(kc=base.kc * a.trap_k_scale, kphi=base.kphi * a.trap_k_scale)
        if a.trap_phi is not None:
            ch["phi"] = math.radians(a.trap_phi)
        kw["trap_soil"] = dataclasses.replace(base, name=f"{base.name} (study)", **ch)
    env = gym.make("wtim_gym/SinkageEscape-v0", rover=a.rover, max_episode_steps=a.steps, **kw)
    if a.policy == "const":
        class P:
            def act(self, obs, info=None):
                u = env.unwrapped
                act = np.zeros(u.n_drive + u.n_steer, dtype=np.float32)
                act[: u.n_drive] = a.value
                return act
        pol = P()
    elif a.policy == "slip":
        pol = SlipControlPolicy(env)
    elif a.policy == "pushroll":
        pol = PushRollPolicy(env)
    else:
        pol = InchGait(env, rate=a.rate, lo=a.lo, hi=a.hi, roll=a.roll, anchor=a.anchor,
                       start=a.start)
    res = []
    for s in a.seeds:
        tr = [] if a.trace else None
        r = run_episode(env, pol, s, a.policy, tr)
        if tr is not None:
            np.save(f"{a.trace}_seed{s}.npy", np.array(tr))
        print(json.dumps(r), flush=True)
        res.append(r)
    summ = dict(policy=a.policy, rover=a.rover, env={k: str(v) for k, v in kw.items()}, args={k: v for k, v in vars(a).items()
                                                              if k not in ("set",)},
                success=f"{sum(r['success'] for r in res)}/{len(res)}",
                time=round(float(np.mean([r["time"] for r in res])), 2),
                made_good=round(float(np.mean([r["made_good"] for r in res])), 3),
                energy=round(float(np.mean([r["energy"] for r in res])), 1))
    print("SUMMARY " + json.dumps(summ), flush=True)
    env.close()


if __name__ == "__main__":
    sys.exit(main())

"""The slide as a rate-limited actuator, and the braked anchors, on flat soil.

mer_inch on flat ``--soil`` at Mars gravity, settled 1 s with the wheels braked; then one reach
stroke (bogie wheels braked, the slides to +hi at ``--rate``, the front wheels rolling at
rate / r) and one pull stroke (front wheels braked, the slides to lo, the bogie wheels rolling).
Prints, every 0.5 s: slide position and speed, slide force, the anchors' and rollers' world x.
"""
import argparse
import dataclasses

import numpy as np

from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain
from wtim_gym.envs.base import _soil
from wtim_gym.terramechanics import ModelOptions

ap = argparse.ArgumentParser()
ap.add_argument("--soil", default="wong_lete_sand")
ap.add_argument("--rate", type=float, default=0.03)
ap.add_argument("--g", type=float, default=3.721)
ap.add_argument("--hi", type=float, default=0.15)
ap.add_argument("--lo", type=float, default=-0.15)
ap.add_argument("--n1", type=float, default=0.0)
ap.add_argument("--dt", type=float, default=0.0025)
ap.add_argument("--v-blend", type=float, default=None)
ap.add_argument("--every", type=float, default=0.5)
ap.add_argument("--strokes", type=int, default=3)
ap.add_argument("--roll", type=float, default=1.0)
a = ap.parse_args()
soil = dataclasses.replace(_soil(a.soil), n1=a.n1)
opts = ModelOptions() if a.v_blend is None else ModelOptions(v_blend=a.v_blend)
sim = Simulation("mer_inch", Terrain.flat(soil, 10.0, 0.04), dt=a.dt, gravity=a.g,
                 start=(-2.0, 0.0, 0.0), options=opts)
p, cid, body = sim.p, sim.cid, sim.rover.body
names = [w.name for w in sim.cfg.wheels]
front = np.array(["front" in n for n in names])
r = sim.cfg.wheels[0].radius
sim.set_wheel_commands(np.zeros(6))
sim.step(int(round(1.0 / a.dt)))


def wx():
    st = p.getLinkStates(body, sim._wheel_links, computeForwardKinematics=1, physicsClientId=cid)
    return np.array([s[0][0] for s in st])


def stroke(phase, target):
    anchors = ~front if phase == "reach" else front
    w = a.roll * a.rate / r
    sim.set_wheel_commands(np.where(anchors, 0.0, w))
    sim.set_slides([target, target], rate=a.rate)
    x0 = wx()
    t0 = sim.time
    while True:
        sim.step(int(round(a.every / a.dt)))
        js = p.getJointStates(body, sim.rover.slide_joints.tolist(), physicsClientId=cid)
        d = wx() - x0
        wr = sim.wheels_readout()
        print(f"{phase} t={sim.time - t0:5.2f} slide={js[0][0]:+.4f} v={js[0][1]:+.4f} "
              f"F={js[0][3]:+7.1f} anchor dx={1e3 * d[anchors].mean():+6.2f} mm "
              f"roller dx={1e3 * d[~anchors].mean():+6.1f} mm  slip anchor "
              f"{wr.slip[anchors].mean():+.2f} roller {wr.slip[~anchors].mean():+.2f} "
              f"Fx anchor {wr.force[anchors, 0].sum():+6.1f} roller {wr.force[~anchors, 0].sum():+6.1f}"
              f" Fz anchor {wr.force[anchors, 2].sum():6.1f} h anchor "
              f"{1e3 * wr.sinkage[anchors].mean():5.1f} roller {1e3 * wr.sinkage[~anchors].mean():5.1f}"
              f" s_rel anchor {np.mean(np.array(sim._coupler.slip_sinkage())[anchors]):+.3f}")
        if abs(js[0][0] - target) < 0.002 or sim.time - t0 > 3 * (a.hi - a.lo) / a.rate:
            break


for k in range(a.strokes):
    stroke("reach", a.hi) if k % 2 == 0 else stroke("pull", a.lo)

"""Check the coupled step's mobility W for mer_inch against Bullet's own response.

In zero gravity, at rest: apply a test force along the heading at a wheel centre (and a test
torque about its axle) for one step; the change of the wheels' rates, less the same step without
the test load, over dt, is one column of W. The slides must appear held (position servos) for W
(built with them held, rover_assets.constrained_basis) to agree.
"""
import sys

import numpy as np

from wtim_gym.sim.simulation import Simulation
from wtim_gym.sim.terrain import Terrain

rover = sys.argv[1] if len(sys.argv) > 1 else "mer_inch"
sim = Simulation(rover, Terrain.flat("wong_lete_sand", 8.0, 0.05), dt=0.0025)
p, cid, body = sim.p, sim.cid, sim.rover.body
p.setGravity(0, 0, 0, physicsClientId=cid)
# lift it clear of the soil: no soil forces
pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
p.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] + 1.0], orn, physicsClientId=cid)
if len(sim.rover.slide_joints):
    for j, x in zip(sim.rover.slide_joints.tolist(), (0.08, 0.08)):
        p.resetJointState(body, j, x, physicsClientId=cid)
    sim.set_slides([0.08, 0.08])
W = sim.wheel_mobility()
links = sim._wheel_links


def rates():
    st = p.getLinkStates(body, links, computeLinkVelocity=1, computeForwardKinematics=1,
                         physicsClientId=cid)
    out = []
    for s in st:
        R = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)
        axle = R[:, 1]
        x2 = np.cross(axle, [0, 0, 1.0]); x2 /= np.linalg.norm(x2)
        out += [x2 @ np.array(s[6]), s[6][2], axle @ np.array(s[7])]
    return np.array(out), st


def one_step(i, f):
    saved = p.saveState(physicsClientId=cid)
    _, st = rates()
    before, _ = rates()
    s = st[i]
    R = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)
    x2 = np.cross(R[:, 1], [0, 0, 1.0]); x2 /= np.linalg.norm(x2)
    if f:
        p.applyExternalForce(body, links[i], (f * x2).tolist(), list(s[0]), p.WORLD_FRAME,
                             physicsClientId=cid)
    p.stepSimulation(physicsClientId=cid)
    after, _ = rates()
    p.restoreState(saved, physicsClientId=cid)
    p.removeState(saved, physicsClientId=cid)
    return after - before


F = 10.0
for i in range(len(links)):
    d = (one_step(i, F) - one_step(i, 0.0)) / (sim.dt * F)
    pred = W[[5 * k + r for k in range(len(links)) for r in (0, 1, 2)], 5 * i]
    rel = np.abs(d - pred).max() / np.abs(pred).max()
    print(f"{rover} wheel {sim.cfg.wheels[i].name:12s} force along x2: max |W col| "
          f"{np.abs(pred).max():.4g}, max |bullet - W| / max {rel:.2e}")

"""Single-wheel quasi-static budget of driving vs inching (core steady states, level soil).

Per wheel of MER (r 0.13, b 0.16, grousers) at load W/6: drawbar pull / load at slip s with
Ding's n = n0 + n1 |s| (the relaxed slip = s in a steady drive), and the sinkage; and the
"anchor" capacity: a wheel at the static sinkage (n = n0) skidding at |s| ~ 1 (its relaxed slip
still ~0, as an anchor that has crept little).
"""
import dataclasses
import sys

from wtim_gym.sim.rover_config import load_rover_config
from wtim_gym.terramechanics import steady_state, wheel_forces
from wtim_gym.envs.base import _soil

g = float(sys.argv[1]) if len(sys.argv) > 1 else 9.81
soil0 = _soil(sys.argv[2] if len(sys.argv) > 2 else "lunar_nominal")
cfg = load_rover_config("mer")
w = cfg.wheels[0].to_wheel()
load = 175.0 * g / 6
print(f"g {g}, load/wheel {load:.1f} N, soil {soil0.name}")
for n1 in (0.0, 1.2, 2.0):
    soil = dataclasses.replace(soil0, n1=n1)
    row = []
    for s in (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9):
        try:
            st = steady_state(soil, w, load, s)
            row.append(f"s{s:.2f}: DP/W {st.drawbar_pull / load:+.3f} h {1e3 * st.sinkage:5.1f}")
        except ValueError:
            row.append(f"s{s:.2f}: no support")
    print(f"n1 {n1}: " + " | ".join(row))
soil = dataclasses.replace(soil0, n1=0.0)
st0 = steady_state(soil, w, load, 0.0)
for s in (0.5, 0.9, 0.99):
    st = steady_state(soil, w, load, s)
    print(f"anchor (n = n0) skidding s {s}: DP/W {st.drawbar_pull / load:+.3f} at h "
          f"{1e3 * st.sinkage:.1f} mm (static h {1e3 * st0.sinkage:.1f} mm)")

# anchor dragged backward (locked, vx < 0) at the static sinkage of the n0 soil, in the n1 soil
# with its relaxed slip ~0 (the n0 soil stands for it): horizontal force / load
for vx in (-0.0005, -0.002, -0.02):
    f = wheel_forces(soil, w, st0.sinkage, (vx, 0.0, 0.0), (0.0, 0.0, 0.0))
    print(f"anchor locked, vx {vx * 1e3:+.1f} mm/s at the static sinkage: Fx/Fz "
          f"{f.force[0] / f.force[2]:+.3f} (Fz {f.force[2]:.0f} N)")

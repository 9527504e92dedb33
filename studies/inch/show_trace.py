"""Print a run.py --trace file every --every s: x, slide, slide force, per wheel slip / sinkage /
Fx / Fz / world x. Columns: t, x, slip(6), sink(6), energy, [slide(2), Fslide(2)], wx(6),
Fx(6), Fz(6), reach, pitch, belly Fx, Fz. Wheel order: LF LM LR RF RM RR."""
import sys

import numpy as np

d = np.load(sys.argv[1])
every = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
slides = d.shape[1] == 1 + 1 + 12 + 1 + 4 + 18 + 4
o = 15 + (4 if slides else 0)
last = -1e9
for r in d:
    if r[0] - last < every - 1e-9:
        continue
    last = r[0]
    sl = f"slide {r[15]:+.3f} F {r[17]:+7.0f} " if slides else ""
    ph = "R" if r[o + 18] else "P"
    print(f"t {r[0]:6.2f} x {r[1]:+.3f} {ph} {sl}pitch {np.degrees(r[o+19]):+5.1f} | slip "
          + " ".join(f"{v:+.2f}" for v in r[2:5])
          + " | h " + " ".join(f"{1e3*v:4.0f}" for v in r[8:11])
          + " | Fx " + " ".join(f"{v:+5.0f}" for v in r[o + 6:o + 9])
          + " | Fz " + " ".join(f"{v:4.0f}" for v in r[o + 12:o + 15])
          + " | wx " + " ".join(f"{v:+.3f}" for v in r[o:o + 3])
          + f" | belly Fx {r[o+20]:+5.0f} Fz {r[o+21]:4.0f}")

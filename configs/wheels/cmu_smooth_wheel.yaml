# Smooth rigid wheel of the CMU single-wheel testbed (docs/validation.md, "Calibration on
# measured data").
name: cmu_smooth_wheel
description: Smooth rigid wheel r = 0.058 m, b = 0.05 m of the CMU single-wheel testbed.
source: >-
  C. Pavlov and A. M. Johnson, robomechanics/3d-terramechanics (MIT licence), the smooth-wheel
  trench experiments.
radius: 0.058             # m
width: 0.05               # m

# Dry sand of the CMU single-wheel testbed (Pavlov & Johnson), the starting soil of the
# calibration in docs/validation.md ("Calibration on measured data").
name: cmu_dry_sand
description: >-
  Dry sand of the CMU single-wheel testbed as parameterised by its authors' own model: one
  frictional modulus (kc = 0), Janosi K = 2.1 cm. Angle coefficients and Ding's n1 / n2 are not
  part of it (they are what wtim-gym calibrate fits).
source: >-
  C. Pavlov and A. M. Johnson, robomechanics/3d-terramechanics (MIT licence), set_soil_params.m:
  c = 1.0 kPa, phi = 29 deg, n0 = 1.46, k = 8.0e6 N/m^(n+2), K = 0.021 m, bulk density
  1330 kg/m^3. The measurements themselves are not in this repository.
c: 1000.0           # Pa
phi_deg: 29.0       # deg
n: 1.46             # -
kc: 0.0             # N/m^(n+1)  (a single modulus in the source)
kphi: 8.0e6         # N/m^(n+2)
K: 0.021            # m
gamma: 13030.0      # N/m^3      13.03 kN/m^3 (1330 kg/m^3 x g)

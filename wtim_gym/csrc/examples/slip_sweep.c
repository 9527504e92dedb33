/* slip_sweep: libwtim from C, without Python.
 *
 * The steady-state slip sweep of `wtim-gym testbed demo`: the paper's wheel-B (Table IV: shear
 * radius 0.100 m, width 0.107 m, 8 mm paddles, tip area ratio 0.1146) on FJS-1 lunar simulant
 * (Table III) under a 64.68 N load, Wong-Reece stress with a0 = 0.30, a1 = 0.32, linear exit angle
 * b0 = -0.20, isotropic Janosi shear (the paper's Fig. 12 settings).  For each slip ratio it
 * solves the sinkage at which the soil carries the load (wtim_steady_state) and prints the
 * sinkage, entry and exit angles, drawbar pull and driving torque.
 *
 * Build against an installed libwtim (see docs/terramechanics.md, "libwtim from C"):
 *     cc -O2 slip_sweep.c -I<prefix>/include -L<prefix>/lib -lwtim -lm -o slip_sweep
 * or in the standalone CMake project with -DWTIM_BUILD_EXAMPLES=ON (ctest runs it).
 *
 * Usage: slip_sweep [load_N]   (default 64.68; any load in (0, 1e6] N) */
#include <stdio.h>
#include <stdlib.h>

#include "wtim.h"

#define PI 3.14159265358979323846

int main(int argc, char** argv) {
  wtimSoil soil;
  wtimWheel wheel = {0.100, 0.107, 0.008, 0.1146}; /* r, b, hg [m], mu [-]                */
  wtimOptions opt;
  wtimError err;
  double load = 64.68; /* N */
  int i;

  if (argc > 1) {
    char* end = NULL;
    load = strtod(argv[1], &end);
    if (end == argv[1] || *end != '\0' || !(load > 0.0 && load <= 1e6)) {
      fprintf(stderr, "slip_sweep: load = '%s' is invalid: must be a number in (0, 1e6] N\n",
              argv[1]);
      return 2;
    }
  }

  /* FJS-1, Table III (SI units; angles in radians) */
  wtim_soil_default(&soil); /* zeros, and no hump in Wong's law */
  soil.gamma = 15680.0;     /* N/m^3      */
  soil.c = 800.0;           /* Pa         */
  soil.phi = 37.2 * PI / 180.0;
  soil.n = 1.0;             /* -          */
  soil.kc = 1370.0;         /* N/m^(n+1)  */
  soil.kphi = 814000.0;     /* N/m^(n+2)  */
  soil.K = 0.020;           /* m          */

  wtim_options_default(&opt); /* Gauss quadrature, side walls on, isotropic Janosi, Bekker */
  opt.a0 = 0.30;
  opt.a1 = 0.32;
  opt.b0 = -0.20;
  opt.b1 = 0.0;
  opt.exit_model = WTIM_EXIT_LINEAR;

  /* every call validates its inputs too; checking once up front gives the clearest message */
  if (wtim_soil_check(&soil, &opt, &err) != WTIM_OK || wtim_wheel_check(&wheel, &err) != WTIM_OK ||
      wtim_options_check(&opt, &err) != WTIM_OK) {
    fprintf(stderr, "slip_sweep: %s\n", err.msg);
    return 1;
  }

  printf("# libwtim %s: wheel-B on FJS-1, load %.2f N\n", wtim_version(), load);
  printf("# %5s %11s %12s %12s %14s %17s\n", "slip", "sinkage_m", "theta_f_deg", "theta_r_deg",
         "drawbar_pull_N", "driving_torque_Nm");
  for (i = 0; i <= 18; i++) {
    const double slip = 0.05 * i;
    wtimResult res;
    /* sinkage for Fz = load, level ground, no slip angle; tolerance 1e-6 N */
    if (wtim_steady_state(&soil, &wheel, &opt, load, slip, 0.0, 1e-6, &res, &err) != WTIM_OK) {
      fprintf(stderr, "slip_sweep: slip %.2f: %s\n", slip, err.msg);
      return 1;
    }
    /* Sigma2: x2 forward along the ground, y2 the axle; the drawbar pull is Fx, and the motor
     * drives against the soil's torque about the axle, -My */
    printf("  %5.2f %11.7f %12.4f %12.4f %14.5f %17.5f\n", slip, res.sinkage,
           res.theta_f * 180.0 / PI, res.theta_r * 180.0 / PI, res.force[0], -res.torque[1]);
  }
  return 0;
}

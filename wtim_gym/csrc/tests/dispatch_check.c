/*
 * dispatch_check.c -- print a digest of wtim_forces over a seeded sweep of states.
 *
 * Built twice by ctest (tests/CMakeLists in ../CMakeLists.txt): against the library as shipped,
 * whose integration loops run in the clone the loader picked for this CPU (WTIM__HOT:
 * AVX-512F, AVX2 or baseline x86-64), and against a copy built with -DWTIM__HOT= (the baseline
 * code only).  The ctest `dispatch_paths_agree` runs both and requires the same digest: the
 * clones round as the baseline build, bit for bit, on this machine's path.  The digest covers
 * every output double's bits, the flags and the status of 24,000 states under eight option sets
 * (both shear modes and laws, side walls on and off, grousers, Simpson and Gauss rules).
 * Deterministic (xorshift64*, fixed seed).
 */
#include "wtim.h"
#include "test_rng.h"

#include <math.h>
#include <stdio.h>
#include <string.h>


/* FNV-1a over bytes */
static unsigned long long fnv(unsigned long long h, const void* p, size_t n) {
  const unsigned char* b = (const unsigned char*)p;
  for (size_t i = 0; i < n; ++i) { h ^= b[i]; h *= 1099511628211ULL; }
  return h;
}

int main(void) {
  rng_t g = {0x9E3779B97F4A7C15ULL};
  unsigned long long h = 1469598103934665603ULL;
  int ok = 0, fail = 0;
  for (int set = 0; set < 8; ++set) {
    wtimSoil soil;
    wtimOptions opt;
    wtimWheel wheel = {0.15, 0.12, 0.0, 0.0};
    wtim_soil_default(&soil);
    wtim_options_default(&opt);
    soil.c = 900.0; soil.phi = 0.55; soil.n = 1.1; soil.n1 = 0.3;
    soil.kc = 1.4e3; soil.kphi = 8.2e5; soil.K = 0.02;
    soil.Kr = 0.6; soil.Kw = 0.02; soil.Kt = 0.02; soil.Kl = 0.03;
    soil.Krt = 0.6; soil.Kwt = 0.02; soil.Krl = 0.5; soil.Kwl = 0.03;
    opt.shear_mode = set & 1 ? WTIM_SHEAR_ANISOTROPIC : WTIM_SHEAR_ISOTROPIC;
    opt.shear_law = set & 2 ? WTIM_LAW_WONG : WTIM_LAW_JANOSI;
    opt.side_walls = set & 4 ? 0 : 1;
    if (set == 3) { wheel.hg = 0.01; wheel.mu = 0.1; }
    if (set == 6) { opt.quadrature = WTIM_QUAD_SIMPSON; opt.n_theta = 8; }
    for (int i = 0; i < 3000; ++i) {
      wtimState st;
      wtimResult res;
      wtimError err;
      memset(&st, 0, sizeof st);
      double yaw = runi(&g, -0.6, 0.6), tilt = runi(&g, -0.3, 0.3);
      st.sinkage = runi(&g, -0.005, 0.06);
      st.v[0] = runi(&g, -0.3, 0.5);
      st.v[1] = runi(&g, -0.1, 0.1) + st.v[0] * tan(yaw) * 0.5;
      st.v[2] = runi(&g, -0.02, 0.02);
      st.w[0] = runi(&g, -0.05, 0.05);
      st.w[1] = runi(&g, -4.0, 6.0);
      st.w[2] = runi(&g, -0.3, 0.3);
      st.normal[0] = 0.0; st.normal[1] = sin(tilt); st.normal[2] = cos(tilt);
      st.up_z = cos(tilt);
      st.preload = i % 4 == 0 ? runi(&g, 0.0, 0.02) : 0.0;
      wtimStatus s = wtim_forces(&soil, &wheel, &opt, &st, &res, &err);
      h = fnv(h, &s, sizeof s);
      if (s == WTIM_OK) {
        ++ok;
        h = fnv(h, res.force, sizeof res.force);
        h = fnv(h, res.torque, sizeof res.torque);
        h = fnv(h, &res.slip, 6 * sizeof(double));
        h = fnv(h, &res.flags, sizeof res.flags);
      } else {
        ++fail;
      }
    }
  }
  printf("digest %016llx ok %d refused %d\n", h, ok, fail);
  return ok > 20000 ? 0 : 1;  /* the sweep must mostly be valid states */
}

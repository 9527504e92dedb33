/* wtim_world.c -- the multibody side: soil frame from a wheel's axle, height-grid queries, and
 * all wheels of a vehicle in one world-frame call (the hot path of a physics step). */
#include <string.h>

#include "wtim_internal.h"

static void cross(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
static double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

wtimStatus wtim_state_from_axle(const double axle[3], const double N0[3], const double v0[3],
                                const double w0[3], double dist, double r, wtimState* st,
                                double R02[9], wtimError* err) {
  double a[3], N[3], x2[3], z2[3], na, nn, nx;
  int i;
  if (!axle || !N0 || !v0 || !w0 || !st || !R02)
    return wtim__fail(err, WTIM_ERR_NULL, "", "wtim_state_from_axle: NULL argument");
  for (i = 0; i < 3; i++)
    if (!wtim__finite(axle[i]) || !wtim__finite(N0[i]) || !wtim__finite(v0[i]) ||
        !wtim__finite(w0[i]))
      return wtim__fail(err, WTIM_ERR_STATE, "",
                        "axle, N0, v0 and w0 must be finite (component %d: %g, %g, %g, %g)", i,
                        axle[i], N0[i], v0[i], w0[i]);
  if (!wtim__finite(dist))
    return wtim__fail(err, WTIM_ERR_STATE, "dist", "dist = %g is invalid: must be finite", dist);
  if (!(r > 0.0) || !wtim__finite(r))
    return wtim__fail(err, WTIM_ERR_WHEEL, "r", "r = %g is invalid: must be finite and > 0 m", r);
  na = sqrt(dot(axle, axle));
  nn = sqrt(dot(N0, N0));
  if (!(na > 1e-12) || !(nn > 1e-12))
    return wtim__fail(err, WTIM_ERR_STATE, "", "axle (|a| = %g) and N0 (|N| = %g) must be non-zero",
                      na, nn);
  for (i = 0; i < 3; i++) {
    a[i] = axle[i] / na;
    N[i] = N0[i] / nn;
  }
  memset(st, 0, sizeof(*st));
  cross(a, N, x2);
  nx = sqrt(dot(x2, x2));
  if (!(nx > 1e-9)) {
    /* axle along the normal: the wheel lies flat; report no contact */
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R02, I3, sizeof(I3));
    st->sinkage = -1e3;
    st->normal[2] = 1.0;
    st->up_z = 1.0;
    return WTIM_OK;
  }
  for (i = 0; i < 3; i++) x2[i] /= nx;
  cross(x2, a, z2);
  for (i = 0; i < 3; i++) {
    R02[3 * i + 0] = x2[i];
    R02[3 * i + 1] = a[i];
    R02[3 * i + 2] = z2[i];
  }
  st->v[0] = dot(x2, v0);
  st->v[1] = dot(a, v0);
  st->v[2] = dot(z2, v0);
  st->w[0] = dot(x2, w0);
  st->w[1] = dot(a, w0);
  st->w[2] = dot(z2, w0);
  st->normal[0] = 0.0;
  st->normal[1] = dot(a, N);
  st->normal[2] = dot(z2, N);
  st->up_z = wtim__clamp(z2[2], -1.0, 1.0);
  st->sinkage = r - dist / st->normal[2]; /* eq. (10), normal[2] = |a x N| > 1e-9 */
  st->sinkage = wtim__clamp(st->sinkage, -1e3, 1e3);
  return WTIM_OK;
}

int wtim_grid_query(const wtimGrid* g, double x, double y, double* height, double normal[3]) {
  double u, v, fx, fy, h00, h10, h01, h11, gx, gy, nn;
  int ix, iy, outside = 0;
  if (!g || !g->h || g->nx < 2 || g->ny < 2 || !(g->dx > 0.0) || !(g->dy > 0.0)) {
    if (height) *height = 0.0;
    if (normal) normal[0] = normal[1] = 0.0, normal[2] = 1.0;
    return -1;
  }
  u = (x - g->x0) / g->dx;
  v = (y - g->y0) / g->dy;
  if (!(u >= 0.0)) u = 0.0, outside = 1; /* also catches NaN */
  if (!(v >= 0.0)) v = 0.0, outside = 1;
  if (u > (double)(g->nx - 1)) u = (double)(g->nx - 1), outside = 1;
  if (v > (double)(g->ny - 1)) v = (double)(g->ny - 1), outside = 1;
  ix = (int)u;
  iy = (int)v;
  if (ix > g->nx - 2) ix = g->nx - 2;
  if (iy > g->ny - 2) iy = g->ny - 2;
  fx = u - ix;
  fy = v - iy;
  h00 = g->h[iy * g->nx + ix];
  h10 = g->h[iy * g->nx + ix + 1];
  h01 = g->h[(iy + 1) * g->nx + ix];
  h11 = g->h[(iy + 1) * g->nx + ix + 1];
  if (fx + fy <= 1.0) { /* triangle (0,0) (1,0) (0,1) */
    *height = h00 + fx * (h10 - h00) + fy * (h01 - h00);
    gx = (h10 - h00) / g->dx;
    gy = (h01 - h00) / g->dy;
  } else { /* triangle (1,1) (0,1) (1,0) */
    *height = h11 + (1.0 - fx) * (h01 - h11) + (1.0 - fy) * (h10 - h11);
    gx = (h11 - h01) / g->dx;
    gy = (h11 - h10) / g->dy;
  }
  nn = sqrt(gx * gx + gy * gy + 1.0);
  normal[0] = -gx / nn;
  normal[1] = -gy / nn;
  normal[2] = 1.0 / nn;
  return outside;
}

double wtim_grid_preload(const wtimGrid* grid, const double* pre, double x, double y) {
  wtimGrid g = *grid;
  double p, N[3];
  g.h = pre;
  wtim_grid_query(&g, x, y, &p, N);
  /* a convex combination of samples >= 0 may round to a few ulp below 0 */
  return p < 0.0 && p > -1e-12 ? 0.0 : p;
}

static void mat_vec(const double R[9], const double x[3], double y[3]) {
  y[0] = R[0] * x[0] + R[1] * x[1] + R[2] * x[2];
  y[1] = R[3] * x[0] + R[4] * x[1] + R[5] * x[2];
  y[2] = R[6] * x[0] + R[7] * x[1] + R[8] * x[2];
}

wtimStatus wtim_forces_world(int n, const wtimGrid* grid, const double* pre,
                             const wtimSoil* soils, const int* soil_idx, const wtimWheel* wheels,
                             const int* wheel_idx, const wtimOptions* opt, const double* pos,
                             const double* axle, const double* v0, const double* w0,
                             double* force, double* torque, wtimResult* res, int* bad,
                             wtimError* err) {
  wtimStatus first = WTIM_OK;
  int i;
  if (bad) *bad = -1;
  if (n < 0) return wtim__fail(err, WTIM_ERR_STATE, "n", "n = %d is invalid: must be >= 0", n);
  if (n == 0) return WTIM_OK;
  if (!grid || !soils || !wheels || !opt || !pos || !axle || !v0 || !w0 || !force || !torque)
    return wtim__fail(err, WTIM_ERR_NULL, "", "wtim_forces_world: NULL argument");
  for (i = 0; i < n; i++) {
    const wtimSoil* s = soils + (soil_idx ? soil_idx[i] : i);
    const wtimWheel* w = wheels + (wheel_idx ? wheel_idx[i] : i);
    const double* p = pos + 3 * i;
    double h, N[3], R02[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, F2[3] = {0, 0, 0}, M2[3] = {0, 0, 0};
    wtimState st;
    wtimResult r;
    wtimError e;
    wtimStatus stt;
    memset(&r, 0, sizeof(r));
    wtim_grid_query(grid, p[0], p[1], &h, N);
    stt = wtim_state_from_axle(axle + 3 * i, N, v0 + 3 * i, w0 + 3 * i, (p[2] - h) * N[2], w->r,
                               &st, R02, &e);
    if (stt == WTIM_OK && pre) st.preload = wtim_grid_preload(grid, pre, p[0], p[1]);
    if (stt == WTIM_OK) stt = wtim_forces(s, w, opt, &st, &r, &e);
    if (stt == WTIM_OK) {
      memcpy(F2, r.force, sizeof(F2));
      memcpy(M2, r.torque, sizeof(M2));
    } else if (first == WTIM_OK) {
      first = stt;
      if (bad) *bad = i;
      if (err) *err = e;
    }
    mat_vec(R02, F2, force + 3 * i);
    mat_vec(R02, M2, torque + 3 * i);
    if (res) res[i] = r;
  }
  return first;
}

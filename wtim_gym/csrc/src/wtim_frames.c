/* wtim_frames.c -- world (Sigma0) -> wheel carrier (Sigma1) -> soil frame (Sigma2), eqs. (1-7). */
#include "wtim_internal.h"

/* y = A^T x for a row-major 3x3 A. */
static void mat_tvec(const double A[9], const double x[3], double y[3]) {
  int i;
  for (i = 0; i < 3; i++) y[i] = A[0 + i] * x[0] + A[3 + i] * x[1] + A[6 + i] * x[2];
}

wtimStatus wtim_state_from_world(const double R01[9], const double N0[3], const double v0[3],
                                 const double W0[3], double spin, double dist, double r,
                                 wtimState* st, double R02[9], wtimError* err) {
  double N[3], N1[3], nn, ty, c, s, w2[3];
  int i, j;
  if (!R01 || !N0 || !v0 || !W0 || !st || !R02)
    return wtim__fail(err, WTIM_ERR_NULL, "", "wtim_state_from_world: NULL argument");
  for (i = 0; i < 9; i++)
    if (!wtim__finite(R01[i]) || fabs(R01[i]) > 1.0 + 1e-6)
      return wtim__fail(err, WTIM_ERR_STATE, "R01",
                        "R01[%d] = %g is invalid: a rotation matrix has finite entries in [-1, 1]",
                        i, R01[i]);
  for (i = 0; i < 3; i++)
    if (!wtim__finite(N0[i]) || !wtim__finite(v0[i]) || !wtim__finite(W0[i]))
      return wtim__fail(err, WTIM_ERR_STATE, "",
                        "N0, v0 and W0 must be finite (component %d: %g, %g, %g)", i, N0[i], v0[i],
                        W0[i]);
  if (!wtim__finite(spin) || !wtim__finite(dist))
    return wtim__fail(err, WTIM_ERR_STATE, "", "spin = %g and dist = %g must be finite", spin, dist);
  if (!(r > 0.0) || !wtim__finite(r))
    return wtim__fail(err, WTIM_ERR_WHEEL, "r", "r = %g is invalid: must be finite and > 0 m", r);
  nn = sqrt(N0[0] * N0[0] + N0[1] * N0[1] + N0[2] * N0[2]);
  if (!(nn > 1e-12))
    return wtim__fail(err, WTIM_ERR_STATE, "N0", "N0 has length %g: must be a non-zero vector", nn);
  for (i = 0; i < 3; i++) N[i] = N0[i] / nn;

  mat_tvec(R01, N, N1);                /* N in Sigma1 */
  ty = atan2(N1[0], N1[2]);            /* eq. (3), general form: x2 tangent to the ground */
  c = cos(ty);
  s = sin(ty);
  {
    /* R02 = R01 * R12, R12 = rotation about y1 by ty, eq. (4) */
    const double R12[9] = {c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c};
    for (i = 0; i < 3; i++)
      for (j = 0; j < 3; j++)
        R02[3 * i + j] = R01[3 * i + 0] * R12[0 + j] + R01[3 * i + 1] * R12[3 + j] +
                         R01[3 * i + 2] * R12[6 + j];
  }
  mat_tvec(R02, v0, st->v);            /* eq. (5) */
  mat_tvec(R02, W0, w2);
  st->w[0] = w2[0];
  st->w[1] = w2[1] + spin;             /* eq. (7): spin about y2 = y1 */
  st->w[2] = w2[2];
  st->normal[0] = 0.0;
  st->normal[1] = N1[1];
  st->normal[2] = sqrt(N1[0] * N1[0] + N1[2] * N1[2]);
  st->up_z = wtim__clamp(R02[8], -1.0, 1.0);
  st->preload = 0.0;
  /* eq. (10) at y = 0: hf = r - d / cos(alpha) */
  st->sinkage = st->normal[2] > 1e-9 ? r - dist / st->normal[2] : -1.0;
  if (st->sinkage < -1e3) st->sinkage = -1e3;
  if (st->sinkage > 1e3) st->sinkage = 1e3;
  return WTIM_OK;
}

/* wtim_steady.c -- the sinkage that carries a given load at a given slip (paper, Section 4). */
#include <string.h>

#include "wtim_internal.h"

/* the largest Fz tolerance, relative to the load */
#define WTIM__MAX_REL_TOL 1e-2

void wtim_state_steady(const wtimWheel* wheel, double sinkage, double speed, double slip,
                       double slip_angle, wtimState* st) {
  memset(st, 0, sizeof(*st));
  st->sinkage = sinkage;
  st->v[0] = speed;
  st->v[1] = speed * tan(slip_angle);
  /* eq. (20) inverted: s >= 0 -> wr = vx / (1 - s); s < 0 -> wr = vx (1 + s) */
  st->w[1] = (slip >= 0.0 ? speed / (1.0 - slip) : speed * (1.0 + slip)) / wheel->r;
  st->normal[2] = 1.0;
  st->up_z = 1.0;
}

static wtimStatus fz_at(const wtimSoil* soil, const wtimWheel* wheel, const wtimOptions* opt,
                        double h, double slip, double beta, wtimResult* res, wtimError* err) {
  wtimState st;
  wtim_state_steady(wheel, h, 1.0, slip, beta, &st);
  return wtim_forces(soil, wheel, opt, &st, res, err);
}

wtimStatus wtim_steady_state(const wtimSoil* soil, const wtimWheel* wheel, const wtimOptions* opt,
                             double load, double slip, double slip_angle, double tol,
                             wtimResult* out, wtimError* err) {
  wtimStatus st;
  wtimResult res;
  double lo, hi, flo, fhi, h;
  int it;
  if (!out) return wtim__fail(err, WTIM_ERR_NULL, "", "out is NULL");
  memset(out, 0, sizeof(*out));
  if (!soil || !wheel || !opt)
    return wtim__fail(err, WTIM_ERR_NULL, "", "soil, wheel and options must not be NULL");
  if ((st = wtim_options_check(opt, err)) != WTIM_OK) return st;
  if ((st = wtim_soil_check(soil, opt, err)) != WTIM_OK) return st;
  if ((st = wtim_wheel_check(wheel, err)) != WTIM_OK) return st;
  if (!(load > 0.0) || !wtim__finite(load) || load > 1e8)
    return wtim__fail(err, WTIM_ERR_STATE, "load", "load = %g is invalid: must be finite and in (0, 1e8] N",
                      load);
  /* at vx = 1 m/s a slip s > 0 spins the wheel at 1 / ((1 - s) r), which the state check
   * bounds by WTIM__MAX_SPIN: slips closer to 1 than 1 / (WTIM__MAX_SPIN r) have no valid
   * state (reported here as the slip's range, not as the state's angular velocity) */
  if (!(slip >= -1.0 && slip < 1.0) ||
      (slip > 0.0 && !((1.0 / (1.0 - slip)) / wheel->r <= WTIM__MAX_SPIN)))
    return wtim__fail(err, WTIM_ERR_STATE, "slip",
                      "slip = %.10g is invalid: must be in [-1, %.10g] for this wheel (at vx = "
                      "1 m/s the spin 1 / ((1 - s) r) with r = %g m must stay <= %g rad/s; s = 1 "
                      "has no forward speed)",
                      slip, 1.0 - 1.0 / (WTIM__MAX_SPIN * wheel->r), wheel->r, WTIM__MAX_SPIN);
  if (!(fabs(slip_angle) < 1.5))
    return wtim__fail(err, WTIM_ERR_STATE, "slip_angle",
                      "slip_angle = %g is invalid: must be finite and in (-1.5, 1.5) rad", slip_angle);
  /* the Fz tolerance: a solve to within more than 1 % of the load carries another load */
  if (!(tol > 0.0 && tol <= WTIM__MAX_REL_TOL * load))
    return wtim__fail(err, WTIM_ERR_STATE, "tol",
                      "tol = %g N is invalid: must be finite and in (0, %g] N (the Fz tolerance, "
                      "at most %g x the load %g N)",
                      tol, WTIM__MAX_REL_TOL * load, WTIM__MAX_REL_TOL, load);

  /* bracket the first crossing of Fz = load by doubling the sinkage from a small value */
  lo = 0.0;
  flo = -load;
  hi = 1e-5 * wheel->r;
  for (it = 0;; it++) {
    if ((st = fz_at(soil, wheel, opt, hi, slip, slip_angle, &res, err)) != WTIM_OK) return st;
    fhi = res.force[2] - load;
    if (fhi >= 0.0) break;
    lo = hi;
    flo = fhi;
    if (hi >= wheel->r) {
      return wtim__fail(err, WTIM_ERR_NO_SOLUTION, "load",
                        "load = %g N exceeds what the wheel carries at the geometric sinkage "
                        "limit hf = r = %g m (Fz = %g N at s = %g, beta = %g rad)",
                        load, wheel->r, res.force[2], slip, slip_angle);
    }
    hi = hi * 2.0 > wheel->r ? wheel->r : hi * 2.0;
  }
  /* Illinois (modified regula falsi) on [lo, hi], with bisection as a safeguard */
  {
    int side = 0;
    for (it = 0; it < 200; it++) {
      double f;
      h = (lo * fhi - hi * flo) / (fhi - flo);
      if (!(h > lo && h < hi)) h = 0.5 * (lo + hi);
      if ((st = fz_at(soil, wheel, opt, h, slip, slip_angle, &res, err)) != WTIM_OK) return st;
      f = res.force[2] - load;
      if (fabs(f) <= tol || hi - lo <= 1e-15 * wheel->r) break;
      if (f < 0.0) {
        lo = h;
        flo = f;
        if (side == -1) fhi *= 0.5;
        side = -1;
      } else {
        hi = h;
        fhi = f;
        if (side == 1) flo *= 0.5;
        side = 1;
      }
    }
  }
  *out = res;
  out->sinkage = h;
  return WTIM_OK;
}

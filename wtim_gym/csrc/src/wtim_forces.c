/* wtim_forces.c -- one wheel's forces: validation, travel orientation (eq. 6), slip (eq. 20),
 * model coefficients, and the blend through standstill; plus the batch entry point. */
#include <string.h>

#include "wtim_internal.h"

/* Ground normals steeper than this to the wheel's z2 axis give no contact (flag DEGENERATE). */
#define WTIM__MIN_NORMAL_Z 0.08715574274765817 /* cos(85 deg) */

/* Slip ratio, eq. (20), clamped to [-1, 1].  Its denominator is floored at v_reg (the larger of
 * v_blend and v_eps) so that slip, and theta_m, theta_r and n through it, change smoothly through
 * standstill instead of jumping between 0 and -1 within v_eps.  Invariant under the 180 deg turn
 * (vx, wy) -> (-vx, -wy). */
static double slip_ratio(double vx, double wr, double v_eps, int* skid) {
  double s;
  if (fabs(wr) >= fabs(vx)) {
    const double d = fabs(wr) > v_eps ? fabs(wr) : v_eps;
    s = (wr - vx) / (wr < 0.0 ? -d : d);
    *skid = 0;
  } else {
    const double d = fabs(vx) > v_eps ? fabs(vx) : v_eps;
    s = (wr - vx) / (vx < 0.0 ? -d : d);
    *skid = 1;
  }
  return wtim__clamp(s, -1.0, 1.0);
}

/* Set up the context for a state already oriented so that travel is along +x2 (vx may still be
 * slightly negative inside the blend band). */
static wtimStatus prepare(wtimCtx* c, const wtimSoil* soil, const wtimWheel* wheel,
                          const wtimOptions* o, const double v[3], const double w[3], double hf0,
                          double pre, double ny, double nz, double up_z, wtimError* err) {
  const double r = wheel->r;
  int skid;
  double s;
  c->soil = soil;
  c->wheel = wheel;
  c->opt = o;
  c->r = r;
  c->b = wheel->b;
  c->hg = wheel->hg;
  c->r0 = r - wheel->hg;
  memcpy(c->v, v, sizeof(c->v));
  memcpy(c->w, w, sizeof(c->w));
  c->hf0 = hf0;
  c->pre = pre;
  c->tan_a = ny / nz;
  c->up_z = up_z;
  c->hf_max = r;
  s = slip_ratio(v[0], w[1] * r, o->v_blend > o->v_eps ? o->v_blend : o->v_eps, &skid);
  c->slip = s;
  if (skid) c->flags |= WTIM_FLAG_SKID;
  c->n = wtim_soil_exponent(soil, s);
  c->am = wtim__clamp(o->a0 + o->a1 * s, 0.0, 1.0);
  c->bfac = o->b0 + o->b1 * s;
  if (c->bfac < -1.0 || c->bfac > 0.0) {
    c->bfac = wtim__clamp(c->bfac, -1.0, 0.0);
    if (o->exit_model == WTIM_EXIT_LINEAR) c->flags |= WTIM_FLAG_EXIT_CLAMPED;
  }
  c->lam = o->lam;
  if (o->exit_model == WTIM_EXIT_LAMBDA_SLIP) {
    /* eq. (31); (r - d) is the mid-plane sinkage */
    const double h = wtim__clamp(hf0, 1e-6 * r, c->hf_max);
    double lam = (o->lam0 + o->lam1 * s) * (soil->kc / wheel->b + soil->kphi) *
                 wtim__exp((c->n - 1.0) * wtim__log_any(h)) / soil->kphi;
    if (!(lam >= 0.0 && lam <= 1.0)) {
      lam = wtim__finite(lam) ? wtim__clamp(lam, 0.0, 1.0) : (lam > 0.0 ? 1.0 : 0.0);
      c->flags |= WTIM_FLAG_EXIT_CLAMPED;
    }
    c->lam = lam;
  }
  if (o->pressure == WTIM_PRESSURE_BEKKER) {
    const double k = soil->kc / wheel->b + soil->kphi;
    if (!(k > 0.0))
      return wtim__fail(err, WTIM_ERR_SOIL, "soil.kphi",
                        "soil.kc / wheel.b + soil.kphi = %g N/m^(n+2) is invalid: Bekker's "
                        "modulus must be > 0 (kc = %g, b = %g, kphi = %g)",
                        k, soil->kc, wheel->b, soil->kphi);
    c->ctip = wtim__exp(c->n * wtim__log_any(r)) * k;
    c->cca = wheel->hg > 0.0 ? wtim__exp(c->n * wtim__log_any(c->r0)) * k : c->ctip;
  } else {
    const double k = soil->c * soil->kc_r + soil->gamma * wheel->b * soil->kphi_r;
    if (!(k > 0.0))
      return wtim__fail(err, WTIM_ERR_SOIL, "soil.kphi_r",
                        "soil.c * soil.kc_r + soil.gamma * wheel.b * soil.kphi_r = %g Pa is "
                        "invalid: Reece's modulus must be > 0",
                        k);
    c->ctip = wtim__exp(c->n * wtim__log_any(r / wheel->b)) * k;
    c->cca = wheel->hg > 0.0 ? wtim__exp(c->n * wtim__log_any(c->r0 / wheel->b)) * k : c->ctip;
  }
  {
    /* phi in [0, 1.4] (checked): tan(phi), and tan(45 deg + phi/2) = (1 + sin phi) / cos phi */
    double sp, cp;
    wtim__sincos_series(soil->phi, &sp, &cp);
    c->tanphi = sp / cp;
    c->kp = (1.0 + sp) / cp;
  }
  {
    double om = fabs(w[1]);
    if (fabs(v[0]) / r > om) om = fabs(v[0]) / r;
    if (o->omega_reg > om) om = o->omega_reg;
    c->omega = om;
  }
  return WTIM_OK;
}

/* Forces for the state of a prepared context (c is used up). */
static void eval_prepared(wtimCtx* c, wtimResult* out) {
  const double hf0 = c->hf0;
  memset(out, 0, sizeof(*out));
  out->slip = c->slip;
  out->sinkage = wtim__clamp(hf0, hf0 < 0.0 ? hf0 : 0.0, c->hf_max);
  if (hf0 > c->hf_max) c->flags |= WTIM_FLAG_SINK_CLAMPED;
  if (hf0 + fabs(c->tan_a) * 0.5 * c->b > 0.0) {
    c->flags |= WTIM_FLAG_CONTACT;
    wtim__cylinder(c, out->force, out->torque, &out->theta_f, &out->theta_r, &out->theta_m);
    if (c->opt->side_walls) wtim__sidewalls(c, out->force, out->torque);
  }
  out->flags = c->flags;
}

/* Forces for a state oriented along +x2. */
static wtimStatus eval_oriented(const wtimSoil* soil, const wtimWheel* wheel, const wtimOptions* o,
                                const double v[3], const double w[3], double hf0, double pre,
                                double ny, double nz, double up_z, wtimResult* out,
                                wtimError* err) {
  wtimCtx c;
  wtimStatus st;
  memset(out, 0, sizeof(*out));
  memset(&c, 0, sizeof(c));
  st = prepare(&c, soil, wheel, o, v, w, hf0, pre, ny, nz, up_z, err);
  if (st != WTIM_OK) return st;
  eval_prepared(&c, out);
  return WTIM_OK;
}

/* The context prepare() makes for the state turned 180 deg about z2 (eq. 6), from the one it
 * made for the state itself: everything it derives from the slip (exponent, angle factors,
 * moduli: their exp and log), the soil and the sinkage is the same, since the slip ratio is
 * invariant under the turn (slip_ratio); the velocities and the side slope change sign (the
 * same values prepare() computes for the turned state, to the bit). */
static void turn_context(const wtimCtx* fwd, wtimCtx* c) {
  int skid;
  *c = *fwd;
  c->v[0] = -fwd->v[0];
  c->v[1] = -fwd->v[1];
  c->w[0] = -fwd->w[0];
  c->w[1] = -fwd->w[1];
  c->tan_a = -fwd->tan_a;
  /* the same ratio, recomputed for its sign of zero at standstill */
  c->slip = slip_ratio(c->v[0], c->w[1] * c->r,
                       c->opt->v_blend > c->opt->v_eps ? c->opt->v_blend : c->opt->v_eps, &skid);
}

/* Bits of `checked` in forces(): parameters the caller has already validated. */
#define CHECKED_OPTIONS 1
#define CHECKED_SOIL 2
#define CHECKED_WHEEL 4

#define BATCH_CACHE 8

static wtimStatus forces(const wtimSoil* soil, const wtimWheel* wheel, const wtimOptions* opt,
                         const wtimState* state, wtimResult* out, wtimError* err, int checked) {
  wtimStatus st;
  double nn, ny, nz, wfwd;
  int i;
  if (!out) return wtim__fail(err, WTIM_ERR_NULL, "", "out is NULL");
  memset(out, 0, sizeof(*out));
  if (!soil || !wheel || !opt || !state)
    return wtim__fail(err, WTIM_ERR_NULL, "", "soil, wheel, options and state must not be NULL");
  if (!(checked & CHECKED_OPTIONS) && (st = wtim_options_check(opt, err)) != WTIM_OK) return st;
  if (!(checked & CHECKED_SOIL) && (st = wtim_soil_check(soil, opt, err)) != WTIM_OK) return st;
  if (!(checked & CHECKED_WHEEL) && (st = wtim_wheel_check(wheel, err)) != WTIM_OK) return st;
  if ((st = wtim_state_check(state, err)) != WTIM_OK) return st;

  nn = sqrt(state->normal[0] * state->normal[0] + state->normal[1] * state->normal[1] +
            state->normal[2] * state->normal[2]);
  ny = state->normal[1] / nn;
  nz = state->normal[2] / nn;
  /* atan2(+-0, x >= 0) is +-0, which wtim__atan_right also gives (as its chain of divisions,
   * sqrt and asin kernel would take long to find) */
  if (state->v[1] == 0.0)
    out->slip_angle = state->v[1];
  else
    out->slip_angle = fabs(state->v[0]) > 0.0 ? wtim__atan_right(state->v[1], fabs(state->v[0]))
                                             : atan2(state->v[1], fabs(state->v[0]));
  if (nz < WTIM__MIN_NORMAL_Z) {
    int skid;
    out->slip = slip_ratio(state->v[0], state->w[1] * wheel->r,
                           opt->v_blend > opt->v_eps ? opt->v_blend : opt->v_eps, &skid);
    out->sinkage = state->sinkage;
    out->flags = WTIM_FLAG_DEGENERATE;
    return WTIM_OK;
  }

  /* weight of the forward orientation: 1 for vx >= v_blend, 0 for vx <= -v_blend */
  if (opt->v_blend > 0.0)
    wfwd = wtim__clamp(0.5 + 0.5 * state->v[0] / opt->v_blend, 0.0, 1.0);
  else
    wfwd = state->v[0] >= 0.0 ? 1.0 : 0.0;

  {
    wtimResult rf, rb;
    const double slip_angle = out->slip_angle;
    if (wfwd > 0.0 && wfwd < 1.0) {
      /* both travel directions (the blend band): one preparation for the two */
      wtimCtx c0, c;
      memset(&c0, 0, sizeof(c0));
      st = prepare(&c0, soil, wheel, opt, state->v, state->w, state->sinkage, state->preload, ny,
                   nz, state->up_z, err);
      if (st != WTIM_OK) return st;
      turn_context(&c0, &c);
      eval_prepared(&c0, &rf);
      eval_prepared(&c, &rb);
    } else if (wfwd > 0.0) {
      st = eval_oriented(soil, wheel, opt, state->v, state->w, state->sinkage, state->preload,
                         ny, nz, state->up_z, &rf, err);
      if (st != WTIM_OK) return st;
    } else {
      /* eq. (6): turn 180 deg about z2: x, y -> -x, -y for vectors and pseudo-vectors */
      const double vb[3] = {-state->v[0], -state->v[1], state->v[2]};
      const double wb[3] = {-state->w[0], -state->w[1], state->w[2]};
      st = eval_oriented(soil, wheel, opt, vb, wb, state->sinkage, state->preload, -ny, nz,
                         state->up_z, &rb, err);
      if (st != WTIM_OK) return st;
    }
    if (wfwd < 1.0) {
      rb.force[0] = -rb.force[0];
      rb.force[1] = -rb.force[1];
      rb.torque[0] = -rb.torque[0];
      rb.torque[1] = -rb.torque[1];
      rb.flags |= WTIM_FLAG_REVERSED;
    }
    if (wfwd >= 1.0) {
      *out = rf;
    } else if (wfwd <= 0.0) {
      *out = rb;
    } else {
      const wtimResult* dom = wfwd >= 0.5 ? &rf : &rb;
      *out = *dom;
      for (i = 0; i < 3; i++) {
        out->force[i] = wfwd * rf.force[i] + (1.0 - wfwd) * rb.force[i];
        out->torque[i] = wfwd * rf.torque[i] + (1.0 - wfwd) * rb.torque[i];
      }
      out->flags = rf.flags | rb.flags | WTIM_FLAG_BLENDED;
      if (wfwd >= 0.5) out->flags &= ~WTIM_FLAG_REVERSED;
    }
    out->slip_angle = slip_angle;
  }
  for (i = 0; i < 3; i++) {
    if (!wtim__finite(out->force[i]) || !wtim__finite(out->torque[i])) {
      memset(out, 0, sizeof(*out));
      return wtim__fail(err, WTIM_ERR_STATE, "",
                        "internal: non-finite force for this state (please report it); "
                        "sinkage = %g m, v = (%g, %g, %g), w = (%g, %g, %g)",
                        state->sinkage, state->v[0], state->v[1], state->v[2], state->w[0],
                        state->w[1], state->w[2]);
    }
  }
  return WTIM_OK;
}

wtimStatus wtim_forces(const wtimSoil* soil, const wtimWheel* wheel, const wtimOptions* opt,
                       const wtimState* state, wtimResult* out, wtimError* err) {
  return forces(soil, wheel, opt, state, out, err, 0);
}

wtimStatus wtim_forces_batch(int n, const wtimSoil* soils, const int* soil_idx,
                             const wtimWheel* wheels, const int* wheel_idx,
                             const wtimOptions* opt, const wtimState* states, wtimResult* out,
                             int* bad, wtimError* err) {
  wtimStatus first = WTIM_OK;
  /* soils and wheels that passed their checks in this call: a few, most recent first out */
  const wtimSoil* soil_ok[BATCH_CACHE] = {0};
  const wtimWheel* wheel_ok[BATCH_CACHE] = {0};
  int i, k, opt_ok, ns = 0, nw = 0;
  if (bad) *bad = -1;
  if (n < 0) return wtim__fail(err, WTIM_ERR_STATE, "n", "n = %d is invalid: must be >= 0", n);
  if (n == 0) return WTIM_OK;
  if (!soils || !wheels || !opt || !states || !out)
    return wtim__fail(err, WTIM_ERR_NULL, "", "soils, wheels, options, states and out must not be NULL");
  /* the options once for the whole batch, a soil or wheel once while it is among the last few
   * that passed (results and error reports are those of checking every wheel) */
  opt_ok = wtim_options_check(opt, 0) == WTIM_OK;
  for (i = 0; i < n; i++) {
    const wtimSoil* s = soils + (soil_idx ? soil_idx[i] : i);
    const wtimWheel* w = wheels + (wheel_idx ? wheel_idx[i] : i);
    wtimError e;
    int checked = 0;
    wtimStatus st;
    if (opt_ok) {
      checked = CHECKED_OPTIONS;
      for (k = 0; k < BATCH_CACHE; k++) {
        if (soil_ok[k] == s) checked |= CHECKED_SOIL;
        if (wheel_ok[k] == w) checked |= CHECKED_WHEEL;
      }
    }
    st = forces(s, w, opt, states + i, out + i, first == WTIM_OK ? &e : 0, checked);
    if (opt_ok) {
      /* the soil check precedes the wheel check, which precedes every later failure (the
       * state's); a soil error may also come after both (Bekker's modulus): not cached */
      const int soil_passed = st == WTIM_OK || st == WTIM_ERR_STATE || st == WTIM_ERR_WHEEL;
      const int wheel_passed = st == WTIM_OK || st == WTIM_ERR_STATE;
      if (soil_passed && !(checked & CHECKED_SOIL)) soil_ok[ns++ % BATCH_CACHE] = s;
      if (wheel_passed && !(checked & CHECKED_WHEEL)) wheel_ok[nw++ % BATCH_CACHE] = w;
    }
    if (st != WTIM_OK && first == WTIM_OK) {
      first = st;
      if (bad) *bad = i;
      if (err) {
        *err = e;
      }
    }
  }
  return first;
}

/* wtim_params.c -- defaults and validation of soils, wheels, options and states. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "wtim_internal.h"

#define WTIM__STR2(x) #x
#define WTIM__STR(x) WTIM__STR2(x)

const char* wtim_version(void) {
  return WTIM__STR(WTIM_VERSION_MAJOR) "." WTIM__STR(WTIM_VERSION_MINOR) "." WTIM__STR(
      WTIM_VERSION_PATCH);
}

wtimStatus wtim__fail(wtimError* err, wtimStatus st, const char* field, const char* fmt, ...) {
  if (err) {
    va_list ap;
    snprintf(err->field, sizeof(err->field), "%s", field ? field : "");
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof(err->msg), fmt, ap);
    va_end(ap);
  }
  return st;
}

void wtim_options_default(wtimOptions* o) {
  if (!o) return;
  memset(o, 0, sizeof(*o));
  o->a0 = 0.4;
  o->a1 = 0.15;
  o->b0 = 0.0;
  o->b1 = 0.0;
  o->lam = 0.9;
  o->lam0 = 0.5;
  o->lam1 = 0.0;
  o->exit_model = WTIM_EXIT_LINEAR;
  o->shear_mode = WTIM_SHEAR_ISOTROPIC;
  o->shear_law = WTIM_LAW_JANOSI;
  o->pressure = WTIM_PRESSURE_BEKKER;
  o->side_walls = 1;
  o->quadrature = WTIM_QUAD_GAUSS;
  o->n_theta = 4;
  o->n_y = 3;
  o->n_rs = 2;
  o->panels = 1;
  o->omega_reg = 1e-2;
  o->v_eps = 1e-7;
  o->v_blend = 1e-2;
}

void wtim_soil_default(wtimSoil* s) {
  if (!s) return;
  memset(s, 0, sizeof(*s));
  s->Kr = 1.0;
  s->Krt = 1.0;
  s->Krl = 1.0;
  s->n2 = NAN;
}

double wtim_soil_exponent(const wtimSoil* soil, double s) {
  const double k = s < 0.0 && !isnan(soil->n2) ? soil->n2 : soil->n1;
  return soil->n + k * fabs(s);
}

/* value must be finite and in [lo, hi] (lo_open/hi_open make the bound strict). */
static int in_range(double x, double lo, int lo_open, double hi, int hi_open) {
  if (!wtim__finite(x)) return 0;
  if (lo_open ? !(x > lo) : !(x >= lo)) return 0;
  if (hi_open ? !(x < hi) : !(x <= hi)) return 0;
  return 1;
}

#define CHECK(st, obj, field, lo, lo_open, hi, hi_open, why)                                     \
  do {                                                                                           \
    if (!in_range((obj)->field, lo, lo_open, hi, hi_open))                                       \
      return wtim__fail(err, st, #obj "." #field,                                                \
                        "%s.%s = %g is invalid: must be finite and in %s%g, %g%s%s",             \
                        #obj, #field, (obj)->field, (lo_open) ? "(" : "[", (double)(lo),        \
                        (double)(hi), (hi_open) ? ")" : "]", why);                               \
  } while (0)

wtimStatus wtim_soil_check(const wtimSoil* soil, const wtimOptions* opt, wtimError* err) {
  if (!soil) return wtim__fail(err, WTIM_ERR_NULL, "", "soil is NULL");
  CHECK(WTIM_ERR_SOIL, soil, c, 0.0, 0, 1e8, 0, " Pa");
  CHECK(WTIM_ERR_SOIL, soil, phi, 0.0, 0, 1.4, 0, " rad (0 to ~80 deg)");
  CHECK(WTIM_ERR_SOIL, soil, n, 0.0, 1, 3.0, 0, "");
  CHECK(WTIM_ERR_SOIL, soil, n1, -3.0, 0, 3.0, 0, "");
  if (!(soil->n + soil->n1 > 0.0 && soil->n + soil->n1 <= 3.0))
    return wtim__fail(err, WTIM_ERR_SOIL, "soil.n1",
                      "soil.n + soil.n1 = %g is invalid: the exponent at |s| = 1 must be in (0, 3]",
                      soil->n + soil->n1);
  if (!isnan(soil->n2)) { /* NaN: the skid branch uses n1 */
    CHECK(WTIM_ERR_SOIL, soil, n2, -3.0, 0, 3.0, 0, " (NaN: same as n1)");
    if (!(soil->n + soil->n2 > 0.0 && soil->n + soil->n2 <= 3.0))
      return wtim__fail(err, WTIM_ERR_SOIL, "soil.n2",
                        "soil.n + soil.n2 = %g is invalid: the exponent at s = -1 must be in "
                        "(0, 3]",
                        soil->n + soil->n2);
  }
  CHECK(WTIM_ERR_SOIL, soil, gamma, 0.0, 0, 1e6, 0, " N/m^3");
  CHECK(WTIM_ERR_SOIL, soil, K, 0.0, 1, 10.0, 0, " m");
  {
    const int pressure = opt ? opt->pressure : WTIM_PRESSURE_BEKKER;
    const int law = opt ? opt->shear_law : WTIM_LAW_JANOSI;
    const int aniso = opt ? opt->shear_mode == WTIM_SHEAR_ANISOTROPIC : 0;
    const int lam_slip = opt ? opt->exit_model == WTIM_EXIT_LAMBDA_SLIP : 0;
    if (pressure == WTIM_PRESSURE_BEKKER || lam_slip) {
      CHECK(WTIM_ERR_SOIL, soil, kc, -1e10, 0, 1e10, 0, " N/m^(n+1)");
      CHECK(WTIM_ERR_SOIL, soil, kphi, 0.0, 0, 1e12, 0, " N/m^(n+2)");
    }
    if (lam_slip && !(soil->kphi > 0.0))
      return wtim__fail(err, WTIM_ERR_SOIL, "soil.kphi",
                        "soil.kphi = %g is invalid: exit_angle=lambda_slip (eq. 31) divides by "
                        "kphi, which must be in (0, 1e12] N/m^(n+2)",
                        soil->kphi);
    if (pressure == WTIM_PRESSURE_REECE) {
      CHECK(WTIM_ERR_SOIL, soil, kc_r, -1e6, 0, 1e6, 0, " (Reece k'c, required by pressure=reece)");
      CHECK(WTIM_ERR_SOIL, soil, kphi_r, 0.0, 0, 1e6, 0,
            " (Reece k'phi, required by pressure=reece)");
    }
    /* the isotropic hump law's Kr, Kw: the rim's shear under shear=isotropic, and the side
     * walls' (eqs. 37-42: the in-plane shear of the face, isotropic) under either shear mode;
     * under shear=anisotropic without side walls the rim uses only Krt, Kwt, Krl, Kwl */
    const int side_walls = opt ? opt->side_walls : 1;
    if (law == WTIM_LAW_WONG && !aniso) {
      CHECK(WTIM_ERR_SOIL, soil, Kr, 0.0, 1, 2.0, 0, " (required by shear_law=wong)");
      CHECK(WTIM_ERR_SOIL, soil, Kw, 0.0, 1, 10.0, 0, " m (required by shear_law=wong)");
    }
    if (law == WTIM_LAW_WONG && aniso && side_walls) {
      CHECK(WTIM_ERR_SOIL, soil, Kr, 0.0, 1, 2.0, 0,
            " (required by shear_law=wong with side_walls: the side walls' shear, eqs. 37-42, is "
            "isotropic and uses Kr, Kw also under shear=anisotropic; give Kr, Kw or set "
            "side_walls=False)");
      CHECK(WTIM_ERR_SOIL, soil, Kw, 0.0, 1, 10.0, 0,
            " m (required by shear_law=wong with side_walls: the side walls' shear, eqs. 37-42, "
            "is isotropic and uses Kr, Kw also under shear=anisotropic; give Kr, Kw or set "
            "side_walls=False)");
    }
    if (aniso && law == WTIM_LAW_JANOSI) {
      CHECK(WTIM_ERR_SOIL, soil, Kt, 0.0, 1, 10.0, 0, " m (required by shear=anisotropic)");
      CHECK(WTIM_ERR_SOIL, soil, Kl, 0.0, 1, 10.0, 0, " m (required by shear=anisotropic)");
    }
    if (aniso && law == WTIM_LAW_WONG) {
      CHECK(WTIM_ERR_SOIL, soil, Krt, 0.0, 1, 2.0, 0, " (required by anisotropic wong)");
      CHECK(WTIM_ERR_SOIL, soil, Kwt, 0.0, 1, 10.0, 0, " m (required by anisotropic wong)");
      CHECK(WTIM_ERR_SOIL, soil, Krl, 0.0, 1, 2.0, 0, " (required by anisotropic wong)");
      CHECK(WTIM_ERR_SOIL, soil, Kwl, 0.0, 1, 10.0, 0, " m (required by anisotropic wong)");
    }
  }
  return WTIM_OK;
}

wtimStatus wtim_wheel_check(const wtimWheel* wheel, wtimError* err) {
  if (!wheel) return wtim__fail(err, WTIM_ERR_NULL, "", "wheel is NULL");
  CHECK(WTIM_ERR_WHEEL, wheel, r, 0.0, 1, 10.0, 0, " m");
  CHECK(WTIM_ERR_WHEEL, wheel, b, 0.0, 1, 10.0, 0, " m");
  if (!in_range(wheel->hg, 0.0, 0, wheel->r, 1))
    return wtim__fail(err, WTIM_ERR_WHEEL, "wheel.hg",
                      "wheel.hg = %g is invalid: grouser height must be finite and in [0, r) = "
                      "[0, %g) m",
                      wheel->hg, wheel->r);
  CHECK(WTIM_ERR_WHEEL, wheel, mu, 0.0, 0, 1.0, 0, " (grouser area ratio)");
  return WTIM_OK;
}

wtimStatus wtim_options_check(const wtimOptions* options, wtimError* err) {
  if (!options) return wtim__fail(err, WTIM_ERR_NULL, "", "options is NULL");
  CHECK(WTIM_ERR_OPTIONS, options, a0, 0.0, 0, 1.0, 0, "");
  CHECK(WTIM_ERR_OPTIONS, options, a1, -1.0, 0, 1.0, 0, "");
  CHECK(WTIM_ERR_OPTIONS, options, b0, -1.0, 0, 0.0, 0, " (theta_r = b0 theta_f lies behind the axle)");
  CHECK(WTIM_ERR_OPTIONS, options, b1, -1.0, 0, 1.0, 0, "");
  CHECK(WTIM_ERR_OPTIONS, options, lam, 0.0, 0, 1.0, 0, "");
  CHECK(WTIM_ERR_OPTIONS, options, lam0, -10.0, 0, 10.0, 0, "");
  CHECK(WTIM_ERR_OPTIONS, options, lam1, -10.0, 0, 10.0, 0, "");
  if (options->exit_model < WTIM_EXIT_LINEAR || options->exit_model > WTIM_EXIT_LAMBDA_SLIP)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.exit_model",
                      "options.exit_model = %d is invalid: must be 0 (linear), 1 (lambda) or 2 "
                      "(lambda_slip)",
                      options->exit_model);
  if (options->shear_mode != WTIM_SHEAR_ISOTROPIC && options->shear_mode != WTIM_SHEAR_ANISOTROPIC)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.shear_mode",
                      "options.shear_mode = %d is invalid: must be 0 (isotropic) or 1 "
                      "(anisotropic)",
                      options->shear_mode);
  if (options->shear_law != WTIM_LAW_JANOSI && options->shear_law != WTIM_LAW_WONG)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.shear_law",
                      "options.shear_law = %d is invalid: must be 0 (janosi) or 1 (wong)",
                      options->shear_law);
  if (options->pressure != WTIM_PRESSURE_BEKKER && options->pressure != WTIM_PRESSURE_REECE)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.pressure",
                      "options.pressure = %d is invalid: must be 0 (bekker) or 1 (reece)",
                      options->pressure);
  if (options->side_walls != 0 && options->side_walls != 1)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.side_walls", "options.side_walls = %d is invalid: must be 0 or 1",
                      options->side_walls);
  if (options->quadrature == WTIM_QUAD_GAUSS) {
    if (options->n_theta < 2 || options->n_theta > WTIM_MAX_QUAD)
      return wtim__fail(err, WTIM_ERR_OPTIONS, "options.n_theta",
                        "options.n_theta = %d is invalid: Gauss points per segment must be in "
                        "[2, %d]",
                        options->n_theta, WTIM_MAX_QUAD);
  } else if (options->quadrature == WTIM_QUAD_SIMPSON) {
    if (options->n_theta < 2 || options->n_theta > WTIM__SIMPSON_MAX || (options->n_theta & 1))
      return wtim__fail(err, WTIM_ERR_OPTIONS, "options.n_theta",
                        "options.n_theta = %d is invalid: Simpson intervals per segment must be "
                        "even and in [2, %d]",
                        options->n_theta, WTIM__SIMPSON_MAX);
  } else {
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.quadrature",
                      "options.quadrature = %d is invalid: must be 0 (gauss) or 1 (simpson)",
                      options->quadrature);
  }
  if (options->n_y < 1 || options->n_y > WTIM_MAX_QUAD)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.n_y", "options.n_y = %d is invalid: must be in [1, %d]",
                      options->n_y, WTIM_MAX_QUAD);
  if (options->n_rs < 1 || options->n_rs > WTIM_MAX_QUAD)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.n_rs", "options.n_rs = %d is invalid: must be in [1, %d]",
                      options->n_rs, WTIM_MAX_QUAD);
  if (options->panels < 1 || options->panels > 256)
    return wtim__fail(err, WTIM_ERR_OPTIONS, "options.panels", "options.panels = %d is invalid: must be in [1, 256]",
                      options->panels);
  CHECK(WTIM_ERR_OPTIONS, options, omega_reg, 0.0, 1, 10.0, 0, " rad/s");
  CHECK(WTIM_ERR_OPTIONS, options, v_eps, 0.0, 1, 1.0, 0, " m/s");
  CHECK(WTIM_ERR_OPTIONS, options, v_blend, 0.0, 0, 1.0, 0, " m/s");
  return WTIM_OK;
}

wtimStatus wtim_state_check(const wtimState* state, wtimError* err) {
  int i;
  double nn;
  if (!state) return wtim__fail(err, WTIM_ERR_NULL, "", "state is NULL");
  CHECK(WTIM_ERR_STATE, state, sinkage, -1e3, 0, 1e3, 0, " m");
  for (i = 0; i < 3; i++) {
    if (!in_range(state->v[i], -1e3, 0, 1e3, 0))
      return wtim__fail(err, WTIM_ERR_STATE, "state.v",
                        "state.v[%d] = %g is invalid: velocity must be finite and in [-1000, "
                        "1000] m/s",
                        i, state->v[i]);
    if (!in_range(state->w[i], -WTIM__MAX_SPIN, 0, WTIM__MAX_SPIN, 0))
      return wtim__fail(err, WTIM_ERR_STATE, "state.w",
                        "state.w[%d] = %g is invalid: angular velocity must be finite and in "
                        "[%g, %g] rad/s",
                        i, state->w[i], -WTIM__MAX_SPIN, WTIM__MAX_SPIN);
    if (!wtim__finite(state->normal[i]))
      return wtim__fail(err, WTIM_ERR_STATE, "state.normal", "state.normal[%d] = %g is invalid: must be finite", i,
                        state->normal[i]);
  }
  nn = sqrt(state->normal[0] * state->normal[0] + state->normal[1] * state->normal[1] +
            state->normal[2] * state->normal[2]);
  if (!(nn > 1e-12) || !wtim__finite(nn))
    return wtim__fail(err, WTIM_ERR_STATE, "state.normal",
                      "state.normal has length %g: must be a non-zero finite vector", nn);
  if (fabs(state->normal[0]) > 1e-6 * nn)
    return wtim__fail(err, WTIM_ERR_STATE, "state.normal",
                      "state.normal[0] = %g is invalid: in Sigma2 the normal has no x2 component "
                      "(|N.x| <= 1e-6 |N|); use wtim_state_from_world for general frames",
                      state->normal[0]);
  if (!(state->normal[2] > 0.0))
    return wtim__fail(err, WTIM_ERR_STATE, "state.normal",
                      "state.normal[2] = %g is invalid: the ground normal must have N.z2 > 0 "
                      "(side slope |alpha| < 90 deg)",
                      state->normal[2]);
  CHECK(WTIM_ERR_STATE, state, up_z, -1.0, 0, 1.0, 0, " (z2 component of world up)");
  CHECK(WTIM_ERR_STATE, state, preload, 0.0, 0, 1e3, 0,
        " m (earlier compaction below the surface)");
  return WTIM_OK;
}

double wtim_grouser_ratio(int n_grousers, double thickness, double r_tip) {
  double mu;
  if (n_grousers < 0 || !wtim__finite(thickness) || thickness < 0.0 || !wtim__finite(r_tip) ||
      !(r_tip > 0.0))
    return -1.0;
  mu = (double)n_grousers * thickness / (2.0 * M_PI * r_tip);
  return mu > 1.0 ? -1.0 : mu;
}

void wtim__rule(int kind, int n, wtimRule* q) {
  q->kind = kind;
  if (kind == WTIM_QUAD_GAUSS) {
    const int off = n * (n - 1) / 2;
    q->n = n;
    q->gx = wtim__gauss_x + off;
    q->gw = wtim__gauss_w + off;
  } else {
    q->n = n + 1;
    q->gx = 0;
    q->gw = 0;
  }
}

/* Roots of a sin t + b cos t = c on a half circle (lo, hi) within [-pi/2, pi/2] (all the
 * library's intervals: theta_r..theta_f, the side face's -tmax..tmax): the line a x + b y = c
 * meets the unit circle at (x, y) = (a c -+ b sqrt(D), b c +- a sqrt(D)) / (a^2 + b^2),
 * D = a^2 + b^2 - c^2, and t = atan2(x, y) for y > 0, by the inline asin/acos kernels. */
static int roots_half_circle(double a, double b, double c, double lo, double hi, double out[2]) {
  const double R2 = a * a + b * b, D = R2 - c * c;
  double sD, iR2, t[2];
  int j, m = 0;
  if (!(R2 > 0.0) || !(D > 0.0)) return 0;
  sD = sqrt(D);
  iR2 = 1.0 / R2;
  for (j = 0; j < 2; j++) {
    const double sg = j ? -1.0 : 1.0;
    const double x = (a * c - sg * b * sD) * iR2, y = (b * c + sg * a * sD) * iR2;
    double tt;
    if (!(y > 0.0)) continue;
    /* the better conditioned of asin(x), +-acos(y) */
    tt = fabs(x) <= 0.5 ? wtim__asin_small(x) : (x > 0.0 ? wtim__acos(y) : -wtim__acos(y));
    if (tt > lo && tt < hi) t[m++] = tt;
  }
  if (m == 2 && fabs(t[0] - t[1]) < 1e-14) m = 1;
  if (m == 2 && t[0] > t[1]) {
    out[0] = t[1];
    out[1] = t[0];
  } else {
    for (j = 0; j < m; j++) out[j] = t[j];
  }
  return m;
}

int wtim__sincos_roots(double a, double b, double c, double lo, double hi, double out[2]) {
  if (lo >= -0.5 * M_PI && hi <= 0.5 * M_PI) return roots_half_circle(a, b, c, lo, hi, out);
  /* a sin t + b cos t = R sin(t + p), R = hypot(a, b), p = atan2(b, a). */
  const double R = hypot(a, b);
  int k, m = 0;
  double base, p;
  if (!(R > 0.0) || fabs(c) >= R) return 0;
  p = atan2(b, a);
  base = asin(c / R);
  for (k = -2; k <= 2; k++) {
    const double cand[2] = {base - p + 2.0 * M_PI * k, M_PI - base - p + 2.0 * M_PI * k};
    int j;
    for (j = 0; j < 2; j++) {
      const double t = cand[j];
      if (t > lo && t < hi && m < 2) {
        if (m == 1 && fabs(out[0] - t) < 1e-14) continue;
        out[m++] = t;
      }
    }
  }
  if (m == 2 && out[0] > out[1]) {
    const double t = out[0];
    out[0] = out[1];
    out[1] = t;
  }
  return m;
}

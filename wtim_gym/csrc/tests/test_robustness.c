/*
 * test_robustness.c -- a seeded random sweep through the WTIM C API.
 *
 *  - >= 200,000 single evaluations: realistic and extreme states (NaN/inf components, negative and
 *    huge sinkage, zero and huge speeds, steep and malformed normals) with random valid model
 *    parameters, and random single-field corruptions of soil / wheel / options.
 *    Never crash; every WTIM_OK result is finite with |slip| <= 1 and zero force without CONTACT;
 *    every error carries a non-empty, NUL-terminated message naming a field.
 *  - the batch entry: mixed valid/invalid wheels; each OK wheel bit-identical to wtim_forces, each
 *    failing wheel zero force; first error status and index reported.
 *  - reentrancy: threads evaluating concurrently produce results bit-identical to a serial run.
 * Deterministic (xorshift64*, fixed seed); no timing assertions.
 */
#include "wtim.h"
#include "test_rng.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define TEST_CHECK_PRINTS 40
#include "test_check.h"

/*---------------------------------------- random numbers -------------------------------------*/
/* rng_t, rnext, runi, rint_, rlog: test_rng.h */

static const double k_bad_doubles[] = {
    NAN, INFINITY, -INFINITY, 0.0, -0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, DBL_MAX, -DBL_MAX,
    5e-324, 1e-9, 1e9, 2.0, 100.0, -1e-9, 0.5, 7.0};
#define N_BAD_D ((int)(sizeof k_bad_doubles / sizeof k_bad_doubles[0]))
static const int k_bad_ints[] = {-1, 0, INT_MIN, INT_MAX, 33, 64, 1000, 2, 3, 7, -7, 1 << 20};
#define N_BAD_I ((int)(sizeof k_bad_ints / sizeof k_bad_ints[0]))

static double extreme(rng_t* g) { return k_bad_doubles[rint_(g, N_BAD_D)]; }

/* strnlen is POSIX, not C11 */
static size_t msg_len(const char* s, size_t max) {
  size_t i = 0;
  while (i < max && s[i]) ++i;
  return i;
}

/*------------------------------------------ field tables -------------------------------------*/
typedef struct { const char* name; size_t off; int is_int; } field_t;
#define FD(T, f) {#f, offsetof(T, f), 0}
#define FI(T, f) {#f, offsetof(T, f), 1}
static const field_t k_soil_fields[] = {
    FD(wtimSoil, c),   FD(wtimSoil, phi),  FD(wtimSoil, n),      FD(wtimSoil, n1),
    FD(wtimSoil, kc),  FD(wtimSoil, kphi), FD(wtimSoil, kc_r),   FD(wtimSoil, kphi_r),
    FD(wtimSoil, gamma), FD(wtimSoil, K),  FD(wtimSoil, Kr),     FD(wtimSoil, Kw),
    FD(wtimSoil, Kt),  FD(wtimSoil, Kl),   FD(wtimSoil, Krt),    FD(wtimSoil, Kwt),
    FD(wtimSoil, Krl), FD(wtimSoil, Kwl),  FD(wtimSoil, n2)};
static const field_t k_wheel_fields[] = {FD(wtimWheel, r), FD(wtimWheel, b), FD(wtimWheel, hg),
                                         FD(wtimWheel, mu)};
static const field_t k_opt_fields[] = {
    FD(wtimOptions, a0),   FD(wtimOptions, a1),   FD(wtimOptions, b0),   FD(wtimOptions, b1),
    FD(wtimOptions, lam),  FD(wtimOptions, lam0), FD(wtimOptions, lam1), FI(wtimOptions, exit_model),
    FI(wtimOptions, shear_mode), FI(wtimOptions, shear_law), FI(wtimOptions, pressure),
    FI(wtimOptions, side_walls), FI(wtimOptions, quadrature), FI(wtimOptions, n_theta),
    FI(wtimOptions, n_y),  FI(wtimOptions, n_rs), FI(wtimOptions, panels),
    FD(wtimOptions, omega_reg), FD(wtimOptions, v_eps), FD(wtimOptions, v_blend)};
#define NF(a) ((int)(sizeof a / sizeof a[0]))

/* every field name of the public structs (and the obvious aliases for the state vectors) */
static const char* k_names[] = {
    "c", "phi", "n", "n1", "n2", "kc", "kphi", "kc_r", "kphi_r", "gamma", "K", "Kr", "Kw", "Kt", "Kl",
    "Krt", "Kwt", "Krl", "Kwl", "r", "b", "hg", "mu", "a0", "a1", "b0", "b1", "lam", "lam0",
    "lam1", "exit_model", "shear_mode", "shear_law", "pressure", "side_walls", "quadrature",
    "n_theta", "n_y", "n_rs", "panels", "omega_reg", "v_eps", "v_blend", "sinkage", "v", "w",
    "normal", "up_z", "velocity", "angular_velocity", "load", "slip", "slip_angle", "n_grousers",
    "soil_idx", "wheel_idx", "soils", "wheels", "states", "opt", "state", "soil", "wheel", "out"};

/* does msg contain `name` as a whole identifier token? */
static int has_token(const char* msg, const char* name) {
  size_t ln = strlen(name);
  for (const char* p = msg; (p = strstr(p, name)) != NULL; ++p) {
    int left_ok = (p == msg) || !(p[-1] == '_' || (p[-1] >= '0' && p[-1] <= '9') ||
                                  (p[-1] >= 'a' && p[-1] <= 'z') || (p[-1] >= 'A' && p[-1] <= 'Z'));
    char q = p[ln];
    int right_ok = !(q == '_' || (q >= 'a' && q <= 'z') || (q >= 'A' && q <= 'Z') ||
                     (q >= '0' && q <= '9'));
    if (left_ok && right_ok) return 1;
  }
  return 0;
}
static int names_a_field(const char* msg) {
  for (int i = 0; i < NF(k_names); ++i)
    if (strlen(k_names[i]) >= 2 && has_token(msg, k_names[i])) return 1;
  return 0;
}

/*----------------------------------------- random inputs -------------------------------------*/
static void rand_soil(rng_t* g, wtimSoil* s) {
  wtim_soil_default(s);
  s->c = rint_(g, 5) ? runi(g, 0, 5000) : 0.0;
  s->phi = runi(g, 0.0, 0.8);
  s->n = runi(g, 0.3, 1.5);
  s->n1 = rint_(g, 3) ? 0.0 : runi(g, 0.0, 0.5);
  s->kc = rint_(g, 4) ? rlog(g, 10.0, 1e5) : 0.0;
  s->kphi = rlog(g, 1e4, 5e6);
  s->kc_r = runi(g, 0.0, 200.0);
  s->kphi_r = runi(g, 50.0, 2000.0);
  s->gamma = runi(g, 5e3, 2e4);
  s->K = rlog(g, 1e-3, 0.05);
  s->Kr = runi(g, 0.3, 1.0);
  s->Kw = rlog(g, 3e-3, 0.05);
  s->Kt = rlog(g, 1e-3, 0.05);
  s->Kl = rlog(g, 1e-3, 0.05);
  s->Krt = runi(g, 0.3, 1.0);
  s->Kwt = rlog(g, 3e-3, 0.05);
  s->Krl = runi(g, 0.3, 1.0);
  s->Kwl = rlog(g, 3e-3, 0.05);
}
static void rand_wheel(rng_t* g, wtimWheel* w) {
  w->r = rlog(g, 0.03, 1.0);
  w->b = rlog(g, 0.02, 0.6);
  if (rint_(g, 2)) {
    w->hg = runi(g, 0.0, 0.2) * w->r;
    w->mu = runi(g, 0.0, 0.3);
  } else {
    w->hg = 0.0;
    w->mu = 0.0;
  }
}
static void rand_options(rng_t* g, wtimOptions* o) {
  wtim_options_default(o);
  if (rint_(g, 2)) return;
  o->a0 = runi(g, 0.0, 0.6);
  o->a1 = runi(g, 0.0, 0.5);
  o->b0 = runi(g, -0.3, 0.0);
  o->b1 = runi(g, -0.2, 0.2);
  o->lam = runi(g, 0.0, 1.0);
  o->lam0 = runi(g, 0.0, 1.0);
  o->lam1 = runi(g, -0.5, 0.5);
  o->exit_model = rint_(g, 3);
  o->shear_mode = rint_(g, 2);
  o->shear_law = rint_(g, 2);
  o->pressure = rint_(g, 2);
  o->side_walls = rint_(g, 2);
  o->quadrature = rint_(g, 2);
  o->n_theta = 2 * (1 + rint_(g, 8));
  o->n_y = 1 + rint_(g, 8);
  o->n_rs = 1 + rint_(g, 8);
  o->panels = 1 + rint_(g, 2);
  if (!rint_(g, 4)) {
    o->omega_reg = rlog(g, 1e-6, 1.0);
    o->v_eps = rlog(g, 1e-8, 1e-2);
    o->v_blend = rlog(g, 1e-6, 0.1);
  }
}
static double rand_speed(rng_t* g, double scale) {
  switch (rint_(g, 8)) {
    case 0: return 0.0;
    case 1: return runi(g, -1e-4, 1e-4) * scale;
    case 2: return runi(g, -0.02, 0.02) * scale;
    case 3: return (rint_(g, 2) ? 1 : -1) * rlog(g, 1e-12, 1e6) * scale;
    default: return runi(g, -3.0, 3.0) * scale;
  }
}
static void rand_state(rng_t* g, const wtimWheel* w, wtimState* x, int extremes) {
  double r = w->r > 0 && w->r < 10 ? w->r : 0.1;
  switch (rint_(g, 6)) {
    case 0: x->sinkage = runi(g, -0.2 * r, 0.0); break;
    case 1: x->sinkage = runi(g, r, 3.0 * r); break;
    case 2: x->sinkage = (rint_(g, 2) ? 1 : -1) * rlog(g, 1e-12, 1e6); break;
    default: x->sinkage = runi(g, 0.0, 0.5 * r); break;
  }
  for (int k = 0; k < 3; ++k) {
    x->v[k] = rand_speed(g, k == 2 ? 0.1 : 1.0);
    x->w[k] = rand_speed(g, k == 1 ? 10.0 : 1.0);
  }
  double a;
  switch (rint_(g, 5)) {
    case 0: a = runi(g, -1.55, 1.55); break;
    case 1: a = (rint_(g, 2) ? 1 : -1) * runi(g, 1.4, M_PI / 2); break;
    default: a = runi(g, -0.4, 0.4); break;
  }
  x->normal[0] = 0.0;
  x->normal[1] = sin(a);
  x->normal[2] = cos(a);
  if (!rint_(g, 10)) x->normal[0] = runi(g, -1e-9, 1e-9);
  x->up_z = rint_(g, 4) ? runi(g, 0.6, 1.0) : runi(g, -1.0, 1.0);
  x->preload = rint_(g, 3) ? 0.0 : runi(g, 0.0, 2.0 * r); /* rut floors, some beyond the axle */
  if (extremes) {
    /* corrupt 1..3 components with extreme values or make the normal malformed */
    int m = 1 + rint_(g, 3);
    for (int i = 0; i < m; ++i) {
      int which = rint_(g, 13);
      if (which == 12) x->preload = extreme(g);
      else if (which == 0) x->sinkage = extreme(g);
      else if (which <= 3) x->v[which - 1] = extreme(g);
      else if (which <= 6) x->w[which - 4] = extreme(g);
      else if (which <= 9) x->normal[which - 7] = extreme(g);
      else if (which == 10) x->up_z = extreme(g);
      else {
        double s = extreme(g);
        for (int k = 0; k < 3; ++k) x->normal[k] *= s;
      }
    }
  }
}

static int result_ok(const wtimResult* r, char* why, size_t nwhy) {
  for (int k = 0; k < 3; ++k)
    if (!isfinite(r->force[k]) || !isfinite(r->torque[k])) {
      snprintf(why, nwhy, "non-finite force/torque");
      return 0;
    }
  if (!isfinite(r->slip) || !isfinite(r->slip_angle) || !isfinite(r->theta_f) ||
      !isfinite(r->theta_r) || !isfinite(r->theta_m) || !isfinite(r->sinkage)) {
    snprintf(why, nwhy, "non-finite slip/angles/sinkage");
    return 0;
  }
  if (fabs(r->slip) > 1.0 + 1e-12) {
    snprintf(why, nwhy, "slip %g outside [-1, 1]", r->slip);
    return 0;
  }
  if (fabs(r->slip_angle) > M_PI / 2 + 1e-12) {
    snprintf(why, nwhy, "slip angle %g outside [-pi/2, pi/2]", r->slip_angle);
    return 0;
  }
  if (!(r->flags & WTIM_FLAG_CONTACT)) {
    for (int k = 0; k < 3; ++k)
      if (r->force[k] != 0.0 || r->torque[k] != 0.0) {
        snprintf(why, nwhy, "no CONTACT flag but nonzero force/torque");
        return 0;
      }
  }
  return 1;
}

static void print_state(const char* what, const wtimState* x) {
  printf("    %s: h=%.17g v=(%.17g %.17g %.17g) w=(%.17g %.17g %.17g) N=(%.17g %.17g %.17g) up_z=%.17g\n",
         what, x->sinkage, x->v[0], x->v[1], x->v[2], x->w[0], x->w[1], x->w[2], x->normal[0],
         x->normal[1], x->normal[2], x->up_z);
}
static void print_params(const wtimSoil* s, const wtimWheel* w, const wtimOptions* o) {
  printf("    soil c=%.17g phi=%.17g n=%.17g n1=%.17g kc=%.17g kphi=%.17g kc_r=%.17g kphi_r=%.17g "
         "gamma=%.17g K=%.17g Kr=%.17g Kw=%.17g Kt=%.17g Kl=%.17g Krt=%.17g Kwt=%.17g Krl=%.17g "
         "Kwl=%.17g\n", s->c, s->phi, s->n, s->n1, s->kc, s->kphi, s->kc_r, s->kphi_r, s->gamma,
         s->K, s->Kr, s->Kw, s->Kt, s->Kl, s->Krt, s->Kwt, s->Krl, s->Kwl);
  printf("    wheel r=%.17g b=%.17g hg=%.17g mu=%.17g\n", w->r, w->b, w->hg, w->mu);
  printf("    opt a0=%.17g a1=%.17g b0=%.17g b1=%.17g lam=%.17g lam0=%.17g lam1=%.17g exit=%d "
         "mode=%d law=%d pressure=%d walls=%d quad=%d n_theta=%d n_y=%d n_rs=%d panels=%d "
         "omega_reg=%.17g v_eps=%.17g v_blend=%.17g\n", o->a0, o->a1, o->b0, o->b1, o->lam,
         o->lam0, o->lam1, o->exit_model, o->shear_mode, o->shear_law, o->pressure, o->side_walls,
         o->quadrature, o->n_theta, o->n_y, o->n_rs, o->panels, o->omega_reg, o->v_eps,
         o->v_blend);
}

/*------------------------------------------ the sweep ----------------------------------------*/
#define N_SWEEP 220000

static void sweep(void) {
  rng_t g = {0x2545F4914F6CDD1DULL};
  long n_ok = 0, n_err = 0, n_valid_branch = 0, n_valid_ok = 0, n_contact = 0, n_clamped = 0;
  long n_by_status[8] = {0};
  for (long it = 0; it < N_SWEEP; ++it) {
    wtimSoil s;
    wtimWheel w;
    wtimOptions o;
    wtimState x;
    rand_soil(&g, &s);
    rand_wheel(&g, &w);
    rand_options(&g, &o);
    int kind = rint_(&g, 10); /* 0..5 valid params, 6 soil, 7 wheel, 8 options, 9 state */
    const char* corrupted = NULL;
    if (kind == 6) {
      const field_t* f = &k_soil_fields[rint_(&g, NF(k_soil_fields))];
      *(double*)((char*)&s + f->off) = extreme(&g);
      corrupted = f->name;
    } else if (kind == 7) {
      const field_t* f = &k_wheel_fields[rint_(&g, NF(k_wheel_fields))];
      *(double*)((char*)&w + f->off) = extreme(&g);
      corrupted = f->name;
    } else if (kind == 8) {
      const field_t* f = &k_opt_fields[rint_(&g, NF(k_opt_fields))];
      if (f->is_int) *(int*)((char*)&o + f->off) = k_bad_ints[rint_(&g, N_BAD_I)];
      else *(double*)((char*)&o + f->off) = extreme(&g);
      corrupted = f->name;
    }
    rand_state(&g, &w, &x, kind == 9 || (kind < 6 && rint_(&g, 4) == 0));
    int valid_branch = (kind < 6) && isfinite(x.sinkage);
    wtimResult r;
    wtimError e;
    memset(&e, 0x7f, sizeof e); /* no NUL anywhere: the library must terminate the message */
    wtimStatus st = wtim_forces(&s, &w, &o, &x, &r, (it & 7) == 7 ? NULL : &e);
    if ((int)st >= 0 && (int)st < 8) n_by_status[st]++;
    CHECK(st >= WTIM_OK && st <= WTIM_ERR_MOTOR, "unknown status %d", (int)st);
    if (valid_branch) n_valid_branch++;
    if (st == WTIM_OK) {
      ++n_ok;
      if (valid_branch) n_valid_ok++;
      if (r.flags & WTIM_FLAG_CONTACT) n_contact++;
      if (r.flags & WTIM_FLAG_SINK_CLAMPED) n_clamped++;
      char why[128];
      int good = result_ok(&r, why, sizeof why);
      CHECK(good, "sweep #%ld: OK result bad: %s", it, why);
      if (!good && g_fail <= 40) { print_params(&s, &w, &o); print_state("state", &x); }
    } else {
      ++n_err;
      if ((it & 7) == 7) continue; /* err == NULL: only "no crash" */
      size_t len = msg_len(e.msg, WTIM_ERRLEN);
      CHECK(len > 0 && len < WTIM_ERRLEN, "sweep #%ld: status %d with empty/unterminated message",
            it, (int)st);
      if (len == 0 || len >= WTIM_ERRLEN) continue;
      int named = names_a_field(e.msg) || (corrupted && has_token(e.msg, corrupted));
      CHECK(named, "sweep #%ld: status %d message names no field: '%s' (corrupted: %s)", it,
            (int)st, e.msg, corrupted ? corrupted : "state");
      if (corrupted && ((kind == 6 && st == WTIM_ERR_SOIL) || (kind == 7 && st == WTIM_ERR_WHEEL) ||
                        (kind == 8 && st == WTIM_ERR_OPTIONS))) {
        /* the corruption was detected in the right struct: the message should name that field
           (or a field it is coupled to, e.g. hg < r) */
        int right = has_token(e.msg, corrupted);
        if (!right && kind == 7) right = names_a_field(e.msg);
        if (!right && kind == 6)
          right = has_token(e.msg, "K") || has_token(e.msg, "Kw") || has_token(e.msg, "Kr") ||
                  has_token(e.msg, "kc") || has_token(e.msg, "kphi") || has_token(e.msg, "n");
        if (!right && kind == 8) right = names_a_field(e.msg);
        CHECK(right, "sweep #%ld: corrupted %s = ..., message '%s' does not name it", it, corrupted,
              e.msg);
      }
    }
  }
  printf("sweep: %d evaluations: %ld OK (%ld with contact, %ld clamped), %ld errors; status counts "
         "OK %ld NULL %ld SOIL %ld WHEEL %ld OPTIONS %ld STATE %ld NO_SOLUTION %ld\n",
         N_SWEEP, n_ok, n_contact, n_clamped, n_err, n_by_status[0], n_by_status[1],
         n_by_status[2], n_by_status[3], n_by_status[4], n_by_status[5], n_by_status[6]);
  printf("sweep: valid parameters with finite sinkage: %ld, of which %ld OK\n", n_valid_branch,
         n_valid_ok);
  /* the random "valid" parameters are physically sensible: most must be accepted */
  CHECK(n_valid_ok >= n_valid_branch / 2, "only %ld of %ld sensible evaluations accepted",
        n_valid_ok, n_valid_branch);
  CHECK(n_contact > N_SWEEP / 5, "only %ld evaluations touched the soil", n_contact);
}

/*----------------------------------------- NULL handling -------------------------------------*/
static void nulls(void) {
  wtimSoil s;
  wtimWheel w = {0.1, 0.1, 0.0, 0.0};
  wtimOptions o;
  wtimState x = {0.01, {0.1, 0, 0}, {0, 1.2, 0}, {0, 0, 1}, 1.0};
  wtimResult r;
  wtimError e;
  rng_t g = {12345};
  rand_soil(&g, &s);
  wtim_options_default(&o);
  CHECK(wtim_forces(NULL, &w, &o, &x, &r, &e) == WTIM_ERR_NULL, "NULL soil");
  CHECK(wtim_forces(&s, NULL, &o, &x, &r, &e) == WTIM_ERR_NULL, "NULL wheel");
  CHECK(wtim_forces(&s, &w, NULL, &x, &r, &e) == WTIM_ERR_NULL, "NULL options");
  CHECK(wtim_forces(&s, &w, &o, NULL, &r, &e) == WTIM_ERR_NULL, "NULL state");
  CHECK(wtim_forces(&s, &w, &o, &x, NULL, &e) == WTIM_ERR_NULL, "NULL out");
  CHECK(wtim_forces(&s, &w, &o, &x, &r, NULL) == WTIM_OK, "NULL err on a valid call");
  CHECK(wtim_soil_check(NULL, &o, &e) == WTIM_ERR_NULL, "soil_check(NULL)");
  CHECK(wtim_wheel_check(NULL, &e) == WTIM_ERR_NULL, "wheel_check(NULL)");
  CHECK(wtim_options_check(NULL, &e) == WTIM_ERR_NULL, "options_check(NULL)");
  CHECK(wtim_state_check(NULL, &e) == WTIM_ERR_NULL, "state_check(NULL)");
  CHECK(wtim_steady_state(&s, &w, &o, 10.0, 0.2, 0.0, 1e-6, NULL, &e) == WTIM_ERR_NULL,
        "steady_state(out = NULL)");
  CHECK(wtim_forces_batch(1, &s, NULL, &w, NULL, &o, NULL, &r, NULL, &e) == WTIM_ERR_NULL,
        "batch(states = NULL)");
  CHECK(wtim_forces_batch(0, NULL, NULL, NULL, NULL, &o, NULL, NULL, NULL, &e) == WTIM_OK,
        "batch with n = 0 should be a no-op");
  double R[9];
  CHECK(wtim_state_from_world(NULL, NULL, NULL, NULL, 0, 0, 0.1, &x, R, &e) == WTIM_ERR_NULL,
        "state_from_world(NULL...)");
}

/*--------------------------------------- steady state sweep ----------------------------------*/
static void steady_sweep(void) {
  rng_t g = {0xDEADBEEFCAFEULL};
  int ok = 0, nosol = 0, other = 0;
  for (int it = 0; it < 400; ++it) {
    wtimSoil s;
    wtimWheel w;
    wtimOptions o;
    rand_soil(&g, &s);
    rand_wheel(&g, &w);
    rand_options(&g, &o);
    double load = rint_(&g, 8) ? rlog(&g, 1.0, 2000.0) : extreme(&g);
    double slip = rint_(&g, 8) ? runi(&g, -0.95, 0.95) : extreme(&g);
    double beta = rint_(&g, 8) ? runi(&g, -1.2, 1.2) : extreme(&g);
    wtimResult r;
    wtimError e;
    memset(&e, 0x7f, sizeof e);
    wtimStatus st = wtim_steady_state(&s, &w, &o, load, slip, beta, 1e-6 * fabs(load) + 1e-9, &r, &e);
    if (st == WTIM_OK) {
      ++ok;
      char why[128];
      CHECK(result_ok(&r, why, sizeof why), "steady state load %g slip %g beta %g: %s", load, slip,
            beta, why);
      CHECK(fabs(r.force[2] - load) <= 1e-3 * load + 1e-6,
            "steady state load %g slip %g beta %g: Fz %g", load, slip, beta, r.force[2]);
    } else {
      if (st == WTIM_ERR_NO_SOLUTION) ++nosol; else ++other;
      size_t len = msg_len(e.msg, WTIM_ERRLEN);
      CHECK(len > 0 && len < WTIM_ERRLEN, "steady state status %d: empty message", (int)st);
    }
  }
  printf("steady-state sweep: %d OK, %d no solution, %d other errors\n", ok, nosol, other);
}

/*--------------------------------------------- batch -----------------------------------------*/
#define NB 3000
#define NS 16
#define NW 8

typedef struct {
  wtimSoil soils[NS];
  wtimWheel wheels[NW];
  int sidx[NB], widx[NB];
  wtimState states[NB];
  wtimOptions opt;
} batch_input;

static void make_batch(rng_t* g, batch_input* in, int with_invalid) {
  for (int i = 0; i < NS; ++i) rand_soil(g, &in->soils[i]);
  for (int i = 0; i < NW; ++i) rand_wheel(g, &in->wheels[i]);
  if (with_invalid) {
    in->soils[3].K = NAN;
    in->soils[7].phi = -1.0;
    in->wheels[5].r = 0.0;
  }
  wtim_options_default(&in->opt);
  in->opt.shear_law = WTIM_LAW_WONG; /* exercises Kr / Kw */
  for (int i = 0; i < NB; ++i) {
    in->sidx[i] = rint_(g, NS);
    in->widx[i] = rint_(g, NW);
    rand_state(g, &in->wheels[in->widx[i]], &in->states[i], with_invalid && rint_(g, 20) == 0);
  }
}

static int same_result(const wtimResult* a, const wtimResult* b) {
  return memcmp(a->force, b->force, sizeof a->force) == 0 &&
         memcmp(a->torque, b->torque, sizeof a->torque) == 0 && a->flags == b->flags &&
         memcmp(&a->slip, &b->slip, sizeof a->slip) == 0 &&
         memcmp(&a->sinkage, &b->sinkage, sizeof a->sinkage) == 0 &&
         memcmp(&a->theta_f, &b->theta_f, sizeof a->theta_f) == 0;
}

static wtimResult g_out[NB], g_ref[NB];
static wtimStatus g_ref_st[NB];

static void batch(void) {
  static batch_input in;
  rng_t g = {0xC0FFEEULL};
  make_batch(&g, &in, 1);
  int first_bad = -1;
  wtimStatus first_st = WTIM_OK;
  for (int i = 0; i < NB; ++i) {
    wtimError e;
    g_ref_st[i] = wtim_forces(&in.soils[in.sidx[i]], &in.wheels[in.widx[i]], &in.opt,
                              &in.states[i], &g_ref[i], &e);
    if (g_ref_st[i] != WTIM_OK && first_bad < 0) { first_bad = i; first_st = g_ref_st[i]; }
  }
  for (int i = 0; i < NB; ++i) memset(&g_out[i], 0x55, sizeof g_out[i]);
  int bad = -7;
  wtimError e;
  memset(&e, 0x7f, sizeof e);
  wtimStatus st = wtim_forces_batch(NB, in.soils, in.sidx, in.wheels, in.widx, &in.opt, in.states,
                                    g_out, &bad, &e);
  CHECK(st == first_st, "batch: status %d, first individual error status %d", (int)st,
        (int)first_st);
  CHECK(first_bad < 0 || bad == first_bad, "batch: bad index %d, first individual error at %d", bad,
        first_bad);
  if (st != WTIM_OK)
    CHECK(msg_len(e.msg, WTIM_ERRLEN) > 0 && msg_len(e.msg, WTIM_ERRLEN) < WTIM_ERRLEN,
          "batch: empty error message");
  int n_ok = 0, n_mismatch = 0, n_nonzero_err = 0;
  for (int i = 0; i < NB; ++i) {
    if (g_ref_st[i] == WTIM_OK) {
      ++n_ok;
      if (!same_result(&g_out[i], &g_ref[i])) {
        if (++n_mismatch <= 3)
          printf("    batch #%d: F=(%.17g %.17g %.17g) single F=(%.17g %.17g %.17g)\n", i,
                 g_out[i].force[0], g_out[i].force[1], g_out[i].force[2], g_ref[i].force[0],
                 g_ref[i].force[1], g_ref[i].force[2]);
      }
    } else {
      for (int k = 0; k < 3; ++k)
        if (g_out[i].force[k] != 0.0 || g_out[i].torque[k] != 0.0) { ++n_nonzero_err; break; }
    }
  }
  CHECK(n_mismatch == 0, "batch: %d of %d OK wheels differ from wtim_forces", n_mismatch, n_ok);
  CHECK(n_nonzero_err == 0, "batch: %d failing wheels have nonzero force/torque", n_nonzero_err);
  printf("batch: %d wheels, %d OK, first error %d at %d\n", NB, n_ok, (int)st, bad);

  /* NULL index arrays: wheel i uses soils[i], wheels[i] */
  static wtimSoil soils[NB];
  static wtimWheel wheels[NB];
  for (int i = 0; i < NB; ++i) { soils[i] = in.soils[in.sidx[i]]; wheels[i] = in.wheels[in.widx[i]]; }
  static wtimResult out2[NB];
  bad = -7;
  st = wtim_forces_batch(NB, soils, NULL, wheels, NULL, &in.opt, in.states, out2, &bad, NULL);
  CHECK(st == first_st && (first_bad < 0 || bad == first_bad),
        "batch with NULL indices: status %d bad %d", (int)st, bad);
  n_mismatch = 0;
  for (int i = 0; i < NB; ++i)
    if (g_ref_st[i] == WTIM_OK && !same_result(&out2[i], &g_ref[i])) ++n_mismatch;
  CHECK(n_mismatch == 0, "batch with NULL indices: %d wheels differ from wtim_forces", n_mismatch);

  /* an invalid shared options struct fails every wheel, cleanly */
  wtimOptions o = in.opt;
  o.n_theta = -3;
  st = wtim_forces_batch(16, soils, NULL, wheels, NULL, &o, in.states, out2, &bad, &e);
  CHECK(st == WTIM_ERR_OPTIONS && msg_len(e.msg, WTIM_ERRLEN) > 0,
        "batch with n_theta = -3: status %d", (int)st);
  int nz = 0;
  for (int i = 0; i < 16; ++i)
    for (int k = 0; k < 3; ++k) nz += (out2[i].force[k] != 0.0);
  CHECK(nz == 0, "batch with invalid options left %d nonzero force components", nz);
}

/*------------------------------------------- threads -----------------------------------------*/
#define NT 4
typedef struct {
  const batch_input* in;
  wtimResult* out;
  int use_batch;
} job_t;

static void* worker(void* arg) {
  job_t* j = (job_t*)arg;
  for (int rep = 0; rep < 3; ++rep) {
    if (j->use_batch) {
      wtim_forces_batch(NB, j->in->soils, j->in->sidx, j->in->wheels, j->in->widx, &j->in->opt,
                        j->in->states, j->out, NULL, NULL);
    } else {
      for (int i = 0; i < NB; ++i) {
        wtimError e;
        wtimStatus st = wtim_forces(&j->in->soils[j->in->sidx[i]], &j->in->wheels[j->in->widx[i]],
                                    &j->in->opt, &j->in->states[i], &j->out[i], &e);
        if (st != WTIM_OK) memset(&j->out[i], 0, sizeof j->out[i]);
      }
    }
  }
  return NULL;
}

static void threads(void) {
  static batch_input in;
  rng_t g = {0xABCDEF01ULL};
  make_batch(&g, &in, 0);
  in.opt.side_walls = 1;
  static wtimResult serial[NB];
  int n_ok = 0;
  for (int i = 0; i < NB; ++i) {
    wtimError e;
    wtimStatus st = wtim_forces(&in.soils[in.sidx[i]], &in.wheels[in.widx[i]], &in.opt,
                                &in.states[i], &serial[i], &e);
    if (st != WTIM_OK) memset(&serial[i], 0, sizeof serial[i]);
    else ++n_ok;
  }
  static wtimResult outs[NT][NB];
  pthread_t th[NT];
  job_t jobs[NT];
  for (int t = 0; t < NT; ++t) {
    jobs[t].in = &in;
    jobs[t].out = outs[t];
    jobs[t].use_batch = t & 1;
    if (pthread_create(&th[t], NULL, worker, &jobs[t]) != 0) {
      CHECK(0, "pthread_create failed");
      return;
    }
  }
  for (int t = 0; t < NT; ++t) pthread_join(th[t], NULL);
  for (int t = 0; t < NT; ++t) {
    int mism = 0;
    for (int i = 0; i < NB; ++i) {
      if (memcmp(serial[i].force, outs[t][i].force, sizeof serial[i].force) != 0 ||
          memcmp(serial[i].torque, outs[t][i].torque, sizeof serial[i].torque) != 0)
        ++mism;
    }
    CHECK(mism == 0, "thread %d (%s): %d of %d results differ from the serial run", t,
          jobs[t].use_batch ? "batch" : "single", mism, NB);
  }
  printf("threads: %d threads x 3 x %d wheels (%d valid) compared with serial\n", NT, NB, n_ok);
}

/*------------------------- argument checks of the steady state and soils -----------------------*/
/* tol and the slip edge are refused with a message naming them (issue 16, D7); a soil with only
 * the anisotropic hump-law parameters is valid without side walls, and with them the message
 * says why the isotropic Kw is needed (D6). */
static void argument_checks(void) {
  wtimSoil s;
  wtimWheel w = {0.1, 0.1, 0.0, 0.0};
  wtimOptions o;
  wtimResult r;
  wtimError e;
  const double bad_tol[] = {NAN, -1.0, 0.0, INFINITY, 1e9, 0.6};
  wtim_soil_default(&s);
  s.phi = 0.5;
  s.n = 1.0;
  s.kc = 1e3;
  s.kphi = 8e5;
  s.gamma = 15e3;
  s.K = 0.02;
  wtim_options_default(&o);
  CHECK(wtim_steady_state(&s, &w, &o, 50.0, 0.3, 0.0, 0.5, &r, &e) == WTIM_OK,
        "steady state with tol = 1 %% of the load: %s", e.msg);
  for (int i = 0; i < (int)(sizeof bad_tol / sizeof bad_tol[0]); ++i) {
    e.msg[0] = 0;
    wtimStatus st = wtim_steady_state(&s, &w, &o, 50.0, 0.3, 0.0, bad_tol[i], &r, &e);
    CHECK(st == WTIM_ERR_STATE && strncmp(e.msg, "tol = ", 6) == 0 && strstr(e.msg, "(0, 0.5] N"),
          "tol = %g: status %d, message '%s'", bad_tol[i], (int)st, e.msg);
  }
  /* r = 0.1 m: slips up to 1 - 1e-4 / 0.1 = 0.999 have a valid state */
  CHECK(wtim_steady_state(&s, &w, &o, 50.0, 0.999, 0.0, 1e-6, &r, &e) == WTIM_OK,
        "steady state at slip 0.999 (the edge): %s", e.msg);
  {
    const double bad_slip[] = {0.9999999, 0.9991, 1.0, 1.5, -1.5, NAN};
    for (int i = 0; i < (int)(sizeof bad_slip / sizeof bad_slip[0]); ++i) {
      e.msg[0] = 0;
      wtimStatus st = wtim_steady_state(&s, &w, &o, 50.0, bad_slip[i], 0.0, 1e-6, &r, &e);
      CHECK(st == WTIM_ERR_STATE && strncmp(e.msg, "slip = ", 7) == 0 &&
                strstr(e.msg, "[-1, 0.999]"),
            "slip = %.10g: status %d, message '%s'", bad_slip[i], (int)st, e.msg);
    }
  }
  /* anisotropic Wong with only Krt, Kwt, Krl, Kwl (Kr = 1, Kw = 0: wtim_soil_default's) */
  s.Krt = 0.8;
  s.Kwt = 0.02;
  s.Krl = 0.9;
  s.Kwl = 0.03;
  o.shear_mode = WTIM_SHEAR_ANISOTROPIC;
  o.shear_law = WTIM_LAW_WONG;
  o.side_walls = 0;
  CHECK(wtim_soil_check(&s, &o, &e) == WTIM_OK, "anisotropic Wong soil without Kw, no side "
        "walls: %s", e.msg);
  o.side_walls = 1;
  e.msg[0] = 0;
  CHECK(wtim_soil_check(&s, &o, &e) == WTIM_ERR_SOIL && strncmp(e.msg, "soil.Kw = 0", 11) == 0 &&
            strstr(e.msg, "side walls"),
        "anisotropic Wong soil without Kw, side walls: message '%s'", e.msg);
  printf("argument checks: tol, slip edge, anisotropic Wong soil\n");
}

int main(void) {
  nulls();
  argument_checks();
  sweep();
  steady_sweep();
  batch();
  threads();
  printf("test_robustness: %d failures\n", g_fail);
  return g_fail ? (g_fail > 100 ? 100 : g_fail) : 0;
}

/* wtim_plate.c -- soil pressure and shear on a flat body part (a chassis belly) sampled at
 * points: explicit and stateless (wtim_plate_forces), or with the soil's shear displacement as a
 * state and stepped implicitly with the rigid body that carries the plate
 * (wtim_plate_forces_implicit).  Physics and sources: docs/physics.md. */
#include "wtim_internal.h"

/* Speed below which wtim_plate_forces' sliding friction is regularised (linear in the sliding
 * velocity) [m/s]. */
#define PLATE_V_REG 0.01
/* Smallest depth at which the pressure's stiffness n k z^(n-1) is taken (n < 1 makes it
 * unbounded at the surface) [m]. */
#define PLATE_Z_MIN 1e-3
/* Shear deformation modulus K below which the soil spring's stiffness is taken at this [m]. */
#define PLATE_K_MIN 1e-4

/* The soil's shear deformation modulus K as the plate's shear spring uses it [m]. */
static double plate_shear_modulus(const wtimSoil* soil) {
  return soil->K > PLATE_K_MIN ? soil->K : PLATE_K_MIN;
}

/* The pressure on a point p moving at v: p = k z^n - damping v.N [Pa] at depth z (along the
 * local unit normal N, written to N) predicted `lead` s ahead along v (0: the present depth);
 * the depth itself to *zout.  Returns 0 where the point is above the surface or the damping
 * would make the soil pull. */
static int plate_pressure(const wtimGrid* grid, const wtimSoil* soil, double k, double damping,
                          double lead, const double* p, const double* v, double* N,
                          double* zout, double* pr) {
  double hz, z, vn;
  if (!wtim__finite(p[0]) || !wtim__finite(p[1]) || !wtim__finite(p[2])) return 0;
  wtim_grid_query(grid, p[0], p[1], &hz, N);
  z = (hz - p[2]) * N[2]; /* depth below the local tangent plane */
  if (!(z > 0.0)) return 0;
  vn = v[0] * N[0] + v[1] * N[1] + v[2] * N[2];
  z -= lead * vn;
  if (!(z > 0.0)) return 0;
  *pr = k * (soil->n == 1.0 ? z : exp(soil->n * log(z))) - damping * vn;
  *zout = z;
  return *pr > 0.0 && wtim__finite(*pr);
}

/* One sample point of wtim_plate_forces: pressure along N and sliding friction up to
 * (c + p tan phi) area, regularised below PLATE_V_REG.  Returns 1 in contact. */
static int plate_point(const wtimGrid* grid, const wtimSoil* soil, double k, double damping,
                       const double* p, const double* v, double area, double* f) {
  double N[3], z, pr, vn, vt[3], vtn, ft;
  int j;
  f[0] = f[1] = f[2] = 0.0;
  if (!(area > 0.0) || !plate_pressure(grid, soil, k, damping, 0.0, p, v, N, &z, &pr)) return 0;
  vn = v[0] * N[0] + v[1] * N[1] + v[2] * N[2];
  for (j = 0; j < 3; j++) {
    f[j] = pr * area * N[j];
    vt[j] = v[j] - vn * N[j];
  }
  vtn = sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]);
  ft = (soil->c + pr * tan(soil->phi)) * area;
  if (vtn > 0.0) {
    const double scale = vtn < PLATE_V_REG ? vtn / PLATE_V_REG : 1.0;
    for (j = 0; j < 3; j++) f[j] -= ft * scale * vt[j] / vtn;
  }
  return 1;
}

/* Check the arguments shared by both entry points and give the plate's k = kc/b + kphi. */
static int plate_args_ok(int n, const wtimGrid* grid, const wtimSoil* soil, double plate_width,
                         double damping, const double* pos, const double* vel,
                         const double* area, const double* force, double* k) {
  if (!wtim__grid_ok(grid) || !grid->h || !soil || !pos || !vel || !area || !force || n < 0)
    return 0;
  if (!(plate_width > 0.0) || !wtim__finite(plate_width) || !(damping >= 0.0) ||
      !wtim__finite(damping))
    return 0;
  *k = soil->kc / plate_width + soil->kphi;
  return *k > 0.0 && soil->n > 0.0;
}

int wtim_plate_forces(int n, const wtimGrid* grid, const wtimSoil* soil, double plate_width,
                      double damping, const double* pos, const double* vel, const double* area,
                      double* force) {
  int i, contacts = 0;
  double k;
  if (n == 0) return 0;
  if (!plate_args_ok(n, grid, soil, plate_width, damping, pos, vel, area, force, &k)) return -1;
  for (i = 0; i < n; i++)
    contacts += plate_point(grid, soil, k, damping, pos + 3 * i, vel + 3 * i, area[i],
                            force + 3 * i);
  return contacts;
}

/* Solve A x = b (6 x 6, row-major, overwritten) by Gaussian elimination with partial pivoting;
 * returns 0 if A is singular or not finite. */
static int solve6(double* A, double* b) {
  int c, r, j;
  for (c = 0; c < 6; c++) {
    int piv = c;
    for (r = c + 1; r < 6; r++)
      if (fabs(A[6 * r + c]) > fabs(A[6 * piv + c])) piv = r;
    if (!(fabs(A[6 * piv + c]) > 0.0) || !wtim__finite(A[6 * piv + c])) return 0;
    if (piv != c) {
      double tmp;
      for (j = 0; j < 6; j++) {
        tmp = A[6 * c + j];
        A[6 * c + j] = A[6 * piv + j];
        A[6 * piv + j] = tmp;
      }
      tmp = b[c];
      b[c] = b[piv];
      b[piv] = tmp;
    }
    for (r = c + 1; r < 6; r++) {
      const double m = A[6 * r + c] / A[6 * c + c];
      if (m == 0.0) continue;
      for (j = c; j < 6; j++) A[6 * r + j] -= m * A[6 * c + j];
      b[r] -= m * b[c];
    }
  }
  for (c = 5; c >= 0; c--) {
    double s = b[c];
    for (j = c + 1; j < 6; j++) s -= A[6 * c + j] * b[j];
    b[c] = s / A[6 * c + c];
  }
  for (c = 0; c < 6; c++)
    if (!wtim__finite(b[c])) return 0;
  return 1;
}

/* The velocity change of a point at r from the body's reference point: du = dv + dw x r. */
static void point_rate(const double* dV, const double* r, double* du) {
  du[0] = dV[0] + dV[4] * r[2] - dV[5] * r[1];
  du[1] = dV[1] + dV[5] * r[0] - dV[3] * r[2];
  du[2] = dV[2] + dV[3] * r[1] - dV[4] * r[0];
}

/* The soil's shear on a point: an elastic-perfectly-plastic spring on the tangential shear
 * displacement j (Janosi-Hanamoto's tau = tau_max (1 - exp(-j/K)) by its initial slope
 * tau_max / K, capped at tau_max), with a Kelvin-Voigt damper of relaxation time tau_d:
 *     F_t = -k_t (j + dt u_t + tau_d u_t),  k_t = (c + p tan phi) A / K,
 * |F_t| <= (c + p tan phi) A, with u_t the end-of-step sliding velocity (tphi = tan phi).  Writes
 * F_t, the new j (at the yield surface when sliding) and returns whether the point slides. */
static int shear_law(const wtimSoil* soil, double tphi, double pr, double area, double dt,
                     double tau_d, const double* j0, const double* ut, double* ft, double* j1) {
  const double cap = (soil->c + pr * tphi) * area;
  const double kt = cap / plate_shear_modulus(soil);
  double jt[3], e[3], en;
  int l;
  for (l = 0; l < 3; l++) {
    jt[l] = j0[l] + dt * ut[l];
    e[l] = jt[l] + tau_d * ut[l]; /* the spring's and the damper's stretch */
  }
  en = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  if (kt * en <= cap || !(en > 0.0)) {
    for (l = 0; l < 3; l++) {
      ft[l] = -kt * e[l];
      j1[l] = jt[l];
    }
    return 0;
  }
  for (l = 0; l < 3; l++) {
    ft[l] = -cap * e[l] / en;
    j1[l] = kt > 0.0 ? -ft[l] / kt : 0.0; /* sliding: the spring stays at the yield */
  }
  return 1;
}

int wtim_plate_forces_implicit(int n, const wtimGrid* grid, const wtimSoil* soil,
                               double plate_width, double damping, double shear_time,
                               const double* pos, const double* vel, const double* area,
                               const double origin[3], const double inertia[36],
                               const double wrench[6], double dt, double* shear, double* work,
                               double* force) {
  double k, A[36], b[6], dV[6], Kmod, tphi;
  int i, j, l, contacts = 0;
  if (n == 0) return 0;
  if (!plate_args_ok(n, grid, soil, plate_width, damping, pos, vel, area, force, &k) || !origin ||
      !inertia || !wrench || !shear || !work || !(dt > 0.0) || !wtim__finite(dt) ||
      !(shear_time >= 0.0) || !wtim__finite(shear_time))
    return -1;
  for (j = 0; j < 36; j++) {
    if (!wtim__finite(inertia[j])) return -1;
    A[j] = inertia[j];
  }
  for (j = 0; j < 6; j++) {
    if (!wtim__finite(wrench[j]) || !wtim__finite(origin[j % 3])) return -1;
    b[j] = wrench[j];
  }
  Kmod = plate_shear_modulus(soil);
  tphi = tan(soil->phi);
  /* pass 1: each point's force at the end of the step with the present velocity (its depth
   * predicted along it), and its slope D against the end-of-step velocity;
   * A = M - dt sum B^T D B, b = other wrench + sum B^T F */
  for (i = 0; i < n; i++) {
    double* W = work + WTIM_PLATE_WORK * i; /* N (3), D (9), pressure (1), its slope (1) */
    double* D = W + 3;
    double* f = force + 3 * i;
    double* js = shear + 3 * i;
    const double* u = vel + 3 * i;
    const double r[3] = {pos[3 * i] - origin[0], pos[3 * i + 1] - origin[1],
                         pos[3 * i + 2] - origin[2]};
    double Bc[3][6]; /* the columns of D B: the point force's slope against the body's twist */
    double z, pr, un, ut[3], ft[3], jn[3], cn, cap, kt, jdotn;
    int c, slides;
    f[0] = f[1] = f[2] = 0.0;
    W[12] = -1.0; /* not in contact: no correction in pass 2 */
    if (!(area[i] > 0.0) ||
        !plate_pressure(grid, soil, k, damping, dt, pos + 3 * i, u, W, &z, &pr)) {
      /* out of contact: the soil keeps the point's shear displacement (Janosi's j is the
       * plate's displacement over the soil, the force its share of the pressure), which fades
       * as the point travels on over new soil: gone after a shear modulus K of travel */
      const double un2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
      const double keep = 1.0 - dt * sqrt(un2) / Kmod;
      for (j = 0; j < 3; j++) js[j] = keep > 0.0 && wtim__finite(keep) ? js[j] * keep : 0.0;
      continue;
    }
    if (!wtim__finite(js[0]) || !wtim__finite(js[1]) || !wtim__finite(js[2]))
      js[0] = js[1] = js[2] = 0.0;
    contacts++;
    W[12] = pr;
    jdotn = js[0] * W[0] + js[1] * W[1] + js[2] * W[2];
    un = u[0] * W[0] + u[1] * W[1] + u[2] * W[2];
    for (j = 0; j < 3; j++) {
      js[j] -= jdotn * W[j]; /* the shear lies in the present tangent plane */
      ut[j] = u[j] - un * W[j];
    }
    slides = shear_law(soil, tphi, pr, area[i], dt, shear_time, js, ut, ft, jn);
    for (j = 0; j < 3; j++) f[j] = pr * area[i] * W[j] + ft[j];
    /* slopes: dpr/du = -cn N^T (damping, and the depth's change -dt u.N on the stiffness) */
    {
      const double zz = z > PLATE_Z_MIN ? z : PLATE_Z_MIN;
      const double zn1 = soil->n == 1.0 ? 1.0 : exp((soil->n - 1.0) * log(zz)); /* z^(n-1) */
      cn = damping + dt * soil->n * k * zn1;
      W[13] = cn;
    }
    cap = (soil->c + pr * tphi) * area[i];
    kt = cap / Kmod;
    for (j = 0; j < 3; j++)
      for (l = 0; l < 3; l++) {
        const double P = (j == l ? 1.0 : 0.0) - W[j] * W[l]; /* tangent projector */
        double dft;
        if (!slides) {
          /* F_t = -k_t(p) e, e = j + (dt + tau_d) u_t */
          dft = -kt * (dt + shear_time) * P;
        } else {
          /* F_t = -cap(p) e / |e|: only its direction turns with u_t */
          double e[3], en;
          int q;
          for (q = 0; q < 3; q++) e[q] = js[q] + (dt + shear_time) * ut[q];
          en = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
          dft = -cap * (dt + shear_time) * (P - e[j] * e[l] / (en * en)) / en;
        }
        /* and the friction's share of the pressure: F_t is proportional to (c + p tan phi) */
        D[3 * j + l] = -area[i] * cn * W[j] * W[l] + dft +
                       (cap > 0.0 ? ft[j] * area[i] * tphi / cap : 0.0) * (-cn) * W[l];
      }
    for (c = 0; c < 6; c++) {
      double e[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, col[3];
      e[c] = 1.0;
      point_rate(e, r, col); /* B's column c */
      for (j = 0; j < 3; j++)
        Bc[j][c] = D[3 * j] * col[0] + D[3 * j + 1] * col[1] + D[3 * j + 2] * col[2];
    }
    for (c = 0; c < 6; c++) {
      /* rows of B^T (D B): the force rows, then r x (the force rows) for the torque */
      A[c] -= dt * Bc[0][c];
      A[6 + c] -= dt * Bc[1][c];
      A[12 + c] -= dt * Bc[2][c];
      A[18 + c] -= dt * (r[1] * Bc[2][c] - r[2] * Bc[1][c]);
      A[24 + c] -= dt * (r[2] * Bc[0][c] - r[0] * Bc[2][c]);
      A[30 + c] -= dt * (r[0] * Bc[1][c] - r[1] * Bc[0][c]);
    }
    b[0] += f[0];
    b[1] += f[1];
    b[2] += f[2];
    b[3] += r[1] * f[2] - r[2] * f[1];
    b[4] += r[2] * f[0] - r[0] * f[2];
    b[5] += r[0] * f[1] - r[1] * f[0];
  }
  if (contacts == 0) return 0;
  for (j = 0; j < 6; j++) dV[j] = dt * b[j];
  if (!solve6(A, dV)) dV[0] = dV[1] = dV[2] = dV[3] = dV[4] = dV[5] = 0.0;
  /* pass 2: each point's force and shear at its end-of-step velocity u + du: the pressure from
   * its linear slope (never pulling), the shear from the soil's law */
  for (i = 0; i < n; i++) {
    const double* W = work + WTIM_PLATE_WORK * i;
    double* f = force + 3 * i;
    double* js = shear + 3 * i;
    const double r[3] = {pos[3 * i] - origin[0], pos[3 * i + 1] - origin[1],
                         pos[3 * i + 2] - origin[2]};
    const double* u = vel + 3 * i;
    double du[3], u1[3], un, ut[3], ft[3], jn[3], fn, pr;
    if (W[12] < 0.0) continue;
    point_rate(dV, r, du);
    {
      /* the linear model, bounded above by the push that would stop the whole body's approach
       * at this point within the step (a bad estimate of the other forces must not kick) */
      const double fn0 = f[0] * W[0] + f[1] * W[1] + f[2] * W[2];
      const double un0 = u[0] * W[0] + u[1] * W[1] + u[2] * W[2];
      const double fmax = fn0 + inertia[0] * (un0 < 0.0 ? -un0 : 0.0) / dt;
      fn = fn0 - area[i] * W[13] * (du[0] * W[0] + du[1] * W[1] + du[2] * W[2]);
      if (fn > fmax) fn = fmax;
    }
    if (!(fn > 0.0) || !wtim__finite(fn)) {
      f[0] = f[1] = f[2] = 0.0; /* lifts off within the step (the shear stays) */
      continue;
    }
    pr = fn / area[i];
    for (j = 0; j < 3; j++) u1[j] = u[j] + du[j];
    un = u1[0] * W[0] + u1[1] * W[1] + u1[2] * W[2];
    for (j = 0; j < 3; j++) ut[j] = u1[j] - un * W[j];
    shear_law(soil, tphi, pr, area[i], dt, shear_time, js, ut, ft, jn);
    if (!wtim__finite(ft[0]) || !wtim__finite(ft[1]) || !wtim__finite(ft[2])) continue;
    for (j = 0; j < 3; j++) {
      f[j] = fn * W[j] + ft[j];
      js[j] = jn[j];
    }
  }
  return contacts;
}

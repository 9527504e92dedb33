/* wtim_internal.h -- private declarations shared by the library's translation units. */
#ifndef WTIM_INTERNAL_H_
#define WTIM_INTERNAL_H_

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "wtim.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* WTIM__HOT marks the integration loops (one line of the cylinder, one side face, a chunk of
 * face points) for function multiversioning: GCC/Clang build AVX-512F and AVX2 clones besides
 * the baseline x86-64 (SSE2) one and pick one when the library is loaded (a GNU ifunc), and
 * flatten inlines their callees so that those run in the clone's instruction set too.  The
 * results are bit-identical between the clones: the build turns off FMA contraction
 * (-ffp-contract=off; "avx2" and "avx512f" do not enable FMA either), the vectoriser reorders no
 * sums without -ffast-math, and the width of a vector does not change the IEEE result of an
 * element.  Elsewhere (another compiler, architecture or C library without ifunc) WTIM__HOT is
 * empty: one portable build; -DWTIM__HOT= makes it empty anyway (to test the plain builds). */
#if !defined(WTIM__HOT) && defined(__GNUC__) && defined(__x86_64__) && defined(__ELF__) && \
    defined(__GLIBC__) && defined(__has_attribute)
#if __has_attribute(target_clones) && __has_attribute(flatten)
#define WTIM__HOT __attribute__((target_clones("avx512f", "avx2", "default"), flatten))
#endif
#endif
#ifndef WTIM__HOT
#define WTIM__HOT
#endif

/* Gauss-Legendre table (wtim_gauss_table.c): rule n at offset n(n-1)/2, n = 1..WTIM_MAX_QUAD. */
extern const double wtim__gauss_x[];
extern const double wtim__gauss_w[];

/* Largest Simpson interval count per segment. */
#define WTIM__SIMPSON_MAX 4096
/* the bound on each component of a state's angular velocity w [rad/s] (wtim_state_check) */
#define WTIM__MAX_SPIN 1e4

/* A 1-D rule on [-1, 1]: node i at x(i), weight w(i); either a view of the Gauss table or
 * Simpson's rule, generated on the fly (no storage). */
typedef struct wtimRule_ {
  int kind;                           /* wtimQuadrature                                        */
  int n;                              /* number of nodes                                       */
  const double* gx;                   /* Gauss nodes (kind == GAUSS)                           */
  const double* gw;                   /* Gauss weights                                         */
} wtimRule;

void wtim__rule(int kind, int n, wtimRule* rule);
static inline double wtim__rule_x(const wtimRule* q, int i) {
  if (q->kind == WTIM_QUAD_GAUSS) return q->gx[i];
  return -1.0 + 2.0 * (double)i / (double)(q->n - 1);
}
static inline double wtim__rule_w(const wtimRule* q, int i) {
  if (q->kind == WTIM_QUAD_GAUSS) return q->gw[i];
  {
    const int m = q->n - 1; /* intervals (even) */
    const double h = 2.0 / (double)m;
    if (i == 0 || i == m) return h / 3.0;
    return (i & 1) ? 4.0 * h / 3.0 : 2.0 * h / 3.0;
  }
}
/* Number of nodes of the rule chosen by opt for `count` (points or intervals). */
static inline int wtim__rule_nodes(int kind, int count) {
  return kind == WTIM_QUAD_GAUSS ? count : count + 1;
}

/* sin and cos of a small angle |u| <= 1.6 (the offset of an integration node from its piece's
 * midpoint, so that a node's sin/cos follow from the midpoint's by angle addition): Taylor series
 * to u^19 / u^20, truncation < 3e-16 at |u| = 1.6.  Larger |u| falls back to libm. */
static inline void wtim__sincos_small(double u, double* s, double* c) {
  double z;
  if (!(fabs(u) <= 1.6)) {
    *s = sin(u);
    *c = cos(u);
    return;
  }
  z = u * u;
  *s = u * (1.0 + z * (-1.6666666666666666e-01 + z * (8.3333333333333333e-03 +
       z * (-1.9841269841269841e-04 + z * (2.7557319223985893e-06 + z * (-2.5052108385441720e-08 +
       z * (1.6059043836821613e-10 + z * (-7.6471637318198164e-13 + z * (2.8114572543455206e-15 +
       z * -8.2206352466243297e-18)))))))));
  *c = 1.0 + z * (-0.5 + z * (4.1666666666666664e-02 + z * (-1.3888888888888889e-03 +
       z * (2.4801587301587302e-05 + z * (-2.7557319223985888e-07 + z * (2.0876756987868100e-09 +
       z * (-1.1470745597729725e-11 + z * (4.7794773323873853e-14 + z * (-1.5619206968586225e-16 +
       z * 4.1103176233121648e-19)))))))));
}

/* sin and cos of |u| <= 1.6 by near-minimax polynomials (Chebyshev fits on u^2 in [0, 1.6^2]:
 * sin u = u P(u^2), error 1.6e-16 relative; cos u = Q(u^2), 5.6e-18 absolute), without a range
 * check or fallback: plain arithmetic, so that loops over integration nodes vectorise.  Callers
 * guarantee the range (node angles and theta_eq lie in [-pi/2, pi/2]). */
static inline double wtim__cos_series(double u) {
  const double z = u * u;
  return 0.99999999999999999442 + z * (-0.4999999999999996479 + z * (0.041666666666663006932 +
         z * (-0.0013888888888742407469 + z * (0.000024801587272210803856 +
         z * (-2.7557315913398374129e-7 + z * (2.087653769578942589e-9 +
         z * (-1.1462269529183205813e-11 + z * 4.6022772982619620227e-14)))))));
}
static inline void wtim__sincos_series(double u, double* s, double* c) {
  const double z = u * u;
  *s = u * (0.99999999999999984346 + z * (-0.1666666666666588578 + z * (0.0083333333332694092482 +
       z * (-0.00019841269821329392519 + z * (2.7557316168214213133e-6 +
       z * (-2.5051853932025066147e-8 + z * (1.6047291560491033094e-10 +
       z * -7.3636699281783753604e-13)))))));
  *c = wtim__cos_series(u);
}

/* exp(x) to about 3 ulp (6.4e-16 relative measured over [-708, 709]): x = k ln2 + t, |t| <= ln2/2,
 * a degree-10 near-minimax polynomial of exp(t) (Chebyshev fit, error 2.2e-16) in Estrin form,
 * times 2^k built in the exponent bits.  Plain IEEE arithmetic without tables or calls, so that
 * loops over integration nodes can pipeline and vectorise it.  x is clamped to [-708, 709]
 * (exp(-inf) gives 3e-308, not 0); NaN propagates. */
static inline double wtim__exp(double x) {
  const double shift = 6755399441055744.0; /* 1.5 * 2^52: adding it rounds to an integer */
  const double ln2hi = 6.93147180369123816490e-01, ln2lo = 1.90821492927058770002e-10;
  double t, k, r, r2, r4, r8, p, sc;
  uint64_t bits;
  x = x < -708.0 ? -708.0 : x;
  x = x > 709.0 ? 709.0 : x;
  t = x * 1.4426950408889634 + shift;
  k = t - shift;
  r = (x - k * ln2hi) - k * ln2lo;
  r2 = r * r;
  r4 = r2 * r2;
  r8 = r4 * r4;
  p = ((1.0 + 1.0000000000000067491 * r) +
       r2 * (0.50000000000000056225 + 0.16666666666554314583 * r)) +
      r4 * ((0.041666666666573067732 + 0.0083333333856992117269 * r) +
            r2 * (0.0013888888932514779355 + 0.00019841170230570286664 * r)) +
      r8 * ((0.000024801504313785540166 + 2.7640197391694840467e-6 * r) +
            r2 * 2.7626371065696356076e-7);
  memcpy(&bits, &t, sizeof bits);
  bits = (bits - UINT64_C(0x4338000000000000) + 1023u) << 52;
  memcpy(&sc, &bits, sizeof sc);
  return p * sc;
}

/* fdlibm's rational kernel: asin(t) = t + t R(t^2) for |t| <= 0.5. */
static inline double wtim__asin_R(double z) {
  const double pS0 = 1.66666666666666657415e-01, pS1 = -3.25565818622400915405e-01,
               pS2 = 2.01212532134862925881e-01, pS3 = -4.00555345006794114027e-02,
               pS4 = 7.91534994289814532176e-04, pS5 = 3.47933107596021167570e-05,
               qS1 = -2.40339491173441421878e+00, qS2 = 2.02094576023350569471e+00,
               qS3 = -6.88283971605453293030e-01, qS4 = 7.70381505559019352791e-02;
  return z * (pS0 + z * (pS1 + z * (pS2 + z * (pS3 + z * (pS4 + z * pS5))))) /
         (1.0 + z * (qS1 + z * (qS2 + z * (qS3 + z * qS4))));
}
/* asin(x) for |x| <= 0.5, to about 1 ulp. */
static inline double wtim__asin_small(double x) { return x + x * wtim__asin_R(x * x); }

/* acos(x) for x in [-1, 1] to about 1 ulp (measured 2.2e-16 relative against libm over
 * [-1, 1]): the asin kernel on |x| <= 0.5, and acos(x) = 2 asin(sqrt((1 - |x|)/2)) (pi minus it
 * for x < 0) beyond; branch-free so that loops over integration points vectorise.  x outside
 * [-1, 1] is clamped; NaN propagates. */
static inline double wtim__acos(double x) {
  const double pio2 = 1.57079632679489655800e+00, pi = 3.14159265358979311600e+00;
  const double pio2_lo = 6.12323399573676603587e-17;
  double ax, z, t, as, big_r, small_r;
  int big;
  x = x < -1.0 ? -1.0 : (x > 1.0 ? 1.0 : x);
  ax = fabs(x);
  big = ax > 0.5;
  z = big ? 0.5 * (1.0 - ax) : x * x;
  t = big ? sqrt(z) : x;
  as = t + t * wtim__asin_R(z); /* asin(t) */
  big_r = x < 0.0 ? pi - 2.0 * as : 2.0 * as;
  small_r = pio2 - (as - pio2_lo);
  return big ? big_r : small_r;
}

/* atan2(y, x) for x > 0 (a result in (-pi/2, pi/2)) by the inline kernels: the better
 * conditioned of asin(y / h) and +-acos(x / h), h = |(x, y)| after scaling by max(|x|, |y|). */
static inline double wtim__atan_right(double y, double x) {
  const double sc = fabs(y) > x ? fabs(y) : x;
  double h, sy;
  x /= sc;
  y /= sc;
  h = sqrt(x * x + y * y);
  sy = y / h;
  return fabs(sy) <= 0.5 ? wtim__asin_small(sy) : (y > 0.0 ? wtim__acos(x / h) : -wtim__acos(x / h));
}

/* log(x) for normal positive x to about 1 ulp (fdlibm's e_log: x = 2^k (1 + f),
 * sqrt(2)/2 <= 1 + f < sqrt(2), log(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2)), s = f / (2 + f)),
 * branch-free so that loops over integration nodes vectorise.  Callers pass x > 0 and finite
 * and not subnormal (stress bases cos - cos(theta_f) > 1e-300; others may return garbage). */
static inline double wtim__log(double x) {
  const double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
  const double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01,
               Lg3 = 2.857142874366239149e-01, Lg4 = 2.222219843214978396e-01,
               Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
               Lg7 = 1.479819860511658591e-01;
  uint64_t bits, mb, eb;
  double m, f, s, z, w, R, hfsq, dk;
  memcpy(&bits, &x, sizeof bits);
  /* shift the mantissa range to [sqrt(2)/2, sqrt(2)): add (1 - sqrt(2)/2) worth of mantissa */
  mb = bits + (UINT64_C(0x3ff0000000000000) - UINT64_C(0x3fe6a09e667f3bcd));
  /* the biased exponent as a double without an integer conversion: 2^52 + e, less 2^52 */
  eb = (mb >> 52) | UINT64_C(0x4330000000000000);
  memcpy(&dk, &eb, sizeof dk);
  dk -= 4503599627370496.0 + 1023.0;
  mb = (mb & UINT64_C(0x000fffffffffffff)) + UINT64_C(0x3fe6a09e667f3bcd);
  memcpy(&m, &mb, sizeof m);
  f = m - 1.0;
  s = f / (2.0 + f);
  z = s * s;
  w = z * z;
  R = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7))) + w * (Lg2 + w * (Lg4 + w * Lg6));
  hfsq = 0.5 * f * f;
  return dk * ln2_hi - ((hfsq - (s * (hfsq + R) + dk * ln2_lo)) - f);
}

/* log(x) for any finite x > 0: the inline kernel for normal x, libm below (once-per-wheel
 * coefficients, where a fuzzed wheel radius may be subnormal). */
static inline double wtim__log_any(double x) {
  return x >= 2.2250738585072014e-308 ? wtim__log(x) : log(x);
}

/* Shear stress-displacement law value tau/tau_max for displacement magnitude j >= 0. */
static inline double wtim__janosi(double j, double K) { return 1.0 - wtim__exp(-j / K); }
static inline double wtim__wong(double j, double Kr, double Kw) {
  const double e = wtim__exp(-j / Kw);
  return Kr * (1.0 - e) * (1.0 + (1.0 / (Kr * (1.0 - exp(-1.0))) - 1.0) * e * exp(1.0));
}

static inline double wtim__clamp(double x, double lo, double hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}
static inline int wtim__finite(double x) { return isfinite(x) != 0; }

/* A height grid with at least 2 x 2 samples, positive finite spacings and a finite origin. */
static inline int wtim__grid_ok(const wtimGrid* g) {
  return g && g->nx >= 2 && g->ny >= 2 && g->dx > 0.0 && g->dy > 0.0 && wtim__finite(g->x0) &&
         wtim__finite(g->y0) && wtim__finite(g->dx) && wtim__finite(g->dy);
}

/* Everything about one evaluation that does not depend on the integration point. */
typedef struct wtimCtx_ {
  const wtimSoil* soil;
  const wtimWheel* wheel;
  const wtimOptions* opt;
  double r, b, hg, r0;                /* shear radius, width, grouser height, concave radius   */
  double v[3], w[3];                  /* oriented state (travel along +x2)                     */
  double hf0, tan_a, up_z;            /* mid-plane sinkage, tan of side slope, Zz2             */
  double hf_max;                      /* geometric sinkage limit                               */
  double pre;                         /* preload: earlier compaction below the surface   m     */
  double slip, n;                     /* slip (eq. 20) and the sinkage exponent used           */
  double am;                          /* theta_m / theta_f factor                              */
  double lam;                         /* exit-angle lambda (models LAMBDA, LAMBDA_SLIP)        */
  double bfac;                        /* exit-angle factor (model LINEAR)                      */
  double ctip, cca;                   /* C_sigma for the tip and the concave radius            */
  double tanphi;                      /* tan(phi)                                              */
  double kp;                          /* tan(45 deg + phi/2), passive earth pressure factor    */
  double omega;                       /* divisor of the shear displacement                     */
  double lat[2];                      /* zeros in (-pi/2, pi/2) of the lateral shear rate      */
  int nlat;                           /* vy + wz r sin + wx r cos (independent of y): count    */
  int flags;
} wtimCtx;

/* Integrals over the cylindrical interface (eq. 35, 36) and the side walls (37-42), adding into
 * F and M (Sigma2, oriented frame).  theta_f/r/m at y = 0 are written by the cylinder part. */
void wtim__cylinder(wtimCtx* ctx, double F[3], double M[3], double* th_f, double* th_r,
                    double* th_m);
void wtim__sidewalls(wtimCtx* ctx, double F[3], double M[3]);

/* Roots in (lo, hi) of a sin(t) + b cos(t) = c; returns how many (0..2), sorted. */
int wtim__sincos_roots(double a, double b, double c, double lo, double hi, double out[2]);

/* Sorted insertion of breakpoints into a segment list: pts[0] = lo ... pts[n-1] = hi.  Points
 * outside (lo, hi) or within 1e-12 (relative) of an existing one are ignored; returns the new
 * count.  Inline: it runs several times per y line and per side-face theta node. */
static inline int wtim__add_break(double* pts, int n, double x) {
  int i, k;
  if (!(x > pts[0] && x < pts[n - 1])) return n;
  for (i = 0; i < n; i++)
    if (fabs(pts[i] - x) <= 1e-12 * (1.0 + fabs(x))) return n;
  k = n;
  while (k > 0 && pts[k - 1] > x) {
    pts[k] = pts[k - 1];
    k--;
  }
  pts[k] = x;
  return n + 1;
}

/* Error helper: formats into err (if not NULL) and returns status. */
/* Fill err (if not NULL) with the field id (NULL: "") and the printf-formatted message; returns
 * st.  field: the wtim struct field or argument at fault, as wtimError.field documents. */
wtimStatus wtim__fail(wtimError* err, wtimStatus st, const char* field, const char* fmt, ...);

#endif /* WTIM_INTERNAL_H_ */

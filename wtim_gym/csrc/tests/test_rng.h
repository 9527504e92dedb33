/* test_rng.h -- the C tests' seeded random numbers (xorshift64*): deterministic sweeps. */
#ifndef WTIM_TEST_RNG_H_
#define WTIM_TEST_RNG_H_

#include <math.h>

typedef struct { unsigned long long s; } rng_t;
static unsigned long long rnext(rng_t* g) {
  g->s ^= g->s >> 12; g->s ^= g->s << 25; g->s ^= g->s >> 27;
  return g->s * 2685821657736338717ULL;
}
/* uniform in [lo, hi) */
static double runi(rng_t* g, double lo, double hi) {
  return lo + (hi - lo) * ((double)(rnext(g) >> 11) * (1.0 / 9007199254740992.0));
}
/* uniform integer in [0, n) */
static int rint_(rng_t* g, int n) { return (int)(rnext(g) % (unsigned long long)n); }
/* log-uniform in [lo, hi) */
static double rlog(rng_t* g, double lo, double hi) { return exp(runi(g, log(lo), log(hi))); }

#endif

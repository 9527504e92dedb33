/* wtim_terrain.c -- soil with memory on a height grid: ruts and digging by slipping wheels
 * (the plate pressure on a body part is in wtim_plate.c).  Physics and sources: docs/physics.md. */
#include <string.h>

#include "wtim_internal.h"

void wtim_soil_memory_default(wtimSoilMemory* m) {
  if (!m) return;
  m->dig_rate = 2e-3;
  m->dig_slip0 = 0.2;
  m->max_dig = 0.3;
  m->spoil_length = 1.0;
}

wtimStatus wtim_soil_memory_check(const wtimSoilMemory* m, wtimError* err) {
  if (!m) return wtim__fail(err, WTIM_ERR_NULL, "", "soil memory is NULL");
  if (!(m->dig_rate >= 0.0 && m->dig_rate <= 1.0))
    return wtim__fail(err, WTIM_ERR_OPTIONS, "memory.dig_rate",
                      "memory.dig_rate = %g is invalid: must be finite and in [0, 1] m/m",
                      m->dig_rate);
  if (!(m->dig_slip0 >= 0.0 && m->dig_slip0 < 1.0))
    return wtim__fail(err, WTIM_ERR_OPTIONS, "memory.dig_slip0",
                      "memory.dig_slip0 = %g is invalid: must be finite and in [0, 1)",
                      m->dig_slip0);
  if (!(m->max_dig >= 0.0 && m->max_dig <= 100.0))
    return wtim__fail(err, WTIM_ERR_OPTIONS, "memory.max_dig",
                      "memory.max_dig = %g is invalid: must be finite and in [0, 100] m",
                      m->max_dig);
  if (!(m->spoil_length > 0.0 && m->spoil_length <= 100.0))
    return wtim__fail(err, WTIM_ERR_OPTIONS, "memory.spoil_length",
                      "memory.spoil_length = %g is invalid: must be finite and in (0, 100]",
                      m->spoil_length);
  return WTIM_OK;
}

/* A rectangle in the wheel's ground frame: x2 in [xa, xb], y2 in [ya, yb] about centre c with
 * horizontal unit axes ex (heading) and ey (axle), both projected on the xy plane. */
typedef struct patch_ {
  double cx, cy, ex[2], ey[2], xa, xb, ya, yb;
} patch;

/* Visit the grid cells whose centres fall in the patch; fn(cell index, x2, y2, user). Returns
 * how many cells were visited. */
typedef void (*cell_fn)(int idx, double x2, double y2, void* user);
static int for_cells(const wtimGrid* g, const patch* p, cell_fn fn, void* user) {
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  int i, j, ix0, ix1, iy0, iy1, count = 0;
  const double xs[2] = {p->xa, p->xb}, ys[2] = {p->ya, p->yb};
  for (i = 0; i < 2; i++)
    for (j = 0; j < 2; j++) {
      const double X = p->cx + xs[i] * p->ex[0] + ys[j] * p->ey[0];
      const double Y = p->cy + xs[i] * p->ex[1] + ys[j] * p->ey[1];
      if (X < xmin) xmin = X;
      if (X > xmax) xmax = X;
      if (Y < ymin) ymin = Y;
      if (Y > ymax) ymax = Y;
    }
  ix0 = (int)ceil((xmin - g->x0) / g->dx);
  ix1 = (int)floor((xmax - g->x0) / g->dx);
  iy0 = (int)ceil((ymin - g->y0) / g->dy);
  iy1 = (int)floor((ymax - g->y0) / g->dy);
  if (ix0 < 0) ix0 = 0;
  if (iy0 < 0) iy0 = 0;
  if (ix1 > g->nx - 1) ix1 = g->nx - 1;
  if (iy1 > g->ny - 1) iy1 = g->ny - 1;
  for (j = iy0; j <= iy1; j++)
    for (i = ix0; i <= ix1; i++) {
      const double dX = g->x0 + i * g->dx - p->cx, dY = g->y0 + j * g->dy - p->cy;
      const double x2 = dX * p->ex[0] + dY * p->ex[1], y2 = dX * p->ey[0] + dY * p->ey[1];
      if (x2 < p->xa || x2 > p->xb || y2 < p->ya || y2 > p->yb) continue;
      if (fn) fn(j * g->nx + i, x2, y2, user);
      count++;
    }
  return count;
}

typedef struct rutCtx_ {
  double* h;
  double* pre;                        /* preload per sample, or NULL                            */
  double z0, dzdy;                    /* exit line: z = z0 + dzdy * y2                          */
} rutCtx;
static void rut_cell(int idx, double x2, double y2, void* u) {
  rutCtx* c = (rutCtx*)u;
  const double z = c->z0 + c->dzdy * y2;
  if (c->h[idx] > z) {
    if (c->pre) c->pre[idx] += c->h[idx] - z; /* compacted, not removed */
    c->h[idx] = z;
  }
}

typedef struct digCtx_ {
  double* h;
  const double* h0;
  double dz, floor_off, removed, cell_area;
} digCtx;
static void dig_cell(int idx, double x2, double y2, void* u) {
  digCtx* c = (digCtx*)u;
  double target = c->h[idx] - c->dz;
  const double lo = c->h0 ? c->h0[idx] - c->floor_off : -1e300;
  if (target < lo) target = lo;
  if (target < c->h[idx]) {
    c->removed += (c->h[idx] - target) * c->cell_area;
    c->h[idx] = target;
  }
}
typedef struct spoilCtx_ {
  double* h;
  double* pre;
  double dh;
} spoilCtx;
static void spoil_cell(int idx, double x2, double y2, void* u) {
  spoilCtx* c = (spoilCtx*)u;
  c->h[idx] += c->dh;
  if (c->pre) c->pre[idx] = 0.0; /* loose spoil on top */
}

wtimStatus wtim_grid_deform(const wtimGrid* grid, double* h, const double* h0, int n,
                            const wtimWheel* wheels, const int* wheel_idx, const double* pos,
                            const double* axle, const double* v0, const double* w0,
                            const wtimResult* res, double dt, const wtimSoilMemory* mem,
                            double* dug, wtimError* err) {
  return wtim_grid_deform_parts(grid, h, 0, h0, n, wheels, wheel_idx, pos, axle, v0, w0, res,
                                dt, mem, WTIM_DEFORM_RUTS | WTIM_DEFORM_DIG, dug, err);
}

wtimStatus wtim_grid_deform_parts(const wtimGrid* grid, double* h, double* pre, const double* h0,
                                  int n, const wtimWheel* wheels, const int* wheel_idx,
                                  const double* pos, const double* axle, const double* v0,
                                  const double* w0, const wtimResult* res, double dt,
                                  const wtimSoilMemory* mem, int parts, double* dug,
                                  wtimError* err) {
  wtimStatus st;
  double total = 0.0;
  int i;
  if (dug) *dug = 0.0;
  if (!wtim__grid_ok(grid)) return wtim__fail(err, WTIM_ERR_STATE, "grid", "grid is NULL or malformed");
  if (!h || !wheels || !pos || !axle || !v0 || !w0 || !res)
    return wtim__fail(err, WTIM_ERR_NULL, "", "wtim_grid_deform: NULL argument");
  if ((st = wtim_soil_memory_check(mem, err)) != WTIM_OK) return st;
  if (!(dt > 0.0 && dt <= 1.0))
    return wtim__fail(err, WTIM_ERR_STATE, "dt", "dt = %g is invalid: must be in (0, 1] s", dt);
  for (i = 0; i < n; i++) {
    const wtimWheel* w = wheels + (wheel_idx ? wheel_idx[i] : i);
    const wtimResult* r = res + i;
    const double* p = pos + 3 * i;
    wtimGrid gq = *grid;
    double hz, N[3], R02[9], ex[2], ey[2], ne, sgn, x_exit, x_front, cell, vs, seff;
    wtimState s2;
    patch pa;
    if (!(r->flags & WTIM_FLAG_CONTACT) || (r->flags & WTIM_FLAG_DEGENERATE)) continue;
    gq.h = h;
    wtim_grid_query(&gq, p[0], p[1], &hz, N);
    if (wtim_state_from_axle(axle + 3 * i, N, v0 + 3 * i, w0 + 3 * i, (p[2] - hz) * N[2], w->r,
                             &s2, R02, 0) != WTIM_OK)
      continue;
    if (!(s2.sinkage > 0.0)) continue;
    /* horizontal heading and axle directions */
    ne = hypot(R02[0], R02[3]);
    if (!(ne > 1e-9)) continue;
    ex[0] = R02[0] / ne;
    ex[1] = R02[3] / ne;
    ey[0] = -ex[1];
    ey[1] = ex[0];
    if (R02[1] * ey[0] + R02[4] * ey[1] < 0.0) {
      ey[0] = -ey[0];
      ey[1] = -ey[1];
    }
    pa.cx = p[0];
    pa.cy = p[1];
    memcpy(pa.ex, ex, sizeof(ex));
    memcpy(pa.ey, ey, sizeof(ey));
    pa.ya = -0.5 * w->b;
    pa.yb = 0.5 * w->b;
    cell = grid->dx > grid->dy ? grid->dx : grid->dy;
    sgn = s2.v[0] >= 0.0 ? 1.0 : -1.0;
    x_exit = sgn * w->r * sin(r->theta_r); /* behind the centre in the travel direction */
    x_front = sgn * w->r * sin(r->theta_f);

    /* ruts: the band that left the patch during this step, one cell behind the exit line so
     * that no sample the grid query under the wheel centre interpolates is lowered while the
     * wheel still stands on it (that made the sinkage drop by a cell's share each time the
     * wheel crossed a cell: a bounce at speed / spacing) */
    /* only while the wheel travels (> 1 mm/s): a wheel chattering at rest must not stamp ruts
     * in front of itself as its velocity sign flips */
    if ((parts & WTIM_DEFORM_RUTS) && fabs(s2.v[0]) > 1e-3) {
      rutCtx rc;
      const double band = fabs(s2.v[0]) * dt + cell;
      rc.h = h;
      rc.pre = pre;
      /* exit line of the rim: c + R02 (x_exit, y, -r cos theta_r), z component */
      rc.z0 = p[2] + R02[6] * x_exit - R02[8] * w->r * cos(r->theta_r);
      rc.dzdy = R02[7];
      pa.xa = sgn > 0.0 ? x_exit - cell - band : x_exit + cell;
      pa.xb = sgn > 0.0 ? x_exit - cell : x_exit + cell + band;
      for_cells(grid, &pa, rut_cell, &rc);
    }

    /* digging by a slipping wheel */
    seff = (r->slip - mem->dig_slip0) / (1.0 - mem->dig_slip0);
    vs = fabs(s2.w[1] * w->r - s2.v[0]);
    if ((parts & WTIM_DEFORM_DIG) && seff > 0.0 && mem->dig_rate > 0.0 && vs > 0.0) {
      digCtx dc;
      dc.h = h;
      dc.h0 = h0;
      dc.dz = mem->dig_rate * seff * vs * dt;
      dc.floor_off = mem->max_dig;
      dc.removed = 0.0;
      dc.cell_area = grid->dx * grid->dy;
      pa.xa = x_exit < x_front ? x_exit : x_front;
      pa.xb = x_exit < x_front ? x_front : x_exit;
      for_cells(grid, &pa, dig_cell, &dc);
      if (dc.removed > 0.0) {
        /* spoil behind the patch, opposite to the wheel surface's slip (x2 sign of vx - wy r),
         * beyond this step's rut band so it is not compacted away at once */
        const double dir = (s2.v[0] - s2.w[1] * w->r) >= 0.0 ? 1.0 : -1.0;
        const double gap = fabs(s2.v[0]) * dt + cell;
        const double L = mem->spoil_length * w->r;
        const double edge = dir > 0.0 ? (pa.xb > 0.0 ? pa.xb : 0.0) : (pa.xa < 0.0 ? pa.xa : 0.0);
        int cnt;
        spoilCtx sc;
        pa.xa = dir > 0.0 ? edge + gap : edge - gap - L;
        pa.xb = dir > 0.0 ? edge + gap + L : edge - gap;
        cnt = for_cells(grid, &pa, 0, 0);
        if (cnt > 0) {
          sc.h = h;
          sc.pre = pre;
          sc.dh = dc.removed / (cnt * dc.cell_area);
          for_cells(grid, &pa, spoil_cell, &sc);
          total += dc.removed;
        } else {
          /* nowhere to put it (off the grid): undo, keeping volume */
          sc.h = h;
          sc.pre = pre;
          pa.xa = x_exit < x_front ? x_exit : x_front;
          pa.xb = x_exit < x_front ? x_front : x_exit;
          cnt = for_cells(grid, &pa, 0, 0);
          sc.dh = cnt > 0 ? dc.removed / (cnt * dc.cell_area) : 0.0;
          for_cells(grid, &pa, spoil_cell, &sc);
        }
      }
    }
  }
  if (dug) *dug = total;
  return WTIM_OK;
}

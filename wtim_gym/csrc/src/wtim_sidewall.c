/* wtim_sidewall.c -- bulldozing on the two side faces of the wheel, eqs. (37-42).
 *
 * A face y = +-b/2 carries Bekker's passive plate pressure (38, 40) wherever it moves into the
 * soil (sgn(y) * vy_point > 0), with shear stress bounded by sigma_s tan(phi) (41) acting against
 * the in-plane sliding of the face.  The in-plane shear displacement is integrated from the
 * point's entry angle, as on the cylinder (tangential and radial components).  The region is
 * r - hf <= rs <= r, |theta| <= acos((r - hf)/rs) (42); within r - hg <= rs <= r the grouser area
 * ratio scales the pressure (40).
 *
 * Mobilisation: eq. (38) is the pressure at passive failure, reached only after the face has pushed
 * the soil sideways by some displacement; taken at once it makes Fy jump at vy = 0 (and at about
 * 1 deg of slip angle in a steady-state run).  The pressure is mobilised like shear stress, by the
 * Janosi form 1 - exp(-jc / K) of the face's compression displacement jc (the lateral analogue of
 * eq. 15, integrated from the point's entry angle), with the soil's shear modulus K.  Forces stay
 * continuous through vy = 0 and scale with slip angle, not with speed. */
#include "wtim_internal.h"

/* Face points are gathered in chunks of this many (only where the face compresses soil) and
 * processed stage by stage over arrays, so that the sqrt / acos / exp / division of different points
 * overlap and the call-free loops vectorise. */
#define FACE_CHUNK 48

typedef struct faceChunk_ {
  int m;
  double st[FACE_CHUNK], ct[FACE_CHUNK], th[FACE_CHUNK], rs[FACE_CHUNK], wq[FACE_CHUNK],
      fac[FACE_CHUNK];
} faceChunk;

/* The integrand at the chunk's points on the face ys (sinkage hf there); adds weight wq times
 * the force and torque. */
WTIM__HOT static void face_chunk(wtimCtx* c, double ys, double hf, faceChunk* P, double F[3],
                                 double M[3]) {
  const wtimSoil* s = c->soil;
  const double r = c->r, sg = ys > 0.0 ? 1.0 : -1.0;
  const double vx = c->v[0], vy = c->v[1], vz = c->v[2];
  const double wx = c->w[0], wy = c->w[1], wz = c->w[2];
  const double A = vz + wx * ys, B = vx - wz * ys;
  const double inv_om = 1.0 / c->omega, iK = 1.0 / s->K, d = r - hf;
  const double kp = c->kp, veps2 = c->opt->v_eps * c->opt->v_eps, tanphi = c->tanphi;
  const double p0 = 2.0 * s->c * kp, p1 = s->gamma * (c->up_z > 0.0 ? c->up_z : 0.0) * kp * kp;
  const int m = P->m;
  double te[FACE_CHUNK], cte[FACE_CHUNK], ste[FACE_CHUNK], sig[FACE_CHUNK], f[FACE_CHUNK],
      jt[FACE_CHUNK], jr[FACE_CHUNK], dF0[FACE_CHUNK], dF1[FACE_CHUNK], dF2[FACE_CHUNK];
  double Fx = F[0], Fy = F[1], Fz = F[2], Mx = M[0], My = M[1], Mz = M[2];
  int i, any = 0;
  for (i = 0; i < m; i++) {
    cte[i] = wtim__clamp(d / P->rs[i], -1.0, 1.0); /* this radius's entry angle te */
    ste[i] = sqrt(1.0 - cte[i] * cte[i]);
  }
  for (i = 0; i < m; i++) te[i] = wtim__acos(cte[i]);
  for (i = 0; i < m; i++) {
    const double th = P->th[i], st = P->st[i], ct = P->ct[i], rs = P->rs[i];
    /* compression displacement since entry, positive into the soil; mobilised pressure */
    const double jc = sg * (vy * (te[i] - th) + wz * rs * (ct - cte[i]) + wx * rs * (ste[i] - st)) *
                      inv_om;
    const double ramp = jc > 0.0 ? 1.0 - wtim__exp(-jc * iK) : 0.0;
    double depth = rs * ct + hf - r; /* eq. (39) */
    depth = depth > 0.0 ? depth : 0.0;
    sig[i] = ramp * P->fac[i] * (p0 + p1 * depth);
    /* in-plane shear displacements: tangential and radial */
    jt[i] = (A * (cte[i] - ct) - B * (ste[i] - st) + wy * rs * (te[i] - th)) * inv_om;
    jr[i] = (B * (ct - cte[i]) - A * (ste[i] - st)) * inv_om;
  }
  if (c->opt->shear_law == WTIM_LAW_WONG) {
    for (i = 0; i < m; i++) f[i] = wtim__wong(sqrt(jt[i] * jt[i] + jr[i] * jr[i]), s->Kr, s->Kw);
  } else {
    for (i = 0; i < m; i++) f[i] = 1.0 - wtim__exp(-sqrt(jt[i] * jt[i] + jr[i] * jr[i]) * iK);
  }
  /* the stresses' force on the wheel, per point (call-free: vectorises): the pressure pushes
   * the face back (-sg y); shear opposes the sliding along e_t' = (-cos, 0, -sin) and
   * e_r = (sin, 0, -cos); sig is 0 where the face does not compress soil */
  for (i = 0; i < m; i++) {
    const double st = P->st[i], ct = P->ct[i], rs = P->rs[i], w = P->wq[i];
    const double vjt = -A * st - B * ct + wy * rs, vjr = B * st - A * ct;
    const int pos = sig[i] > 0.0;
    const double tau0 = sig[i] * tanphi * f[i] / sqrt(vjt * vjt + vjr * vjr + veps2); /* (41) */
    const double tau = pos ? tau0 : 0.0, wp = pos ? w : 0.0;
    dF0[i] = wp * (-tau * (-vjt * ct + vjr * st));
    dF1[i] = wp * (-sg * sig[i]);
    dF2[i] = wp * (-tau * (-vjt * st - vjr * ct));
  }
  for (i = 0; i < m; i++) any |= sig[i] > 0.0;
  for (i = 0; i < m; i++) {
    const double px = P->rs[i] * P->st[i], pz = -P->rs[i] * P->ct[i];
    Fx += dF0[i];
    Fy += dF1[i];
    Fz += dF2[i];
    Mx += ys * dF2[i] - pz * dF1[i];
    My += pz * dF0[i] - px * dF2[i];
    Mz += px * dF1[i] - ys * dF0[i];
  }
  F[0] = Fx;
  F[1] = Fy;
  F[2] = Fz;
  M[0] = Mx;
  M[1] = My;
  M[2] = Mz;
  if (any) c->flags |= WTIM_FLAG_SIDEWALL;
  P->m = 0;
}

/* The face region (42) integrated as theta outer, rs inner: for each theta, rs runs from the
 * surface (r - hf)/cos(theta) to the rim r, and is split where the compression speed changes
 * sign (rs* = -vy / (wz sin + wx cos), exact: it is linear in rs) and at the grouser ring r - hg.
 * theta is split where those splits enter or leave the rs range, so every piece is smooth. */
WTIM__HOT static void face_integral(wtimCtx* c, double ys, double F[3], double M[3]) {
  const wtimOptions* o = c->opt;
  const double r = c->r, sg = ys > 0.0 ? 1.0 : -1.0;
  const double vy = c->v[1], wx = c->w[0], wz = c->w[2];
  double hf = c->hf0 - ys * c->tan_a, tmax, pts[12], ic_rs;
  int np = 2, k, i, i0, q, p;
  wtimRule rr, rt;
  faceChunk P;

  if (hf > c->hf_max) hf = c->hf_max;
  if (!(hf > 0.0)) return;
  /* quick exit: the face cannot compress soil anywhere, or only at speeds below 1e-6 of the
   * wheel's own (round-off of a multibody state; the mobilised pressure there is < 1e-5 of
   * its full value) */
  if (sg * vy + (fabs(wz) + fabs(wx)) * r <=
      1e-6 * (fabs(c->v[0]) + fabs(c->w[1]) * r) + 1e-12)
    return;

  tmax = wtim__acos((r - hf) / r);
  if (!(tmax > 0.0)) return;
  pts[0] = -tmax;
  pts[1] = tmax;
  {
    double roots[2];
    int m = wtim__sincos_roots(wz * r, wx * r, -vy, -tmax, tmax, roots); /* rs* = r */
    for (k = 0; k < m; k++) np = wtim__add_break(pts, np, roots[k]);
    if (wz != 0.0 && r - hf > 0.0) /* rs* = (r - hf)/cos: (r - hf)(wz tan + wx) = -vy */
      np = wtim__add_break(pts, np, wtim__atan_right(wz > 0.0 ? -vy / (r - hf) - wx
                                                               : vy / (r - hf) + wx, fabs(wz)));
    if (c->hg > 0.0 && hf > c->hg) {
      const double tg = wtim__acos((r - hf) / (r - c->hg));
      np = wtim__add_break(pts, np, -tg);
      np = wtim__add_break(pts, np, tg);
      m = wtim__sincos_roots(wz * (r - c->hg), wx * (r - c->hg), -vy, -tmax, tmax, roots);
      for (k = 0; k < m; k++) np = wtim__add_break(pts, np, roots[k]);
    }
  }
  {
    /* the face's in-plane sliding velocity vanishes at one point (the instantaneous centre of
     * the face's motion relative to the soil); the isotropic shear direction turns through 360
     * deg around it, so split theta and rs there */
    const double A = c->v[2] + c->w[0] * ys, B = c->v[0] - c->w[2] * ys, wy = c->w[1];
    const double hyp = hypot(A, B);
    ic_rs = -1.0;
    if (wy != 0.0 && hyp > 0.0) {
      const double sgn = wy > 0.0 ? 1.0 : -1.0;
      ic_rs = hyp / fabs(wy);
      /* atan2(sgn A, sgn B); for sgn B <= 0 it lies outside (-pi/2, pi/2), beyond +-tmax */
      if (sgn * B > 0.0) np = wtim__add_break(pts, np, wtim__atan_right(sgn * A, sgn * B));
    }
  }
  wtim__rule(WTIM_QUAD_GAUSS, o->n_rs, &rr);
  wtim__rule(o->quadrature, o->n_theta, &rt);
  P.m = 0;
  for (q = 0; q + 1 < np; q++) {
    const double d = pts[q + 1] - pts[q], hp = o->panels == 1 ? d : d / (double)o->panels;
    if (!(hp > 0.0)) continue;
    for (p = 0; p < o->panels; p++) {
      const double mid = pts[q] + (p + 0.5) * hp, half = 0.5 * hp;
      double sm, cm;
      wtim__sincos_small(mid, &sm, &cm); /* |mid| <= pi/2 */
      for (i0 = 0; i0 < rt.n; i0 += WTIM_MAX_QUAD) {
        /* a block of theta nodes: angles, sin/cos (angle addition from the piece midpoint,
         * |u| <= pi/2: the series) and the surface radius, over arrays (vectorises) */
        const int nblk = rt.n - i0 < WTIM_MAX_QUAD ? rt.n - i0 : WTIM_MAX_QUAD;
        double thb[WTIM_MAX_QUAD], wb[WTIM_MAX_QUAD], sb[WTIM_MAX_QUAD], cb[WTIM_MAX_QUAD],
            r0b[WTIM_MAX_QUAD];
        if (rt.kind == WTIM_QUAD_GAUSS) { /* branch-free: the rule's kind is tested once */
          for (i = 0; i < nblk; i++) {
            thb[i] = half * rt.gx[i0 + i];
            wb[i] = half * rt.gw[i0 + i];
          }
        } else {
          for (i = 0; i < nblk; i++) {
            thb[i] = half * wtim__rule_x(&rt, i0 + i);
            wb[i] = half * wtim__rule_w(&rt, i0 + i);
          }
        }
        for (i = 0; i < nblk; i++) {
          const double u = thb[i];
          double su, cu;
          wtim__sincos_series(u, &su, &cu);
          thb[i] = mid + u;
          sb[i] = sm * cu + cm * su;
          cb[i] = cm * cu - sm * su;
          r0b[i] = (r - hf) / cb[i];
        }
        for (i = 0; i < nblk; i++) {
          const double th = thb[i], wth = wb[i], st = sb[i], ct = cb[i];
          double rb[5];
          int nb = 2, b, a;
          rb[0] = r0b[i];
          rb[1] = r;
          if (!(rb[1] > rb[0])) continue;
          if (c->hg > 0.0) nb = wtim__add_break(rb, nb, r - c->hg);
          if (ic_rs > 0.0) nb = wtim__add_break(rb, nb, ic_rs);
          {
            const double den = wz * st + wx * ct;
            if (den != 0.0) nb = wtim__add_break(rb, nb, -vy / den);
          }
          for (b = 0; b + 1 < nb; b++) {
            const double rmid = 0.5 * (rb[b] + rb[b + 1]), rhalf = 0.5 * (rb[b + 1] - rb[b]);
            const double fac = (c->hg > 0.0 && rmid > r - c->hg) ? c->wheel->mu : 1.0;
            if (!(rhalf > 0.0) || fac == 0.0) continue;
            /* only where the face moves into the soil (eq. 37): the compression rate is linear in
             * rs and its zero -vy / den is a breakpoint, so the piece's midpoint decides */
            if (!(sg * (vy + (wz * st + wx * ct) * rmid) > 0.0)) continue;
            for (a = 0; a < rr.n; a++) {
              const double rs = rmid + rhalf * rr.gx[a];
              P.st[P.m] = st;
              P.ct[P.m] = ct;
              P.th[P.m] = th;
              P.rs[P.m] = rs;
              P.wq[P.m] = wth * rhalf * rr.gw[a] * rs; /* dA = rs dtheta drs */
              P.fac[P.m] = fac;
              if (++P.m == FACE_CHUNK) face_chunk(c, ys, hf, &P, F, M);
            }
          }
        }
      }
    }
  }
  if (P.m > 0) face_chunk(c, ys, hf, &P, F, M);
}

void wtim__sidewalls(wtimCtx* c, double F[3], double M[3]) {
  face_integral(c, 0.5 * c->b, F, M);
  face_integral(c, -0.5 * c->b, F, M);
}

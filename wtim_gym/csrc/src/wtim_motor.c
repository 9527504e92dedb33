/* wtim_motor.c -- the wheel motor model (wtim_motor.h): command law, limits, semi-implicit step. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wtim_internal.h"
#include "wtim_motor.h"

wtimStatus wtim_motor_check(const wtimMotor* m, wtimError* err) {
  struct { const char* name; double value, lo, hi; int lo_open, allow_inf; } f[] = {
      {"k_t", m ? m->k_t : 0, 0.0, INFINITY, 1, 0},
      {"R", m ? m->R : 0, 0.0, INFINITY, 1, 0},
      {"N", m ? m->N : 0, 0.0, INFINITY, 1, 0},
      {"eta", m ? m->eta : 0, 0.0, 1.0, 1, 0},
      {"v_max", m ? m->v_max : 0, 0.0, INFINITY, 1, 0},
      {"i_max", m ? m->i_max : 0, 0.0, INFINITY, 1, 1},
      {"viscous", m ? m->viscous : 0, 0.0, INFINITY, 0, 0},
      {"coulomb", m ? m->coulomb : 0, 0.0, INFINITY, 0, 0},
      {"omega_eps", m ? m->omega_eps : 0, 0.0, INFINITY, 1, 0},
      {"kp", m ? m->kp : 0, 0.0, INFINITY, 0, 0},
      {"ki", m ? m->ki : 0, 0.0, INFINITY, 0, 0},
      {"k_aw", m ? m->k_aw : 0, 0.0, 1.0, 0, 0},
      {"inertia", m ? m->inertia : 0, 0.0, INFINITY, 0, 0},
  };
  size_t k;
  if (!m) return wtim__fail(err, WTIM_ERR_NULL, "", "motor is NULL");
  for (k = 0; k < sizeof(f) / sizeof(f[0]); k++) {
    const double x = f[k].value;
    const int ok = (wtim__finite(x) || (f[k].allow_inf && x == INFINITY)) &&
                   (f[k].lo_open ? x > f[k].lo : x >= f[k].lo) && x <= f[k].hi;
    if (!ok) {
      char field[WTIM_FIELDLEN];
      snprintf(field, sizeof(field), "motor.%s", f[k].name);
      return wtim__fail(err, WTIM_ERR_MOTOR, field,
                        "motor.%s = %g is invalid: must be %s in %s%g, %g%s",
                        f[k].name, x, f[k].allow_inf ? "a number or +inf" : "finite",
                        f[k].lo_open ? "(" : "[", f[k].lo, f[k].hi,
                        f[k].hi == INFINITY && !f[k].allow_inf ? ")" : "]");
    }
  }
  if (m->feedforward != 0 && m->feedforward != 1)
    return wtim__fail(err, WTIM_ERR_MOTOR, "motor.feedforward", "motor.feedforward = %d is invalid: must be 0 or 1",
                      m->feedforward);
  return WTIM_OK;
}

/* The motor's operating point at wheel speed w: what the law, the limits and the outputs all
 * start from (one derivation, so the three halves of a step see the same numbers). */
typedef struct {
  double wm;        /* motor speed N w [rad/s] */
  double emf;       /* back-EMF k_t wm [V] */
  double lo, hi;    /* the current limit's voltage window emf -/+ R i_max [V] (inf stays inf) */
  double coul;      /* Coulomb friction on the shaft, smoothed over omega_eps [N m] */
  double visc;      /* viscous friction on the shaft [N m] */
} OperatingPoint;

static OperatingPoint operating_point(const wtimMotor* m, double w) {
  OperatingPoint p;
  const double IR = m->i_max * m->R;
  p.wm = w * m->N;
  p.emf = m->k_t * p.wm;
  p.lo = p.emf - IR;
  p.hi = p.emf + IR;
  p.coul = m->coulomb > 0.0 ? m->coulomb * fmax(-1.0, fmin(1.0, p.wm / m->omega_eps)) : 0.0;
  p.visc = m->viscous * p.wm;
  return p;
}

void wtim_motor_law(const wtimMotor* m, const wtimMotorState* s, wtimMotorMode mode, double cmd,
                    double w, wtimMotorDemand* out) {
  const double kt = m->k_t, R = m->R, N = m->N, eta = m->eta;
  const OperatingPoint p = operating_point(m, w);
  const double wm = p.wm, emf = p.emf, coul = p.coul, visc = p.visc;
  double vreq, err = 0.0, dvdw;
  if (mode == WTIM_MOTOR_SPEED) {
    err = cmd - w;
    vreq = m->kp * err + s->integrator + (m->feedforward != 0 ? kt * N * cmd : 0.0);
    dvdw = -m->kp;
  } else if (mode == WTIM_MOTOR_TORQUE) {
    /* desired shaft torque through the gearbox in the direction of power flow */
    const double gain = cmd * w >= 0.0 ? N * eta : N / eta;
    const double ts = cmd / gain + coul + visc;
    vreq = ts * R / kt + emf;
    dvdw = kt * N + m->viscous * N * R / kt; /* holds the torque: d tau_u / dw = 0 */
  } else if (mode == WTIM_MOTOR_CURRENT) {
    vreq = cmd * R + emf;
    dvdw = kt * N; /* holds the current */
  } else {
    vreq = cmd;
    dvdw = 0.0;
  }
  {
    const double iu = (vreq - emf) / R;
    const double tsu = kt * iu - coul - visc;
    const double gain = tsu * wm >= 0.0 ? N * eta : N / eta;
    const double D = -gain * (kt * (dvdw - kt * N) / R - m->viscous * N);
    out->torque = tsu * gain;
    out->slope = D > 0.0 ? D : 0.0;
    out->gain = gain;
  }
  out->v_request = vreq;
  out->error = err;
  out->limited = 0;
}

void wtim_motor_demand(const wtimMotor* m, const wtimMotorState* s, wtimMotorMode mode,
                       double cmd, double w, wtimMotorDemand* out) {
  wtim_motor_law(m, s, mode, cmd, w, out);
  if (m->inertia > 0.0) {
    const double kt = m->k_t, R = m->R, N = m->N, eta = m->eta;
    const OperatingPoint p = operating_point(m, w);
    const double wm = p.wm, emf = p.emf, lo = p.lo, hi = p.hi, coul = p.coul, visc = p.visc;
    const double tsu = kt * (out->v_request - emf) / R - coul - visc;
    const double gain = tsu * wm >= 0.0 ? N * eta : N / eta;
    /* a command beyond the limits: the implicit steps integrate the torque the motor can give
     * at this speed, with that torque's own slope against spin (the current limit's: friction
     * only; the supply voltage's: back-EMF), not the command law's */
    const double vtop = fmin(hi, m->v_max), vbot = fmax(lo, -m->v_max);
    const double t_hi = gain * (kt * (vtop - emf) / R - coul - visc);
    const double t_lo = gain * (kt * (vbot - emf) / R - coul - visc);
    out->gain = gain;
    if (out->torque > t_hi || out->torque < t_lo) {
      const int top = out->torque > t_hi;
      const int by_voltage = top ? m->v_max < hi : -m->v_max > lo;
      out->torque = top ? t_hi : t_lo;
      out->slope = gain * N * (m->viscous + (by_voltage ? kt * kt / R : 0.0));
      out->limited = top ? 1 : -1;
    }
  }
}

double wtim_motor_apply(const wtimMotor* m, wtimMotorState* s, wtimMotorMode mode, double w,
                        double dt, const wtimMotorDemand* d, double tau) {
  const double kt = m->k_t, R = m->R, N = m->N, eta = m->eta;
  const OperatingPoint p = operating_point(m, w);
  const double wm = p.wm, emf = p.emf, lo = p.lo, hi = p.hi, coul = p.coul, visc = p.visc;
  double v = d->v_request, vreq, i, ts;
  if (m->inertia > 0.0) v = emf + R * ((tau / d->gain + coul + visc) / kt);
  {
    const double vpre = v; /* the loop's output (semi-implicit) before the limits */
    v = fmax(v, lo);
    v = fmin(v, hi);
    v = fmax(v, -m->v_max);
    v = fmin(v, m->v_max);
    s->saturated = v != vpre || d->limited ? 1.0 : 0.0;
    /* anti-windup tracks the limits only: the semi-implicit step's own lowering of the voltage
     * below the law's is not saturation (it pulled the integrator back every step and made
     * MER's speed loop sluggish: 0.1-0.2 of a 0.385 rad/s command) */
    vreq = vpre;
  }
  i = (v - emf) / R;
  ts = kt * i - coul - visc;
  s->voltage = v;
  s->current = i;
  s->power = v * i;
  s->omega_motor = wm;
  s->torque = ts * (ts * wm >= 0.0 ? N * eta : N / eta);
  /* a motor held at a limit by the command law does not integrate the error that drives it
   * further into that limit (conditional integration: back-calculation from the limited voltage
   * would see no saturation, and the integrator wound up: 8 % overshoot) */
  if (mode == WTIM_MOTOR_SPEED && !(d->limited * d->error > 0.0))
    s->integrator += m->ki * dt * d->error + m->k_aw * (v - vreq);
  if (s->power >= 0.0)
    s->energy_drawn += s->power * dt;
  else
    s->energy_returned += s->power * dt;
  return s->torque;
}

wtimStatus wtim_motor_step(const wtimMotor* m, wtimMotorState* s, wtimMotorMode mode, double cmd,
                           double w, double dt, double tau_ext, double* torque_out,
                           wtimError* err) {
  wtimStatus st;
  wtimMotorDemand d;
  double tau;
  if (!s) return wtim__fail(err, WTIM_ERR_NULL, "", "state is NULL");
  if ((st = wtim_motor_check(m, err)) != WTIM_OK) return st;
  if (mode < WTIM_MOTOR_SPEED || mode > WTIM_MOTOR_VOLTAGE)
    return wtim__fail(err, WTIM_ERR_STATE, "mode", "mode = %d is invalid: must be in [0, 3]", (int)mode);
  if (!wtim__finite(cmd) || !wtim__finite(w) || !wtim__finite(tau_ext))
    return wtim__fail(err, WTIM_ERR_STATE, "",
                      "cmd = %g, w = %g, tau_ext = %g are invalid: must be finite", cmd, w,
                      tau_ext);
  if (!(dt > 0.0) || !wtim__finite(dt))
    return wtim__fail(err, WTIM_ERR_STATE, "dt", "dt = %g is invalid: must be finite and > 0", dt);
  wtim_motor_demand(m, s, mode, cmd, w, &d);
  tau = d.torque;
  if (m->inertia > 0.0) {
    /* backward Euler on the wheel: J dw = dt (tau_u - D dw + tau_ext) */
    const double dw = dt * (d.torque + tau_ext) / (m->inertia + dt * d.slope);
    tau = d.torque - d.slope * dw;
  }
  tau = wtim_motor_apply(m, s, mode, w, dt, &d, tau);
  if (torque_out) *torque_out = tau;
  return WTIM_OK;
}

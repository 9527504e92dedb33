/*
 * wtim_motor.h -- a wheel's DC motor, gearbox and drive loop: the motor model of libwtim.
 *
 * One motor drives one wheel through a gearbox.  Quasi-static electrics (the inductance's time
 * constant, 0.1-2 ms for wheel motors, is below the physics step), so per step
 *
 *   V = R I + k_t omega_m,   omega_m = N w                       (k_e = k_t in SI)
 *   tau_s = k_t I - viscous omega_m - coulomb sat(omega_m / omega_eps)      motor shaft torque
 *   tau_w = N eta tau_s  when the motor drives (tau_s omega_m >= 0, stall included),
 *           N tau_s / eta when the wheel back-drives it                     wheel torque
 *   P = V I                                        electrical power drawn (< 0: returned)
 *
 * with the limits |V| <= v_max and, where the supply allows, |I| <= i_max (the driver keeps V in
 * [k_t omega_m - R i_max, k_t omega_m + R i_max]; an over-sped wheel whose back-EMF leaves that
 * window empty holds V at the bound nearest the back-EMF, and the current exceeds i_max).
 *
 * Commands (wtimMotorMode): a wheel speed through a PI loop on wheel speed (with back-EMF
 * feed-forward and anti-windup), a wheel torque, a motor current, or an open-loop voltage.
 *
 * Coupling with the wheel.  With inertia > 0 the motor is stepped semi-implicitly (backward
 * Euler on the command law's torque slope against wheel speed), so a stiff speed loop on a light
 * wheel stays stable at any step: the wheel speed change over the step is
 *   dw = dt (tau_u + tau_ext) / (J + dt D)
 * with tau_u the command law's wheel torque at the step's start and D = -d tau_u / d w >= 0.
 * wtim_motor_step does that for a wheel driven against a given external torque.  A caller with
 * its own implicit solve (the soil's slope too, or a suspension) splits the step in two:
 * wtim_motor_demand (the law and its slope), its solve, then wtim_motor_apply (the voltage that
 * gives the solved torque, the limits, the outputs and the integrator).  With inertia = 0 the
 * motor is explicit: the voltage is the command law's, limited.
 *
 * Units are SI; speeds and torques are wheel-side unless named motor (omega_m, tau_s).  Positive
 * wheel speed and torque are about the wheel's axle in the same sense.
 *
 * Threading: no global or static mutable state, no allocation; reentrant.
 */
#ifndef WTIM_MOTOR_H_
#define WTIM_MOTOR_H_

#include "wtim.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum wtimMotorMode_ {         /* what the command of a step is                         */
  WTIM_MOTOR_SPEED   = 0,             /* wheel speed [rad/s] through the PI loop               */
  WTIM_MOTOR_TORQUE  = 1,             /* wheel torque [N m], delivered unless a limit binds    */
  WTIM_MOTOR_CURRENT = 2,             /* motor current [A]                                     */
  WTIM_MOTOR_VOLTAGE = 3              /* terminal voltage [V], open loop (current-limited)     */
} wtimMotorMode;

typedef struct wtimMotor_ {           /* one motor, its gearbox and its drive       unit  range  */
  double k_t;                         /* torque constant = back-EMF constant  N m/A  > 0       */
  double R;                           /* winding (terminal) resistance        ohm    > 0       */
  double N;                           /* gear ratio, motor turns per wheel turn -    > 0       */
  double eta;                         /* gearbox efficiency, on torque in the
                                         direction of power flow              -      (0, 1]    */
  double v_max;                       /* supply (bus) voltage limit           V      > 0       */
  double i_max;                       /* driver current limit; +inf: none     A      > 0       */
  double viscous;                     /* motor-side viscous friction          N m s/rad >= 0   */
  double coulomb;                     /* motor-side Coulomb friction          N m    >= 0      */
  double omega_eps;                   /* motor speed over which the Coulomb
                                         sign is smoothed linearly            rad/s  > 0       */
  double kp;                          /* speed loop: volts per wheel rad/s    V s/rad >= 0     */
  double ki;                          /* speed loop: volts per wheel rad      V/rad  >= 0      */
  double k_aw;                        /* speed loop: tracking anti-windup, the integrator moves
                                         by k_aw (V_applied - V_loop)         -      [0, 1]    */
  int    feedforward;                 /* speed loop: 1 adds k_t N cmd [V], 0 not   0 or 1      */
  double inertia;                     /* the wheel's inertia about its axle with the reflected
                                         rotor inertia J_r N^2; 0: explicit   kg m^2 >= 0      */
} wtimMotor;

typedef struct wtimMotorState_ {      /* state and last step's outputs              unit       */
  double integrator;                  /* PI integrator (speed mode)            V               */
  double torque;                      /* wheel torque from the motor, on the wheel  N m        */
  double current;                     /* motor current                         A               */
  double voltage;                     /* terminal voltage                      V               */
  double power;                       /* electrical power V I; < 0: returned   W               */
  double omega_motor;                 /* motor shaft speed N w                 rad/s           */
  double saturated;                   /* 1 if a voltage or current limit bound, else 0         */
  double energy_drawn;                /* sum of max(P, 0) dt since the state was zeroed   J    */
  double energy_returned;             /* sum of min(P, 0) dt (<= 0)                      J     */
} wtimMotorState;                     /* all zero: a motor at rest with an empty integrator    */

typedef struct wtimMotorDemand_ {     /* the command law at the step's start        unit       */
  double v_request;                   /* the law's voltage before the limits   V               */
  double error;                       /* speed error cmd - w (speed mode; else 0)  rad/s       */
  double torque;                      /* tau_u: the law's wheel torque at w; with inertia > 0
                                         bounded by what the limits allow     N m              */
  double slope;                       /* D = -d tau_u / d w >= 0               N m s/rad       */
  double gain;                        /* tau_w / tau_s of tau_u's power flow: N eta or N / eta */
  int    limited;                     /* with inertia > 0: +1 (-1) when the law asked for more
                                         (less) than the limits allow, else 0                  */
} wtimMotorDemand;

/* Check every field; WTIM_ERR_MOTOR with a message naming the field and its range. */
wtimStatus wtim_motor_check(const wtimMotor* motor, wtimError* err);

/* One step of dt [s] at wheel speed w [rad/s] against the external wheel torque tau_ext [N m]
 * (the soil's, say; used by the implicit step only, inertia > 0).  Writes the outputs into
 * state, moves its integrator and energies, and returns WTIM_OK; *torque_out (may be NULL): the
 * motor's wheel torque.  WTIM_ERR_MOTOR for an invalid motor, WTIM_ERR_STATE for a mode outside
 * wtimMotorMode or a non-finite cmd, w, tau_ext, or dt <= 0; state is then unchanged. */
wtimStatus wtim_motor_step(const wtimMotor* motor, wtimMotorState* state, wtimMotorMode mode,
                           double cmd, double w, double dt, double tau_ext, double* torque_out,
                           wtimError* err);

/* The two halves of wtim_motor_step for a caller with its own implicit solve.  Unchecked: the
 * motor passed wtim_motor_check, mode is a wtimMotorMode, the numbers are finite, dt > 0.
 * wtim_motor_law: the command law alone at wheel speed w, before any limit (limited = 0).
 * wtim_motor_demand: the law, and with inertia > 0 its torque bounded by what the limits allow
 * at w, with that bound's own slope (the current limit's: friction only; the supply voltage's:
 * back-EMF).  Both read state and do not write it.
 * wtim_motor_apply: with inertia > 0, the voltage that gives the wheel torque tau [N m] the
 * solve settled on, then the limits, outputs, integrator and energies; returns the wheel
 * torque.  With inertia = 0 the law's voltage is applied and tau is not used. */
void wtim_motor_law(const wtimMotor* motor, const wtimMotorState* state, wtimMotorMode mode,
                    double cmd, double w, wtimMotorDemand* out);
void wtim_motor_demand(const wtimMotor* motor, const wtimMotorState* state, wtimMotorMode mode,
                       double cmd, double w, wtimMotorDemand* out);
double wtim_motor_apply(const wtimMotor* motor, wtimMotorState* state, wtimMotorMode mode,
                        double w, double dt, const wtimMotorDemand* demand, double tau);

#ifdef __cplusplus
}
#endif

#endif /* WTIM_MOTOR_H_ */

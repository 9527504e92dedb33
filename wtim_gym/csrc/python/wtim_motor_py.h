/* wtim_motor_py.h -- the MotorModel type of _wtim_sim: libwtim's motor model (wtim_motor.h)
 * for Python, a thin binding.  The Coupler takes its motors from a MotorModel. */
#ifndef WTIM_MOTOR_PY_H_
#define WTIM_MOTOR_PY_H_

#include <Python.h>

#include "wtim_motor.h"

extern PyTypeObject MotorModelType;

/* The motors of a MotorModel (borrowed; valid while obj lives) and their number, or NULL with a
 * TypeError when obj is not a MotorModel. */
const wtimMotor* motor_model_motors(PyObject* obj, int* n);

/* Add MotorModel, MOTOR_PARAM_FIELDS and MOTOR_STATE_FIELDS to the module; 0 or -1. */
int motor_model_add(PyObject* module);

#endif /* WTIM_MOTOR_PY_H_ */

/* wtim_motor_py.c -- MotorModel: libwtim's motor model (wtim_motor.h) for Python.
 *
 * MotorModel(params) takes a sequence of mappings, one per motor, whose keys are the fields of
 * wtimMotor (MOTOR_PARAM_FIELDS), checks them with wtim_motor_check and keeps them packed.
 * step(mode, cmd, w, dt, tau_ext, state) steps every motor once with wtim_motor_step; state is a
 * writable C-contiguous float64 (n, 9) array whose rows are wtimMotorState (MOTOR_STATE_FIELDS).
 * No physics here: the model is libwtim's. */
#include "wtim_motor_py.h"

#include <stddef.h>
#include <string.h>

#include "wtim_format_error.h"

typedef struct {
  PyObject_HEAD
  int n;
  wtimMotor* motors;
} MotorModel;

/* wtimMotor's fields by name: the mapping keys MotorModel reads */
static const struct { const char* name; size_t offset; int is_int; } PARAM_FIELDS[] = {
    {"k_t", offsetof(wtimMotor, k_t), 0},
    {"R", offsetof(wtimMotor, R), 0},
    {"N", offsetof(wtimMotor, N), 0},
    {"eta", offsetof(wtimMotor, eta), 0},
    {"v_max", offsetof(wtimMotor, v_max), 0},
    {"i_max", offsetof(wtimMotor, i_max), 0},
    {"viscous", offsetof(wtimMotor, viscous), 0},
    {"coulomb", offsetof(wtimMotor, coulomb), 0},
    {"omega_eps", offsetof(wtimMotor, omega_eps), 0},
    {"kp", offsetof(wtimMotor, kp), 0},
    {"ki", offsetof(wtimMotor, ki), 0},
    {"k_aw", offsetof(wtimMotor, k_aw), 0},
    {"feedforward", offsetof(wtimMotor, feedforward), 1},
    {"inertia", offsetof(wtimMotor, inertia), 0},
};
#define N_PARAM_FIELDS ((int)(sizeof(PARAM_FIELDS) / sizeof(PARAM_FIELDS[0])))

static const char* STATE_FIELDS[] = {"integrator", "torque", "current", "voltage", "power",
                                     "omega_motor", "saturated", "energy_drawn",
                                     "energy_returned"};
#define N_STATE_FIELDS ((int)(sizeof(STATE_FIELDS) / sizeof(STATE_FIELDS[0])))
_Static_assert(sizeof(wtimMotorState) == N_STATE_FIELDS * sizeof(double),
               "wtimMotorState is a row of doubles");

static int parse_motor(PyObject* map, int k, wtimMotor* m) {
  int f;
  wtimError err;
  if (!PyMapping_Check(map)) {
    PyErr_Format(PyExc_TypeError, "params[%d] must be a mapping of wtimMotor fields", k);
    return -1;
  }
  memset(m, 0, sizeof(*m));
  for (f = 0; f < N_PARAM_FIELDS; f++) {
    PyObject* v = PyMapping_GetItemString(map, PARAM_FIELDS[f].name);
    char* at = (char*)m + PARAM_FIELDS[f].offset;
    if (!v) {
      PyErr_Clear();
      PyErr_Format(PyExc_ValueError, "params[%d] has no field '%s'", k, PARAM_FIELDS[f].name);
      return -1;
    }
    if (PARAM_FIELDS[f].is_int) {
      const long x = PyLong_AsLong(v);
      Py_DECREF(v);
      if (x == -1 && PyErr_Occurred()) return -1;
      *(int*)at = x == 0 ? 0 : (x == 1 ? 1 : 2); /* 2: rejected below, by name */
    } else {
      const double x = PyFloat_AsDouble(v);
      Py_DECREF(v);
      if (x == -1.0 && PyErr_Occurred()) return -1;
      *(double*)at = x;
    }
  }
  if (wtim_motor_check(m, &err) != WTIM_OK) {
    format_error(PyExc_ValueError, "params[%d]: %s", k, err.msg);
    return -1;
  }
  return 0;
}

static int motor_model_init(MotorModel* self, PyObject* args, PyObject* kwds) {
  static char* kwlist[] = {"params", NULL};
  PyObject *seq, *fast;
  int k, n;
  wtimMotor* motors;
  if (!PyArg_ParseTupleAndKeywords(args, kwds, "O", kwlist, &seq)) return -1;
  fast = PySequence_Fast(seq, "params must be a sequence of mappings");
  if (!fast) return -1;
  n = (int)PySequence_Fast_GET_SIZE(fast);
  if (n < 1) {
    Py_DECREF(fast);
    PyErr_SetString(PyExc_ValueError, "params must hold at least one motor");
    return -1;
  }
  motors = PyMem_Calloc((size_t)n, sizeof(wtimMotor));
  if (!motors) {
    Py_DECREF(fast);
    PyErr_NoMemory();
    return -1;
  }
  for (k = 0; k < n; k++)
    if (parse_motor(PySequence_Fast_GET_ITEM(fast, k), k, motors + k) < 0) {
      Py_DECREF(fast);
      PyMem_Free(motors);
      return -1;
    }
  Py_DECREF(fast);
  PyMem_Free(self->motors);
  self->motors = motors;
  self->n = n;
  return 0;
}

static void motor_model_dealloc(MotorModel* self) {
  PyMem_Free(self->motors);
  Py_TYPE(self)->tp_free((PyObject*)self);
}

/* A C-contiguous float64 buffer of `count` items (writable if asked), or -1 naming `what`. */
static int get_doubles(PyObject* obj, Py_buffer* view, Py_ssize_t count, int writable,
                       const char* what) {
  const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(obj, view, flags) < 0) {
    PyErr_Clear();
    PyErr_Format(PyExc_ValueError, "%s must be a %sC-contiguous float64 array", what,
                 writable ? "writable " : "");
    return -1;
  }
  if (!view->format || strcmp(view->format, "d") != 0 ||
      view->len != count * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "%s must be float64 with %zd values", what, count);
    PyBuffer_Release(view);
    return -1;
  }
  return 0;
}

PyDoc_STRVAR(motor_model_step_doc,
             "step(mode, cmd, w, dt, tau_ext, state)\n\n"
             "Step every motor once (wtim_motor_step).  mode: 0 speed, 1 torque, 2 current,\n"
             "3 voltage; cmd, w [rad/s], tau_ext [N m]: float64 arrays of shape (n,); dt [s] > 0;\n"
             "state: writable C-contiguous float64 (n, 9), rows as MOTOR_STATE_FIELDS, updated\n"
             "in place.  Every input is checked before any motor steps: on a ValueError (which\n"
             "names the motor and the value) state is unchanged.");

static PyObject* motor_model_step(MotorModel* self, PyObject* args) {
  int mode, k;
  double dt;
  PyObject *co, *wo, *to, *so;
  Py_buffer cb, wb, tb, sb;
  const double *cmd, *w, *tex;
  wtimMotorState *st, *next;
  wtimError err;
  PyObject* ret = NULL;
  if (!PyArg_ParseTuple(args, "iOOdOO", &mode, &co, &wo, &dt, &to, &so)) return NULL;
  if (get_doubles(co, &cb, self->n, 0, "cmd") < 0) return NULL;
  if (get_doubles(wo, &wb, self->n, 0, "w") < 0) goto release_c;
  if (get_doubles(to, &tb, self->n, 0, "tau_ext") < 0) goto release_w;
  if (get_doubles(so, &sb, (Py_ssize_t)self->n * N_STATE_FIELDS, 1, "state") < 0) goto release_t;
  cmd = cb.buf;
  w = wb.buf;
  tex = tb.buf;
  st = sb.buf;
  /* step copies of the states, and write them back only when every motor stepped: a refused
   * step leaves the whole state unchanged */
  next = PyMem_Malloc(sizeof(wtimMotorState) * (size_t)self->n);
  if (!next) {
    PyErr_NoMemory();
    goto release_s;
  }
  memcpy(next, st, sizeof(wtimMotorState) * (size_t)self->n);
  for (k = 0; k < self->n; k++)
    if (wtim_motor_step(self->motors + k, next + k, (wtimMotorMode)mode, cmd[k], w[k], dt, tex[k],
                        NULL, &err) != WTIM_OK) {
      format_error(PyExc_ValueError, "motor %d: %s", k, err.msg);
      goto release_next;
    }
  memcpy(st, next, sizeof(wtimMotorState) * (size_t)self->n);
  ret = Py_NewRef(Py_None);
release_next:
  PyMem_Free(next);
release_s:
  PyBuffer_Release(&sb);
release_t:
  PyBuffer_Release(&tb);
release_w:
  PyBuffer_Release(&wb);
release_c:
  PyBuffer_Release(&cb);
  return ret;
}

static PyObject* motor_model_get_n(MotorModel* self, void* unused) {
  return PyLong_FromLong(self->n);
}

static PyMethodDef motor_model_methods[] = {
    {"step", (PyCFunction)motor_model_step, METH_VARARGS, motor_model_step_doc},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef motor_model_getset[] = {
    {"n", (getter)motor_model_get_n, NULL, "number of motors", NULL}, {NULL}};

PyDoc_STRVAR(motor_model_doc,
             "MotorModel(params)\n\n"
             "libwtim's wheel motor model (wtim_motor.h) for n motors.  params: a sequence of n\n"
             "mappings with the keys MOTOR_PARAM_FIELDS (k_t [N m/A], R [ohm], N [-], eta [-],\n"
             "v_max [V], i_max [A, inf allowed], viscous [N m s/rad], coulomb [N m],\n"
             "omega_eps [rad/s], kp [V s/rad], ki [V/rad], k_aw [-], feedforward (0/1),\n"
             "inertia [kg m^2, 0: explicit]); a ValueError names the motor, the field and its\n"
             "valid range.");

PyTypeObject MotorModelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "wtim_gym._wtim_sim.MotorModel",
    .tp_basicsize = sizeof(MotorModel),
    .tp_dealloc = (destructor)motor_model_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = motor_model_doc,
    .tp_methods = motor_model_methods,
    .tp_getset = motor_model_getset,
    .tp_init = (initproc)motor_model_init,
    .tp_new = PyType_GenericNew,
};

const wtimMotor* motor_model_motors(PyObject* obj, int* n) {
  if (!PyObject_TypeCheck(obj, &MotorModelType) || !((MotorModel*)obj)->motors) {
    PyErr_SetString(PyExc_TypeError, "motors must be an initialised MotorModel");
    return NULL;
  }
  *n = ((MotorModel*)obj)->n;
  return ((MotorModel*)obj)->motors;
}

int motor_model_add(PyObject* module) {
  PyObject *pf, *sf;
  int k;
  if (PyType_Ready(&MotorModelType) < 0) return -1;
  pf = PyTuple_New(N_PARAM_FIELDS);
  sf = PyTuple_New(N_STATE_FIELDS);
  if (!pf || !sf) goto fail;
  for (k = 0; k < N_PARAM_FIELDS; k++) {
    PyObject* s = PyUnicode_FromString(PARAM_FIELDS[k].name);
    if (!s) goto fail;
    PyTuple_SET_ITEM(pf, k, s);
  }
  for (k = 0; k < N_STATE_FIELDS; k++) {
    PyObject* s = PyUnicode_FromString(STATE_FIELDS[k]);
    if (!s) goto fail;
    PyTuple_SET_ITEM(sf, k, s);
  }
  if (PyModule_AddObjectRef(module, "MotorModel", (PyObject*)&MotorModelType) < 0 ||
      PyModule_AddObjectRef(module, "MOTOR_PARAM_FIELDS", pf) < 0 ||
      PyModule_AddObjectRef(module, "MOTOR_STATE_FIELDS", sf) < 0)
    goto fail;
  Py_DECREF(pf);
  Py_DECREF(sf);
  return 0;
fail:
  Py_XDECREF(pf);
  Py_XDECREF(sf);
  return -1;
}

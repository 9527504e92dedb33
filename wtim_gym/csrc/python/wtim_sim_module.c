/* wtim_sim_module.c -- `wtim_gym._wtim_sim`: the per-physics-step hot path of the simulation.
 *
 * One Coupler object per rover holds the wheels' parameters, the terrain grid (numpy arrays shared
 * with wtim_gym.sim.terrain, modified in place) and preallocated buffers.  `compute` takes the
 * raw list PyBullet's getLinkStates returns and gives back tuples ready for applyExternalForce;
 * `deform` updates ruts and digging; `belly` gives the soil's pressure on the chassis.  Parsing
 * Python tuples in C and returning tuples avoids small-array numpy work, which costs more than
 * Bullet's own step (docs/simulation.md). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_20_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <string.h>

#include "wtim.h"
#include "wtim_motor.h"
#include "wtim_motor_py.h"
#include "wtim_bullet.h"
#include "wtim_format_error.h"

/* rates per wheel in the articulated suspension's coupled step (mobility_step): travel along
 * x2, speed along the normal, spin about the axle, joint speed, lateral speed along y2 */
#define MOB_NC 5
#define MOB_PASSES 3

typedef struct {
  PyObject_HEAD int n;                /* wheels */
  int nsoil;
  wtimSoil* soils;
  wtimWheel* wheels;
  wtimOptions opt;
  wtimSoilMemory mem;
  PyArrayObject* heights;             /* (ny, nx) float64, writable */
  PyArrayObject* heights0;            /* (ny, nx) float64 */
  PyArrayObject* soil_map;            /* (ny, nx) int32 or NULL */
  PyArrayObject* preload;             /* (ny, nx) float64, writable, or NULL: no compaction
                                         memory (wtimState.preload, wtim_grid_deform_parts) */
  wtimGrid grid;
  double* buf;                        /* pos, axle, v, w, force, torque: 6 * 3n doubles */
  int* soil_idx;
  wtimResult* res;
  double* damping;                    /* (n,) normal damping coefficient [N s/m]   */
  wtimState* planar;                  /* (n,) planar Sigma2 state of each wheel (drive's Ds)  */
  wtimState* state;                   /* (n,) Sigma2 state of each wheel (last compute)       */
  double* r02;                        /* (n, 9) Sigma2 -> world rotation, row-major            */
  int* planar_ok;                     /* (n,) 1 where planar[i] is valid (in contact)         */
  double* x2w;                        /* (n, 4) x2 axis in the world, soil force along it [N] */
  double* nrm;                        /* (n, 3) ground normal under each wheel (last compute) */
  double* tr;                         /* (n, 4) translation: mass share [kg], last v.x2 [m/s],
                                         last applied force.x2 [N], valid flag               */
  double* corr;                       /* (n, 6) world force and torque corrections [N, N m]   */
  double* trn;                        /* (n, 3) along the ground normal: last v.N [m/s], last
                                         applied force.N [N], valid flag (vertical step)     */
  double* anchor;                     /* (n, 3) where each wheel last stamped its rut, valid  */
  double* scratch;                    /* (n, 12 + ...) per-deform sub-arrays                   */
  wtimResult* res_sub;                /* (n,) results of the wheels stamping this step        */
  int* idx_sub;                       /* (n,) their wheel indices                             */
  double* damp_ref;                   /* (n,) sinkage at which it is fully on [m] */
  double gravity;                     /* magnitude of gravity [m/s^2]: the implicit steps'
                                         first estimate of the other forces and their bound  */
  /* slip-sinkage relaxation (set_slip_sinkage): the s in Ding's exponent n = n0 + n1 |s|
   * (n0 + n2 |s| when skidding, wtim_soil_exponent) is a
   * per-wheel state that follows the (signed) kinematic slip over a travel of sn_len wheel
   * radii; updated once per compute()/compute_rigid(), i.e. once per physics step */
  double sn_len;                      /* relaxation length [wheel radii]; 0: instantaneous   */
  double sn_dt;                       /* the last drive()'s dt [s] (0 before the first)      */
  double* sn;                         /* (n,) the relaxed (signed) slip of each wheel        */
  wtimSoil* wsoil;                    /* (n,) each wheel's soil with n the exponent at sn
                                         (n0 + n1 |sn|, or n0 + n2 |sn| skidding), n1 = 0 */
  /* articulated suspension (set_mobility): the coupled implicit step of all wheels at once */
  double* mob;                        /* (2n, 2n) mobility of the wheel centres along x2, N  */
  double* mob_pre;                    /* (n, 2) motor torque from mobility_step, valid flag  */
  double* mob_hist;                   /* (n, 4) last v.x2, v.N [m/s], applied force.x2, .N   */
  double* mob_work;                   /* (2n, 2n + 1) system, (n, 8) per-wheel slopes        */
  int mob_have_hist;
  int have_state;
  /* rigid chassis (set_rigid): each wheel's centre and axle in the base's inertial frame and
   * its joint's index in drive()'s joint states, for compute_rigid */
  double* rigid;                      /* (n, 6) centre offset from the base's COM [m], axle   */
  int* rigid_joint;                   /* (n,) index of the wheel's joint state                 */
  /* belly */
  int nb;
  double* belly_local;                /* (nb, 3) points in the base frame */
  double* belly_area;                 /* (nb,) */
  double* belly_buf;                  /* pos, vel, force: 9 nb */
  double* belly_work;                 /* (nb, WTIM_PLATE_WORK) the implicit step's work       */
  double* belly_shear;                /* (nb, 3) the soil's shear displacement under each
                                         point [m], world frame (the implicit step's state)  */
  double belly_width, belly_damping;
  double belly_shear_time;            /* relaxation time of the soil's shear damper [s]       */
  int belly_implicit;                 /* belly_inertia is set: belly(..., dt) steps implicitly */
  double belly_inertia[36];           /* spatial inertia of the rover about the base's COM, in
                                         the base's inertial frame [[m I, -m[c]x], [m[c]x, I]] */
  double belly_com[3];                /* the rover's centre of mass from the base's COM [m],
                                         base frame (gravity's lever arm)                    */
  int belly_fresh;                    /* belly_buf's forces are this step's (belly() since the
                                         last compute()): drive()'s lumped mode adds them   */
  /* motors (one per driven wheel): libwtim's motor model (wtim_motor.h) */
  int nm;
  wtimMotor* motors;                  /* (nm,) parameters, NULL until set_motors             */
  int* motor_wheel;                   /* (nm,) index of each motor's wheel, compute()'s order */
  wtimMotorState* ms;                 /* (nm,) state and outputs                               */
  double* ms_synced;                  /* (nm, 2) energy drawn, returned at the last
                                         motor_sync [J]                                      */
  /* physics steps inside PyBullet (bullet_attach, bullet_run; wtim_bullet.h) */
  wtimBulletApi* bullet;              /* Bullet's C API, NULL until bullet_attach          */
  int bullet_body;                    /* the rover's Bullet body id                        */
  int bullet_wf, bullet_tm;           /* pybullet.WORLD_FRAME, pybullet.TORQUE_CONTROL     */
  int bullet_nu;                      /* velocity-state size the u indices need            */
  int* bullet_u;                      /* (nm,) u (velocity) index of each driven joint     */
  double* bullet_tau;                 /* (nm,) scratch: joint torques [N m]                */
  PyObject* bullet_exec;              /* callable() -> int: executePluginCommand          */
  PyObject* bullet_hypot;             /* math.hypot: the path length as Python sums it     */
} Coupler;

/* motor_state's columns: the fields of wtimMotorState, in order */
#define MS_COUNT ((int)(sizeof(wtimMotorState) / sizeof(double)))

/* The soil wheel wi is evaluated on: its soil under the centre, or with the slip-sinkage
 * relaxation on, that soil with the relaxed exponent (compute_core fills it). */
static const wtimSoil* wheel_soil(const Coupler* self, int wi) {
  return self->wsoil ? self->wsoil + wi : self->soils + self->soil_idx[wi];
}

static void coupler_dealloc(Coupler* self) {
  Py_XDECREF(self->heights);
  Py_XDECREF(self->heights0);
  Py_XDECREF(self->soil_map);
  Py_XDECREF(self->preload);
  PyMem_Free(self->soils);
  PyMem_Free(self->wheels);
  PyMem_Free(self->buf);
  PyMem_Free(self->soil_idx);
  PyMem_Free(self->res);
  PyMem_Free(self->damping);
  PyMem_Free(self->planar);
  PyMem_Free(self->state);
  PyMem_Free(self->r02);
  PyMem_Free(self->planar_ok);
  PyMem_Free(self->x2w);
  PyMem_Free(self->nrm);
  PyMem_Free(self->tr);
  PyMem_Free(self->corr);
  PyMem_Free(self->trn);
  PyMem_Free(self->anchor);
  PyMem_Free(self->scratch);
  PyMem_Free(self->res_sub);
  PyMem_Free(self->idx_sub);
  PyMem_Free(self->damp_ref);
  PyMem_Free(self->sn);
  PyMem_Free(self->wsoil);
  PyMem_Free(self->mob);
  PyMem_Free(self->mob_pre);
  PyMem_Free(self->mob_hist);
  PyMem_Free(self->mob_work);
  PyMem_Free(self->rigid);
  PyMem_Free(self->rigid_joint);
  PyMem_Free(self->belly_local);
  PyMem_Free(self->belly_area);
  PyMem_Free(self->belly_buf);
  PyMem_Free(self->belly_work);
  PyMem_Free(self->belly_shear);
  PyMem_Free(self->motors);
  PyMem_Free(self->motor_wheel);
  PyMem_Free(self->ms);
  PyMem_Free(self->ms_synced);
  PyMem_Free(self->bullet);
  PyMem_Free(self->bullet_u);
  PyMem_Free(self->bullet_tau);
  Py_XDECREF(self->bullet_exec);
  Py_XDECREF(self->bullet_hypot);
  Py_TYPE(self)->tp_free((PyObject*)self);
}

static int get_bytes(PyObject* o, size_t unit, const char* what, void** out, int* count) {
  char* data;
  Py_ssize_t len;
  if (PyBytes_AsStringAndSize(o, &data, &len) < 0) return -1;
  if (len <= 0 || (size_t)len % unit != 0) {
    PyErr_Format(PyExc_ValueError, "%s: expected a non-empty multiple of %zu bytes, got %zd", what,
                 unit, len);
    return -1;
  }
  *out = PyMem_Malloc((size_t)len);
  if (!*out) {
    PyErr_NoMemory();
    return -1;
  }
  memcpy(*out, data, (size_t)len);
  *count = (int)((size_t)len / unit);
  return 0;
}

static int coupler_init(Coupler* self, PyObject* args, PyObject* kw) {
  static char* kwlist[] = {"soils",    "wheels", "options",  "memory",  "heights", "heights0",
                           "origin",   "spacing", "soil_map", "gravity", "preload", NULL};
  PyObject *soils, *wheels, *options, *hs, *hs0, *smap = Py_None, *pre = Py_None;
  double mem[4], x0, y0, dx, dy;
  void* tmp = NULL;
  int nopt;
  wtimError err;
  self->gravity = 9.80665;
  if (!PyArg_ParseTupleAndKeywords(args, kw, "OOO(dddd)OO(dd)(dd)|OdO", kwlist, &soils, &wheels,
                                   &options, &mem[0], &mem[1], &mem[2], &mem[3], &hs, &hs0, &x0,
                                   &y0, &dx, &dy, &smap, &self->gravity, &pre))
    return -1;
  if (!(self->gravity > 0.0 && self->gravity < 100.0)) {
    format_error(PyExc_ValueError, "gravity = %g m/s^2 is invalid: must be in (0, 100)",
                 self->gravity);
    return -1;
  }
  if (get_bytes(soils, sizeof(wtimSoil), "soils", (void**)&self->soils, &self->nsoil) < 0)
    return -1;
  if (get_bytes(wheels, sizeof(wtimWheel), "wheels", (void**)&self->wheels, &self->n) < 0)
    return -1;
  if (get_bytes(options, sizeof(wtimOptions), "options", &tmp, &nopt) < 0) return -1;
  memcpy(&self->opt, tmp, sizeof(wtimOptions));
  PyMem_Free(tmp);
  if (wtim_options_check(&self->opt, &err) != WTIM_OK) {
    PyErr_SetString(PyExc_ValueError, err.msg);
    return -1;
  }
  self->mem.dig_rate = mem[0];
  self->mem.dig_slip0 = mem[1];
  self->mem.max_dig = mem[2];
  self->mem.spoil_length = mem[3];
  if (wtim_soil_memory_check(&self->mem, &err) != WTIM_OK) {
    PyErr_SetString(PyExc_ValueError, err.msg);
    return -1;
  }
  if (!PyArray_Check(hs) || PyArray_TYPE((PyArrayObject*)hs) != NPY_DOUBLE ||
      PyArray_NDIM((PyArrayObject*)hs) != 2 || !PyArray_ISCARRAY((PyArrayObject*)hs)) {
    PyErr_SetString(PyExc_ValueError,
                    "heights must be a writable C-contiguous float64 array of shape (ny, nx)");
    return -1;
  }
  if (!PyArray_Check(hs0) || PyArray_TYPE((PyArrayObject*)hs0) != NPY_DOUBLE ||
      !PyArray_ISCARRAY_RO((PyArrayObject*)hs0) ||
      !PyArray_SAMESHAPE((PyArrayObject*)hs, (PyArrayObject*)hs0)) {
    PyErr_SetString(PyExc_ValueError,
                    "heights0 must be a C-contiguous float64 array of the same shape as heights");
    return -1;
  }
  if (smap != Py_None) {
    if (!PyArray_Check(smap) || PyArray_TYPE((PyArrayObject*)smap) != NPY_INT32 ||
        !PyArray_ISCARRAY_RO((PyArrayObject*)smap) ||
        !PyArray_SAMESHAPE((PyArrayObject*)hs, (PyArrayObject*)smap)) {
      PyErr_SetString(PyExc_ValueError,
                      "soil_map must be None or a C-contiguous int32 array shaped like heights");
      return -1;
    }
    {
      const int* m = (const int*)PyArray_DATA((PyArrayObject*)smap);
      npy_intp k, sz = PyArray_SIZE((PyArrayObject*)smap);
      for (k = 0; k < sz; k++)
        if (m[k] < 0 || m[k] >= self->nsoil) {
          PyErr_Format(PyExc_ValueError, "soil_map holds %d at cell %zd: must be in [0, %d)", m[k],
                       (Py_ssize_t)k, self->nsoil);
          return -1;
        }
    }
    Py_INCREF(smap);
    self->soil_map = (PyArrayObject*)smap;
  }
  if (pre != Py_None) {
    if (!PyArray_Check(pre) || PyArray_TYPE((PyArrayObject*)pre) != NPY_DOUBLE ||
        !PyArray_ISCARRAY((PyArrayObject*)pre) ||
        !PyArray_SAMESHAPE((PyArrayObject*)hs, (PyArrayObject*)pre)) {
      PyErr_SetString(PyExc_ValueError, "preload must be None or a writable C-contiguous float64 "
                                        "array shaped like heights");
      return -1;
    }
    Py_INCREF(pre);
    self->preload = (PyArrayObject*)pre;
  }
  if (!(dx > 0.0) || !(dy > 0.0) || !isfinite(x0) || !isfinite(y0) || !isfinite(dx) ||
      !isfinite(dy)) {
    format_error(PyExc_ValueError, "spacing (%g, %g) must be > 0 and origin finite", dx, dy);
    return -1;
  }
  Py_INCREF(hs);
  Py_INCREF(hs0);
  self->heights = (PyArrayObject*)hs;
  self->heights0 = (PyArrayObject*)hs0;
  self->grid.ny = (int)PyArray_DIM(self->heights, 0);
  self->grid.nx = (int)PyArray_DIM(self->heights, 1);
  if (self->grid.nx < 2 || self->grid.ny < 2) {
    PyErr_SetString(PyExc_ValueError, "heights must have at least 2 x 2 samples");
    return -1;
  }
  self->grid.x0 = x0;
  self->grid.y0 = y0;
  self->grid.dx = dx;
  self->grid.dy = dy;
  self->grid.h = (const double*)PyArray_DATA(self->heights);
  {
    int i;
    for (i = 0; i < self->nsoil; i++)
      if (wtim_soil_check(self->soils + i, &self->opt, &err) != WTIM_OK) {
        PyErr_Format(PyExc_ValueError, "soil %d: %s", i, err.msg);
        return -1;
      }
    for (i = 0; i < self->n; i++)
      if (wtim_wheel_check(self->wheels + i, &err) != WTIM_OK) {
        PyErr_Format(PyExc_ValueError, "wheel %d: %s", i, err.msg);
        return -1;
      }
  }
  self->buf = PyMem_Calloc((size_t)18 * self->n, sizeof(double));
  self->soil_idx = PyMem_Calloc((size_t)self->n, sizeof(int));
  self->res = PyMem_Calloc((size_t)self->n, sizeof(wtimResult));
  self->damping = PyMem_Calloc((size_t)self->n, sizeof(double));
  self->planar = PyMem_Calloc((size_t)self->n, sizeof(wtimState));
  self->state = PyMem_Calloc((size_t)self->n, sizeof(wtimState));
  self->r02 = PyMem_Calloc((size_t)self->n * 9, sizeof(double));
  self->planar_ok = PyMem_Calloc((size_t)self->n, sizeof(int));
  self->x2w = PyMem_Calloc((size_t)self->n * 4, sizeof(double));
  self->nrm = PyMem_Calloc((size_t)self->n * 3, sizeof(double));
  self->tr = PyMem_Calloc((size_t)self->n * 4, sizeof(double));
  self->corr = PyMem_Calloc((size_t)self->n * 6, sizeof(double));
  self->trn = PyMem_Calloc((size_t)self->n * 3, sizeof(double));
  self->anchor = PyMem_Calloc((size_t)self->n * 3, sizeof(double));
  self->scratch = PyMem_Calloc((size_t)self->n * 12, sizeof(double));
  self->res_sub = PyMem_Calloc((size_t)self->n, sizeof(wtimResult));
  self->idx_sub = PyMem_Calloc((size_t)self->n, sizeof(int));
  self->damp_ref = PyMem_Calloc((size_t)self->n, sizeof(double));
  if (!self->buf || !self->soil_idx || !self->res || !self->damping || !self->damp_ref ||
      !self->planar || !self->state || !self->r02 || !self->planar_ok || !self->x2w ||
      !self->nrm || !self->tr ||
      !self->corr || !self->trn ||
      !self->anchor || !self->scratch || !self->res_sub || !self->idx_sub) {
    PyErr_NoMemory();
    return -1;
  }
  return 0;
}

/* Read a 3- or 4-sequence of floats. */
static int read_vec(PyObject* o, double* out, int n) {
  PyObject* f = PySequence_Fast(o, "expected a sequence");
  int i;
  if (!f) return -1;
  if (PySequence_Fast_GET_SIZE(f) != n) {
    Py_DECREF(f);
    PyErr_Format(PyExc_ValueError, "expected a sequence of %d numbers", n);
    return -1;
  }
  for (i = 0; i < n; i++) {
    out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(f, i));
    if (out[i] == -1.0 && PyErr_Occurred()) {
      Py_DECREF(f);
      return -1;
    }
  }
  Py_DECREF(f);
  return 0;
}

/* The joint speed (entry 1) of a getJointState tuple: 0, or -1 with an exception set. */
static int joint_speed(PyObject* js, double* w) {
  if (!PyTuple_Check(js) || PyTuple_GET_SIZE(js) < 2) {
    PyErr_SetString(PyExc_ValueError, "each joint state must be a getJointState tuple");
    return -1;
  }
  *w = PyFloat_AsDouble(PyTuple_GET_ITEM(js, 1));
  return *w == -1.0 && PyErr_Occurred() ? -1 : 0;
}

/* The joints' speeds (entry 1 of each getJointState tuple) into w (count entries):
 * 0, or -1 with an exception set. */
static int joint_speeds(PyObject* joint_states, int count, const char* what, double* w) {
  PyObject* f = PySequence_Fast(joint_states, "joint_states must be a sequence");
  int k;
  if (!f) return -1;
  if (PySequence_Fast_GET_SIZE(f) != count) {
    PyErr_Format(PyExc_ValueError, "joint_states has %zd entries for %d %s",
                 PySequence_Fast_GET_SIZE(f), count, what);
    Py_DECREF(f);
    return -1;
  }
  for (k = 0; k < count; k++) {
    if (joint_speed(PySequence_Fast_GET_ITEM(f, k), w + k) < 0) {
      Py_DECREF(f);
      return -1;
    }
  }
  Py_DECREF(f);
  return 0;
}

static void quat_rotate(const double q[4], const double v[3], double out[3]) {
  /* q = (x, y, z, w), PyBullet order */
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double tx = 2.0 * (y * v[2] - z * v[1]), ty = 2.0 * (z * v[0] - x * v[2]),
               tz = 2.0 * (x * v[1] - y * v[0]);
  out[0] = v[0] + w * tx + (y * tz - z * ty);
  out[1] = v[1] + w * ty + (z * tx - x * tz);
  out[2] = v[2] + w * tz + (x * ty - y * tx);
}

/* Add a force f [N] through a point at r from the reference point, and a torque t [N m] (NULL:
 * none), to the wrench (F, T) about that point. */
static void wrench_add(double F[3], double T[3], const double r[3], const double f[3],
                       const double* t) {
  F[0] += f[0];
  F[1] += f[1];
  F[2] += f[2];
  if (t) {
    T[0] += r[1] * f[2] - r[2] * f[1] + t[0];
    T[1] += r[2] * f[0] - r[0] * f[2] + t[1];
    T[2] += r[0] * f[1] - r[1] * f[0] + t[2];
  } else {
    T[0] += r[1] * f[2] - r[2] * f[1];
    T[1] += r[2] * f[0] - r[0] * f[2];
    T[2] += r[0] * f[1] - r[1] * f[0];
  }
}

static int soil_at(const Coupler* self, double x, double y) {
  int ix, iy;
  if (!self->soil_map) return 0;
  ix = (int)floor((x - self->grid.x0) / self->grid.dx + 0.5);
  iy = (int)floor((y - self->grid.y0) / self->grid.dy + 0.5);
  if (ix < 0) ix = 0;
  if (iy < 0) iy = 0;
  if (ix > self->grid.nx - 1) ix = self->grid.nx - 1;
  if (iy > self->grid.ny - 1) iy = self->grid.ny - 1;
  return ((const int*)PyArray_DATA(self->soil_map))[iy * self->grid.nx + ix];
}

/* A tuple of the n floats v, or NULL with an exception set. */
static PyObject* dtuple(const double* v, int n) {
  PyObject* t = PyTuple_New(n);
  int i;
  if (!t) return NULL;
  for (i = 0; i < n; i++) {
    PyObject* x = PyFloat_FromDouble(v[i]);
    if (!x) {
      Py_DECREF(t);
      return NULL;
    }
    PyTuple_SET_ITEM(t, i, x);
  }
  return t;
}

static PyObject* tuple3(const double* v) { return dtuple(v, 3); }

/* Item i of three tuples, stealing a, b and c; -1 (none stored, all three released) if any is
 * NULL (a failed allocation). */
static int put3(PyObject* A, PyObject* B, PyObject* C, Py_ssize_t i, PyObject* a, PyObject* b,
                PyObject* c) {
  if (!a || !b || !c) {
    Py_XDECREF(a);
    Py_XDECREF(b);
    Py_XDECREF(c);
    return -1;
  }
  PyTuple_SET_ITEM(A, i, a);
  PyTuple_SET_ITEM(B, i, b);
  PyTuple_SET_ITEM(C, i, c);
  return 0;
}

PyDoc_STRVAR(compute_doc,
             "compute(link_states) -> (positions, forces, torques)\n\n"
             "link_states: the list from pybullet getLinkStates(body, wheel_links,\n"
             "computeLinkVelocity=1, computeForwardKinematics=1), one entry per wheel in the\n"
             "order of the wheels given at construction.  The wheel axle is the link's y axis.\n"
             "Returns tuples of 3-tuples (world frame): wheel centres [m], soil forces [N] and\n"
             "torques about the centres [N m], ready for applyExternalForce/Torque; with\n"
             "want_tuples false (drive()'s lumped mode uses the stored values) returns None.");

static int compute_core(Coupler* self);

/* The compaction memory's samples, or NULL when it is off. */
static double* preload_data(const Coupler* self) {
  return self->preload ? (double*)PyArray_DATA(self->preload) : NULL;
}

static PyObject* coupler_compute(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  PyObject* f;
  int want = 1;
  if (nargs != 1 && nargs != 2) {
    PyErr_SetString(PyExc_TypeError, "compute(link_states[, want_tuples])");
    return NULL;
  }
  if (nargs == 2 && (want = PyObject_IsTrue(args[1])) < 0) return NULL;
  f = PySequence_Fast(args[0], "link_states must be a sequence");
  const int n = self->n;
  double *pos = self->buf, *axle = pos + 3 * n, *v = axle + 3 * n, *w = v + 3 * n,
         *force = w + 3 * n, *torque = force + 3 * n;
  int i;
  PyObject *P = NULL, *F = NULL, *T = NULL;
  if (!f) return NULL;
  if (PySequence_Fast_GET_SIZE(f) != n) {
    PyErr_Format(PyExc_ValueError, "link_states has %zd entries; this rover has %d wheels",
                 PySequence_Fast_GET_SIZE(f), n);
    Py_DECREF(f);
    return NULL;
  }
  for (i = 0; i < n; i++) {
    PyObject* s = PySequence_Fast_GET_ITEM(f, i);
    static const double ey[3] = {0.0, 1.0, 0.0};
    double q[4];
    if (!PyTuple_Check(s) || PyTuple_GET_SIZE(s) < 8) {
      PyErr_SetString(PyExc_ValueError,
                      "each link state must be the 8-tuple of getLinkState with "
                      "computeLinkVelocity=1");
      Py_DECREF(f);
      return NULL;
    }
    if (read_vec(PyTuple_GET_ITEM(s, 0), pos + 3 * i, 3) < 0 ||
        read_vec(PyTuple_GET_ITEM(s, 1), q, 4) < 0 ||
        read_vec(PyTuple_GET_ITEM(s, 6), v + 3 * i, 3) < 0 ||
        read_vec(PyTuple_GET_ITEM(s, 7), w + 3 * i, 3) < 0) {
      Py_DECREF(f);
      return NULL;
    }
    quat_rotate(q, ey, axle + 3 * i);
  }
  Py_DECREF(f);
  if (compute_core(self) < 0) return NULL;
  if (!want) Py_RETURN_NONE;
  P = PyTuple_New(n);
  F = PyTuple_New(n);
  T = PyTuple_New(n);
  if (!P || !F || !T) goto fail;
  for (i = 0; i < n; i++)
    if (put3(P, F, T, i, tuple3(pos + 3 * i), tuple3(force + 3 * i), tuple3(torque + 3 * i)) < 0)
      goto fail;
  return Py_BuildValue("(NNN)", P, F, T);
fail:
  Py_XDECREF(P);
  Py_XDECREF(F);
  Py_XDECREF(T);
  return NULL;
}

/* The soil forces of the wheel states in buf (centres, axles, velocities): WTIM on the grid,
 * the planar states and x2 axes for drive()'s implicit steps, the normal damping.  0, or -1
 * with a ValueError set. */
static int compute_core(Coupler* self) {
  const int n = self->n;
  double *pos = self->buf, *axle = pos + 3 * n, *v = axle + 3 * n, *w = v + 3 * n,
         *force = w + 3 * n, *torque = force + 3 * n;
  int i, bad = -1;
  wtimError err;
  wtimStatus status = WTIM_OK;
  for (i = 0; i < n; i++) self->soil_idx[i] = soil_at(self, pos[3 * i], pos[3 * i + 1]);
  self->grid.h = (const double*)PyArray_DATA(self->heights);
  self->belly_fresh = 0;
  /* wtim_forces_world's steps, keeping each wheel's state, normal and frame for what follows:
   * one grid query and frame per wheel, one batch evaluation (its checks once) */
  for (i = 0; i < n && status == WTIM_OK; i++) {
    double hz;
    double* Nn = self->nrm + 3 * i;
    wtim_grid_query(&self->grid, pos[3 * i], pos[3 * i + 1], &hz, Nn);
    status = wtim_state_from_axle(axle + 3 * i, Nn, v + 3 * i, w + 3 * i,
                                  (pos[3 * i + 2] - hz) * Nn[2], self->wheels[i].r,
                                  self->state + i, self->r02 + 9 * i, &err);
    if (self->preload)
      self->state[i].preload =
          wtim_grid_preload(&self->grid, preload_data(self), pos[3 * i], pos[3 * i + 1]);
    bad = i;
  }
  if (self->wsoil) {
    for (i = 0; i < n; i++) {
      wtimSoil* ws = self->wsoil + i;
      *ws = self->soils[self->soil_idx[i]];
      if (ws->n1 != 0.0 || (!isnan(ws->n2) && ws->n2 != 0.0)) {
        /* the core's exponent at the relaxed slip (n1 driving, n2 skidding), then frozen */
        ws->n = wtim_soil_exponent(ws, self->sn[i]);
        ws->n1 = 0.0;
        ws->n2 = NAN;
      }
    }
  }
  if (status == WTIM_OK)
    status = self->wsoil
                 ? wtim_forces_batch(n, self->wsoil, NULL, self->wheels, NULL, &self->opt,
                                     self->state, self->res, &bad, &err)
                 : wtim_forces_batch(n, self->soils, self->soil_idx, self->wheels, NULL,
                                     &self->opt, self->state, self->res, &bad, &err);
  if (status != WTIM_OK) {
    self->have_state = 0;
    PyErr_Format(PyExc_ValueError, "wheel %d: %s", bad, err.msg);
    return -1;
  }
  for (i = 0; i < n; i++) {
    const double* R = self->r02 + 9 * i;
    const double *f2 = self->res[i].force, *m2 = self->res[i].torque;
    int k;
    for (k = 0; k < 3; k++) {
      force[3 * i + k] = R[3 * k] * f2[0] + R[3 * k + 1] * f2[1] + R[3 * k + 2] * f2[2];
      torque[3 * i + k] = R[3 * k] * m2[0] + R[3 * k + 1] * m2[1] + R[3 * k + 2] * m2[2];
    }
  }
  self->have_state = 1;
  /* the relaxed slip follows this step's kinematic slip over a travel (rim or centre,
   * whichever is faster: the slip ratio's denominator) of sn_len wheel radii; signed, so that
   * the slip's swings about its mean at creep speed (mm/s of chassis motion against a rim
   * speed of 1 cm/s flip it between -1 and +1) do not add up to a steady |s| */
  if (self->wsoil && self->sn_dt > 0.0) {
    for (i = 0; i < n; i++) {
      const wtimState* st = self->state + i;
      const double r = self->wheels[i].r;
      double u = fabs(st->w[1] * r), a;
      if (fabs(st->v[0]) > u) u = fabs(st->v[0]);
      if (!(self->res[i].flags & WTIM_FLAG_CONTACT)) continue;
      a = self->sn_dt * u / (self->sn_len * r);
      if (!(a < 1.0)) a = 1.0;
      self->sn[i] += a * (self->res[i].slip - self->sn[i]);
    }
  }
  /* per wheel in contact: the x2 axis (drive()'s coupled step) and the planar state (no lateral
   * or yaw/roll motion, no side slope) for drive()'s estimate of the soil's slopes */
  for (i = 0; i < n; i++) {
    const double* R02 = self->r02 + 9 * i;
    double* X = self->x2w + 4 * i;
    wtimState* st = self->planar + i;
    self->planar_ok[i] = 0;
    X[0] = X[1] = X[2] = X[3] = 0.0;
    if (!(self->res[i].flags & WTIM_FLAG_CONTACT)) continue;
    if (!self->motors || self->state[i].sinkage <= -1e3) continue; /* axle along the normal */
    *st = self->state[i];
    X[0] = R02[0]; /* x2 = normalise(axle x N), R02's first column */
    X[1] = R02[3];
    X[2] = R02[6];
    st->v[1] = 0.0;
    st->w[0] = 0.0;
    st->w[2] = 0.0;
    st->normal[0] = 0.0;
    st->normal[1] = 0.0;
    st->normal[2] = 1.0;
    self->planar_ok[i] = 1;
  }
  /* soil damping along the ground normal (viscous compaction resistance, as Chrono SCM's
   * damping term): -c vn, ramped in with sinkage, never letting the soil pull the wheel */
  for (i = 0; i < n; i++) {
    double vn, fn, ramp, fd;
    const double* N = self->nrm + 3 * i;
    if (self->damping[i] <= 0.0 || !(self->res[i].flags & WTIM_FLAG_CONTACT)) continue;
    ramp = self->res[i].sinkage / self->damp_ref[i];
    ramp = ramp < 0.0 ? 0.0 : (ramp > 1.0 ? 1.0 : ramp);
    vn = v[3 * i] * N[0] + v[3 * i + 1] * N[1] + v[3 * i + 2] * N[2];
    fn = force[3 * i] * N[0] + force[3 * i + 1] * N[1] + force[3 * i + 2] * N[2];
    fd = -self->damping[i] * ramp * vn;
    if (fn + fd < 0.0) fd = -fn;
    force[3 * i] += fd * N[0];
    force[3 * i + 1] += fd * N[1];
    force[3 * i + 2] += fd * N[2];
  }
  /* the soil force along x2 (damping included), for drive()'s coupled implicit step */
  for (i = 0; i < n; i++) {
    double* X = self->x2w + 4 * i;
    if (self->planar_ok[i])
      X[3] = force[3 * i] * X[0] + force[3 * i + 1] * X[1] + force[3 * i + 2] * X[2];
  }
  return 0;
}

PyDoc_STRVAR(set_rigid_doc,
             "set_rigid(offsets, axles, joint_index)\n\n"
             "For a rigid chassis (compute_rigid): per wheel (n,), its centre's offset from the\n"
             "base's centre of mass in the base's inertial frame (n, 3) [m], its axle (the\n"
             "joint axis, unit) in that frame (n, 3), and the index (n,) of its joint in the\n"
             "joint states passed to compute_rigid.");

static PyObject* coupler_set_rigid(Coupler* self, PyObject* args) {
  PyObject *po, *pa, *pj;
  PyArrayObject *o = NULL, *a = NULL, *j = NULL;
  const int n = self->n;
  int i, k;
  if (!PyArg_ParseTuple(args, "OOO", &po, &pa, &pj)) return NULL;
  o = (PyArrayObject*)PyArray_FROMANY(po, NPY_DOUBLE, 2, 2, NPY_ARRAY_CARRAY_RO);
  a = (PyArrayObject*)PyArray_FROMANY(pa, NPY_DOUBLE, 2, 2, NPY_ARRAY_CARRAY_RO);
  j = (PyArrayObject*)PyArray_FROMANY(pj, NPY_LONG, 1, 1, NPY_ARRAY_CARRAY_RO);
  if (!o || !a || !j) goto fail;
  if (PyArray_DIM(o, 0) != n || PyArray_DIM(o, 1) != 3 || PyArray_DIM(a, 0) != n ||
      PyArray_DIM(a, 1) != 3 || PyArray_DIM(j, 0) != n) {
    PyErr_Format(PyExc_ValueError, "set_rigid: offsets and axles must be (%d, 3) and joint_index "
                 "(%d,)", n, n);
    goto fail;
  }
  for (i = 0; i < n; i++) { /* all checked before anything is stored */
    const double* oi = (const double*)PyArray_DATA(o) + 3 * i;
    const double* ai = (const double*)PyArray_DATA(a) + 3 * i;
    const long ji = ((const long*)PyArray_DATA(j))[i];
    const double an = sqrt(ai[0] * ai[0] + ai[1] * ai[1] + ai[2] * ai[2]);
    if (!(fabs(an - 1.0) < 1e-6) || ji < 0 || ji >= n || !isfinite(oi[0]) || !isfinite(oi[1]) ||
        !isfinite(oi[2])) {
      format_error(PyExc_ValueError, "set_rigid: wheel %d needs a finite offset, a unit axle "
                   "(norm %g) and a joint index in [0, %d) (got %ld)", i, an, n, ji);
      goto fail;
    }
  }
  if (!self->rigid) self->rigid = PyMem_Malloc(sizeof(double) * 6 * (size_t)n);
  if (!self->rigid_joint) self->rigid_joint = PyMem_Malloc(sizeof(int) * (size_t)n);
  if (!self->rigid || !self->rigid_joint) {
    PyErr_NoMemory();
    goto fail;
  }
  for (i = 0; i < n; i++) {
    const double* oi = (const double*)PyArray_DATA(o) + 3 * i;
    const double* ai = (const double*)PyArray_DATA(a) + 3 * i;
    for (k = 0; k < 3; k++) {
      self->rigid[6 * i + k] = oi[k];
      self->rigid[6 * i + 3 + k] = ai[k];
    }
    self->rigid_joint[i] = (int)((const long*)PyArray_DATA(j))[i];
  }
  Py_DECREF(o);
  Py_DECREF(a);
  Py_DECREF(j);
  Py_RETURN_NONE;
fail:
  Py_XDECREF(o);
  Py_XDECREF(a);
  Py_XDECREF(j);
  return NULL;
}

PyDoc_STRVAR(compute_rigid_doc,
             "compute_rigid(base_pos, base_quat, base_lin, base_ang, joint_states) -> None\n\n"
             "compute()'s soil forces for a rigid chassis (set_rigid first), with the wheel\n"
             "states from the base's pose and velocity (getBasePositionAndOrientation and\n"
             "getBaseVelocity: the centre of mass, world frame) and the wheel joints' speeds\n"
             "(getJointStates, the list drive() takes): each centre is base_pos + R offset,\n"
             "moving at base_lin + base_ang x (R offset), spinning at base_ang + qdot R axle.\n"
             "The same states as getLinkStates' (to round-off), without its forward kinematics.");

/* compute_rigid on C arrays: the base's position [m], quaternion (x, y, z, w), linear and
 * angular velocity [m/s, rad/s] (world frame, centre of mass) and qdj, the speeds [rad/s] of
 * the joint states compute_rigid's list holds (rigid_joint indexes it).  0, or -1 with an
 * exception set. */
/* 0 if set_rigid was called, or -1 with a ValueError saying so. */
static int rigid_ready(const Coupler* self) {
  if (self->rigid) return 0;
  PyErr_SetString(PyExc_ValueError, "compute_rigid: call set_rigid first");
  return -1;
}

static int compute_rigid_core(Coupler* self, const double bp[3], const double bq[4],
                              const double bl[3], const double ba[3], const double* qdj) {
  const int n = self->n;
  double *pos = self->buf, *axle = pos + 3 * n, *v = axle + 3 * n, *w = v + 3 * n;
  int i;
  if (rigid_ready(self) < 0) return -1;
  for (i = 0; i < n; i++) {
    double r[3];
    const double qd = qdj[self->rigid_joint[i]];
    int k;
    quat_rotate(bq, self->rigid + 6 * i, r);
    quat_rotate(bq, self->rigid + 6 * i + 3, axle + 3 * i);
    for (k = 0; k < 3; k++) pos[3 * i + k] = bp[k] + r[k];
    v[3 * i] = bl[0] + ba[1] * r[2] - ba[2] * r[1];
    v[3 * i + 1] = bl[1] + ba[2] * r[0] - ba[0] * r[2];
    v[3 * i + 2] = bl[2] + ba[0] * r[1] - ba[1] * r[0];
    for (k = 0; k < 3; k++) w[3 * i + k] = ba[k] + qd * axle[3 * i + k];
  }
  return compute_core(self);
}

/* The base's pose and velocity from rigid_step's / compute_rigid's first four arguments. */
static int read_base(PyObject* const* args, double bp[3], double bq[4], double bl[3],
                     double ba[3]) {
  return read_vec(args[0], bp, 3) < 0 || read_vec(args[1], bq, 4) < 0 ||
                 read_vec(args[2], bl, 3) < 0 || read_vec(args[3], ba, 3) < 0
             ? -1
             : 0;
}

static PyObject* coupler_compute_rigid(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  double bp[3], bq[4], bl[3], ba[3], *qdj;
  int st;
  if (nargs != 5) {
    PyErr_SetString(PyExc_TypeError,
                    "compute_rigid(base_pos, base_quat, base_lin, base_ang, joint_states)");
    return NULL;
  }
  if (rigid_ready(self) < 0) return NULL;
  if (read_base(args, bp, bq, bl, ba) < 0) return NULL;
  qdj = PyMem_Malloc(sizeof(double) * (size_t)self->n);
  if (!qdj) return PyErr_NoMemory();
  st = joint_speeds(args[4], self->n, "wheels", qdj) < 0 ? -1
       : compute_rigid_core(self, bp, bq, bl, ba, qdj);
  PyMem_Free(qdj);
  if (st < 0) return NULL;
  Py_RETURN_NONE;
}

PyDoc_STRVAR(set_damping_doc,
             "set_damping(coefficients, reference_sinkage)\n\n"
             "Per wheel (n,): soil damping along the ground normal [N s/m] and the sinkage [m]\n"
             "at which it is fully on (it ramps in linearly from zero sinkage).  0 disables.");

static PyObject* coupler_set_damping(Coupler* self, PyObject* args) {
  PyObject *co, *ro;
  PyArrayObject *C = NULL, *R = NULL;
  int i;
  if (!PyArg_ParseTuple(args, "OO", &co, &ro)) return NULL;
  C = (PyArrayObject*)PyArray_FROMANY(co, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO);
  R = (PyArrayObject*)PyArray_FROMANY(ro, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO);
  if (!C || !R || PyArray_DIM(C, 0) != self->n || PyArray_DIM(R, 0) != self->n) {
    Py_XDECREF(C);
    Py_XDECREF(R);
    PyErr_Clear();
    PyErr_Format(PyExc_ValueError, "coefficients and reference_sinkage must have shape (%d,)",
                 self->n);
    return NULL;
  }
  for (i = 0; i < self->n; i++) {
    const double c = ((double*)PyArray_DATA(C))[i], r = ((double*)PyArray_DATA(R))[i];
    if (!(c >= 0.0 && c < 1e9) || !(r > 0.0 && r < 10.0)) {
      Py_DECREF(C);
      Py_DECREF(R);
      format_error(PyExc_ValueError,
                   "wheel %d: damping %g must be in [0, 1e9) N s/m and reference sinkage %g in "
                   "(0, 10) m",
                   i, c, r);
      return NULL;
    }
  }
  for (i = 0; i < self->n; i++) {
    self->damping[i] = ((double*)PyArray_DATA(C))[i];
    self->damp_ref[i] = ((double*)PyArray_DATA(R))[i];
  }
  Py_DECREF(C);
  Py_DECREF(R);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(set_translation_doc,
             "set_translation(masses)\n\n"
             "Each wheel's share of the rover's mass (n,) [kg] for drive()'s coupled implicit step\n"
             "of spin and travel; 0 leaves a wheel to the spin-only step.");

static PyObject* coupler_set_translation(Coupler* self, PyObject* arg) {
  PyArrayObject* M = (PyArrayObject*)PyArray_FROMANY(arg, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO);
  int i;
  if (!M || PyArray_DIM(M, 0) != self->n) {
    Py_XDECREF(M);
    PyErr_Clear();
    PyErr_Format(PyExc_ValueError, "masses must have shape (%d,)", self->n);
    return NULL;
  }
  for (i = 0; i < self->n; i++) {
    const double m = ((double*)PyArray_DATA(M))[i];
    if (!(m >= 0.0 && m < 1e7)) {
      Py_DECREF(M);
      format_error(PyExc_ValueError, "wheel %d: mass share %g must be in [0, 1e7) kg", i, m);
      return NULL;
    }
  }
  for (i = 0; i < self->n; i++) {
    self->tr[4 * i] = ((double*)PyArray_DATA(M))[i];
    self->tr[4 * i + 3] = 0.0;
    self->trn[3 * i + 2] = 0.0;
  }
  Py_DECREF(M);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(deform_doc,
             "deform(dt) -> float\n\n"
             "Update the height grid in place for the wheel states of the last compute():\n"
             "ruts behind each wheel and digging under slipping wheels (wtim_grid_deform).\n"
             "Returns the soil volume excavated [m^3].");

/* deform() on a C double: the dug volume [m^3] into *dug_out; 0, or -1 with a ValueError set. */
static int deform_core(Coupler* self, double dt, double* dug_out) {
  const int n = self->n;
  double dug = 0.0, dug2 = 0.0;
  double *pos = self->buf, *axle = pos + 3 * n, *v = axle + 3 * n, *w = v + 3 * n;
  double *sp = self->scratch, *sa = sp + 3 * n, *sv = sa + 3 * n, *sw = sv + 3 * n;
  const double cell = self->grid.dx > self->grid.dy ? self->grid.dx : self->grid.dy;
  wtimError err;
  int i, m = 0;
  *dug_out = 0.0;
  if (!self->have_state) return 0;
  /* digging with the true velocities */
  if (wtim_grid_deform_parts(&self->grid, (double*)PyArray_DATA(self->heights),
                             preload_data(self), (const double*)PyArray_DATA(self->heights0), n,
                             self->wheels, NULL, pos, axle, v, w, self->res, dt, &self->mem,
                             WTIM_DEFORM_DIG, &dug, &err) != WTIM_OK) {
    PyErr_SetString(PyExc_ValueError, err.msg);
    return -1;
  }
  /* ruts from each wheel's net travel along its heading since it last stamped: a wheel that
   * jitters at rest (a few cm/s either way) must not stamp a hole under itself */
  for (i = 0; i < n; i++) {
    double* A = self->anchor + 3 * i;
    const double* X = self->x2w + 4 * i;
    const double* p = pos + 3 * i;
    double d;
    int k;
    if (!(self->res[i].flags & WTIM_FLAG_CONTACT) || !self->planar_ok[i]) {
      A[2] = 0.0;
      continue;
    }
    if (A[2] == 0.0) {
      A[0] = p[0];
      A[1] = p[1];
      A[2] = 1.0;
      continue;
    }
    d = (p[0] - A[0]) * X[0] + (p[1] - A[1]) * X[1];
    if (fabs(d) < cell) continue;
    for (k = 0; k < 3; k++) {
      sp[3 * m + k] = p[k];
      sa[3 * m + k] = axle[3 * i + k];
      sv[3 * m + k] = d / dt * X[k];
      sw[3 * m + k] = w[3 * i + k];
    }
    self->res_sub[m] = self->res[i];
    self->idx_sub[m] = i;
    m++;
    A[0] = p[0];
    A[1] = p[1];
  }
  if (m > 0 &&
      wtim_grid_deform_parts(&self->grid, (double*)PyArray_DATA(self->heights),
                             preload_data(self), (const double*)PyArray_DATA(self->heights0), m,
                             self->wheels, self->idx_sub, sp, sa, sv, sw, self->res_sub, dt,
                             &self->mem, WTIM_DEFORM_RUTS, &dug2, &err) != WTIM_OK) {
    PyErr_SetString(PyExc_ValueError, err.msg);
    return -1;
  }
  *dug_out = dug;
  return 0;
}

static PyObject* coupler_deform(Coupler* self, PyObject* arg) {
  const double dt = PyFloat_AsDouble(arg);
  double dug;
  if (dt == -1.0 && PyErr_Occurred()) return NULL;
  if (deform_core(self, dt, &dug) < 0) return NULL;
  return PyFloat_FromDouble(dug);
}

PyDoc_STRVAR(results_doc,
             "results(out) -> None\n\n"
             "Write the last compute()'s per-wheel details into the float64 array out of shape\n"
             "(n, 16): force (3) and torque (3) in each wheel's soil frame Sigma2, slip,\n"
             "slip_angle, theta_f, theta_r, theta_m, sinkage, flags, soil index, then the\n"
             "world-frame force z and the wheel-centre height above the surface [m].");

static PyObject* coupler_results(Coupler* self, PyObject* arg) {
  PyArrayObject* a;
  double* o;
  int i;
  if (!PyArray_Check(arg)) {
    PyErr_SetString(PyExc_TypeError, "out must be a numpy array");
    return NULL;
  }
  a = (PyArrayObject*)arg;
  if (PyArray_TYPE(a) != NPY_DOUBLE || PyArray_NDIM(a) != 2 || PyArray_DIM(a, 0) != self->n ||
      PyArray_DIM(a, 1) != 16 || !PyArray_ISCARRAY(a)) {
    PyErr_Format(PyExc_ValueError, "out must be a writable C-contiguous float64 (%d, 16) array",
                 self->n);
    return NULL;
  }
  o = (double*)PyArray_DATA(a);
  for (i = 0; i < self->n; i++) {
    const wtimResult* r = self->res + i;
    double* row = o + 16 * i;
    double hz, N[3];
    const double* p = self->buf + 3 * i;
    memcpy(row, r->force, 3 * sizeof(double));
    memcpy(row + 3, r->torque, 3 * sizeof(double));
    row[6] = r->slip;
    row[7] = r->slip_angle;
    row[8] = r->theta_f;
    row[9] = r->theta_r;
    row[10] = r->theta_m;
    row[11] = r->sinkage;
    row[12] = (double)r->flags;
    row[13] = (double)self->soil_idx[i];
    row[14] = self->buf[12 * self->n + 3 * i + 2];
    wtim_grid_query(&self->grid, p[0], p[1], &hz, N);
    row[15] = p[2] - hz;
  }
  Py_RETURN_NONE;
}

PyDoc_STRVAR(set_belly_doc,
             "set_belly(points, areas, width, damping[, inertia, shear_time])\n\n"
             "Sample points of the chassis belly in the base's inertial frame (k, 3) [m], the\n"
             "area each stands for (k,) [m^2], the plate width for Bekker's kc/b [m] and a\n"
             "penetration damping [Pa s/m].  inertia: the whole rover's spatial inertia (6, 6)\n"
             "about the base's centre of mass, in the base's inertial frame, [[m I, -m [c]x],\n"
             "[m [c]x, I_o]] [kg, kg m, kg m^2] (c: the rover's centre of mass from the base's);\n"
             "with it belly(..., dt) and rigid_step step the belly implicitly with the rover,\n"
             "its soil shear a state with a damper of relaxation time shear_time [s] (default\n"
             "0; wtim_plate_forces_implicit); None (the default) keeps it explicit and\n"
             "stateless.  Clears the shear state.");

static PyObject* coupler_set_belly(Coupler* self, PyObject* args) {
  PyObject *pts, *areas, *inertia = Py_None;
  double width, damping, M[36], shear_time = 0.0;
  PyArrayObject *P = NULL, *A = NULL;
  int k, j;
  if (!PyArg_ParseTuple(args, "OOdd|Od", &pts, &areas, &width, &damping, &inertia, &shear_time))
    return NULL;
  if (!(width > 0.0) || !(damping >= 0.0) || !isfinite(width) || !isfinite(damping)) {
    format_error(PyExc_ValueError, "belly width %g must be > 0 m and damping %g >= 0 Pa s/m",
                 width, damping);
    return NULL;
  }
  if (!(shear_time >= 0.0 && shear_time <= 10.0)) {
    format_error(PyExc_ValueError, "belly shear_time = %g s is invalid: must be in [0, 10]",
                 shear_time);
    return NULL;
  }
  if (inertia != Py_None) {
    PyArrayObject* In = (PyArrayObject*)PyArray_FROMANY(inertia, NPY_DOUBLE, 2, 2,
                                                       NPY_ARRAY_CARRAY_RO);
    if (!In || PyArray_DIM(In, 0) != 6 || PyArray_DIM(In, 1) != 6) {
      Py_XDECREF(In);
      PyErr_Clear();
      PyErr_SetString(PyExc_ValueError, "inertia must be a (6, 6) float64 array or None");
      return NULL;
    }
    memcpy(M, PyArray_DATA(In), sizeof M);
    Py_DECREF(In);
    for (j = 0; j < 36; j++)
      if (!isfinite(M[j])) {
        PyErr_SetString(PyExc_ValueError, "inertia must be finite");
        return NULL;
      }
    if (!(M[0] > 0.0) || M[0] != M[7] || M[0] != M[14] || !(M[21] > 0.0) || !(M[28] > 0.0) ||
        !(M[35] > 0.0)) {
      format_error(PyExc_ValueError, "inertia: mass %g kg must be > 0 on the diagonal's first "
                   "three entries and the rotational diagonal (%g, %g, %g) kg m^2 > 0", M[0],
                   M[21], M[28], M[35]);
      return NULL;
    }
  }
  P = (PyArrayObject*)PyArray_FROMANY(pts, NPY_DOUBLE, 2, 2, NPY_ARRAY_CARRAY_RO);
  A = (PyArrayObject*)PyArray_FROMANY(areas, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO);
  if (!P || !A || PyArray_DIM(P, 1) != 3 || PyArray_DIM(A, 0) != PyArray_DIM(P, 0)) {
    Py_XDECREF(P);
    Py_XDECREF(A);
    PyErr_Clear();
    PyErr_SetString(PyExc_ValueError, "points must be (k, 3) and areas (k,)");
    return NULL;
  }
  k = (int)PyArray_DIM(P, 0);
  PyMem_Free(self->belly_local);
  PyMem_Free(self->belly_area);
  PyMem_Free(self->belly_buf);
  PyMem_Free(self->belly_work);
  PyMem_Free(self->belly_shear);
  self->belly_local = PyMem_Malloc(sizeof(double) * 3 * (k > 0 ? k : 1));
  self->belly_area = PyMem_Malloc(sizeof(double) * (k > 0 ? k : 1));
  self->belly_buf = PyMem_Calloc(9 * (size_t)(k > 0 ? k : 1), sizeof(double));
  self->belly_work = PyMem_Malloc(sizeof(double) * WTIM_PLATE_WORK * (k > 0 ? k : 1));
  self->belly_shear = PyMem_Calloc(3 * (size_t)(k > 0 ? k : 1), sizeof(double));
  if (!self->belly_local || !self->belly_area || !self->belly_buf || !self->belly_work ||
      !self->belly_shear) {
    Py_DECREF(P);
    Py_DECREF(A);
    self->nb = 0;
    return PyErr_NoMemory();
  }
  memcpy(self->belly_local, PyArray_DATA(P), sizeof(double) * 3 * k);
  memcpy(self->belly_area, PyArray_DATA(A), sizeof(double) * k);
  self->nb = k;
  self->belly_width = width;
  self->belly_damping = damping;
  self->belly_shear_time = shear_time;
  self->belly_implicit = inertia != Py_None;
  if (self->belly_implicit) {
    memcpy(self->belly_inertia, M, sizeof M);
    /* the lower-left block is m [c]x */
    self->belly_com[0] = M[6 * 5 + 1] / M[0];
    self->belly_com[1] = M[6 * 3 + 2] / M[0];
    self->belly_com[2] = M[6 * 4 + 0] / M[0];
  }
  Py_DECREF(P);
  Py_DECREF(A);
  Py_RETURN_NONE;
}

/* The other forces on the rover for the belly's implicit step: gravity on its centre of mass
 * and the wheels' soil forces and torques of the last compute() (world frame, torque about the
 * base's COM bp).  Joint and motor forces are internal to the rover taken as one rigid body. */
static void belly_other_wrench(const Coupler* self, const double bp[3], const double bq[4],
                               double W[6]) {
  double cw[3];
  const double mg = self->belly_inertia[0] * self->gravity;
  int i;
  quat_rotate(bq, self->belly_com, cw);
  W[0] = W[1] = 0.0;
  W[2] = -mg;
  W[3] = -cw[1] * mg;
  W[4] = cw[0] * mg;
  W[5] = 0.0;
  if (!self->have_state) return;
  for (i = 0; i < self->n; i++) {
    const double* p = self->buf + 3 * i;
    const double* f = self->buf + 12 * self->n + 3 * i;
    const double* t = self->buf + 15 * self->n + 3 * i;
    const double r[3] = {p[0] - bp[0], p[1] - bp[1], p[2] - bp[2]};
    if (!isfinite(f[0] + f[1] + f[2] + t[0] + t[1] + t[2] + r[0] + r[1] + r[2])) continue;
    wrench_add(W, W + 3, r, f, t);
  }
}

/* The rover's spatial inertia in the world frame: each 3 x 3 block R B R^T. */
static void belly_world_inertia(const Coupler* self, const double bq[4], double Mw[36]) {
  double R[9];
  int bi, bj, i, j, l;
  for (j = 0; j < 3; j++) {
    const double e[3] = {j == 0, j == 1, j == 2};
    double c[3];
    quat_rotate(bq, e, c);
    for (i = 0; i < 3; i++) R[3 * i + j] = c[i];
  }
  for (bi = 0; bi < 2; bi++)
    for (bj = 0; bj < 2; bj++) {
      double T[9];
      for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
          double acc = 0.0;
          for (l = 0; l < 3; l++)
            acc += R[3 * i + l] * self->belly_inertia[6 * (3 * bi + l) + 3 * bj + j];
          T[3 * i + j] = acc;
        }
      for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
          double acc = 0.0;
          for (l = 0; l < 3; l++) acc += T[3 * i + l] * R[3 * j + l];
          Mw[6 * (3 * bi + i) + 3 * bj + j] = acc;
        }
    }
}

PyDoc_STRVAR(belly_doc,
             "belly(base_pos, base_quat, lin_vel, ang_vel[, want_tuples[, dt]])\n"
             "    -> (points, forces)\n\n"
             "Soil pressure on the belly sample points for the base's inertial-frame pose and\n"
             "velocity (world frame).  Returns tuples of world points and forces [N] for the\n"
             "points in contact only (empty when the belly is clear of the soil); with\n"
             "want_tuples false returns None (drive()'s lumped mode sums the stored forces).\n"
             "With dt > 0 [s] and set_belly's inertia, the forces are those at the end of a step\n"
             "of dt of the rover as one rigid body under gravity and the last compute()'s wheel\n"
             "forces, and the soil's shear state advances (wtim_plate_forces_implicit; call it\n"
             "so once per physics step); otherwise the explicit, stateless ones.");

/* belly() on C arrays (dt 0: explicit): the number of points in contact, or -1 with a
 * ValueError set.  The forces stay in belly_buf (drive()'s lumped mode reads them there). */
static int belly_core(Coupler* self, const double bp[3], const double bq[4], const double bv[3],
                      const double bw[3], double dt) {
  const int k = self->nb;
  double *pos, *vel, *frc;
  int i, contact;
  if (k == 0) {
    self->belly_fresh = 0;
    return 0;
  }
  pos = self->belly_buf;
  vel = pos + 3 * k;
  frc = vel + 3 * k;
  for (i = 0; i < k; i++) {
    double rl[3];
    quat_rotate(bq, self->belly_local + 3 * i, rl);
    pos[3 * i + 0] = bp[0] + rl[0];
    pos[3 * i + 1] = bp[1] + rl[1];
    pos[3 * i + 2] = bp[2] + rl[2];
    vel[3 * i + 0] = bv[0] + bw[1] * rl[2] - bw[2] * rl[1];
    vel[3 * i + 1] = bv[1] + bw[2] * rl[0] - bw[0] * rl[2];
    vel[3 * i + 2] = bv[2] + bw[0] * rl[1] - bw[1] * rl[0];
  }
  self->grid.h = (const double*)PyArray_DATA(self->heights);
  {
    /* the soil under the base's centre stands for the whole belly */
    const wtimSoil* s = self->soils + soil_at(self, bp[0], bp[1]);
    if (self->belly_implicit && dt > 0.0) {
      double Mw[36], W[6];
      belly_world_inertia(self, bq, Mw);
      belly_other_wrench(self, bp, bq, W);
      contact = wtim_plate_forces_implicit(k, &self->grid, s, self->belly_width,
                                           self->belly_damping, self->belly_shear_time, pos, vel,
                                           self->belly_area, bp, Mw, W, dt, self->belly_shear,
                                           self->belly_work, frc);
    } else {
      contact = wtim_plate_forces(k, &self->grid, s, self->belly_width, self->belly_damping, pos,
                                  vel, self->belly_area, frc);
    }
    self->belly_fresh = contact > 0;
    if (contact < 0) {
      PyErr_SetString(PyExc_ValueError,
                      "belly: the soil under the chassis has kc/width + kphi <= 0 or n <= 0, "
                      "or the base's state is not finite");
      return -1;
    }
  }
  return contact;
}

static PyObject* coupler_belly(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  double bp[3], bq[4], bv[3], bw[3], dt = 0.0;
  int k = self->nb, i, m = 0, contact, want = 1;
  const double *pos, *frc;
  PyObject *P, *F;
  if (nargs < 4 || nargs > 6) {
    PyErr_SetString(PyExc_TypeError,
                    "belly(base_pos, base_quat, lin_vel, ang_vel[, want_tuples[, dt]])");
    return NULL;
  }
  if (nargs >= 5 && (want = PyObject_IsTrue(args[4])) < 0) return NULL;
  if (nargs == 6) {
    dt = PyFloat_AsDouble(args[5]);
    if (dt == -1.0 && PyErr_Occurred()) return NULL;
    if (!(dt >= 0.0 && dt <= 1.0)) {
      format_error(PyExc_ValueError, "belly: dt = %g s is invalid: must be in [0, 1]", dt);
      return NULL;
    }
  }
  if (read_base(args, bp, bq, bv, bw) < 0) return NULL;
  contact = belly_core(self, bp, bq, bv, bw, dt);
  if (contact < 0) return NULL;
  if (k == 0) {
    if (!want) Py_RETURN_NONE;
    return Py_BuildValue("(()())");
  }
  if (!want) Py_RETURN_NONE; /* drive()'s lumped mode takes the forces from belly_buf */
  pos = self->belly_buf;
  frc = pos + 6 * k;
  P = PyTuple_New(contact);
  F = PyTuple_New(contact);
  if (!P || !F) {
    Py_XDECREF(P);
    Py_XDECREF(F);
    return NULL;
  }
  for (i = 0; i < k && m < contact; i++) {
    if (frc[3 * i] == 0.0 && frc[3 * i + 1] == 0.0 && frc[3 * i + 2] == 0.0) continue;
    PyTuple_SET_ITEM(P, m, tuple3(pos + 3 * i));
    PyTuple_SET_ITEM(F, m, tuple3(frc + 3 * i));
    m++;
  }
  if (m < contact) { /* a contact point with an exactly zero force: shrink */
    if (_PyTuple_Resize(&P, m) < 0 || _PyTuple_Resize(&F, m) < 0) {
      Py_XDECREF(P);
      Py_XDECREF(F);
      return NULL;
    }
  }
  return Py_BuildValue("(NN)", P, F);
}

PyDoc_STRVAR(set_motors_doc,
             "set_motors(motors, wheels)\n\n"
             "motors: a MotorModel of nm motors (libwtim's motor model, checked when it was\n"
             "built); wheels: nm distinct indices in [0, n), each motor's wheel in compute()'s\n"
             "order.  A motor's inertia is its wheel's axle inertia with the reflected rotor\n"
             "inertia [kg m^2] (0: explicit coupling).  Resets the motor state.");

static PyObject* coupler_set_motors(Coupler* self, PyObject* args) {
  PyObject *model, *wheels_obj, *fast;
  const wtimMotor* src;
  int nm, k, j;
  wtimMotor* motors;
  int* wheel;
  wtimMotorState* ms;
  double* synced;
  if (!PyArg_ParseTuple(args, "OO", &model, &wheels_obj)) return NULL;
  if (!(src = motor_model_motors(model, &nm))) return NULL;
  fast = PySequence_Fast(wheels_obj, "wheels must be a sequence of ints");
  if (!fast) return NULL;
  if (PySequence_Fast_GET_SIZE(fast) != nm) {
    PyErr_Format(PyExc_ValueError, "wheels must hold %d indices (one per motor), got %zd", nm,
                 PySequence_Fast_GET_SIZE(fast));
    Py_DECREF(fast);
    return NULL;
  }
  motors = PyMem_Malloc(sizeof(wtimMotor) * nm);
  wheel = PyMem_Malloc(sizeof(int) * nm);
  ms = PyMem_Calloc((size_t)nm, sizeof(wtimMotorState));
  synced = PyMem_Calloc(2 * (size_t)nm, sizeof(double));
  if (!motors || !wheel || !ms || !synced) {
    PyErr_NoMemory();
    goto fail;
  }
  for (k = 0; k < nm; k++) {
    const long wi = PyLong_AsLong(PySequence_Fast_GET_ITEM(fast, k));
    if (wi == -1 && PyErr_Occurred()) goto fail;
    if (wi < 0 || wi >= self->n) {
      PyErr_Format(PyExc_ValueError, "wheels[%d] = %ld is invalid: must be in [0, %d)", k, wi,
                   self->n);
      goto fail;
    }
    for (j = 0; j < k; j++)
      if (wheel[j] == wi) {
        PyErr_Format(PyExc_ValueError, "wheels[%d] = %ld repeats wheels[%d]: one motor per wheel",
                     k, wi, j);
        goto fail;
      }
    wheel[k] = (int)wi;
  }
  Py_DECREF(fast);
  memcpy(motors, src, sizeof(wtimMotor) * nm);
  PyMem_Free(self->motors);
  PyMem_Free(self->motor_wheel);
  PyMem_Free(self->ms);
  PyMem_Free(self->ms_synced);
  self->nm = nm;
  self->motors = motors;
  self->motor_wheel = wheel;
  self->ms = ms;
  self->ms_synced = synced;
  Py_RETURN_NONE;
fail:
  Py_DECREF(fast);
  PyMem_Free(motors);
  PyMem_Free(wheel);
  PyMem_Free(ms);
  PyMem_Free(synced);
  return NULL;
}

/* The implicit wheel step of motor_step (below; the motor model is libwtim's, wtim_motor.h).
 * Modes: 0 speed (PI loop, cmd = wheel speed [rad/s]), 1 torque (cmd = wheel torque [N m]),
 * 2 current (cmd = [A]), 3 voltage (cmd = [V]).  w = wheel speed [rad/s].
 *
 * Semi-implicit coupling.  Before its limits the command law gives a motor torque tau_u that
 * falls with wheel speed at the slope -D (back-EMF and the PI loop's kp in speed mode, viscous
 * friction); the soil's torque about the axle tau_ext falls with spin at -Ds (steep at low
 * speed, where slip changes fast).  Bullet holds both over the step, which is explicit and
 * unstable for dt > ~2 J / (D + Ds): 4-7 ms for the shipped rovers' PI loops, and a relay
 * oscillation between the current limits when it saturates.  With the wheel's axle inertia J
 * (reflected rotor inertia included), the wheel's own spin equation is integrated by backward
 * Euler on both slopes,
 *     J dw = dt (tau_u + tau_ext - (D + Ds) dw),   tau = tau_u - D dw - Ds dw,
 * the Ds dw term standing in for the soil torque's change over the step (Ds a secant over the
 * change the step would make, from two planar evaluations), and only then is the torque clipped
 * to the voltage and current limits at the present speed.  For (D + Ds) dt / J
 * -> 0 this is the explicit motor step.  Current, voltage and power are those of the
 * applied torque.  J = 0 gives the explicit step. */
/* Options of the planar evaluations behind the implicit steps' slopes: no side walls and at
 * most 2 points (Gauss) / intervals (Simpson) per theta segment.  The slopes are secants, the
 * difference of two evaluations with the same rule, so the rule's error cancels to first order;
 * they set only the implicit corrections, never the explicit forces (compute()'s, at the
 * user's options).  Halves the cost of the 2-6 planar evaluations per wheel and step. */
static wtimOptions slope_options(const Coupler* self) {
  wtimOptions o = self->opt;
  o.side_walls = 0;
  if (o.n_theta > 2) o.n_theta = 2;
  return o;
}

/* Secant slope -d(soil torque about the axle)/d(spin) of wheel wi over the spin change dw
 * (signed), from its planar state; 0 if unknown or negative. */
static double soil_slope(Coupler* self, int wi, double dw) {
  const wtimOptions o2 = slope_options(self);
  wtimState st;
  wtimResult r0, r1;
  double d;
  if (!self->have_state || !self->planar_ok[wi]) return 0.0;
  st = self->planar[wi];
  if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, &o2, &st, &r0, NULL) !=
      WTIM_OK)
    return 0.0;
  st.w[1] += dw;
  if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, &o2, &st, &r1, NULL) !=
      WTIM_OK)
    return 0.0;
  d = -(r1.torque[1] - r0.torque[1]) / dw;
  return d > 0.0 ? d : 0.0;
}

/* Coupled backward-Euler step of a wheel's spin w and its share of the rover's travel v (along
 * its x2 axis): the soil's drawbar force and torque depend on both, steeply near standstill
 * (rates in WTIM), and a wheel at rest rang period-2 when only the spin was implicit:
 *     m dv = dt (Fx + G + Fx_v dv + Fx_w dw)
 *     J dw = dt (tau_u + tau_s - D dw + Ts_v dv + Ts_w dw)
 * with m the wheel's share of the rover's mass, G the other forces on it (from the last step's
 * measured acceleration), the four slopes secants over the explicit step's changes (planar
 * state, three evaluations), D the motor law's slope.  The soil's corrections Fx_v dv + Fx_w dw
 * (along x2) and Ts_v dv + Ts_w dw (about the axle) are stored for the caller to apply; the
 * motor torque is tau_u - D dw.  Returns 0 (nothing done) when the wheel is not in contact or
 * has no mass share. */
/* Backward-Euler step of a wheel's share of the rover's motion along the ground normal N.
 * At standstill WTIM's shear displacement is the shear rate over max(|wy|, |vx|/r, omega_reg),
 * so the rim shear acts on the vertical velocity as a stiff damper (~4e3 N s/m per Husky wheel
 * on dry sand): held explicitly over a step it rang period-2 (Fz alternating by 25-57 %) at
 * dt >= 2 m/c, 5 ms on dry sand, lunar soil and FJS-1.  As coupled_step along x2:
 *     m dvn = dt (Fn + Gn + Fn_v dvn),   Fn_v = dFn/dvn a secant over the explicit change,
 * from the planar state (r0 given) and one more evaluation; the correction Fn_v dvn along N is
 * added to C (bounded by the forces at hand, as the x2 step's). */
/* normal_step's numbers before its evaluation, changing nothing: the normal speed vn and force
 * Fn, the other forces G, the speed change dvs it perturbs by, and the perturbed state. */
typedef struct {
  double vn, Fn, G, dvs;
  wtimState st;
} NormalSetup;

static void normal_setup(const Coupler* self, int wi, double dt, NormalSetup* ns) {
  const double* T = self->tr + 4 * wi;
  const double* V = self->trn + 3 * wi;
  const double* N = self->nrm + 3 * wi;
  const double* vw = self->buf + 6 * self->n + 3 * wi;
  const double* f0 = self->buf + 12 * self->n + 3 * wi;
  const double m = T[0];
  const double vn = vw[0] * N[0] + vw[1] * N[1] + vw[2] * N[2];
  const double Fn = f0[0] * N[0] + f0[1] * N[1] + f0[2] * N[2];
  double G, dv0;
  G = V[2] != 0.0 ? m * (vn - V[0]) / dt - V[1] : -m * self->gravity * N[2];
  {
    const double gmax = m * self->gravity + fabs(Fn);
    if (!isfinite(G)) G = 0.0;
    if (fabs(G) > gmax) G = copysign(gmax, G);
  }
  dv0 = dt * (Fn + G) / m;
  ns->vn = vn;
  ns->Fn = Fn;
  ns->G = G;
  ns->dvs = fabs(dv0) > 1e-5 ? dv0 : (dv0 < 0.0 ? -1e-5 : 1e-5);
  ns->st = self->planar[wi];
  ns->st.v[2] += ns->dvs;
}

/* normal_step's history update, done before its evaluation (it stays if that fails). */
static void normal_history(Coupler* self, int wi, const NormalSetup* ns) {
  double* V = self->trn + 3 * wi;
  V[0] = ns->vn;
  V[1] = ns->Fn;
  V[2] = 1.0;
}

/* normal_step after its evaluation r1 (r0: the unperturbed one). */
static void normal_finish(Coupler* self, int wi, double dt, const NormalSetup* ns,
                          const wtimResult* r0, const wtimResult* r1) {
  const double m = self->tr[4 * wi];
  double* V = self->trn + 3 * wi;
  const double* N = self->nrm + 3 * wi;
  double* C = self->corr + 6 * wi;
  const double Fn = ns->Fn, G = ns->G;
  double a, dv, dF;
  a = (r1->force[2] - r0->force[2]) / ns->dvs;
  if (!(a < 0.0) || !isfinite(a)) return; /* only a damper is made implicit */
  dv = dt * (Fn + G) / (m - dt * a);
  dF = a * dv;
  {
    const double fmax_ = fabs(Fn) + fabs(r0->force[2]) + 1e-9;
    if (!isfinite(dF)) return;
    if (fabs(dF) > fmax_) dF = copysign(fmax_, dF);
  }
  C[0] += dF * N[0];
  C[1] += dF * N[1];
  C[2] += dF * N[2];
  V[1] = Fn + dF;
}

static void normal_step(Coupler* self, int wi, double dt, const wtimOptions* o2,
                        const wtimResult* r0) {
  NormalSetup ns;
  wtimResult r1;
  normal_setup(self, wi, dt, &ns);
  normal_history(self, wi, &ns);
  if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, o2, &ns.st, &r1, NULL) != WTIM_OK)
    return;
  normal_finish(self, wi, dt, &ns, r0, &r1);
}

static int coupled_step(Coupler* self, int wi, double tau_u, double D, double J, double tau_s,
                        double dt, double* tau_motor) {
  double* T = self->tr + 4 * wi;
  const double* X = self->x2w + 4 * wi;
  const double m = T[0];
  const double* a = self->buf + 3 * self->n + 3 * wi;
  double* C = self->corr + 6 * wi;
  const wtimOptions o2 = slope_options(self);
  wtimState st;
  wtimResult r0, r1, r2;
  double vx, Fx, G, dv0, dw0, dvs, dws, a11, a12, b21, b22, A00, A01, A10, A11, det, dv, dw, dF,
      dT;
  int k;
  for (k = 0; k < 6; k++) C[k] = 0.0;
  if (!self->have_state || !self->planar_ok[wi] || !(m > 0.0) || !(J > 0.0)) {
    T[3] = 0.0;
    self->trn[3 * wi + 2] = 0.0;
    return 0;
  }
  st = self->planar[wi];
  vx = st.v[0];
  /* at cruise (travel and rim speed both above 0.2 m/s) the soil's slopes against travel are
   * mild (dt Fx_v / m < ~0.2 for the shipped rovers) and the spin-only step suffices */
  if (fabs(vx) > 0.2 && fabs(st.w[1] * self->wheels[wi].r) > 0.2) {
    T[3] = 0.0;
    self->trn[3 * wi + 2] = 0.0;
    return 0;
  }
  Fx = X[3];
  G = T[3] != 0.0 ? m * (vx - T[1]) / dt - T[2] : 0.0;
  /* the other forces on this wheel's share: bounded by its weight and the soil force (the
   * estimate from one step's velocity change is noisy when contacts switch) */
  {
    const double gmax = m * self->gravity + fabs(Fx);
    if (!isfinite(G)) G = 0.0;
    if (fabs(G) > gmax) G = copysign(gmax, G);
  }
  dv0 = dt * (Fx + G) / m;
  dw0 = dt * (tau_u + tau_s) / (J + dt * D);
  dvs = fabs(dv0) > 1e-4 ? dv0 : (dv0 < 0.0 ? -1e-4 : 1e-4);
  dws = fabs(dw0) > 1e-4 * (1.0 + fabs(st.w[1])) ? dw0
                                                   : (dw0 < 0.0 ? -1e-4 : 1e-4) * (1.0 + fabs(st.w[1]));
  {
    /* the four evaluations (unperturbed, normal, travel, spin) in one batch: the options, soil
     * and wheel are checked once instead of four times; the results are those of one call
     * each, and if any fails, the calls are made one by one as before (the same outcome) */
    static const int same[4] = {0, 0, 0, 0};
    NormalSetup ns;
    wtimState sts[4];
    wtimResult rs[4];
    int bad = 0;
    normal_setup(self, wi, dt, &ns);
    sts[0] = st;
    sts[1] = ns.st;
    sts[2] = st;
    sts[2].v[0] = vx + dvs;
    sts[3] = st;
    sts[3].w[1] = self->planar[wi].w[1] + dws;
    if (wtim_forces_batch(4, wheel_soil(self, wi), same, self->wheels + wi, same, &o2, sts, rs,
                          &bad, NULL) == WTIM_OK) {
      r0 = rs[0];
      normal_history(self, wi, &ns);
      normal_finish(self, wi, dt, &ns, &rs[0], &rs[1]);
      r1 = rs[2];
      r2 = rs[3];
    } else {
      if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, &o2, &st, &r0, NULL) !=
          WTIM_OK)
        return 0;
      normal_step(self, wi, dt, &o2, &r0);
      st.v[0] = vx + dvs;
      if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, &o2, &st, &r1, NULL) !=
          WTIM_OK)
        return 0;
      st.v[0] = vx;
      st.w[1] = self->planar[wi].w[1] + dws;
      if (wtim_forces(wheel_soil(self, wi), self->wheels + wi, &o2, &st, &r2, NULL) !=
          WTIM_OK)
        return 0;
    }
  }
  a11 = (r1.force[0] - r0.force[0]) / dvs;
  b21 = (r1.torque[1] - r0.torque[1]) / dvs;
  a12 = (r2.force[0] - r0.force[0]) / dws;
  b22 = (r2.torque[1] - r0.torque[1]) / dws;
  A00 = m - dt * a11;
  A01 = -dt * a12;
  A10 = -dt * b21;
  A11 = J + dt * D - dt * b22;
  det = A00 * A11 - A01 * A10;
  if (!(det > 1e-9 * m * J) || !isfinite(det)) return 0;
  dv = dt * ((Fx + G) * A11 - A01 * (tau_u + tau_s)) / det;
  dw = dt * (A00 * (tau_u + tau_s) - A10 * (Fx + G)) / det;
  dF = a11 * dv + a12 * dw;
  dT = b21 * dv + b22 * dw;
  if (!isfinite(dF) || !isfinite(dT)) return 0;
  /* the implicit step only relaxes the soil force towards its end-of-step value: it never adds
   * more than the explicit force itself (that guards against a bad estimate of G, e.g. while
   * the belly or another body carries the chassis) */
  {
    const double fmax_ = fabs(Fx) + fabs(r0.force[0]) + 1e-9;
    const double tmax_ = fabs(tau_s) + fabs(r0.torque[1]) + 1e-9;
    if (fabs(dF) > fmax_) dF = copysign(fmax_, dF);
    if (fabs(dT) > tmax_) dT = copysign(tmax_, dT);
  }
  for (k = 0; k < 3; k++) {
    C[k] += dF * X[k]; /* on top of normal_step's correction along N */
    C[3 + k] = dT * a[k];
  }
  T[1] = vx;
  T[2] = Fx + dF;
  T[3] = 1.0;
  {
    /* the motor's own implicit correction only relaxes: never more than the forces at hand
     * (H12: a braked wheel whose load jumped 23 -> 530 N was spun up to +3 rad/s) */
    double cm = -D * dw;
    const double cmax = fabs(tau_u) + fabs(tau_s) + 1e-9;
    if (fabs(cm) > cmax) cm = copysign(cmax, cm);
    *tau_motor = tau_u + cm;
  }
  return 1;
}

PyDoc_STRVAR(set_mobility_doc,
             "set_mobility(W)\n\n"
             "For an articulated suspension: the mobility W = G M^-1 G^T (4n, 4n) of, per wheel i\n"
             "(rows 4 i .. 4 i + 3), its centre's velocity along its x2 axis and along the ground\n"
             "normal, its angular velocity about its axle, and its joint speed, at the present\n"
             "configuration (wtim_gym.sim.rover_assets.wheel_mobility): the response of these\n"
             "rates to a force along x2 or N at the centre, a torque about the axle on the wheel\n"
             "and a torque on the joint.  drive() then makes the soil's rate dependence and the\n"
             "motors' slopes implicit for all wheels in one coupled step (mobility_step).  None\n"
             "switches it off.  Refresh it as the suspension moves; the step's history is kept.");

static void mobility_free(Coupler* self) {
  PyMem_Free(self->mob);
  PyMem_Free(self->mob_pre);
  PyMem_Free(self->mob_hist);
  PyMem_Free(self->mob_work);
  self->mob = self->mob_pre = self->mob_hist = self->mob_work = NULL;
  self->mob_have_hist = 0;
}

static PyObject* coupler_set_mobility(Coupler* self, PyObject* arg) {
  const int m = MOB_NC * self->n;
  PyArrayObject* W;
  int k;
  if (arg == Py_None) {
    mobility_free(self);
    Py_RETURN_NONE;
  }
  W = (PyArrayObject*)PyArray_FROMANY(arg, NPY_DOUBLE, 2, 2, NPY_ARRAY_CARRAY_RO);
  if (!W || PyArray_DIM(W, 0) != m || PyArray_DIM(W, 1) != m) {
    Py_XDECREF(W);
    PyErr_Clear();
    PyErr_Format(PyExc_ValueError, "mobility must be None or a float64 array of shape (%d, %d)",
                 m, m);
    return NULL;
  }
  for (k = 0; k < m * m; k++) {
    const double x = ((const double*)PyArray_DATA(W))[k];
    if (!isfinite(x) || (k % (m + 1) == 0 && !(x > 0.0))) {
      Py_DECREF(W);
      format_error(PyExc_ValueError, "mobility: entry (%d, %d) = %g must be finite (and > 0 on "
                   "the diagonal)", k / m, k % m, x);
      return NULL;
    }
  }
  if (!self->mob) {
    self->mob = PyMem_Calloc((size_t)m * m, sizeof(double));
    self->mob_pre = PyMem_Calloc((size_t)2 * self->n, sizeof(double));
    self->mob_hist = PyMem_Calloc((size_t)2 * m, sizeof(double));
    self->mob_work = PyMem_Calloc((size_t)m * (m + 1) + (size_t)16 * self->n + 4 * (size_t)m,
                                  sizeof(double));
    self->mob_have_hist = 0;
    if (!self->mob || !self->mob_pre || !self->mob_hist || !self->mob_work) {
      Py_DECREF(W);
      mobility_free(self);
      return PyErr_NoMemory();
    }
  }
  memcpy(self->mob, PyArray_DATA(W), sizeof(double) * m * m);
  Py_DECREF(W);
  Py_RETURN_NONE;
}

/* Solve A x = b in place by Gaussian elimination with partial pivoting; A is (m, m + 1) with b
 * as its last column, x overwrites it.  Returns 0 if singular. */
static int solve_dense(double* A, int m) {
  const int w = m + 1;
  int i, j, k;
  for (k = 0; k < m; k++) {
    int piv = k;
    double best = fabs(A[k * w + k]);
    for (i = k + 1; i < m; i++)
      if (fabs(A[i * w + k]) > best) {
        best = fabs(A[i * w + k]);
        piv = i;
      }
    if (!(best > 1e-300)) return 0;
    if (piv != k)
      for (j = k; j < w; j++) {
        const double t = A[k * w + j];
        A[k * w + j] = A[piv * w + j];
        A[piv * w + j] = t;
      }
    for (i = k + 1; i < m; i++) {
      const double f = A[i * w + k] / A[k * w + k];
      if (f == 0.0) continue;
      for (j = k; j < w; j++) A[i * w + j] -= f * A[k * w + j];
    }
  }
  for (k = m - 1; k >= 0; k--) {
    double x = A[k * w + m];
    for (j = k + 1; j < m; j++) x -= A[k * w + j] * A[j * w + m];
    A[k * w + m] = x / A[k * w + k];
    if (!isfinite(A[k * w + m])) return 0;
  }
  return 1;
}

static int motor_of(const Coupler* self, int wi) {
  int k;
  for (k = 0; k < self->nm; k++)
    if (self->motor_wheel[k] == wi) return k;
  return -1;
}

/* Coupled backward-Euler step of an articulated suspension (MER's rocker-bogie), all wheels at
 * once.  coupled_step and normal_step give each wheel of a rigid chassis its share M/n of one
 * rigid body; on a rocker-bogie a wheel's travel and normal motion are its bogie's and rocker's,
 * coupled to the other wheels (a bogie wheel pushed down lifts its partner; a torque on a wheel
 * turns its bogie), and with any per-wheel mass it still rang period-2 (Fz +-10-40 %).  Per
 * wheel, y = (travel speed along x2, speed along N, spin about the axle, joint speed) and
 * phi = (soil force along x2, along N, soil torque about the axle, motor torque on the joint);
 * W (set_mobility) maps phi to dy/dt.  The soil's slopes against its own wheel's travel, normal
 * speed and spin (secants over the explicit step's changes, planar state, four evaluations; the
 * normal one only where it is a damper, with compute()'s damping -c vn added: a damper of the
 * same kind) and the motor law's -D against joint speed form the block-diagonal S, and b is the
 * rest's share of dy/dt (gravity, constraints, lateral forces: the last step's measured
 * change less W times the last applied phi):
 *     (I - dt W S) dy = dt (W phi + b),   dphi = S dy.
 * The soil corrections go into corr, the motor torques tau_u - D dqj into mob_pre, bounded as
 * coupled_step's.  Wheels out of contact or at cruise (travel and rim speed above 0.2 m/s)
 * keep explicit soil forces.  The first step after a reset only records the history. */
static void mobility_step(Coupler* self, const double* wspeed, const double* cmd, int mode,
                          double dt) {
  const int n = self->n, m = MOB_NC * n, w1 = m + 1;
  double* A = self->mob_work;
  double* sl = A + (size_t)m * w1; /* per wheel 16: a11 a12 b21 b22 an D tau_u active, ... */
  double* y = sl + 16 * n;
  double* phi = y + m;
  double* b = phi + m;
  double* H = self->mob_hist; /* last y (m), last applied phi (m) */
  const double* W = self->mob;
  double* dyp = b + m; /* the first pass's solution */
  int i, j, k, pass, have = self->mob_have_hist;
  const wtimOptions o2 = slope_options(self);
  for (i = 0; i < n; i++) {
    double* C = self->corr + 6 * i;
    for (k = 0; k < 6; k++) C[k] = 0.0;
    self->mob_pre[2 * i + 1] = 0.0;
  }
  if (!self->have_state) {
    self->mob_have_hist = 0;
    return;
  }
  for (i = 0; i < n; i++) {
    const double* X = self->x2w + 4 * i;
    const double* N = self->nrm + 3 * i;
    const double* ax = self->buf + 3 * n + 3 * i;
    const double* vw = self->buf + 6 * n + 3 * i;
    const double* ww = self->buf + 9 * n + 3 * i;
    const double* fw = self->buf + 12 * n + 3 * i;
    const double* tw = self->buf + 15 * n + 3 * i;
    const int mk = motor_of(self, i);
    double* yi = y + MOB_NC * i;
    double* pi = phi + MOB_NC * i;
    double* q = sl + 16 * i;
    for (k = 0; k < 16; k++) q[k] = 0.0;
    if (self->planar_ok[i]) {
      const double Y[3] = {N[1] * X[2] - N[2] * X[1], N[2] * X[0] - N[0] * X[2],
                           N[0] * X[1] - N[1] * X[0]}; /* y2 = N x x2 */
      yi[0] = vw[0] * X[0] + vw[1] * X[1] + vw[2] * X[2];
      yi[1] = vw[0] * N[0] + vw[1] * N[1] + vw[2] * N[2];
      /* lateral: at the rim's bottom (the lateral shear acts there, a radius below the
       * centre; its moment about x2 rolls the suspension) */
      yi[4] = vw[0] * Y[0] + vw[1] * Y[1] + vw[2] * Y[2] +
              self->wheels[i].r * (ww[0] * X[0] + ww[1] * X[1] + ww[2] * X[2]);
      pi[0] = X[3];
      pi[1] = fw[0] * N[0] + fw[1] * N[1] + fw[2] * N[2];
      pi[4] = fw[0] * Y[0] + fw[1] * Y[1] + fw[2] * Y[2];
    } else { /* no contact: no soil force, and these rates are unused */
      yi[0] = H[MOB_NC * i];
      yi[1] = H[MOB_NC * i + 1];
      yi[4] = H[MOB_NC * i + 4];
      pi[0] = pi[1] = pi[4] = 0.0;
    }
    yi[2] = ww[0] * ax[0] + ww[1] * ax[1] + ww[2] * ax[2];
    pi[2] = tw[0] * ax[0] + tw[1] * ax[1] + tw[2] * ax[2];
    yi[3] = mk >= 0 ? wspeed[mk] : H[MOB_NC * i + 3];
    pi[3] = 0.0;
    if (mk >= 0) {
      wtimMotorDemand law;
      wtim_motor_law(self->motors + mk, self->ms + mk, (wtimMotorMode)mode, cmd[mk], wspeed[mk],
                     &law);
      q[6] = law.torque;
      q[5] = law.slope;
      pi[3] = q[6];
    }
  }
  /* b: the measured change less the applied phi's share of it (last step) */
  for (j = 0; j < m; j++) {
    double wf = 0.0;
    for (k = 0; k < m; k++) wf += W[j * m + k] * H[m + k];
    b[j] = (y[j] - H[j]) / dt - wf;
    if (!isfinite(b[j])) have = 0;
  }
  memcpy(H, y, sizeof(double) * m);
  memcpy(H + m, phi, sizeof(double) * m);
  self->mob_have_hist = 1;
  if (!have) return;
  /* two passes: the soil's slopes as secants over the explicit step's changes, then over the
   * first solve's (the explicit change overshoots far where the soil force saturates, and
   * the secant over it is too shallow: the first solve alone still flipped the sign of
   * MER's yaw rate every step) */
  for (pass = 0; pass < MOB_PASSES; pass++) {
  /* the soil's slopes per wheel; the motor's D always */
  for (i = 0; i < n; i++) {
    double* q = sl + 16 * i;
    wtimState st;
    wtimResult r0, r1, r2, r3, r4, r5;
    double dy0[MOB_NC], dvs, dns, dws, dls, an;
    if (motor_of(self, i) >= 0) q[7] = 1.0; /* the motor's slope: always */
    if (!self->planar_ok[i]) continue;
    st = self->planar[i];
    if (fabs(st.v[0]) > 0.2 && fabs(st.w[1] * self->wheels[i].r) > 0.2) continue;
    for (j = 0; j < MOB_NC; j++) {
      double acc = b[MOB_NC * i + j];
      for (k = 0; k < m; k++) acc += W[(MOB_NC * i + j) * m + k] * phi[k];
      dy0[j] = pass == 0 ? dt * acc : dyp[MOB_NC * i + j];
    }
    dvs = fabs(dy0[0]) > 1e-4 ? dy0[0] : (dy0[0] < 0.0 ? -1e-4 : 1e-4);
    dns = fabs(dy0[1]) > 1e-5 ? dy0[1] : (dy0[1] < 0.0 ? -1e-5 : 1e-5);
    dls = fabs(dy0[4]) > 1e-4 ? dy0[4] : (dy0[4] < 0.0 ? -1e-4 : 1e-4);
    {
      const double fl = 1e-4 * (1.0 + fabs(st.w[1]));
      dws = fabs(dy0[2]) > fl ? dy0[2] : (dy0[2] < 0.0 ? -fl : fl);
    }
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r0, NULL) !=
        WTIM_OK)
      continue;
    st.v[0] += dvs;
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r1, NULL) !=
        WTIM_OK)
      continue;
    st.v[0] = self->planar[i].v[0];
    st.v[2] += dns;
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r3, NULL) !=
        WTIM_OK)
      continue;
    st.v[2] = self->planar[i].v[2];
    st.w[1] += dws;
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r2, NULL) !=
        WTIM_OK)
      continue;
    /* lateral: from the wheel's true lateral speed (the planar state has none) */
    st.w[1] = self->planar[i].w[1];
    st.v[1] = y[MOB_NC * i + 4];
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r4, NULL) !=
        WTIM_OK)
      continue;
    st.v[1] += dls;
    if (wtim_forces(wheel_soil(self, i), self->wheels + i, &o2, &st, &r5, NULL) !=
        WTIM_OK)
      continue;
    q[8] = (r5.force[1] - r4.force[1]) / dls;
    q[9] = (r5.torque[0] - r4.torque[0]) / dls;
    if (!(q[8] < 0.0) || !isfinite(q[8]) || !isfinite(q[9])) q[8] = q[9] = 0.0;
    an = (r3.force[2] - r0.force[2]) / dns;
    if (!(an < 0.0) || !isfinite(an)) an = 0.0; /* only a damper is made implicit */
    if (self->damping[i] > 0.0) {
      double ramp = self->res[i].sinkage / self->damp_ref[i];
      ramp = ramp < 0.0 ? 0.0 : (ramp > 1.0 ? 1.0 : ramp);
      an -= self->damping[i] * ramp;
    }
    q[0] = (r1.force[0] - r0.force[0]) / dvs;
    q[1] = (r2.force[0] - r0.force[0]) / dws;
    q[2] = (r1.torque[1] - r0.torque[1]) / dvs;
    q[3] = (r2.torque[1] - r0.torque[1]) / dws;
    q[4] = an;
    if (!isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2]) || !isfinite(q[3])) {
      q[0] = q[1] = q[2] = q[3] = q[4] = 0.0;
      continue;
    }
    q[7] = 2.0;
  }
  /* (I - dt W S) dy = dt (W phi + b); S's columns per wheel: (x, n, w, j) */
  for (j = 0; j < m; j++) {
    double r = b[j];
    for (k = 0; k < m; k++) r += W[j * m + k] * phi[k];
    for (k = 0; k < m; k++) A[j * w1 + k] = j == k ? 1.0 : 0.0;
    for (i = 0; i < n; i++) {
      const double* q = sl + 16 * i;
      const double* Wr = W + j * m + MOB_NC * i;
      double* Ar = A + j * w1 + MOB_NC * i;
      if (q[7] == 0.0) continue;
      /* (W S)_{j, 4i + c} = sum_r W_{j, 4i + r} S_{r c}, S = [[a11 0 a12 0] [0 an 0 0]
       * [b21 0 b22 0] [0 0 0 -D]] */
      Ar[0] -= dt * (Wr[0] * q[0] + Wr[2] * q[2]);
      Ar[1] -= dt * (Wr[1] * q[4]);
      Ar[2] -= dt * (Wr[0] * q[1] + Wr[2] * q[3]);
      Ar[3] -= dt * (-Wr[3] * q[5]);
      Ar[4] -= dt * (Wr[4] * q[8]);
    }
    A[j * w1 + m] = dt * r;
  }
  if (!solve_dense(A, m)) return;
  for (j = 0; j < m; j++) dyp[j] = A[j * w1 + m];
  }
  for (i = 0; i < n; i++) {
    const double* q = sl + 16 * i;
    const double* X = self->x2w + 4 * i;
    const double* N = self->nrm + 3 * i;
    const double* ax = self->buf + 3 * n + 3 * i;
    const double* pi = phi + MOB_NC * i;
    const double* dy = A + (size_t)MOB_NC * i * w1 + m; /* dy[c * w1] */
    double* C = self->corr + 6 * i;
    const double dvx = dy[0], dvn = dy[w1], dw = dy[2 * w1], dq = dy[3 * w1], dvl = dy[4 * w1];
    double dF = q[0] * dvx + q[1] * dw, dN = q[4] * dvn, dT = q[2] * dvx + q[3] * dw,
           dL = q[8] * dvl, dTl = q[9] * dvl;
    if (q[7] == 0.0) continue;
    if (q[7] == 2.0 && isfinite(dF) && isfinite(dN) && isfinite(dT) && isfinite(dL)) {
      /* as coupled_step: the implicit step only relaxes the soil's forces towards their
       * end-of-step values, never by more than the forces at hand */
      const double fmax_ = 2.0 * fabs(pi[0]) + 1e-9, nmax_ = 2.0 * fabs(pi[1]) + 1e-9,
                   tmax_ = 2.0 * fabs(pi[2]) + 1e-9, lmax_ = 2.0 * fabs(pi[4]) + 1e-9;
      const double Y[3] = {N[1] * X[2] - N[2] * X[1], N[2] * X[0] - N[0] * X[2],
                           N[0] * X[1] - N[1] * X[0]};
      if (fabs(dL) > lmax_) {
        dTl *= lmax_ / fabs(dL);
        dL = copysign(lmax_, dL);
      }
      if (!isfinite(dTl)) dTl = 0.0;
      if (fabs(dF) > fmax_) dF = copysign(fmax_, dF);
      if (fabs(dN) > nmax_) dN = copysign(nmax_, dN);
      if (fabs(dT) > tmax_) dT = copysign(tmax_, dT);
      for (k = 0; k < 3; k++) {
        C[k] = dF * X[k] + dN * N[k] + dL * Y[k];
        C[3 + k] = dT * ax[k] + dTl * X[k];
      }
      H[m + MOB_NC * i] = pi[0] + dF;
      H[m + MOB_NC * i + 1] = pi[1] + dN;
      H[m + MOB_NC * i + 2] = pi[2] + dT;
      H[m + MOB_NC * i + 4] = pi[4] + dL;
    }
    if (isfinite(dq)) {
      /* the motor's own correction, bounded as in coupled_step */
      double cm = -q[5] * dq;
      const double cmax = fabs(q[6]) + fabs(pi[2]) + 1e-9;
      if (fabs(cm) > cmax) cm = copysign(cmax, cm);
      self->mob_pre[2 * i] = q[6] + cm;
      self->mob_pre[2 * i + 1] = 1.0;
    }
  }
}

/* After the motors' limits: the applied motor torques into the history of mobility_step. */
static void mobility_applied(Coupler* self) {
  int k;
  if (!self->mob || !self->mob_have_hist) return;
  for (k = 0; k < self->nm; k++) {
    const int wi = self->motor_wheel[k];
    self->mob_hist[MOB_NC * self->n + MOB_NC * wi + 3] = self->ms[k].torque;
  }
}

/* One motor step (wtim_motor.h): the command law bounded by the limits, the implicit wheel
 * step for the torque, then the voltage, limits, outputs and integrator.  The implicit step is
 * the suspension's coupled one (mobility_step) when it ran, else coupled_step (this wheel's
 * soil and motor slopes, with the belly), else the wheel spinning alone against the soil's
 * torque tau_ext. */
static double motor_step(Coupler* self, int wi, const wtimMotor* m, wtimMotorState* S, int mode,
                         double cmd, double w, double dt, double tau_ext) {
  wtimMotorDemand d;
  double tau = 0.0;
  wtim_motor_demand(m, S, (wtimMotorMode)mode, cmd, w, &d);
  if (m->inertia > 0.0) {
    const double J = m->inertia;
    if (self->mob_pre && self->mob_pre[2 * wi + 1] != 0.0) {
      tau = self->mob_pre[2 * wi]; /* the suspension's coupled step (mobility_step) */
    } else if (!coupled_step(self, wi, d.torque, d.slope, J, tau_ext, dt, &tau)) {
      /* spin alone: the soil's slope as a secant over the spin change the step would make */
      const double dw0 = dt * (d.torque + tau_ext) / (J + dt * d.slope);
      const double floor_ = 1e-4 * (1.0 + fabs(w));
      const double dws = fabs(dw0) > floor_ ? dw0 : (dw0 < 0.0 ? -floor_ : floor_);
      const double d_soil = soil_slope(self, wi, dws);
      const double dw = dt * (d.torque + tau_ext) / (J + dt * (d.slope + d_soil));
      tau = d.torque - (d.slope + d_soil) * dw;
    }
  }
  return wtim_motor_apply(m, S, (wtimMotorMode)mode, w, dt, &d, tau);
}

PyDoc_STRVAR(drive_doc,
             "drive(joint_states, commands, mode, dt[, com]) -> (motor torques, forces, torques)\n\n"
             "Motor torques [N m] per driven joint; forces, torques: per wheel the world-frame\n"
             "soil force [N] and torque [N m] to apply at the wheel centres: compute()'s with\n"
             "the coupled implicit step's corrections (apply these instead of compute()'s).\n"
             "joint_states: pybullet getJointStates of the driven joints; commands: (nm,)\n"
             "float64 array; mode 0 speed, 1 torque, 2 current.  Steps every motor once and\n"
             "adds V I dt to the energy drawn / returned (see motor_state).\n\n"
             "Lumped mode, with com = the base's centre of mass (world) [m], for a rigid chassis\n"
             "whose every wheel hangs on a revolute joint of the base and is driven by exactly\n"
             "one motor: returns (joint torques, base force, base torque) instead.  Each joint\n"
             "torque is the motor's plus the soil's torque about that wheel's axle; the base\n"
             "force and torque (about com, world) are the sum of the wheels' soil forces and\n"
             "torques (and this step's belly forces if belly() ran since compute()).  With J the\n"
             "Jacobians, a force F through a point of a wheel's axle has the wheel's generalised\n"
             "force J_wheel^T F = J_base^T F (the joint column is axle x 0), and a torque T on\n"
             "the wheel has J_base^T T on the base coordinates plus axle.T on the joint: the\n"
             "motion is that of the per-wheel forces, with 3 Bullet calls instead of 2n+1.");

/* drive()'s work on C arrays: wj (nm,) the driven joints' speeds [rad/s], cmdv (nm,) the
 * commands; tau (nm,) out: the motor torques [N m].  com non-NULL: the lumped mode (the base's
 * centre of mass [m], world frame), which adds each wheel's soil torque about its axle to its
 * joint torque and sums the wheels' (and the belly's) corrected soil wrench about com into
 * Fb [N], Tb [N m].  0, or -1 with a ValueError set. */
/* 0 if drive() can run (lumped: one motor per wheel; set_motors called), or -1 with a
 * ValueError saying which is missing. */
static int drive_ready(const Coupler* self, int lumped) {
  if (lumped && self->nm != self->n) {
    PyErr_Format(PyExc_ValueError, "drive: lumped mode needs one motor per wheel (%d motors, "
                 "%d wheels)", self->nm, self->n);
    return -1;
  }
  if (!self->motors) {
    PyErr_SetString(PyExc_ValueError, "drive: call set_motors first");
    return -1;
  }
  return 0;
}

static int drive_core(Coupler* self, const double* wj, const double* cmdv, int mode, double dt,
                      const double* com, double* tau_out, double Fb[3], double Tb[3]) {
  const int lumped = com != NULL;
  int k;
  if (drive_ready(self, lumped) < 0) return -1;
  if (dt > 0.0 && isfinite(dt)) self->sn_dt = dt;
  if (mode < WTIM_MOTOR_SPEED || mode > WTIM_MOTOR_VOLTAGE || !(dt > 0.0)) {
    format_error(PyExc_ValueError, "mode %d must be in [0, 3] and dt %g > 0", mode, dt);
    return -1;
  }
  if (self->mob && !lumped) {
    /* the articulated suspension's coupled step needs every wheel's speed first */
    double ws[64];
    if (self->nm > 64) {
      PyErr_Format(PyExc_ValueError, "drive: %d motors; the coupled suspension step (set_mobility)"
                   " supports at most 64", self->nm);
      return -1;
    }
    for (k = 0; k < self->nm; k++)
      ws[k] = isfinite(wj[k]) ? wj[k] : 0.0; /* rejected by name in the loop below */
    mobility_step(self, ws, cmdv, mode, dt);
  }
  for (k = 0; k < self->nm; k++) {
    wtimMotorState* S = self->ms + k;
    const double w = wj[k], c = cmdv[k];
    if (!isfinite(w) || !isfinite(c)) {
      format_error(PyExc_ValueError, "motor %d: wheel speed %g and command %g must be finite", k,
                   w, c);
      return -1;
    }
    {
      /* the soil's torque about this wheel's axle, from the last compute() */
      const int wi = self->motor_wheel[k];
      const double* ax = self->buf + 3 * self->n + 3 * wi;
      const double* tq = self->buf + 15 * self->n + 3 * wi;
      const double text = self->have_state ? ax[0] * tq[0] + ax[1] * tq[1] + ax[2] * tq[2] : 0.0;
      tau_out[k] = motor_step(self, wi, self->motors + k, S, mode, c, w, dt, text);
    }
  }
  if (!lumped) {
    mobility_applied(self);
    return 0;
  }
  {
    int i;
    for (k = 0; k < 3; k++) Fb[k] = Tb[k] = 0.0;
    for (k = 0; k < self->nm; k++) {
      const int wi = self->motor_wheel[k];
      const double* p = self->buf + 3 * wi;
      const double* ax = self->buf + 3 * self->n + 3 * wi;
      const double* f0 = self->buf + 12 * self->n + 3 * wi;
      const double* t0 = self->buf + 15 * self->n + 3 * wi;
      const double* c = self->corr + 6 * wi;
      const double ft[3] = {f0[0] + c[0], f0[1] + c[1], f0[2] + c[2]};
      const double tt[3] = {t0[0] + c[3], t0[1] + c[4], t0[2] + c[5]};
      const double r[3] = {p[0] - com[0], p[1] - com[1], p[2] - com[2]};
      const double ta = ax[0] * tt[0] + ax[1] * tt[1] + ax[2] * tt[2];
      tau_out[k] = tau_out[k] + ta;
      wrench_add(Fb, Tb, r, ft, tt);
    }
    if (self->belly_fresh) {
      const double* pos = self->belly_buf;
      const double* frc = pos + 6 * self->nb;
      for (i = 0; i < self->nb; i++) {
        const double* pf = frc + 3 * i;
        const double r[3] = {pos[3 * i] - com[0], pos[3 * i + 1] - com[1],
                             pos[3 * i + 2] - com[2]};
        wrench_add(Fb, Tb, r, pf, NULL);
      }
    }
  }
  return 0;
}

/* commands: a C-contiguous float64 array of shape (nm,), or NULL with a ValueError set. */
static const double* command_data(const Coupler* self, PyObject* a) {
  if (!PyArray_Check(a) || PyArray_TYPE((PyArrayObject*)a) != NPY_DOUBLE ||
      PyArray_NDIM((PyArrayObject*)a) != 1 || PyArray_DIM((PyArrayObject*)a, 0) != self->nm ||
      !PyArray_ISCARRAY_RO((PyArrayObject*)a)) {
    PyErr_Format(PyExc_ValueError, "commands must be a float64 array of shape (%d,)", self->nm);
    return NULL;
  }
  return (const double*)PyArray_DATA((PyArrayObject*)a);
}

static PyObject* coupler_drive(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  PyObject* out;
  const double* cmdv;
  double com[3], Fb[3], Tb[3], *w, *tau;
  int mode;
  double dt;
  const int lumped = nargs == 5;
  if (nargs != 4 && nargs != 5) {
    PyErr_SetString(PyExc_TypeError, "drive(joint_states, commands, mode, dt[, com])");
    return NULL;
  }
  if (lumped && read_vec(args[4], com, 3) < 0) return NULL;
  if (drive_ready(self, lumped) < 0) return NULL;
  if (!(cmdv = command_data(self, args[1]))) return NULL;
  mode = (int)PyLong_AsLong(args[2]);
  dt = PyFloat_AsDouble(args[3]);
  if (PyErr_Occurred()) return NULL;
  w = PyMem_Malloc(sizeof(double) * 2 * (size_t)self->nm);
  if (!w) return PyErr_NoMemory();
  tau = w + self->nm;
  if (joint_speeds(args[0], self->nm, "motors", w) < 0 ||
      drive_core(self, w, cmdv, mode, dt, lumped ? com : NULL, tau, Fb, Tb) < 0) {
    PyMem_Free(w);
    return NULL;
  }
  out = dtuple(tau, self->nm);
  PyMem_Free(w);
  if (!out) return NULL;
  if (lumped) return Py_BuildValue("(NNN)", out, tuple3(Fb), tuple3(Tb));
  {
    /* the soil-force corrections of the coupled step, per wheel (zero where none) */
    PyObject *cf = PyTuple_New(self->n), *ct = PyTuple_New(self->n);
    int i;
    if (!cf || !ct) {
      Py_XDECREF(cf);
      Py_XDECREF(ct);
      Py_DECREF(out);
      return NULL;
    }
    for (i = 0; i < self->n; i++) {
      const double* f0 = self->buf + 12 * self->n + 3 * i;
      const double* t0 = self->buf + 15 * self->n + 3 * i;
      const double* c = self->corr + 6 * i;
      const double ft[3] = {f0[0] + c[0], f0[1] + c[1], f0[2] + c[2]};
      const double tt[3] = {t0[0] + c[3], t0[1] + c[4], t0[2] + c[5]};
      PyTuple_SET_ITEM(cf, i, tuple3(ft));
      PyTuple_SET_ITEM(ct, i, tuple3(tt));
    }
    return Py_BuildValue("(NNN)", out, cf, ct);
  }
}

PyDoc_STRVAR(motor_state_doc,
             "motor_state(out) -> None\n\n"
             "Write (nm, 9) float64: integrator [V], wheel torque [N m], current [A], voltage\n"
             "[V], power V I [W], motor speed [rad/s], saturated (0/1), energy drawn [J],\n"
             "energy returned [J, <= 0] (since set_motors / reset_motors).");

static PyObject* coupler_motor_state(Coupler* self, PyObject* arg) {
  PyArrayObject* a;
  if (!PyArray_Check(arg)) {
    PyErr_SetString(PyExc_TypeError, "out must be a numpy array");
    return NULL;
  }
  a = (PyArrayObject*)arg;
  if (PyArray_TYPE(a) != NPY_DOUBLE || PyArray_NDIM(a) != 2 || PyArray_DIM(a, 0) != self->nm ||
      PyArray_DIM(a, 1) != MS_COUNT || !PyArray_ISCARRAY(a)) {
    PyErr_Format(PyExc_ValueError, "out must be a writable float64 (%d, %d) array", self->nm,
                 MS_COUNT);
    return NULL;
  }
  if (self->ms) memcpy(PyArray_DATA(a), self->ms, sizeof(wtimMotorState) * self->nm);
  Py_RETURN_NONE;
}

static PyObject* coupler_reset_motors(Coupler* self, PyObject* unused) {
  if (self->ms) memset(self->ms, 0, sizeof(wtimMotorState) * self->nm);
  if (self->ms_synced) memset(self->ms_synced, 0, sizeof(double) * 2 * self->nm);
  Py_RETURN_NONE;
}

PyDoc_STRVAR(motor_sync_doc,
             "motor_sync() -> (drawn, returned, power)\n\n"
             "Per motor, as tuples: the energy drawn [J] (>= 0) and returned [J] (<= 0) since the\n"
             "last motor_sync (or set_motors / reset_motors), each max(e - e0, 0.0) and\n"
             "min(e - e0, 0.0) of the counters as Python computes them, and the last step's\n"
             "power V I [W]; the counters' present values become the next call's e0.");

static PyObject* coupler_motor_sync(Coupler* self, PyObject* unused) {
  PyObject *d, *r, *p;
  int k;
  if (!self->ms || !self->ms_synced) {
    PyErr_SetString(PyExc_ValueError, "motor_sync: call set_motors first");
    return NULL;
  }
  d = PyTuple_New(self->nm);
  r = PyTuple_New(self->nm);
  p = PyTuple_New(self->nm);
  if (!d || !r || !p) goto fail;
  for (k = 0; k < self->nm; k++) {
    const wtimMotorState* S = self->ms + k;
    const double* E0 = self->ms_synced + 2 * k;
    const double x = S->energy_drawn - E0[0], y = S->energy_returned - E0[1];
    /* Python's max(x, 0.0) and min(y, 0.0): the first argument unless the second is beyond */
    if (put3(d, r, p, k, PyFloat_FromDouble(0.0 > x ? 0.0 : x),
             PyFloat_FromDouble(0.0 < y ? 0.0 : y), PyFloat_FromDouble(S->power)) < 0)
      goto fail;
  }
  for (k = 0; k < self->nm; k++) {
    self->ms_synced[2 * k] = self->ms[k].energy_drawn;
    self->ms_synced[2 * k + 1] = self->ms[k].energy_returned;
  }
  return Py_BuildValue("(NNN)", d, r, p);
fail:
  Py_XDECREF(d);
  Py_XDECREF(r);
  Py_XDECREF(p);
  return NULL;
}

PyDoc_STRVAR(belly_near_doc,
             "belly_near(base_pos, base_quat) -> bool\n\n"
             "Whether any belly sample point is within 2 cm of the tangent plane of the soil\n"
             "under the base (cheap; lets the caller skip belly() and its velocity query).");

/* belly_near() on C arrays: 1 near the soil, 0 clear of it (its shear state then reset). */
static int belly_near_core(Coupler* self, const double bp[3], const double bq[4]) {
  double hz, N[3], d, lowest = 1e300, extent = 0.0;
  int i;
  if (self->nb == 0) return 0;
  self->grid.h = (const double*)PyArray_DATA(self->heights);
  wtim_grid_query(&self->grid, bp[0], bp[1], &hz, N);
  d = (bp[2] - hz) * N[2];
  for (i = 0; i < self->nb; i++) {
    double q[3], e;
    quat_rotate(bq, self->belly_local + 3 * i, q);
    e = d + q[0] * N[0] + q[1] * N[1] + q[2] * N[2];
    if (e < lowest) lowest = e;
    e = q[0] * q[0] + q[1] * q[1];
    if (e > extent) extent = e;
  }
  /* curvature of the ground within the footprint is not in the tangent plane: allow the
   * height range of the grid over the footprint's radius at the local slope, plus 2 cm */
  if (lowest < 0.02 + sqrt(extent) * sqrt(1.0 - N[2] * N[2])) return 1;
  /* clear of the soil: the next contact shears unsheared soil */
  if (self->belly_shear) memset(self->belly_shear, 0, sizeof(double) * 3 * self->nb);
  return 0;
}

static PyObject* coupler_belly_near(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  double bp[3], bq[4];
  if (nargs != 2) {
    PyErr_SetString(PyExc_TypeError, "belly_near(base_pos, base_quat)");
    return NULL;
  }
  if (read_vec(args[0], bp, 3) < 0 || read_vec(args[1], bq, 4) < 0) return NULL;
  return PyBool_FromLong(belly_near_core(self, bp, bq));
}

PyDoc_STRVAR(belly_state_doc,
             "belly_state() -> (points, forces, shear)\n\n"
             "The belly's last step, as new (k, 3) float64 arrays, world frame: the sample points\n"
             "[m] where belly() last placed them (zero before its first call), the soil's force\n"
             "on each [N] (zero for points out of contact, and all zero\n"
             "when the last step had no belly contact) and the soil's shear displacement under\n"
             "each [m] (the implicit step's state).  A readout: it changes nothing.");

static PyObject* coupler_belly_state(Coupler* self, PyObject* unused) {
  npy_intp dims[2] = {self->nb, 3};
  PyArrayObject *P = (PyArrayObject*)PyArray_ZEROS(2, dims, NPY_DOUBLE, 0);
  PyArrayObject *F = (PyArrayObject*)PyArray_ZEROS(2, dims, NPY_DOUBLE, 0);
  PyArrayObject *S = (PyArrayObject*)PyArray_ZEROS(2, dims, NPY_DOUBLE, 0);
  if (!P || !F || !S) {
    Py_XDECREF(P);
    Py_XDECREF(F);
    Py_XDECREF(S);
    return NULL;
  }
  if (self->nb > 0 && self->belly_buf) {
    memcpy(PyArray_DATA(P), self->belly_buf, sizeof(double) * 3 * self->nb);
    if (self->belly_fresh)
      memcpy(PyArray_DATA(F), self->belly_buf + 6 * self->nb, sizeof(double) * 3 * self->nb);
    if (self->belly_shear)
      memcpy(PyArray_DATA(S), self->belly_shear, sizeof(double) * 3 * self->nb);
  }
  return Py_BuildValue("(NNN)", P, F, S);
}

PyDoc_STRVAR(rigid_step_doc,
             "rigid_step(base_pos, base_quat, base_lin, base_ang, joint_states, commands, mode,\n"
             "           dt, belly) -> (joint torques, base force, base torque)\n\n"
             "One physics step's soil and motor model of a rigid chassis in one call:\n"
             "compute_rigid(base_pos, base_quat, base_lin, base_ang, joint_states); if belly is\n"
             "true and belly_near(base_pos, base_quat), belly(..., False, dt); then\n"
             "drive(joint_states, commands, mode, dt, base_pos) in its lumped mode, whose result it\n"
             "returns.  The soil model's ValueErrors are raised as SoilModelError (message\n"
             "'soil: ...'), the motor model's as MotorModelError ('motor: ...'), both\n"
             "subclasses of ValueError.");

/* The module's exceptions for rigid_step's two models (subclasses of ValueError), made in
 * PyInit__wtim_sim. */
static PyObject* SoilModelError;
static PyObject* MotorModelError;

/* Re-raise the pending ValueError as `type` (a subclass of it) with its message prefixed by
 * `prefix`; other exceptions pass unchanged. */
static void reraise_as(PyObject* type, const char* prefix) {
  PyObject *ex_type, *ex_value, *ex_tb;
  if (!PyErr_ExceptionMatches(PyExc_ValueError)) return;
  PyErr_Fetch(&ex_type, &ex_value, &ex_tb);
  PyErr_Format(type, "%s%S", prefix, ex_value ? ex_value : Py_None);
  Py_XDECREF(ex_type);
  Py_XDECREF(ex_value);
  Py_XDECREF(ex_tb);
}

/* rigid_step on C arrays (read_base's base state, compute_rigid_core's joint speeds qdj, the
 * commands cmdv): the motor torques tau (nm,) [N m] and the base wrench F [N], T [N m] to
 * apply at its centre of mass.  0, or -1 with SoilModelError or MotorModelError set. */
static int rigid_step_core(Coupler* self, const double bp[3], const double bq[4],
                           const double bl[3], const double ba[3], const double* qdj,
                           const double* cmdv, int mode, double dt, int belly, double* tau,
                           double F[3], double T[3]) {
  if (compute_rigid_core(self, bp, bq, bl, ba, qdj) < 0) goto soil_error;
  if (belly && belly_near_core(self, bp, bq)) {
    if (!(dt >= 0.0 && dt <= 1.0)) {
      format_error(PyExc_ValueError, "belly: dt = %g s is invalid: must be in [0, 1]", dt);
      goto soil_error;
    }
    if (belly_core(self, bp, bq, bl, ba, dt) < 0) goto soil_error;
  }
  /* drive() takes the same joint states (one motor per wheel, in compute_rigid's order) */
  if (drive_core(self, qdj, cmdv, mode, dt, bp, tau, F, T) < 0) {
    reraise_as(MotorModelError, "motor: ");
    return -1;
  }
  return 0;
soil_error:
  reraise_as(SoilModelError, "soil: ");
  return -1;
}

static PyObject* coupler_rigid_step(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  double bp[3], bq[4], bl[3], ba[3], F[3], T[3], *qdj, *tau;
  const double* cmdv;
  PyObject* out;
  int belly, mode, st;
  double dt;
  if (nargs != 9) {
    PyErr_SetString(PyExc_TypeError,
                    "rigid_step(base_pos, base_quat, base_lin, base_ang, joint_states, commands, "
                    "mode, dt, belly)");
    return NULL;
  }
  if (rigid_ready(self) < 0) {
    reraise_as(SoilModelError, "soil: ");
    return NULL;
  }
  if (read_base(args, bp, bq, bl, ba) < 0) {
    reraise_as(SoilModelError, "soil: ");
    return NULL;
  }
  if ((belly = PyObject_IsTrue(args[8])) < 0) return NULL;
  if (!(cmdv = command_data(self, args[5]))) {
    reraise_as(MotorModelError, "motor: ");
    return NULL;
  }
  mode = (int)PyLong_AsLong(args[6]);
  dt = PyFloat_AsDouble(args[7]);
  if (PyErr_Occurred()) return NULL;
  qdj = PyMem_Malloc(sizeof(double) * 2 * (size_t)(self->n > self->nm ? self->n : self->nm));
  if (!qdj) return PyErr_NoMemory();
  tau = qdj + (self->n > self->nm ? self->n : self->nm);
  if (joint_speeds(args[4], self->n, "wheels", qdj) < 0) {
    reraise_as(SoilModelError, "soil: ");
    st = -1;
  } else {
    st = rigid_step_core(self, bp, bq, bl, ba, qdj, cmdv, mode, dt, belly, tau, F, T);
  }
  out = NULL;
  if (st == 0) {
    PyObject* t = dtuple(tau, self->nm);
    if (t) out = Py_BuildValue("(NNN)", t, tuple3(F), tuple3(T));
  }
  PyMem_Free(qdj);
  return out;
}

/*---------------------------------------------------------------------------------------------
 * Physics steps inside PyBullet (wtim_bullet.h): rigid_step's loop without Python per command
 *-------------------------------------------------------------------------------------------*/
PyDoc_STRVAR(bullet_attach_doc,
             "bullet_attach(pybullet_path, body, u_index, world_frame, torque_mode, execute)\n\n"
             "Let bullet_run step this rover (a rigid chassis: set_rigid, set_motors first)\n"
             "inside PyBullet.  pybullet_path: pybullet.__file__ (its C API is resolved from\n"
             "it); body: the rover's body id; u_index: getJointInfo's uIndex (entry 4) of\n"
             "the driven joints, in drive()'s order; world_frame, torque_mode:\n"
             "pybullet.WORLD_FRAME and pybullet.TORQUE_CONTROL; execute: a callable() that\n"
             "calls pybullet.executePluginCommand for this client's loaded plugin (the\n"
             "plugin: pybullet.loadPlugin(this module's file, '_wtim_gym')) and returns its\n"
             "result.  ValueError if the API cannot be resolved.");

static PyObject* coupler_bullet_attach(Coupler* self, PyObject* args) {
  const char* path;
  int body, wf, tm, i, nu = 6;
  PyObject *uo, *exec, *uf = NULL;
  wtimBulletApi api;
  char msg[512];
  if (!PyArg_ParseTuple(args, "siOiiO", &path, &body, &uo, &wf, &tm, &exec)) return NULL;
  if (!PyCallable_Check(exec)) {
    PyErr_SetString(PyExc_TypeError, "bullet_attach: execute must be callable");
    return NULL;
  }
  if (!self->rigid || !self->motors || self->nm != self->n) {
    PyErr_SetString(PyExc_ValueError, "bullet_attach: a rigid chassis with one motor per wheel "
                    "(set_rigid, set_motors) first");
    return NULL;
  }
  uf = PySequence_Fast(uo, "u_index must be a sequence");
  if (!uf) goto fail;
  if (PySequence_Fast_GET_SIZE(uf) != self->nm) {
    PyErr_Format(PyExc_ValueError, "bullet_attach: u_index needs %d entries", self->nm);
    goto fail;
  }
  if (wtim_bullet_api_load(path, &api, msg, sizeof(msg)) < 0) {
    PyErr_SetString(PyExc_ValueError, msg);
    goto fail;
  }
  if (!self->bullet) self->bullet = PyMem_Malloc(sizeof(wtimBulletApi));
  if (!self->bullet_u) self->bullet_u = PyMem_Malloc(sizeof(int) * (size_t)self->nm);
  if (!self->bullet_tau) self->bullet_tau = PyMem_Malloc(sizeof(double) * (size_t)self->nm);
  if (!self->bullet || !self->bullet_u || !self->bullet_tau) {
    PyErr_NoMemory();
    goto fail;
  }
  for (i = 0; i < self->nm; i++) {
    const long u = PyLong_AsLong(PySequence_Fast_GET_ITEM(uf, i));
    if (PyErr_Occurred()) goto fail;
    if (u < 6 || u > 4096) {
      PyErr_Format(PyExc_ValueError, "bullet_attach: joint %d has u index %ld: a joint of a "
                   "floating base needs one in [6, 4096]", i, u);
      goto fail;
    }
    self->bullet_u[i] = (int)u;
    if (u + 1 > nu) nu = (int)u + 1;
  }
  if (!self->bullet_hypot) {
    PyObject* math = PyImport_ImportModule("math");
    self->bullet_hypot = math ? PyObject_GetAttrString(math, "hypot") : NULL;
    Py_XDECREF(math);
    if (!self->bullet_hypot) goto fail;
  }
  *self->bullet = api;
  self->bullet_body = body;
  self->bullet_wf = wf;
  self->bullet_tm = tm;
  self->bullet_nu = nu;
  Py_INCREF(exec);
  Py_XSETREF(self->bullet_exec, exec);
  Py_DECREF(uf);
  Py_RETURN_NONE;
fail:
  Py_XDECREF(uf);
  return NULL;
}

/* One bullet_run: rigid_step's other arguments, the steps' records and a callback's error. */
typedef struct {
  Coupler* self;
  const double* cmdv;                 /* (nm,) the commands                                  */
  int mode, belly;                    /* drive()'s mode, the belly on                        */
  double dt;                          /* physics step [s]                                    */
  double* qdj;                        /* (nm,) scratch: the driven joints' speeds [rad/s]    */
  /* Simulation's books, summed as its Python loop sums them (the same order and operations) */
  double dug;                         /* dug volume [m^3]: += deform(dt)                     */
  double path;                        /* path length [m]: += math.hypot(dx, dy) of the base  */
  double path_t, t;                   /* [s]: += dt                                          */
  double last[3];                     /* base position before the last step done [m]         */
  double* end;                        /* (13 + nm,) the state after the run (wtimBulletRun)  */
  PyObject* error;                    /* the exception a callback raised, or NULL          */
} BulletRunData;

/* Move the pending exception into d (the first one kept), so that none is pending when the
 * plugin returns into PyBullet. */
static void bullet_keep_error(BulletRunData* d) {
  PyObject *t, *v, *tb;
  PyErr_Fetch(&t, &v, &tb);
  if (d->error || !t) {
    Py_XDECREF(t);
    Py_XDECREF(v);
    Py_XDECREF(tb);
    return;
  }
  PyErr_NormalizeException(&t, &v, &tb);
  if (tb && v) PyException_SetTraceback(v, tb);
  Py_XDECREF(t);
  Py_XDECREF(tb);
  d->error = v;
}

/* rigid_step_core on Bullet's actual state: the doubles Python's loop reads from the same
 * state (getBasePositionAndOrientation, getBaseVelocity, getJointStates), so the results are
 * bit-identical. */
static int bullet_step_cb(wtimBulletRun* run, const double* q, const double* qd, double F[3],
                          double T[3], double* tau) {
  BulletRunData* d = run->user;
  Coupler* self = d->self;
  int i;
  for (i = 0; i < self->nm; i++) d->qdj[i] = qd[self->bullet_u[i]];
  if (rigid_step_core(self, q, q + 3, qd, qd + 3, d->qdj, d->cmdv, d->mode, d->dt, d->belly, tau,
                      F, T) < 0) {
    bullet_keep_error(d);
    return -1;
  }
  return 0;
}

/* deform(dt), then the books of Simulation's loop: dug += the volume, path += math.hypot of the
 * base's horizontal move (Python's own function: its rounding), path_t += dt, t += dt. */
static int bullet_after_cb(wtimBulletRun* run, int k, const double base_pos[3]) {
  BulletRunData* d = run->user;
  PyObject *h, *xy[2];
  double vol, dl;
  (void)k;
  if (deform_core(d->self, d->dt, &vol) < 0) goto fail;
  xy[0] = PyFloat_FromDouble(base_pos[0] - d->last[0]);
  xy[1] = PyFloat_FromDouble(base_pos[1] - d->last[1]);
  h = xy[0] && xy[1] ? PyObject_Vectorcall(d->self->bullet_hypot, xy, 2, NULL) : NULL;
  Py_XDECREF(xy[0]);
  Py_XDECREF(xy[1]);
  if (!h) goto fail;
  dl = PyFloat_AsDouble(h);
  Py_DECREF(h);
  if (dl == -1.0 && PyErr_Occurred()) goto fail;
  d->dug += vol;
  d->path += dl;
  d->path_t += d->dt;
  d->last[0] = base_pos[0];
  d->last[1] = base_pos[1];
  d->last[2] = base_pos[2];
  d->t += d->dt;
  return 0;
fail:
  bullet_keep_error(d);
  return -1;
}

PyDoc_STRVAR(bullet_run_doc,
             "bullet_run(n, commands, mode, dt, belly, books) -> (books, state, error)\n\n"
             "n physics steps inside PyBullet (bullet_attach first), each as Simulation's\n"
             "Python loop does it: the actual state, rigid_step(..., commands, mode, dt, belly),\n"
             "the base wrench and joint torques applied, stepSimulation, deform(dt), and its\n"
             "books: books = (dug [m^3], path [m], path_t [s], t [s], last base position (3,)\n"
             "[m]) summed on from the given values in the loop's order (the same floats).\n"
             "state: None, or after all n steps the state they left: (base position, base\n"
             "quaternion, linear velocity, angular velocity, driven joints' speeds), tuples of\n"
             "the doubles getBasePositionAndOrientation, getBaseVelocity and getJointStates\n"
             "would return.  error: None, or the exception raised at the step that failed\n"
             "(SoilModelError, MotorModelError; RuntimeError if a Bullet command failed), not\n"
             "raised: the books count the steps before it.  RuntimeError if PyBullet did not run\n"
             "the plugin (not loaded on this client).");

static PyObject* coupler_bullet_run(Coupler* self, PyObject* const* args, Py_ssize_t nargs) {
  wtimBulletRun run;
  BulletRunData d;
  PyObject *res, *books = NULL, *state = NULL, *out = NULL, *lastt, *bf;
  long n, ran;
  if (nargs != 6) {
    PyErr_SetString(PyExc_TypeError, "bullet_run(n, commands, mode, dt, belly, books)");
    return NULL;
  }
  if (!self->bullet || !self->bullet_exec || !self->bullet_hypot) {
    PyErr_SetString(PyExc_ValueError, "bullet_run: call bullet_attach first");
    return NULL;
  }
  n = PyLong_AsLong(args[0]);
  if (n == -1 && PyErr_Occurred()) return NULL;
  if (n < 0 || n > 1000000) {
    PyErr_Format(PyExc_ValueError, "bullet_run: n = %ld steps must be in [0, 1e6]", n);
    return NULL;
  }
  memset(&d, 0, sizeof(d));
  d.self = self;
  if (!(d.cmdv = command_data(self, args[1]))) return NULL;
  d.mode = (int)PyLong_AsLong(args[2]);
  d.dt = PyFloat_AsDouble(args[3]);
  if (PyErr_Occurred() || (d.belly = PyObject_IsTrue(args[4])) < 0) return NULL;
  bf = PySequence_Fast(args[5], "books must be a sequence");
  if (!bf) return NULL;
  if (PySequence_Fast_GET_SIZE(bf) != 5) {
    Py_DECREF(bf);
    PyErr_SetString(PyExc_ValueError, "books must be (dug, path, path_t, t, last)");
    return NULL;
  }
  d.dug = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(bf, 0));
  d.path = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(bf, 1));
  d.path_t = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(bf, 2));
  d.t = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(bf, 3));
  lastt = PySequence_Fast_GET_ITEM(bf, 4);
  if (PyErr_Occurred() || read_vec(lastt, d.last, 3) < 0) {
    Py_DECREF(bf);
    return NULL;
  }
  d.qdj = PyMem_Malloc(sizeof(double) * (13 + 2 * (size_t)self->nm));
  if (!d.qdj) {
    Py_DECREF(bf);
    return PyErr_NoMemory();
  }
  d.end = d.qdj + self->nm;
  memset(&run, 0, sizeof(run));
  run.api = self->bullet;
  run.user = &d;
  run.body = self->bullet_body;
  run.nq = 7;
  run.nu = self->bullet_nu;
  run.n_joints = self->nm;
  run.u_index = self->bullet_u;
  run.world_frame = self->bullet_wf;
  run.torque_mode = self->bullet_tm;
  run.steps = (int)n;
  run.tau = self->bullet_tau;
  run.step = bullet_step_cb;
  run.after = bullet_after_cb;
  run.end = d.end;
  run.done = -1;
  wtim_bullet_arm(&run);
  res = n > 0 ? PyObject_CallNoArgs(self->bullet_exec) : PyLong_FromLong(0);
  wtim_bullet_arm(NULL);
  if (n == 0) run.done = 0;
  if (!res) goto fail;
  ran = PyLong_AsLong(res);
  Py_DECREF(res);
  if (ran == -1 && PyErr_Occurred()) goto fail;
  if (ran != run.done || run.done < 0) {
    PyErr_Format(PyExc_RuntimeError, "bullet_run: PyBullet ran %ld of %ld steps (is the plugin "
                 "loaded on this client?)", ran, n);
    goto fail;
  }
  if (run.failed == 2 && !d.error)
    d.error = PyObject_CallFunction(PyExc_RuntimeError, "s",
                                    "bullet_run: a Bullet command failed (the body is gone?)");
  {
    /* the last position: the given tuple itself if no step ran (as Python's loop keeps it) */
    PyObject* last = run.done > 0 ? dtuple(d.last, 3) : (Py_INCREF(lastt), lastt);
    books = last ? Py_BuildValue("(ddddN)", d.dug, d.path, d.path_t, d.t, last) : NULL;
  }
  if (!books) goto fail;
  if (run.have_end) {
    PyObject *sp = dtuple(d.end + 13, self->nm), *po = dtuple(d.end, 3),
             *qu = dtuple(d.end + 3, 4), *li = dtuple(d.end + 7, 3), *an = dtuple(d.end + 10, 3);
    state = sp && po && qu && li && an ? PyTuple_Pack(5, po, qu, li, an, sp) : NULL;
    Py_XDECREF(sp);
    Py_XDECREF(po);
    Py_XDECREF(qu);
    Py_XDECREF(li);
    Py_XDECREF(an);
    if (!state) goto fail;
  } else {
    state = Py_NewRef(Py_None);
  }
  out = PyTuple_Pack(3, books, state, d.error ? d.error : Py_None);
fail:
  Py_DECREF(bf);
  Py_XDECREF(books);
  Py_XDECREF(state);
  Py_XDECREF(d.error);
  PyMem_Free(d.qdj);
  return out;
}

static PyObject* coupler_get_n(Coupler* self, void* closure) { return PyLong_FromLong(self->n); }
PyDoc_STRVAR(set_slip_sinkage_doc,
             "set_slip_sinkage(length)\n\n"
             "Relax the slip of Ding's slip-sinkage exponent n = n0 + n1 |s| (n0 + n2 |s|\n"
             "when skidding, s < 0): with length > 0\n"
             "[wheel radii] each wheel's s in the exponent is a state that follows the\n"
             "kinematic s over a travel of length radii (rim or centre speed, the larger),\n"
             "so a wheel at creep speed does not soften its soil within one step; 0 (the\n"
             "default) uses the instantaneous |s| (the core's own law).");

static PyObject* coupler_set_slip_sinkage(Coupler* self, PyObject* arg) {
  const double L = PyFloat_AsDouble(arg);
  if (PyErr_Occurred()) return NULL;
  if (!(L >= 0.0 && L <= 1e3)) {
    format_error(PyExc_ValueError, "slip-sinkage length = %g wheel radii is invalid: must be "
                 "in [0, 1000]", L);
    return NULL;
  }
  if (L == 0.0) {
    PyMem_Free(self->sn);
    PyMem_Free(self->wsoil);
    self->sn = NULL;
    self->wsoil = NULL;
    self->sn_len = 0.0;
    Py_RETURN_NONE;
  }
  if (!self->wsoil) {
    self->sn = PyMem_Calloc((size_t)self->n, sizeof(double));
    self->wsoil = PyMem_Calloc((size_t)self->n, sizeof(wtimSoil));
    if (!self->sn || !self->wsoil) {
      PyMem_Free(self->sn);
      PyMem_Free(self->wsoil);
      self->sn = NULL;
      self->wsoil = NULL;
      return PyErr_NoMemory();
    }
    {
      int i;
      for (i = 0; i < self->n; i++) self->wsoil[i] = self->soils[self->soil_idx[i]];
    }
  }
  self->sn_len = L;
  Py_RETURN_NONE;
}

static PyObject* coupler_slip_sinkage(Coupler* self, PyObject* unused) {
  PyObject* out = PyList_New(self->n);
  int i;
  if (!out) return NULL;
  for (i = 0; i < self->n; i++)
    PyList_SET_ITEM(out, i, PyFloat_FromDouble(self->sn ? self->sn[i] : 0.0));
  return out;
}

static PyMethodDef coupler_methods[] = {
    {"compute", (PyCFunction)(void (*)(void))coupler_compute, METH_FASTCALL, compute_doc},
    {"set_rigid", (PyCFunction)coupler_set_rigid, METH_VARARGS, set_rigid_doc},
    {"compute_rigid", (PyCFunction)(void (*)(void))coupler_compute_rigid, METH_FASTCALL,
     compute_rigid_doc},
    {"rigid_step", (PyCFunction)(void (*)(void))coupler_rigid_step, METH_FASTCALL,
     rigid_step_doc},
    {"deform", (PyCFunction)coupler_deform, METH_O, deform_doc},
    {"bullet_attach", (PyCFunction)coupler_bullet_attach, METH_VARARGS, bullet_attach_doc},
    {"bullet_run", (PyCFunction)(void (*)(void))coupler_bullet_run, METH_FASTCALL,
     bullet_run_doc},
    {"set_damping", (PyCFunction)coupler_set_damping, METH_VARARGS, set_damping_doc},
    {"set_motors", (PyCFunction)coupler_set_motors, METH_VARARGS, set_motors_doc},
    {"set_translation", (PyCFunction)coupler_set_translation, METH_O, set_translation_doc},
    {"set_mobility", (PyCFunction)coupler_set_mobility, METH_O, set_mobility_doc},
    {"drive", (PyCFunction)(void (*)(void))coupler_drive, METH_FASTCALL, drive_doc},
    {"motor_state", (PyCFunction)coupler_motor_state, METH_O, motor_state_doc},
    {"reset_motors", (PyCFunction)coupler_reset_motors, METH_NOARGS,
     "reset_motors(): zero the integrators and energy counters"},
    {"motor_sync", (PyCFunction)coupler_motor_sync, METH_NOARGS, motor_sync_doc},
    {"results", (PyCFunction)coupler_results, METH_O, results_doc},
    {"set_belly", (PyCFunction)coupler_set_belly, METH_VARARGS, set_belly_doc},
    {"belly", (PyCFunction)(void (*)(void))coupler_belly, METH_FASTCALL, belly_doc},
    {"belly_near", (PyCFunction)(void (*)(void))coupler_belly_near, METH_FASTCALL, belly_near_doc},
    {"belly_state", (PyCFunction)coupler_belly_state, METH_NOARGS, belly_state_doc},
    {"set_slip_sinkage", (PyCFunction)coupler_set_slip_sinkage, METH_O, set_slip_sinkage_doc},
    {"slip_sinkage", (PyCFunction)coupler_slip_sinkage, METH_NOARGS,
     "slip_sinkage() -> list: each wheel's relaxed slip (0 when the relaxation is off)"},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef coupler_getset[] = {{"n", (getter)coupler_get_n, NULL, "number of wheels", NULL},
                                       {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject CouplerType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "wtim_gym._wtim_sim.Coupler",
    .tp_basicsize = sizeof(Coupler),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Coupler(soils, wheels, options, memory, heights, heights0, origin, spacing,\n"
              "        soil_map=None, gravity=9.80665, preload=None)\n\n"
              "Per-rover hot path: link states -> soil forces, soil memory, belly pressure.\n"
              "gravity [m/s^2] (the Bullet world's, in (0, 100)): the implicit steps' first\n"
              "estimate of the other forces on a wheel's share of the mass and their bound.\n"
              "preload: None, or a writable float64 array shaped like heights: the compaction\n"
              "memory [m] (wtimState.preload per sample), read under each wheel and updated by\n"
              "deform() (ruts add their depth, spoil resets it).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)coupler_init,
    .tp_dealloc = (destructor)coupler_dealloc,
    .tp_methods = coupler_methods,
    .tp_getset = coupler_getset,
};

/* The soil memory's defaults and checks are _wtim's (wtim_gym.terramechanics.SoilMemory): one
 * type for the API and the simulation. */
static PyMethodDef module_methods[] = {{NULL, NULL, 0, NULL}};

static struct PyModuleDef moduledef = {PyModuleDef_HEAD_INIT, "_wtim_sim",
                                       "Hot path of wtim_gym.sim (see wtim_sim_module.c).", -1,
                                       module_methods};

PyMODINIT_FUNC PyInit__wtim_sim(void) {
  PyObject* m;
  import_array();
  if (PyType_Ready(&CouplerType) < 0) return NULL;
  m = PyModule_Create(&moduledef);
  if (!m) return NULL;
  Py_INCREF(&CouplerType);
  if (PyModule_AddObject(m, "Coupler", (PyObject*)&CouplerType) < 0) {
    Py_DECREF(&CouplerType);
    Py_DECREF(m);
    return NULL;
  }
  SoilModelError = PyErr_NewExceptionWithDoc(
      "_wtim_sim.SoilModelError",
      "The soil model rejected a wheel or belly state (Coupler.rigid_step).", PyExc_ValueError,
      NULL);
  MotorModelError = PyErr_NewExceptionWithDoc(
      "_wtim_sim.MotorModelError",
      "The motor model rejected a command or wheel speed (Coupler.rigid_step).",
      PyExc_ValueError, NULL);
  if (motor_model_add(m) < 0 ||
      PyModule_AddIntConstant(m, "BULLET_API_VERSION", WTIM_BULLET_API_VERSION) < 0) {
    Py_DECREF(m);
    return NULL;
  }
  if (!SoilModelError || !MotorModelError ||
      PyModule_AddObjectRef(m, "SoilModelError", SoilModelError) < 0 ||
      PyModule_AddObjectRef(m, "MotorModelError", MotorModelError) < 0) {
    Py_DECREF(m);
    return NULL;
  }
  return m;
}

/* wtim_bullet.h -- physics steps run inside PyBullet, without a Python call per Bullet command.
 *
 * PyBullet's Python API costs ~1-2 us of argument parsing and tuple building per call, and a
 * rigid rover's physics step needs seven of them (three state reads, three writes, the step).
 * Bullet's own C API (b3*, exported by pybullet's shared object) does the same commands for
 * about half that, and one actual-state request returns all three reads.  Its client handle is
 * not reachable from Python; a PyBullet plugin receives it.  So `_wtim_sim` is also a PyBullet
 * plugin (postfix "_wtim_gym", loaded with pybullet.loadPlugin(path of _wtim_sim)): a
 * Coupler arms a run (wtim_bullet_arm), calls pybullet.executePluginCommand, and the plugin
 * runs the armed physics steps with the handle pybullet lends it.  The commands are those
 * pybullet's Python functions issue, in the same order, so the motion is bit-identical to the
 * Python loop (tests/test_bullet_loop.py).
 *
 * Nothing here is global but the armed run, which is thread-local and lives for one
 * executePluginCommand call. */
#ifndef WTIM_BULLET_H_
#define WTIM_BULLET_H_

#include <stddef.h>

/* SHARED_MEMORY_MAGIC_NUMBER of the PyBullet releases whose C API and plugin ABI this matches
 * (pybullet.getAPIVersion() of 3.2.x); the Python side uses the plugin only if they agree. */
#define WTIM_BULLET_API_VERSION 202010061

typedef void* wtimB3Client;  /* b3PhysicsClientHandle                                     */
typedef void* wtimB3Command; /* b3SharedMemoryCommandHandle                                */
typedef void* wtimB3Status;  /* b3SharedMemoryStatusHandle                                 */

/*---------------------------------------------------------------------------------------------
 * Bullet's C API, resolved from pybullet's shared object
 *-------------------------------------------------------------------------------------------*/
typedef struct wtimBulletApi_ {
  wtimB3Command (*request_state)(wtimB3Client, int body);                    /* actual state */
  wtimB3Status (*submit)(wtimB3Client, wtimB3Command);                       /* run, wait    */
  int (*get_state)(wtimB3Status, int* body, int* nq, int* nu, const double** root,
                   const double** q, const double** qdot, const double** reaction);
  wtimB3Command (*force_init)(wtimB3Client);                                 /* ext. wrench  */
  void (*apply_force)(wtimB3Command, int body, int link, const double f[3], const double p[3],
                      int flags);
  void (*apply_torque)(wtimB3Command, int body, int link, const double t[3], int flags);
  wtimB3Command (*joint_init)(wtimB3Client, int body, int mode);             /* motors       */
  int (*set_torque)(wtimB3Command, int dof, double value);
  wtimB3Command (*step_init)(wtimB3Client);                                  /* one step     */
} wtimBulletApi;

/* Resolve the API from pybullet's loaded shared object at `path` (pybullet.__file__; it is not
 * loaded again).  0, or -1 with a message in msg. */
int wtim_bullet_api_load(const char* path, wtimBulletApi* api, char* msg, size_t len);

/*---------------------------------------------------------------------------------------------
 * A run of physics steps
 *-------------------------------------------------------------------------------------------*/
typedef struct wtimBulletRun_ wtimBulletRun;

/* The soil and motor models of one step, from Bullet's actual state q (base position [m] and
 * quaternion (x, y, z, w), then the joints' positions, world frame) and qdot (base linear [m/s]
 * and angular velocity [rad/s] at the centre of mass, then joint speeds): the wrench on the
 * base [N], [N m] (world frame, at the base's centre of mass) and the driven joints' torques
 * [N m].  0, or -1 (the run stops; the callback keeps its own error). */
typedef int (*wtimBulletStepFn)(wtimBulletRun* run, const double* q, const double* qdot,
                                double force[3], double torque[3], double* tau);
/* After Bullet's step k (0-based), with the base position before it [m]: 0, or -1 (stops). */
typedef int (*wtimBulletAfterFn)(wtimBulletRun* run, int k, const double base_pos[3]);

struct wtimBulletRun_ {
  const wtimBulletApi* api;           /* resolved C API                                     */
  void* user;                         /* the callbacks' own data                            */
  int body;                           /* Bullet body id of the rover                        */
  int nq, nu;                         /* state sizes the callbacks need (>= 7, >= 6)        */
  int n_joints;                       /* driven joints                                       */
  const int* u_index;                 /* (n_joints,) their velocity (u) indices             */
  int world_frame;                    /* pybullet.WORLD_FRAME                                */
  int torque_mode;                    /* pybullet.TORQUE_CONTROL                             */
  int steps;                          /* physics steps to run                                */
  double* tau;                        /* (n_joints,) scratch for the joint torques [N m]    */
  wtimBulletStepFn step;
  wtimBulletAfterFn after;
  int done;                           /* out: steps completed (after() returned 0)          */
  int failed;                         /* out: 0; 1 a callback failed; 2 a Bullet command did */
  double* end;                        /* out, or NULL: after all the steps, the state they
                                         left: base position [m], quaternion (x, y, z, w),
                                         linear [m/s] and angular velocity [rad/s] (world,
                                         centre of mass), then the u_index joints' speeds
                                         [rad/s]: 13 + n_joints doubles                  */
  int have_end;                       /* out: end was filled                                 */
};

/* Arm `run` for the next executePluginCommand of this plugin on this thread (NULL disarms). */
void wtim_bullet_arm(wtimBulletRun* run);

#endif /* WTIM_BULLET_H_ */

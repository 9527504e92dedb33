/* wtim_bullet.c -- the PyBullet plugin that runs armed physics steps (wtim_bullet.h). */
#include "wtim_bullet.h"

#include <stdio.h>

#if defined(_WIN32)
#define WTIM_BULLET_EXPORT __declspec(dllexport)
#else
#define WTIM_BULLET_EXPORT __attribute__((visibility("default")))
#include <dlfcn.h>
#endif

/* The leading fields of PyBullet's b3PluginContext (plugins/b3PluginContext.h), the only ones
 * read here. */
typedef struct {
  wtimB3Client phys_client;           /* the server's in-process client for plugins         */
  void* user_pointer;
} wtimPluginContext;

#if defined(_MSC_VER)
#define WTIM_THREAD_LOCAL __declspec(thread)
#else
#define WTIM_THREAD_LOCAL _Thread_local
#endif

static WTIM_THREAD_LOCAL wtimBulletRun* armed_run;

void wtim_bullet_arm(wtimBulletRun* run) { armed_run = run; }

int wtim_bullet_api_load(const char* path, wtimBulletApi* api, char* msg, size_t len) {
#if defined(_WIN32)
  (void)path;
  (void)api;
  snprintf(msg, len, "Bullet's C API is not resolved on Windows");
  return -1;
#else
  /* RTLD_NOLOAD: only the pybullet already in this process, never a second copy */
  void* h = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
  if (!h) {
    snprintf(msg, len, "pybullet's shared object %s is not loaded", path);
    return -1;
  }
#define WTIM_RESOLVE(field, name)                                                   \
  do {                                                                              \
    *(void**)&api->field = dlsym(h, name);                                          \
    if (!api->field) {                                                              \
      snprintf(msg, len, "pybullet's shared object %s has no %s", path, name);      \
      dlclose(h);                                                                   \
      return -1;                                                                    \
    }                                                                               \
  } while (0)
  WTIM_RESOLVE(request_state, "b3RequestActualStateCommandInit");
  WTIM_RESOLVE(submit, "b3SubmitClientCommandAndWaitStatus");
  WTIM_RESOLVE(get_state, "b3GetStatusActualState");
  WTIM_RESOLVE(force_init, "b3ApplyExternalForceCommandInit");
  WTIM_RESOLVE(apply_force, "b3ApplyExternalForce");
  WTIM_RESOLVE(apply_torque, "b3ApplyExternalTorque");
  WTIM_RESOLVE(joint_init, "b3JointControlCommandInit2");
  WTIM_RESOLVE(set_torque, "b3JointControlSetDesiredForceTorque");
  WTIM_RESOLVE(step_init, "b3InitStepSimulationCommand");
#undef WTIM_RESOLVE
  dlclose(h); /* drops the reference dlopen added: pybullet stays loaded by Python */
  return 0;
#endif
}

/*---------------------------------------------------------------------------------------------
 * Plugin entry points (pybullet.loadPlugin(path, "_wtim_gym"))
 *-------------------------------------------------------------------------------------------*/
WTIM_BULLET_EXPORT int initPlugin_wtim_gym(wtimPluginContext* context) {
  (void)context;
  return WTIM_BULLET_API_VERSION;
}

WTIM_BULLET_EXPORT void exitPlugin_wtim_gym(wtimPluginContext* context) { (void)context; }

/* Runs the armed run's steps, each as pybullet's Python calls would: one actual-state request
 * (getBasePositionAndOrientation, getBaseVelocity and getJointStates read the same state), the
 * models, the base wrench (applyExternalForce at the centre of mass, applyExternalTorque, world
 * frame), the joint torques (setJointMotorControlArray, TORQUE_CONTROL) and stepSimulation.
 * Returns the steps done, or -1 if nothing was armed. */
WTIM_BULLET_EXPORT int executePluginCommand_wtim_gym(wtimPluginContext* context,
                                                     const void* arguments) {
  wtimBulletRun* run = armed_run;
  const wtimBulletApi* api;
  wtimB3Client cli;
  int k, j;
  (void)arguments;
  armed_run = NULL; /* one call per arming */
  if (!run || !context || !context->phys_client) return -1;
  api = run->api;
  cli = context->phys_client;
  run->done = 0;
  run->failed = 0;
  for (k = 0; k < run->steps; k++) {
    double force[3], torque[3], pos[3];
    const double *root, *q, *qd, *reaction;
    int body = -1, nq = 0, nu = 0;
    wtimB3Status st = api->submit(cli, api->request_state(cli, run->body));
    wtimB3Command cmd;
    if (!st || !api->get_state(st, &body, &nq, &nu, &root, &q, &qd, &reaction) ||
        body != run->body || nq < run->nq || nu < run->nu) {
      run->failed = 2;
      break;
    }
    pos[0] = q[0];
    pos[1] = q[1];
    pos[2] = q[2];
    if (run->step(run, q, qd, force, torque, run->tau) < 0) {
      run->failed = 1;
      break;
    }
    /* one command each, as pybullet's two calls (one command with both entries applied
     * neither as they do: measured on pybullet 3.2.7) */
    cmd = api->force_init(cli);
    api->apply_force(cmd, run->body, -1, force, pos, run->world_frame);
    if (!api->submit(cli, cmd)) {
      run->failed = 2;
      break;
    }
    cmd = api->force_init(cli);
    api->apply_torque(cmd, run->body, -1, torque, run->world_frame);
    if (!api->submit(cli, cmd)) {
      run->failed = 2;
      break;
    }
    cmd = api->joint_init(cli, run->body, run->torque_mode);
    for (j = 0; j < run->n_joints; j++) api->set_torque(cmd, run->u_index[j], run->tau[j]);
    if (!api->submit(cli, cmd) || !api->submit(cli, api->step_init(cli))) {
      run->failed = 2;
      break;
    }
    if (run->after(run, k, pos) < 0) {
      run->failed = 1;
      break;
    }
    run->done = k + 1;
  }
  run->have_end = 0;
  if (run->end && run->done == run->steps && run->steps > 0) {
    /* the state the steps left, as the readout would read it next */
    const double *root, *q, *qd, *reaction;
    int body = -1, nq = 0, nu = 0;
    wtimB3Status st = api->submit(cli, api->request_state(cli, run->body));
    if (st && api->get_state(st, &body, &nq, &nu, &root, &q, &qd, &reaction) &&
        body == run->body && nq >= run->nq && nu >= run->nu) {
      for (j = 0; j < 7; j++) run->end[j] = q[j];
      for (j = 0; j < 6; j++) run->end[7 + j] = qd[j];
      for (j = 0; j < run->n_joints; j++) run->end[13 + j] = qd[run->u_index[j]];
      run->have_end = 1;
    }
  }
  return run->done;
}

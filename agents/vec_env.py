"""A stable-baselines3 ``VecEnv`` that steps several envs per worker process (issue 17).

``BatchedSubprocVecEnv(env_fns, n_workers)`` splits ``len(env_fns)`` envs over ``n_workers``
processes, in contiguous slices (worker ``k`` holds envs ``k·n/w … (k+1)·n/w − 1``). One
vector step sends each worker its slice of the actions in one message, the worker steps its
envs one after the other and answers with one message: the stacked observations, rewards,
done flags and infos of its slice.

Why: SB3's ``SubprocVecEnv`` runs one process per env and exchanges two messages per env per
step; with 8 envs on 2 cores that is 8 processes competing for 2 cores and 16 pipe round trips
per vector step. With one worker per core the physics of the envs runs on both cores, and the
inter-process cost is paid once per worker, not once per env. Use one worker per core; the
measured speeds are in docs/benchmark.md ("Training throughput", ``benchmarks/bench_training.py``).

Semantics are ``DummyVecEnv``'s, env by env, so that a run is the same whichever of the two
steps it (``tests/test_vec_env.py`` compares them step by step):

* a done env (``terminated or truncated``) is reset at once; its last observation is in
  ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` is
  ``truncated and not terminated``;
* ``seed(s)`` makes the next ``reset()`` seed env ``i`` with ``s + i``; ``set_options``
  likewise; both are used once;
* ``get_attr``, ``set_attr``, ``env_method`` and ``env_is_wrapped`` reach the envs through
  Gymnasium's ``get_wrapper_attr`` and SB3's ``is_wrapped``, for the chosen indices.

``pin_workers=True`` binds worker ``k`` to one core, the ``k``-th (modulo their number) of
the cores this process may run on (``os.sched_getaffinity``; Linux), before it builds its
envs; the main process is left alone. A pinned worker no longer migrates to the core where the
main process runs, which pays on a machine with as many cores as workers (docs/benchmark.md,
"Training throughput", has the measured gain). It is off by default: two trainings pinned on
the same machine share the same first cores. ``worker_cores()`` reports each worker's cores.

``step_in_main=True`` makes the main process the first of the ``n_workers``: it steps the first
slice itself while the worker processes step theirs, and only ``n_workers - 1`` processes are
started. With one worker per core there are then as many busy processes as cores, instead of
the workers plus a main process that competes with them, and one message (with its pickling)
per vector step fewer. It is the faster choice on 2 cores (docs/benchmark.md, "Training
throughput"). The main slice's envs live in the main process, as ``DummyVecEnv``'s do; the
semantics above are unchanged. Pinning binds the worker processes only (worker ``k`` >= 1 to
the ``k``-th core); the main process is left alone.

``step_timings()`` tells where the main process's time in ``step_wait`` went: stepping its own
slice, and waiting for the workers' answers (``benchmarks/bench_training.py --breakdown``).

Only ``Box`` observation spaces are supported (every wtim_gym env has one); another space is
rejected with an error that names it. An exception in a worker is re-raised in the main
process, with the worker's traceback as its message.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

__all__ = ["BatchedSubprocVecEnv", "pinning_cores", "split_evenly"]


def split_evenly(n: int, parts: int) -> list[range]:
    """Contiguous index ranges covering ``range(n)``, as equal as possible (sizes differ by ≤ 1).

    ``parts`` must be in [1, n].
    """
    if not 1 <= parts <= n:
        raise ValueError(f"n_workers = {parts} is invalid: must be in [1, n_envs = {n}]")
    bounds = [n * k // parts for k in range(parts + 1)]
    return [range(bounds[k], bounds[k + 1]) for k in range(parts)]


def _step_one(env: gym.Env, action: np.ndarray) -> tuple[Any, float, bool, dict, dict | None]:
    """One env step in SB3's VecEnv convention (auto-reset, terminal observation)."""
    obs, reward, terminated, truncated, info = env.step(action)
    done = bool(terminated or truncated)
    info["TimeLimit.truncated"] = bool(truncated and not terminated)
    reset_info = None
    if done:
        info["terminal_observation"] = obs
        obs, reset_info = env.reset()
    return obs, float(reward), done, info, reset_info


def pinning_cores(n_workers: int) -> list[int]:
    """The core each of ``n_workers`` pinned workers runs on: the cores this process may use
    (``os.sched_getaffinity``), in order, repeated if there are fewer than workers."""
    if not hasattr(os, "sched_setaffinity"):
        raise ValueError("pin_workers = True is invalid on this platform: it needs "
                         "os.sched_setaffinity (Linux); use pin_workers = False")
    cores = sorted(os.sched_getaffinity(0))
    return [cores[k % len(cores)] for k in range(n_workers)]


def _handle(envs: list[gym.Env], cmd: str, data: Any) -> Any:
    """Run one command on a worker's envs and return its answer."""
    from stable_baselines3.common.env_util import is_wrapped

    if cmd == "step":
        results = [_step_one(env, a) for env, a in zip(envs, data, strict=True)]
        obs, rews, dones, infos, reset_infos = zip(*results, strict=True)
        return (np.stack(obs), np.asarray(rews, dtype=np.float32),
                np.asarray(dones, dtype=bool), list(infos), list(reset_infos))
    if cmd == "reset":
        pairs = [env.reset(seed=s, **({"options": o} if o else {}))
                 for env, (s, o) in zip(envs, data, strict=True)]
        return np.stack([p[0] for p in pairs]), [p[1] for p in pairs]
    if cmd == "get_attr":
        return [envs[i].get_wrapper_attr(data[1]) for i in data[0]]
    if cmd == "has_attr":
        try:
            envs[0].get_wrapper_attr(data)
        except AttributeError:
            return False
        return True
    if cmd == "set_attr":
        for i in data[0]:
            setattr(envs[i], data[1], data[2])
        return None
    if cmd == "env_method":
        idx, name, args, kwargs = data
        return [envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in idx]
    if cmd == "is_wrapped":
        return [is_wrapped(envs[i], data[1]) for i in data[0]]
    if cmd == "cores":
        return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    if cmd == "render":
        return [env.render() for env in envs]
    if cmd == "close":
        for env in envs:
            env.close()
        return None
    raise ValueError(f"unknown worker command {cmd!r}")


def _worker(remote: Any, parent_remote: Any, fns: CloudpickleWrapper,
            core: int | None = None) -> None:
    parent_remote.close()
    envs: list[gym.Env] = []
    try:
        if core is not None:
            os.sched_setaffinity(0, {core})
        envs = [fn() for fn in fns.var]
        remote.send(("ok", (envs[0].observation_space, envs[0].action_space,
                            envs[0].metadata, envs[0].render_mode)))
    except Exception:  # noqa: BLE001 - reported to the main process
        remote.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            cmd, data = remote.recv()
        except (EOFError, KeyboardInterrupt):
            break
        try:
            remote.send(("ok", _handle(envs, cmd, data)))
        except Exception:  # noqa: BLE001 - reported to the main process
            remote.send(("error", traceback.format_exc()))
        if cmd == "close":
            remote.close()
            break


class _MainSlice:
    """The slice of envs the main process steps itself, behind a pipe's ``send``/``recv``:
    ``send`` queues a command and ``recv`` runs it, so that the main process steps its own envs
    while it waits for the workers, and one messaging code serves both kinds of slice."""

    def __init__(self, fns: Sequence[Callable[[], gym.Env]]) -> None:
        self.envs: list[gym.Env] = []
        self._queue: list[tuple[str, Any]] = []
        try:
            self.envs = [fn() for fn in fns]
            first = self.envs[0]
            self._answers = [("ok", (first.observation_space, first.action_space,
                                     first.metadata, first.render_mode))]
        except Exception:  # noqa: BLE001 - raised by _gather, as a worker's
            self._answers = [("error", traceback.format_exc())]

    def send(self, message: tuple[str, Any]) -> None:
        self._queue.append(message)

    def recv(self) -> tuple[str, Any]:
        if self._answers:
            return self._answers.pop(0)
        cmd, data = self._queue.pop(0)
        try:
            return "ok", _handle(self.envs, cmd, data)
        except Exception:  # noqa: BLE001 - raised by _gather, as a worker's
            return "error", traceback.format_exc()


class BatchedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs stepped by ``n_workers`` processes, several envs per process.

    ``env_fns``: callables that build one env each (pickled with cloudpickle, so closures
    work). ``n_workers``: number of slices, each stepped by one worker process (with
    ``step_in_main``, the first by the main process), in [1, len(env_fns)]; one per core is
    the intended use. ``start_method``: a ``multiprocessing`` start method; default
    ``"forkserver"`` where available, else ``"spawn"`` (both safe with torch threads).
    ``pin_workers``: bind each worker process to one core (the module's docstring says which,
    and when it pays). ``step_in_main``: the main process steps the first slice itself, so
    ``n_workers - 1`` processes are started (the module's docstring says when it pays).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int = 2,
                 start_method: str | None = None, pin_workers: bool = False,
                 step_in_main: bool = False) -> None:
        if len(env_fns) == 0:
            raise ValueError("env_fns is empty: BatchedSubprocVecEnv needs at least one env")
        self.slices = split_evenly(len(env_fns), int(n_workers))
        cores: list[int | None] = ([*pinning_cores(len(self.slices))] if pin_workers
                                   else [None] * len(self.slices))
        if start_method is None:
            start_method = ("forkserver" if "forkserver" in mp.get_all_start_methods()
                            else "spawn")
        ctx = mp.get_context(start_method)
        self.remotes: list[Any] = []  # pipes to the workers, or the main slice (_MainSlice)
        self.processes: list[Any] = []  # their processes (None for the main slice)
        self.closed = False
        for k, (sl, core) in enumerate(zip(self.slices, cores, strict=True)):
            if k == 0 and step_in_main:  # built below, once the workers build theirs
                continue
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in sl])
            proc = ctx.Process(target=_worker, args=(work_remote, remote, fns, core),
                               daemon=True)
            proc.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(proc)
        if step_in_main:
            self.remotes.insert(0, _MainSlice([env_fns[i] for i in self.slices[0]]))
            self.processes.insert(0, None)
        first = self._gather()
        observation_space, action_space, metadata, render_mode = first[0]
        if not isinstance(observation_space, gym.spaces.Box):
            self.close()
            raise TypeError(f"observation_space = {observation_space} is not supported: "
                            "BatchedSubprocVecEnv needs a Box observation space")
        super().__init__(len(env_fns), observation_space, action_space)
        self.metadata = metadata
        self.render_mode = render_mode
        self.waiting = False
        # step_wait's wall time [s]: stepping the main slice, waiting for the workers
        self._step_times = [0.0, 0.0]
        self._vector_steps = 0

    # ------------------------------------------------------------------ messaging
    def _gather(self, remotes: Sequence[Any] | None = None, timed: bool = False) -> list[Any]:
        """Receive one answer from each of ``remotes``; re-raise a worker's error. ``timed``:
        add the wall time of each answer to :meth:`step_timings`' counters."""
        answers = []
        t = time.perf_counter()
        for r in (self.remotes if remotes is None else remotes):
            answers.append(r.recv())
            if timed:
                now = time.perf_counter()
                self._step_times[0 if isinstance(r, _MainSlice) else 1] += now - t
                t = now
        errors = [payload for status, payload in answers if status == "error"]
        if errors:
            raise RuntimeError("a BatchedSubprocVecEnv worker failed:\n" + errors[0])
        return [payload for _, payload in answers]

    def _by_worker(self, indices: VecEnvIndices) -> list[tuple[int, list[int]]]:
        """(worker, local indices) pairs for the global ``indices``."""
        wanted = list(self._get_indices(indices))
        for i in wanted:
            if not 0 <= i < self.num_envs:
                raise IndexError(f"env index {i} is out of range [0, {self.num_envs})")
        out = []
        for w, sl in enumerate(self.slices):
            local = [i - sl.start for i in wanted if i in sl]
            if local:
                out.append((w, local))
        return out

    def _ask(self, cmd: str, per_worker: list[tuple[int, Any]]) -> list[Any]:
        for w, data in per_worker:
            self.remotes[w].send((cmd, data))
        return self._gather([self.remotes[w] for w, _ in per_worker])

    # ------------------------------------------------------------------ VecEnv API
    def step_async(self, actions: np.ndarray) -> None:
        for remote, sl in zip(self.remotes, self.slices, strict=True):
            remote.send(("step", actions[sl.start:sl.stop]))
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        self.waiting = False  # _gather reads every answer, even when it raises a worker's error
        self._vector_steps += 1
        results = self._gather(timed=True)
        obs = np.concatenate([r[0] for r in results])
        rews = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        resets = [ri for r in results for ri in r[4]]
        self.reset_infos = [ri if ri is not None else old
                            for ri, old in zip(resets, self.reset_infos, strict=True)]
        return obs, rews, dones, infos

    def reset(self) -> VecEnvObs:
        per_worker = [(w, [(self._seeds[i], self._options[i]) for i in sl])
                      for w, sl in enumerate(self.slices)]
        results = self._ask("reset", per_worker)
        self.reset_infos = [ri for r in results for ri in r[1]]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([r[0] for r in results])

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote, proc in zip(self.remotes, self.processes, strict=True):
            if proc is None or proc.is_alive():
                try:
                    remote.send(("close", None))
                    remote.recv()
                except (BrokenPipeError, EOFError):
                    pass
        for proc in self.processes:
            if proc is not None:
                proc.join(timeout=10)
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            raise ValueError(f"render_mode = {self.render_mode!r}: get_images needs 'rgb_array'")
        return [img for r in self._ask("render", [(w, None) for w in range(len(self.slices))])
                for img in r]

    def step_timings(self) -> dict[str, float]:
        """Where ``step_wait`` spent its wall time since this vector env was built.

        ``vector_steps``: the number of ``step_wait`` calls; ``main_slice_s`` [s]: stepping
        the main process's own slice (0 without ``step_in_main``); ``wait_s`` [s]: waiting
        for the worker processes' answers and reading them, after the main slice. Their sum
        per vector step is the rollout's time in the envs, as the main process sees it.
        """
        return {"vector_steps": self._vector_steps, "main_slice_s": self._step_times[0],
                "wait_s": self._step_times[1]}

    def worker_cores(self) -> list[list[int] | None]:
        """The cores each worker may run on (``os.sched_getaffinity`` in the worker; None where
        the platform does not say), one list per worker."""
        return self._ask("cores", [(w, None) for w in range(len(self.slices))])

    def has_attr(self, attr_name: str) -> bool:
        return bool(self._ask("has_attr", [(0, attr_name)])[0])

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        parts = self._by_worker(indices)
        return [v for r in self._ask("get_attr", [(w, (loc, attr_name)) for w, loc in parts])
                for v in r]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ask("set_attr", [(w, (loc, attr_name, value)) for w, loc in
                               self._by_worker(indices)])

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        parts = self._by_worker(indices)
        return [v for r in self._ask("env_method", [(w, (loc, method_name, method_args,
                                                         method_kwargs)) for w, loc in parts])
                for v in r]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        parts = self._by_worker(indices)
        return [v for r in self._ask("is_wrapped", [(w, (loc, wrapper_class))
                                                    for w, loc in parts]) for v in r]

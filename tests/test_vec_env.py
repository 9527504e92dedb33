"""``agents.vec_env.BatchedSubprocVecEnv`` (issue 17's training throughput): several envs per
worker process, with ``DummyVecEnv``'s semantics env by env. Short episodes
(``max_episode_steps``) put auto-resets inside a few steps."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from agents.train import make_env_fn  # noqa: E402
from agents.vec_env import BatchedSubprocVecEnv, pinning_cores, split_evenly  # noqa: E402

ENV_ID = "wtim_gym/SinkageEscape-v1"
SHORT = {"max_episode_steps": 7}
PINNABLE = hasattr(os, "sched_setaffinity")


def _fns(n: int, kwargs=SHORT):
    return [make_env_fn(ENV_ID, kwargs, None, ()) for _ in range(n)]


def test_split_evenly_covers_every_index_once():
    for n in range(1, 12):
        for parts in range(1, n + 1):
            slices = split_evenly(n, parts)
            assert [i for s in slices for i in s] == list(range(n))
            sizes = [len(s) for s in slices]
            assert max(sizes) - min(sizes) <= 1
    with pytest.raises(ValueError, match=r"n_workers = 4 is invalid: must be in \[1, n_envs = 3\]"):
        split_evenly(3, 4)
    with pytest.raises(ValueError, match="n_workers = 0"):
        split_evenly(3, 0)


CROSS_PROCESS = pytest.mark.cross_process(
    "DummyVecEnv steps in this process, the batched workers in their own")


@CROSS_PROCESS
@pytest.mark.parametrize("step_in_main", [False, True], ids=["workers", "step_in_main"])
def test_batched_steps_are_dummy_vec_env_steps(step_in_main):
    """Same seeds and actions: the same observations, rewards, dones and infos, step by step,
    through auto-resets (episodes of 7 steps) and a re-seeded reset; also with the main
    process stepping the first slice."""
    n, steps = 5, 16
    dummy = DummyVecEnv(_fns(n))
    batched = BatchedSubprocVecEnv(_fns(n), n_workers=2, step_in_main=step_in_main)
    try:
        assert batched.num_envs == n
        assert batched.observation_space == dummy.observation_space
        assert batched.action_space == dummy.action_space
        rng = np.random.default_rng(3)
        for seed in (11, 40):
            dummy.seed(seed)
            batched.seed(seed)
            np.testing.assert_array_equal(batched.reset(), dummy.reset())
            assert [i["trap_length"] if "trap_length" in i else None for i in
                    batched.reset_infos] == [i.get("trap_length") for i in dummy.reset_infos]
            done_seen = False
            for _ in range(steps):
                a = rng.uniform(-1, 1, (n, *dummy.action_space.shape)).astype(np.float32)
                ob, rb, db, ib = batched.step(a)
                od, rd, dd, idd = dummy.step(a)
                np.testing.assert_array_equal(ob, od)
                np.testing.assert_array_equal(rb, rd)
                np.testing.assert_array_equal(db, dd)
                assert rb.dtype == rd.dtype and db.dtype == dd.dtype
                for x, y in zip(ib, idd, strict=True):
                    assert set(x) == set(y)
                    assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                    if "terminal_observation" in y:
                        np.testing.assert_array_equal(x["terminal_observation"],
                                                      y["terminal_observation"])
                        done_seen = True
                    assert x["energy"] == y["energy"]
            assert done_seen  # the auto-reset path ran
    finally:
        dummy.close()
        batched.close()


@pytest.mark.parametrize("step_in_main", [False, True], ids=["workers", "step_in_main"])
def test_attribute_access_reaches_the_right_envs(step_in_main):
    venv = BatchedSubprocVecEnv(_fns(3), n_workers=2, step_in_main=step_in_main)
    try:
        venv.seed(5)
        venv.reset()
        lengths = venv.env_method("trap_parameters")
        assert len(lengths) == 3 and len({p["trap_length"] for p in lengths}) == 3
        assert venv.env_method("trap_parameters", indices=[2]) == [lengths[2]]
        assert venv.get_attr("spec", indices=1)[0].id == ENV_ID
        assert venv.has_attr("trap_parameters") and not venv.has_attr("no_such_attribute")
        assert venv.env_is_wrapped(Monitor) == [True, True, True]
        venv.set_attr("test_marker", 7, indices=[0, 2])
        assert venv.get_attr("test_marker", indices=[0, 2]) == [7, 7]
        with pytest.raises(IndexError, match=r"env index 3 is out of range \[0, 3\)"):
            venv.get_attr("spec", indices=[3])
    finally:
        venv.close()
    venv.close()  # idempotent


@pytest.mark.parametrize("step_in_main", [False, True], ids=["workers", "step_in_main"])
def test_a_worker_error_is_raised_in_the_main_process(step_in_main):
    """An error in a worker, or in the main process's own slice, is the same RuntimeError with
    the env's traceback, and leaves the vec env usable."""
    bad = [make_env_fn(ENV_ID, {"trap_ranges": {"trap_length": [1.0, 0.5]}}, None, ())]
    with pytest.raises(RuntimeError, match="worker failed(.|\n)*trap_length"):
        BatchedSubprocVecEnv(bad, n_workers=1, step_in_main=step_in_main)
    venv = BatchedSubprocVecEnv(_fns(2), n_workers=2, step_in_main=step_in_main)
    try:
        venv.reset()
        for i in (0, 1):  # the first slice (the main process's with step_in_main), the second
            with pytest.raises(RuntimeError, match="no_such_method"):
                venv.env_method("no_such_method", indices=[i])
        with pytest.raises(RuntimeError, match="action must be finite"):
            venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]], np.float32))
        with pytest.raises(RuntimeError, match="action must be finite"):
            venv.step(np.array([[np.nan, 0.0], [0.0, 0.0]], np.float32))
        ob, *_ = venv.step(np.zeros((2, 2), np.float32))  # still usable afterwards
        assert ob.shape == (2, *venv.observation_space.shape)
        with pytest.raises(RuntimeError, match="action must be finite"):
            venv.step(np.full((2, 2), np.nan, np.float32))
        assert not venv.waiting  # so close() does not wait for answers already read
    finally:
        venv.close()  # returns at once after a failed step: its answers have all been read


@CROSS_PROCESS
def test_train_with_batched_workers_is_the_dummy_run(tmp_path):
    """agents.train's run does not depend on the vectorisation, nor on pinning the workers to
    cores: the same model parameters after two PPO updates."""
    from pathlib import Path

    import torch
    from stable_baselines3 import PPO

    from agents.train import load_hyperparams, train

    root = Path(__file__).resolve().parents[1]
    hp = load_hyperparams(root / "configs" / "ppo" / "sinkage_escape_v1.yaml", ENV_ID)
    hp.update(n_steps=32, batch_size=64, n_epochs=2, n_envs=4, env_kwargs={"max_episode_steps": 20})
    params = {}
    kinds = [("dummy", False, False), ("batched", False, False), ("batched", False, True)]
    kinds += [("batched", True, False)] if PINNABLE else []
    for kind, pin, in_main in kinds:
        name = kind + ("_pinned" if pin else "") + ("_in_main" if in_main else "")
        summary = train(ENV_ID, hp, tmp_path / name, seed=3, total_timesteps=256, vec_env=kind,
                        n_workers=2, eval_freq=0, checkpoint_freq=0, progress_bar=False,
                        pin_workers=pin, step_in_main=in_main)
        assert summary["timesteps"] == 256
        _check_wall_time_accounts(summary, kind, in_main, vector_steps=256 // 4)
        params[name] = PPO.load(tmp_path / name / "final_model.zip").policy.state_dict()
    for name in params:
        for k, v in params["dummy"].items():
            assert torch.equal(v, params[name][k]), (name, k)
    with pytest.raises(ValueError, match="vec_env = 'threads' is invalid"):
        train(ENV_ID, hp, tmp_path / "x", vec_env="threads")
    with pytest.raises(ValueError, match="pin_workers = True is invalid with vec_env = 'dummy'"):
        train(ENV_ID, hp, tmp_path / "y", vec_env="dummy", pin_workers=True)
    with pytest.raises(ValueError, match="step_in_main = True is invalid with vec_env = 'subproc'"):
        train(ENV_ID, hp, tmp_path / "z", vec_env="subproc", step_in_main=True)


def _check_wall_time_accounts(summary, kind, in_main, vector_steps):
    """train_summary's breakdown adds up to learn's wall time, and the batched vector env's
    step timings count every vector step and fall inside the rollouts."""
    parts = summary["wall_time_breakdown_s"]
    assert set(parts) == {"setup", "rollouts", "evaluations", "updates"}
    assert all(v >= 0.0 for v in parts.values()), parts
    assert sum(parts.values()) == pytest.approx(summary["wall_time_s"], rel=1e-9)
    assert parts["evaluations"] == 0.0  # eval_freq = 0
    timings = summary["vec_env_step_timings"]
    if kind != "batched":
        assert timings is None
        return
    assert timings["vector_steps"] == vector_steps
    assert (timings["main_slice_s"] > 0.0) == in_main  # exactly 0 without a main slice
    assert timings["wait_s"] > 0.0
    assert timings["main_slice_s"] + timings["wait_s"] <= parts["rollouts"]


@pytest.mark.parametrize("step_in_main", [False, True], ids=["workers", "step_in_main"])
def test_step_timings_count_the_vector_steps(step_in_main):
    """step_timings(): one count per step_wait, the main slice's time only with step_in_main,
    and no more time than the steps took."""
    import time

    venv = BatchedSubprocVecEnv(_fns(3), n_workers=2, step_in_main=step_in_main)
    try:
        venv.reset()
        assert venv.step_timings() == {"vector_steps": 0, "main_slice_s": 0.0, "wait_s": 0.0}
        t0 = time.perf_counter()
        for _ in range(4):
            venv.step(np.zeros((3, 2), np.float32))
        wall = time.perf_counter() - t0
        t = venv.step_timings()
        assert t["vector_steps"] == 4
        assert (t["main_slice_s"] > 0.0) == step_in_main
        assert t["wait_s"] > 0.0
        assert t["main_slice_s"] + t["wait_s"] <= wall
    finally:
        venv.close()


@pytest.mark.skipif(not PINNABLE, reason="pinning needs os.sched_setaffinity (Linux)")
def test_pinned_workers_each_run_on_one_core_of_this_process():
    cores = sorted(os.sched_getaffinity(0))
    n_workers = 3  # more workers than cores on a 2-core machine: the cores repeat in order
    assert pinning_cores(n_workers) == [cores[k % len(cores)] for k in range(n_workers)]
    venv = BatchedSubprocVecEnv(_fns(3), n_workers=n_workers, pin_workers=True)
    free = BatchedSubprocVecEnv(_fns(2), n_workers=2)
    in_main = BatchedSubprocVecEnv(_fns(2), n_workers=2, pin_workers=True, step_in_main=True)
    try:
        assert venv.worker_cores() == [[c] for c in pinning_cores(n_workers)]
        assert free.worker_cores() == [cores, cores]  # unpinned: this process's cores
        # the first slice is this process's own, unpinned; the worker process is pinned
        assert in_main.worker_cores() == [cores, [pinning_cores(2)[1]]]
        assert sorted(os.sched_getaffinity(0)) == cores  # the main process is left alone
        venv.reset()
        ob, *_ = venv.step(np.zeros((3, 2), np.float32))
        assert ob.shape == (3, *venv.observation_space.shape)
    finally:
        venv.close()
        free.close()
        in_main.close()

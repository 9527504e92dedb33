"""Results that do not depend on the CPU's dispatch paths (docs/reproducibility.md).

numpy's matrix products and ``np.linalg`` run OpenBLAS kernels chosen for the processor, and
its transcendental functions run SIMD code of its own on some processors; the physics layers
use :mod:`wtim_gym.sim.portable` instead. Checked here: no such call is left in
``wtim_gym/sim`` and ``wtim_gym/envs``, and whole episodes are bit-identical when OpenBLAS's
kernels and numpy's dispatch targets are forced to other paths in a subprocess (the paths an
AVX-512 or an older x86-64 machine would take). The C core's own clones are compared with its
baseline build by ctest (``dispatch_paths_agree``).
"""

from __future__ import annotations

import ast
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wtim_gym.sim import portable

ROOT = Path(__file__).resolve().parents[1]
PHYSICS = sorted((ROOT / "wtim_gym" / "sim").glob("*.py")) + sorted(
    (ROOT / "wtim_gym" / "envs").glob("*.py"))
# numpy functions whose float64 results depend on the CPU (OpenBLAS kernels; SVML / SIMD)
DISPATCHED = {"dot", "vdot", "inner", "matmul", "tensordot", "einsum", "exp", "expm1", "log",
              "log1p", "log2", "log10", "sin", "cos", "tan", "arcsin", "arccos", "arctan",
              "arctan2", "sinh", "cosh", "tanh", "power", "float_power", "cbrt", "exp2"}


def _dispatched_calls(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(node.op, ast.MatMult):
            found.append(f"{path.name}:{node.lineno}: @")
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.value.id == "np" and node.attr in DISPATCHED | {"linalg"}:
                found.append(f"{path.name}:{node.lineno}: np.{node.attr}")
    return found


def test_the_physics_layers_call_no_cpu_dispatched_numpy_kernel():
    found = [c for p in PHYSICS if p.name != "portable.py" for c in _dispatched_calls(p)]
    assert found == [], "use wtim_gym.sim.portable instead of:\n" + "\n".join(found)


def test_the_scan_finds_what_it_looks_for(tmp_path):
    src = tmp_path / "bad.py"
    src.write_text("import numpy as np\na = np.eye(2) @ np.eye(2)\nb = np.linalg.norm(a)\n"
                   "c = np.cos(a)\na @= a\nd = np.hypot(a, a)\n")
    assert sorted(_dispatched_calls(src)) == [
        "bad.py:2: @", "bad.py:3: np.linalg", "bad.py:4: np.cos", "bad.py:5: @"]


def test_portable_kernels_match_numpy_to_rounding():
    rng = np.random.default_rng(7)
    a, b = rng.standard_normal((7, 5)), rng.standard_normal((5, 3))
    v = rng.standard_normal(5)
    np.testing.assert_allclose(portable.matmul(a, b), a @ b, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(portable.matmul(a, v), a @ v, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(portable.matmul(v, b), v @ b, rtol=1e-13, atol=1e-14)
    m = rng.standard_normal((9, 9)) + 9 * np.eye(9)
    rhs = rng.standard_normal((9, 4))
    np.testing.assert_allclose(portable.solve(m, rhs), np.linalg.solve(m, rhs), rtol=1e-12)
    np.testing.assert_allclose(portable.solve(m, rhs[:, 0]), np.linalg.solve(m, rhs[:, 0]),
                               rtol=1e-12)
    pivot = np.array([[0.0, 1.0], [2.0, 3.0]])  # needs a row swap
    np.testing.assert_allclose(portable.solve(pivot, [1.0, 5.0]), [1.0, 1.0], rtol=1e-15)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        portable.solve(np.ones((2, 2)), [1.0, 2.0])
    with pytest.raises(ValueError, match="align"):
        portable.matmul(a, a)
    A, z = rng.standard_normal((5, 3)), rng.standard_normal(5)
    np.testing.assert_allclose(portable.lstsq(A, z), np.linalg.lstsq(A, z, rcond=None)[0],
                               rtol=1e-10)
    assert portable.norm(v) == pytest.approx(float(np.linalg.norm(v)), rel=1e-15)
    np.testing.assert_allclose(portable.norm(a, axis=1, keepdims=True),
                               np.linalg.norm(a, axis=1, keepdims=True), rtol=1e-15)
    x = rng.uniform(0.1, 5.0, (4, 6))
    np.testing.assert_allclose(portable.cos(x), np.cos(x), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(portable.power(x, -0.9), x ** -0.9, rtol=1e-15)
    np.testing.assert_allclose(portable.cis(x), np.exp(1j * x), rtol=1e-15, atol=1e-16)


_EPISODES = """
import hashlib, sys, warnings
import gymnasium as gym, numpy as np
import wtim_gym  # noqa: F401
warnings.simplefilter("ignore")
for env_id, kw, n in [("wtim_gym/SinkageEscape-v0", {}, 120),
                      ("wtim_gym/SlopeTraversal-v0", {"rover": "mer"}, 12),
                      ("wtim_gym/SinkageEscapeInching-v0", {}, 4)]:
    env = gym.make(env_id, **kw)
    obs, _ = env.reset(seed=3)
    rng, h = np.random.default_rng(3), hashlib.sha256(obs.tobytes())
    for _ in range(n):
        a = np.clip(rng.uniform(-1, 1, env.action_space.shape) + 0.5, -1, 1)
        obs, r, term, trunc, info = env.step(a.astype(np.float32))
        h.update(obs.tobytes() + np.float64(r).tobytes() + bytes([term, trunc]))
        if term or trunc:
            break
    env.close()
    print(env_id, h.hexdigest())
"""


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _variants() -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {"default": {}}
    if platform.machine().lower() in ("x86_64", "amd64"):
        out["OpenBLAS Prescott kernels"] = {"OPENBLAS_CORETYPE": "Prescott"}
        out["OpenBLAS Sandybridge kernels"] = {"OPENBLAS_CORETYPE": "Sandybridge"}
        flags = _cpu_flags()
        if "avx2" in flags:
            out["OpenBLAS Haswell kernels"] = {"OPENBLAS_CORETYPE": "Haswell"}
        # numpy >= 2.4 names its dispatch targets by x86-64 level
        levels = np.lib.NumpyVersion(np.__version__) >= "2.4.0"
        if levels and {"avx512f", "avx512bw", "avx512dq", "avx512vl"} <= flags:
            out["OpenBLAS SkylakeX kernels"] = {"OPENBLAS_CORETYPE": "SkylakeX"}
            out["numpy without AVX-512"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V4"}
        if levels and "avx2" in flags and "numpy without AVX-512" not in out:
            out["numpy without AVX2"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V3"}
    return out


def test_episodes_are_bit_identical_under_every_forced_dispatch_path():
    """The same episodes (a rigid Husky in the trap, MER on the slope, mer_inch in its trap)
    under each OpenBLAS kernel and numpy dispatch target this CPU can run: one digest."""
    digests = {}
    for name, extra in _variants().items():
        env = {k: v for k, v in os.environ.items()
               if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
        env.update(extra)
        run = subprocess.run([sys.executable, "-c", _EPISODES], env=env, capture_output=True,
                             text=True, timeout=600, cwd=ROOT)
        assert run.returncode == 0, f"{name}: {run.stderr[-2000:]}"
        digests[name] = run.stdout
    assert len(digests) >= 1
    first = digests["default"]
    assert first.count("\n") == 3
    for name, out in digests.items():
        assert out == first, f"{name} differs from the default path:\n{out}\n{first}"


@pytest.mark.symmetric_start("the yaw offset's rover rings sideways while it settles: "
                              "test_sim_settling.test_a_rigid_rover_at_rest_off_the_x_axis_"
                              "does_not_ring; the others compare the exact offsets")
def test_start_offset_moves_the_start_pose_by_exactly_that_much():
    """``start_offset`` (x, y, yaw) is added to the task's start pose before the rover is
    placed; the default leaves it as it was, and a bad value names the key."""
    import gymnasium as gym

    poses = {}
    for offset in [(0.0, 0.0, 0.0), (0.01, -0.02, 0.0), (0.0, 0.0, 0.05)]:
        env = gym.make("wtim_gym/TractionControl-v0", start_offset=offset)
        try:
            env.reset(seed=1)
            sim = env.unwrapped.sim
            pos, _ = sim.base_pose()
            poses[offset] = (pos.copy(), float(sim.roll_pitch_yaw()[2]))
        finally:
            env.close()
    (p0, yaw0), (p1, yaw1), (_, yaw2) = poses.values()
    assert p1 - p0 == pytest.approx([0.01, -0.02, 0.0], abs=1e-9)  # (its centre of mass)
    assert yaw1 == yaw0 and yaw2 - yaw0 == pytest.approx(0.05, abs=1e-4)  # (settled)
    for bad, key in [((0.2, 0.0, 0.0), r"start_offset\.x"), ((0.0, 0.0, float("nan")),
                     r"start_offset\.yaw"), ((0.0, 0.0), "start_offset"),
                     ((0.0, True, 0.0), r"start_offset\.y")]:
        with pytest.raises(ValueError, match=key):
            gym.make("wtim_gym/TractionControl-v0", start_offset=bad)

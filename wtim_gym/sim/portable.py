"""Linear algebra and transcendental functions whose results do not depend on the CPU.

numpy hands matrix products (``@``, ``np.dot``) and ``np.linalg`` to OpenBLAS, which picks its
kernels for the processor at run time (Haswell, SkylakeX, Zen, ... : different blocking and
fused multiply-adds), and it evaluates ``np.cos``, ``np.exp``, ``np.power`` and the like with
SIMD code of its own on some processors (Intel's SVML on AVX-512 machines, its own ``tanh`` on
AVX2 ones). Either way the last bits of a result depend on the machine, and the soil coupling
amplifies last-bit differences into different trajectories (measured: docs/reproducibility.md).

Everything here uses only IEEE-exact element-wise arithmetic (``+ - * /``, ``sqrt``), sums in a
fixed order, and Python's ``math`` module (the C library's libm) for transcendental functions,
so the simulation computes the same bits on every x86-64 machine with the same C library code
path. The physics layers (``wtim_gym.sim``, ``wtim_gym.envs``) use these instead of numpy's
dispatched kernels (``tests/test_reproducibility.py`` checks both: no such call in those
modules, and bit-identical trajectories under each OpenBLAS kernel and numpy dispatch target).
The arrays are small (3 x 3 frames, MER's ~20 x 20 mass matrix), so speed does not matter.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable

import numpy as np

__all__ = ["matmul", "solve", "lstsq", "norm", "cos", "power", "cis"]


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 1-D or 2-D float arrays, summed over the inner index in increasing order
    (no BLAS)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a2 = a[None, :] if a.ndim == 1 else a
    b2 = b[:, None] if b.ndim == 1 else b
    if a2.ndim != 2 or b2.ndim != 2 or a2.shape[1] != b2.shape[0]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not align")
    out = np.zeros((a2.shape[0], b2.shape[1]))
    for k in range(a2.shape[1]):  # one rank-1 update per inner index: a fixed order of sums
        out += np.multiply.outer(a2[:, k], b2[k, :])
    if a.ndim == 1:
        out = out[0]
    if b.ndim == 1:
        out = out[..., 0]
    return out


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with ``a @ x = b`` (a square, b 1-D or 2-D) by Gaussian elimination with partial
    pivoting (no LAPACK). Raises ``np.linalg.LinAlgError`` if ``a`` is singular."""
    m = np.array(a, dtype=float)
    x = np.array(b, dtype=float)
    n = m.shape[0]
    if m.ndim != 2 or m.shape[1] != n or x.shape[0] != n:
        raise ValueError(f"solve: a {m.shape} must be square and match b {x.shape}")
    vec = x.ndim == 1
    if vec:
        x = x[:, None]
    for k in range(n):
        piv = k + int(np.argmax(np.abs(m[k:, k])))
        if m[piv, k] == 0.0:
            raise np.linalg.LinAlgError("solve: singular matrix")
        if piv != k:
            m[[k, piv]] = m[[piv, k]]
            x[[k, piv]] = x[[piv, k]]
        f = m[k + 1:, k] / m[k, k]
        m[k + 1:, k:] -= np.multiply.outer(f, m[k, k:])
        x[k + 1:] -= np.multiply.outer(f, x[k])
    for k in range(n - 1, -1, -1):  # back substitution, row by row
        acc = x[k].copy()
        for j in range(k + 1, n):
            acc -= m[k, j] * x[j]
        x[k] = acc / m[k, k]
    return x[:, 0] if vec else x


def lstsq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The least-squares solution of ``a @ x ≈ b`` (a of full column rank) from the normal
    equations; for the small, well-conditioned fits of the simulation (a start plane through
    five points)."""
    at = np.asarray(a, dtype=float).T
    return solve(matmul(at, a), matmul(at, b))


def norm(v: np.ndarray, axis: int | None = None, keepdims: bool = False) -> np.ndarray | float:
    """The Euclidean norm: of the whole array (a float) or along ``axis``, the squares summed
    in a fixed order."""
    v = np.asarray(v, dtype=float)
    if axis is None:
        return math.sqrt(float(np.add.reduce(np.square(v).ravel())))
    return np.sqrt(np.add.reduce(np.square(v), axis=axis, keepdims=keepdims))


def _elementwise(fn: Callable[..., float], *args: np.ndarray) -> np.ndarray:
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in args))
    flat = [x.ravel().tolist() for x in arrs]
    return np.array([fn(*v) for v in zip(*flat, strict=True)],
                    dtype=float).reshape(arrs[0].shape)


def cos(x: np.ndarray) -> np.ndarray:
    """Element-wise cosine through libm (``math.cos``)."""
    return _elementwise(math.cos, x)


def power(x: np.ndarray, y: np.ndarray | float) -> np.ndarray:
    """Element-wise ``x ** y`` through libm (``math.pow``; x >= 0)."""
    return _elementwise(math.pow, x, y)


def cis(phase: np.ndarray) -> np.ndarray:
    """Element-wise ``exp(1j * phase)`` through libm (``cmath.exp``)."""
    p = np.asarray(phase, dtype=float)
    return np.array([cmath.exp(1j * v) for v in p.ravel().tolist()],
                    dtype=complex).reshape(p.shape)

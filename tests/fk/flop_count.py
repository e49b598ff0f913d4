"""Count the floating-point operations of the compiled driver by running its Python source on a counting float.

Every kernel of :mod:`isolator.fk.compiled` is a numba function whose ``py_func`` is plain Python; with
the module's helpers swapped for their ``py_func`` (the explicit FMA for a Python one that counts 2)
and a work buffer of :class:`Counted` floats, one run of a driver's ``py_func`` counts every
``+ - * /`` and ``sqrt`` it executes. The padding lanes of the SIMD leg loops (legs 7, 8) are not
counted (``_LANES`` is 6 while counting). An independent route for
:func:`isolator.fk.timer.flops_per_iteration` (hand counts of the source).
"""

from __future__ import annotations

import contextlib
import types
from collections.abc import Iterator

import numpy as np

from isolator.fk import compiled as C
from isolator.fk import kernels as K

_N = [0]


class Counted(float):
    """A float whose ``+ - * /`` count one flop each (negation and abs are free)."""

    def _op(self, v: float) -> Counted:
        _N[0] += 1
        return Counted(v)

    def __add__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(self) + float(o))

    __radd__ = __add__

    def __sub__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(self) - float(o))

    def __rsub__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(o) - float(self))

    def __mul__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(self) * float(o))

    __rmul__ = __mul__

    def __truediv__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(self) / float(o))

    def __rtruediv__(self, o):  # type: ignore[no-untyped-def, override]
        return self._op(float(o) / float(self))

    def __neg__(self):  # type: ignore[no-untyped-def, override]
        return Counted(-float(self))

    def __abs__(self):  # type: ignore[no-untyped-def, override]
        return Counted(abs(float(self)))


def _fma(a: float, b: float, c: float) -> Counted:
    _N[0] += 2
    return Counted(float(a) * float(b) + float(c))


class _NumPy(types.SimpleNamespace):
    """``np`` inside the kernels: transcendental functions are not counted, ``sqrt`` is."""

    def __getattr__(self, k: str):  # type: ignore[no-untyped-def]
        return getattr(np, k)

    @staticmethod
    def sin(x: float) -> Counted:
        return Counted(np.sin(float(x)))

    @staticmethod
    def cos(x: float) -> Counted:
        return Counted(np.cos(float(x)))

    @staticmethod
    def sqrt(x: float) -> Counted:
        _N[0] += 1
        return Counted(np.sqrt(float(x)))

    @staticmethod
    def isfinite(x: float) -> bool:
        return bool(np.isfinite(float(x)))


@contextlib.contextmanager
def counting() -> Iterator[list[int]]:
    """Patch :mod:`isolator.fk.kernels` and :mod:`isolator.fk.compiled` to run their Python sources,
    counting; yields the counter."""
    missing = object()
    saved = []
    try:
        for mod in (K, C):
            patch = {k: v.py_func for k, v in vars(mod).items() if hasattr(v, "py_func")}
            patch.update(_fma=_fma, np=_NumPy(), _LANES=6)
            for k, v in patch.items():
                saved.append((mod, k, vars(mod).get(k, missing)))
                setattr(mod, k, v)
        yield _N
    finally:
        for mod, k, v in reversed(saved):
            if v is missing:
                delattr(mod, k)
            else:
                setattr(mod, k, v)


def work_buffer(a: np.ndarray, b: np.ndarray, Cv: np.ndarray, lengths: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """A work buffer of :class:`Counted` with the joints and the problem packed (use inside :func:`counting`)."""
    w = np.zeros(C.WORK_SIZE)
    C._prepare(np.ascontiguousarray(a, float), np.ascontiguousarray(b, float), Cv, lengths, x0, w)
    out = np.empty(C.WORK_SIZE, dtype=object)
    for i in range(C.WORK_SIZE):
        out[i] = Counted(float(w[i]))
    return out


def flops_of_update(method: str, a, b, Cv, lengths, x0, k: int) -> int:  # type: ignore[no-untyped-def]
    """Flops of update ``k`` (0-based) of the untraced driver: ``count(max_iter = k + 1) - count(max_iter = k)``,
    with the residual test disabled (``f_tol = -1``) so both runs do their updates."""
    drive = getattr(C, f"_drive_{method}")
    counts = []
    for m in (k, k + 1):
        w = work_buffer(a, b, Cv, lengths, np.asarray(x0, dtype=float))
        with counting() as n:
            n[0] = 0
            drive.py_func(w, -1.0, m, 1e6, 1, 1e-12, w)
            counts.append(n[0])
    return counts[1] - counts[0]

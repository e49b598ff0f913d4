"""The cycle timer and the flop counts (isolator.fk.timer)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from isolator.fk import timer as T
from isolator.fk.methods import COMPILED_METHODS


def test_timer_measures_a_known_cost_within_a_loose_factor():
    hz = T.tick_frequency_hz(0.02)
    sink = np.zeros(1)
    n = 2_000_000
    T.time_spin(1000, 3, sink)  # compile
    ticks = T.time_spin(n, 5, sink)
    sink[0] += T.spin_kernel(1000, sink[0])  # warm the Python-level dispatch too (no compile/load in the wall time)
    t0 = time.perf_counter()
    for _ in range(5):
        sink[0] += T.spin_kernel(n, sink[0])
    wall = (time.perf_counter() - t0) / 5
    measured = ticks / hz
    assert 0.5 < measured / wall < 2.0, (measured, wall)
    assert T.timer_overhead_ticks(1000) < 0.01 * hz * 1e-3  # an empty region costs far less than 10 us


def test_flop_counts():
    for m in COMPILED_METHODS:
        parts = T.flops_per_iteration(m)
        assert parts["total"] == sum(v for k, v in parts.items() if k not in ("total", "transcendentals"))
        assert T.FLOPS_PER_ITERATION[m] == parts
    # Newton: J (1024) + f from J (144) + Gaussian elimination of 8 x 8 (372 + 64 back substitution) + the step (8)
    assert T.flops_per_iteration("newton_dq")["total"] == 1024 + 144 + 372 + 64 + 8
    with pytest.raises(ValueError, match="method"):
        T.flops_per_iteration("scipy_hybr")

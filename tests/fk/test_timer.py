"""The cycle timer and the flop counts (isolator.fk.timer)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from isolator import load_geometry
from isolator.fk import kernels as K
from isolator.fk import timer as T
from isolator.fk.methods import COMPILED_METHODS, REGISTRY
from isolator.fk.reference import paper_initial_guess
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import quadratic_system
from isolator.quaternion import rotation_from_euler
from isolator.workspace import euler_guess_from_dual_quaternion

from . import flop_count

G = load_geometry("paper_table")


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
    with pytest.raises(ValueError, match="method"):
        T.flops_per_iteration("scipy_hybr")


@pytest.mark.parametrize("method", COMPILED_METHODS)
def test_flop_counts_equal_the_operations_the_kernels_execute(method):
    """The documented counts against a count of every operation the driver's Python source executes
    (tests/fk/flop_count.py), at updates 1 and 2 from the paper's guess (broyden: rank-one updates there)."""
    L = leg_lengths(G, np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True))
    _, Cv = quadratic_system(G, L)
    x0 = paper_initial_guess()
    if REGISTRY[method].unknowns == "euler":
        x0 = euler_guess_from_dual_quaternion(x0[None])[0]
    counted = {flop_count.flops_of_update(method, G.a, G.b, Cv, L, x0, k) for k in (0, 1)}
    if method == "broyden_paper":  # update 0 has no inverse update (Eq. 40 needs x_{k-1})
        counted = {flop_count.flops_of_update(method, G.a, G.b, Cv, L, x0, k) for k in (1, 2)}
    assert counted == {T.flops_per_iteration(method)["total"]}


def test_flop_counts_of_the_parts():
    L = leg_lengths(G, np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True))
    _, Cv = quadratic_system(G, L)
    w = flop_count.work_buffer(G.a, G.b, Cv, L, paper_initial_guess())
    with flop_count.counting() as n:
        for grad, expected in ((False, T.DQ_F_FLOPS), (True, T.DQ_F_GRAD_FLOPS)):
            n[0] = 0
            K._dq_legs(w, K._X, K._F, grad)
            assert n[0] == expected
        K._dq_newton_step(w)  # sets up the reduced system
        n[0] = 0
        assert K._solve6(w) == (True, False)  # the Schur route
        assert n[0] == T.SOLVE6_FLOPS

"""The compiled driver (isolator.fk.compiled) against the NumPy reference (isolator.fk.reference), iterate by iterate."""

from __future__ import annotations

import numpy as np
import pytest

from isolator import forward_kinematics, load_geometry
from isolator.fk import compiled as C
from isolator.fk import timer as T
from isolator.fk.methods import COMPILED_METHODS, REGISTRY, STATUS_NAMES
from isolator.fk.reference import paper_initial_guess
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import quadratic_system
from isolator.quaternion import rotation_from_euler
from isolator.workspace import chunk_rng, euler_guess_from_dual_quaternion, perturbed_guesses, sample_poses

G = load_geometry("paper_table")
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
PAPER_LENGTHS = leg_lengths(G, np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True))
_S = sample_poses(G, 12, chunk_rng(5, 0, 1), BOX, 12)
SAMPLE = [
    (_S.lengths[i], x0) for i, x0 in enumerate(perturbed_guesses(_S.P, _S.R, np.random.default_rng(1), 5.0, 5.0)[0])
]

#: Norm-wise relative difference allowed between the two backends' iterates. The compiled driver
#: evaluates f as J(x) x / 2 + C (Eq. 36) and solves by its own Gaussian elimination, the reference by
#: einsum and LAPACK: both differ in the last bits, and Broyden's rank-one updates (division by
#: s^T H y, which shrinks with the steps) amplify that; measured: <= 2e-10 on the paper's case for
#: every method, <= 3e-11 (Newton) and <= 6e-9 (Broyden, Eq. 40 diverging) on the sample.
RTOL_PAPER = 1e-9
RTOL_SAMPLE = {"newton_dq": 1e-10, "newton_euler": 1e-10, "broyden": 1e-8, "broyden_paper": 1e-8}


def _compare(method, lengths, x0, rtol):
    ref = forward_kinematics(G, lengths, x0, method=method, trace=True)
    com = forward_kinematics(G, lengths, x0, method=method, backend="numba", trace=True)
    assert (com.iterations, com.status) == (ref.iterations, ref.status)
    a, b = ref.native_iterates, com.native_iterates
    assert a.shape == b.shape
    rel = np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1)
    assert rel.max() <= rtol, (method, rel.max())
    # the residual histories: relative, with a floor at 1e-9 of the initial residual (converged
    # residuals are rounding noise in both backends)
    h_ref, h_com = ref.residual_history, com.residual_history
    np.testing.assert_allclose(h_com, h_ref, rtol=1e-6, atol=1e-9 * h_ref[0])
    np.testing.assert_allclose(com.iterates, ref.iterates, rtol=0, atol=rtol * np.abs(ref.iterates).max())
    return ref, com


@pytest.mark.parametrize("method", COMPILED_METHODS)
def test_paper_case_iterate_by_iterate(method):
    ref, com = _compare(method, PAPER_LENGTHS, None, RTOL_PAPER)
    assert com.iterations == {"newton_dq": 9, "broyden": 18, "broyden_paper": 100, "newton_euler": 7}[method]
    assert com.backend == "numba" and com.converged == ref.converged


@pytest.mark.parametrize("method", COMPILED_METHODS)
def test_seeded_sample_iterate_by_iterate(method):
    statuses = set()
    for lengths, x0 in SAMPLE:
        ref, _ = _compare(method, lengths, x0, RTOL_SAMPLE[method])
        statuses.add(ref.status)
    assert statuses  # the sample covers converged runs (and, for Eq. 40, diverging ones)
    assert ("converged" in statuses) != (method == "broyden_paper")


@pytest.mark.parametrize("method", COMPILED_METHODS)
def test_untraced_driver_is_the_traced_one(method):
    """The timing study's untraced specialisation returns bit for bit the last row of the traced one."""
    L = np.array([PAPER_LENGTHS] + [lengths for lengths, _ in SAMPLE])
    x0 = np.array([paper_initial_guess()] + [x for _, x in SAMPLE])
    euler = REGISTRY[method].unknowns == "euler"
    X0 = euler_guess_from_dual_quaternion(x0) if euler else x0
    Q, _ = quadratic_system(G, L[0])
    args = C.batch_inputs(Q, G.a, G.b, L)
    timed = T.run_method(method, *args, X0, 1e-4, 100, repeats=1)
    batch = T.run_method(method, *args, X0, 1e-4, 100, timed=False, n_blocks=3)
    for key in ("x", "iterations", "status", "residual"):
        np.testing.assert_array_equal(batch[key], timed[key])
    Qc, Cs, a, b, Ls = args
    for p in range(len(L)):
        it, st, its, hist = C.solve_traced(method, Qc, Cs[p], a, b, Ls[p], X0[p], 1e-4, 100, 1e6)
        assert (it, st) == (timed["iterations"][p], timed["status"][p])
        np.testing.assert_array_equal(its[-1], timed["x"][p])
        assert hist[-1] == timed["residual"][p]
        assert np.all(np.isfinite(its)) and STATUS_NAMES[st]


def test_solve_traced_rejects_bad_input():
    Q, Cv = quadratic_system(G, PAPER_LENGTHS)
    with pytest.raises(ValueError, match="method"):
        C.solve_traced("scipy_hybr", Q, Cv, G.a, G.b, PAPER_LENGTHS, paper_initial_guess(), 1e-4, 10, 1e6)
    with pytest.raises(ValueError, match="x0"):
        C.solve_traced("newton_euler", Q, Cv, G.a, G.b, PAPER_LENGTHS, paper_initial_guess(), 1e-4, 10, 1e6)
    with pytest.raises(ValueError, match="lengths"):
        C.batch_inputs(Q, G.a, G.b, np.ones((2, 5)))

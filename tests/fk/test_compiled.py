"""The compiled driver (isolator.fk.compiled) against the NumPy reference (isolator.fk.reference), iterate by iterate."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from isolator import forward_kinematics, load_geometry
from isolator.fk import compiled as C
from isolator.fk import kernels as K
from isolator.fk import timer as T
from isolator.fk.euler import euler_leg_jacobian, euler_leg_residual
from isolator.fk.methods import COMPILED_METHODS, REGISTRY, STATUS_NAMES
from isolator.fk.reference import paper_initial_guess
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system, residual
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
#: evaluates f and J from the leg vectors, solves the Newton step in rotated unknowns by a Schur
#: complement (explicit FMAs), the reference by einsum and LAPACK: both differ in the last bits, and
#: Broyden's rank-one updates (division by s^T H y, which shrinks with the steps) amplify that;
#: measured: <= 1.1e-10 on the paper's case for every method, <= 1.8e-11 (Newton) and <= 4.8e-9
#: (Broyden, Eq. 40 diverging) on the sample.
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


# ---- the kernels' pieces against independent routes -----------------------------------------
_A, _B = np.ascontiguousarray(G.a), np.ascontiguousarray(G.b)
_Q, _CV = quadratic_system(G, PAPER_LENGTHS)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=8, max_size=8), st.floats(-50.0, 50.0))
def test_leg_vector_system_is_the_quadratic_form(x, scale):
    """f and J from the leg vectors (Eq. 25) equal x^T Q x / 2 + C and x^T Q (Eqs. 32, 35)."""
    x = np.array(x)
    x[4:] *= scale
    f, J = np.empty(8), np.empty((8, 8))
    r = K.dq_residual_jacobian(_A, _B, _CV, x, f, J)
    f_ref, J_ref = residual(_Q, _CV, x), jacobian(_Q, x)
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(f_ref).max()))
    np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(J_ref).max()))
    assert r == np.abs(f).max()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-30.0, 30.0), min_size=3, max_size=3), st.lists(st.floats(-1.4, 1.4), min_size=3, max_size=3))
def test_euler_rows_are_the_rotation_matrix_model(p, angles):
    """[2 v_i | 2 (R a_i x v_i)^T T] equals the Jacobian of Eq. 46 by dR/d(angles) (isolator.fk.euler)."""
    y = np.r_[np.array(p) + [0.0, 0.0, 100.0], angles]
    f, J = np.empty(6), np.empty((6, 6))
    K.euler_residual_jacobian(_A, _B, PAPER_LENGTHS, y, f, J)
    f_ref, J_ref = euler_leg_residual(G, PAPER_LENGTHS, y), euler_leg_jacobian(G, y)
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-11 * np.abs(f_ref).max())
    np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12 * np.abs(J_ref).max())


def _solve6(Z, r):
    w = np.zeros(K.WORK_SIZE)
    w[K._Z : K._Z + 48] = np.pad(Z, ((0, 2), (0, 0))).T.ravel()  # column-major, column stride 8
    w[K._ZR : K._ZR + 6] = r
    solved, fallback = _run_solve6(w)
    return solved, fallback, w[K._ZU : K._ZU + 6].copy()


@njit
def _run_solve6(w):
    return K._solve6(w)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 1e-5, 1e-9]))
def test_solve6_against_lapack(seed, squeeze):
    """The 6 x 6 solve: Schur route for a well-conditioned pivot block, Gauss fallback when B1 is nearly
    singular (rows squeezed together), both equal to LAPACK within the condition number's rounding."""
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(6, 6))
    if squeeze:
        Z[2, 3:] = Z[0, 3:] + squeeze * rng.normal(size=3)  # B1 = Z[0::2, 3:] nearly singular, Z not
    r = rng.normal(size=6)
    solved, fallback, u = _solve6(Z, r)
    u_ref = np.linalg.solve(Z, r)
    B1 = Z[0::2, 3:]
    hadamard = abs(np.linalg.det(B1)) / np.prod(np.linalg.norm(B1, axis=1))
    assert solved and fallback == (hadamard < K.SCHUR_MIN_RATIO)
    assert fallback or not squeeze
    err = np.linalg.norm(u - u_ref) / np.linalg.norm(u_ref)
    # Gauss with pivoting: rounding times cond(Z); the Schur route (no pivoting across the blocks) also
    # times the row-normalised pivot block's condition number, at most ~3 / SCHUR_MIN_RATIO = 60
    growth = 1.0 if fallback else np.linalg.cond(B1 / np.linalg.norm(B1, axis=1)[:, None])
    assert err <= 1e-14 * np.linalg.cond(Z) * growth, (err, np.linalg.cond(Z), growth)


def test_solve6_reports_an_exactly_singular_system():
    Z = np.ones((6, 6))
    solved, fallback, _ = _solve6(Z, np.ones(6))
    assert not solved and fallback


def test_solve6_pivot_block_with_a_zero_row_takes_the_fallback():
    """A zero row in B1 (e.g. a leg vector that vanishes) has determinant 0: Gauss, finite, as LAPACK."""
    Z = np.random.default_rng(0).normal(size=(6, 6))
    Z[0, 3:] = 0.0
    r = np.arange(1.0, 7.0)
    solved, fallback, u = _solve6(Z, r)
    assert solved and fallback
    np.testing.assert_allclose(u, np.linalg.solve(Z, r), rtol=1e-12 * np.linalg.cond(Z))


def test_singular_schur_complement_is_reported():
    """B1 well conditioned, Z singular with S = 0 exactly (rows 3, 5 copies of rows 0, 4 scaled by 2 exactly,
    chosen so that B2 B1^-1 A1 = A2 in exact arithmetic): the pivoted Gauss decides; it reports singular."""
    Z = np.zeros((6, 6))
    Z[0::2, 3:] = np.eye(3)  # B1 = I
    Z[0::2, :3] = np.diag([1.0, 2.0, 4.0])  # A1
    Z[1::2] = 2.0 * Z[0::2]  # A2 = 2 A1, B2 = 2 B1: S = A2 - B2 B1^-1 A1 = 0
    solved, fallback, _ = _solve6(Z, np.ones(6))
    assert fallback and not solved


def _timed(method, lengths, X0):
    Qc, Cs, a, b, L = C.batch_inputs(_Q, G.a, G.b, lengths)
    out, work = np.empty(X0.shape[1]), np.empty(K.WORK_SIZE)
    rows = []
    for p in range(len(L)):
        it, st_, _ = C.solve_one(C.M.METHOD_CODES[method], Qc, Cs[p], a, b, L[p], X0[p], 1e-4, 100, 1e6, out, work)
        rows.append((it, st_, work[-1]))
    return rows


@njit
def _step_at(a, b, C_, lengths, x, euler, work):
    """The compiled Newton step at ``x`` (the driver's arithmetic): ``(dx, used_fallback)``."""
    K._pack_joints(a, b, work)
    K._pack_pose(C_, lengths, x, x.shape[0], work)
    if euler:
        K._euler_legs(work, K._X, K._F)
        ok, fb = K._euler_newton_step(work)
    else:
        K._dq_legs(work, K._X, K._F, True)
        ok, fb = K._dq_newton_step(work)
    return work[K._DX : K._DX + x.shape[0]].copy(), ok, fb


@pytest.mark.parametrize("method", ["newton_dq", "newton_euler"])
def test_newton_steps_through_the_gauss_fallback_are_newton_steps(method):
    """At every iterate of seeded far-guess runs whose 6 x 6 solve takes the pivoted fallback (B1 ill-conditioned),
    the compiled step equals J(x)^-1 f(x) by LAPACK within the rounding of cond(J) (the runs themselves are
    chaotic from 10 mm / 10 deg guesses, so whole trajectories are not compared). The sample is searched."""
    euler = method == "newton_euler"
    s = sample_poses(G, 200, chunk_rng(11, 0, 1), BOX, 12)
    x0 = perturbed_guesses(s.P, s.R, np.random.default_rng(2), 10.0, 10.0)[0]
    X0 = euler_guess_from_dual_quaternion(x0) if euler else x0
    work, checked = np.empty(K.WORK_SIZE), 0
    for p in range(len(X0)):
        Q, Cv = quadratic_system(G, s.lengths[p])
        _, _, its, _ = C.solve_traced(method, Q, Cv, G.a, G.b, s.lengths[p], X0[p], 1e-4, 30, 1e6)
        for x in its[:-1]:
            dx, ok, fb = _step_at(_A, _B, Cv, s.lengths[p], np.ascontiguousarray(x), euler, work)
            if not (fb and ok):
                continue
            if euler:
                J, f = euler_leg_jacobian(G, x), euler_leg_residual(G, s.lengths[p], x)
            else:
                J, f = jacobian(Q, x), residual(Q, Cv, x)
            ref = np.linalg.solve(J, f)
            err = np.linalg.norm(dx - ref) / np.linalg.norm(ref)
            assert err <= 1e-13 * np.linalg.cond(J), (p, err, np.linalg.cond(J))
            checked += 1
    assert checked >= 3, checked


def test_gimbal_lock_is_singular_in_both_backends():
    """newton_euler started at beta = 90 deg - 1e-7 deg (|cos beta| < GIMBAL_LOCK_COS): status singular, 0 updates."""
    from isolator.quaternion import dual_quaternion_from_pose

    x0 = dual_quaternion_from_pose(
        np.array([0.0, 0.0, 100.0]), rotation_from_euler([0.0, 89.9999999, 0.0], degrees=True)
    )
    for backend in ("numpy", "numba"):
        for trace in (True, False):
            r = forward_kinematics(G, PAPER_LENGTHS, x0, method="newton_euler", backend=backend, trace=trace)
            assert (r.status, r.iterations) == ("singular", 0), (backend, trace)


def test_sequence_restarts_from_its_own_guess_after_a_failed_pose():
    """solve_sequence: pose 1 (unreachable lengths) fails, pose 2 then starts from X0[2], not from pose 1's answer."""
    L = np.array([PAPER_LENGTHS, np.full(6, 50.0), PAPER_LENGTHS * 1.001])
    X0 = np.repeat(paper_initial_guess()[None], 3, axis=0)
    Qc, Cs, a, b, Lc = C.batch_inputs(_Q, G.a, G.b, L)
    out, it = np.empty((3, 8)), np.zeros(3, np.int64)
    st_, res = np.zeros(3, np.int64), np.zeros(3)
    C.solve_sequence(0, Qc, Cs, a, b, Lc, X0, 1e-4, 100, 1e6, 1, 1e-12, out, it, st_, res)
    assert STATUS_NAMES[st_[0]] == "converged" and STATUS_NAMES[st_[1]] != "converged"
    single = np.empty(8)
    it2, st2, r2 = C.solve_one(0, Qc, Cs[2], a, b, Lc[2], X0[2], 1e-4, 100, 1e6, single, np.empty(K.WORK_SIZE))
    assert (it[2], st_[2], res[2]) == (it2, st2, r2)
    np.testing.assert_array_equal(out[2], single)


def test_fallback_count_is_returned_in_the_work_buffer():
    """The driver writes how many Newton steps took the Gauss fallback to work[-1] (the bench reports it)."""
    Qc, Cs, a, b, L = C.batch_inputs(_Q, G.a, G.b, PAPER_LENGTHS[None])
    out, work = np.empty(8), np.empty(K.WORK_SIZE)
    it, st_, _ = C.solve_one(0, Qc, Cs[0], a, b, L[0], paper_initial_guess(), 1e-4, 100, 1e6, out, work)
    assert STATUS_NAMES[st_] == "converged" and work[-1] == 0  # the paper case never needs it
    s = sample_poses(G, 300, chunk_rng(11, 0, 1), BOX, 12)
    x0 = perturbed_guesses(s.P, s.R, np.random.default_rng(2), 10.0, 10.0)[0]
    rows = _timed("newton_dq", s.lengths, x0)
    assert all(0 <= fb <= it for it, _, fb in rows) and any(fb > 0 for _, _, fb in rows)

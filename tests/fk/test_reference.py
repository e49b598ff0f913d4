"""Tests of the NumPy reference of forward kinematics (isolator.fk.reference, isolator.fk.euler, isolator.fk.result)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from isolator import FKResult, TerminationCondition, forward_kinematics
from isolator.fk import methods as M
from isolator.fk.euler import euler_leg_jacobian, euler_leg_residual
from isolator.fk.methods import METHODS
from isolator.fk.reference import NewtonDQ, drive, paper_initial_guess, pose_errors
from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system, residual
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler
from isolator.stages.fk_convergence import eq40_consistency

G = load_geometry("paper_table")
TEST_P = np.array([5.0, 15.0, 100.0])
TEST_EULER = np.array([8.0, -5.0, 10.0])


def _case(P, euler_deg):
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    return R, leg_lengths(G, P, R)


def _tilted_poses(n, seed):
    """Seeded poses away from the nominal (torsion-singular) pose: tilt 4-10 deg, cond(J) checked."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        P = np.array([0.0, 0.0, G.h]) + rng.uniform(-6, 6, 3)
        eul = rng.uniform(4, 10, 3) * rng.choice([-1, 1], 3)
        R, lengths = _case(P, eul)
        x = dual_quaternion_from_pose(P, R)
        Q, _ = quadratic_system(G, lengths)
        if np.linalg.cond(jacobian(Q, x)) < 1e9:
            out.append((P, eul, R, lengths, x))
    return out


POSES = _tilted_poses(4, seed=20230562)


@pytest.mark.parametrize("method", ["newton_dq", "newton_euler", "broyden", "scipy_hybr"])
def test_ik_fk_round_trip(method):
    rng = np.random.default_rng(7)
    for P, eul, R, lengths, x_true in POSES:
        guess = dual_quaternion_from_pose(
            P + rng.uniform(-0.5, 0.5, 3), rotation_from_euler(eul + rng.uniform(-0.5, 0.5, 3), degrees=True)
        )
        res = forward_kinematics(G, lengths, guess, method=method, tol=1e-4)
        assert res.converged, res.message
        Q, C = quadratic_system(G, lengths)
        J = jacobian(Q, x_true)
        # first-order bound |x - x*| <= |J^-1| |f(x)| plus rounding in f (cond(J) eps |x*|), x 10
        f = residual(Q, C, res.x)
        bound = 10 * (
            np.linalg.norm(np.linalg.inv(J), 2) * np.linalg.norm(f) + np.linalg.cond(J) * 1e-16 * np.linalg.norm(x_true)
        )
        assert np.linalg.norm(res.x - x_true) <= bound
        dp, dr = pose_errors(res.P, res.R, P, R)
        assert dp <= 4 * bound * (1 + np.linalg.norm(P)) and dr <= np.degrees(4 * bound)
        np.testing.assert_allclose(leg_lengths(G, res.P, res.R), lengths, rtol=0, atol=1e-2)


def test_paper_case_outcomes():
    """Sec. 4.3: the outcome recorded in the ledger (F1 not reproduced, F2 = 7, F3 = 9 != 10)."""
    R, lengths = _case(TEST_P, TEST_EULER)
    bp = forward_kinematics(G, lengths, None, method="broyden_paper", tol=1e-4, max_iter=100, trace=True)
    assert not bp.converged and bp.status == "max_iter" and bp.iterations == 100
    # Eq. 40 stalls at a fixed point that is not a solution
    assert bp.residual_history[-1] > 1e3
    assert np.ptp(bp.residual_history[-20:]) < 1e-6 * bp.residual_history[-1]
    assert np.all(np.isfinite(bp.P)) and np.all(np.isfinite(bp.R))
    ne = forward_kinematics(G, lengths, None, method="newton_euler")
    nd = forward_kinematics(G, lengths, None, method="newton_dq", trace=True)
    assert ne.converged and ne.iterations == 7
    assert nd.converged and nd.iterations == 9
    # independent route: IK of the FK answer
    for r in (ne, nd):
        dp, dr = pose_errors(r.P, r.R, TEST_P, R)
        assert dp < 1e-6 and dr < 1e-6
    # x_1 of Eq. 40 is exactly the first Newton step (Eq. 36)
    a, b = bp.iterates[1], nd.iterates[1]
    assert np.linalg.norm(a - b) <= 1e-10 * np.linalg.norm(b)


def test_eq37_39_40_consistency_numeric():
    R, lengths = _case(TEST_P, TEST_EULER)
    Q, C = quadratic_system(G, lengths)
    x0 = paper_initial_guess()
    x1 = 0.5 * x0 - np.linalg.solve(jacobian(Q, x0), C)
    c = eq40_consistency(Q, C, x0, x1, jacobian(Q, x0))
    assert c["eq40_Uinv_vs_inv_U"] < 1e-12  # Eq. 40's U^-1 is Sherman-Morrison of U
    assert c["eq39_vs_inv_factor1"] < 1e-9  # Eq. 39 inverts A + A s s^T U^-1 (no factor 2)
    assert c["eq39_vs_inv_eq37"] > 1e-3  # ... not Eq. 37 as printed (factor 2)
    assert c["factor1_implicit_residual"] < 1e-12 and c["eq37_implicit_residual"] > 1e-6
    assert c["secant_residual_eq39"] > 1e-2  # Eq. 39's A_k violates the secant equation of Eq. 34
    assert c["x1_newton_identity"] < 1e-10


def test_eq40_sherman_morrison_exact():
    """Exact arithmetic: U^-1 of Eq. 40 inverts U; Eq. 39 inverts the factor-1 update, not Eq. 37."""
    n = 4
    rng = np.random.default_rng(3)
    r = lambda *s: sp.Matrix(*s, [sp.Rational(int(v), 7) for v in rng.integers(-20, 20, int(np.prod(s)))])  # noqa: E731
    xp, x = r(n, 1), r(n, 1)
    A = r(n, n) + 5 * sp.eye(n)
    s = x - xp
    ss = (s.T * s)[0]
    E = sp.eye(n)
    U = -2 * ss * E + x * s.T
    Uinv = -(E + x * s.T / (s.T * (x - 2 * xp))[0]) / (2 * ss)
    assert sp.simplify(U * Uinv - E) == sp.zeros(n)
    Ainv39 = A.inv() - s * s.T * Uinv * A.inv() / (1 + (s.T * Uinv * s)[0])
    assert sp.simplify((A + A * s * s.T * Uinv) * Ainv39 - E) == sp.zeros(n)
    assert sp.simplify((A + 2 * A * s * s.T * Uinv) * Ainv39 - E) != sp.zeros(n)


def test_euler_jacobian_central_differences():
    R, lengths = _case(TEST_P, TEST_EULER)
    rng = np.random.default_rng(11)
    for _ in range(3):
        y = np.concatenate([TEST_P + rng.uniform(-5, 5, 3), np.radians(rng.uniform(-15, 15, 3))])
        J = euler_leg_jacobian(G, y)
        Jn = np.empty((6, 6))
        for j in range(6):
            h = 1e-4 if j < 3 else 1e-6
            e = np.zeros(6)
            e[j] = h
            Jn[:, j] = (euler_leg_residual(G, lengths, y + e) - euler_leg_residual(G, lengths, y - e)) / (2 * h)
        np.testing.assert_allclose(J, Jn, rtol=1e-6, atol=1e-4)


@pytest.mark.parametrize("method", METHODS)
def test_non_convergence_reported(method):
    R, lengths = _case(TEST_P, TEST_EULER)
    for lens, kw in ((np.full(6, 50.0), {}), (lengths, {"max_iter": 1})):
        res = forward_kinematics(G, lens, None, method=method, **kw)
        assert isinstance(res, FKResult)
        if method.startswith("scipy") and kw:
            continue  # scipy ignores max_iter
        assert not res.converged
        assert "NOT converged" in res.message
        assert np.all(np.isfinite(res.P)) and np.all(np.isfinite(res.R)) and np.all(np.isfinite(res.x))


def test_singular_matrix_reported():
    """An exactly singular Jacobian ends the run with status 'singular' in both backends, no exception.

    At ``x = 0`` every row of J (Eq. 35) is zero: J(x) = x^T Q, and in the compiled driver the leg
    vectors w_i = 2 q_d + q_r a_i - b_i q_r and the gradients vanish."""
    from isolator.fk.compiled import solve_traced

    R, lengths = _case(TEST_P, TEST_EULER)
    Q, C = quadratic_system(G, lengths)
    x0 = np.zeros(8)
    x, k, hist, its, status, _ = drive(NewtonDQ(Q), lambda z: residual(Q, C, z), x0, TerminationCondition())
    assert status == M.STATUS_SINGULAR and k == 0 and np.array_equal(x, x0)
    for method in ("newton_dq", "broyden", "broyden_paper"):
        it, st, its_c, hist_c = solve_traced(method, Q, C, G.a, G.b, lengths, x0, 1e-4, 10, 1e6)
        assert st == M.STATUS_SINGULAR and it == 0 and np.array_equal(its_c[0], x0), method
        assert hist_c[0] == pytest.approx(np.max(np.abs(C)), rel=0, abs=0)


def test_input_validation():
    R, lengths = _case(TEST_P, TEST_EULER)
    with pytest.raises(ValueError, match="lengths"):
        forward_kinematics(G, lengths[:5])
    with pytest.raises(ValueError, match="lengths"):
        forward_kinematics(G, np.r_[lengths[:5], np.nan])
    with pytest.raises(ValueError, match="lengths"):
        forward_kinematics(G, np.r_[lengths[:5], -1.0])
    with pytest.raises(ValueError, match="x0"):
        forward_kinematics(G, lengths, np.ones(7))
    with pytest.raises(ValueError, match="x0"):
        forward_kinematics(G, lengths, np.full(8, np.inf))
    with pytest.raises(ValueError, match="method"):
        forward_kinematics(G, lengths, method="bisection")
    with pytest.raises(ValueError, match="tol"):
        forward_kinematics(G, lengths, tol=0.0)
    with pytest.raises(ValueError, match="max_iter"):
        forward_kinematics(G, lengths, max_iter=0)
    with pytest.raises(ValueError, match="backend"):
        forward_kinematics(G, lengths, backend="cuda")
    with pytest.raises(ValueError, match="leg_tol"):
        TerminationCondition(leg_tol=-1.0)
    with pytest.raises(ValueError, match="bogus"):
        forward_kinematics(G, lengths, bogus=1)
    with pytest.raises(ValueError, match="restart_after"):
        forward_kinematics(G, lengths, method="newton_dq", restart_after=2)  # an option of broyden only
    with pytest.raises(ValueError, match="restart_after"):
        forward_kinematics(G, lengths, method="broyden", restart_after=0)
    with pytest.raises(ValueError, match="x0"):
        forward_kinematics(G, lengths, np.r_[np.zeros(4), np.ones(4)])  # q_r = 0


def test_every_error_is_one_line():
    R, lengths = _case(TEST_P, TEST_EULER)
    bad = [
        {"lengths": lengths[:5]}, {"lengths": np.r_[lengths[:5], -1.0]}, {"x0": np.ones(7)},
        {"method": "bisection"}, {"backend": "cuda"}, {"tol": -1.0}, {"max_iter": 1.5}, {"bogus": 1},
    ]  # fmt: skip
    for kw in bad:
        args = {"lengths": lengths, **kw}
        with pytest.raises(ValueError) as exc:
            forward_kinematics(G, **args)
        assert "\n" not in str(exc.value) and str(exc.value), kw


def test_broyden_options_change_the_run():
    """restart_after is passed through: 3 instead of 1 does not converge from the paper's guess (see Broyden)."""
    R, lengths = _case(TEST_P, TEST_EULER)
    r1 = forward_kinematics(G, lengths, method="broyden")
    r3 = forward_kinematics(G, lengths, method="broyden", restart_after=3)
    assert r1.converged and r1.iterations == 18 and r1.operations["restarts"] == 3
    assert not r3.converged


def test_pose_errors_batch_and_single():
    rng = np.random.default_rng(4)
    P = rng.normal(size=(5, 3))
    R = np.stack([rotation_from_euler(rng.uniform(-30, 30, 3), degrees=True) for _ in range(5)])
    Rr = rotation_from_euler([10.0, 0.0, 0.0], degrees=True)
    dp, dr = pose_errors(P, R, np.zeros(3), Rr)
    for i in range(5):
        d1, r1 = pose_errors(P[i], R[i], np.zeros(3), Rr)
        assert d1 == pytest.approx(np.linalg.norm(P[i]), rel=1e-15) and dp[i] == d1
        c = np.clip((np.trace(Rr.T @ R[i]) - 1) / 2, -1, 1)
        assert r1 == pytest.approx(np.degrees(np.arccos(c)), abs=1e-6) and dr[i] == r1

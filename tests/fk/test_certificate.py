"""Kantorovich certificates (isolator.fk.certificate): checked in exact rational arithmetic, against the other
roots found by multi-start Newton and the x -> -x root, against the true root from IK, and on bad input."""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from isolator import forward_kinematics, leg_lengths, load_geometry
from isolator.fk.certificate import Certificate, certify, scale_length
from isolator.fk.methods import METHODS
from isolator.fk.result import pose_errors
from isolator.model.exact import symbolic_quadratic_system
from isolator.quaternion import dual_quaternion_from_pose, pose_from_dual_quaternion, rotation_from_euler
from isolator.workspace import sample_poses

G = load_geometry("paper_table")
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
POOL = sample_poses(G, 40, np.random.default_rng(14), BOX, 12.0)


def scaled(x, ell):
    x = np.array(x, dtype=float)
    x[..., 4:] /= ell
    return x


# ---------------------------------------------------------------------------------------------
# exact rational arithmetic (fractions.Fraction; Q from the sympy Hessians of isolator.model.exact)
# ---------------------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def exact_q(name):
    g = load_geometry(name)
    a = sp.Matrix([[sp.Rational(float(v)) for v in row] for row in g.a])
    b = sp.Matrix([[sp.Rational(float(v)) for v in row] for row in g.b])
    Q, _ = symbolic_quadratic_system(a, b)
    fr = [[[Fraction(int(sp.fraction(q[j, k])[0]), int(sp.fraction(q[j, k])[1])) for k in range(8)] for j in range(8)]
          for q in Q]  # fmt: skip
    ab = [sum(Fraction(float(v)) ** 2 for v in g.a[i]) + sum(Fraction(float(v)) ** 2 for v in g.b[i]) for i in range(6)]
    return fr, ab


def solve_exact(A, rhs_cols):
    """Gauss-Jordan over Fractions: A^{-1} [rhs_cols] (A 8 x 8, rhs 8 x m)."""
    n = len(A)
    M = [list(A[i]) + list(rhs_cols[i]) for i in range(n)]
    for c in range(n):
        p = next(r for r in range(c, n) if M[r][c] != 0)
        M[c], M[p] = M[p], M[c]
        piv = M[c][c]
        M[c] = [v / piv for v in M[c]]
        for r in range(n):
            if r != c and M[r][c] != 0:
                fac = M[r][c]
                M[r] = [vr - fac * vc for vr, vc in zip(M[r], M[c], strict=True)]
    return [row[n:] for row in M]


def positive_definite(M):
    """Exact test by elimination without pivoting: every pivot > 0."""
    M = [list(r) for r in M]
    n = len(M)
    for c in range(n):
        if M[c][c] <= 0:
            return False
        for r in range(c + 1, n):
            fac = M[r][c] / M[c][c]
            M[r] = [vr - fac * vc for vr, vc in zip(M[r], M[c], strict=True)]
    return True


def exact_check(name, lengths, x, cert):
    """Recompute eta, the Lipschitz bound and h exactly in the certificate's scaled frame."""
    Q, ab = exact_q(name)
    ell = Fraction(cert.scale_mm)
    s = [1 / ell**2] * 6 + [Fraction(1), 1 / ell]
    dinv = [Fraction(1)] * 4 + [ell] * 4
    Qs = [[[s[i] * dinv[j] * dinv[k] * Q[i][j][k] for k in range(8)] for j in range(8)] for i in range(8)]
    C = [ab[i] - Fraction(float(lengths[i])) ** 2 for i in range(6)] + [Fraction(-1), Fraction(0)]
    Cs = [s[i] * C[i] for i in range(8)]
    xs = [Fraction(float(v)) / dinv[j] for j, v in enumerate(x)]
    J = [[sum(xs[j] * Qs[i][j][k] for j in range(8)) for k in range(8)] for i in range(8)]
    f = [sum(xs[k] * J[i][k] for k in range(8)) / 2 + Cs[i] for i in range(8)]
    # J^{-1} f and J^{-1} (for the tensor J^{-1} Q) in one elimination
    eye = [[Fraction(int(i == j)) for j in range(8)] for i in range(8)]
    sol = solve_exact(J, [[f[i]] + eye[i] for i in range(8)])
    step = [row[0] for row in sol]
    Jinv = [row[1:] for row in sol]
    eta2 = sum(v * v for v in step)
    W = [[[sum(Jinv[m][i] * Qs[i][j][k] for i in range(8)) for k in range(8)] for j in range(8)] for m in range(8)]
    M = [[sum(W[m][j][k] * W[m][k][l] for m in range(8) for k in range(8)) for l in range(8)] for j in range(8)]
    trace = sum(M[j][j] for j in range(8))  # >= lambda_max: a cruder, float-free Lipschitz bound
    return eta2, M, trace


CASES = [(int(i), d) for i in (0, 7, 19) for d in (0.0, 1e-4, 1e-3)]


@pytest.mark.parametrize("i,delta", CASES, ids=[f"pose{i}-delta{d:g}" for i, d in CASES])
def test_certificate_in_exact_rational_arithmetic(i, delta):
    lengths = POOL.lengths[i]
    x = forward_kinematics(G, lengths, POOL.x[i], tol=1e-9).x  # a float answer: Newton's, rounded
    x = x + delta * np.random.default_rng(i).standard_normal(8)
    cert = certify(G, lengths, x)
    eta2, M, trace = exact_check("paper_table", lengths, x, cert)
    eta_exact = float(eta2) ** 0.5
    # the float eta is an upper bound of the exact Newton step, loose by at most the rounding margin (x2)
    assert Fraction(cert.eta) ** 2 >= eta2
    assert cert.eta - eta_exact <= 2.0 * cert.rounding_margin + 1e-12 * cert.eta
    # the float Lipschitz constant bounds the exact one: omega^2 I - sum_m W_m^2 is positive definite
    om2 = Fraction(cert.lipschitz) ** 2
    assert positive_definite([[om2 * (j == k) - M[j][k] for k in range(8)] for j in range(8)])
    assert float(om2) <= 1.01 * float(trace)  # and it is no cruder than the trace bound
    h_exact = Fraction(cert.lipschitz) * Fraction(eta_exact)
    assert cert.certified == (cert.h <= 0.5)
    if cert.certified:
        assert h_exact <= Fraction(1, 2)
        assert h_exact <= Fraction(cert.h) * (1 + Fraction(1, 10**9))
        om = cert.lipschitz
        sq = (1.0 - 2.0 * float(h_exact)) ** 0.5
        r_minus, r_plus = 2.0 * eta_exact / (1.0 + sq), (1.0 + sq) / om
        assert r_minus <= cert.existence_radius <= r_minus + 2.0 * cert.rounding_margin + 1e-12 * r_minus
        # r_+ falls with eta at the rate 1 / sqrt(1 - 2h): the rounding margin moves it by about that much
        assert r_plus - 2.0 * cert.rounding_margin / sq - 1e-12 * r_plus <= cert.uniqueness_radius <= r_plus
    if delta == 0.0:
        assert cert.certified and cert.h < 1e-4  # a Newton answer (max|f| <= 1e-9 mm^2), rounded


# ---------------------------------------------------------------------------------------------
# no other root inside the uniqueness ball
# ---------------------------------------------------------------------------------------------
def multistart_roots(lengths, n, seed):
    """Distinct converged (IK-checked) poses from n random starting poses in a wide box."""
    rng = np.random.default_rng(seed)
    starts = sample_poses(G, n, rng, {"x": [-40, 40], "y": [-40, 40], "z": [70, 130]}, 30.0, leg_range=(100, 250)).x
    roots: list[np.ndarray] = []
    for x0 in starts:
        r = forward_kinematics(G, lengths, x0, tol=1e-9, max_iter=60)
        if not r.converged:
            continue
        assert np.max(np.abs(leg_lengths(G, r.P, r.R) - lengths)) < 1e-6  # IK check of the root
        if all(min(np.linalg.norm(r.x - y), np.linalg.norm(r.x + y)) > 1e-6 for y in roots):
            roots.append(r.x)
    return roots


#: leg lengths with two real modes 0.33 mm / 3.9 deg apart (a pose of sample_poses(rng 5), found by isolator fk --all)
CLOSE = [154.15959285481867, 154.9975918011337, 159.04553954353017, 162.60871207180924, 161.1423610945963,
         156.73540627399876]  # fmt: skip


@pytest.mark.parametrize("i", [0, 3, 11, -1], ids=["pose0", "pose3", "pose11", "close-modes"])
def test_no_other_root_inside_uniqueness_ball(i):
    lengths = POOL.lengths[i] if i >= 0 else np.array(CLOSE)
    roots = multistart_roots(lengths, 60, 100 + i)
    assert len(roots) >= 2  # the test is only meaningful with another root
    ell = scale_length(lengths)
    for x in roots:
        c = certify(G, lengths, x)
        assert c.certified
        xs = scaled(x, ell)
        assert 2.0 * np.linalg.norm(xs) >= c.uniqueness_radius  # the x -> -x root (the same pose)
        P, R = pose_from_dual_quaternion(x)
        for y in roots:
            if y is x:
                continue
            ys = scaled(y, ell)
            d = min(np.linalg.norm(ys - xs), np.linalg.norm(ys + xs))
            assert d >= c.uniqueness_radius
            Py, Ry = pose_from_dual_quaternion(y)
            dp, dr = pose_errors(Py, Ry, P, R)
            assert dp >= c.unique_radius_mm or dr >= c.unique_radius_deg


# ---------------------------------------------------------------------------------------------
# near a root: the existence ball holds the true root (IK); far from one: not certified
# ---------------------------------------------------------------------------------------------
@given(
    i=st.integers(0, len(POOL.x) - 1),
    size=st.floats(1e-7, 3e-3),
    direction=st.lists(st.floats(-1, 1), min_size=8, max_size=8).filter(lambda v: np.linalg.norm(v) > 0.1),
)
def test_perturbed_root_is_inside_the_existence_ball(i, size, direction):
    lengths, x_true = POOL.lengths[i], POOL.x[i]
    ell = scale_length(lengths)
    u = np.asarray(direction) / np.linalg.norm(direction)
    xs = scaled(x_true, ell) + size * u
    x = xs.copy()
    x[4:] *= ell
    c = certify(G, lengths, x)
    dist = np.linalg.norm(scaled(x, ell) - scaled(x_true, ell))
    if c.certified:
        assert dist <= c.existence_radius * (1 + 1e-9) + 1e-13
        assert dist < c.uniqueness_radius
        # an independent route: Newton from x converges to the root inside the existence ball
        r = forward_kinematics(G, lengths, x, tol=1e-10)
        assert r.converged and np.linalg.norm(scaled(r.x, ell) - xs) <= c.existence_radius * (1 + 1e-6) + 1e-12
    else:
        assert size > 1e-4  # every small perturbation is certified
        assert "not certified" in c.message


def test_far_from_a_root_not_certified():
    lengths = POOL.lengths[0]
    from isolator.fk.reference import paper_initial_guess

    for x in (paper_initial_guess(), POOL.x[1], POOL.x[0] + 0.5, np.r_[0, 0, 0, 1.0, 0, 0, 0, 0]):
        c = certify(G, lengths, x)
        assert not c.certified and c.h > 0.5 and "not certified" in c.message
        assert c.unique_radius_mm == 0.0 and c.unique_radius_deg == 0.0 and np.isnan(c.existence_radius)
    c = certify(G, lengths, np.zeros(8))  # J(0) = 0
    assert not c.certified and c.h == np.inf and "singular" in c.message


def test_batch_equals_single():
    X = np.stack([POOL.x[0], -POOL.x[0], POOL.x[1], POOL.x[0] + 0.5])
    L = np.stack([POOL.lengths[0], POOL.lengths[0], POOL.lengths[1], POOL.lengths[0]])
    cb = certify(G, L, X)
    assert cb.certified.shape == (4,) and cb.message.shape == (4,)
    for k in range(4):
        c = certify(G, L[k], X[k])
        assert c.certified == cb.certified[k] and c.message == cb.message[k]
        for name in ("h", "eta", "lipschitz", "uniqueness_radius", "unique_radius_mm", "unique_radius_deg"):
            np.testing.assert_allclose(getattr(cb, name)[k], getattr(c, name), rtol=1e-12, atol=0)
    assert list(cb.certified) == [True, True, True, False]
    # x and -x: the same pose, the same radii
    np.testing.assert_allclose(cb.unique_radius_mm[0], cb.unique_radius_mm[1], rtol=1e-9)


def test_scale_is_a_power_of_two_near_the_mean():
    ell = scale_length(POOL.lengths)
    assert np.all(ell == 128.0)
    m = POOL.lengths.mean(axis=1)
    assert np.all((ell / m > 2**-0.5) & (ell / m < 2**0.5))


# ---------------------------------------------------------------------------------------------
# every FKResult carries its certificate
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_every_method_result_is_certified_or_says_not(method):
    P, ang = np.array([2.0, -3.0, 101.0]), np.array([4.0, -6.0, 3.0])
    R = rotation_from_euler(ang, degrees=True)
    lengths = leg_lengths(G, P, R)
    x0 = dual_quaternion_from_pose(P + 2.0, rotation_from_euler(ang + 2.0, degrees=True))
    r = forward_kinematics(G, lengths, x0, method=method)
    assert isinstance(r.certificate, Certificate)
    assert r.certified == (r.converged and r.certificate.certified)
    if r.certified:
        assert r.unique_radius_mm == r.certificate.unique_radius_mm > 0
        assert r.unique_radius_deg == r.certificate.unique_radius_deg > 0
        dp, dr = pose_errors(r.P, r.R, P, R)
        assert dp < 1e-3 and dr < 1e-3  # from 2 mm / 2 deg every method finds this pose
    c = certify(G, lengths, dual_quaternion_from_pose(r.P, r.R))  # newton_euler: its pose's dual quaternion
    assert c.certified == r.certificate.certified


def test_not_converged_is_not_certified():
    r = forward_kinematics(G, [50.0] * 6)
    assert not r.converged and not r.certified
    assert r.unique_radius_mm == 0.0 and r.unique_radius_deg == 0.0
    r = forward_kinematics(G, POOL.lengths[0], POOL.x[0], max_iter=1, tol=1e-30)  # x_0 is the root: certified x
    assert not r.converged and not r.certified and r.certificate.certified


BAD = [
    (dict(lengths=[160.0] * 5, x=POOL.x[0]), "lengths must have shape"),
    (dict(lengths=[160.0] * 5 + [np.nan], x=POOL.x[0]), "lengths contains NaN"),
    (dict(lengths=[160.0] * 5 + [-1.0], x=POOL.x[0]), "lengths must be positive"),
    (dict(lengths=POOL.lengths[0], x=np.ones(7)), "x (q_r1"),
    (dict(lengths=POOL.lengths[0], x=np.r_[np.ones(7), np.inf]), "contains NaN or inf"),
    (dict(lengths=POOL.lengths[:3], x=POOL.x[:2]), "do not broadcast"),
]


@pytest.mark.parametrize("kw,match", BAD, ids=[m for _, m in BAD])
def test_bad_input_one_line(kw, match):
    with pytest.raises(ValueError) as exc:
        certify(G, **kw)
    assert match in str(exc.value) and "\n" not in str(exc.value)


def test_geometry_must_be_parsed():
    with pytest.raises(TypeError, match="load_geometry"):
        certify("paper_table", POOL.lengths[0], POOL.x[0])

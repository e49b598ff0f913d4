"""The lean single call (isolator.fk.lean): the traced result field by field, the fast argument checks, and the
eigensolver-free bound of the certificate's Lipschitz constant (isolator.fk.certificate.lambda_max_bound)."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import re
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isolator import FKResult, TerminationCondition, forward_kinematics, load_geometry
from isolator.fk.certificate import SQUARINGS, Certificate, lambda_max_bound
from isolator.fk.certificate_kernel import lambda_max_bound_one
from isolator.fk.methods import COMPILED_METHODS, STATUS_NAMES
from isolator.fk.result import outcome_message
from isolator.kinematics import leg_lengths
from isolator.quaternion import rotation_from_euler
from isolator.workspace import chunk_rng, perturbed_guesses, sample_poses

G = load_geometry("paper_table")
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
_S = sample_poses(G, 4, chunk_rng(21, 0, 1), BOX, 12)
X0 = perturbed_guesses(_S.P, _S.R, np.random.default_rng(5), 5.0, 5.0)[0]
PAPER_LENGTHS = leg_lengths(G, np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True))
CASES = [(PAPER_LENGTHS, None)] + [(_S.lengths[p], X0[p]) for p in range(4)]

#: Certificate fields of the compiled kernel against NumPy's certify (tests/fk/test_certificate_kernel.py): at a
#: root f(x) is rounding noise, so eta, h and r_- (~ 2 eta) differ by up to ~0.5 %; omega and the uniqueness radii
#: differ only through the summation order of M and of I - A J (measured <= 1e-9 and <= 2e-7).
RTOL = {"h": 1e-2, "eta": 1e-2, "existence_radius": 1e-2, "lipschitz": 1e-6, "uniqueness_radius": 1e-6,
        "unique_radius_mm": 1e-6, "unique_radius_deg": 1e-6, "rounding_margin": 1e-6}  # fmt: skip


def _numbers_masked(text):
    return re.sub(r"[-+]?\d[\d.]*(e[-+]?\d+)?", "#", text)


@pytest.mark.parametrize("method", COMPILED_METHODS)
@pytest.mark.parametrize("case", range(len(CASES)))
def test_lean_result_is_the_traced_result_field_by_field(method, case):
    lengths, x0 = CASES[case]
    full = forward_kinematics(G, lengths, x0, method=method, backend="numba", trace=True)
    lean = forward_kinematics(G, lengths, x0, method=method, backend="numba")
    names = [f.name for f in dataclasses.fields(FKResult)]
    assert sorted(vars(lean)) == sorted(names)  # every field, nothing else (the object is built without __init__)
    # y_0 of newton_euler: compiled in the lean call, NumPy in the traced one (test_batch.py): the answer to ~1e-12
    atol = 1e-9 if method == "newton_euler" else 1e-12
    last = {"residual_history", "iterates", "native_iterates", "dq_residual_history"}
    for name in names:
        a, b = getattr(lean, name), getattr(full, name)
        if name in last:
            b = b[-1:]
        if name == "certificate":
            continue
        if isinstance(b, np.ndarray):
            assert a.shape == b.shape and a.dtype == b.dtype, name
            tol = atol * max(1.0, np.abs(b).max())
            if name == "dq_residual_history":  # loops vs einsum: at a root max|f| is rounding noise, ~1e-11 mm^2
                tol = 1e-9
            np.testing.assert_allclose(a, b, rtol=0, atol=tol, err_msg=name)
        elif name in ("leg_error", "unique_radius_mm", "unique_radius_deg"):
            assert type(a) is type(b), name
            np.testing.assert_allclose(a, b, rtol=RTOL.get(name, 0.0), atol=atol, err_msg=name)
        elif name == "message":  # its numbers are those of leg_error: formatted from the lean call's own value
            code = STATUS_NAMES.index(full.status) if full.status in STATUS_NAMES else 0  # leg_check_failed: 0
            assert a == outcome_message(code, lean.iterations, lean.leg_error, TerminationCondition())[1]
            assert _numbers_masked(a) == _numbers_masked(b)
        else:
            assert type(a) is type(b) and a == b, name  # status, flags, counts, None fields
    c, d = lean.certificate, full.certificate
    assert isinstance(c, Certificate) and sorted(vars(c)) == sorted(f.name for f in dataclasses.fields(Certificate))
    assert type(c.certified) is bool and c.certified == d.certified and c.scale_mm == d.scale_mm
    assert _numbers_masked(c.message) == _numbers_masked(d.message)
    for name, rtol in RTOL.items():
        a, b = getattr(c, name), getattr(d, name)
        assert type(a) is type(b) is float, name
        if np.isfinite(b) and b != 0.0:
            np.testing.assert_allclose(a, b, rtol=rtol, atol=0, err_msg=name)
        else:
            assert a == b or (np.isnan(a) and np.isnan(b)), name


def test_lean_result_behaves_like_a_dataclass():
    r = forward_kinematics(G, PAPER_LENGTHS, backend="numba")
    assert repr(r).startswith("FKResult(x=array(") and "message=" in repr(r)
    s = dataclasses.replace(r, iterations=3)
    assert s.iterations == 3 and s.message == r.message and s.certificate is r.certificate
    p = pickle.loads(pickle.dumps(r))
    assert p.message == r.message and np.array_equal(p.x, r.x) and p.certificate.h == r.certificate.h
    q = copy.deepcopy(r)
    q.x[0] = 7.0  # the arrays are disjoint: changing one leaves the others
    assert r.x[0] != 7.0
    before = r.x[0]
    r.x[0] = 5.0
    assert r.iterates[0, 0] == before and r.native_iterates[0, 0] == before
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.iterations = 4  # type: ignore[misc]
    # the shared paper guess is only read: a later call from x0=None starts from the same point
    assert forward_kinematics(G, PAPER_LENGTHS, backend="numba").iterations == r.iterations


BAD = [
    {"lengths": PAPER_LENGTHS[:5]},
    {"lengths": np.r_[PAPER_LENGTHS[:5], np.nan]},
    {"lengths": np.r_[PAPER_LENGTHS[:5], np.inf]},
    {"lengths": np.r_[PAPER_LENGTHS[:4], -np.inf, np.inf]},
    {"lengths": np.r_[PAPER_LENGTHS[:5], 0.0]},
    {"lengths": np.r_[PAPER_LENGTHS[:5], -0.0]},
    {"lengths": np.r_[PAPER_LENGTHS[:5], -1.0]},
    {"lengths": ["a"] * 6},
    {"x0": np.ones(7)},
    {"x0": np.r_[np.ones(7), np.nan]},
    {"x0": np.r_[np.ones(7), -np.inf]},
    {"x0": np.r_[np.ones(6), -np.inf, np.inf]},
    {"x0": np.r_[-0.0, 0.0, 0.0, -0.0, np.ones(4)]},
    {"x0": np.ones(8, dtype=np.float32)[:0]},
    {"method": "bisection"},
    {"method": ["newton_dq"]},
    {"backend": "cuda"},
    {"backend": np.array("numba")},
    {"tol": 0.0},
    {"tol": True},
    {"tol": np.nan},
    {"tol": [1e-4]},
    {"max_iter": 0},
    {"max_iter": 1.5},
    {"max_iter": True},
    {"leg_tol": -1.0},
    {"trace": "yes"},
    {"bogus": 1},
    {"method": "newton_dq", "restart_after": 2},
    {"method": "broyden", "restart_after": 0},
    {"method": "broyden", "skip_tol": -1.0},
]


@pytest.mark.parametrize("kw", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_input_the_same_one_line_error_on_every_path(kw):
    """The fast checks of the lean path give the errors of the general checks (numpy backend), before any work."""
    args = {"lengths": PAPER_LENGTHS, **kw}
    msgs = []
    for backend in ("numba", "numpy"):
        with pytest.raises(ValueError) as exc:
            forward_kinematics(G, **{"backend": backend, **args})
        msgs.append(str(exc.value))
        assert msgs[-1] and "\n" not in msgs[-1], kw
    assert msgs[0] == msgs[1]
    with pytest.raises(ValueError):  # a NaN never enters the cache of termination conditions: again rejected
        forward_kinematics(G, **{"backend": "numba", **args})


def test_good_input_of_other_types_takes_the_general_checks():
    """Lists, float32, int arrays, numpy scalars: converted as before; the answer equals the float64 call's."""
    ref = forward_kinematics(G, PAPER_LENGTHS, backend="numba")
    for lengths in (PAPER_LENGTHS.tolist(), PAPER_LENGTHS.astype(np.float64)[::-1][::-1], tuple(PAPER_LENGTHS)):
        r = forward_kinematics(G, lengths, backend="numba", tol=np.float64(1e-4), max_iter=np.int64(100))
        assert np.array_equal(r.x, ref.x) and r.message == ref.message
    whole = np.rint(PAPER_LENGTHS)
    r = forward_kinematics(G, whole.astype(int), backend="numba")
    assert np.array_equal(r.x, forward_kinematics(G, whole, backend="numba").x)
    r = forward_kinematics("paper_table", PAPER_LENGTHS, ref.x.astype(np.float32), backend="numba")
    assert r.converged and r.iterations <= 3


# ---------------------------------------------------------------------------------------------
# the bound of lambda_max(M) by squarings: >= the exact spectral radius, <= 8^(1/32) of it
# ---------------------------------------------------------------------------------------------
def _positive_definite(M):
    """Exact test by elimination without pivoting over Fractions: every pivot > 0."""
    M = [[Fraction(v) for v in row] for row in M]
    for c in range(len(M)):
        if M[c][c] <= 0:
            return False
        for r in range(c + 1, len(M)):
            fac = M[r][c] / M[c][c]
            M[r] = [vr - fac * vc for vr, vc in zip(M[r], M[c], strict=True)]
    return True


_matrices = st.tuples(
    st.lists(st.floats(-1.0, 1.0), min_size=64, max_size=64),
    st.integers(-300, 300),
    st.integers(0, 8),
    st.booleans(),
)


@settings(max_examples=60, deadline=None)
@given(_matrices)
def test_lambda_max_bound_bounds_the_spectral_radius_exactly(spec):
    entries, exponent, rank, gram = spec
    X = np.reshape(entries, (8, 8))
    if gram:  # positive semidefinite of the given rank (as sum_m W_m W_m^T), else any symmetric matrix
        X[rank:] = 0.0
        M = X.T @ X
    else:
        M = X + X.T
    M = np.triu(M) + np.triu(M, 1).T  # exactly symmetric
    M = M * 2.0**exponent
    for b in (float(lambda_max_bound(M)), lambda_max_bound_one(M, np.empty((8, 8)), np.empty((8, 8)), np.empty(8))):
        assert b >= 0.0 and np.isfinite(b)
        # exactly: b I - M and b I + M positive definite, i.e. |lambda| < b for every eigenvalue
        if np.any(M):
            assert _positive_definite(np.diag([b] * 8) - M) and _positive_definite(np.diag([b] * 8) + M)
        else:
            assert b == 0.0
        rho = np.max(np.abs(np.linalg.eigvalsh(M)))
        assert b <= 8.0 ** (1.0 / 2 ** (SQUARINGS + 1)) * rho * (1 + 1e-9) + 1e-300


@pytest.mark.parametrize("method", ["newton_dq", "newton_euler"])
def test_an_answer_without_a_pose_takes_the_general_path(method, monkeypatch):
    """The kernel reports no finite pose (q_r = 0 for the dual-quaternion methods): the result is finish()'s."""
    from isolator.fk import lean

    def kernel(code, K, ell, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out):
        out[:] = 0.0
        out[lean._IT], out[lean._ST], out[lean._RES] = 3.0, 1.0, 12.5  # max_iter after 3 updates
        out[lean._Y : lean._Y + 6] = [1.0, 2.0, 90.0, 0.1, 0.0, 0.0]  # newton_euler's y, reported without a pose
        return True

    monkeypatch.setattr(lean, "lean_kernel", kernel)
    r = forward_kinematics(G, PAPER_LENGTHS, method=method, backend="numba")
    assert not r.converged and not r.certified and r.status == "max_iter" and r.iterations == 3
    assert r.residual_history.tolist() == [12.5] and r.iterates.shape == (1, 8)
    assert r.message.startswith("iteration limit reached without passing the residual test after 3 updates")
    if method == "newton_dq":  # q_r = 0: P, R those of x0 (the paper's guess), as finish() says
        assert "no decodable pose" in r.message and np.allclose(r.P, [9.0, 4.0, 90.0])
    else:  # the pose of y
        assert np.array_equal(r.native_iterates[0], [1.0, 2.0, 90.0, 0.1, 0.0, 0.0]) and np.array_equal(r.P, [1, 2, 90])

"""The lean API (forward_kinematics(trace=False)) and forward_kinematics_batch against single traced calls."""

from __future__ import annotations

import numpy as np
import pytest

from isolator import FKBatch, forward_kinematics, forward_kinematics_batch, load_geometry
from isolator.fk.methods import COMPILED_METHODS
from isolator.kinematics import leg_lengths
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler
from isolator.workspace import chunk_rng, perturbed_guesses, sample_poses

G = load_geometry("paper_table")
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
_S = sample_poses(G, 16, chunk_rng(7, 0, 1), BOX, 12)
X0 = perturbed_guesses(_S.P, _S.R, np.random.default_rng(3), 5.0, 5.0)[0]
PAPER_LENGTHS = leg_lengths(G, np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True))


#: The lean call (isolator.fk.lean) decodes the pose, the IK check and the certificate by compiled loops,
#: the traced call by NumPy (einsum, LAPACK): equal to rounding. Measured: P within 2e-15 mm; the
#: certificate's eta within 0.4 % (at a root A f is rounding noise), h, radii within 1e-7 relative.
ATOL_P = 1e-12
RTOL_CERT = 1e-2


@pytest.mark.parametrize("method", COMPILED_METHODS)
@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("case", ["paper", "sample"])
def test_lean_single_call_is_the_traced_answer(method, backend, case):
    """trace=False returns the traced run's last iterate and verdicts, with one-row histories."""
    lengths, x0 = (PAPER_LENGTHS, None) if case == "paper" else (_S.lengths[3], X0[3])
    full = forward_kinematics(G, lengths, x0, method=method, backend=backend, trace=True)
    lean = forward_kinematics(G, lengths, x0, method=method, backend=backend)
    assert lean.iterations == full.iterations and lean.status == full.status
    assert lean.converged == full.converged and lean.certified == full.certified
    if method == "newton_euler" and backend == "numba":
        # y_0 from x_0 (Eqs. 20, 21, inverse of Eq. 17) is computed by compiled loops (atan2/asin of libm) in the
        # lean call and by NumPy in the traced one: the start differs in the last bits, the answer by ~1e-12
        np.testing.assert_allclose(lean.x, full.x, rtol=0, atol=1e-9 * np.abs(full.x).max())
        np.testing.assert_allclose(lean.native_iterates[0], full.native_iterates[-1], rtol=0, atol=1e-9 * 100)
        atol_pose = 1e-9  # the same 1e-9 as x: the pose follows the answer (measured 1.4e-12 in R)
    else:
        atol_pose = ATOL_P
        np.testing.assert_array_equal(lean.x, full.x)  # the same compiled/NumPy loop: bit for bit
        np.testing.assert_array_equal(lean.iterates[0], full.iterates[-1])
        assert lean.residual_history[0] == full.residual_history[-1]
    np.testing.assert_allclose(lean.P, full.P, rtol=0, atol=atol_pose * np.abs(full.P).max())
    np.testing.assert_allclose(lean.R, full.R, rtol=0, atol=atol_pose)
    np.testing.assert_allclose(lean.leg_error, full.leg_error, rtol=0, atol=atol_pose)
    assert lean.residual_history.shape == (1,) and lean.iterates.shape == (1, 8)
    np.testing.assert_allclose(lean.residual_history[0], full.residual_history[-1], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(lean.dq_residual_history[0], full.dq_residual_history[-1], rtol=1e-6, atol=1e-9)
    c, d = lean.certificate, full.certificate
    assert c.certified == d.certified and c.message.split(":")[0] == d.message.split(":")[0]
    for k in ("h", "eta", "lipschitz", "uniqueness_radius", "unique_radius_mm", "unique_radius_deg"):
        np.testing.assert_allclose(getattr(c, k), getattr(d, k), rtol=RTOL_CERT, err_msg=k)
    assert lean.message.split(";")[0] == full.message.split(";")[0]


@pytest.mark.parametrize("method", COMPILED_METHODS)
def test_batch_equals_single_calls(method):
    """Bit for bit: the batch runs the same compiled driver on the same inputs as each single call."""
    B = forward_kinematics_batch(G, _S.lengths, X0, method=method)
    assert isinstance(B, FKBatch) and B.x.shape == (16, 8) and B.R.shape == (16, 3, 3)
    for p in range(16):
        r = forward_kinematics(G, _S.lengths[p], X0[p], method=method, backend="numba")
        assert (B.iterations[p], B.status[p]) == (r.iterations, r.status)
        assert (bool(B.converged[p]), bool(B.certified[p])) == (r.converged, r.certified)
        np.testing.assert_array_equal(B.x[p], r.x)
        np.testing.assert_allclose(B.P[p], r.P, rtol=0, atol=1e-12 * np.abs(r.P).max())
        np.testing.assert_allclose(B.leg_error[p], r.leg_error, rtol=0, atol=1e-12)
        assert B.max_residual[p] == r.residual_history[-1]
    if method in ("newton_dq", "newton_euler"):
        assert B.converged.all()
        # independent route: IK of the batch answers reproduces the input lengths
        np.testing.assert_allclose(leg_lengths(G, B.P, B.R), _S.lengths, rtol=0, atol=1e-2)


def test_batch_threads_do_not_change_answers():
    one = forward_kinematics_batch(G, _S.lengths, X0, threads=1)
    many = forward_kinematics_batch(G, _S.lengths, X0, threads=5)
    np.testing.assert_array_equal(one.x, many.x)
    np.testing.assert_array_equal(one.iterations, many.iterations)


def test_warm_start_previous_on_a_smooth_path():
    """A 1 kHz path: each solve starts from the previous answer, needs few updates, and equals the single
    call started from that answer."""
    t = np.arange(200) / 1000.0
    P = np.stack([10 * np.sin(2 * np.pi * 2 * t), 8 * np.sin(2 * np.pi * 3 * t), 100 + 5 * np.sin(2 * np.pi * t)], 1)
    eul = np.stack([6 * np.sin(2 * np.pi * 2 * t), 5 * np.cos(2 * np.pi * 3 * t), 4 * np.sin(2 * np.pi * t)], 1)
    R = rotation_from_euler(eul, degrees=True)
    L = leg_lengths(G, P, R)
    # a controller knows its start pose: from the paper's guess of Sec. 4.3 this path's first pose converges
    # to another assembly mode (z = 64 mm), and tracking then follows that branch
    x_start = dual_quaternion_from_pose(P[0] + 1.0, R[0])
    W = forward_kinematics_batch(G, L, x_start, method="newton_dq", warm_start="previous")
    assert W.converged.all() and W.certified.all()
    assert W.iterations[1:].mean() <= 3 and W.iterations[0] > W.iterations[1:].mean()
    np.testing.assert_allclose(W.P, P, rtol=0, atol=1e-6)
    for p in (1, 57, 199):
        r = forward_kinematics(G, L[p], W.x[p - 1], backend="numba")
        np.testing.assert_array_equal(W.x[p], r.x)
        assert W.iterations[p] == r.iterations
    E = forward_kinematics_batch(G, L, x_start, method="newton_euler", warm_start="previous")
    assert E.converged.all() and E.iterations[1:].mean() <= 3
    # f_tol = 1e-4 mm^2 allows ~1e-7 rad here; the bound is leg_tol / |a_i| ~ 1e-4 rad
    np.testing.assert_allclose(E.euler, np.radians(eul), rtol=0, atol=1e-4)
    np.testing.assert_allclose(leg_lengths(G, E.P, E.R), L, rtol=0, atol=1e-2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lengths": np.full((3, 5), 150.0)}, "lengths"),
        ({"lengths": np.full(6, 150.0)}, "lengths must have shape"),
        ({"lengths": -np.ones((2, 6))}, "lengths"),
        ({"x0": np.ones((3, 8))}, "x0 must have shape"),
        ({"x0": np.zeros(8)}, "nonzero real part"),
        ({"method": "scipy_hybr"}, "method must be one of"),
        ({"warm_start": "next"}, "warm_start"),
        ({"threads": 0}, "threads"),
        ({"tol": -1.0}, "tol"),
        ({"bogus": 1}, "unknown key 'bogus'"),
    ],
)
def test_batch_bad_input_one_line(kwargs, match):
    args = {"lengths": _S.lengths[:2], **kwargs}
    with pytest.raises(ValueError, match=match) as exc:
        forward_kinematics_batch(G, **args)
    assert "\n" not in str(exc.value)


def test_trace_must_be_bool():
    with pytest.raises(ValueError, match="trace must be True or False"):
        forward_kinematics(G, PAPER_LENGTHS, trace="yes")

"""Fuzzing of forward kinematics (isolator.fk.reference.forward_kinematics): any leg-length vector and initial guess, inside or outside the range.

Every result with ``converged = True`` reproduces its legs by IK to the stated tolerance; no result
contains NaN; no exception escapes but the documented ``ValueError`` for malformed input.
``make test`` runs the default profile; ``make fuzz`` runs >= 10 000 examples (HYPOTHESIS_PROFILE=fuzz).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from isolator import forward_kinematics, leg_lengths, load_geometry
from isolator.fk.methods import COMPILED_METHODS
from isolator.fk.result import TerminationCondition
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler

GEOMETRY = load_geometry("paper_table")
LEG_TOL = TerminationCondition().leg_tol

lengths_any = st.lists(st.floats(1.0, 400.0), min_size=6, max_size=6)
lengths_near = st.lists(st.floats(140.0, 180.0), min_size=6, max_size=6)
guess = st.tuples(
    st.lists(st.floats(-30, 30), min_size=2, max_size=2),
    st.floats(60, 140),
    st.lists(st.floats(-25, 25), min_size=3, max_size=3),
)
methods = st.sampled_from(COMPILED_METHODS)


def check_result(res, lengths):
    assert isinstance(res.converged, bool)
    assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.P)) and np.all(np.isfinite(res.R))
    assert res.message
    if res.converged:
        back = leg_lengths(GEOMETRY, res.P, res.R)
        assert np.max(np.abs(back - np.asarray(lengths))) <= LEG_TOL


@given(st.one_of(lengths_any, lengths_near), guess, methods)
def test_fk_never_returns_an_unverified_pose(lengths, g, method):
    (pxy, pz, ang) = g
    x0 = dual_quaternion_from_pose([*pxy, pz], rotation_from_euler(ang, degrees=True))
    res = forward_kinematics(GEOMETRY, lengths, x0=x0, method=method, max_iter=60)
    check_result(res, lengths)


@given(lengths_near)
def test_fk_from_paper_guess(lengths):
    res = forward_kinematics(GEOMETRY, lengths, method="newton_dq")
    check_result(res, lengths)


@pytest.mark.parametrize(
    "lengths,x0,match",
    [
        ([160.0] * 5, None, "lengths"),
        ([160.0] * 5 + [np.nan], None, "lengths"),
        ([160.0] * 5 + [-1.0], None, "lengths"),
        ([160.0] * 6, [0.0] * 7, "x0"),
        ([160.0] * 6, [np.inf] + [0.0] * 7, "x0"),
    ],
)
def test_malformed_input_raises_value_error_naming_it(lengths, x0, match):
    with pytest.raises(ValueError, match=match):
        forward_kinematics(GEOMETRY, lengths, x0=x0)


@pytest.mark.parametrize("lengths", [[50.0] * 6, [160.0] * 5 + [400.0]])
def test_unrealisable_lengths_end_unconverged(lengths):
    for method in (*COMPILED_METHODS, "scipy_hybr"):
        res = forward_kinematics(GEOMETRY, lengths, method=method)
        assert res.converged is False and res.message
        assert np.all(np.isfinite(res.P))

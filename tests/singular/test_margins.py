"""Tests of isolator.singular.margins: conditioning at random poses (stream of the pose sampler), margins
to the singular set with THE singular threshold, the numeric det relation, exact random determinants."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from isolator import kinematics
from isolator.geometry import load_geometry
from isolator.quaternion import rotation_from_quaternion
from isolator.singular.exact import exact_geometry
from isolator.singular.margins import (
    conditioning_table,
    exact_random_determinants,
    margins_table,
    position_margin,
    relation_check,
    rotation_margin,
)
from isolator.workspace import quaternion_from_rotvec_deg

from .conftest import CONTROL

TEST_POSE = {"P": [5.0, 15.0, 100.0], "euler_deg": [8.0, -5.0, 10.0]}


def _old_unit_cond(g, P, R):
    """Literal copy of the pre-issue-13 inline route: rows (e_i, (R a_i) x e_i), numpy.linalg.cond."""
    Ra = np.einsum("...jk,ik->...ij", R, g.a)
    w = P[..., None, :] + Ra - g.b
    w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    return np.linalg.cond(np.concatenate([w, np.cross(Ra, w)], axis=-1))


def test_conditioning_table_workspace_rows_keep_the_old_random_stream():
    g = load_geometry("paper_table")
    tab = conditioning_table([g], TEST_POSE, 40, 10.0, 10.0, 5, [1e-3], seed=5)
    # the pre-issue-13 draws, literally: offsets by rng.uniform, then rotation vectors by rng.uniform
    rng = np.random.default_rng(5)
    dP = rng.uniform(-10.0, 10.0, size=(40, 3))
    Rw = rotation_from_quaternion(quaternion_from_rotvec_deg(rng.uniform(-10.0, 10.0, size=(40, 3))))
    ws = tab[tab.analysis == "workspace"]
    assert len(ws) == 40
    assert np.array_equal(ws["cond"].to_numpy(), _old_unit_cond(g, g.nominal_position + dP, Rw))
    nominal = tab[tab.analysis == "nominal"]["cond"].iloc[0]
    assert nominal > 1e12  # the untwisted table layout is singular at every position


def test_margins_are_zero_at_a_singular_pose_and_positive_elsewhere():
    table = load_geometry("paper_table")
    control = exact_geometry("control", control=CONTROL).numeric
    P0 = table.nominal_position
    assert position_margin(table, np.eye(3), P0, 20, 200.0) == 0.0
    assert rotation_margin(table, P0, np.eye(3), 20, 90.0) == 0.0
    pm = position_margin(control, np.eye(3), control.nominal_position, 20, 200.0)
    rm = rotation_margin(control, control.nominal_position, np.eye(3), 20, 90.0)
    assert 0.0 < pm and 0.0 < rm <= 90.0


def test_margins_use_the_one_threshold(monkeypatch):
    # margins decide "singular" by isolator.kinematics.is_singular: raising THE threshold above every
    # inverse condition makes the (regular) control pose singular, margin 0
    control = exact_geometry("control", control=CONTROL).numeric
    P0 = control.nominal_position
    assert position_margin(control, np.eye(3), P0, 12, 200.0) > 0.0
    monkeypatch.setattr(kinematics, "SINGULAR_INVERSE_CONDITION", 1.0)
    assert position_margin(control, np.eye(3), P0, 12, 200.0) == 0.0
    assert rotation_margin(control, P0, np.eye(3), 12, 90.0) == 0.0


def test_margins_table_columns_and_cond():
    g = exact_geometry("control", control=CONTROL).numeric
    tab = margins_table([g], {"test": [8.0, -5.0, 10.0]}, [0.0, 5.0], 12, 200.0, 90.0)
    assert list(tab.columns) == ["geometry", "direction", "direction_angle_deg", "magnitude_deg", "position_margin_mm",
                                 "rotation_margin_deg", "cond_at_nominal_position", "sigma_min"]
    R0 = np.eye(3)
    cond, smin = kinematics.condition_number(g, g.nominal_position, R0, "unit")
    assert tab["cond_at_nominal_position"].iloc[0] == pytest.approx(float(cond), rel=1e-12)
    assert tab["sigma_min"].iloc[0] == pytest.approx(float(smin), rel=1e-12)


def test_relation_check_holds_to_rounding():
    gs = [load_geometry("paper_table"), exact_geometry("control", control=CONTROL).numeric]
    rel = relation_check(gs, 30, seed=2)
    assert rel["factor"] == 2**13 and rel["n"] == 30
    assert rel["max_rel_error"] < 1e-12


def test_exact_random_determinants_of_the_control_are_nonzero_and_match_floats():
    eg = exact_geometry("control", control=CONTROL)
    dets = exact_random_determinants(eg, 2, seed=3)
    assert not dets["det_line_exact_zero"].any()
    for P, q, d in zip(dets["P"], dets["q_r"], dets["det_line_float"], strict=True):
        Pf = np.array([float(Fraction(v)) for v in P.split()])
        qf = np.array([float(Fraction(v)) for v in q.split()])
        J = kinematics.line_jacobian(eg.numeric, Pf, rotation_from_quaternion(qf), "leg")
        assert np.linalg.det(J) == pytest.approx(d, rel=1e-8)


def test_conditioning_table_rejects_a_bad_workspace():
    with pytest.raises(ValueError, match="orientation_bound_deg"):
        conditioning_table([load_geometry("paper_table")], TEST_POSE, 5, 10.0, 200.0, 3, [], seed=1)

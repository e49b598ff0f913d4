"""isolator.stages.ik: the IK record at the test pose of Sec. 4.3 and verdicts K1-K5, K9."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.ledger import load_registry
from isolator.quaternion import pose_from_dual_quaternion, rotation_from_euler
from isolator.stages import ik
from isolator.stages.ik import pose_record

from ..conftest import ROOT

TEST_POSE = {"P": [5.0, 15.0, 100.0], "euler_deg": [8.0, -5.0, 10.0]}
GUESS = {"P": [0.0, 0.0, 100.0], "euler_deg": [0.0, 0.0, 0.0]}


def test_pose_record_round_trip():
    rec = pose_record(TEST_POSE["P"], TEST_POSE["euler_deg"])
    P, R = pose_from_dual_quaternion(rec["x"])
    assert_allclose(P, TEST_POSE["P"], atol=1e-12)
    assert_allclose(R, rotation_from_euler(TEST_POSE["euler_deg"], degrees=True), atol=1e-14)
    # Eq. 48 as printed flips the sign of the dual part
    assert_allclose(rec["q_d_eq48"], -rec["q_d"], atol=1e-12)


def test_run_record_and_verdicts():
    registry = load_registry(ROOT / "config" / "claims.yaml")
    record, verdicts = ik.run({"variant": "paper_table"}, TEST_POSE, GUESS, registry)
    v = {x.id: x.verdict for x in verdicts}
    assert list(v) == ["K1", "K2", "K3", "K4", "K5", "K9"]
    assert v["K2"] == "reproduced" and v["K5"] == "reproduced" and v["K1"] == "not_reproduced"
    g = load_geometry("paper_table")
    R = rotation_from_euler(TEST_POSE["euler_deg"], degrees=True)
    assert_allclose(record["leg_lengths_mm"], leg_lengths(g, np.array(TEST_POSE["P"]), R), rtol=1e-14)
    assert record["C"][6] == -1.0 and record["C"][7] == 0.0


def test_run_rejects_bad_poses_before_work():
    registry = load_registry(ROOT / "config" / "claims.yaml")
    with pytest.raises(ValueError, match="test_pose: unknown key 'Q'"):
        ik.run("paper_table", {**TEST_POSE, "Q": 1}, GUESS, registry)
    with pytest.raises(ValueError, match="initial_guess: missing euler_deg"):
        ik.run("paper_table", TEST_POSE, {"P": [0, 0, 100]}, registry)
    with pytest.raises(ValueError, match=r"test_pose.P must have shape \(3,\)"):
        ik.run("paper_table", {"P": [1, 2], "euler_deg": [0, 0, 0]}, GUESS, registry)

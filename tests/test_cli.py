"""The `isolator` command line: ik then fk recovers the pose; errors are one line with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from isolator.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "isolator.cli", *args], capture_output=True, text=True, timeout=120)


def test_ik_then_fk_round_trip(capsys):
    pose = ["2", "-3", "101", "4", "-6", "3"]
    assert main(["ik", "--pose", *pose, "--json"]) == 0
    ik = json.loads(capsys.readouterr().out)
    lengths = [repr(v) for v in ik["lengths_mm"]]
    assert main(["fk", "--lengths", *lengths, "--guess", "3", "-2", "100", "5", "-5", "5", "--json"]) == 0
    fk = json.loads(capsys.readouterr().out)
    assert fk["converged"]
    # the pose is recovered up to the FK conditioning at this pose (independent route: IK from the result)
    from isolator import leg_lengths, load_geometry
    from isolator.quaternion import rotation_from_euler

    g = load_geometry("paper_table")
    back = leg_lengths(g, fk["P_mm"], rotation_from_euler(fk["euler_deg"], degrees=True))
    assert_allclose(back, ik["lengths_mm"], atol=1e-2)
    err_pos = np.abs(np.array(fk["P_mm"]) - [2, -3, 101]).max()
    bound = 1e-2 / ik["inverse_condition_number"]  # leg tolerance amplified by the conditioning
    assert err_pos < bound


def test_check_reports_nominal_singularity(capsys):
    assert main(["check", "--geometry", "paper_formula", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nominal_pose_singular"] is True
    assert abs(out["K_diagonal"]["rz"]) < 1e-9


def test_errors_are_one_line():
    proc = run_cli("fk", "--lengths", "1", "2", "3", "4", "5", "-6")
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--lengths" in proc.stderr
    proc = run_cli("check", "--geometry", "/nonexistent.yaml")
    assert proc.returncode == 2 and "cannot read" in proc.stderr
    proc = run_cli("ik", "--pose", "0", "0", "100", "nan", "0", "0")
    assert proc.returncode == 2 and "--pose contains NaN or inf" in proc.stderr


def test_bad_geometry_file(tmp_path):
    f = tmp_path / "g.yaml"
    f.write_text("geometry:\n  variant: paper_formula\n  theta_deg: 120\n")
    proc = run_cli("check", "--geometry", str(f))
    assert proc.returncode == 2 and "theta_deg" in proc.stderr


def test_unrealisable_lengths_do_not_converge():
    proc = run_cli("fk", "--lengths", *(["50"] * 6), "--json")
    assert proc.returncode == 1
    out = json.loads(proc.stdout)
    assert out["converged"] is False and "P_mm" not in out and "x" not in out and "last_iterate_x" in out


def test_help_has_examples():
    proc = run_cli("--help")
    assert proc.returncode == 0 and "isolator fk --lengths" in proc.stdout


BAD_ARGS = [
    (["ik", "--pose", "0", "0", "x", "0", "0", "0"], "invalid float value: 'x'"),
    (["ik", "--pose", "0", "0", "100", "0", "0", "200"], "--pose: Euler angles"),
    (["ik"], "the following arguments are required: --pose"),
    (["fk", "--lengths", *["160"] * 6, "--method", "newton"], "invalid choice: 'newton'"),
    (["fk", "--lengths", *["160"] * 6, "--tol", "-1"], "--tol must be a positive finite number"),
    (["fk", "--lengths", *["160"] * 6, "--tol", "nan"], "--tol must be a positive finite number"),
    (["fk", "--lengths", *["160"] * 6, "--max-iter", "0"], "--max-iter must be a positive"),
    (["fk", "--lengths", *["160"] * 6, "--guess", "0", "0", "100", "0", "0", "inf"], "--guess contains NaN or inf"),
    (["check", "--k-s", "0"], "--k-s must be a positive finite number in N/mm"),
    (["check", "--k-m", "-84"], "--k-m must be a positive finite number in N/mm"),
    (["check", "--geometry", "hexagon"], "--geometry: geometry 'hexagon': not a variant"),
    (["check", "--bogus"], "unrecognized arguments: --bogus"),
    (["nope"], "invalid choice: 'nope'"),
]


@pytest.mark.parametrize("argv,expected", BAD_ARGS, ids=[" ".join(a)[:40] for a, _ in BAD_ARGS])
def test_every_argument_error_is_one_line_exit_2(argv, expected, capsys):
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's own errors (type, choice, required, unknown)
        status = exc.code
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and expected in err and "Traceback" not in err


def test_geometry_overlay_file_is_used(tmp_path, capsys):
    """--geometry FILE takes what load_geometry takes: a config overlay loads its own joints."""
    from isolator.geometry import layout_family

    g = layout_family(100, 77, 225, 9, 34, 20.0, 40.0, name="member")
    overlay = {"geometry": {**g.as_config(), "name": "member"}, "workspace": {"leg_range_mm": [150.0, 190.0]}}
    f = tmp_path / "overlay.yaml"
    f.write_text(yaml.safe_dump(overlay))
    assert main(["check", "--geometry", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["geometry"] == "member"
    assert_allclose(out["nominal_lengths_mm"], g.nominal_leg_lengths(), rtol=1e-14)
    f.write_text(yaml.safe_dump({"geometry": {**g.as_config(), "colour": "red"}}))
    assert main(["check", "--geometry", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "colour" in err


@pytest.mark.parametrize(
    "side,match", [("a", "platform joints a1 and a4 coincide"), ("b", "base joints b1-b6 lie on one line")]
)
def test_degenerate_geometry_file_no_traceback(tmp_path, side, match):
    joints = {
        "a": [
            [0.0, -84.5, -5.0],
            [73.2, -42.2, -5.0],
            [73.2, 42.2, -5.0],
            [0.0, -84.5, -5.0],
            [-73.2, 42.2, -5.0],
            [-73.2, -42.2, -5.0],
        ],
        "b": [[10.0 * i, 0.0, 5.0] for i in range(6)],
    }
    if side == "b":
        joints["a"][3] = [0.0, 84.5, -5.0]
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump({"variant": "custom", "joints": joints}))
    proc = run_cli("check", "--geometry", str(f))
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr and match in proc.stderr

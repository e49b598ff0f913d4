"""The `isolator` command line: ik then fk recovers the pose; errors are one line with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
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
    assert proc.returncode == 2 and "finite" in proc.stderr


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

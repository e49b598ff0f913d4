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


# ---------------------------------------------------------------------------------------------
# certificates and warnings of `isolator fk` (issue 14)
# ---------------------------------------------------------------------------------------------
PAPER_LENGTHS = ["171.418", "167.8412", "161.807", "157.3133", "158.8102", "166.9887"]
#: two real modes 0.33 mm / 3.9 deg apart (see tests/fk/test_certificate.py)
CLOSE_LENGTHS = [
    "154.15959285481867", "154.9975918011337", "159.04553954353017", "162.60871207180924", "161.1423610945963",
    "156.73540627399876",
]  # fmt: skip


def warnings_of(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("isolator fk: warning: ")]


def test_fk_prints_its_certificate(capsys):
    assert main(["fk", "--lengths", *PAPER_LENGTHS, "--json"]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["certified"] is True and out["certificate"].startswith("certified")
    assert 0.1 < out["unique_radius_mm"] < 100 and 0.1 < out["unique_radius_deg"] < 180
    assert not [w for w in warnings_of(cap.err) if "stroke" in w or "not certified" in w]
    assert main(["fk", "--lengths", *PAPER_LENGTHS]) == 0
    text = capsys.readouterr().out
    for key in ("certified", "unique_radius_mm", "unique_radius_deg"):
        assert any(line.split()[:1] == [key] for line in text.splitlines()), key


def test_fk_warns_outside_the_stroke_exit_status_unchanged(capsys, tmp_path):
    lengths = [str(float(v) + 10.0) for v in PAPER_LENGTHS]  # a reachable pose, l1 = 181.4 > 172.9
    status = main(["fk", "--lengths", *lengths, "--json"])
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    stroke = [w for w in warnings_of(cap.err) if "stroke" in w]
    assert len(stroke) == 1 and "[147.1, 172.9]" in stroke[0] and "l1 = 181.418" in stroke[0]
    assert status == (0 if out["converged"] else 1)
    # a geometry file's own workspace.leg_range_mm is used instead of the default
    f = tmp_path / "overlay.yaml"
    f.write_text(
        yaml.safe_dump({"geometry": {"variant": "paper_table"}, "workspace": {"leg_range_mm": [100.0, 200.0]}})
    )
    assert main(["fk", "--lengths", *lengths, "--geometry", str(f)]) == status
    assert not [w for w in warnings_of(capsys.readouterr().err) if "stroke" in w]
    f.write_text(
        yaml.safe_dump({"geometry": {"variant": "paper_table"}, "workspace": {"leg_range_mm": [100.0, 160.0]}})
    )
    assert main(["fk", "--lengths", *PAPER_LENGTHS, "--geometry", str(f)]) == 0
    stroke = [w for w in warnings_of(capsys.readouterr().err) if "stroke" in w]
    assert len(stroke) == 1 and "[100, 160]" in stroke[0] and "l2 = 167.841" in stroke[0] and "l4" not in stroke[0]


def test_fk_warns_when_not_certified(capsys, monkeypatch):
    from isolator.fk import result as result_module
    from isolator.fk.certificate import certify

    def refuse(g, lengths, x):  # an answer the certificate rejects (as near a singular pose)
        c = certify(g, lengths, x)
        return type(c)(**{**c.__dict__, "certified": False, "message": "not certified: test"})

    monkeypatch.setattr(result_module, "certify", refuse)
    assert main(["fk", "--lengths", *PAPER_LENGTHS, "--json"]) == 0  # converged: the status is unchanged
    cap = capsys.readouterr()
    assert json.loads(cap.out)["certified"] is False
    assert len([w for w in warnings_of(cap.err) if "not certified" in w]) == 1


def test_fk_warns_about_a_nearby_mode(capsys):
    assert main(["fk", "--lengths", *CLOSE_LENGTHS, "--json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["certified"] is True
    near = [w for w in warnings_of(cap.err) if "assembly mode" in w]
    assert len(near) == 1, cap.err
    try:
        import isolator.fk.homotopy  # noqa: F401
    except ImportError:
        assert "not available" in near[0]
    else:
        assert "1 other real assembly mode(s) within 10 mm and 10 deg" in near[0] and "0.326 mm / 3.94 deg" in near[0]
    assert main(["fk", "--lengths", *PAPER_LENGTHS]) == 0  # the nearest other mode is > 10 mm / 10 deg away
    assert not [w for w in warnings_of(capsys.readouterr().err) if "within 10 mm" in w]


# ---- isolator workspace (issue 17) ------------------------------------------------------------------------------


def test_workspace_matches_the_library_and_reads_the_file_stroke(capsys, tmp_path):
    from isolator.cli import WORKSPACE_CLI
    from isolator.geometry import load_geometry
    from isolator.quaternion import rotation_from_euler
    from isolator.reach import orientation_capability, position_volume

    assert main(["workspace", "--orientation", "8", "-5", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    g = load_geometry("paper_table")
    pv = position_volume(g, rotation_from_euler(np.radians([8.0, -5.0, 10.0])), (147.1, 172.9), **WORKSPACE_CLI["position"])
    assert out["volume_mm3"] == pv.volume and out["volume_bounds_mm3"] == [pv.lower, pv.upper]
    assert out["volume_bounds_mm3"][0] <= out["volume_mm3"] <= out["volume_bounds_mm3"][1]
    assert out["capability_low_deg"] <= out["capability_deg"] and out["leg_range_mm"] == [147.1, 172.9]
    # the table layout's orientation origin is singular: no singularity-free capability
    assert out["origin_inverse_condition"] < 1e-9 and out["singular_free_capability_deg"] == 0.0
    # a geometry file's workspace.leg_range_mm is the stroke (a narrower stroke: a smaller capability)
    f = tmp_path / "g.yaml"
    f.write_text(yaml.safe_dump({"geometry": {"variant": "paper_table"}, "workspace": {"leg_range_mm": [152.0, 168.0]}}))
    assert main(["workspace", "--geometry", str(f), "--json"]) == 0
    narrow = json.loads(capsys.readouterr().out)
    assert narrow["leg_range_mm"] == [152.0, 168.0] and "g.yaml" in narrow["leg_range_from"]
    cap = orientation_capability(g, g.nominal_position, (152.0, 168.0), **WORKSPACE_CLI["capability"])
    assert narrow["capability_deg"] == cap.capability_deg < out["capability_deg"]


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["workspace", "--leg-range", "170", "150"], "leg_range"),
        (["workspace", "--orientation", "0", "nan", "0"], "--orientation contains NaN"),
        (["workspace", "--orientation", "0", "200", "0"], "--orientation"),
        (["workspace", "--geometry", "/nonexistent.yaml"], "cannot read"),
    ],
)
def test_workspace_errors_are_one_line(argv, expected, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err and err.strip().count("\n") == 0


def test_workspace_help_states_cli_sizes():
    proc = run_cli("workspace", "--help")
    assert proc.returncode == 0 and "CLI-sized defaults" in proc.stdout and "--orientation" in proc.stdout


# ---- isolator fk --all (issue 14) ------------------------------------------------------------------------------


def test_fk_all_lists_every_real_mode_with_its_certificate(capsys):
    from isolator.geometry import load_geometry
    from isolator.kinematics import leg_lengths
    from isolator.quaternion import rotation_from_euler

    lengths = [float(v) for v in PAPER_LENGTHS]
    assert main(["fk", "--all", "--json", "--lengths", *PAPER_LENGTHS]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "all_modes" and out["n_real"] == len(out["modes"]) >= 2 and out["failed_paths"] == 0
    g = load_geometry("paper_table")
    for m in out["modes"]:  # IK of every listed mode reproduces the lengths (printed to 6 digits: 1e-3 mm)
        L = leg_lengths(g, np.array(m["P_mm"]), rotation_from_euler(np.array(m["euler_deg"]), degrees=True))
        assert_allclose(L, lengths, atol=1e-3)
        assert set(m) >= {"certified", "unique_radius_mm", "unique_radius_deg", "condition", "x"}
    # the printed lengths are rounded to 0.1 um; the ill-conditioned test pose moves by ~0.02 mm
    assert any(np.allclose(m["P_mm"], [5, 15, 100], atol=0.1) for m in out["modes"])
    assert main(["fk", "--all", "--lengths", *PAPER_LENGTHS]) == 0
    text = capsys.readouterr().out
    assert "mode 1 P_mm" in text and "mode 1 certified" in text


def test_fk_all_on_a_geometry_file_and_unreachable_lengths(tmp_path, capsys):
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(6, 3)) * 80.0, rng.normal(size=(6, 3)) * 200.0
    path = tmp_path / "generic.yaml"
    path.write_text(yaml.safe_dump({"geometry": {"variant": "custom", "joints": {"a": a.tolist(), "b": b.tolist()}}}))
    from isolator.geometry import load_geometry
    from isolator.kinematics import leg_lengths
    from isolator.quaternion import rotation_from_euler

    L = leg_lengths(load_geometry(str(path)), np.array([3.0, -4.0, 150.0]), rotation_from_euler([5, 6, 7], degrees=True))
    assert main(["fk", "--all", "--json", "--geometry", str(path), "--lengths", *map(str, L)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_complex"] == 40 and out["n_real"] % 2 == 0 and out["n_real"] >= 1
    assert main(["fk", "--all", "--json", "--geometry", str(path), "--lengths", "1", "1", "1", "1", "1", "1"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["n_real"] == 0 and out["modes"] == [] and "unreachable" in out["message"]

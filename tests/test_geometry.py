"""isolator.geometry: variants (Sec. 2.2, 4.1), the strict load_geometry and degenerate-layout rejection."""

from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
import yaml
from numpy.testing import assert_allclose

from isolator import load_geometry
from isolator.config import ConfigError, validate_config
from isolator.geometry import (
    JOINT_TOLERANCE_MM,
    Geometry,
    check_joint_layout,
    joints_from_formula,
    joints_from_formula_exact,
    layout_family,
    paper_table_joints_exact,
)

from .conftest import ROOT


def test_formula_exact_matches_float():
    a, b = joints_from_formula_exact(None, 77, 225, 9, sp.Rational(34) * sp.pi / 180)
    af, bf = joints_from_formula(100, 77, 225, 9, 34)
    assert_allclose(np.array(a.evalf(30), dtype=float), af, rtol=1e-14)
    assert_allclose(np.array(b.evalf(30), dtype=float), bf, rtol=1e-14)
    # the exact form keeps sqrt(3) and cos/sin symbolic
    assert a[1, 0].has(sp.sqrt(3)) and a[0, 2].has(sp.sin(sp.Rational(34) * sp.pi / 180))


def test_table_exact_is_printed_decimals(paper_geometry):
    a, b = paper_table_joints_exact()
    assert a[0, 1] == sp.Rational(-845, 10) and b[1, 0] == sp.Rational(1884, 10)
    assert_allclose(np.array(a, dtype=float), paper_geometry.a, atol=0)


def test_variants_and_custom():
    g = load_geometry({"variant": "paper_formula", "theta_deg": 40})
    a, _ = joints_from_formula(100, 77, 225, 9, 40)
    assert_allclose(g.a, a)
    c = load_geometry({"variant": "custom", "joints": {"a": g.a.tolist(), "b": g.b.tolist()}})
    assert_allclose(c.b, g.b)
    with pytest.raises(ValueError, match="variant must be one of"):
        load_geometry({"variant": "hexagon"})
    with pytest.raises(ValueError, match="not a variant"):
        load_geometry("hexagon")
    with pytest.raises(ValueError, match="shape \\(6, 3\\)"):
        load_geometry({"variant": "custom", "joints": {"a": [[0, 0, 0]], "b": g.b.tolist()}})
    with pytest.raises(ValueError, match="'u'.*smaller than 'd'"):
        load_geometry({"variant": "paper_formula", "u": 300})


# --- strict load_geometry ---------------------------------------------------------------------

#: A custom layout unlike the paper's (so loading the paper's table instead would be visible).
CUSTOM = {
    "variant": "custom",
    "name": "mine",
    "theta_deg": 20.0,
    "joints": {
        "a": [
            [10.0, -80.0, -3.0],
            [70.0, -45.0, -3.0],
            [72.0, 41.0, -3.0],
            [5.0, 86.0, -3.0],
            [-75.0, 40.0, -3.0],
            [-71.0, -44.0, -3.0],
        ],
        "b": [
            [20.0, -210.0, 3.0],
            [185.0, -110.0, 3.0],
            [190.0, 100.0, 3.0],
            [-5.0, 215.0, 3.0],
            [-180.0, 110.0, 3.0],
            [-190.0, -100.0, 3.0],
        ],
    },
}


def _same(g: Geometry, h: Geometry) -> bool:
    return g.name == h.name and np.array_equal(g.a, h.a) and np.array_equal(g.b, h.b) and g.as_config() == h.as_config()


def test_unknown_key_is_named():
    with pytest.raises(ValueError, match="unknown key 'bogus'") as err:
        load_geometry({"variant": "paper_table", "bogus": 1})
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="geometry.joints: unknown key 'c'"):
        load_geometry({**CUSTOM, "joints": {**CUSTOM["joints"], "c": [[0, 0, 0]] * 6}})
    with pytest.raises(ValueError, match="only used with variant 'custom'"):
        load_geometry({"variant": "paper_table", "joints": CUSTOM["joints"]})
    with pytest.raises(ValueError, match="'u' must be a number"):
        load_geometry({"u": "seventy"})


def test_overlay_mapping_loads_its_own_joints(tmp_path):
    """A recommended.yaml-like overlay (geometry + workspace) gives ITS joints, also via yaml.safe_load."""
    overlay = {"geometry": copy.deepcopy(CUSTOM), "workspace": {"leg_range_mm": [150.0, 190.0]}}
    g = load_geometry(overlay)
    assert g.name == "mine" and g.theta_deg == 20.0
    assert_allclose(g.a, CUSTOM["joints"]["a"], rtol=0, atol=0)
    assert_allclose(g.b, CUSTOM["joints"]["b"], rtol=0, atol=0)
    assert overlay["geometry"] == CUSTOM  # not modified (defaults are filled in a copy)
    text = "# an overlay\n" + yaml.safe_dump(overlay)
    (tmp_path / "recommended.yaml").write_text(text)
    from_yaml = load_geometry(yaml.safe_load(text))
    assert _same(from_yaml, g)
    # the same file by path, as str and as Path; and a bare geometry mapping file
    assert _same(load_geometry(str(tmp_path / "recommended.yaml")), g)
    assert _same(load_geometry(tmp_path / "recommended.yaml"), g)
    (tmp_path / "bare.yaml").write_text(yaml.safe_dump(CUSTOM))
    assert _same(load_geometry(tmp_path / "bare.yaml"), g)
    # the whole default config is an overlay too
    assert load_geometry(ROOT / "config" / "config.yaml").name == "paper_table"


@pytest.mark.parametrize(
    "overlay,match",
    [
        ({"workspace": {"leg_range_mm": [150, 190]}}, "must hold a geometry: section"),
        ({"geometry": CUSTOM, "bogus": {}}, "unknown key 'bogus'"),
        ({"geometry": {**CUSTOM, "colour": "red"}}, "colour"),
        ({"geometry": "paper_table"}, "geometry: must be a mapping"),
        ({"geometry": CUSTOM, "workspace": {"leg_range_mm": [190, 150, 3]}}, "workspace.leg_range_mm"),
    ],
)
def test_bad_overlay_raises_never_another_geometry(overlay, match):
    with pytest.raises(ValueError, match=match) as err:
        load_geometry(overlay)
    assert "\n" not in str(err.value)


def test_names_and_paths_are_unambiguous(tmp_path, monkeypatch):
    # a variant name is a variant even if a file of that name exists in the working directory
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper_formula").write_text(yaml.safe_dump(CUSTOM))
    assert load_geometry("paper_formula").name == "paper_formula"
    with pytest.raises(ValueError, match=r"not a variant \(paper_table, paper_formula\)") as err:
        load_geometry("hexagon.yaml")
    assert "no such file" in str(err.value)
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="must hold a mapping"):
        load_geometry("list.yaml")
    with pytest.raises(ValueError, match="must be a Geometry, a variant name"):
        load_geometry(42)


def test_geometry_passes_through():
    g = load_geometry("paper_formula")
    assert load_geometry(g) is g


# --- degenerate layouts -----------------------------------------------------------------------


def _degenerate(kind: str, side: str) -> dict:
    cfg = copy.deepcopy(CUSTOM)
    joints = cfg["joints"][side]
    if kind == "coincident":
        joints[3] = list(joints[0])  # joint 1 and joint 4
    elif kind == "collinear":
        cfg["joints"][side] = [[10.0 * i, 5.0 * i, -3.0] for i in range(6)]
    elif kind == "point":
        cfg["joints"][side] = [[1.0, 2.0, 3.0]] * 6
    return cfg


DEGENERATE = [
    ("coincident", "a", r"geometry\.joints\.a: platform joints a1 and a4 coincide"),
    ("coincident", "b", r"geometry\.joints\.b: base joints b1 and b4 coincide"),
    ("collinear", "a", r"geometry\.joints\.a: the platform joints a1-a6 lie on one line"),
    ("collinear", "b", r"geometry\.joints\.b: the base joints b1-b6 lie on one line"),
    ("point", "a", r"geometry\.joints\.a: the platform joints a1-a6 lie in one point"),
    ("point", "b", r"geometry\.joints\.b: the base joints b1-b6 lie in one point"),
]


@pytest.mark.parametrize("kind,side,match", DEGENERATE)
def test_degenerate_layout_rejected_by_api(kind, side, match):
    cfg = _degenerate(kind, side)
    with pytest.raises(ValueError, match=match) as err:
        load_geometry(cfg)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match=match):
        Geometry("x", np.array(cfg["joints"]["a"]), np.array(cfg["joints"]["b"]))


@pytest.mark.parametrize("kind,side,match", DEGENERATE)
def test_degenerate_layout_rejected_by_config(kind, side, match):
    cfg = {"geometry": _degenerate(kind, side)}
    with pytest.raises(ConfigError, match=match) as err:
        validate_config(cfg)
    assert "\n" not in str(err.value)


def test_degeneracy_tolerance():
    a = np.array(CUSTOM["joints"]["a"])
    b = np.array(CUSTOM["joints"]["b"])
    near = a.copy()
    near[3] = near[0] + [0.5 * JOINT_TOLERANCE_MM, 0.0, 0.0]
    with pytest.raises(ValueError, match="a1 and a4 coincide"):
        check_joint_layout(near, b)
    near[3] = near[0] + [10 * JOINT_TOLERANCE_MM, 0.0, 0.0]
    check_joint_layout(near, b)  # 1e-5 mm apart: distinct
    line = np.array([[10.0 * i, 5.0 * i, -3.0] for i in range(6)])
    line[2, 2] += 10 * JOINT_TOLERANCE_MM
    check_joint_layout(line, b)  # off the line by 1e-5 mm: a (thin) plane, accepted


def test_layout_family_members_are_built():
    """Every member of the design grid (pair half-angles 0..60) builds; shared joints are allowed there."""
    for alpha in np.linspace(0, 60, 13):
        for beta in np.linspace(0, 60, 13):
            layout_family(100, 77, 225, 9, 34, float(alpha), float(beta))
    shared = layout_family(100, 77, 225, 9, 34, 0.0, 30.0)  # a 3-6 layout: platform pairs coincide
    assert np.linalg.norm(shared.a[0] - shared.a[1]) == 0.0
    # ... but the same joints given as an input are rejected as a typing error
    with pytest.raises(ValueError, match="a1 and a2 coincide"):
        load_geometry(shared.as_config())
    assert load_geometry(layout_family(100, 77, 225, 9, 34, 20.0, 40.0).as_config()).name == "custom"


def test_cli_check_degenerate_file_is_one_line(tmp_path):
    """The issue's case: six coincident platform joints ended in 'LinAlgError: SVD did not converge'."""
    f = tmp_path / "six.yaml"
    f.write_text(yaml.safe_dump({"geometry": _degenerate("point", "a")}))
    proc = subprocess.run(
        [sys.executable, "-m", "isolator.cli", "check", "--geometry", str(f)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert "a1-a6 lie in one point" in proc.stderr and str(f) in proc.stderr
    assert proc.stdout == ""

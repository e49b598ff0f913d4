"""Config validation: every malformed config stops before any job with a one-line message."""

from __future__ import annotations

import copy
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

from isolator.config import ConfigError, load_config, validate_config

from .conftest import ROOT, run_snakemake


def default_config() -> dict:
    with open(ROOT / "config" / "config.yaml", encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def with_change(path: str, value):
    cfg = default_config()
    keys = path.split(".")
    node = cfg
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    if value is DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return cfg


DELETE = object()

BAD = [
    # (dotted key, new value, text the message must contain)
    ("geometry.colour", "red", "unknown key(s) 'colour'"),
    ("extra_section", {}, "unknown key(s) 'extra_section'"),
    ("geometry.variant", "hexagon", "geometry.variant"),
    ("geometry.h", -100, "geometry.h"),
    ("geometry.h", 0, "geometry.h"),
    ("geometry.u", "seventy", "geometry.u"),
    ("geometry.theta_deg", 95, "geometry.theta_deg"),
    ("geometry.theta_deg", 0, "geometry.theta_deg"),
    ("geometry.theta_deg", math.nan, "geometry.theta_deg"),
    ("geometry.d", math.inf, "geometry.d"),
    ("geometry.u", 300, "geometry.u"),
    ("geometry.joints", {"a": [[0, 0, 0]] * 6, "b": [[0, 0, 0]] * 6}, "geometry.joints"),
    ("stiffness.k_s", 0, "stiffness.k_s"),
    ("stiffness.theta_sweep_deg", {"start": 60, "stop": 20, "num": 10}, "stiffness.theta_sweep_deg"),
    ("stiffness.theta_sweep_deg.num", 1.5, "stiffness.theta_sweep_deg.num"),
    ("poses.test_pose.P", [1, 2], "poses.test_pose.P"),
    ("poses.test_pose.euler_deg", [8, -5, 100], "poses.test_pose.euler_deg[2]"),
    ("poses.test_pose.P", DELETE, "'P' is a required property"),
    ("fk.tolerance", -1e-4, "fk.tolerance"),
    ("fk.max_iter", "many", "fk.max_iter"),
]


@pytest.mark.parametrize("key,value,expected", BAD, ids=[f"{k}={v!r}"[:40] for k, v, _ in BAD])
def test_bad_config_names_the_key(key, value, expected):
    cfg = with_change(key, value)
    with pytest.raises(ConfigError) as err:
        validate_config(cfg)
    msg = str(err.value)
    assert expected in msg
    assert "\n" not in msg


def test_joints_of_wrong_shape_for_custom():
    cfg = with_change("geometry.variant", "custom")
    cfg["geometry"]["joints"] = {"a": [[0, 0, 0]] * 5, "b": [[0, 0, 0]] * 6}
    with pytest.raises(ConfigError, match=r"geometry\.joints\.a"):
        validate_config(cfg)


def test_defaults_filled():
    cfg = {"geometry": {"variant": "paper_formula"}}
    validate_config(cfg)
    assert cfg["geometry"]["theta_deg"] == 34
    assert cfg["fk"]["tolerance"] == 1e-4
    assert cfg["poses"]["test_pose"]["P"] == [5, 15, 100]


def test_default_config_is_valid_and_unchanged():
    cfg = default_config()
    before = copy.deepcopy(cfg)
    validate_config(cfg)
    assert cfg["geometry"] == before["geometry"]


def test_load_config_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("geometry: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_snakemake_stops_before_any_job(workflow_copy):
    """A bad key stops Snakemake with one line naming it, no traceback, nothing touched."""
    marker = workflow_copy / "results" / "stiffness" / "sizing.csv"
    marker.parent.mkdir(parents=True)
    marker.write_text("previous result\n")
    cfg = with_change("geometry.theta_deg", 95)
    (workflow_copy / "bad.yaml").write_text(yaml.safe_dump(cfg))
    proc = run_snakemake(workflow_copy, "--configfile", "bad.yaml")
    assert proc.returncode != 0
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("config error:")]
    assert len(errors) == 1 and "geometry.theta_deg" in errors[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert marker.read_text() == "previous result\n"
    assert not (workflow_copy / "logs").exists()


def test_snakemake_rejects_a_degenerate_layout_before_any_job(workflow_copy):
    """Six coincident platform joints: one config line naming the joints, no traceback, no job."""
    cfg = with_change("geometry.variant", "custom")
    cfg["geometry"]["joints"] = {
        "a": [[1.0, 2.0, -5.0]] * 6,
        "b": [
            [188.4, -108.8, 5.0],
            [188.4, 108.8, 5.0],
            [0.0, 217.5, 5.0],
            [-188.4, 108.8, 5.0],
            [-188.4, -108.8, 5.0],
            [0.0, -217.5, 5.0],
        ],
    }
    (workflow_copy / "degenerate.yaml").write_text(yaml.safe_dump(cfg))
    proc = run_snakemake(workflow_copy, "--configfile", "degenerate.yaml")
    assert proc.returncode != 0
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("config error:")]
    assert len(errors) == 1 and "geometry.joints.a: the platform joints a1-a6 lie in one point" in errors[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert not (workflow_copy / "logs").exists()


def _build_wheel(out: Path) -> Path:
    """``pip wheel --no-deps --no-build-isolation`` of a copy of the package sources (the checkout gets no
    build/ directory), offline: the build backend (setuptools >= 77, wheel) is pinned in environment.lock
    through the ``[test]`` extra."""
    src = out / "src-copy"
    shutil.copytree(ROOT / "src", src / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "--no-deps",
        "--no-build-isolation",
        "--no-index",
        "--quiet",
        "--disable-pip-version-check",
        str(src),
        "-w",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (wheel,) = out.glob("isolator-*.whl")
    return wheel


def test_wheel_ships_the_schema_and_validates_outside_the_checkout(tmp_path):
    wheel = _build_wheel(tmp_path)
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        assert "isolator/schemas/config.schema.yaml" in names
        assert not any(n.startswith("workflow/") for n in names)
        zf.extractall(tmp_path / "site")
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "config.yaml").write_text((ROOT / "config" / "config.yaml").read_text(encoding="utf-8"))
    (work / "bad.yaml").write_text(yaml.safe_dump(with_change("geometry.colour", "red")))
    code = (
        "import isolator, isolator.config as c\n"
        "print(isolator.__file__); print(c.SCHEMA_PATH)\n"
        "cfg = c.load_config('config.yaml'); print(cfg['geometry']['variant'], cfg['fk']['tolerance'])\n"
        "try:\n    c.load_config('bad.yaml')\nexcept c.ConfigError as e:\n    print('rejected:', e)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=work, env=env)
    assert proc.returncode == 0, proc.stderr
    module, schema, loaded, rejected = proc.stdout.splitlines()
    site = str((tmp_path / "site").resolve())
    assert module.startswith(site) and schema.startswith(site) and not schema.startswith(str(ROOT))
    assert loaded == "paper_table 0.0001"
    assert rejected.startswith("rejected: geometry: unknown key(s) 'colour'")

"""Config validation: every malformed config stops before any job with a one-line message."""

from __future__ import annotations

import copy
import math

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

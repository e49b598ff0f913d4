"""Shared fixtures: the paper's geometry, poses, and a scratch copy of the workflow."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]

settings.register_profile(
    "default", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("fuzz", max_examples=10_000, deadline=None)
settings.register_profile("ci", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper_geometry():
    from isolator import load_geometry

    return load_geometry("paper_table")


@pytest.fixture(scope="session")
def formula_geometry():
    from isolator import load_geometry

    return load_geometry("paper_formula")


@pytest.fixture(scope="session")
def test_pose():
    """Sec. 4.3 test pose: P = (5, 15, 100) mm, Euler (8, -5, 10) deg (Eq. 17)."""
    from isolator.quaternion import rotation_from_euler

    return np.array([5.0, 15.0, 100.0]), rotation_from_euler([8.0, -5.0, 10.0], degrees=True)


WORKFLOW_FILES = ("Snakefile", "workflow", "config", "notebooks")
QUICK_PROFILE = ("--configfile", "config/quick.yaml")
#: files a test adds to the quick run (not pipeline outputs), ignored when comparing runs
TEST_ARTEFACTS = ("results/report/browser-screenshot.png",)


def copy_workflow(dest: Path) -> Path:
    """Copy the tracked workflow files into ``dest`` so a run writes only there."""
    for name in WORKFLOW_FILES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", ".ipynb_checkpoints"))
        else:
            shutil.copy2(src, dest / name)
    (dest / "results").mkdir(exist_ok=True)
    return dest


def run_snakemake(workdir: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run Snakemake through this interpreter in ``workdir``."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--cores", "2", *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def workflow_copy(tmp_path: Path) -> Path:
    return copy_workflow(tmp_path)


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory) -> Path:
    """The whole workflow (default target) run once per session on the quick profile (config/quick.yaml)
    in a scratch copy; returns the copy's directory (results/report/index.html, results/claims/claims.csv...).
    Tests only read it (the browser test adds its screenshot under results/report/)."""
    d = copy_workflow(tmp_path_factory.mktemp("quick_run"))
    proc = run_snakemake(d, *QUICK_PROFILE, timeout=900)
    if proc.returncode != 0:
        raise AssertionError(f"quick run failed:\n{proc.stderr[-4000:]}")
    return d

"""Interrupted runs and determinism of the `quick` workflow (issue 7).

One uninterrupted run is the baseline. A run in another directory killed while a job is running
(SIGTERM, and separately SIGKILL) and resumed as the README says must give the same outputs apart from
what ``isolator.compare.VOLATILE`` lists (times, provenance), which also shows that two runs agree; and
a finished run has nothing left to do.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from isolator.compare import compare_results

from .conftest import QUICK_PROFILE as QUICK
from .conftest import TEST_ARTEFACTS, copy_workflow, run_snakemake


def _quick_run(workdir: Path, *extra: str) -> subprocess.CompletedProcess:
    proc = run_snakemake(workdir, *QUICK, *extra, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def baseline(quick_run) -> Path:
    """The session's uninterrupted quick run."""
    return quick_run


def differences(a: Path, b: Path) -> list[str]:
    """compare_results, less the files tests add to a run (not pipeline outputs)."""
    return [d for d in compare_results(a, b) if not d.startswith(TEST_ARTEFACTS)]


def _start(workdir: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "snakemake", "--cores", "2", *QUICK, *extra],
        cwd=workdir,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _wait_for_running_job(workdir: Path, proc: subprocess.Popen, after: str, timeout: float = 300) -> None:
    """Wait until `after` exists (the run is past its first stages) and some output is incomplete."""
    incomplete = workdir / ".snakemake" / "incomplete"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"the run ended (rc {proc.returncode}) before it could be interrupted")
        if (workdir / after).exists() and incomplete.is_dir() and any(incomplete.iterdir()):
            return
        time.sleep(0.05)
    pytest.fail("no job was seen running")


def test_finished_run_has_nothing_to_do(baseline):
    again = _quick_run(baseline, "-n")
    assert "Nothing to be done" in again.stdout + again.stderr


# Determinism across runs is witnessed by the interrupted runs below: each runs the whole workflow
# again in a fresh directory (every job, those before the interruption included) and must equal the
# baseline. (A separate uninterrupted second run added nothing to that and cost a whole quick run.)


def _interrupt(work: Path, sig: signal.Signals, after: str, *extra: str) -> None:
    """Start a quick run in `work`, kill it with `sig` while a job runs (once `after` exists), then
    unlock the directory as the README says (needed after SIGKILL, harmless otherwise)."""
    proc = _start(work, *extra)
    try:
        _wait_for_running_job(work, proc, after=after)
        os.killpg(proc.pid, sig)
        # Snakemake shuts down gracefully on SIGTERM (cleans up incomplete outputs); on a loaded 2-core
        # machine that took over 120 s once, so allow 300 s before calling the shutdown hung
        proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    unlock = run_snakemake(work, *QUICK, "--unlock")
    assert unlock.returncode == 0, unlock.stderr[-2000:]


def test_interrupted_runs_resume_to_the_same_outputs(baseline, tmp_path):
    """SIGTERM during the first run, SIGKILL during its resumed run, then a last resume (each as the
    README says: unlock, then --rerun-incomplete): the outputs equal the uninterrupted baseline's.
    One workflow run covers both signals and a resume of a resume."""
    work = copy_workflow(tmp_path)
    _interrupt(work, signal.SIGTERM, "results/model/Q.npz")
    # an output of the later stages, so the second kill lands in the resumed run's own jobs
    _interrupt(work, signal.SIGKILL, "results/timing/fk_study.npz", "--rerun-incomplete")
    _quick_run(work, "--rerun-incomplete")
    assert differences(baseline, work) == []

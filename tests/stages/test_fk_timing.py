"""The fk_timing stage (isolator.stages.fk_timing, fk_timing_summary): its pose sampling, one chunk, the summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from isolator.io import write_csv
from isolator.kinematics import leg_lengths
from isolator.ledger import load_registry
from isolator.quaternion import pose_from_dual_quaternion
from isolator.stages.fk_timing import ROW_COLUMNS, read_rows, run, run_merge, write_rows
from isolator.stages.fk_timing_summary import pair_ratios, summarize
from isolator.workspace import chunk_rng, perturbed_guesses, sample_poses

from ..conftest import run_snakemake

BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
WS = {"position_box": BOX, "orientation_bound_deg": 12, "leg_range_mm": [147.1, 172.9], "seed": 7}
TC = {
    "poses_per_chunk": 40, "methods": ["newton_dq", "broyden", "broyden_paper", "newton_euler"],
    "perturbations": [{"name": "perturbed", "position_mm": 5, "orientation_deg": 5}], "warmup": 1, "repeats": 2,
    "same_pose": {"position_mm": 0.1, "orientation_deg": 0.1}, "sub_batches": 2,
}  # fmt: skip
GUESS = {"P": [9, 4, 90], "euler_deg": [11.5, 17, -11.5]}
ROOT_REGISTRY = Path(__file__).resolve().parents[2] / "config" / "claims.yaml"


def test_sampler_seeded_and_inside_leg_range(paper_geometry):
    a = sample_poses(paper_geometry, 300, chunk_rng(11, 3, 20), BOX, 12)
    b = sample_poses(paper_geometry, 300, chunk_rng(11, 3, 20), BOX, 12)
    c = sample_poses(paper_geometry, 300, chunk_rng(11, 4, 20), BOX, 12)
    np.testing.assert_array_equal(a.P, b.P)
    np.testing.assert_array_equal(a.euler_deg, b.euler_deg)
    assert not np.allclose(a.P, c.P)
    # independent route: IK of the decoded dual quaternions, and the box/bound
    L = leg_lengths(paper_geometry, *pose_from_dual_quaternion(a.x))
    assert np.all((L >= 147.1) & (L <= 172.9))
    assert_allclose(L, a.lengths, rtol=0, atol=1e-9)
    assert np.all(np.abs(a.euler_deg) <= 12) and np.all((a.P[:, 2] >= 90) & (a.P[:, 2] <= 110))
    assert np.all(a.cond_dq > 1) and np.all(np.isfinite(a.cond_line))
    with pytest.raises(ValueError, match="orientation_bound_deg"):
        sample_poses(paper_geometry, 3, chunk_rng(1, 0, 1), BOX, 95)
    with pytest.raises(ValueError, match="chunk"):
        chunk_rng(1, 5, 5)


def test_perturbed_guesses_at_the_stated_distance(paper_geometry):
    s = sample_poses(paper_geometry, 50, chunk_rng(2, 0, 1), BOX, 12)
    x0, P0, R0 = perturbed_guesses(s.P, s.R, np.random.default_rng(0), 3.0, 4.0)
    assert_allclose(np.linalg.norm(P0 - s.P, axis=1), 3.0, rtol=1e-12)
    ang = np.degrees(
        np.arccos(np.clip((np.trace(np.einsum("nji,njk->nik", s.R, R0), axis1=1, axis2=2) - 1) / 2, -1, 1))
    )
    assert_allclose(ang, 4.0, atol=1e-6)
    P1, R1 = pose_from_dual_quaternion(x0)
    assert_allclose(P1, P0, atol=1e-9)


def test_summary_statistics_recomputed_from_rows():
    rows, info = run(0, 2, "paper_table", WS, dict(TC, sub_batches=2), GUESS, 1e-4, 100, progress=False)
    assert len(rows) == 40 * 2 * 4 and info["acceptance"] > 0
    assert rows["time_ns"].gt(0).all()
    summ = summarize(rows, n_bins=2)
    for (gk, m), d in rows.groupby(["guess", "method"]):
        r = summ[(summ.guess == gk) & (summ.method == m) & (summ.bin == "all")].iloc[0]
        assert r["n"] == len(d)
        assert r["convergence_rate"] == pytest.approx(d["converged"].mean())
        assert r["other_pose_rate"] == pytest.approx(d["other_pose"].mean())
        assert r["iterations_median"] == pytest.approx(np.median(d["iterations"]))
        assert r["time_median_ns"] == pytest.approx(np.median(d["time_ns"]))
        assert r["position_error_median_mm"] == pytest.approx(np.median(d["position_error_mm"]))
        bins = summ[(summ.guess == gk) & (summ.method == m) & (summ.bin != "all")]
        assert bins["n"].sum() == len(d)
    # converged solves reproduce the legs; "other pose" ones are far from the truth
    c = rows[rows.converged]
    assert (c["leg_error_mm"] <= 1e-2).all()
    assert (
        c.loc[c.other_pose, "position_error_mm"].gt(0.1) | c.loc[c.other_pose, "orientation_error_deg"].gt(0.1)
    ).all()
    rat = pair_ratios(rows, n_boot=20, seed=0, n_bins=2)
    pv = rows[rows.guess == "perturbed"].pivot(index="pose", columns="method", values="time_ns")
    r = rat[(rat.guess == "perturbed") & (rat.bin == "all") & (rat.numerator == "newton_dq")
            & (rat.denominator == "broyden") & (rat.subset == "all")].iloc[0]  # fmt: skip
    assert r["time_ratio"] == pytest.approx(np.median(pv["newton_dq"]) / np.median(pv["broyden"]))
    assert r["time_ratio_ci_low"] <= r["time_ratio"] <= r["time_ratio_ci_high"]


@pytest.mark.slow
def test_one_chunk_of_the_quick_profile_end_to_end(workflow_copy):
    proc = run_snakemake(workflow_copy, "--configfile", "config/quick.yaml", "--", "results/timing/chunk_1.npz")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_rows(str(workflow_copy / "results" / "timing" / "chunk_1.npz"))
    assert len(rows) == 100 * 2 * 4
    assert set(rows["guess"]) == {"paper", "perturbed"} and rows["pose"].min() == 100
    assert (workflow_copy / "logs" / "timing" / "fk_timing_chunk_1.log").exists()


def _old_csv_study(parts: list[pd.DataFrame], tmp_path: Path) -> pd.DataFrame:
    """The study table as the stage built it before the binary rows: 17-digit CSV chunks, texts
    concatenated under one header, read back by pandas (whose default float parser is exact)."""
    texts = []
    for i, p in enumerate(parts):
        path = tmp_path / f"chunk_{i}.csv"
        write_csv(path, p)
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        texts.append("".join(lines if i == 0 else lines[1:]))
    (tmp_path / "study.csv").write_text("".join(texts), encoding="utf-8")
    return pd.read_csv(tmp_path / "study.csv")


def test_merge_of_two_chunks(paper_geometry, tmp_path):
    parts = [
        run(i, 2, paper_geometry, WS, dict(TC, poses_per_chunk=10), GUESS, 1e-4, 100, progress=False)[0]
        for i in range(2)
    ]
    paths = [str(tmp_path / f"chunk_{i}.npz") for i in range(2)]
    for path, p in zip(paths, parts, strict=True):
        write_rows(path, p)
    rows = read_rows(paths)
    # the binary rows are the in-memory tables exactly (values, dtypes, order) ...
    pd.testing.assert_frame_equal(rows, pd.concat(parts, ignore_index=True), check_exact=True)
    # ... and the table the old CSV path gave (17 digits read back exactly)
    pd.testing.assert_frame_equal(rows, _old_csv_study(parts, tmp_path), check_exact=True)
    write_rows(str(tmp_path / "study.npz"), rows)
    pd.testing.assert_frame_equal(read_rows(str(tmp_path / "study.npz")), rows, check_exact=True)
    assert list(rows.columns) == list(ROW_COLUMNS)
    assert len(rows) == 2 * 10 * 2 * 4 and sorted(set(rows.pose)) == list(range(20))
    cfg = dict(TC, condition_bins=2, bootstrap={"resamples": 10, "seed": 0, "level": 0.9}, paper_case_repeats=3)
    registry = load_registry(ROOT_REGISTRY)
    summary, ratios, case, verdict = run_merge(
        rows, paper_geometry, cfg, 1e-4, 100, {"P": [5, 15, 100], "euler_deg": [8, -5, 10]}, GUESS, registry
    )
    assert verdict.id == "F4" and verdict.verdict == "not_reproduced"
    assert list(case.method) == TC["methods"] and (case.repeats == 3).all()
    assert dict(zip(case.method, case.iterations, strict=True)) == {
        "newton_dq": 9,
        "broyden": 18,
        "broyden_paper": 100,
        "newton_euler": 7,
    }
    assert set(summary.method) == set(TC["methods"]) and len(ratios) > 0

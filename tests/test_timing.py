"""The timing study: pose sampler, lean kernels vs the reference kernels, the timer, one chunk, the summary."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from isolator import kernels as K
from isolator import timing as T
from isolator.kinematics import leg_lengths
from isolator.model import quadratic_system
from isolator.quaternion import pose_from_dual_quaternion, rotation_from_euler
from isolator.timing_study import pair_ratios, run_chunk, summarize
from isolator.workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)

from .conftest import run_snakemake

BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
WS = {"position_box": BOX, "orientation_bound_deg": 12, "leg_range_mm": [147.1, 172.9], "seed": 7}
TC = {
    "poses_per_chunk": 40, "methods": ["newton_dq", "broyden", "broyden_paper", "newton_euler"],
    "perturbations": [{"name": "perturbed", "position_mm": 5, "orientation_deg": 5}], "warmup": 1, "repeats": 2,
    "same_pose": {"position_mm": 0.1, "orientation_deg": 0.1}, "sub_batches": 2,
}  # fmt: skip
GUESS = {"P": [9, 4, 90], "euler_deg": [11.5, 17, -11.5]}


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


@pytest.mark.parametrize("method", T.LEAN_METHODS)
def test_lean_kernels_follow_the_reference_kernels(paper_geometry, method):
    g = paper_geometry
    s = sample_poses(g, 12, chunk_rng(5, 0, 1), BOX, 12)
    P = np.vstack([[5.0, 15.0, 100.0], s.P])
    R = np.concatenate([rotation_from_euler([8.0, -5.0, 10.0], degrees=True)[None], s.R])
    L = leg_lengths(g, P, R)
    x0 = np.vstack([paper_guesses(1), perturbed_guesses(s.P, s.R, np.random.default_rng(1), 5.0, 5.0)[0]])
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Ls = T.lean_inputs(Q, g.a, g.b, L)
    X0 = euler_guess_from_dual_quaternion(x0) if method == "newton_euler" else x0
    lean = T.run_method(method, Qc, Cs, a, b, Ls, X0, 1e-4, 100, repeats=1)
    batch = T.run_method(method, Qc, Cs, a, b, Ls, X0, 1e-4, 100, timed=False, n_blocks=3)
    np.testing.assert_array_equal(batch["iterations"], lean["iterations"])
    agree = 0
    for p in range(len(L)):
        if method == "newton_euler":
            ref = K.newton_euler_kernel(a, b, Ls[p], X0[p], 1e-4, 100, 1e6)
        elif method == "broyden":
            ref = K.broyden_kernel(Qc, Cs[p], X0[p], 1e-4, 100, 1e6, 1, 1e-12)
        else:
            ref = getattr(K, f"{method}_kernel")(Qc, Cs[p], X0[p], 1e-4, 100, 1e6)
        if ref[1] == lean["iterations"][p] and ref[4] == lean["status"][p]:
            agree += 1
            if ref[4] == K.STATUS_CONVERGED:
                assert_allclose(lean["x"][p], ref[0], rtol=0, atol=1e-6 * max(1.0, np.abs(ref[0]).max()))
    # rounding may flip a chaotic run; the paper's case and nearly all others follow exactly
    assert agree >= len(L) - 1
    assert lean["iterations"][0] == {"newton_dq": 9, "broyden": 18, "broyden_paper": 100, "newton_euler": 7}[method]


def test_timer_measures_a_known_cost_within_a_loose_factor():
    hz = T.tick_frequency_hz(0.02)
    sink = np.zeros(1)
    n = 2_000_000
    T.time_spin(1000, 3, sink)  # compile
    ticks = T.time_spin(n, 5, sink)
    sink[0] += T.spin_kernel(1000, sink[0])  # warm the Python-level dispatch too (no compile/load in the wall time)
    t0 = time.perf_counter()
    for _ in range(5):
        sink[0] += T.spin_kernel(n, sink[0])
    wall = (time.perf_counter() - t0) / 5
    measured = ticks / hz
    assert 0.5 < measured / wall < 2.0, (measured, wall)
    assert T.timer_overhead_ticks(1000) < 0.01 * hz * 1e-3  # an empty region costs far less than 10 us


def test_summary_statistics_recomputed_from_rows():
    rows, info = run_chunk(0, 2, "paper_table", WS, TC, 1e-4, 100, GUESS, progress=False)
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
    proc = run_snakemake(workflow_copy, "--configfile", "config/quick.yaml", "--", "results/timing/chunk_1.csv")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = pd.read_csv(workflow_copy / "results" / "timing" / "chunk_1.csv")
    assert len(rows) == 100 * 2 * 4
    assert set(rows["guess"]) == {"paper", "perturbed"} and rows["pose"].min() == 100
    assert (workflow_copy / "logs" / "timing" / "fk_timing_chunk_1.log").exists()

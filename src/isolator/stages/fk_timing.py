r"""The fk_timing stage: every compiled FK method on many random poses, timed on one footing (claim F4).

One chunk (:func:`run`) samples its poses (:mod:`isolator.workspace`), builds the initial
guesses (the paper's fixed guess of Sec. 4.3 and the true pose perturbed by configured amounts),
solves each pose with each method through :func:`isolator.fk.timer.time_solves` (the untraced
compiled driver of :mod:`isolator.fk.compiled`) and records one row
per (pose, method, guess kind) with :data:`ROW_COLUMNS`; :func:`run_merge` summarises the merged
rows and decides claim F4 (:mod:`isolator.stages.fk_timing_summary`).

Table columns
-------------
Positions mm, angles degrees in the tables; times in nanoseconds per solve (median of the repeats of
one pose). ``converged`` = the residual test ``max|f| <= f_tol`` passed **and** the decoded pose
reproduces the six leg lengths within ``leg_tol`` (as :class:`isolator.fk.reference.TerminationCondition`).
``other_pose`` = converged, but farther from the true pose than ``same_pose`` (another assembly mode
or a pose the ill-conditioned equations cannot tell from the truth).

References
----------
Zheng et al. (2023), Sec. 4.3-4.5, claims F1-F4.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..fk import timer as _t
from ..fk.compiled import batch_inputs
from ..fk.methods import REGISTRY, STATUS_CONVERGED, STATUS_NAMES
from ..fk.reference import TerminationCondition, pose_errors
from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..model.quadratic import quadratic_system
from ..quaternion import pose_from_dual_quaternion, rotation_from_euler
from ..workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)
from .fk_timing_summary import PAPER_TIMES_MS, f4_verdict, pair_ratios, summarize

FloatArray = NDArray[np.float64]

__all__ = [
    "ROW_COLUMNS",
    "run",
    "run_merge",
    "concat_chunk_tables",
    "solve_and_time",
    "paper_case_timing",
]

ROW_COLUMNS = (
    "chunk", "pose", "guess", "method", "converged", "other_pose", "status", "iterations",
    "final_residual", "position_error_mm", "orientation_error_deg", "leg_error_mm", "cond_dq",
    "cond_line", "time_ns",
)  # fmt: skip


def _decode(method: str, out: FloatArray) -> tuple[FloatArray, FloatArray]:
    with np.errstate(all="ignore"):
        if REGISTRY[method].unknowns == "euler":
            return out[:, :3].copy(), rotation_from_euler(out[:, 3:])
        return pose_from_dual_quaternion(out)


def solve_and_time(
    geometry: Geometry,
    lengths: FloatArray,
    guesses: FloatArray,
    P_true: FloatArray,
    R_true: FloatArray,
    method: str,
    condition: TerminationCondition,
    *,
    warmup: int,
    repeats: int,
    tick_hz: float,
    same_pose: Mapping[str, float],
) -> dict[str, FloatArray]:
    """Time one compiled method on poses (guesses as dual quaternions) and assess what it returns.

    Returns a dict of the per-row columns of :data:`ROW_COLUMNS` from ``converged`` to ``time_ns``
    (without the condition numbers).
    """
    g = geometry
    Q, _ = quadratic_system(g, lengths[0])
    Qc, Cs, a, b, L = batch_inputs(Q, g.a, g.b, lengths)
    euler = REGISTRY[method].unknowns == "euler"
    X0 = euler_guess_from_dual_quaternion(guesses) if euler else np.ascontiguousarray(guesses)
    r = _t.run_method(
        method, Qc, Cs, a, b, L, X0, condition.f_tol, condition.max_iter, condition.x_max,
        warmup=warmup, repeats=repeats,
    )  # fmt: skip
    P, R = _decode(method, r["x"])
    with np.errstate(all="ignore"):
        leg_err = np.max(np.abs(leg_lengths(g, P, R) - lengths), axis=1)
        dp, dr = pose_errors(P, R, P_true, R_true)
    leg_err = np.where(np.isfinite(leg_err), leg_err, np.inf)
    conv = (r["status"] == STATUS_CONVERGED) & (leg_err <= condition.leg_tol)
    other = conv & ((dp > float(same_pose["position_mm"])) | (dr > float(same_pose["orientation_deg"])))
    return {
        "converged": conv,
        "other_pose": other,
        "status": np.array(STATUS_NAMES, dtype=object)[r["status"]],
        "iterations": r["iterations"],
        "final_residual": r["residual"],
        "position_error_mm": dp,
        "orientation_error_deg": dr,
        "leg_error_mm": leg_err,
        "time_ns": r["ticks"] / tick_hz * 1e9,
    }


def run(
    chunk: int,
    n_chunks: int,
    geometry: Geometry | str | Mapping[str, Any],
    workspace_cfg: Mapping[str, Any],
    timing_cfg: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
    progress: bool = True,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One shard of the fk_timing stage: parse the geometry once, sample, solve, time; one row per (pose, method, guess kind).

    Parameters
    ----------
    chunk, n_chunks : int
        This shard and the number of shards; the generator is
        ``SeedSequence(workspace.seed).spawn(n_chunks)[chunk]`` (:func:`isolator.workspace.chunk_rng`).
    geometry : Geometry, str or mapping
        The ``geometry:`` config section (or a variant name), parsed once by
        :func:`isolator.geometry.load_geometry`.
    workspace_cfg : mapping
        ``position_box``, ``orientation_bound_deg``, ``leg_range_mm``, ``seed``.
    timing_cfg : mapping
        ``poses_per_chunk``, ``methods``, ``perturbations`` (list of ``{name, position_mm,
        orientation_deg}``), ``warmup``, ``repeats``, ``same_pose``.
    initial_guess : mapping
        The paper's guess ``{P, euler_deg}`` (Sec. 4.3).
    tolerance, max_iter : float, int
        ``fk.tolerance`` (eps on ``max|f|``) and ``fk.max_iter``.
    progress : bool
        Show a tqdm bar (stderr).

    Returns
    -------
    rows : DataFrame
        :data:`ROW_COLUMNS`; pose indices are global (``chunk * poses_per_chunk + i``).
    info : dict
        ``tick_hz``, ``timer_overhead_ns``, ``n_drawn``, ``acceptance``.
    """
    from tqdm import tqdm

    g = load_geometry(geometry)
    n = int(timing_cfg["poses_per_chunk"])
    rng = chunk_rng(int(workspace_cfg["seed"]), int(chunk), int(n_chunks))
    sample = sample_poses(
        g, n, rng, workspace_cfg["position_box"], float(workspace_cfg["orientation_bound_deg"]),
        tuple(workspace_cfg["leg_range_mm"]),
    )  # fmt: skip
    guesses: dict[str, FloatArray] = {"paper": paper_guesses(n, initial_guess["P"], initial_guess["euler_deg"])}
    for pert in timing_cfg["perturbations"]:
        guesses[str(pert["name"])] = perturbed_guesses(
            sample.P, sample.R, rng, float(pert["position_mm"]), float(pert["orientation_deg"])
        )[0]
    cond = TerminationCondition(f_tol=float(tolerance), max_iter=int(max_iter))
    methods = list(timing_cfg["methods"])
    _t.warm_up(methods)
    tick_hz = _t.tick_frequency_hz()
    overhead_ns = float(_t.timer_overhead_ticks(10_000)) / tick_hz * 1e9
    n_sub = max(1, min(int(timing_cfg.get("sub_batches", 10)), n))
    edges = np.linspace(0, n, n_sub + 1).astype(int)
    parts: dict[tuple[str, str], list[dict[str, FloatArray]]] = {(gk, m): [] for gk in guesses for m in methods}
    bar = tqdm(total=n_sub * len(guesses) * len(methods), desc=f"fk_timing chunk {chunk}", disable=not progress)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):  # interleave solvers over the chunk's run time
        for gk, X in guesses.items():
            for m in methods:
                parts[(gk, m)].append(
                    solve_and_time(
                        g, sample.lengths[lo:hi], X[lo:hi], sample.P[lo:hi], sample.R[lo:hi], m, cond,
                        warmup=int(timing_cfg["warmup"]), repeats=int(timing_cfg["repeats"]), tick_hz=tick_hz,
                        same_pose=timing_cfg["same_pose"],
                    )
                )  # fmt: skip
                bar.update(1)
    bar.close()
    frames = []
    pose = int(chunk) * n + np.arange(n)
    for (gk, m), pieces in parts.items():
        cols = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
        frames.append(
            pd.DataFrame(
                {
                    "chunk": int(chunk),
                    "pose": pose,
                    "guess": gk,
                    "method": m,
                    **cols,
                    "cond_dq": sample.cond_dq,
                    "cond_line": sample.cond_line,
                }
            )  # fmt: skip
        )
    rows = pd.concat(frames, ignore_index=True)[list(ROW_COLUMNS)]
    info = {
        "tick_hz": tick_hz,
        "timer_overhead_ns": overhead_ns,
        "n_drawn": sample.n_drawn,
        "acceptance": n / sample.n_drawn,
    }
    return rows, info


def paper_case_timing(
    geometry: Geometry,
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    condition: TerminationCondition,
    methods: Sequence[str],
    repeats: int,
    warmup: int = 1,
) -> pd.DataFrame:
    """The paper's single test case (Sec. 4.3) with the same harness: ``repeats`` timed solves per solver.

    Each of the ``repeats`` solves is timed on its own after ``warmup`` untimed solves of the same
    problem; the table gives the median and the 10th/90th percentiles.

    Returns
    -------
    DataFrame
        ``method, converged, status, iterations, final_residual, position_error_mm,
        orientation_error_deg, time_median_ns, time_p10_ns, time_p90_ns, paper_time_ns, repeats``.
    """
    g = geometry
    P = np.asarray(test_pose["P"], dtype=float)[None]
    R = rotation_from_euler(np.asarray(test_pose["euler_deg"], dtype=float), degrees=True)[None]
    L = leg_lengths(g, P, R)
    x0 = paper_guesses(1, initial_guess["P"], initial_guess["euler_deg"])
    cond = condition
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Ls = batch_inputs(Q, g.a, g.b, L)
    _t.warm_up(list(methods))
    hz = _t.tick_frequency_hz()
    rows = []
    for m in methods:
        X0 = euler_guess_from_dual_quaternion(x0) if REGISTRY[m].unknowns == "euler" else x0
        # repeats single-solve timings: the same pose `repeats` times, each timed on its own
        reps = np.repeat(np.ascontiguousarray(X0), int(repeats), axis=0)
        r = _t.run_method(
            m, Qc, np.repeat(Cs, repeats, axis=0), a, b, np.repeat(Ls, repeats, axis=0), reps,
            cond.f_tol, cond.max_iter, cond.x_max, warmup=int(warmup), repeats=1,
        )  # fmt: skip
        t_ns = r["ticks"] / hz * 1e9
        Pd, Rd = _decode(m, r["x"][:1])
        dp, dr = pose_errors(Pd, Rd, P, R)
        leg_err = float(np.max(np.abs(leg_lengths(g, Pd, Rd) - L)))
        st = int(r["status"][0])
        rows.append(
            {
                "method": m,
                "converged": bool(st == STATUS_CONVERGED and leg_err <= cond.leg_tol),
                "status": STATUS_NAMES[st],
                "iterations": int(r["iterations"][0]),
                "final_residual": float(r["residual"][0]),
                "position_error_mm": float(dp[0]),
                "orientation_error_deg": float(dr[0]),
                "time_median_ns": float(np.median(t_ns)),
                "time_p10_ns": float(np.percentile(t_ns, 10)),
                "time_p90_ns": float(np.percentile(t_ns, 90)),
                "paper_time_ns": PAPER_TIMES_MS.get(m, math.nan) * 1e6,
                "repeats": int(repeats),
            }
        )
    return pd.DataFrame(rows)


def concat_chunk_tables(texts: Sequence[str]) -> str:
    """The study table: the chunks' CSV texts concatenated as written (one header; no re-formatting of the floats)."""
    out = []
    for n, text in enumerate(texts):
        lines = text.splitlines(keepends=True)
        out.append("".join(lines if n == 0 else lines[1:]))
    return "".join(out)


def run_merge(
    rows: pd.DataFrame,
    geometry: Geometry | str | Mapping[str, Any],
    timing_cfg: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    registry: Mapping[str, Any],
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, Any]:
    """The fk_timing merge: summary, pair ratios, the paper's case timed with the same harness, the F4 verdict.

    Parameters
    ----------
    rows : DataFrame
        The study table (:data:`ROW_COLUMNS`, all chunks).
    geometry : Geometry, str or mapping
        The ``geometry:`` config section, parsed once.
    timing_cfg : mapping
        The ``timing:`` section (``methods``, ``condition_bins``, ``bootstrap``, ``paper_case_repeats``).
    tolerance, max_iter, test_pose, initial_guess
        ``fk.tolerance``, ``fk.max_iter`` and the poses of Sec. 4.3.
    registry : mapping
        The claims registry.

    Returns
    -------
    summary, ratios, paper_case : DataFrame
    verdict : Verdict
        F4.
    """
    bins = int(timing_cfg["condition_bins"])
    boot = timing_cfg["bootstrap"]
    summary = summarize(rows, n_bins=bins)
    ratios = pair_ratios(
        rows, n_boot=int(boot["resamples"]), seed=int(boot["seed"]), level=float(boot["level"]), n_bins=bins
    )
    cond = TerminationCondition(f_tol=float(tolerance), max_iter=int(max_iter))
    paper_case = paper_case_timing(
        load_geometry(geometry), test_pose, initial_guess, cond, list(timing_cfg["methods"]),
        int(timing_cfg["paper_case_repeats"]),
    )  # fmt: skip
    return summary, ratios, paper_case, f4_verdict(summary, ratios, paper_case, registry)

r"""The fk_timing stage: every lean FK solver on many random poses, timed on one compiled footing.

One chunk (:func:`run_chunk`) samples its poses (:mod:`isolator.workspace`), builds the initial
guesses (the paper's fixed guess of Sec. 4.3 and the true pose perturbed by configured amounts),
solves each pose with each solver through :func:`isolator.timing.time_solves` and records one row
per (pose, solver, guess kind) with :data:`ROW_COLUMNS`. :func:`summarize` turns the merged rows into
the per-solver figures, :func:`pair_ratios` into speed ratios with bootstrap intervals, and
:func:`f4_verdict` decides claim F4.

Conventions
-----------
Positions mm, angles degrees in the tables; times in nanoseconds per solve (median of the repeats of
one pose). ``converged`` = the residual test ``max|f| <= f_tol`` passed **and** the decoded pose
reproduces the six leg lengths within ``leg_tol`` (as :class:`isolator.solvers.TerminationCondition`).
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
from numpy.typing import ArrayLike, NDArray

from . import kernels as _k
from . import timing as _t
from .geometry import load_geometry
from .kinematics import leg_lengths
from .model import quadratic_system
from .quaternion import pose_from_dual_quaternion, rotation_from_euler
from .solvers import TerminationCondition
from .workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "ROW_COLUMNS",
    "SUMMARY_COLUMNS",
    "RATIO_COLUMNS",
    "PAPER_TIMES_MS",
    "pose_errors_batch",
    "solve_and_time",
    "run_chunk",
    "paper_case_timing",
    "summarize",
    "pair_ratios",
    "f4_verdict",
]

ROW_COLUMNS = (
    "chunk", "pose", "guess", "method", "converged", "other_pose", "status", "iterations",
    "final_residual", "position_error_mm", "orientation_error_deg", "leg_error_mm", "cond_dq",
    "cond_line", "time_ns",
)  # fmt: skip

#: The paper's times (Sec. 4.3-4.4), ms: F1 (enhanced Broyden), F2 (rotation matrix), F3 (DQ Newton).
PAPER_TIMES_MS = {"broyden_paper": 0.004, "newton_euler": 0.0312, "newton_dq": 0.0156}
_PAPER_ITERATIONS = {"broyden_paper": 19, "newton_euler": 7, "newton_dq": 10}
_CLAIM_OF = {"broyden_paper": "F1", "newton_euler": "F2", "newton_dq": "F3"}


def pose_errors_batch(P: ArrayLike, R: ArrayLike, P_ref: ArrayLike, R_ref: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position error ``|P - P_ref|`` (mm) and rotation angle of ``R_ref^T R`` (degrees), pose by pose (n,)."""
    P, R = np.asarray(P, dtype=float), np.asarray(R, dtype=float)
    P_ref, R_ref = np.asarray(P_ref, dtype=float), np.asarray(R_ref, dtype=float)
    dp = np.linalg.norm(P - P_ref, axis=-1)
    M = np.einsum("...ji,...jk->...ik", R_ref, R)
    c = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    w = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return dp, np.degrees(np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, c))


def _decode(method: str, out: FloatArray) -> tuple[FloatArray, FloatArray]:
    with np.errstate(all="ignore"):
        if method == "newton_euler":
            return out[:, :3].copy(), rotation_from_euler(out[:, 3:])
        return pose_from_dual_quaternion(out)


def solve_and_time(
    geometry: Any,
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
    """Time one lean solver on poses (guesses as dual quaternions) and assess what it returns.

    Returns a dict of the per-row columns of :data:`ROW_COLUMNS` from ``converged`` to ``time_ns``
    (without the condition numbers).
    """
    g = load_geometry(geometry)
    Q, _ = quadratic_system(g, lengths[0])
    Qc, Cs, a, b, L = _t.lean_inputs(Q, g.a, g.b, lengths)
    X0 = euler_guess_from_dual_quaternion(guesses) if method == "newton_euler" else np.ascontiguousarray(guesses)
    r = _t.run_method(
        method, Qc, Cs, a, b, L, X0, condition.f_tol, condition.max_iter, condition.x_max,
        warmup=warmup, repeats=repeats,
    )  # fmt: skip
    P, R = _decode(method, r["x"])
    with np.errstate(all="ignore"):
        leg_err = np.max(np.abs(leg_lengths(g, P, R) - lengths), axis=1)
        dp, dr = pose_errors_batch(P, R, P_true, R_true)
    leg_err = np.where(np.isfinite(leg_err), leg_err, np.inf)
    conv = (r["status"] == _k.STATUS_CONVERGED) & (leg_err <= condition.leg_tol)
    other = conv & ((dp > float(same_pose["position_mm"])) | (dr > float(same_pose["orientation_deg"])))
    return {
        "converged": conv,
        "other_pose": other,
        "status": np.array(_k.STATUS_NAMES, dtype=object)[r["status"]],
        "iterations": r["iterations"],
        "final_residual": r["residual"],
        "position_error_mm": dp,
        "orientation_error_deg": dr,
        "leg_error_mm": leg_err,
        "time_ns": r["ticks"] / tick_hz * 1e9,
    }


def run_chunk(
    chunk: int,
    n_chunks: int,
    geometry_cfg: Any,
    workspace_cfg: Mapping[str, Any],
    timing_cfg: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
    initial_guess: Mapping[str, Any],
    progress: bool = True,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One shard of the fk_timing stage: sample, solve, time; one row per (pose, solver, guess kind).

    Parameters
    ----------
    chunk, n_chunks : int
        This shard and the number of shards; the generator is
        ``SeedSequence(workspace.seed).spawn(n_chunks)[chunk]`` (:func:`isolator.workspace.chunk_rng`).
    geometry_cfg : mapping or str
        ``geometry:`` config.
    workspace_cfg : mapping
        ``position_box``, ``orientation_bound_deg``, ``leg_range_mm``, ``seed``.
    timing_cfg : mapping
        ``poses_per_chunk``, ``methods``, ``perturbations`` (list of ``{name, position_mm,
        orientation_deg}``), ``warmup``, ``repeats``, ``same_pose``.
    tolerance, max_iter : float, int
        ``fk.tolerance`` (eps on ``max|f|``) and ``fk.max_iter``.
    initial_guess : mapping
        The paper's guess ``{P, euler_deg}`` (Sec. 4.3).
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

    g = load_geometry(geometry_cfg)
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
    geometry_cfg: Any,
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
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
    g = load_geometry(geometry_cfg)
    P = np.asarray(test_pose["P"], dtype=float)[None]
    R = rotation_from_euler(np.asarray(test_pose["euler_deg"], dtype=float), degrees=True)[None]
    L = leg_lengths(g, P, R)
    x0 = paper_guesses(1, initial_guess["P"], initial_guess["euler_deg"])
    cond = TerminationCondition(f_tol=float(tolerance), max_iter=int(max_iter))
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Ls = _t.lean_inputs(Q, g.a, g.b, L)
    _t.warm_up(list(methods))
    hz = _t.tick_frequency_hz()
    rows = []
    for m in methods:
        X0 = euler_guess_from_dual_quaternion(x0) if m == "newton_euler" else x0
        # repeats single-solve timings: the same pose `repeats` times, each timed on its own
        reps = np.repeat(np.ascontiguousarray(X0), int(repeats), axis=0)
        r = _t.run_method(
            m, Qc, np.repeat(Cs, repeats, axis=0), a, b, np.repeat(Ls, repeats, axis=0), reps,
            cond.f_tol, cond.max_iter, cond.x_max, warmup=int(warmup), repeats=1,
        )  # fmt: skip
        t_ns = r["ticks"] / hz * 1e9
        Pd, Rd = _decode(m, r["x"][:1])
        dp, dr = pose_errors_batch(Pd, Rd, P, R)
        leg_err = float(np.max(np.abs(leg_lengths(g, Pd, Rd) - L)))
        st = int(r["status"][0])
        rows.append(
            {
                "method": m,
                "converged": bool(st == _k.STATUS_CONVERGED and leg_err <= cond.leg_tol),
                "status": _k.STATUS_NAMES[st],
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


# ---------------------------------------------------------------------------------------------
# summary statistics
# ---------------------------------------------------------------------------------------------
SUMMARY_COLUMNS = (
    "guess", "method", "bin", "cond_dq_low", "cond_dq_high", "n", "convergence_rate", "other_pose_rate",
    "converged_to_truth_rate", "iterations_median", "iterations_p90", "iterations_median_converged",
    "time_median_ns", "time_p90_ns", "time_median_converged_ns", "position_error_median_mm",
    "orientation_error_median_deg", "claim", "paper_iterations", "share_iterations_equal_paper",
    "paper_time_ns",
)  # fmt: skip
RATIO_COLUMNS = (
    "guess", "bin", "numerator", "denominator", "subset", "n", "time_ratio", "time_ratio_ci_low",
    "time_ratio_ci_high",
)  # fmt: skip


def _cond_bins(cond: FloatArray, n_bins: int) -> FloatArray:
    """Quantile edges of the condition numbers (``n_bins`` bins of equal size), first/last at min/max."""
    return np.quantile(cond, np.linspace(0.0, 1.0, n_bins + 1))


def _stats(d: pd.DataFrame) -> dict[str, Any]:
    conv = d["converged"].to_numpy(bool)
    its = d["iterations"].to_numpy(float)
    t = d["time_ns"].to_numpy(float)
    nan = math.nan
    return {
        "n": len(d),
        "convergence_rate": float(conv.mean()) if len(d) else nan,
        "other_pose_rate": float(d["other_pose"].to_numpy(bool).mean()) if len(d) else nan,
        "converged_to_truth_rate": float((conv & ~d["other_pose"].to_numpy(bool)).mean()) if len(d) else nan,
        "iterations_median": float(np.median(its)) if len(d) else nan,
        "iterations_p90": float(np.percentile(its, 90)) if len(d) else nan,
        "iterations_median_converged": float(np.median(its[conv])) if conv.any() else nan,
        "time_median_ns": float(np.median(t)) if len(d) else nan,
        "time_p90_ns": float(np.percentile(t, 90)) if len(d) else nan,
        "time_median_converged_ns": float(np.median(t[conv])) if conv.any() else nan,
        "position_error_median_mm": float(np.median(d["position_error_mm"])) if len(d) else nan,
        "orientation_error_median_deg": float(np.median(d["orientation_error_deg"])) if len(d) else nan,
    }


def summarize(rows: pd.DataFrame, n_bins: int = 4) -> pd.DataFrame:
    """Per (guess kind, solver) and per condition-number bin: rates, iteration and time quantiles, errors.

    Parameters
    ----------
    rows : DataFrame
        Merged rows (:data:`ROW_COLUMNS`).
    n_bins : int
        Condition-number bins (quantiles of ``cond_dq`` over the poses: equal counts).

    Returns
    -------
    DataFrame
        :data:`SUMMARY_COLUMNS`; ``bin = "all"`` for the whole sample, else ``"q1"..``. The rows of
        the paper's guess for ``broyden_paper``, ``newton_euler``, ``newton_dq`` carry the claim id
        (F1, F2, F3) with the share of converged solves that took the paper's iteration count.
    """
    poses = rows.drop_duplicates("pose")
    edges = _cond_bins(poses["cond_dq"].to_numpy(float), n_bins)
    out = []
    for (gk, m), d in rows.groupby(["guess", "method"], sort=True):
        bins = [("all", edges[0], edges[-1], d)]
        c = d["cond_dq"].to_numpy(float)
        idx = np.clip(np.searchsorted(edges, c, side="right") - 1, 0, n_bins - 1)
        bins += [(f"q{j + 1}", edges[j], edges[j + 1], d[idx == j]) for j in range(n_bins)]
        for name, lo, hi, dd in bins:
            row = {"guess": gk, "method": m, "bin": name, "cond_dq_low": float(lo), "cond_dq_high": float(hi)}
            row.update(_stats(dd))
            claim = _CLAIM_OF.get(m) if (gk == "paper" and name == "all") else None
            row["claim"] = claim or ""
            if claim:
                conv = dd["converged"].to_numpy(bool)
                pi = _PAPER_ITERATIONS[m]
                row["paper_iterations"] = pi
                row["share_iterations_equal_paper"] = (
                    float((dd["iterations"].to_numpy()[conv] == pi).mean()) if conv.any() else 0.0
                )
                row["paper_time_ns"] = PAPER_TIMES_MS[m] * 1e6
            else:
                row["paper_iterations"] = math.nan
                row["share_iterations_equal_paper"] = math.nan
                row["paper_time_ns"] = math.nan
            out.append(row)
    return pd.DataFrame(out, columns=list(SUMMARY_COLUMNS))


def _boot_ratio(
    a: FloatArray, b: FloatArray, n_boot: int, rng: np.random.Generator, level: float
) -> tuple[float, float, float]:
    """Ratio of medians ``median(a) / median(b)`` of paired samples and its percentile bootstrap interval."""
    est = float(np.median(a) / np.median(b))
    n = a.size
    if n < 2 or n_boot < 1:
        return est, math.nan, math.nan
    reps = np.empty(n_boot)
    step = max(1, int(2e7 // max(n, 1)))  # resamples per block, bounded memory
    for s in range(0, n_boot, step):
        k = min(step, n_boot - s)
        idx = rng.integers(0, n, size=(k, n))
        reps[s : s + k] = np.median(a[idx], axis=1) / np.median(b[idx], axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(reps, [alpha, 1.0 - alpha])
    return est, float(lo), float(hi)


def pair_ratios(
    rows: pd.DataFrame, n_boot: int = 200, seed: int = 0, level: float = 0.95, n_bins: int = 4
) -> pd.DataFrame:
    """Speed ratios between every pair of solvers: ``median time(numerator) / median time(denominator)``.

    Paired by pose. ``subset = "all"``: every pose (time to the solver's stop, converged or not);
    ``"both_converged"``: poses where both solvers converged. The interval is the percentile
    bootstrap over poses (``n_boot`` resamples, generator ``default_rng(seed)``), for the whole sample
    (``bin = "all"``); per condition bin the point estimate only (interval NaN). A ratio > 1 means the
    denominator is faster.

    Returns
    -------
    DataFrame
        :data:`RATIO_COLUMNS`.
    """
    rng = np.random.default_rng(seed)
    poses = rows.drop_duplicates("pose")
    edges = _cond_bins(poses["cond_dq"].to_numpy(float), n_bins)
    out = []
    for gk, d in rows.groupby("guess", sort=True):
        t = d.pivot(index="pose", columns="method", values="time_ns")
        cv = d.pivot(index="pose", columns="method", values="converged").astype(bool)
        c = d.drop_duplicates("pose").set_index("pose").loc[t.index, "cond_dq"].to_numpy(float)
        bidx = np.clip(np.searchsorted(edges, c, side="right") - 1, 0, n_bins - 1)
        methods = sorted(t.columns)
        for name in ["all"] + [f"q{j + 1}" for j in range(n_bins)]:
            sel = np.ones(len(t), bool) if name == "all" else bidx == int(name[1:]) - 1
            for num in methods:
                for den in methods:
                    if num == den:
                        continue
                    for subset in ("all", "both_converged"):
                        mask = sel.copy()
                        if subset == "both_converged":
                            mask &= cv[num].to_numpy() & cv[den].to_numpy()
                        a = t[num].to_numpy(float)[mask]
                        b = t[den].to_numpy(float)[mask]
                        if a.size == 0:
                            est = lo = hi = math.nan
                        else:
                            est, lo, hi = _boot_ratio(a, b, n_boot if name == "all" else 0, rng, level)
                        out.append(
                            {"guess": gk, "bin": name, "numerator": num, "denominator": den, "subset": subset,
                             "n": int(a.size), "time_ratio": est, "time_ratio_ci_low": lo, "time_ratio_ci_high": hi}
                        )  # fmt: skip
    return pd.DataFrame(out, columns=list(RATIO_COLUMNS))


# ---------------------------------------------------------------------------------------------
# claim F4
# ---------------------------------------------------------------------------------------------
def _ratio(ratios: pd.DataFrame, guess: str, num: str, den: str, subset: str = "all") -> dict[str, float]:
    r = ratios[
        (ratios.guess == guess) & (ratios.bin == "all") & (ratios.numerator == num)
        & (ratios.denominator == den) & (ratios.subset == subset)
    ]  # fmt: skip
    if r.empty:
        return {"time_ratio": math.nan, "time_ratio_ci_low": math.nan, "time_ratio_ci_high": math.nan, "n": 0}
    row = r.iloc[0]
    return {k: float(row[k]) for k in ("time_ratio", "time_ratio_ci_low", "time_ratio_ci_high", "n")}


def f4_verdict(
    summary: pd.DataFrame,
    ratios: pd.DataFrame,
    paper_case: pd.DataFrame,
    registry: Mapping[str, Any],
    artefact_dir: str = "results/timing",
) -> Any:
    """Decide F4: the enhanced Broyden algorithm is 680 % / 290 % faster (time ratios 7.8 / 3.9).

    The claim reads as ``t(rotation matrix) / t(Broyden) = 1 + 6.80`` and ``t(DQ Newton) / t(Broyden)
    = 1 + 2.90`` (the paper's own times give 0.0312/0.004 = 7.8 and 0.0156/0.004 = 3.9). Tolerance:
    half a unit of the printed percentages (0.5 % -> 0.005 in the ratio). The verdict judges Eq. 40 as
    printed (``broyden_paper``): it is decided on the paper's test case and on the whole sample;
    ``broyden`` (ours, a converging Broyden) is reported beside it as the reading under which a
    Broyden method delivers a pose at all.
    """
    from .ledger import Verdict, paper_value

    pv = paper_value(registry, "F4")
    target = {"newton_euler": 1.0 + pv["speedup_vs_rotation_matrix_percent"] / 100.0,
              "newton_dq": 1.0 + pv["speedup_vs_newton_percent"] / 100.0}  # fmt: skip
    tol = 0.005
    pc = paper_case.set_index("method")

    def pc_ratio(num: str, den: str) -> float:
        if num in pc.index and den in pc.index:
            return float(pc.loc[num, "time_median_ns"] / pc.loc[den, "time_median_ns"])
        return math.nan

    s_all = summary[(summary.bin == "all")].set_index(["guess", "method"])

    def rate(gk: str, m: str, col: str = "convergence_rate") -> float:
        return float(s_all.loc[(gk, m), col]) if (gk, m) in s_all.index else math.nan

    value: dict[str, Any] = {"paper_ratio_target": target, "tolerance": tol}
    case: dict[str, Any] = {}
    for bro in ("broyden_paper", "broyden"):
        for ref in ("newton_euler", "newton_dq"):
            case[f"time_ratio_{ref}_over_{bro}"] = pc_ratio(ref, bro)
    case.update({f"converged_{m}": bool(pc.loc[m, "converged"]) for m in pc.index})
    case.update({f"iterations_{m}": int(pc.loc[m, "iterations"]) for m in pc.index})
    case.update({f"time_median_ns_{m}": float(pc.loc[m, "time_median_ns"]) for m in pc.index})
    value["paper_case"] = case
    sample: dict[str, Any] = {}
    guesses = sorted(set(summary.guess))
    for gk in guesses:
        for bro in ("broyden_paper", "broyden"):
            for ref in ("newton_euler", "newton_dq"):
                r = _ratio(ratios, gk, ref, bro)
                sample[f"time_ratio:{gk}:{ref}_over_{bro}"] = [
                    r["time_ratio"],
                    r["time_ratio_ci_low"],
                    r["time_ratio_ci_high"],
                ]
        for m in sorted(set(summary.method)):
            sample[f"{gk}:convergence_rate_{m}"] = rate(gk, m)
            sample[f"{gk}:other_pose_rate_{m}"] = rate(gk, m, "other_pose_rate")
    value["sample"] = sample
    bp_conv_case = bool(pc.loc["broyden_paper", "converged"]) if "broyden_paper" in pc.index else False
    ok = (
        bp_conv_case
        and abs(case["time_ratio_newton_euler_over_broyden_paper"] - target["newton_euler"]) <= tol
        and abs(case["time_ratio_newton_dq_over_broyden_paper"] - target["newton_dq"]) <= tol
    )
    err = max(
        abs(case.get("time_ratio_newton_euler_over_broyden_paper", math.nan) - target["newton_euler"]),
        abs(case.get("time_ratio_newton_dq_over_broyden_paper", math.nan) - target["newton_dq"]),
    )

    def fmt_r(gk: str, ref: str, bro: str) -> str:
        r = _ratio(ratios, gk, ref, bro)
        return f"{r['time_ratio']:.2f} [{r['time_ratio_ci_low']:.2f}, {r['time_ratio_ci_high']:.2f}]"

    n_poses = int(summary[(summary.bin == "all")]["n"].max())
    pert = [g for g in guesses if g != "paper"]
    gp = pert[0] if pert else "paper"
    times = "; ".join(
        f"{m} {pc.loc[m, 'time_median_ns'] / 1e3:.2f} us ({int(pc.loc[m, 'iterations'])} updates, "
        f"{'converged' if pc.loc[m, 'converged'] else 'not converged'})"
        for m in pc.index
    )
    f13 = (
        f"Whole-sample revisit from the paper's guess: Eq. 40 converges on {rate('paper', 'broyden_paper'):.1%} of "
        f"{n_poses} poses (F1), newton_euler on {rate('paper', 'newton_euler'):.1%} and newton_dq on "
        f"{rate('paper', 'newton_dq'):.1%} (F2, F3; iteration shares in summary.csv)"
    )
    evidence = (
        f"Lean compiled solvers on one footing (same f_tol, same Gaussian elimination, time-stamp-counter "
        f"timing in the compiled loop, median of repeats): at the paper's test case {times}; the paper's "
        f"ratios 7.8 and 3.9 need Eq. 40 to converge, which it does not (time to its stop gives "
        f"newton_euler/broyden_paper = {case['time_ratio_newton_euler_over_broyden_paper']:.2f}, "
        f"newton_dq/broyden_paper = {case['time_ratio_newton_dq_over_broyden_paper']:.2f}); with our converging "
        f"Broyden the ratios are {case['time_ratio_newton_euler_over_broyden']:.2f} and "
        f"{case['time_ratio_newton_dq_over_broyden']:.2f} (< 1: Broyden is slower, because f(x) = J(x)x/2 + C "
        f"costs as much as J for this quadratic system). Over {n_poses} random poses ({gp} guesses) "
        f"newton_euler/broyden = {fmt_r(gp, 'newton_euler', 'broyden')}, newton_dq/broyden = "
        f"{fmt_r(gp, 'newton_dq', 'broyden')} (95 % bootstrap). {f13}. The paper's absolute times "
        f"(F1 0.004 ms, F2 0.0312 ms, F3 0.0156 ms, Mathematica) are machine-specific; ours are in "
        f"{artefact_dir}/paper_case.csv; see {artefact_dir}/summary.csv, {artefact_dir}/ratios.csv."
    )
    return Verdict(
        "F4",
        value,
        "reproduced" if ok else "not_reproduced",
        evidence,
        abs_error=float(err) if math.isfinite(err) else None,
        tolerance=tol,
    )

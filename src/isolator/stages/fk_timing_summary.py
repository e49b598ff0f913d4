r"""Summary statistics of the fk_timing stage and claim F4: per-method rates and quantiles, speed ratios.

:func:`summarize` turns the merged rows of :func:`isolator.stages.fk_timing.run` into the
per-method figures, :func:`pair_ratios` into speed ratios with bootstrap intervals, and
:func:`f4_verdict` decides claim F4. Times in nanoseconds per solve.

References
----------
Zheng et al. (2023), Sec. 4.3-4.5, claims F1-F4.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..fk.methods import REGISTRY
from ..fk.timer import FLOPS_PER_ITERATION

FloatArray = NDArray[np.float64]

__all__ = ["SUMMARY_COLUMNS", "RATIO_COLUMNS", "PAPER_TIMES_MS", "summarize", "pair_ratios", "f4_verdict"]

#: The paper's times (Sec. 4.3-4.4), ms: F1 (enhanced Broyden), F2 (rotation matrix), F3 (DQ Newton).
PAPER_TIMES_MS = {m: v.paper_time_ms for m, v in REGISTRY.items() if v.paper_time_ms}
_PAPER_ITERATIONS = {m: v.paper_iterations for m, v in REGISTRY.items() if v.paper_iterations}
_CLAIM_OF = {m: v.claim for m, v in REGISTRY.items() if v.claim}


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


@numba.njit(cache=True, parallel=True)
def _resample_medians(values_a, code_a, values_b, code_b, idx, out_a, out_b):  # type: ignore[no-untyped-def]
    """``out_a[r] = median(a[idx[r]])`` (and for ``b``) of every resample row ``r``, by counting.

    ``values_x`` are the distinct values of ``x`` in increasing order and ``code_x[i]`` the position of
    ``x[i]`` among them (:func:`numpy.unique` with ``return_inverse``). The median of a resample is an
    order statistic of it (the mean of the two central ones for an even size, as :func:`numpy.median`),
    found from the counts of the codes: the same value as ``np.median(x[idx[r]])``, bit for bit, in
    O(n + distinct values) per row without sorting. ``x`` must have no NaN.
    """
    k, n = idx.shape
    lo_k, hi_k = (n - 1) // 2, n // 2  # 0-based positions of the central order statistics
    for r in numba.prange(k):
        counts_a = np.zeros(values_a.size, np.int64)
        counts_b = np.zeros(values_b.size, np.int64)
        for j in range(n):
            i = idx[r, j]
            counts_a[code_a[i]] += 1
            counts_b[code_b[i]] += 1
        out_a[r] = _median_of_counts(values_a, counts_a, lo_k, hi_k)
        out_b[r] = _median_of_counts(values_b, counts_b, lo_k, hi_k)


@numba.njit(cache=True, inline="always")
def _median_of_counts(values, counts, lo_k, hi_k):  # type: ignore[no-untyped-def]
    """The mean of the order statistics ``lo_k`` and ``hi_k`` (0-based) of ``values`` repeated ``counts`` times."""
    lo = hi = values[0]
    seen = 0
    found_lo = False
    for q in range(values.size):
        seen += counts[q]
        if not found_lo and seen > lo_k:
            lo = values[q]
            found_lo = True
        if seen > hi_k:
            hi = values[q]
            break
    return lo if lo_k == hi_k else (lo + hi) / 2.0


def _boot_ratio(
    a: FloatArray, b: FloatArray, n_boot: int, rng: np.random.Generator, level: float
) -> tuple[float, float, float]:
    """Ratio of medians ``median(a) / median(b)`` of paired samples and its percentile bootstrap interval.

    The resamples are ``rng.integers(0, n, size=(k, n))`` in blocks of ``k`` (bounded memory); their
    medians come from :func:`_resample_medians` (equal to :func:`numpy.median` of ``a[idx]``, ``b[idx]``).
    """
    est = float(np.median(a) / np.median(b))
    n = a.size
    if n < 2 or n_boot < 1:
        return est, math.nan, math.nan
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    exact = not (np.isnan(a).any() or np.isnan(b).any())  # NaN: numpy's median (NaN) instead
    if exact:
        (va, ca), (vb, cb) = (np.unique(x, return_inverse=True) for x in (a, b))
        ca, cb = ca.astype(np.int32), cb.astype(np.int32)
    reps = np.empty(n_boot)
    step = max(1, int(2e7 // max(n, 1)))  # resamples per block, bounded memory
    for s in range(0, n_boot, step):
        k = min(step, n_boot - s)
        idx = rng.integers(0, n, size=(k, n))
        if exact:
            ma, mb = np.empty(k), np.empty(k)
            _resample_medians(va, ca, vb, cb, idx, ma, mb)
            reps[s : s + k] = ma / mb
        else:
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
    from ..ledger import Verdict, paper_value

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

    def per_update(m: str) -> str:
        its = max(int(pc.loc[m, "iterations"]), 1)
        return (
            f"{int(pc.loc[m, 'iterations'])} updates of {FLOPS_PER_ITERATION[m]['total']} flops, "
            f"{pc.loc[m, 'time_median_ns'] / its:.0f} ns per update"
        )

    slower = case.get("time_ratio_newton_dq_over_broyden", math.nan) < 1.0
    broyden_note = (
        f"{'Broyden is slower' if slower else 'Broyden is faster'}: broyden {per_update('broyden')}, newton_dq "
        f"{per_update('newton_dq')}"
        if {"broyden", "newton_dq"} <= set(pc.index)
        else "broyden or newton_dq not timed"
    )
    f13 = (
        f"Whole-sample revisit from the paper's guess: Eq. 40 converges on {rate('paper', 'broyden_paper'):.1%} of "
        f"{n_poses} poses (F1), newton_euler on {rate('paper', 'newton_euler'):.1%} and newton_dq on "
        f"{rate('paper', 'newton_dq'):.1%} (F2, F3; iteration shares in summary.csv)"
    )
    evidence = (
        f"Lean compiled solvers on one footing (one compiled driver, same f_tol and guards, time-stamp-counter "
        f"timing in the compiled loop, median of repeats): at the paper's test case {times}; the paper's "
        f"ratios 7.8 and 3.9 need Eq. 40 to converge, which it does not (time to its stop gives "
        f"newton_euler/broyden_paper = {case['time_ratio_newton_euler_over_broyden_paper']:.2f}, "
        f"newton_dq/broyden_paper = {case['time_ratio_newton_dq_over_broyden_paper']:.2f}); with our converging "
        f"Broyden the ratios are {case['time_ratio_newton_euler_over_broyden']:.2f} and "
        f"{case['time_ratio_newton_dq_over_broyden']:.2f} ({broyden_note}). Over {n_poses} random poses ({gp} guesses) "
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

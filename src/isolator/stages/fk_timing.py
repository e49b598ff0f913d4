r"""The fk_timing stage: every compiled FK method on many random poses, timed on one footing (claim F4).

One chunk (:func:`run`) samples its poses (:mod:`isolator.workspace`), builds the initial
guesses (the paper's fixed guess of Sec. 4.3 and the true pose perturbed by configured amounts),
solves each pose with each method through :func:`isolator.fk.timer.time_solves` (the untraced
compiled driver of :mod:`isolator.fk.compiled`) and records one row
per (pose, method, guess kind) with :data:`ROW_COLUMNS`; :func:`run_merge` summarises the merged
rows and decides claim F4 (:mod:`isolator.stages.fk_timing_summary`). :func:`run_tracking` is the
trajectory case: FK along a smooth path at 1 kHz (:func:`isolator.workspace.lissajous_path`), each
solve warm-started from the previous answer (:func:`isolator.fk.batch.forward_kinematics_batch` with
``warm_start="previous"``), one row per method with :data:`TRACKING_COLUMNS`.

The per-row tables (chunks and the merged study) are binary column tables (:func:`write_rows`,
:func:`read_rows`: ``.npz`` through :func:`isolator.io.write_table`, exact); the summaries are CSV.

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
import os
import time as _time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..checks import check_keys
from ..fk import timer as _t
from ..fk.compiled import batch_inputs
from ..fk.methods import REGISTRY, STATUS_CONVERGED, STATUS_NAMES
from ..fk.reference import TerminationCondition, pose_errors
from ..geometry import Geometry, load_geometry
from ..io import read_table, write_table
from ..kinematics import leg_lengths
from ..model.quadratic import quadratic_system
from ..quaternion import dual_quaternion_from_pose, pose_from_dual_quaternion, rotation_from_euler
from ..workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    lissajous_path,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)
from .fk_timing_summary import PAPER_TIMES_MS, f4_verdict, pair_ratios, summarize

FloatArray = NDArray[np.float64]

__all__ = [
    "ROW_COLUMNS",
    "TRACKING_COLUMNS",
    "run",
    "run_merge",
    "run_tracking",
    "read_rows",
    "write_rows",
    "solve_and_time",
    "paper_case_timing",
]

ROW_COLUMNS = (
    "chunk", "pose", "guess", "method", "converged", "other_pose", "status", "iterations",
    "final_residual", "position_error_mm", "orientation_error_deg", "leg_error_mm", "cond_dq",
    "cond_line", "time_ns",
)  # fmt: skip
#: Columns of the tracking table (:func:`run_tracking`): updates are those of the warm-started solves
#: (poses 1..), the first pose's separately; times per solve in ns (median/p90 over the path) and of one
#: ``forward_kinematics_batch`` call per solve in us.
TRACKING_COLUMNS = (
    "method", "poses", "rate_hz", "in_leg_range_share", "converged_share", "certified_share", "on_path_share",
    "first_off_path_pose", "updates_first_pose", "updates_mean", "updates_median", "updates_p90", "updates_max",
    "max_position_error_mm", "max_orientation_error_deg", "time_median_ns", "time_p90_ns", "time_api_us",
)  # fmt: skip
#: Keys of ``timing.tracking``.
TRACKING_KEYS = ("duration_s", "rate_hz", "fill")


def write_rows(path: str | os.PathLike[str], rows: pd.DataFrame) -> None:
    """Write per-row timing results (:data:`ROW_COLUMNS`, a chunk or the merged study) as a binary table.

    Raises
    ------
    ValueError
        Other columns than :data:`ROW_COLUMNS` (one line), before writing.
    """
    if list(rows.columns) != list(ROW_COLUMNS):
        raise ValueError(f"fk_timing rows {path}: columns {list(rows.columns)}; expected {list(ROW_COLUMNS)}")
    write_table(path, rows)


def read_rows(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> pd.DataFrame:
    """The per-row timing results of one or more files of :func:`write_rows`, concatenated in order.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing file, or one that is not a table with exactly :data:`ROW_COLUMNS` (one line naming it).
    """
    files = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    if not files:
        raise ValueError("fk_timing read_rows: no files given")
    tables = [read_table(f, columns=ROW_COLUMNS) for f in files]
    return tables[0] if len(tables) == 1 else pd.concat(tables, ignore_index=True)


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


def run_tracking(
    geometry: Geometry | str | Mapping[str, Any],
    workspace_cfg: Mapping[str, Any],
    timing_cfg: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
) -> pd.DataFrame:
    """The trajectory case: FK along a smooth path at ``rate_hz``, each solve from the previous answer.

    The path is :func:`isolator.workspace.lissajous_path` in the workspace's position box and Euler
    bound (``timing.tracking``: ``duration_s``, ``rate_hz``, ``fill``). Each method solves it with
    :func:`isolator.fk.batch.forward_kinematics_batch` (``warm_start="previous"``: pose ``p`` starts from
    the answer of pose ``p - 1`` when that passed the residual test; pose 0 from the true pose, which a
    controller knows at start-up), which also verifies and certifies every answer. The same solves, from
    the same starts, are then timed one by one with the study's harness (:func:`isolator.fk.timer.run_method`,
    ``warmup`` and ``repeats`` of ``timing``); they must reproduce the tracked iterations exactly.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        The ``geometry:`` config section (or a variant name).
    workspace_cfg : mapping
        ``position_box``, ``orientation_bound_deg``, ``leg_range_mm``.
    timing_cfg : mapping
        ``methods``, ``tracking``, ``warmup``, ``repeats``, ``same_pose``.
    tolerance, max_iter : float, int
        ``fk.tolerance`` and ``fk.max_iter``.

    Returns
    -------
    DataFrame
        :data:`TRACKING_COLUMNS`, one row per method. ``on_path_share``: converged within ``same_pose``
        of the path's pose (else the solver left the path, e.g. for another assembly mode);
        ``first_off_path_pose`` is -1 if it never did.

    Raises
    ------
    ValueError
        Unknown or missing ``timing.tracking`` keys, or a bad path (one line).
    RuntimeError
        The timed solves did not reproduce the tracked ones (they time something else).
    """
    from ..fk.batch import forward_kinematics_batch
    from ..fk.lean import euler_starts

    trk = timing_cfg.get("tracking")
    if not isinstance(trk, Mapping):
        raise ValueError(f"timing.tracking must map {', '.join(TRACKING_KEYS)} to numbers; got {trk!r}")
    missing = [k for k in TRACKING_KEYS if k not in check_keys(trk, TRACKING_KEYS, "timing.tracking")]
    if missing:
        raise ValueError(f"timing.tracking: missing key {missing[0]!r}")
    g = load_geometry(geometry)
    rate = float(trk["rate_hz"])
    n = int(round(float(trk["duration_s"]) * rate))
    if n < 2:
        raise ValueError(f"timing.tracking: duration_s * rate_hz must give >= 2 poses; got {n}")
    P, R = lissajous_path(
        workspace_cfg["position_box"], float(workspace_cfg["orientation_bound_deg"]), n, rate, float(trk["fill"])
    )
    L = leg_lengths(g, P, R)
    lo, hi = (float(v) for v in workspace_cfg["leg_range_mm"])
    in_range = float(np.mean(np.all((L >= lo) & (L <= hi), axis=1)))
    x_start = dual_quaternion_from_pose(P[0], R[0])
    cond = TerminationCondition(f_tol=float(tolerance), max_iter=int(max_iter))
    same = timing_cfg["same_pose"]
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Lc = batch_inputs(Q, g.a, g.b, L)
    methods = list(timing_cfg["methods"])
    _t.warm_up(methods)
    hz = _t.tick_frequency_hz()
    passed_names = [STATUS_NAMES[STATUS_CONVERGED], "leg_check_failed"]
    rows = []
    for m in methods:
        kw = {"tol": cond.f_tol, "max_iter": cond.max_iter, "leg_tol": cond.leg_tol, "warm_start": "previous"}
        res = forward_kinematics_batch(g, L, x_start, method=m, **kw)
        api = math.inf
        for _ in range(max(1, int(timing_cfg["repeats"]))):
            t0 = _time.perf_counter()
            forward_kinematics_batch(g, L, x_start, method=m, **kw)
            api = min(api, _time.perf_counter() - t0)
        euler = REGISTRY[m].unknowns == "euler"
        answers = np.concatenate([res.P, res.euler], axis=1) if euler else res.x
        starts = np.empty_like(answers)
        if euler:
            euler_starts(x_start[None, :], starts[:1])
        else:
            starts[0] = x_start
        passed = np.isin(res.status, passed_names)
        starts[1:] = np.where(passed[:-1, None], answers[:-1], starts[0])
        r = _t.run_method(
            m, Qc, Cs, a, b, Lc, starts, cond.f_tol, cond.max_iter, cond.x_max,
            warmup=int(timing_cfg["warmup"]), repeats=int(timing_cfg["repeats"]),
        )  # fmt: skip
        if not (np.array_equal(r["iterations"], res.iterations) and np.array_equal(r["x"], answers, equal_nan=True)):
            raise RuntimeError(f"fk_timing tracking {m}: the timed solves do not reproduce the tracked ones")
        t_ns = r["ticks"] / hz * 1e9
        with np.errstate(all="ignore"):
            dp, dr = pose_errors(res.P, res.R, P, R)
        on = res.converged & (dp <= float(same["position_mm"])) & (dr <= float(same["orientation_deg"]))
        its = res.iterations[1:].astype(float)
        rows.append(
            {
                "method": m, "poses": n, "rate_hz": rate, "in_leg_range_share": in_range,
                "converged_share": float(res.converged.mean()), "certified_share": float(res.certified.mean()),
                "on_path_share": float(on.mean()), "first_off_path_pose": int(np.argmin(on)) if not on.all() else -1,
                "updates_first_pose": int(res.iterations[0]), "updates_mean": float(its.mean()),
                "updates_median": float(np.median(its)), "updates_p90": float(np.percentile(its, 90)),
                "updates_max": int(its.max()), "max_position_error_mm": float(np.nanmax(dp)),
                "max_orientation_error_deg": float(np.nanmax(dr)), "time_median_ns": float(np.median(t_ns)),
                "time_p90_ns": float(np.percentile(t_ns, 90)), "time_api_us": api / n * 1e6,
            }
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(TRACKING_COLUMNS))

r"""The assembly_modes stage: how many poses share the leg lengths, and which one Newton returns (issue 14).

For a layout (the paper's table, the Sec. 2.2 formula, the design study's recommended one) one shard
(:func:`run`) takes the first ``assembly_modes.poses_per_chunk`` poses of timing chunk ``i``: the same
poses and guesses as the timing study (:func:`isolator.workspace.sample_poses` with the timing
config's box and :func:`isolator.workspace.chunk_rng`, then the paper's guess and the perturbed
guesses, drawn in the timing study's order). For each pose it finds every assembly mode
(:func:`isolator.fk.homotopy.assembly_modes`) and solves it again with each Newton-type method of
``timing.methods`` from each guess (compiled driver, :func:`isolator.fk.reference.forward_kinematics`
with ``backend="numba"``, which also certifies the answer). A converged answer is classed as

* ``true_pose``: within ``timing.same_pose`` of the sampled pose;
* ``other_mode``: another real mode found by the homotopy (joint distance below 1e-3 mm);
* ``not_a_mode``: certified but matching no mode found (would show a mode the homotopy missed);
* ``uncertified``: the Kantorovich test of :mod:`isolator.fk.certificate` fails at the answer;

The merge (:func:`run_merge`) adds the paper's test case (Sec. 4.3) and writes the summaries. An
architecture-singular layout (the formula's) has no isolated modes; its rows say so.

References
----------
Zheng et al. (2023), Sec. 4.3-4.4, Eqs. 32, 46, 47.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..fk.homotopy import assembly_modes, joint_distance
from ..fk.reference import forward_kinematics
from ..fk.result import pose_errors
from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..quaternion import rotation_from_euler
from ..workspace import chunk_rng, paper_guesses, perturbed_guesses, sample_poses

__all__ = ["POSE_COLUMNS", "ANSWER_COLUMNS", "OUTCOMES", "run", "run_merge", "modes_of", "classify"]

POSE_COLUMNS = (
    "layout", "chunk", "pose", "cond_line", "n_paths", "n_complex", "n_real", "n_at_infinity", "n_singular",
    "failed_paths", "architecture_singular", "true_found", "other_mode_mm", "other_mode_deg", "other_mode_joint_mm",
)  # fmt: skip
ANSWER_COLUMNS = ("layout", "chunk", "pose", "guess", "method", "converged", "certified", "outcome")
OUTCOMES = ("true_pose", "other_mode", "not_a_mode", "uncertified", "not_converged")
_MATCH_MM = 1e-3


def modes_of(g: Geometry, lengths: np.ndarray, P: np.ndarray, R: np.ndarray) -> tuple[Any, dict[str, Any]]:
    """All modes of one leg vector and the per-pose columns of :data:`POSE_COLUMNS` (from ``n_paths``)."""
    am = assembly_modes(g, lengths, certify=False)
    row: dict[str, Any] = {
        "n_paths": am.n_paths, "n_complex": am.n_complex, "n_real": am.n_real, "n_at_infinity": am.n_at_infinity,
        "n_singular": am.n_singular, "failed_paths": am.failed_paths, "architecture_singular": am.architecture_singular,
    }  # fmt: skip
    reals = am.real_modes
    if reals:
        Ps, Rs = np.array([m.P_mm for m in reals]), np.array([m.R for m in reals])
        jd = joint_distance(g, Ps, Rs, P, R)
        k = int(np.argmin(jd))
        row["true_found"] = bool(jd[k] <= _MATCH_MM)
        others = np.arange(len(reals)) != k
        if others.any():
            dp, dr = pose_errors(Ps[others], Rs[others], P, R)
            j = int(np.argmin(jd[others]))
            row.update(
                other_mode_mm=float(dp[j]), other_mode_deg=float(dr[j]), other_mode_joint_mm=float(jd[others][j])
            )
    else:
        row["true_found"] = False
    for key in ("other_mode_mm", "other_mode_deg", "other_mode_joint_mm"):
        row.setdefault(key, np.inf)
    return am, row


def classify(g: Geometry, am: Any, res: Any, P: np.ndarray, R: np.ndarray, same_pose: Mapping[str, float]) -> str:
    """The outcome (:data:`OUTCOMES`) of one FK answer ``res`` given all modes ``am`` and the true pose."""
    if not res.converged:
        return "not_converged"
    dp, dr = pose_errors(res.P, res.R, P, R)
    if dp <= float(same_pose["position_mm"]) and dr <= float(same_pose["orientation_deg"]):
        return "true_pose"
    if not res.certified:
        return "uncertified"
    for m in am.real_modes:
        if joint_distance(g, res.P, res.R, m.P_mm, m.R) <= _MATCH_MM:
            return "other_mode"
    return "not_a_mode"


def run(
    layout: str,
    chunk: int,
    geometry: Geometry | str | Mapping[str, Any],
    workspace_cfg: Mapping[str, Any],
    timing_cfg: Mapping[str, Any],
    modes_cfg: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One shard: the first ``modes_cfg["poses_per_chunk"]`` poses of timing chunk ``chunk`` on one layout.

    Returns the per-pose table (:data:`POSE_COLUMNS`) and the per-answer table (:data:`ANSWER_COLUMNS`).
    """
    if not 0 <= int(chunk) < int(timing_cfg["n_chunks"]):
        raise ValueError(
            f"assembly_modes: chunk {chunk} is not a chunk of the timing study (n_chunks {timing_cfg['n_chunks']})"
        )
    g = load_geometry(geometry)
    n_t = int(timing_cfg["poses_per_chunk"])
    rng = chunk_rng(int(workspace_cfg["seed"]), int(chunk), int(timing_cfg["n_chunks"]))
    s = sample_poses(g, n_t, rng, workspace_cfg["position_box"], float(workspace_cfg["orientation_bound_deg"]),
                     tuple(workspace_cfg["leg_range_mm"]))  # fmt: skip
    guesses = {"paper": paper_guesses(n_t, initial_guess["P"], initial_guess["euler_deg"])}
    for pert in timing_cfg["perturbations"]:
        guesses[str(pert["name"])] = perturbed_guesses(
            s.P, s.R, rng, float(pert["position_mm"]), float(pert["orientation_deg"])
        )[0]
    n = min(int(modes_cfg["poses_per_chunk"]), n_t)
    poses, answers = [], []
    for i in range(n):
        am, row = modes_of(g, s.lengths[i], s.P[i], s.R[i])
        pose = int(chunk) * n_t + i
        poses.append({"layout": layout, "chunk": int(chunk), "pose": pose, "cond_line": float(s.cond_line[i]), **row})
        for gk, X in guesses.items():
            for m in timing_cfg["methods"]:
                res = forward_kinematics(
                    g, s.lengths[i], x0=X[i], method=m, tol=tolerance, max_iter=max_iter, backend="numba"
                )
                answers.append({"layout": layout, "chunk": int(chunk), "pose": pose, "guess": gk, "method": m,
                                "converged": bool(res.converged), "certified": bool(getattr(res, "certified", False)),
                                "outcome": classify(g, am, res, s.P[i], s.R[i], timing_cfg["same_pose"])})  # fmt: skip
    return pd.DataFrame(poses, columns=list(POSE_COLUMNS)), pd.DataFrame(answers, columns=list(ANSWER_COLUMNS))


def _paper_case(layout: str, g: Geometry, test_pose: Mapping[str, Any], initial_guess: Mapping[str, Any],
                methods: Sequence[str], tolerance: float, max_iter: int) -> pd.DataFrame:  # fmt: skip
    P = np.asarray(test_pose["P"], dtype=float)
    R = rotation_from_euler(np.asarray(test_pose["euler_deg"], dtype=float), degrees=True)
    lengths = leg_lengths(g, P, R)
    am = assembly_modes(g, lengths)
    x0 = paper_guesses(1, initial_guess["P"], initial_guess["euler_deg"])[0]
    found: dict[int, list[str]] = {}
    for m in methods:
        res = forward_kinematics(g, lengths, x0=x0, method=m, tol=tolerance, max_iter=max_iter, backend="numba")
        for k, mode in enumerate(am.real_modes):
            if res.converged and joint_distance(g, res.P, res.R, mode.P_mm, mode.R) <= _MATCH_MM:
                found.setdefault(k, []).append(m)
    rows = []
    for k, mode in enumerate(am.real_modes):
        dp, dr = pose_errors(mode.P_mm, mode.R, P, R)
        rows.append({"layout": layout, "mode": k + 1, "P_x_mm": mode.P_mm[0], "P_y_mm": mode.P_mm[1],
                     "P_z_mm": mode.P_mm[2], "alpha_deg": mode.euler_deg[0], "beta_deg": mode.euler_deg[1],
                     "gamma_deg": mode.euler_deg[2], "is_test_pose": bool(dp < 1e-6 and dr < 1e-6),
                     "max_leg_error_mm": mode.max_leg_error_mm, "condition": mode.condition,
                     "certified": mode.certified, "unique_radius_mm": mode.unique_radius_mm,
                     "unique_radius_deg": mode.unique_radius_deg, "newton_from_paper_guess": " ".join(found.get(k, [])),
                     "n_complex": am.n_complex, "n_real": am.n_real, "message": am.message})  # fmt: skip
    if not rows:
        rows.append({"layout": layout, "mode": 0, "n_complex": am.n_complex, "n_real": 0, "message": am.message})
    return pd.DataFrame(rows)


def run_merge(
    poses: pd.DataFrame,
    answers: pd.DataFrame,
    geometries: Mapping[str, Geometry | str | Mapping[str, Any]],
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    methods: Sequence[str],
    tolerance: float,
    max_iter: int,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Summaries of the merged shards and the paper's test case on each layout.

    Returns ``(summary, shares, paper_case)``: per layout the pose count and the distribution of
    finite/real mode counts; per (layout, guess, method) the share of converged answers in each
    outcome; per layout and real mode of the test case its pose, conditioning and certificate.
    """
    summary = poses.groupby("layout", sort=False).agg(
        poses=("pose", "size"), n_paths=("n_paths", "max"), n_complex_min=("n_complex", "min"),
        n_complex_max=("n_complex", "max"), n_real_min=("n_real", "min"), n_real_median=("n_real", "median"),
        n_real_max=("n_real", "max"), failed_paths=("failed_paths", "sum"), n_singular=("n_singular", "sum"),
        true_found=("true_found", "mean"), architecture_singular=("architecture_singular", "all"),
        other_mode_mm_median=("other_mode_mm", "median"), other_mode_mm_min=("other_mode_mm", "min"),
    ).reset_index()  # fmt: skip
    conv = answers[answers["converged"]]
    counts = conv.groupby(["layout", "guess", "method", "outcome"], sort=False).size().unstack("outcome", fill_value=0)
    for o in OUTCOMES[:-1]:
        if o not in counts:
            counts[o] = 0
    counts = counts[list(OUTCOMES[:-1])]
    n_conv = counts.sum(axis=1)
    shares = counts.div(n_conv.where(n_conv > 0, 1), axis=0).add_prefix("share_")
    shares.insert(0, "converged", n_conv)
    tot = answers.groupby(["layout", "guess", "method"], sort=False).size().rename("answers")
    shares = shares.join(tot, how="right").fillna(0).reset_index()
    case = pd.concat([_paper_case(k, load_geometry(v), test_pose, initial_guess, methods, tolerance, max_iter)
                      for k, v in geometries.items()], ignore_index=True)  # fmt: skip
    return summary, shares, case

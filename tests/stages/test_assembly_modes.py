"""The assembly_modes stage (isolator.stages.assembly_modes): one shard per layout, the merge, the timing study's poses."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from isolator.stages import assembly_modes as S
from isolator.stages import fk_timing

BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
WS = {"position_box": BOX, "orientation_bound_deg": 12, "leg_range_mm": [147.1, 172.9], "seed": 7}
TC = {
    "n_chunks": 2, "poses_per_chunk": 12, "methods": ["newton_dq", "newton_euler"],
    "perturbations": [{"name": "perturbed", "position_mm": 5, "orientation_deg": 5}], "warmup": 1, "repeats": 1,
    "same_pose": {"position_mm": 0.1, "orientation_deg": 0.1}, "sub_batches": 1,
}  # fmt: skip
GUESS = {"P": [9, 4, 90], "euler_deg": [11.5, 17, -11.5]}
TEST_POSE = {"P": [5, 15, 100], "euler_deg": [8, -5, 10]}
TABLE = {"variant": "paper_table"}
FORMULA = {"variant": "paper_formula"}


@pytest.fixture(scope="module")
def shards():  # type: ignore[no-untyped-def]
    table = S.run("paper_table", 1, TABLE, WS, TC, {"poses_per_chunk": 4}, GUESS, 1e-4, 100)
    formula = S.run("paper_formula", 0, FORMULA, WS, TC, {"poses_per_chunk": 2}, GUESS, 1e-4, 100)
    return table, formula


def test_table_shard_finds_every_true_pose_and_classifies_answers(shards) -> None:  # type: ignore[no-untyped-def]
    (poses, answers), _ = shards
    assert tuple(poses.columns) == S.POSE_COLUMNS and tuple(answers.columns) == S.ANSWER_COLUMNS
    assert len(poses) == 4 and len(answers) == 4 * 2 * 2
    assert poses["true_found"].all() and (poses["failed_paths"] == 0).all()
    assert (poses["n_real"] % 2 == 0).all() and (poses["n_real"] >= 2).all()
    assert (poses["n_complex"] == poses["n_paths"]).all()
    assert set(answers["outcome"]) <= set(S.OUTCOMES)
    assert (answers["outcome"] == "not_converged").eq(~answers["converged"]).all()
    # certified answers that are no mode would mean a mode the homotopy missed
    assert not (answers["outcome"] == "not_a_mode").any()
    assert (poses["pose"] == 1 * TC["poses_per_chunk"] + np.arange(4)).all()


def test_same_poses_and_answers_as_the_timing_study(shards) -> None:  # type: ignore[no-untyped-def]
    (poses, answers), _ = shards
    rows, _ = fk_timing.run(1, TC["n_chunks"], TABLE, WS, TC, GUESS, 1e-4, 100, progress=False)
    rows = rows[rows["pose"].isin(poses["pose"])]
    np.testing.assert_allclose(rows.groupby("pose")["cond_line"].first().to_numpy(), poses["cond_line"], rtol=1e-12)
    merged = answers.merge(rows, on=["pose", "guess", "method"], suffixes=("", "_timing"))
    assert len(merged) == len(answers)
    assert (merged["converged"] == merged["converged_timing"]).all()
    same = merged["converged"] & ~merged["other_pose"]
    assert (same == (merged["outcome"] == "true_pose")).all()


def test_architecture_singular_layout_rows(shards) -> None:  # type: ignore[no-untyped-def]
    _, (poses, answers) = shards
    assert poses["architecture_singular"].all() and (poses["n_complex"] == 0).all()
    assert not poses["true_found"].any() and np.isinf(poses["other_mode_mm"]).all()


def test_merge_summaries_and_paper_case(shards) -> None:  # type: ignore[no-untyped-def]
    (p1, a1), (p2, a2) = shards
    summary, shares, case = S.run_merge(
        pd.concat([p1, p2]), pd.concat([a1, a2]), {"paper_table": TABLE, "paper_formula": FORMULA}, TEST_POSE, GUESS,
        TC["methods"], 1e-4, 100,
    )  # fmt: skip
    assert list(summary["layout"]) == ["paper_table", "paper_formula"]
    conv = shares[shares["converged"] > 0]
    share_cols = [f"share_{o}" for o in S.OUTCOMES[:-1]]
    np.testing.assert_allclose(conv[share_cols].sum(axis=1), 1.0, rtol=0, atol=1e-12)
    t = case[case["layout"] == "paper_table"]
    assert t["is_test_pose"].sum() == 1 and len(t) == int(t["n_real"].iloc[0]) >= 2
    assert (t["max_leg_error_mm"] <= 1e-9 * 150).all()
    f = case[case["layout"] == "paper_formula"]
    assert len(f) == 1 and "positive-dimensional" in f["message"].iloc[0]


def test_chunk_outside_the_timing_study_is_rejected() -> None:
    with pytest.raises(ValueError, match="chunk 5"):
        S.run("paper_table", 5, TABLE, WS, TC, {"poses_per_chunk": 1}, GUESS, 1e-4, 100)

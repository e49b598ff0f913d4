"""Parameterised joint layouts (geometry.layout_family) and design metrics (design.layout_metrics)."""

from __future__ import annotations

import copy
import itertools
import json
import math
import types

import numpy as np
import pandas as pd
import pytest
import yaml
from numpy.testing import assert_allclose
from scipy.spatial.distance import pdist
from scipy.spatial.transform import Rotation

from isolator import cli, forward_kinematics
from isolator.config import ConfigError, load_schema, validate_config
from isolator.design import (
    SWEEP_COLUMNS,
    conditioning_map,
    design_grid,
    layout_comparison,
    layout_metrics,
    outrigger_misalignment_deg,
    recommend_layout,
    recommended_config,
    sweep_layouts,
    workspace_sample,
)
from isolator.geometry import FAMILY_AXES_DEG, layout_family, load_geometry, paper_family_parameters
from isolator.kinematics import SINGULAR_INVERSE_CONDITION, conditioning, inverse_condition, leg_lengths, line_jacobian
from isolator.quaternion import euler_from_rotation, rotation_from_euler
from isolator.singular.exact import exact_geometry
from isolator.stages.common import job_section
from isolator.stages.singularity import geometry_spec
from isolator.stiffness import cartesian_stiffness, outrigger_stiffness, stiffness_ratios
from isolator.workspace import perturbed_guesses, sample_poses

from .conftest import ROOT

DIMS = (100.0, 77.0, 225.0, 9.0, 34.0)  # h, u, d, s, theta_deg of Sec. 4.1


def _poses() -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (np.array([0.0, 0.0, 100.0]), np.eye(3)),
        (np.array([4.0, -3.0, 102.0]), rotation_from_euler([3.0, -2.0, 4.0], degrees=True)),
        (np.array([-2.0, 5.0, 97.0]), rotation_from_euler([-4.0, 2.5, -3.0], degrees=True)),
    ]


def test_paper_member_equals_formula_geometry_in_order():
    g = layout_family(*DIMS, *paper_family_parameters())
    ref = load_geometry("paper_formula")
    assert_allclose(g.a, ref.a, rtol=0, atol=1e-12)
    assert_allclose(g.b, ref.b, rtol=0, atol=1e-12)
    # and a non-paper member is genuinely different
    other = layout_family(*DIMS, 10.0, 50.0)
    assert np.abs(other.a - ref.a).max() > 1.0


def test_envelope_is_kept_for_every_member():
    h, u, d, s, th = DIMS
    g = layout_family(h, u, d, s, th, 12.0, 47.0)
    t = math.radians(th)
    assert_allclose(np.linalg.norm(g.a[:, :2], axis=1), u + s * math.cos(t), rtol=1e-14)
    assert_allclose(np.linalg.norm(g.b[:, :2], axis=1), d - s * math.cos(t), rtol=1e-14)
    assert_allclose(g.a[:, 2], -s * math.sin(t), rtol=1e-14)
    assert_allclose(g.b[:, 2], s * math.sin(t), rtol=1e-14)
    ang_a = np.degrees(np.arctan2(g.a[:, 1], g.a[:, 0]))
    expected = [phi + sgn * 12.0 for phi in FAMILY_AXES_DEG for sgn in (-1, 1)]
    assert_allclose(np.cos(np.radians(ang_a - expected)), 1.0, atol=1e-14)


def test_beta_sixty_minus_alpha_puts_base_pairs_on_rotated_axes():
    alpha = 10.0
    g = layout_family(*DIMS, alpha, 60.0 - alpha)
    ang_b = np.sort(np.mod(np.degrees(np.arctan2(g.b[:, 1], g.b[:, 0])), 360.0))
    expected = np.sort(np.mod([c + sgn * alpha for c in (0.0, 120.0, 240.0) for sgn in (-1, 1)], 360.0))
    assert_allclose(ang_b, expected, atol=1e-10)


def _energy_hessian_fd(geometry, k, P0, R0, h=1e-5):
    l0 = leg_lengths(geometry, P0, R0)

    def energy(q):
        P = P0 + q[:3]
        R = Rotation.from_rotvec(q[3:]).as_matrix() @ R0  # rotation vector in the base frame
        dl = leg_lengths(geometry, P, R) - l0
        return 0.5 * float(np.sum(k * dl * dl))

    H = np.empty((6, 6))
    eye = np.eye(6) * h
    for i in range(6):
        for j in range(6):
            H[i, j] = (
                energy(eye[i] + eye[j]) - energy(eye[i] - eye[j]) - energy(-eye[i] + eye[j]) + energy(-eye[i] - eye[j])
            ) / (4 * h * h)
    return H


def test_stiffness_matrix_equals_fd_hessian_of_spring_energy():
    g = layout_family(*DIMS, 10.0, 50.0)
    P = np.array([3.0, -2.0, 101.0])
    R = rotation_from_euler([4.0, -3.0, 5.0], degrees=True)
    k = np.array([1.0, 1.2, 0.9, 1.1, 1.05, 0.95]) * 50.0
    K = cartesian_stiffness(g, k, P, R)
    H = _energy_hessian_fd(g, k, P, R)
    assert_allclose(H, K, rtol=1e-5, atol=1e-4)
    assert np.abs(K[3:, 3:]).max() > 1e5  # the comparison includes large rotational terms


def test_paper_member_is_singular_crossed_member_is_not():
    poses = _poses()
    paper = layout_metrics(layout_family(*DIMS, *paper_family_parameters()), 1.0, poses)
    crossed = layout_metrics(layout_family(*DIMS, 10.0, 50.0), 1.0, poses)
    assert paper["singular_nominal"] is True
    assert paper["inverse_condition_nominal"] < SINGULAR_INVERSE_CONDITION
    assert paper["K_diag"][5] < 1e-12  # radial legs: no stiffness about z
    assert crossed["singular_nominal"] is False
    assert crossed["inverse_condition_nominal"] > 0.3
    assert crossed["inverse_condition_min"] > 1e-3
    assert crossed["inverse_condition_min"] <= crossed["inverse_condition_nominal"]
    # any alpha == beta gives radial legs and the same singularity
    assert layout_metrics(layout_family(*DIMS, 17.0, 17.0), 1.0, poses)["singular_nominal"] is True


def test_layout_metrics_fields_against_direct_computation():
    g = layout_family(*DIMS, 20.0, 40.0)
    poses = _poses()
    m = layout_metrics(g, 2.5, poses)
    K = cartesian_stiffness(g, 2.5, g.nominal_position, np.eye(3))
    assert_allclose(m["K_diag"], np.diag(K), rtol=1e-14)
    assert_allclose(m["K_ratio_x_z"], K[0, 0] / K[2, 2], rtol=1e-14)
    assert_allclose(m["r_k1_eq43"], stiffness_ratios(34.0)[0], rtol=1e-14)
    lengths = np.array([leg_lengths(g, P, R) for P, R in poses])
    assert m["leg_length_min"] == pytest.approx(lengths.min(), rel=1e-14)
    assert m["leg_length_max"] == pytest.approx(lengths.max(), rel=1e-14)
    inv = [conditioning(g, P, R)["inverse_condition_number"] for P, R in poses]
    assert m["inverse_condition_min"] == pytest.approx(min(inv), rel=1e-14)
    assert m["inverse_condition_argmin"] == int(np.argmin(inv))


def test_cli_conditioning_still_importable():
    assert cli.conditioning is conditioning


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"alpha_deg": float("nan")}, "alpha_deg"),
        ({"alpha_deg": -1.0}, "alpha_deg"),
        ({"alpha_deg": 61.0}, "alpha_deg"),
        ({"beta_deg": float("inf")}, "beta_deg"),
        ({"beta_deg": 75.0}, "beta_deg"),
        ({"theta_deg": 90.0}, "theta_deg"),
        ({"theta_deg": float("nan")}, "theta_deg"),
        ({"u": 300.0}, "u"),
        ({"s": -1.0}, "s"),
    ],
)
def test_layout_family_rejects_bad_input(kwargs, name):
    args = {"h": 100.0, "u": 77.0, "d": 225.0, "s": 9.0, "theta_deg": 34.0, "alpha_deg": 10.0, "beta_deg": 50.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        layout_family(**args)


def test_layout_metrics_rejects_bad_input():
    g = layout_family(*DIMS, 10.0, 50.0)
    with pytest.raises(ValueError, match="workspace_poses"):
        layout_metrics(g, 1.0, [])
    with pytest.raises(ValueError, match="k_d"):
        layout_metrics(g, -1.0, _poses())
    with pytest.raises(ValueError, match="k_d"):
        layout_metrics(g, [1.0, 2.0], _poses())
    with pytest.raises(ValueError, match="workspace_poses"):
        layout_metrics(g, 1.0, [np.zeros(3)])


# =============================================================================================
# the design study (issue 9): sweep, recommendation, config overlay, pipeline artefacts
# =============================================================================================


ENVELOPE = {"h": 100.0, "u": 77.0, "d": 225.0, "s": 9.0}
SMALL_GRID = [5.0, 25.0, 30.0, 35.0]  # alpha = beta values of the small sweep (degrees)
SMALL_SPACING_MM = 20.0
SMALL_BALANCE = 0.25


SCHEMA = load_schema()


def _default_config() -> dict:
    with open(ROOT / "config" / "config.yaml", encoding="utf-8") as fh:
        cfg = yaml.safe_load(fh)
    validate_config(cfg, SCHEMA)
    return cfg


def _deep_update(base: dict, over: dict) -> dict:
    """Snakemake's --configfile merge: nested mappings are merged key by key."""
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _deep_update(base[k], v)
        else:
            base[k] = v
    return base


def _k_d(cfg: dict) -> float:
    return outrigger_stiffness(float(cfg["stiffness"]["k_s"]), float(cfg["stiffness"]["k_m"]))


@pytest.fixture(scope="module")
def default_cfg() -> dict:
    return _default_config()


@pytest.fixture(scope="module")
def small_sample(default_cfg):
    return workspace_sample(default_cfg["workspace"], 30, 7)


@pytest.fixture(scope="module")
def small_sweep(default_cfg, small_sample):
    P, R = small_sample
    return sweep_layouts(
        ENVELOPE, _k_d(default_cfg), SMALL_GRID, SMALL_GRID, 34.0, P, R, SMALL_SPACING_MM, SMALL_BALANCE
    )


def _row(sweep: pd.DataFrame, alpha: float, beta: float) -> pd.Series:
    sel = sweep[(sweep.alpha_deg == alpha) & (sweep.beta_deg == beta)]
    assert len(sel) == 1
    return sel.iloc[0]


# ---- workspace sample and grid ---------------------------------------------------------------


def test_workspace_sample_is_seeded_and_inside_the_box(default_cfg):
    ws = default_cfg["workspace"]
    P, R = workspace_sample(ws, 40, 3)
    P2, R2 = workspace_sample(ws, 40, 3)
    assert P.shape == (40, 3) and R.shape == (40, 3, 3)
    assert np.array_equal(P, P2) and np.array_equal(R, R2)
    assert not np.array_equal(P, workspace_sample(ws, 40, 4)[0])
    for j, key in enumerate("xyz"):
        lo, hi = ws["position_box"][key]
        assert np.all((P[:, j] >= lo) & (P[:, j] <= hi))
    assert_allclose(np.einsum("nij,nkj->nik", R, R), np.broadcast_to(np.eye(3), R.shape), rtol=0, atol=1e-14)
    E = euler_from_rotation(R, degrees=True)  # Eq. 17, unique for angles within +-90 deg
    assert np.abs(E).max() <= ws["orientation_bound_deg"] + 1e-9
    assert np.abs(E).max() > 0.8 * ws["orientation_bound_deg"]  # the whole range is used
    with pytest.raises(ValueError, match="workspace_samples"):
        workspace_sample(ws, 0, 3)


def test_design_grid_adds_the_paper_theta_once_and_sorts(default_cfg):
    d = copy.deepcopy(default_cfg["design"])
    d["theta_deg"] = [44, 14]
    a, b, th = design_grid(d, 34)
    assert th == [14.0, 34.0, 44.0]
    assert design_grid(d, 44)[2] == [14.0, 44.0]
    assert design_grid(d)[2] == [14.0, 44.0]
    assert_allclose(a, np.linspace(0, 60, 25), rtol=0, atol=0)
    assert_allclose(b, np.linspace(0, 60, 25), rtol=0, atol=0)
    assert 30.0 in a  # the paper member (30, 30) is on the default grid


# ---- 1. batched inverse condition (isolator.kinematics.inverse_condition) ---------------------------------------------------------------------


@pytest.mark.parametrize("layout", ["paper_table", (10.0, 50.0), (27.5, 5.0)])
def test_inverse_condition_batch_equals_conditioning_pose_by_pose(layout, default_cfg):
    g = load_geometry(layout) if isinstance(layout, str) else layout_family(*DIMS, *layout)
    P, R = workspace_sample(default_cfg["workspace"], 6, 11)
    P = np.vstack([P, [0.0, 0.0, 100.0], [5.0, 15.0, 100.0]])
    R = np.concatenate([R, np.eye(3)[None], rotation_from_euler([8.0, -5.0, 10.0], degrees=True)[None]])
    ref = np.array([conditioning(g, p, r)["inverse_condition_number"] for p, r in zip(P, R, strict=True)])
    # independent route: the single-pose unit-row line Jacobian, scaled and decomposed here
    scale = np.max(np.linalg.norm(g.a, axis=1))
    direct = []
    for p, r in zip(P, R, strict=True):
        J = line_jacobian(g, p, r, "unit")
        J[:, 3:] /= scale
        sv = np.linalg.svd(J, compute_uv=False)
        direct.append(sv[-1] / sv[0])
    assert_allclose(ref, direct, rtol=1e-10, atol=1e-15)
    got = inverse_condition(g, P, R)[0]
    assert got.shape == (8,)
    assert_allclose(got, ref, rtol=1e-10, atol=1e-15)
    # any batch shape, and a single pose
    assert_allclose(
        inverse_condition(g, P.reshape(2, 4, 3), R.reshape(2, 4, 3, 3))[0], ref.reshape(2, 4), rtol=1e-10, atol=1e-15
    )
    assert float(inverse_condition(g, P[1], R[1])[0]) == pytest.approx(ref[1], rel=1e-10, abs=1e-15)


# ---- 2. sweep_layouts -------------------------------------------------------------------------


def test_sweep_has_the_columns_and_one_row_per_member(small_sweep):
    assert list(small_sweep.columns) == list(SWEEP_COLUMNS)
    assert len(small_sweep) == len(SMALL_GRID) ** 2
    assert set(zip(small_sweep.alpha_deg, small_sweep.beta_deg, strict=True)) == set(
        itertools.product(SMALL_GRID, SMALL_GRID)
    )
    assert (small_sweep.theta_deg == 34.0).all()
    assert_allclose(small_sweep.r_k1_eq43, stiffness_ratios(34.0)[0], rtol=1e-14)
    assert_allclose(small_sweep.r_k2_eq43, stiffness_ratios(34.0)[1], rtol=1e-14)


def test_paper_member_is_flagged_singular_and_not_a_candidate(small_sweep, default_cfg, small_sample):
    assert int(small_sweep.paper_layout.sum()) == 1
    paper = _row(small_sweep, 30.0, 30.0)
    assert bool(paper.paper_layout)
    assert bool(paper.singular_nominal)
    assert paper.inverse_condition_nominal < SINGULAR_INVERSE_CONDITION
    assert not bool(paper.candidate)
    # the paper layout is the (30, 30) member at the *paper's* outrigger angle only
    P, R = small_sample
    other = sweep_layouts(
        ENVELOPE, _k_d(default_cfg), [30.0], [30.0], 34.0, P, R, SMALL_SPACING_MM, SMALL_BALANCE, paper_theta_deg=24.0
    )
    assert not other.paper_layout.any()


def test_radial_members_have_no_stiffness_about_z(small_sweep):
    radial = small_sweep[small_sweep.alpha_deg == small_sweep.beta_deg]
    assert len(radial) == len(SMALL_GRID)
    assert (radial.K_rzrz / radial.K_rxrx).max() < 1e-12
    assert radial.singular_nominal.all() and not radial.candidate.any()
    twisted = small_sweep[small_sweep.alpha_deg != small_sweep.beta_deg]
    assert (twisted.K_rzrz / twisted.K_rxrx).min() > 1e-2
    assert not twisted.singular_nominal.any()


def test_sweep_stiffness_and_leg_columns_against_direct_computation(small_sweep, default_cfg, small_sample):
    P, R = small_sample
    k_d = _k_d(default_cfg)
    for al, be in [(5.0, 35.0), (25.0, 30.0), (30.0, 30.0), (35.0, 5.0)]:
        row = _row(small_sweep, al, be)
        g = layout_family(theta_deg=34.0, alpha_deg=al, beta_deg=be, **ENVELOPE)
        K = np.diag(cartesian_stiffness(g, k_d, g.nominal_position, np.eye(3)))
        got = row[["K_xx", "K_yy", "K_zz", "K_rxrx", "K_ryry", "K_rzrz"]].to_numpy(dtype=float)
        assert_allclose(got, K, rtol=1e-12, atol=1e-9 * K[3])
        assert row.K_ratio_x_z == pytest.approx(K[0] / K[2], rel=1e-12)
        assert row.K_balance == pytest.approx(max(K[0], K[1]) / K[2], rel=1e-12)
        L = np.array([leg_lengths(g, p, r) for p, r in zip(P, R, strict=True)])
        assert row.leg_length_min_mm == pytest.approx(L.min(), rel=1e-12)
        assert row.leg_length_max_mm == pytest.approx(L.max(), rel=1e-12)
        assert row.leg_length_nominal_mm == pytest.approx(
            leg_lengths(g, g.nominal_position, np.eye(3)).mean(), rel=1e-12
        )


def test_sweep_inverse_condition_min_is_the_min_over_the_sample(small_sweep, small_sample):
    P, R = small_sample
    row = _row(small_sweep, 25.0, 5.0)
    g = layout_family(theta_deg=34.0, alpha_deg=25.0, beta_deg=5.0, **ENVELOPE)
    inv = [conditioning(g, p, r)["inverse_condition_number"] for p, r in zip(P, R, strict=True)]
    assert row.inverse_condition_min == pytest.approx(min(inv), rel=1e-10)
    assert row.inverse_condition_median == pytest.approx(float(np.median(inv)), rel=1e-10)
    nominal = conditioning(g, g.nominal_position, np.eye(3))["inverse_condition_number"]
    assert row.inverse_condition_nominal == pytest.approx(nominal, rel=1e-10)
    assert row.inverse_condition_min > 1e-3


def test_feasible_balanced_candidate_follow_their_definitions(small_sweep):
    n_feasible = 0
    for _, row in small_sweep.iterrows():
        g = layout_family(theta_deg=34.0, alpha_deg=row.alpha_deg, beta_deg=row.beta_deg, **ENVELOPE)
        sp_a, sp_b = pdist(g.a).min(), pdist(g.b).min()  # all 15 pairwise joint distances, mm
        assert row.joint_spacing_platform_mm == pytest.approx(sp_a, rel=1e-12, abs=1e-9)
        assert row.joint_spacing_base_mm == pytest.approx(sp_b, rel=1e-12, abs=1e-9)
        assert bool(row.feasible) == bool(min(sp_a, sp_b) >= SMALL_SPACING_MM)
        assert bool(row.balanced) == bool(abs(max(row.K_xx, row.K_yy) / row.K_zz - 1.0) <= SMALL_BALANCE)
        assert bool(row.candidate) == (bool(row.feasible) and bool(row.balanced) and not bool(row.singular_nominal))
        n_feasible += bool(row.feasible)
    # the grid exercises every branch: infeasible (alpha = 5: 14.7 mm pairs), feasible, (un)balanced, candidates
    assert 0 < n_feasible < len(small_sweep)
    assert 0 < small_sweep.balanced.sum() < len(small_sweep)
    assert small_sweep.candidate.any()


def test_max_misalignment_restricts_feasibility(small_sweep, default_cfg, small_sample):
    P, R = small_sample
    limit = 10.0
    limited = sweep_layouts(
        ENVELOPE,
        _k_d(default_cfg),
        SMALL_GRID,
        SMALL_GRID,
        34.0,
        P,
        R,
        SMALL_SPACING_MM,
        SMALL_BALANCE,
        max_misalignment_deg=limit,
    )
    expected = small_sweep.feasible & (small_sweep.outrigger_misalignment_deg <= limit)
    assert (limited.feasible == expected).all()
    assert (limited.feasible < small_sweep.feasible).any()  # the limit removed some layouts
    assert (limited.candidate == (limited.feasible & limited.balanced & ~limited.singular_nominal)).all()
    # everything else is unchanged
    same = [c for c in SWEEP_COLUMNS if c not in ("feasible", "candidate")]
    pd.testing.assert_frame_equal(limited[same], small_sweep[same], check_exact=True)


def test_outrigger_misalignment_of_radial_and_twisted_layouts():
    formula = load_geometry("paper_formula")
    mis = outrigger_misalignment_deg(formula)
    assert mis < 0.2
    # independent route: radial legs of elevation atan((h - 2 s sin t) / (d - u - 2 s cos t)) against t
    for theta in (34.0, 14.0, 54.0):
        g = layout_family(theta_deg=theta, alpha_deg=30.0, beta_deg=30.0, **ENVELOPE)
        t = math.radians(theta)
        elev = math.degrees(math.atan2(100.0 - 2 * 9.0 * math.sin(t), 225.0 - 77.0 - 2 * 9.0 * math.cos(t)))
        assert outrigger_misalignment_deg(g) == pytest.approx(abs(elev - theta), rel=1e-9, abs=1e-9)
    assert outrigger_misalignment_deg(layout_family(*DIMS, 5.0, 35.0)) > 20.0
    assert outrigger_misalignment_deg(layout_family(*DIMS, 27.5, 5.0)) > 20.0


# ---- 3. recommend_layout ---------------------------------------------------------------------


def _hand_sweep(rows: list[tuple]) -> pd.DataFrame:
    cols = [
        "theta_deg",
        "alpha_deg",
        "beta_deg",
        "inverse_condition_min",
        "leg_length_min_mm",
        "leg_length_max_mm",
        "feasible",
        "balanced",
        "singular_nominal",
    ]
    df = pd.DataFrame(rows, columns=cols)
    df["candidate"] = df.feasible & df.balanced & ~df.singular_nominal
    return df


def test_recommend_layout_picks_the_best_candidate():
    df = _hand_sweep(
        [
            (34.0, 10.0, 50.0, 0.90, 140.0, 190.0, False, True, False),  # best conditioning but infeasible
            (34.0, 20.0, 40.0, 0.95, 140.0, 190.0, True, False, False),  # best, unbalanced
            (34.0, 30.0, 30.0, 0.99, 140.0, 190.0, True, True, True),  # "best", singular (not a candidate)
            (14.0, 25.0, 5.0, 0.40, 140.0, 190.0, True, True, False),
            (24.0, 25.0, 5.0, 0.70, 140.0, 190.0, True, True, False),  # <- the pick
            (44.0, 25.0, 5.0, 0.55, 140.0, 190.0, True, True, False),
        ]
    )
    best = recommend_layout(df)
    assert best.name == 4
    assert (best.theta_deg, best.alpha_deg, best.beta_deg) == (24.0, 25.0, 5.0)
    assert best.inverse_condition_min == df[df.candidate].inverse_condition_min.max()


def test_recommend_layout_breaks_ties_deterministically():
    rows = [
        (34.0, 25.0, 5.0, 0.70, 140.0, 200.0, True, True, False),  # range 60
        (34.0, 35.0, 5.0, 0.70, 145.0, 190.0, True, True, False),  # range 45 <- tie on conditioning, smaller range
        (44.0, 20.0, 5.0, 0.70, 145.0, 190.0, True, True, False),  # same range, larger theta
        (34.0, 40.0, 5.0, 0.70, 150.0, 195.0, True, True, False),  # same range and theta, larger alpha
        (34.0, 35.0, 10.0, 0.70, 145.0, 190.0, True, True, False),  # same, larger beta
        (34.0, 10.0, 5.0, 0.69, 150.0, 160.0, True, True, False),  # much smaller range but worse conditioning
    ]
    df = _hand_sweep(rows)
    assert recommend_layout(df).name == 1
    rng = np.random.default_rng(1)
    for _ in range(10):  # any row order gives the same layout
        perm = rng.permutation(len(rows))
        shuffled = _hand_sweep([rows[i] for i in perm])
        best = recommend_layout(shuffled)
        assert (best.theta_deg, best.alpha_deg, best.beta_deg) == (34.0, 35.0, 5.0)
    # without the winner the next tie-break level decides: theta, then alpha, then beta
    assert recommend_layout(_hand_sweep([rows[i] for i in (2, 4, 3)])).alpha_deg == 35.0
    assert recommend_layout(_hand_sweep([rows[i] for i in (3, 2)])).theta_deg == 34.0
    assert recommend_layout(_hand_sweep([rows[i] for i in (2, 3)])).alpha_deg == 40.0


def test_recommend_layout_without_candidates_names_the_constraints():
    df = _hand_sweep(
        [
            (34.0, 10.0, 50.0, 0.90, 140.0, 190.0, False, True, False),
            (34.0, 20.0, 40.0, 0.95, 140.0, 190.0, True, False, False),
            (34.0, 30.0, 30.0, 0.99, 140.0, 190.0, True, True, True),
        ]
    )
    with pytest.raises(ValueError, match="balance_tolerance") as err:
        recommend_layout(df)
    msg = str(err.value)
    assert "\n" not in msg
    assert "min_joint_spacing_mm" in msg
    assert "3 layouts" in msg and "2 feasible" in msg and "2 balanced" in msg


def test_recommend_layout_on_a_real_sweep_with_too_tight_constraints(default_cfg, small_sample):
    P, R = small_sample
    sweep = sweep_layouts(ENVELOPE, _k_d(default_cfg), SMALL_GRID, SMALL_GRID, 34.0, P, R, 1000.0, SMALL_BALANCE)
    assert not sweep.feasible.any()
    with pytest.raises(ValueError, match="balance_tolerance"):
        recommend_layout(sweep)


# ---- 4. recommended_config ------------------------------------------------------------------


@pytest.mark.parametrize("round_mm", [0.01, 0.125, 0.5])
def test_recommended_config_is_a_valid_rounded_overlay(round_mm, default_cfg):
    row = {"theta_deg": 14.0, "alpha_deg": 27.5, "beta_deg": 5.0}
    leg_range = [147.1, 172.9]
    ov = recommended_config(row, default_cfg["geometry"], round_mm, leg_range)
    assert set(ov) == {"geometry", "workspace"}
    geo = ov["geometry"]
    assert geo["variant"] == "custom" and geo["name"] == "recommended" and geo["theta_deg"] == 14.0
    # valid on its own and merged into the full config
    validate_config({"geometry": copy.deepcopy(geo)})
    full = copy.deepcopy(default_cfg)
    full["geometry"] = copy.deepcopy(geo)
    full["workspace"].update(copy.deepcopy(ov["workspace"]))
    validate_config(full)
    # plain YAML types (the pipeline writes it with yaml.safe_dump)
    assert yaml.safe_load(yaml.safe_dump(ov)) == ov
    # joints on the round_mm grid, each within round_mm / 2 of the unrounded family member
    a, b = np.array(geo["joints"]["a"]), np.array(geo["joints"]["b"])
    q = np.concatenate([a, b]) / round_mm
    assert np.abs(q - np.round(q)).max() <= 1e-9
    exact = layout_family(theta_deg=14.0, alpha_deg=27.5, beta_deg=5.0, **ENVELOPE)
    assert np.abs(a - exact.a).max() <= round_mm / 2 + 1e-12
    assert np.abs(b - exact.b).max() <= round_mm / 2 + 1e-12
    # the paper's stroke, around this layout's nominal leg lengths
    g = load_geometry(geo)
    L0 = g.nominal_leg_lengths()
    lo, hi = ov["workspace"]["leg_range_mm"]
    half = (leg_range[1] - leg_range[0]) / 2
    assert lo <= L0.min() - half + 5e-4 and hi >= L0.max() + half - 5e-4
    # the unrounded member has six equal legs; rounding spreads them by at most 2 sqrt(3) round_mm,
    # and the range is wider than the paper's by exactly that spread (both ends rounded to 1e-3 mm)
    assert_allclose(exact.nominal_leg_lengths(), exact.nominal_leg_lengths()[0], rtol=1e-13)
    spread = float(L0.max() - L0.min())
    assert spread <= 2 * math.sqrt(3) * round_mm
    assert (hi - lo) == pytest.approx((leg_range[1] - leg_range[0]) + spread, abs=1.01e-3)


def test_recommended_config_rejects_bad_round_mm(default_cfg):
    row = {"theta_deg": 14.0, "alpha_deg": 27.5, "beta_deg": 5.0}
    for bad in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="round_mm"):
            recommended_config(row, default_cfg["geometry"], bad, [147.1, 172.9])


# ---- 5. the recommended layout of the default config ------------------------------------------


@pytest.fixture(scope="module")
def default_recommendation(default_cfg):
    """The design stage of config/config.yaml, recomputed here (~6 s): sweep, pick, overlay."""
    cfg = default_cfg
    d, g = cfg["design"], cfg["geometry"]
    alphas, betas, thetas = design_grid(d, g["theta_deg"])
    P, R = workspace_sample(cfg["workspace"], int(d["workspace_samples"]), int(d["seed"]))
    sweep = pd.concat(
        [
            sweep_layouts(
                g,
                _k_d(cfg),
                alphas,
                betas,
                th,
                P,
                R,
                float(d["min_joint_spacing_mm"]),
                float(d["balance_tolerance"]),
                d["max_outrigger_misalignment_deg"],
                float(g["theta_deg"]),
            )
            for th in thetas
        ],
        ignore_index=True,
    )
    best = recommend_layout(sweep)
    overlay = recommended_config(best, g, float(d["round_mm"]), cfg["workspace"]["leg_range_mm"])
    return sweep, best, overlay


def test_default_recommendation_is_a_nonsingular_candidate(default_recommendation):
    sweep, best, overlay = default_recommendation
    assert bool(best.candidate) and not bool(best.paper_layout)
    assert best.inverse_condition_min == sweep[sweep.candidate].inverse_condition_min.max()
    g = load_geometry(overlay["geometry"])
    inv = conditioning(g, g.nominal_position, np.eye(3))["inverse_condition_number"]
    assert inv > 1e-3
    # rounding the joints barely moves the conditioning of the unrounded member
    assert inv == pytest.approx(best.inverse_condition_nominal, rel=1e-3)
    paper = load_geometry("paper_table")
    assert inv > 1e3 * conditioning(paper, paper.nominal_position, np.eye(3))["inverse_condition_number"]


def test_default_recommendation_fk_round_trip(default_recommendation, default_cfg, record_property):
    _, _, overlay = default_recommendation
    g = load_geometry(overlay["geometry"])
    ws = default_cfg["workspace"]
    S = sample_poses(
        g,
        50,
        np.random.default_rng(20230309),
        ws["position_box"],
        ws["orientation_bound_deg"],
        overlay["workspace"]["leg_range_mm"],
    )
    L = leg_lengths(g, S.P, S.R)  # IK
    lo, hi = overlay["workspace"]["leg_range_mm"]
    assert np.all((L >= lo) & (L <= hi))
    x_pert, _, _ = perturbed_guesses(S.P, S.R, np.random.default_rng(1), 5.0, 5.0)
    # tol: residual in mm^2; the paper's eps = 1e-4 bounds the pose only to ~1e-6 mm, so a tighter one
    # is asked for to check the pose to 1e-6 mm / 1e-8
    counts = {}
    for guess in ("paper", "perturbed"):
        n_conv = 0
        for i in range(len(L)):
            x0 = None if guess == "paper" else x_pert[i]
            res = forward_kinematics(g, L[i], x0, method="newton_dq", tol=1e-8, max_iter=100)
            if res.converged:
                n_conv += 1
                assert_allclose(res.P, S.P[i], rtol=0, atol=1e-6)
                assert_allclose(res.R, S.R[i], rtol=0, atol=1e-8)
        counts[guess] = n_conv
    record_property("fk_converged", counts)
    print(f"recommended layout FK round trip: {counts} of {len(L)} converged")
    assert counts["perturbed"] == len(L)


# ---- 6. pipeline artefacts of the quick run -------------------------------------------------


@pytest.fixture(scope="module")
def quick_design(quick_run):
    """(results/design of the quick run, the quick run's validated config)."""
    cfg = yaml.safe_load((quick_run / "config" / "config.yaml").read_text(encoding="utf-8"))
    _deep_update(cfg, yaml.safe_load((quick_run / "config" / "quick.yaml").read_text(encoding="utf-8")))
    validate_config(cfg)
    return quick_run / "results" / "design", cfg


def test_quick_sweep_csv_has_one_block_per_theta(quick_design):
    out, cfg = quick_design
    sweep = pd.read_csv(out / "sweep.csv")
    assert list(sweep.columns) == list(SWEEP_COLUMNS)
    alphas, betas, thetas = design_grid(cfg["design"], cfg["geometry"]["theta_deg"])
    block = len(alphas) * len(betas)
    assert len(sweep) == block * len(thetas)
    for k, th in enumerate(thetas):
        part = sweep.iloc[k * block : (k + 1) * block]
        assert_allclose(part.theta_deg, th, rtol=0, atol=1e-12)
        got = sorted(zip(part.alpha_deg.round(9), part.beta_deg.round(9), strict=True))
        assert got == sorted(itertools.product(np.round(alphas, 9), np.round(betas, 9)))
    assert int(sweep.paper_layout.sum()) == 1
    paper = sweep[sweep.paper_layout].iloc[0]
    assert (paper.theta_deg, paper.alpha_deg, paper.beta_deg) == (34.0, 30.0, 30.0)
    assert bool(paper.singular_nominal) and not bool(paper.candidate)
    assert (sweep.candidate == (sweep.feasible & sweep.balanced & ~sweep.singular_nominal)).all()


def test_quick_recommended_yaml_is_the_pick_of_the_sweep(quick_design):
    out, cfg = quick_design
    sweep = pd.read_csv(out / "sweep.csv")
    d = cfg["design"]
    expected = recommended_config(
        recommend_layout(sweep), cfg["geometry"], float(d["round_mm"]), cfg["workspace"]["leg_range_mm"]
    )
    assert yaml.safe_load((out / "recommended.yaml").read_text(encoding="utf-8")) == expected


def test_quick_recommended_yaml_loads_through_isolator_check(quick_design, capsys):
    out, _ = quick_design
    path = out / "recommended.yaml"
    assert cli.main(["check", "--geometry", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["geometry"] == "recommended"
    assert report["nominal_pose_singular"] is False
    assert report["inverse_condition_number"] > 1e-3
    lo, hi = yaml.safe_load(path.read_text(encoding="utf-8"))["workspace"]["leg_range_mm"]
    assert all(lo < v < hi for v in report["nominal_lengths_mm"])


def test_quick_comparison_csv(quick_design):
    out, cfg = quick_design
    comp = pd.read_csv(out / "comparison.csv", dtype=str).set_index("quantity")
    assert list(comp.columns) == ["unit", "paper_table", "paper_family", "recommended"]
    assert comp.loc["singular_nominal", ["paper_table", "paper_family", "recommended"]].tolist() == [
        "True",
        "True",
        "False",
    ]
    # independent route: the recommended column against the geometry file
    rec = load_geometry(yaml.safe_load((out / "recommended.yaml").read_text(encoding="utf-8"))["geometry"])
    inv = conditioning(rec, rec.nominal_position, np.eye(3))["inverse_condition_number"]
    assert float(comp.loc["inverse_condition_nominal", "recommended"]) == pytest.approx(inv, rel=1e-12)
    K = np.diag(cartesian_stiffness(rec, _k_d(cfg), rec.nominal_position, np.eye(3)))
    got = [float(comp.loc[q, "recommended"]) for q in ("K_xx", "K_yy", "K_zz", "K_rxrx", "K_ryry", "K_rzrz")]
    assert_allclose(got, K, rtol=1e-12)


def test_quick_conditioning_map_csv(quick_design):
    out, cfg = quick_design
    cm = pd.read_csv(out / "conditioning_map.csv")
    n = int(cfg["design"]["conditioning_map"]["resolution"])
    assert list(cm.columns) == ["geometry", "plane", "u", "v", "inverse_condition"]
    assert set(cm.geometry) == {"paper_table", "recommended"}
    assert cm.groupby(["geometry", "plane"]).size().to_dict() == {
        (g, p): n * n for g in ("paper_table", "recommended") for p in ("orientation", "position")
    }
    rec = load_geometry(yaml.safe_load((out / "recommended.yaml").read_text(encoding="utf-8"))["geometry"])
    pos = cm[(cm.geometry == "recommended") & (cm.plane == "position")]
    i = len(pos) // 3  # an off-centre grid point
    assert np.hypot(pos.u.iloc[i], pos.v.iloc[i]) > 1.0
    P = np.array([pos.u.iloc[i], pos.v.iloc[i], rec.h])
    ref = conditioning(rec, P, np.eye(3))["inverse_condition_number"]
    assert pos.inverse_condition.iloc[i] == pytest.approx(ref, rel=1e-10)


def test_conditioning_map_and_comparison_functions():
    g = layout_family(*DIMS, 27.5, 5.0, name="member")
    cm = conditioning_map(g, 20.0, 12.0, 5)
    assert len(cm) == 2 * 25
    ori = cm[cm.plane == "orientation"]
    row = ori[(ori.u == 12.0) & (ori.v == -6.0)].iloc[0]
    R = rotation_from_euler([12.0, -6.0, 0.0], degrees=True)
    assert row.inverse_condition == pytest.approx(
        conditioning(g, g.nominal_position, R)["inverse_condition_number"], rel=1e-10
    )
    centre = cm[(cm.plane == "position") & (cm.u == 0) & (cm.v == 0)].inverse_condition.iloc[0]
    assert centre == pytest.approx(
        conditioning(g, g.nominal_position, np.eye(3))["inverse_condition_number"], rel=1e-10
    )
    with pytest.raises(ValueError, match="resolution"):
        conditioning_map(g, 20.0, 12.0, 1)
    P, R = workspace_sample(_default_config()["workspace"], 5, 2)
    comp = layout_comparison({"member": g, "paper_formula": load_geometry("paper_formula")}, 37.0, P, R)
    assert list(comp.columns) == ["quantity", "unit", "member", "paper_formula"]
    m = layout_metrics(g, 37.0, list(zip(P, R, strict=True)))
    tab = comp.set_index("quantity")
    assert tab.loc["inverse_condition_min", "member"] == pytest.approx(m["inverse_condition_min"], rel=1e-14)
    assert tab.loc["K_rzrz", "unit"] == "N mm/rad"
    assert bool(tab.loc["singular_nominal", "paper_formula"]) is True


# ---- 7. job_section ------------------------------------------------------------------------------


def _job(params: dict, inputs: dict | None = None):
    return types.SimpleNamespace(params=types.SimpleNamespace(**copy.deepcopy(params)), input=dict(inputs or {}))


def _recommended_overlay(default_cfg) -> dict:
    return recommended_config(
        {"theta_deg": 14.0, "alpha_deg": 27.5, "beta_deg": 5.0},
        default_cfg["geometry"],
        0.01,
        default_cfg["workspace"]["leg_range_mm"],
    )


def test_job_section_without_geometry_input_returns_the_params(default_cfg):
    params = {"geometry": default_cfg["geometry"], "workspace": default_cfg["workspace"]}
    job = _job(params, {"registry": "config/claims.yaml"})
    assert job_section(job, "geometry") == default_cfg["geometry"]
    assert job_section(job, "workspace") == default_cfg["workspace"]
    assert job_section(job, "stiffness") == {}  # a section the job does not have


def test_job_section_reads_the_geometry_file(default_cfg, tmp_path):
    overlay = _recommended_overlay(default_cfg)
    path = tmp_path / "recommended.yaml"
    path.write_text("# header\n" + yaml.safe_dump(overlay, sort_keys=False, default_flow_style=None), encoding="utf-8")
    params = {
        "geometry": default_cfg["geometry"],
        "workspace": default_cfg["workspace"],
        "stiffness": default_cfg["stiffness"],
    }
    job = _job(params, {"geometry": str(path), "registry": "config/claims.yaml"})
    geo = job_section(job, "geometry")
    assert geo == overlay["geometry"]  # the file's, not the run's paper_table
    assert load_geometry(geo).name == "recommended"
    ws = job_section(job, "workspace")
    assert ws["leg_range_mm"] == overlay["workspace"]["leg_range_mm"]
    assert {k: v for k, v in ws.items() if k != "leg_range_mm"} == {
        k: v for k, v in default_cfg["workspace"].items() if k != "leg_range_mm"
    }
    assert job.params.workspace["leg_range_mm"] == default_cfg["workspace"]["leg_range_mm"]  # params untouched
    assert job_section(job, "stiffness") == default_cfg["stiffness"]  # not in the file
    # defaults of the schema are filled for keys the file leaves out
    bare = tmp_path / "bare.yaml"
    bare.write_text(
        yaml.safe_dump({"geometry": {"variant": "custom", "joints": overlay["geometry"]["joints"]}}), encoding="utf-8"
    )
    geo = job_section(_job(params, {"geometry": str(bare)}), "geometry")
    assert (geo["h"], geo["u"], geo["d"], geo["s"], geo["theta_deg"]) == (100, 77, 225, 9, 34)
    assert geo["joints"] == overlay["geometry"]["joints"]


def test_job_section_rejects_bad_geometry_files(default_cfg, tmp_path):
    params = {"geometry": default_cfg["geometry"], "workspace": default_cfg["workspace"]}
    no_geometry = tmp_path / "no_geometry.yaml"
    no_geometry.write_text(yaml.safe_dump({"workspace": {"leg_range_mm": [150.0, 175.0]}}), encoding="utf-8")
    for section in ("geometry", "workspace"):
        with pytest.raises(ConfigError) as err:
            job_section(_job(params, {"geometry": str(no_geometry)}), section)
        msg = str(err.value)
        assert str(no_geometry) in msg and "geometry" in msg and "\n" not in msg
    bad = tmp_path / "bad.yaml"
    overlay = _recommended_overlay(default_cfg)
    overlay["geometry"]["h"] = -100
    bad.write_text(yaml.safe_dump(overlay), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        job_section(_job(params, {"geometry": str(bad)}), "geometry")
    assert str(bad) in str(err.value) and "geometry.h" in str(err.value) and "\n" not in str(err.value)
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError, match="missing.yaml"):
        job_section(_job(params, {"geometry": str(missing)}), "geometry")


# ---- 8. geometry_spec -------------------------------------------------------------------------


def test_geometry_spec(default_cfg):
    paper = dict(default_cfg["geometry"])
    before = copy.deepcopy(paper)
    assert geometry_spec("paper_table", paper) == dict(before, variant="paper_table")
    assert geometry_spec("paper_formula", paper) == dict(before, variant="paper_formula")
    assert paper == before  # not mutated
    assert geometry_spec("control", paper) == {"variant": "control"}
    rec = _recommended_overlay(default_cfg)["geometry"]
    assert geometry_spec("recommended", rec) == rec
    assert geometry_spec("custom", rec) == rec
    eg = exact_geometry(geometry_spec("recommended", rec))
    assert_allclose(eg.numeric.a, np.array(rec["joints"]["a"]), rtol=0, atol=1e-12)
    assert_allclose(eg.numeric.b, np.array(rec["joints"]["b"]), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="'hexagon'"):
        geometry_spec("hexagon", paper)
    with pytest.raises(ValueError, match="'recommended'"):
        geometry_spec("recommended", paper)  # a name of a custom geometry that is not configured
    with pytest.raises(ValueError, match="'other'"):
        geometry_spec("other", rec)


# ---- 9. config validation of the design section -------------------------------------------------

BAD_DESIGN = [
    ("alpha_deg", {"start": 40, "stop": 20, "num": 5}, "design.alpha_deg"),
    ("beta_deg", {"start": 20, "stop": 20, "num": 3}, "design.beta_deg"),
    ("alpha_deg", {"start": 0, "stop": 61, "num": 5}, "design.alpha_deg.stop"),
    ("beta_deg", {"start": 0, "stop": 60, "num": 0}, "design.beta_deg.num"),
    ("alpha_deg", {"start": 0, "stop": 60}, "design.alpha_deg: 'num' is a required property"),
    ("alpha_deg", {"start": 0, "stop": math.nan, "num": 3}, "design.alpha_deg.stop"),
    ("balance_tolerance", 0, "design.balance_tolerance"),
    ("theta_deg", [95], "design.theta_deg[0]"),
    ("theta_deg", [0], "design.theta_deg[0]"),
    ("theta_deg", [], "design.theta_deg"),
    ("theta_deg", [14, 14], "design.theta_deg"),
    ("theta_deg", 34, "design.theta_deg"),
    ("workspace_samples", 0, "design.workspace_samples"),
    ("workspace_samples", 2.5, "design.workspace_samples"),
    ("round_mm", 0, "design.round_mm"),
    ("min_joint_spacing_mm", -1, "design.min_joint_spacing_mm"),
    ("max_outrigger_misalignment_deg", -1, "design.max_outrigger_misalignment_deg"),
    ("conditioning_map", {"resolution": 1}, "design.conditioning_map.resolution"),
    ("conditioning_map", {"orientation_deg": 90}, "design.conditioning_map.orientation_deg"),
    ("timing", {"n_chunks": 0}, "design.timing.n_chunks"),
    ("colour", "red", "design: unknown key(s) 'colour'"),
]


@pytest.mark.parametrize("key,value,expected", BAD_DESIGN, ids=[f"{k}={v!r}"[:40] for k, v, _ in BAD_DESIGN])
def test_bad_design_config_names_the_key(key, value, expected):
    cfg = _default_config()
    cfg["design"][key] = value
    with pytest.raises(ConfigError) as err:
        validate_config(cfg, SCHEMA)
    msg = str(err.value)
    assert expected in msg
    assert "\n" not in msg


def test_design_section_defaults_and_valid_edge_values():
    cfg = _default_config()
    del cfg["design"]
    validate_config(cfg)
    assert cfg["design"]["balance_tolerance"] == 0.1 and cfg["design"]["max_outrigger_misalignment_deg"] is None
    assert cfg["design"]["alpha_deg"] == {"start": 0, "stop": 60, "num": 25}
    ok = _default_config()
    ok["design"]["beta_deg"] = {"start": 20, "stop": 20, "num": 1}  # a single value is allowed
    ok["design"]["max_outrigger_misalignment_deg"] = 5
    validate_config(ok)

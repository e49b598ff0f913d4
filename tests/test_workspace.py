"""Tests of isolator.workspace: THE pose sampler (draw_poses) keeps the random streams of the three samplers
it replaces (timing study, design study, singularity conditioning), compared with literal copies of the old code."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from isolator.design import workspace_sample
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler, rotation_from_quaternion
from isolator.workspace import chunk_rng, draw_poses, quaternion_from_rotvec_deg, sample_poses

BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
WS = {"position_box": BOX, "orientation_bound_deg": 12}


def _old_sample_poses(g, n, rng, box_map, bound, lo=147.1, hi=172.9, batch=4096):
    """Literal copy of workspace.sample_poses before issue 13 (rejection loop, inline line-Jacobian cond)."""
    box = np.array([box_map[k] for k in ("x", "y", "z")], dtype=float)
    Ps, Es, Ls = [], [], []
    kept = drawn = 0
    while kept < n:
        P = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((batch, 3))
        E = bound * (2.0 * rng.random((batch, 3)) - 1.0)
        L = leg_lengths(g, P, rotation_from_euler(E, degrees=True))
        ok = np.all((L >= lo) & (L <= hi), axis=1)
        drawn += batch
        Ps.append(P[ok])
        Es.append(E[ok])
        Ls.append(L[ok])
        kept += int(ok.sum())
    P, E, L = (np.concatenate(a)[:n] for a in (Ps, Es, Ls))
    R = rotation_from_euler(E, degrees=True)
    x = dual_quaternion_from_pose(P, R)
    Q, _ = quadratic_system(g, L[0])
    v = P[:, None, :] + np.einsum("njk,ik->nij", R, g.a) - g.b
    e = v / np.linalg.norm(v, axis=-1, keepdims=True)
    Jl = np.concatenate([e, np.cross(np.einsum("njk,ik->nij", R, g.a), e)], axis=-1)
    return P, E, R, x, L, np.linalg.cond(jacobian(Q, x)), np.linalg.cond(Jl), drawn


def test_sample_poses_keeps_its_stream(paper_geometry):
    new = sample_poses(paper_geometry, 300, chunk_rng(11, 3, 20), BOX, 12, batch=256)
    old = _old_sample_poses(paper_geometry, 300, chunk_rng(11, 3, 20), BOX, 12, batch=256)
    for got, want in zip((new.P, new.euler_deg, new.R, new.x, new.lengths, new.cond_dq, new.cond_line), old[:7], strict=True):
        assert np.array_equal(got, want)
    assert new.n_drawn == old[7] and len(new) == 300


def test_design_workspace_sample_keeps_its_stream():
    rng = np.random.default_rng(20230309)  # literal copy of design.workspace_sample before issue 13
    box = np.array([BOX[k] for k in ("x", "y", "z")], dtype=float)
    P = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((50, 3))
    E = 12.0 * (2.0 * rng.random((50, 3)) - 1.0)
    P2, R2 = workspace_sample(WS, 50, 20230309)
    assert np.array_equal(P2, P) and np.array_equal(R2, rotation_from_euler(E, degrees=True))


def test_rotation_vector_option_keeps_the_singularity_stream():
    rng = np.random.default_rng(5)  # literal copy of singularity.conditioning_table's draws before issue 13
    dP = rng.uniform(-10.0, 10.0, size=(100, 3))
    phi = rng.uniform(-10.0, 10.0, size=(100, 3))
    d = draw_poses(np.random.default_rng(5), 100, {k: [-10.0, 10.0] for k in "xyz"}, 10.0, orientation="rotation_vector")
    assert np.array_equal(d.P, dP) and np.array_equal(d.angles_deg, phi)
    assert np.array_equal(d.R, rotation_from_quaternion(quaternion_from_rotvec_deg(phi)))
    assert d.lengths is None and d.n_drawn == 100


def test_leg_filter_with_rotation_vectors(paper_geometry):
    d = draw_poses(np.random.default_rng(1), 50, BOX, 10.0, orientation="rotation_vector", geometry=paper_geometry,
                   leg_range=(150.0, 170.0), batch=64)
    assert d.P.shape == (50, 3) and d.n_drawn % 64 == 0 and d.n_drawn >= 50
    L = leg_lengths(paper_geometry, d.P, d.R)
    assert np.array_equal(L, d.lengths)
    assert np.all((L >= 150.0) & (L <= 170.0))
    assert np.all(np.abs(d.angles_deg) <= 10.0)


def test_quaternion_from_rotvec_deg():
    q = quaternion_from_rotvec_deg([[0.0, 0.0, 90.0], [0.0, 0.0, 0.0]])
    assert_allclose(q[0], [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)], rtol=0, atol=1e-15)
    assert_allclose(q[1], [0.0, 0.0, 0.0, 1.0], rtol=0, atol=0)
    assert_allclose(rotation_from_quaternion(q[0]), rotation_from_euler([0, 0, 90], degrees=True), atol=1e-15)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"orientation": "quaternion"}, "orientation must be one of euler, rotation_vector"),
        ({"orientation_bound_deg": 95.0}, "orientation_bound_deg must be in"),
        ({"n": 0}, "n must be a positive integer"),
        ({"position_box": {"x": [1, 0], "y": [0, 1], "z": [0, 1]}}, "position_box"),
    ],
)
def test_draw_poses_rejects_bad_options(kwargs, match):
    args = {"n": 5, "position_box": BOX, "orientation_bound_deg": 10.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        draw_poses(np.random.default_rng(0), args.pop("n"), args.pop("position_box"), args.pop("orientation_bound_deg"), **args)
    # a rotation-vector cube may reach 180 degrees
    assert draw_poses(np.random.default_rng(0), 3, BOX, 120.0, orientation="rotation_vector").R.shape == (3, 3, 3)


def test_fibonacci_directions_unit_spread_and_as_the_margins_had_them():
    import math

    from isolator.workspace import fibonacci_directions

    U = fibonacci_directions(500)
    np.testing.assert_allclose(np.linalg.norm(U, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(U.mean(axis=0), 0.0, atol=2e-3)  # evenly spread: no preferred direction
    k = np.arange(60) + 0.5  # the formula the singular margins used before it had one home
    z = 1 - 2 * k / 60
    old = np.column_stack([np.sqrt(1 - z * z) * np.cos(math.pi * (3 - math.sqrt(5)) * k),
                           np.sqrt(1 - z * z) * np.sin(math.pi * (3 - math.sqrt(5)) * k), z])
    assert np.array_equal(fibonacci_directions(60), old)

"""Parameterised joint layouts (geometry.layout_family) and design metrics (design.layout_metrics)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from isolator import cli
from isolator.design import SINGULAR_INVERSE_CONDITION, conditioning, layout_metrics
from isolator.geometry import FAMILY_AXES_DEG, layout_family, load_geometry, paper_family_parameters
from isolator.kinematics import leg_lengths
from isolator.quaternion import rotation_from_euler
from isolator.stiffness import cartesian_stiffness, stiffness_ratios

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

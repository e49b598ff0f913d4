"""isolator.reach: certified volumes against closed forms, scaling, monotonicity, the Lipschitz bound, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isolator.geometry import Geometry, load_geometry
from isolator.kinematics import leg_lengths
from isolator.quaternion import rotation_from_euler, rotation_from_quaternion
from isolator.reach import (
    box_shell_class,
    covering_radius_deg,
    fibonacci_axes,
    orientation_capability,
    orientation_volume,
    position_volume,
    regular_component,
    rotations_deg,
    subdivide,
)

STROKE = (147.1, 172.9)
FAST = {"rel_gap": 0.15, "max_cells": 60000}


def shell_volume(centres, r_in, r_out, **kw):
    c = np.asarray(centres, float)
    box = np.stack([c.min(0) - r_out, c.max(0) + r_out], axis=1)

    def contains(P):
        d = np.linalg.norm(P[:, None] - c[None], axis=-1)
        return np.all((d >= r_in) & (d <= r_out), axis=1)

    return subdivide(lambda lo, hi: box_shell_class(lo, hi, c, r_in, r_out), contains, box, **kw)


def test_single_shell_closed_form():
    r, R = 3.0, 5.0
    v = shell_volume([[1.0, -2.0, 0.5]], r, R, rel_gap=0.02, max_depth=12, max_cells=2_000_000)
    exact = 4.0 / 3.0 * math.pi * (R**3 - r**3)
    assert v.lower <= exact <= v.upper
    assert (v.upper - v.lower) <= 0.07 * v.upper
    assert v.volume == pytest.approx(exact, rel=2e-3)


def test_two_concentric_shells_are_their_intersection():
    # shells [2, 5] and [3, 6] about one centre: the intersection is the shell [3, 5]
    c = np.zeros((1, 3))

    def cls(lo, hi):
        return np.minimum(box_shell_class(lo, hi, c, 2.0, 5.0), box_shell_class(lo, hi, c, 3.0, 6.0))

    def contains(P):
        d = np.linalg.norm(P, axis=1)
        return (d >= 3.0) & (d <= 5.0)

    v = subdivide(cls, contains, [[-6, 6]] * 3, rel_gap=0.03, max_depth=12, max_cells=2_000_000)
    exact = 4.0 / 3.0 * math.pi * (5.0**3 - 3.0**3)
    assert v.lower <= exact <= v.upper
    assert v.volume == pytest.approx(exact, rel=3e-3)


@settings(max_examples=25, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(0.1, 2.0), st.floats(0.05, 3.0))
def test_box_class_is_certified(x, y, z, half, r_gap):
    """A box classified inside/outside has all its sampled points inside/outside the shell."""
    lo = np.array([[x - half, y - half, z - half]])
    hi = lo + 2 * half
    r_in, r_out = 2.0, 2.0 + r_gap
    cls = int(box_shell_class(lo, hi, np.zeros((1, 3)), r_in, r_out)[0])
    pts = lo + (hi - lo) * np.random.default_rng(0).random((400, 3))
    pts = np.vstack([pts, lo + (hi - lo) * np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])])
    d = np.linalg.norm(pts, axis=1)
    inside = (d >= r_in) & (d <= r_out)
    if cls == 1:
        assert inside.all()
    if cls == -1:
        assert not inside.any()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-60, 60), min_size=3, max_size=3), st.lists(st.floats(-60, 60), min_size=3, max_size=3))
def test_rotation_distance_below_rotation_vector_distance(p1, p2):
    """The Lipschitz bound of the orientation test: angle(R(phi1)^T R(phi2)) <= |phi1 - phi2|."""
    R1, R2 = rotations_deg(np.array(p1)), rotations_deg(np.array(p2))
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    angle = math.degrees(math.acos(max(-1.0, min(1.0, c))))
    assert angle <= np.linalg.norm(np.subtract(p1, p2)) + 1e-5  # acos resolution near 0


def test_scaled_layout_scales_volumes_by_k_cubed():
    g = load_geometry("paper_table")
    k = 1.5
    gk = Geometry("scaled", g.a * k, g.b * k, h=g.h * k)
    R = rotation_from_euler(np.radians([8.0, -5.0, 10.0]))
    v1 = position_volume(g, R, STROKE, rel_gap=0.05, max_cells=1_000_000)
    vk = position_volume(gk, R, tuple(k * s for s in STROKE), rel_gap=0.05, max_cells=1_000_000)
    # same subdivision on a scaled root box: the cell counts agree and the volumes scale exactly
    np.testing.assert_array_equal(v1.n_inside, vk.n_inside)
    np.testing.assert_allclose(
        [vk.lower, vk.upper, vk.volume], np.array([v1.lower, v1.upper, v1.volume]) * k**3, rtol=1e-9
    )
    # rotation-vector volume and capability are scale-free (angles)
    o1 = orientation_volume(g, g.nominal_position, STROKE, **FAST)
    ok = orientation_volume(gk, gk.nominal_position, tuple(k * s for s in STROKE), **FAST)
    assert ok.volume == pytest.approx(o1.volume, rel=1e-6)
    c1 = orientation_capability(g, g.nominal_position, STROKE, n_axes=100, step_deg=1.0, max_deg=30, bisections=10)
    ck = orientation_capability(gk, gk.nominal_position, tuple(k * s for s in STROKE), n_axes=100, step_deg=1.0,
                                max_deg=30, bisections=10)  # fmt: skip
    assert ck.capability_deg == pytest.approx(c1.capability_deg, abs=1e-9)


def test_capability_monotone_in_stroke():
    g = load_geometry("paper_table")
    caps = [
        orientation_capability(
            g, g.nominal_position, (160.6 - w, 160.6 + w), n_axes=200, step_deg=0.5, max_deg=40, bisections=10
        )
        for w in (3.0, 6.0, 12.9)
    ]
    vals = [c.capability_deg for c in caps]
    assert vals[0] < vals[1] < vals[2]
    assert all(c.capability_low_deg <= c.capability_deg for c in caps)


def test_capability_bounds_against_independent_check():
    """Below the certified lower bound every random rotation is reachable; at the upper bound's axis it is not."""
    g = load_geometry("paper_table")
    c = orientation_capability(g, g.nominal_position, STROKE, n_axes=300, step_deg=0.5, max_deg=40, bisections=20)
    rng = np.random.default_rng(7)
    q = rng.normal(size=(5000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    ang = 2 * np.degrees(np.arccos(np.abs(q[:, 3])))
    phi = (q[:, :3] / np.linalg.norm(q[:, :3], axis=1, keepdims=True)) * (
        c.capability_low_deg * rng.random((5000, 1)) ** (1 / 3)
    )
    L = leg_lengths(g, g.nominal_position, rotations_deg(phi))
    assert np.all((L >= STROKE[0]) & (L <= STROKE[1]))
    assert ang.size == 5000
    i = int(np.argmin(c.reach_deg))
    L = leg_lengths(g, g.nominal_position, rotations_deg(c.axes[i] * (c.capability_deg + 1e-6)))
    assert not np.all((L >= STROKE[0]) & (L <= STROKE[1]))
    assert c.axes_resolution_deg == pytest.approx(covering_radius_deg(fibonacci_axes(300)))


def test_table_origin_singular_and_regular_component_empty():
    g = load_geometry("paper_table")
    c = orientation_capability(g, g.nominal_position, STROKE, n_axes=100, step_deg=1.0, max_deg=30, bisections=5)
    assert c.nominal_inverse_condition < 1e-9 and c.singular_free_deg == 0.0
    comp, share = regular_component(
        np.ones((3, 3, 3), bool), np.full((3, 3, 3), 0.1), np.ones((3, 3, 3)), (1, 1, 1), 0.0, 1
    )
    assert share == 0.0 and not comp.any()
    # a sign change splits a grid: the seed's half only
    sign = np.ones((4, 1, 1))
    sign[2:] = -1
    comp, share = regular_component(np.ones((4, 1, 1), bool), np.full((4, 1, 1), 0.1), sign, (0, 0, 0), 0.1, 1)
    assert share == pytest.approx(0.5) and comp[:2].all()


def test_deterministic_bit_for_bit():
    g = load_geometry("paper_table")
    R = rotation_from_quaternion(np.array([0.05, -0.02, 0.03, 1.0]) / np.linalg.norm([0.05, -0.02, 0.03, 1.0]))
    a = position_volume(g, R, STROKE, rel_gap=0.2, max_cells=50000)
    b = position_volume(g, R, STROKE, rel_gap=0.2, max_cells=50000)
    assert (a.volume, a.lower, a.upper) == (b.volume, b.lower, b.upper)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda g: position_volume(g, np.eye(3), (170.0, 150.0)), "leg_range"),
        (lambda g: position_volume(g, np.eye(3), (1.0, 2.0)), "do not intersect"),
        (lambda g: orientation_volume(g, [0, 0, np.nan], STROKE), "P contains NaN"),
        (lambda g: orientation_capability(g, g.nominal_position, STROKE, n_axes=2), "n_axes"),
        (lambda g: orientation_capability(g, g.nominal_position, STROKE, step_deg=0), "step_deg"),
        (lambda g: position_volume(g, np.eye(3), STROKE, rel_gap=1.5), "rel_gap"),
        (lambda g: position_volume("paper_table", np.eye(3), STROKE), "Geometry"),
    ],
)
def test_bad_input_one_line(call, match):
    # a geometry that is not a parsed Geometry is a TypeError (isolator.geometry.check_geometry), the rest ValueError
    with pytest.raises(TypeError if match == "Geometry" else ValueError, match=match) as exc:
        call(load_geometry("paper_table"))
    assert "\n" not in str(exc.value)

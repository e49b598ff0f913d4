"""Tests of isolator.singular.surface: grids, marching cubes, the sampled Fig. 12 locus."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from isolator.singular.locus import (
    compile_grid_evaluator,
    evaluate_polynomial,
    polynomial_from_json,
    polynomial_to_json,
    position_locus,
)
from isolator.singular.surface import extract_surface, grid_axes, sample_surface

BOX = {"x": [-150, 150], "y": [-150, 150], "z": [0, 250]}


def test_marching_cubes_recovers_sphere():
    # x^2 + y^2 + z^2 - 0.6^2
    e = np.array([[2, 0, 0], [0, 2, 0], [0, 0, 2], [0, 0, 0]])
    c = np.array([1.0, 1.0, 1.0, -0.36])
    axes = grid_axes({"x": [-1, 1], "y": [-1, 1], "z": [-1, 1]}, 41)
    f = compile_grid_evaluator(e, c, "position")
    vals = f(*axes)
    X = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    assert_allclose(vals, evaluate_polynomial(e, c, X), rtol=1e-12, atol=1e-12)
    verts, faces, status = extract_surface(vals, axes)
    assert status == "surface" and len(faces) > 100
    assert_allclose(np.linalg.norm(verts, axis=1), 0.6, atol=0.01)
    _, _, status = extract_surface(vals + 10.0, axes)
    assert status == "no_real_zero_in_box"


def test_fig12_case_end_to_end_low_resolution(table, table_position):
    js = polynomial_to_json(table_position, table)
    res = sample_surface(js, table.numeric, BOX, 24, "position", 40, 0)
    assert res["check_max_rel_error"] < 1e-9
    assert res["status"] in ("surface", "no_real_zero_in_box")
    if res["status"] == "surface":
        e, c = polynomial_from_json(js)
        v = evaluate_polynomial(e, c, res["vertices"])
        grid = np.stack(np.meshgrid(*grid_axes(BOX, 24), indexing="ij"), -1).reshape(-1, 3)
        assert np.max(np.abs(v)) < 0.05 * np.max(np.abs(evaluate_polynomial(e, c, grid)))
    zero = polynomial_to_json(position_locus(table, (0, 0, 0, 1), "fig12a"), table)
    assert sample_surface(zero, table.numeric, {"x": [-1, 1], "y": [-1, 1], "z": [0, 2]}, 8, "position")["status"] == "identically_zero"


def test_grid_axes_rejects_a_coarse_grid():
    with pytest.raises(ValueError, match="resolution"):
        grid_axes(BOX, 1)
    assert [len(a) for a in grid_axes(BOX, 5)] == [5, 5, 5]

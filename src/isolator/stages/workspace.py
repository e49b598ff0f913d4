r"""The workspace stage (issue 17): how far the isolator can move under the leg stroke, and how much is regular.

One shard per (geometry, kind) (:func:`run`), :data:`isolator.reach.KINDS`:

``constant_orientation``
    At the orientations zero, the test pose's and the initial guess's (Euler angles of Eq. 17, Sec. 4.3):
    certified volume of the positions with every leg in the stroke (:func:`isolator.reach.position_volume`,
    mm^3), its bounding box and height range, and on a grid the share of it in the singularity-free
    component of the pose's position (``position_mm``: the nominal ``(0, 0, h)`` for zero, the test pose's
    and the initial guess's positions for theirs).
``orientation``
    At the nominal position and the test pose's: volume of the reachable rotation vectors
    (:func:`isolator.reach.orientation_volume`, deg^3) and the share in the singularity-free component
    of the orientation origin (``orientation_deg`` 0 0 0, the paper's statement is about it).
``orientation_capability``
    At the same positions: ``psi*`` and its certified lower bound, the axes' resolution, and the
    singularity-free capability (:func:`isolator.reach.orientation_capability`).

:func:`run_merge` concatenates the shards into ``results/workspace/summary.csv`` (:data:`SUMMARY_COLUMNS`
first) and :func:`origin_findings` states what they say about the paper's orientation origin (Sec. 6,
Conclusion 3; claim Y4 is decided by the singularity stage, this is a finding beside it).

References
----------
Zheng et al. (2023), Sec. 4.1, Sec. 4.3, Sec. 6, Conclusion 3; Eqs. 17, 46, 47.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..checks import check_choice, check_keys
from ..geometry import PAPER_DIMENSIONS, Geometry, load_geometry
from ..kinematics import SINGULAR_INVERSE_CONDITION
from ..quaternion import rotation_from_euler
from ..reach import (
    KINDS,
    SectionGrid,
    check_leg_range,
    orientation_capability,
    orientation_volume,
    position_volume,
    regular_component,
    section_grid,
)

__all__ = [
    "SUMMARY_COLUMNS",
    "EXTRA_COLUMNS",
    "REACH_KEYS",
    "stage_geometry",
    "run",
    "run_merge",
    "origin_findings",
    "vec_text",
]

#: The summary's required columns (issue 17), in order; :data:`EXTRA_COLUMNS` follow.
SUMMARY_COLUMNS = [
    "geometry",
    "kind",
    "orientation_deg",
    "position_mm",
    "volume_mm3",
    "ci_low_mm3",
    "ci_high_mm3",
    "volume_deg3",
    "capability_deg",
    "singular_free_share",
]
#: Further columns: case label, certified bounds in deg^3 and on psi*, the singularity-free capability, the axes'
#: covering radius, the bounding box (mm, constant orientation; it contains the workspace), whether the workspace
#: reaches the base plane (then it is cut there), the grid's node spacing (the scan step for the capability), the
#: inverse condition number at the pose that seeds the singularity-free component, the stroke.
EXTRA_COLUMNS = [
    "case",
    "ci_low_deg3",
    "ci_high_deg3",
    "capability_low_deg",
    "singular_free_capability_deg",
    "axes_resolution_deg",
    "x_min_mm",
    "x_max_mm",
    "y_min_mm",
    "y_max_mm",
    "z_min_mm",
    "z_max_mm",
    "floor_reached",
    "grid_step",
    "nominal_inverse_condition",
    "leg_min_mm",
    "leg_max_mm",
]
#: Keys of the ``reach:`` config section.
REACH_KEYS = ("position", "orientation", "capability", "grid_resolution")


def vec_text(v: Sequence[float]) -> str:
    """``"8 -5 10"``: a 3-vector as it appears in the summary's orientation_deg / position_mm columns."""
    return " ".join(f"{float(x):g}" for x in v)


def stage_geometry(name: str, geometry_cfg: Mapping[str, Any]) -> Geometry:
    """The Geometry of a workspace-stage geometry name, built once.

    ``paper_table`` and ``paper_formula`` take the dimensions of ``geometry_cfg``; any other name must be
    the ``name`` of ``geometry_cfg`` itself, a ``custom`` variant (the recommended layout's file, or a
    custom geometry of the config).

    Raises
    ------
    ValueError
        Any other name (one line).
    """
    if name in ("paper_table", "paper_formula"):
        dims = {k: geometry_cfg[k] for k in PAPER_DIMENSIONS if k in geometry_cfg}
        return load_geometry({"variant": name, **dims})
    if geometry_cfg.get("variant") == "custom" and name == geometry_cfg.get("name", "custom"):
        return load_geometry(dict(geometry_cfg))
    raise ValueError(
        f"workspace geometry {name!r}: expected paper_table, paper_formula or the name of the configured custom "
        f"geometry ({geometry_cfg.get('name', 'custom')!r})"
    )


def _empty_row(name: str, kind: str, case: str, leg: tuple[float, float]) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(SUMMARY_COLUMNS + EXTRA_COLUMNS, np.nan)
    row.update(
        geometry=name, kind=kind, case=case, orientation_deg="", position_mm="", leg_min_mm=leg[0], leg_max_mm=leg[1]
    )
    return row


def _component(grid: SectionGrid) -> tuple[np.ndarray, float]:
    """The singularity-free component of a grid's nominal node and its share (:func:`isolator.reach.regular_component`)."""
    return regular_component(grid.reachable, grid.inverse_condition, grid.det_sign, grid.nominal,
                             grid.nominal_inverse_condition, grid.nominal_sign)  # fmt: skip


def _grid_arrays(prefix: str, grid: SectionGrid, comp: np.ndarray, vol: Any) -> dict[str, np.ndarray]:
    return {
        f"{prefix}_x": grid.axes[0], f"{prefix}_y": grid.axes[1], f"{prefix}_z": grid.axes[2],
        f"{prefix}_reachable": grid.reachable, f"{prefix}_inverse_condition": grid.inverse_condition,
        f"{prefix}_det_sign": grid.det_sign, f"{prefix}_component": comp, f"{prefix}_seed": grid.nominal,
        f"{prefix}_nominal": np.array([grid.nominal_inverse_condition, grid.nominal_sign]),
        f"{prefix}_n_inside": vol.n_inside, f"{prefix}_n_undecided": vol.n_undecided,
        f"{prefix}_cell_volume": vol.cell_volume, f"{prefix}_n_centre_in": np.array(vol.n_centre_in),
        f"{prefix}_outer_box": vol.outer_box,
    }  # fmt: skip


def run(
    kind: str,
    name: str,
    geometry_cfg: Mapping[str, Any],
    workspace_cfg: Mapping[str, Any],
    reach_cfg: Mapping[str, Any],
    test_pose: Mapping[str, Sequence[float]],
    initial_guess: Mapping[str, Sequence[float]],
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """One shard: the rows of ``kind`` for geometry ``name`` and the arrays behind them (grids, scans).

    Parameters
    ----------
    kind : {"constant_orientation", "orientation", "orientation_capability"}
    name : str
        Geometry name (:func:`stage_geometry`).
    geometry_cfg, workspace_cfg, reach_cfg : mapping
        The ``geometry:``, ``workspace:`` (``leg_range_mm``) and ``reach:`` sections (after
        :func:`isolator.stages.common.job_section`, so the recommended layout's file overrides them).
    test_pose, initial_guess : mapping
        ``{P, euler_deg}`` of Sec. 4.3 (``config["poses"]``).

    Returns
    -------
    rows : DataFrame
        :data:`SUMMARY_COLUMNS` + :data:`EXTRA_COLUMNS`, one row per case.
    arrays : dict of ndarray
        For the ``.npz``: per case ``<case>_*`` (grid axes, reachable, inverse_condition, det_sign, component,
        seed, subdivision counts) or, for the capability, ``<case>_axes``, ``<case>_reach_deg``, ...

    Raises
    ------
    ValueError
        Unknown kind, geometry name or ``reach:`` key, or a bad stroke (one line).

    References
    ----------
    Zheng et al. (2023), Eqs. 17 (the orientations' Euler angles), 46 (leg lengths), 47 (singularity).
    """
    check_choice(kind, "kind", KINDS)
    check_keys(reach_cfg, REACH_KEYS, "reach")
    g = stage_geometry(name, geometry_cfg)
    leg = check_leg_range(workspace_cfg["leg_range_mm"])
    n = int(reach_cfg["grid_resolution"]) | 1  # odd: the orientation origin is a node
    rows, arrays = [], {}
    if kind == "constant_orientation":
        cases = {
            "zero": ([0.0, 0.0, 0.0], g.nominal_position.tolist()),
            "test_pose": (test_pose["euler_deg"], test_pose["P"]),
            "initial_guess": (initial_guess["euler_deg"], initial_guess["P"]),
        }
        for case, (eul, seed) in cases.items():
            R = rotation_from_euler(np.asarray(eul, dtype=float), degrees=True)
            vol = position_volume(g, R, leg, **reach_cfg["position"])
            seed_P = np.asarray(seed, dtype=float)
            # no reachable cell at this orientation (outer box NaN): sample a small box about the seed, all of
            # it unreachable, so that the section arrays exist and the share is 0
            section_box = vol.outer_box if np.isfinite(vol.outer_box).all() else seed_P[:, None] + [[-1.0, 1.0]]
            grid = section_grid(g, "constant_orientation", R, leg, section_box, n, seed_P)
            comp, share = _component(grid)
            row = _empty_row(name, kind, case, leg)
            box = vol.outer_box
            row.update(
                orientation_deg=vec_text(eul),
                position_mm=vec_text(seed),
                volume_mm3=vol.volume,
                ci_low_mm3=vol.lower,
                ci_high_mm3=vol.upper,
                floor_reached=vol.floor_reached,
                singular_free_share=share,
                grid_step=float(np.prod([a[1] - a[0] for a in grid.axes]) ** (1 / 3)),
                nominal_inverse_condition=grid.nominal_inverse_condition,
                **{f"{ax}_{e}_mm": box[i, j] for i, ax in enumerate("xyz") for j, e in enumerate(("min", "max"))},
            )
            rows.append(row)
            arrays.update(_grid_arrays(case, grid, comp, vol))
            arrays[f"{case}_euler_deg"] = np.asarray(eul, dtype=float)
    else:
        cases = {"nominal": g.nominal_position.tolist(), "test_pose": list(test_pose["P"])}
        for case, P in cases.items():
            row = _empty_row(name, kind, case, leg)
            row.update(position_mm=vec_text(P), orientation_deg="0 0 0")
            if kind == "orientation":
                vol = orientation_volume(g, P, leg, **reach_cfg["orientation"])
                half = float(np.nanmax(np.abs(vol.outer_box))) if np.isfinite(vol.outer_box).all() else 1.0
                box = np.array([[-half, half]] * 3)
                grid = section_grid(g, "orientation", P, leg, box, n, np.zeros(3))
                comp, share = _component(grid)
                row.update(
                    volume_deg3=vol.volume,
                    ci_low_deg3=vol.lower,
                    ci_high_deg3=vol.upper,
                    singular_free_share=share,
                    grid_step=float(grid.axes[0][1] - grid.axes[0][0]),
                    nominal_inverse_condition=grid.nominal_inverse_condition,
                )
                arrays.update(_grid_arrays(case, grid, comp, vol))
            else:
                cap = orientation_capability(g, P, leg, **reach_cfg["capability"])
                row.update(
                    capability_deg=cap.capability_deg,
                    capability_low_deg=cap.capability_low_deg,
                    singular_free_capability_deg=cap.singular_free_deg,
                    axes_resolution_deg=cap.axes_resolution_deg,
                    grid_step=cap.step_deg,
                    nominal_inverse_condition=cap.nominal_inverse_condition,
                )
                arrays.update(
                    {
                        f"{case}_axes": cap.axes,
                        f"{case}_reach_deg": cap.reach_deg,
                        f"{case}_regular_deg": cap.regular_deg,
                        f"{case}_scan": np.array([cap.step_deg, cap.max_deg, cap.axes_resolution_deg]),
                    }
                )
            arrays[f"{case}_P_mm"] = np.asarray(P, dtype=float)
            rows.append(row)
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS + EXTRA_COLUMNS), arrays


def run_merge(tables: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """The summary: the shards' rows in (geometry, kind, case) order of the shards, columns as :func:`run`."""
    if not tables:
        raise ValueError("workspace merge: no shard tables")
    out = pd.concat(list(tables), ignore_index=True)
    missing = [c for c in SUMMARY_COLUMNS if c not in out.columns]
    if missing:
        raise ValueError(f"workspace merge: shard tables lack columns {missing}")
    return out[SUMMARY_COLUMNS + EXTRA_COLUMNS]


def origin_findings(summary: pd.DataFrame) -> pd.DataFrame:
    """What the workspace numbers say about the paper's orientation origin (Sec. 6, Conclusion 3), per geometry.

    One row per (geometry, position) of the capability rows: the inverse condition at the orientation origin,
    whether it is singular, the reachable capability, the singularity-free capability and the orientation
    workspace's singularity-free share, and a one-sentence finding computed from them.
    """
    cap = summary[summary.kind == "orientation_capability"]
    ori = summary[summary.kind == "orientation"].set_index(["geometry", "position_mm"])
    rows = []
    for _, r in cap.iterrows():
        share = ori["singular_free_share"].get((r.geometry, r.position_mm), np.nan)
        inv = float(r.nominal_inverse_condition)
        singular = bool(inv < SINGULAR_INVERSE_CONDITION) if np.isfinite(inv) else True
        if r.capability_deg <= 0:
            text = (
                "the orientation origin is outside the stroke at this position (a leg out of range), so no rotation "
                f"ball about it is reachable; it is {'singular' if singular else 'regular'} (inverse condition {inv:.1e})"
            )
        elif singular:
            text = (
                f"the orientation origin is singular (inverse condition {inv:.1e}): no singularity-free orientation "
                f"space contains it, although rotations up to {r.capability_deg:.2f} deg about every axis are reachable"
            )
        else:
            text = (
                f"the orientation origin is regular: every rotation up to {r.singular_free_capability_deg:.2f} deg is "
                f"reachable and singularity-free (reachable up to {r.capability_deg:.2f} deg)"
            )
        rows.append(
            {
                "geometry": r.geometry,
                "position_mm": r.position_mm,
                "origin_inverse_condition": inv,
                "origin_singular": singular,
                "capability_deg": r.capability_deg,
                "capability_low_deg": r.capability_low_deg,
                "singular_free_capability_deg": r.singular_free_capability_deg,
                "orientation_singular_free_share": share,
                "finding": text,
            }
        )
    return pd.DataFrame(rows)

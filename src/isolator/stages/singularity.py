"""The singularity stage (Sec. 5, Eqs. 47-50, Figs. 12-13): one ``run_*`` entry point per Snakemake rule.

Each entry point takes the rule's parsed config sections (``singularity:``, ``geometry:`` after
:func:`isolator.stages.common.job_section`, the poses) and input paths, builds the stage's geometries
once (:func:`stage_geometries`: exact joints and their floating-point twins) and returns the tables,
texts and verdicts that the workflow's singularity scripts write.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import sympy as sp

from ..geometry import Geometry
from ..ledger import Verdict, paper_value, under_reading
from ..quaternion import quaternion_from_rotation, rotation_from_euler
from ..singular.exact import (
    P_SYMBOLS,
    Q_SYMBOLS,
    ExactGeometry,
    exact_geometry,
    exact_number,
    proportional_coordinates,
    rational_unit_quaternion,
)
from ..singular.locus import (
    LocusPolynomial,
    orientation_locus,
    polynomial_row,
    polynomial_to_json,
    position_locus,
    similar_hexagon_certificate,
)
from ..singular.margins import conditioning_table, exact_random_determinants, margins_table, relation_check
from ..singular.surface import sample_surface

__all__ = [
    "geometry_spec",
    "stage_geometries",
    "numeric_geometries",
    "fig12_quaternions",
    "locus_cases",
    "polynomial_stage",
    "singularity_verdicts",
    "run_polynomials",
    "run_tables",
    "run_surface",
    "run_conditioning",
    "run_margins",
    "run_verdicts",
]


def geometry_spec(name: str, geometry_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The :func:`exact_geometry` spec of an entry of ``singularity.geometries``.

    ``paper_table`` and ``paper_formula`` take their dimensions from the ``geometry:`` config
    mapping; ``control`` is the generic control design; any other name must be the ``name`` of
    the ``geometry:`` mapping itself, a ``custom`` variant (e.g. the recommended layout of the
    design study, ``results/design/recommended.yaml``), whose joints are converted to Rationals.

    Raises
    ------
    ValueError
        A name that is neither a variant nor the name of the configured custom geometry.
    """
    if name in ("paper_table", "paper_formula"):
        return dict(geometry_cfg, variant=name)
    if name == "control":
        return {"variant": "control"}
    if geometry_cfg.get("variant") == "custom" and name in (geometry_cfg.get("name", "custom"), "custom"):
        return dict(geometry_cfg)
    raise ValueError(
        f"singularity geometry {name!r}: expected paper_table, paper_formula, control or the name of the "
        f"configured custom geometry ({geometry_cfg.get('name', 'custom')!r})"
    )


def _numeric(eg: ExactGeometry) -> Geometry:
    g = eg.numeric
    return Geometry(eg.name, g.a, g.b, g.h, g.u, g.d, g.s, g.theta_deg)


def stage_geometries(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any]) -> list[ExactGeometry]:
    """The exact geometries of ``cfg['geometries']`` (:func:`geometry_spec`, :func:`isolator.singular.exact.exact_geometry`)."""
    return [exact_geometry(geometry_spec(name, geometry_cfg), control=cfg["control"]) for name in cfg["geometries"]]


def numeric_geometries(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any]) -> list[Geometry]:
    """Floating-point geometries of ``cfg['geometries']`` (joints as the exact ones, named as them)."""
    return [_numeric(eg) for eg in stage_geometries(cfg, geometry_cfg)]


def fig12_quaternions(orientations_deg: Mapping[str, Sequence[float]], max_denominator: int) -> dict[str, tuple]:
    """Exact unit rational quaternions of the Fig. 12 orientations (Euler angles of Eq. 17, degrees)."""
    out = {}
    for name, eul in orientations_deg.items():
        q = quaternion_from_rotation(rotation_from_euler(np.asarray(eul, dtype=float), degrees=True))
        out[f"fig12{name}"] = rational_unit_quaternion(q, max_denominator)
    return out


def locus_cases(cfg: Mapping[str, Any]) -> list[tuple[str, str, tuple]]:
    """``(case, kind, fixed)`` for every Fig. 12 orientation and Fig. 13 position of the config."""
    cases = [(c, "position", q) for c, q in fig12_quaternions(cfg["fig12_orientations"], int(cfg["quaternion_max_denominator"])).items()]
    cases += [(f"fig13{n}", "orientation", tuple(P)) for n, P in cfg["fig13_positions"].items()]
    return cases


def polynomial_stage(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Exact locus polynomials of all cases and geometries (``singularity:`` config section).

    The Sec. 2.2 formula geometry is certified architecturally singular by
    :func:`similar_hexagon_certificate` (then every locus is the zero polynomial); the cases listed
    in ``formula_direct_cases`` are in addition computed by the exact 8 x 8 determinant.

    Returns
    -------
    dict
        ``rows`` (DataFrame for polynomials.csv), ``json`` (case id -> :func:`polynomial_to_json`),
        ``text`` (case id -> exact string), ``origin`` (DataFrame: Fig. 13 polynomials at
        ``q_r = (0, 0, 0, 1)``), ``certificates``.
    """
    rows, js, texts, origin, certs = [], {}, {}, [], {}
    direct = set(cfg.get("formula_direct_cases", []))
    for eg in stage_geometries(cfg, geometry_cfg):
        cert = similar_hexagon_certificate(eg)
        certs[eg.name] = cert
        certified = cert["applies"] and cert["factorisation_verified"] and cert["det_M_mu"] == "0"
        for case, kind, fixed in locus_cases(cfg):
            gens = P_SYMBOLS if kind == "position" else Q_SYMBOLS
            if certified and case not in direct:
                dom = sp.QQ[tuple(eg.extra_gens)] if eg.extra_gens else sp.QQ
                fx = tuple(fixed) if kind == "position" else tuple(exact_number(v) for v in fixed)
                lp = LocusPolynomial(case, eg.name, kind, fx, sp.Poly(0, *gens, domain=dom),
                                     route="certificate: J_line^T = C(P,R) [mu(p_i)], det[mu(p_i)] = 0")
            elif kind == "position":
                lp = position_locus(eg, fixed, case)
            else:
                lp = orientation_locus(eg, fixed, case)
            if certified and case in direct:
                lp.route = "8x8 DomainMatrix det (and certificate)"
                if not lp.identically_zero:
                    raise AssertionError(f"{case}/{eg.name}: direct determinant contradicts the certificate")
            key = f"{case}_{eg.name}"
            rows.append(polynomial_row(lp))
            js[key] = polynomial_to_json(lp, eg)
            texts[key] = (f"# case {case}, geometry {eg.name}, kind {kind}, route {lp.route}\n"
                          f"# variables {' '.join(str(v) for v in gens)}; fixed {' '.join(str(v) for v in lp.fixed)}\n"
                          f"# q_d = P q_r / 2 (Eq. 48 with the project sign; Eq. 48 as printed gives g(-P))\n"
                          + sp.srepr(lp.poly.as_expr()) + "\n")
            if kind == "orientation":
                val = lp.poly.as_expr().subs({Q_SYMBOLS[0]: 0, Q_SYMBOLS[1]: 0, Q_SYMBOLS[2]: 0, Q_SYMBOLS[3]: 1})
                origin.append({"case": case, "geometry": eg.name, "P": " ".join(str(v) for v in lp.fixed),
                               "value_at_origin": str(sp.nsimplify(val)), "value_is_zero": bool(sp.expand(val) == 0)})
    return {"rows": pd.DataFrame(rows), "json": js, "text": texts, "origin": pd.DataFrame(origin), "certificates": certs}


def _describe_cases(summary: Mapping[str, Mapping[str, str]]) -> str:
    return "; ".join(f"{geo} {' / '.join(sorted(set(cases.values())))}" for geo, cases in summary.items())


def singularity_verdicts(
    polys: pd.DataFrame,
    relation: Mapping[str, Any],
    conditioning: pd.DataFrame,
    margins: pd.DataFrame,
    exact_dets: pd.DataFrame,
    origin_values: pd.DataFrame,
    registry: Mapping[str, Any],
) -> list[Verdict]:
    """Decide J1 and Y1-Y5 from the stage's tables (all computed from the model).

    Parameters
    ----------
    polys : DataFrame
        ``polynomials.csv`` rows (:func:`polynomial_row`).
    relation : mapping
        Numeric check of the det relation at random poses: ``max_rel_error``, ``n``, ``factor``.
    conditioning, margins, exact_dets, origin_values : DataFrame
        :func:`conditioning_table`, :func:`margins_table`, :func:`exact_random_determinants` and the
        exact value of the Fig. 13 polynomials at the orientation origin.
    registry : mapping
        Claims registry (paper values).
    """
    proportional = proportional_coordinates(exact_geometry("paper_table"))
    pv1 = paper_value(registry, "Y1")
    pv2 = paper_value(registry, "Y2")
    art = "results/singularity/"
    out: list[Verdict] = []

    direct = polys[polys["route"].str.startswith("8x8")]
    all_verified = bool(len(direct)) and bool(direct["det_relation_verified"].all())
    # Eq. 47's J_l^q = 2 diag(l_1, ..., l_6, 0, 0), exactly, with symbolic lengths
    det_J_l = sp.diag(*[2 * sp.Symbol(f"l_{i}", positive=True) for i in range(1, 7)], 0, 0).det()
    relation_holds = all_verified and relation["max_rel_error"] < 1e-12
    # the reading "det(J_l^q) is the determinant of its 6 x 6 leg block" (the constraint rows of Eq. 47 are 0)
    det_leg_block = sp.diag(*[2 * sp.Symbol(f"l_{i}", positive=True) for i in range(1, 7)]).det()
    out.append(
        Verdict(
            "J1",
            {
                "singular_iff": "det(J_x^q) = 0",
                "det_relation": "det(J_x^q) = 2^13 det(J_line) = 2^13 prod(l_i) det(J_line_normalised) on |q_r| = 1, q_r.q_d = 0",
                "relation_exact_all_cases": all_verified,
                "relation_numeric_max_rel_error": relation["max_rel_error"],
                "det_J_l_as_printed": str(det_J_l),
            },
            # the claim states det(J_l) != 0 as its premise; a false premise makes it not_reproduced
            "reproduced" if relation_holds and det_J_l != 0 else "not_reproduced",
            f"det(J_x^q) = 2^13 det of the unnormalised 6x6 line Jacobian exactly for all {len(direct)} directly expanded polynomials of polynomials.csv and to "
            f"{relation['max_rel_error']:.1e} of the Hadamard bound at {relation['n']} random poses per geometry, so det(J_x^q) = 0 is exactly the forward (type II) "
            "singularity (the constraint rows contribute the never-zero factor 4 + |P|^2, cancelled by the tangent basis); "
            f"but the claim's premise is false: det(J_l^q) of Eq. 47 as printed, 2 diag(l_1..l_6, 0, 0), is {det_J_l} exactly, not != 0 "
            "(only its 6x6 leg block is invertible), so the conclusion holds for another reason than the one stated "
            f"({art}polynomials.csv).",
            under={"det_leg_block": under_reading(
                {"det_J_l_leg_block": str(det_leg_block), "relation_exact_all_cases": all_verified},
                None, None,
                f"det of the 6x6 leg block of Eq. 47 = {det_leg_block} (!= 0 for positive lengths), and det(J_x^q) = 0 "
                "is the forward singularity (same relation as printed)",
                "reproduced" if relation_holds and det_leg_block != 0 else "not_reproduced",
            )},
        )  # fmt: skip
    )

    def rows(kind: str, geometry: str) -> pd.DataFrame:
        return polys[(polys["kind"] == kind) & (polys["geometry"] == geometry)]

    def summary(kind: str) -> dict[str, Any]:
        d = {}
        for geo in sorted(polys["geometry"].unique()):
            r = rows(kind, geo)
            d[geo] = {c: ("identically zero" if z else f"degree {g}, {t} terms") for c, g, t, z in
                      zip(r["case"], r["degree"], r["terms"], r["identically_zero"], strict=True)}
        return d

    pos = polys[polys["kind"] == "position"]
    max_deg = int(pos["degree"].max())
    out.append(
        Verdict(
            "Y1",
            {"degree_max": max_deg, "cases": summary("position")},
            "reproduced" if ((pos["degree"] == pv1["degree"]) & (pos["terms"] == pv1["terms"])).any() else "not_reproduced",
            f"Exact det(J_x^q) at each Fig. 12 orientation is of degree <= 3 in P (proved: three moments b_k x P are coplanar), "
            f"never {pv1['degree']} with {pv1['terms']} terms: {_describe_cases(summary('position'))}; a dense sextic in 3 "
            f"variables has {math.comb(pv1['degree'] + 3, 3)} monomials ({art}polynomials.csv).",
        )
    )

    ori = polys[polys["kind"] == "orientation"]
    out.append(
        Verdict(
            "Y2",
            {"degree_max": int(ori["degree"].max()), "cases": summary("orientation"),
             "structure": "homogeneous octic = |q_r|^2 * sextic (the factor |q_r|^2 is 1 on the unit sphere)"},
            "reproduced" if ((ori["degree"] == pv2["degree"]) & (ori["terms"] == pv2["terms"])).any() else "not_reproduced",
            "Exact det(J_x^q) with q_d = P q_r / 2 at each Fig. 13 position is homogeneous in q_r (no constant term, unlike "
            f"Eq. 50's f_164); factors {'; '.join(sorted(set(ori['factors'])))}; {_describe_cases(summary('orientation'))}; a dense "
            f"homogeneous octic in 4 variables has {math.comb(pv2['degree'] + 3, 3)} monomials ({art}polynomials.csv).",
        )
    )

    table_untwisted = polys[(polys["kind"] == "position") & (polys["case"] == "fig12a")]
    zero_a = {g: bool(z) for g, z in zip(table_untwisted["geometry"], table_untwisted["identically_zero"], strict=True)}
    nom = conditioning[conditioning["analysis"] == "nominal"]
    cond_nom = {g: float(c) for g, c in zip(nom["geometry"], nom["cond"], strict=True)}
    m0 = margins[margins["magnitude_deg"] == 0]
    pm0 = {g: float(v) for g, v in m0.groupby("geometry")["position_margin_mm"].min().items()}
    mm = margins.groupby(["geometry", "magnitude_deg"])[["position_margin_mm", "rotation_margin_deg"]].min().reset_index()
    curve = {g: {f"{m:g}": [round(p, 4), round(r, 4)] for m, p, r in zip(d["magnitude_deg"], d["position_margin_mm"], d["rotation_margin_deg"], strict=True)}
             for g, d in mm.groupby("geometry")}
    paper_geoms = [g for g in ("paper_table", "paper_formula") if g in cond_nom]
    nominal_singular = all(zero_a.get(g, False) for g in paper_geoms)
    out.append(
        Verdict(
            "Y3",
            {"nominal_pose_singular": {g: zero_a.get(g) for g in paper_geoms}, "cond_at_nominal": cond_nom,
             "position_margin_at_zero_orientation_mm": pm0, "margin_vs_magnitude_mm_deg": curve},
            "not_reproduced" if nominal_singular else "inconclusive",
            "With the paper's joints the untwisted platform is singular at every position (the Fig. 12a polynomial vanishes "
            "identically), so the nominal pose itself is singular and the distance to the singular set is 0 at zero orientation; "
            "the table geometry's margins versus orientation magnitude and the conditioning of the normalised line Jacobian "
            f"(cond {cond_nom.get('paper_table', float('nan')):.2e} at the nominal pose) are in {art}margins.csv and {art}conditioning.csv.",
        )
    )

    ov = origin_values
    singular_origin = {f"{c}/{g}": bool(z) for c, g, z in zip(ov["case"], ov["geometry"], ov["value_is_zero"], strict=True)}
    paper_origin = [v for k, v in singular_origin.items() if k.split("/")[1] in paper_geoms]
    out.append(
        Verdict(
            "Y4",
            {"orientation_origin_singular": singular_origin},
            "not_reproduced" if paper_origin and all(paper_origin) else ("reproduced" if paper_origin and not any(paper_origin) else "not_reproduced"),
            f"Exact value of each Fig. 13 polynomial at the orientation origin q_r = (0, 0, 0, 1): zero at "
            f"{sum(paper_origin)} of {len(paper_origin)} (position, paper geometry) pairs "
            f"({', '.join(k for k, v in singular_origin.items() if v)}); exactly proportional joint coordinates b = k a of the "
            f"Sec. 4.1 table: {proportional or 'none'} (such a coordinate makes the untwisted platform singular at every position) "
            f"({art}origin_values.csv).",
        )
    )

    formula_zero = bool(exact_dets.loc[exact_dets["geometry"] == "paper_formula", "det_line_exact_zero"].all()) if (exact_dets["geometry"] == "paper_formula").any() else None
    out.append(
        Verdict(
            "Y5",
            {"untwisted_locus": {g: ("identically zero: every position singular" if z else "surface") for g, z in zero_a.items()},
             "formula_architecture_singular": formula_zero},
            "not_reproduced" if nominal_singular else "inconclusive",
            "For the untwisted platform det(J_x^q) vanishes identically in (P_x, P_y, P_z) for both the Sec. 4.1 table and the "
            "Sec. 2.2 formulas (exact, fig12a in polynomials.csv), so there is no regular surface: the whole position space is "
            "singular (the formula geometry is singular at every pose, exact determinants at random rational poses in "
            f"{art}exact_dets.csv).",
        )
    )
    return out


# ---------------------------------------------------------------------------------------------
# entry points of the rules (one per singularity script of the workflow)
# ---------------------------------------------------------------------------------------------
def run_polynomials(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any], geometry: str) -> dict[str, Any]:
    """Rule ``singularity_polynomials``: :func:`polynomial_stage` for one geometry of the config."""
    return polynomial_stage(dict(cfg, geometries=[geometry]), geometry_cfg)


def run_tables(csv_paths: Sequence[str], origin_paths: Sequence[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Rule ``singularity_tables``: the per-geometry polynomial and origin-value tables, concatenated."""
    polys = pd.concat([pd.read_csv(p) for p in csv_paths], ignore_index=True)
    origin = pd.concat([pd.read_csv(p, dtype={"value_at_origin": str}) for p in origin_paths], ignore_index=True)
    return polys, origin


def run_surface(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any], sing_case: str, polynomials_path: str) -> dict[str, Any]:
    """Rule ``singularity_surface``: sample the locus ``<case>_<geometry>`` on its grid (:func:`sample_surface`).

    Position loci use ``position_box_mm``; orientation loci the rotation-vector cube of half-width
    ``orientation_box_deg``.

    Raises
    ------
    RuntimeError
        The grid evaluator disagrees with the direct determinants by more than 1e-6 (relative).
    """
    _case, geometry = sing_case.split("_", 1)
    with open(polynomials_path, encoding="utf-8") as fh:
        poly = json.load(fh)["polynomials"][sing_case]
    g = {x.name: x for x in numeric_geometries(dict(cfg, geometries=[geometry]), geometry_cfg)}[geometry]
    if poly["kind"] == "position":
        box, mode = cfg["position_box_mm"], "position"
    else:
        w = float(cfg["orientation_box_deg"])
        box, mode = {"x": [-w, w], "y": [-w, w], "z": [-w, w]}, "rotvec_deg"
    res = sample_surface(poly, g, box, int(cfg["grid_resolution"]), mode, int(cfg["check_points"]), int(cfg["seed"]))
    if np.isfinite(res["check_max_rel_error"]) and res["check_max_rel_error"] > 1e-6:
        raise RuntimeError(f"{sing_case}: grid evaluator disagrees with direct determinants ({res['check_max_rel_error']:.2e})")
    return res


def run_conditioning(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any], test_pose: Mapping[str, Any]) -> dict[str, Any]:
    """Rule ``singularity_conditioning``: ``conditioning`` and ``exact_dets`` tables and the ``relation`` check."""
    c = cfg["conditioning"]
    exact = stage_geometries(cfg, geometry_cfg)
    geoms = [_numeric(eg) for eg in exact]
    cond = conditioning_table(geoms, test_pose, int(c["samples"]), float(c["workspace_mm"]), float(c["workspace_deg"]),
                              int(c["path_points"]), c["deltas_mm"], int(cfg["seed"]))
    dets = [exact_random_determinants(eg, int(c["exact_samples"]), int(cfg["seed"]), float(c["workspace_mm"])) for eg in exact]
    rel = relation_check(geoms, int(cfg["relation_poses"]), int(cfg["seed"]))
    return {"conditioning": cond, "exact_dets": pd.concat(dets, ignore_index=True), "relation": rel}


def run_margins(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any], test_pose: Mapping[str, Any],
                initial_guess: Mapping[str, Any]) -> pd.DataFrame:
    """Rule ``singularity_margins``: :func:`margins_table` along the test and initial-guess orientations."""
    m = cfg["margins"]
    dirs = {"test_orientation": test_pose["euler_deg"], "initial_guess": initial_guess["euler_deg"]}
    return margins_table(numeric_geometries(cfg, geometry_cfg), dirs, m["magnitudes_deg"], int(m["directions"]),
                         float(m["position_max_mm"]), float(m["rotation_max_deg"]))


def run_verdicts(inputs: Mapping[str, str], registry: Mapping[str, Any]) -> list[Verdict]:
    """Rule ``singularity_verdicts``: J1, Y1-Y5 from the stage's tables (inputs named as the rule's)."""
    with open(inputs["relation"], encoding="utf-8") as fh:
        relation = json.load(fh)
    return singularity_verdicts(
        pd.read_csv(inputs["polynomials"]),
        relation,
        pd.read_csv(inputs["conditioning"]),
        pd.read_csv(inputs["margins"]),
        pd.read_csv(inputs["exact_dets"]),
        pd.read_csv(inputs["origin"], dtype={"value_at_origin": str}),
        registry,
    )

"""Command-line interface: ``isolator ik``, ``isolator fk``, ``isolator check``, ``isolator workspace``.

Poses are given as a position ``P`` in mm and Euler angles ``(alpha, beta, gamma)`` of Eq. 17 in
degrees; dual quaternions are printed as ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``
(vector parts first, ``q_d = P q_r / 2``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .checks import check_array
from .fk.methods import ALL_METHODS
from .geometry import Geometry, load_geometry
from .io import to_jsonable
from .kinematics import SINGULAR_INVERSE_CONDITION, conditioning, leg_lengths
from .quaternion import dual_quaternion_from_pose, euler_from_rotation, rotation_from_euler
from .stiffness import cartesian_stiffness, outrigger_stiffness

__all__ = ["main", "conditioning", "build_parser"]

EXAMPLES = """examples:
  isolator ik --pose 5 15 100 8 -5 10
  isolator fk --lengths 171.418 167.8412 161.807 157.3133 158.8102 166.9887
  isolator fk --lengths 171.418 167.8412 161.807 157.3133 158.8102 166.9887 --method broyden --json
  isolator check --geometry config/config.yaml
  isolator workspace --geometry results/design/recommended.yaml --orientation 8 -5 10
"""


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (``isolator: error: ...``), exit status 2."""

    def error(self, message: str) -> NoReturn:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog.split()[0]} --help)\n")


def _geometry_from(args: argparse.Namespace) -> Geometry:
    """``--geometry``: whatever :func:`isolator.geometry.load_geometry` accepts (variant name or YAML file)."""
    spec = getattr(args, "geometry", None)
    try:
        return load_geometry("paper_table" if spec is None else spec)
    except ValueError as exc:  # includes ConfigError and degenerate layouts
        raise CLIError(f"--geometry: {exc}") from None


def _finite(values: Sequence[float], name: str, positive: bool = False, unit: str = "") -> np.ndarray:
    try:
        return check_array(values, name, (len(values),), positive=positive, unit=unit)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _positive(value: float, name: str, unit: str = "") -> float:
    if not (np.isfinite(value) and value > 0):
        where = f" in {unit}" if unit else ""
        raise CLIError(f"{name} must be a positive finite number{where}; got {value}")
    return float(value)


def _angles(ang: np.ndarray, name: str) -> None:
    if np.any(np.abs(ang) > 180):
        raise CLIError(f"{name}: Euler angles are in degrees and must lie in [-180, 180]")


def _cmd_ik(args: argparse.Namespace) -> dict[str, Any]:
    pose = _finite(args.pose, "--pose")
    P, ang = pose[:3], pose[3:]
    _angles(ang, "--pose")
    g = _geometry_from(args)
    R = rotation_from_euler(ang, degrees=True)
    return {
        "geometry": g.name,
        "P_mm": P,
        "euler_deg": ang,
        "lengths_mm": leg_lengths(g, P, R),
        "x": dual_quaternion_from_pose(P, R),
        **conditioning(g, P, R),
    }


def _cmd_fk(args: argparse.Namespace) -> dict[str, Any]:
    from . import forward_kinematics

    lengths = _finite(args.lengths, "--lengths", positive=True, unit="mm")
    _positive(args.tol, "--tol")
    if args.max_iter < 1:
        raise CLIError(f"--max-iter must be a positive number of iterations; got {args.max_iter}")
    x0 = None
    if args.guess is not None:
        guess = _finite(args.guess, "--guess")
        _angles(guess[3:], "--guess")
        x0 = dual_quaternion_from_pose(guess[:3], rotation_from_euler(guess[3:], degrees=True))
    g = _geometry_from(args)
    _warn_leg_range(args, lengths)
    if args.all:
        return _fk_all(g, lengths, args.json)
    try:
        res = forward_kinematics(g, lengths, x0=x0, method=args.method, tol=args.tol, max_iter=args.max_iter)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    out: dict[str, Any] = {
        "geometry": g.name,
        "method": res.method,
        "converged": bool(res.converged),
        "iterations": int(res.iterations),
        "message": res.message,
        "certified": bool(res.certified),
    }
    if not res.converged:
        # the last iterate is not a solution: labelled as such, never as the pose
        out["last_iterate_x"] = res.x
    if res.converged:
        out["x"] = res.x
        out["P_mm"] = res.P
        out["euler_deg"] = euler_from_rotation(res.R, degrees=True)
        out["unique_radius_mm"] = res.unique_radius_mm
        out["unique_radius_deg"] = res.unique_radius_deg
        out["certificate"] = res.certificate.message if res.certificate is not None else "none"
        out.update(conditioning(g, res.P, res.R))
        if not res.certified:
            _warn("fk", f"the answer is not certified ({out['certificate']}); another pose may be as close")
        _warn_nearby_modes(g, lengths, res)
    return out


#: ``isolator fk`` warns when another real assembly mode lies within both distances of its answer.
NEARBY_MODE_MM = 10.0
NEARBY_MODE_DEG = 10.0


def _warn(command: str, text: str) -> None:
    """One warning line on stderr (the exit status is not changed)."""
    print(f"isolator {command}: warning: {text}", file=sys.stderr)


def _warn_leg_range(args: argparse.Namespace, lengths: np.ndarray) -> None:
    """Warn when a length is outside the stroke of :func:`_leg_range_from` (the file's, else the paper's)."""
    (lo, hi), where = _leg_range_from(args)
    out = [f"l{i + 1} = {v:.6g}" for i, v in enumerate(lengths) if not lo <= v <= hi]
    if out:
        _warn("fk", f"leg lengths outside the stroke [{lo:g}, {hi:g}] mm ({where}): {', '.join(out)}")


def _warn_nearby_modes(g: Geometry, lengths: np.ndarray, res: Any) -> None:
    """Warn when another real assembly mode lies within :data:`NEARBY_MODE_MM` and :data:`NEARBY_MODE_DEG`."""
    try:
        from .fk.homotopy import assembly_modes
    except ImportError:
        _warn("fk", "cannot check for other assembly modes: isolator.fk.homotopy is not available")
        return
    from .fk.result import pose_errors

    try:
        modes = assembly_modes(g, lengths).real_modes
    except ValueError as exc:
        _warn("fk", f"cannot check for other assembly modes: {exc}")
        return
    if not modes:
        _warn("fk", "the answer matches none of the real assembly modes (none was found)")
        return
    dp, dr = pose_errors(np.array([m.P_mm for m in modes]), np.array([m.R for m in modes]), res.P, res.R)
    # the answer's own mode: inside its certified uniqueness region (else within 0.1 mm and 0.1 deg)
    r_mm, r_deg = (res.unique_radius_mm, res.unique_radius_deg) if res.certified else (0.1, 0.1)
    own = int(np.argmin(dp / NEARBY_MODE_MM + dr / NEARBY_MODE_DEG))
    if not (dp[own] < r_mm and dr[own] < r_deg):
        _warn(
            "fk",
            f"the answer matches none of the {len(modes)} real assembly modes "
            f"(nearest {dp[own]:.3g} mm / {dr[own]:.3g} deg away)",
        )
        own = -1
    near = [k for k in range(len(modes)) if k != own and dp[k] <= NEARBY_MODE_MM and dr[k] <= NEARBY_MODE_DEG]
    if near:
        k = min(near, key=lambda j: dp[j] / NEARBY_MODE_MM + dr[j] / NEARBY_MODE_DEG)
        P = ", ".join(f"{v:.4g}" for v in modes[k].P_mm)
        _warn(
            "fk",
            f"{len(near)} other real assembly mode(s) within {NEARBY_MODE_MM:g} mm and {NEARBY_MODE_DEG:g} deg of the "
            f"answer; the nearest is {dp[k]:.3g} mm / {dr[k]:.3g} deg away at P = ({P}) mm (see isolator fk --all)",
        )


def _fk_all(g: Geometry, lengths: np.ndarray, as_json: bool) -> dict[str, Any]:
    """``isolator fk --all``: every real assembly mode (:func:`isolator.fk.homotopy.assembly_modes`)."""
    from .fk.homotopy import assembly_modes

    am = assembly_modes(g, lengths)
    out: dict[str, Any] = {
        "geometry": g.name,
        "method": "all_modes",
        "converged": am.n_real > 0,
        "n_complex": am.n_complex,
        "n_real": am.n_real,
        "n_at_infinity": am.n_at_infinity,
        "n_singular": am.n_singular,
        "failed_paths": am.failed_paths,
        "message": am.message,
    }
    modes = [
        {
            "P_mm": m.P_mm,
            "euler_deg": m.euler_deg,
            "x": m.x,
            "max_leg_error_mm": m.max_leg_error_mm,
            "condition": m.condition,
            "singular": m.singular,
            "certified": m.certified,
            "unique_radius_mm": m.unique_radius_mm,
            "unique_radius_deg": m.unique_radius_deg,
        }
        for m in am.real_modes
    ]
    if as_json:
        out["modes"] = modes
    else:
        for i, m in enumerate(modes, 1):
            out.update({f"mode {i} {k}": v for k, v in m.items() if k != "x"})
    return out


def _cmd_check(args: argparse.Namespace) -> dict[str, Any]:
    _positive(args.k_s, "--k-s", "N/mm")
    _positive(args.k_m, "--k-m", "N/mm")
    g = _geometry_from(args)
    P, R = g.nominal_position, np.eye(3)
    k_d = outrigger_stiffness(args.k_s, args.k_m)
    K = cartesian_stiffness(g, k_d, P, R)
    cond = conditioning(g, P, R)
    return {
        "geometry": g.name,
        "nominal_P_mm": P,
        "nominal_lengths_mm": g.nominal_leg_lengths(),
        "k_d_N_per_mm": k_d,
        "K_diagonal": dict(zip(("x", "y", "z", "rx", "ry", "rz"), np.diag(K).tolist(), strict=True)),
        "K_ratio_x_z": float(K[0, 0] / K[2, 2]),
        "nominal_pose_singular": bool(cond["inverse_condition_number"] < SINGULAR_INVERSE_CONDITION),
        **cond,
    }


#: ``isolator workspace`` sizes (a few seconds; the workflow's ``reach:`` defaults are finer).
WORKSPACE_CLI = {
    "position": {"rel_gap": 0.1, "max_cells": 200_000},
    "orientation": {"rel_gap": 0.3, "max_cells": 100_000},
    "capability": {"n_axes": 500, "step_deg": 0.5, "max_deg": 90.0, "bisections": 20},
}


def _leg_range_from(args: argparse.Namespace) -> tuple[tuple[float, float], str]:
    """``--leg-range``, else ``workspace.leg_range_mm`` of the ``--geometry`` file, else the paper's stroke (Sec. 4.1)."""
    from .config import load_schema, read_yaml
    from .geometry import VARIANTS

    if getattr(args, "leg_range", None) is not None:  # only `isolator workspace` has --leg-range
        return tuple(_finite(args.leg_range, "--leg-range", positive=True, unit="mm")), "--leg-range"
    spec = getattr(args, "geometry", None)
    if spec is not None and spec not in VARIANTS and Path(spec).is_file():  # validated by load_geometry already
        data = read_yaml(spec)
        rng = data.get("workspace", {}).get("leg_range_mm") if isinstance(data, dict) else None
        if rng is not None:
            return (float(rng[0]), float(rng[1])), f"workspace.leg_range_mm of {spec}"
    lo, hi = load_schema()["properties"]["workspace"]["properties"]["leg_range_mm"]["default"]
    return (float(lo), float(hi)), "the paper's stroke (Sec. 4.1)"


def _cmd_workspace(args: argparse.Namespace) -> dict[str, Any]:
    from .reach import orientation_capability, orientation_volume, position_volume

    eul = _finite(args.orientation, "--orientation", unit="degrees")
    _angles(eul, "--orientation")
    g = _geometry_from(args)
    leg, where = _leg_range_from(args)
    R = rotation_from_euler(eul, degrees=True)
    P = g.nominal_position
    try:
        pv = position_volume(g, R, leg, **WORKSPACE_CLI["position"])
        ov = orientation_volume(g, P, leg, **WORKSPACE_CLI["orientation"])
        cap = orientation_capability(g, P, leg, **WORKSPACE_CLI["capability"])
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    return {
        "geometry": g.name,
        "leg_range_mm": list(leg),
        "leg_range_from": where,
        "orientation_deg": eul,
        "volume_mm3": pv.volume,
        "volume_bounds_mm3": [pv.lower, pv.upper],
        "x_range_mm": pv.outer_box[0],
        "y_range_mm": pv.outer_box[1],
        "z_range_mm": pv.outer_box[2],
        "nominal_P_mm": P,
        "orientation_volume_deg3": ov.volume,
        "orientation_bounds_deg3": [ov.lower, ov.upper],
        "capability_deg": cap.capability_deg,
        "capability_low_deg": cap.capability_low_deg,
        "singular_free_capability_deg": cap.singular_free_deg,
        "axes_resolution_deg": cap.axes_resolution_deg,
        "origin_inverse_condition": cap.nominal_inverse_condition,
    }


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``isolator`` command."""
    p = _Parser(
        prog="isolator",
        description="Kinematics of the 6-DOF isolator of Zheng et al. (2023): IK, FK and geometry checks. "
        "Positions in mm, Euler angles (Eq. 17) in degrees.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument(
            "--geometry",
            metavar="FILE|NAME",
            help="paper_table (default), paper_formula, or a YAML file: a config (overlay) with a geometry: "
            "section, or a bare geometry mapping",
        )
        sp.add_argument("--json", action="store_true", help="print JSON instead of text")

    ik = sub.add_parser(
        "ik", help="leg lengths of a pose", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ik.add_argument("--pose", nargs=6, type=float, required=True, metavar=("PX", "PY", "PZ", "ALPHA", "BETA", "GAMMA"))
    common(ik)
    fk = sub.add_parser(
        "fk",
        help="pose from six leg lengths",
        description="Pose from six leg lengths, with its Kantorovich certificate (certified, unique_radius_mm,\n"
        "unique_radius_deg: every other pose with these lengths is at least that far in position or rotation).\n"
        "Warnings on stderr (the exit status is unchanged): lengths outside workspace.leg_range_mm of the\n"
        "--geometry file (default the paper's stroke), an uncertified answer, another real assembly mode\n"
        f"within {NEARBY_MODE_MM:g} mm and {NEARBY_MODE_DEG:g} deg.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    fk.add_argument("--lengths", nargs=6, type=float, required=True, metavar="L")
    fk.add_argument("--method", default="newton_dq", choices=ALL_METHODS, help="FK method (default newton_dq)")
    fk.add_argument(
        "--all",
        action="store_true",
        help="list every real assembly mode (all poses with these lengths, by homotopy continuation) "
        "with its certificate, instead of one answer",
    )
    fk.add_argument(
        "--guess",
        nargs=6,
        type=float,
        metavar=("PX", "PY", "PZ", "ALPHA", "BETA", "GAMMA"),
        help="initial pose; default the paper's initial guess of Sec. 4.3",
    )
    fk.add_argument("--tol", type=float, default=1e-4, help="tolerance on max |f_i| (default 1e-4)")
    fk.add_argument("--max-iter", type=int, default=100, help="iteration limit (default 100)")
    common(fk)
    ck = sub.add_parser(
        "check",
        help="validate a geometry and report conditioning and stiffness at the nominal pose",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ck.add_argument("--k-s", type=float, default=337.0, help="spring stiffness, N/mm (default 337)")
    ck.add_argument("--k-m", type=float, default=84.0, help="metal-rubber stiffness, N/mm (default 84)")
    common(ck)
    ws = sub.add_parser(
        "workspace",
        help="reachable workspace volumes and orientation capability under the leg stroke",
        description="Volume of the positions reachable at --orientation with every leg in the stroke (mm^3, certified\n"
        "bounds by cell subdivision, with the bounding box), the orientation workspace at the nominal position\n"
        "(0, 0, h) in rotation-vector coordinates (deg^3) and the orientation capability psi* (every rotation up\n"
        "to it about any axis is reachable; certified lower bound and the axes' resolution), and the\n"
        "singularity-free capability. CLI-sized defaults (a few seconds): subdivision until the bounds are\n"
        f"within {WORKSPACE_CLI['position']['rel_gap']:.0%} (positions) / {WORKSPACE_CLI['orientation']['rel_gap']:.0%} "
        f"(orientations) or a level would exceed {WORKSPACE_CLI['position']['max_cells']} / "
        f"{WORKSPACE_CLI['orientation']['max_cells']} cells,\n"
        f"{WORKSPACE_CLI['capability']['n_axes']} axes, {WORKSPACE_CLI['capability']['step_deg']:g} deg scan step; "
        "the workflow's workspace stage uses finer ones (reach: in the config).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ws.add_argument("--orientation", nargs=3, type=float, default=[0.0, 0.0, 0.0], metavar=("ALPHA", "BETA", "GAMMA"),
                    help="Euler angles (Eq. 17) of the constant-orientation workspace, degrees (default 0 0 0)")
    ws.add_argument("--leg-range", nargs=2, type=float, metavar=("LMIN", "LMAX"),
                    help="stroke in mm (default: workspace.leg_range_mm of the --geometry file, else 147.1 172.9)")
    common(ws)
    return p


def _text(out: dict[str, Any]) -> str:
    lines = []
    for k, v in to_jsonable(out).items():
        if isinstance(v, list):
            v = "  ".join(f"{e:.6g}" if isinstance(e, float) else str(e) for e in v)
        elif isinstance(v, dict):
            v = "  ".join(f"{kk}={vv:.6g}" for kk, vv in v.items())
        elif isinstance(v, float):
            v = f"{v:.6g}"
        lines.append(f"{k:26s} {v}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``isolator`` console script. Returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handlers = {"ik": _cmd_ik, "fk": _cmd_fk, "check": _cmd_check, "workspace": _cmd_workspace}
    try:
        out = handlers[args.command](args)
    except CLIError as exc:
        print(f"isolator {args.command}: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(to_jsonable(out), indent=2) if args.json else _text(out))
    if args.command == "fk" and not out["converged"]:
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

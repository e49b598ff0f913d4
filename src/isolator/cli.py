"""Command-line interface: ``isolator ik``, ``isolator fk``, ``isolator check``.

Poses are given as a position ``P`` in mm and Euler angles ``(alpha, beta, gamma)`` of Eq. 17 in
degrees; dual quaternions are printed as ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``
(vector parts first, ``q_d = P q_r / 2``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from .checks import check_array
from .fk.methods import METHODS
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
    }
    if not res.converged:
        # the last iterate is not a solution: labelled as such, never as the pose
        out["last_iterate_x"] = res.x
    if res.converged:
        out["x"] = res.x
        out["P_mm"] = res.P
        out["euler_deg"] = euler_from_rotation(res.R, degrees=True)
        out.update(conditioning(g, res.P, res.R))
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
        "fk", help="pose from six leg lengths", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    fk.add_argument("--lengths", nargs=6, type=float, required=True, metavar="L")
    fk.add_argument("--method", default="newton_dq", choices=METHODS, help="FK method (default newton_dq)")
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
    handlers = {"ik": _cmd_ik, "fk": _cmd_fk, "check": _cmd_check}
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

r"""Every assembly mode: all poses that share six leg lengths, by homotopy continuation (Eqs. 27, 31, 32).

The forward kinematics of Eq. 32 is eight quadrics ``f_i(x) = x^T Q_i x / 2 + C_i`` in the dual
quaternion ``x = (q_r, q_d)``; ``Q_i`` depends on the joints only and ``C`` on the leg lengths
(``C_i = |a_i|^2 + |b_i|^2 - l_i^2``, ``C_7 = -1``, ``C_8 = 0``). Every ``f_i`` is even in ``x``, so
roots come in pairs ``+-x`` (one pose); a general 6-6 platform has 40 complex poses (80 roots).

Method (Sommese & Wampler 2005):

1. **Start system, once per geometry** (:func:`start_system`): random complex parameters ``c^0``
   (complex leg lengths), solved by a total-degree homotopy from ``g_i = x_i^2 - 1`` with the gamma
   trick. The ``2^8 = 256`` start points are ``+-``-symmetric, so 128 paths are tracked; the run is
   repeated with a new gamma until one run adds no new root (at least two runs). The finite
   nonsingular endpoints, one per ``+-`` pair, are kept. Cached in memory and on disk
   (``~/.cache/isolator/homotopy`` or ``cache_dir``), keyed by the sha256 of the joints' float64
   bytes, the seed and :data:`VERSION`.
2. **Parameter homotopy per leg vector** (:func:`assembly_modes`): one path per start root from
   ``c^0`` to the target ``c^1`` along a complex gamma arc, in projective coordinates on a random
   chart (:mod:`isolator.fk.homotopy_track`). Endpoints are classified: finite and nonsingular (a
   mode), at infinity (``|x_0| <= 1e-6 |X|``), singular (condition of ``H_X`` or of the affine
   Jacobian above :data:`SINGULAR_ENDPOINT_CONDITION`, or the step size collapsed close to ``t = 1``
   at a finite point) or failed (:func:`_classify`). Two paths that end at one root, or a failed path, retry the **whole** system
   with a new gamma (never one path alone); what remains after the retries is counted in
   ``failed_paths`` and in the message.
3. **Real modes**: an endpoint with ``max|Im x| <= 1e-6 max|x|`` is polished by Newton in real
   arithmetic; it is real if the polished point stays within ``1e-6 |x|`` of the complex endpoint and
   reproduces the lengths by inverse kinematics (Eq. 46) within ``1e-9`` of each leg length.

All tracking is done in a scaled frame: ``q_d`` divided by the length scale ``L = max_i |b_i|`` and
the leg equations by ``L^2`` (:func:`scaled_system`). An **architecture-singular** layout (the line
Jacobian singular at every pose, e.g. the Sec. 2.2 formula layout: similar regular hexagons) has a
positive-dimensional solution set through every reachable pose; it is detected (the scaled line
Jacobian at random poses, and the start system's root count) and reported in the message, and no
points are returned. Conventions are in ``docs/equations.md``.

References
----------
Zheng et al. (2023), Eqs. 27, 31, 32, 46. Sommese & Wampler (2005), Ch. 7-8, 10; Raghavan (1993);
Husty (1996); Dietmaier (1998).
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array
from ..geometry import Geometry, check_geometry
from ..kinematics import condition_number, leg_lengths
from ..model.quadratic import quadratic_system
from ..quaternion import euler_from_rotation, pose_from_dual_quaternion
from .homotopy_pose import architecture_singular, fk_all_modes, joint_distance, mirror, mirror_planes
from .modes import NEAR_SINGULAR_ENDPOINT_CONDITION, AssemblyModes, Mode

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = [
    "VERSION",
    "DEFAULT_SEED",
    "SINGULAR_ENDPOINT_CONDITION",
    "NEAR_SINGULAR_ENDPOINT_CONDITION",
    "GENERIC_MODES",
    "Mode",
    "AssemblyModes",
    "StartSystem",
    "scaled_system",
    "start_system",
    "start_key",
    "architecture_singular",
    "assembly_modes",
    "clear_memory_cache",
    "mirror_planes",
    "mirror",
    "joint_distance",
    "fk_all_modes",
]

#: Version of the start-system algorithm (part of the cache key).
VERSION = 2
#: Seed of the random start parameters, chart and gammas.
DEFAULT_SEED = 20230562
#: An endpoint whose ``H_X`` has a 1-norm condition number above this is singular: not returned as a mode.
SINGULAR_ENDPOINT_CONDITION = 1e10
#: Complex assembly modes of a general 6-6 platform (Raghavan 1993).
GENERIC_MODES = 40

_H0, _H_MIN = 0.05, 1e-13
_MAX_STEPS_START, _MAX_STEPS = 4000, 1500
_AT_INFINITY = 1e-6
#: Complex spread of the start pose's position (scaled frame, :func:`_start_parameters`).
_START_SPREAD = 0.1
_MEMORY: dict[str, StartSystem] = {}
_MIRROR: dict[str, Any] = {}
_SCALED: dict[str, Any] = {}


@dataclass(frozen=True)
class StartSystem:
    """The solved start system of one geometry (scaled frame, :func:`scaled_system`).

    ``roots`` (n, 8) complex, one per ``+-`` pair; ``c0`` (8,) the random complex parameters; ``v`` (9,)
    the projective chart; ``runs`` total-degree runs; ``n_paths`` paths per run; ``seconds`` to solve.
    """

    key: str
    roots: ComplexArray
    c0: ComplexArray
    v: ComplexArray
    runs: int
    n_paths: int
    seconds: float
    from_disk: bool = False


# ---------------------------------------------------------------------------------------------
# the scaled system
# ---------------------------------------------------------------------------------------------

def scaled_system(geometry: Geometry) -> tuple[FloatArray, FloatArray, float, FloatArray]:
    r"""``Q`` of Eq. 32 in the scaled frame, the constant part of ``C``, the scale ``L`` and the row weights.

    With ``x = S x'``, ``S = diag(1, 1, 1, 1, L, L, L, L)`` (``L = max_i |b_i|``, mm) and each equation
    divided by ``w = (L^2 x 6, 1, L)``: ``Q'_i = S Q_i S / w_i``, ``c'_i = C_i / w_i``.

    Returns
    -------
    Qs : ndarray (8, 8, 8)
    base : ndarray (8,)
        ``(|a_i|^2 + |b_i|^2) / L^2`` for the legs, ``-1``, ``0``: ``c' = base - l^2 / L^2`` (legs).
    L : float
    w : ndarray (8,)

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32.
    """
    g = check_geometry(geometry)
    Q, C = quadratic_system(g, np.ones(6))
    L = float(np.max(np.linalg.norm(g.b, axis=1)))
    s = np.array([1.0] * 4 + [L] * 4)
    w = np.array([L * L] * 6 + [1.0, L])
    Qs = Q * s[None, :, None] * s[None, None, :] / w[:, None, None]
    base = (C + np.r_[np.ones(6), 0.0, 0.0]) / w
    return np.ascontiguousarray(Qs), base, L, w


def _targets(base: FloatArray, L: float, lengths: FloatArray) -> FloatArray:
    c = base.copy()
    c[:6] -= (lengths / L) ** 2
    return c


def start_key(geometry: Geometry, seed: int = DEFAULT_SEED) -> str:
    """sha256 of the joints' float64 bytes, the seed and :data:`VERSION` (the start-system cache key)."""
    g = check_geometry(geometry)
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(g.a, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(g.b, dtype=np.float64).tobytes())
    h.update(f"seed={int(seed)};version={VERSION}".encode())
    return h.hexdigest()


def _cache_dir(cache_dir: str | os.PathLike[str] | None) -> Path:
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get("ISOLATOR_CACHE_DIR")
    return Path(env) / "homotopy" if env else Path.home() / ".cache" / "isolator" / "homotopy"


def clear_memory_cache() -> None:
    """Forget the start systems held in memory (the disk cache is kept)."""
    _MEMORY.clear()
    _MIRROR.clear()
    _SCALED.clear()


def _canonical(x: ComplexArray) -> ComplexArray:
    """``x`` or ``-x``: the sign that makes the largest-modulus entry of ``q_r`` have a positive real part."""
    x = np.atleast_2d(x)
    k = np.argmax(np.abs(x[:, :4]), axis=1)
    sgn = np.where(x[np.arange(len(x)), k].real < 0, -1.0, 1.0)
    return x * sgn[:, None]


def _first_of_pairs(c: ComplexArray, tol: float) -> NDArray[np.bool_]:
    """Rows of ``c`` with no earlier row equal to ``+-`` them within ``tol`` (relative to the larger of the two)."""
    scale = np.maximum(1.0, np.max(np.abs(c), axis=1))
    lim = tol * np.maximum(scale[:, None], scale[None, :])
    d = np.minimum(np.max(np.abs(c[:, None, :] - c[None, :, :]), axis=2),
                   np.max(np.abs(c[:, None, :] + c[None, :, :]), axis=2))  # fmt: skip
    return ~np.any(np.tril(d <= lim, k=-1), axis=1)


def _distinct(x: ComplexArray, tol: float = 1e-6) -> tuple[ComplexArray, int]:
    """Distinct rows of ``x`` up to sign (``x ~ -x``; canonical signs, :func:`_canonical`) and the number of duplicates."""
    if x.shape[0] == 0:
        return np.zeros((0, 8), dtype=complex), 0
    c = _canonical(x)
    first = _first_of_pairs(c, tol)
    return c[first], int(np.count_nonzero(~first))


def _track(Qs, c0, c1, v, X0, kind, gamma, max_steps):  # type: ignore[no-untyped-def]
    from .homotopy_track import track_paths

    n = X0.shape[0]
    X = np.empty((n, 9), dtype=np.complex128)
    status = np.empty(n, dtype=np.int64)
    t_end = np.empty(n)
    steps = np.empty(n, dtype=np.int64)
    rejected = np.empty(n, dtype=np.int64)
    cond = np.empty(n)
    track_paths(Qs, np.ascontiguousarray(c0, dtype=np.complex128), np.ascontiguousarray(c1, dtype=np.complex128),
                v, np.ascontiguousarray(X0), int(kind), complex(gamma), _H0, _H_MIN, int(max_steps),
                X, status, t_end, steps, rejected, cond)  # fmt: skip
    return X, status, t_end, steps, rejected, cond


def _on_chart(x: ComplexArray, v: ComplexArray) -> ComplexArray:
    X = np.concatenate([x, np.ones((x.shape[0], 1))], axis=1).astype(np.complex128)
    return X / (X @ v)[:, None]


def _classify(X: ComplexArray, status: NDArray[np.int64], t_end: FloatArray, cond: FloatArray, Qs: FloatArray,
              c: NDArray[Any]) -> tuple[NDArray[np.bool_], ...]:  # fmt: skip
    """Endpoint classes ``(regular, at_inf, singular, failed)`` and the affine points of the regular ones.

    At infinity: ``|x_0| <= 1e-6 |X|`` (``|x| >= 1e6`` in the scaled frame, where double precision cannot
    tell a root from a point at infinity); regular: finite, tracked to ``t = 1``, and both the projective
    Jacobian and the affine 8 x 8 Jacobian of Eq. 35 with 1-norm condition at most
    :data:`SINGULAR_ENDPOINT_CONDITION`; singular: finite otherwise, or the step size collapsed within
    1e-4 of ``t = 1``; failed: the rest.
    """
    from .homotopy_track import STATUS_MIN_STEP, STATUS_OK

    ratio = np.abs(X[:, 8]) / np.max(np.abs(X), axis=1)
    done = status == STATUS_OK
    near_end = (status == STATUS_MIN_STEP) & (t_end > 1.0 - 1e-4)
    at_inf = (done | near_end) & (ratio <= _AT_INFINITY)
    finite = done & ~at_inf
    regular = finite & (cond <= SINGULAR_ENDPOINT_CONDITION)
    if regular.any():
        idx = np.flatnonzero(regular)
        x = X[idx, :8] / X[idx, 8:9]
        with np.errstate(all="ignore"):
            J = np.einsum("nj,ijk->nik", x, Qs)
            ac = np.linalg.cond(J, 1)
        regular[idx[~(ac <= SINGULAR_ENDPOINT_CONDITION)]] = False
    singular = (finite & ~regular) | (near_end & ~at_inf)
    failed = ~(regular | singular | at_inf)
    return regular, at_inf, singular, failed


def _solve_start(
    Qs: FloatArray, c0: ComplexArray, v: ComplexArray, rng: np.random.Generator
) -> tuple[ComplexArray, int, int]:
    """Total-degree homotopy from ``g_i = x_i^2 - 1`` (gamma trick), repeated until a run adds no root."""
    signs = np.array(np.meshgrid(*([[1.0, -1.0]] * 7), indexing="ij")).reshape(7, -1).T
    x_start = np.concatenate([np.ones((signs.shape[0], 1)), signs], axis=1)  # x_1 = +1: one of each +- pair
    X0 = _on_chart(x_start, v)
    roots = np.zeros((0, 8), dtype=complex)
    runs = stable = 0
    while runs < 6:
        gamma = np.exp(2j * np.pi * rng.uniform())
        X, status, t_end, _, _, cond = _track(Qs, np.zeros(8), c0, v, X0, 0, gamma, _MAX_STEPS_START)
        runs += 1
        ok = _classify(X, status, t_end, cond, Qs, c0)[0]
        new = X[ok, :8] / X[ok, 8:9]
        before = roots.shape[0]
        roots, _ = _distinct(np.concatenate([roots, new]))
        stable = stable + 1 if roots.shape[0] == before else 0
        if runs >= 2 and stable >= 1:
            break
    return roots, runs, X0.shape[0]


def _mirror_representatives(g: Geometry, roots: ComplexArray) -> tuple[NDArray[np.intp], NDArray[np.bool_]] | None:
    """Indices of one root per mirror pair (and whether it has a partner), or None without the symmetry."""
    planes = mirror_planes(g)
    if planes is None or roots.shape[0] == 0:
        return None
    _, _, L, _ = scaled_system(g)
    c, m = _canonical(roots), _canonical(mirror(roots, planes, L))
    scale = np.maximum(1.0, np.max(np.abs(c), axis=1))
    d = np.minimum(np.max(np.abs(m[:, None, :] - c[None, :, :]), axis=2),
                   np.max(np.abs(m[:, None, :] + c[None, :, :]), axis=2)) <= 1e-6 * scale[None, :]  # fmt: skip
    partner = np.array([int(np.argmax(row)) if row.any() else -1 for row in d])
    if np.any(partner < 0) or np.any(partner[partner] != np.arange(len(partner))):
        return None  # not an involution on the roots found: track every path
    reps = np.flatnonzero(partner >= np.arange(len(partner)))
    return reps, partner[reps] != reps


def _start_parameters(Qs: FloatArray, P_nominal: FloatArray, rng: np.random.Generator) -> ComplexArray:
    """Random complex parameters ``c^0``: the leg equations' constants of a random complex pose near the nominal one.

    ``q_r`` a random complex 4-vector with ``q_r . q_r = 1`` (bilinear), ``P = P_nom (1 + z)`` plus
    :data:`_START_SPREAD` complex noise (scaled frame), ``q_d = P q_r / 2``; then ``c^0_i = -x^T Q_i x / 2``
    for the legs, ``-1`` and ``0``. A random point of the image of the complexified leg map is a generic
    parameter (with probability one; the map is dominant unless the layout is architecture-singular), and
    near-architecture-singular layouts keep moderate start roots, which random complex leg lengths do not.
    """
    z = lambda *shape: rng.normal(size=shape) + 1j * rng.normal(size=shape)  # noqa: E731
    qr = np.array([0.0, 0.0, 0.0, 1.0]) + 0.3 * z(4)
    qr = qr / np.sqrt(np.sum(qr * qr))
    P = np.asarray(P_nominal, dtype=float) + _START_SPREAD * z(3)
    u, w = qr[:3], qr[3]
    qd = 0.5 * np.concatenate([w * P + np.cross(P, u), [-np.sum(P * u)]])
    x = np.concatenate([qr, qd])
    c0 = -0.5 * np.einsum("j,ijk,k->i", x, Qs, x)
    c0[6], c0[7] = -1.0, 0.0
    return c0


def start_system(
    geometry: Geometry, *, seed: int = DEFAULT_SEED, cache_dir: str | os.PathLike[str] | None = None
) -> StartSystem:
    """The solved start system of ``geometry`` (memory cache, then disk cache, else solved and saved).

    Parameters
    ----------
    geometry : Geometry
    seed : int
        Seed of the random parameters, chart and gammas (part of the key).
    cache_dir : path, optional
        Directory of the disk cache (default ``$ISOLATOR_CACHE_DIR/homotopy`` or
        ``~/.cache/isolator/homotopy``).

    Returns
    -------
    StartSystem

    References
    ----------
    Zheng et al. (2023), Eq. 32; Sommese & Wampler (2005), Sec. 8.4 (total degree), Ch. 7 (parameter homotopy).
    """
    g = check_geometry(geometry)
    key = start_key(g, seed)
    if key in _MEMORY:
        return _MEMORY[key]
    path = _cache_dir(cache_dir) / f"start_{key}.npz"
    if path.is_file():
        try:
            with np.load(path) as z:
                if str(z["key"]) == key:
                    st = StartSystem(key, z["roots"], z["c0"], z["v"], int(z["runs"]), int(z["n_paths"]),
                                     float(z["seconds"]), from_disk=True)  # fmt: skip
                    _MEMORY[key] = st
                    return st
        except (OSError, KeyError, ValueError):
            pass  # unreadable cache file: solve again and overwrite it
    t0 = time.perf_counter()
    Qs, base, L, _ = scaled_system(g)
    rng = np.random.default_rng([int(seed), VERSION])
    c0 = _start_parameters(Qs, g.nominal_position / L, rng)
    v = rng.normal(size=9) + 1j * rng.normal(size=9)
    v /= np.linalg.norm(v)
    roots, runs, n_paths = _solve_start(Qs, c0, v, rng)
    st = StartSystem(key, roots, c0, v, runs, n_paths, time.perf_counter() - t0)
    _MEMORY[key] = st
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, key=key, roots=roots, c0=c0, v=v, runs=runs, n_paths=n_paths, seconds=st.seconds)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache directory only costs the next process the solve
    return st


# ---------------------------------------------------------------------------------------------
# the modes of one leg vector
# ---------------------------------------------------------------------------------------------
def _certify(g: Geometry, lengths: FloatArray, x: FloatArray) -> tuple[bool | None, float | None, float | None]:
    try:
        from .certificate import certify  # type: ignore[import-not-found]
    except ImportError:
        return None, None, None
    c = certify(g, lengths, x)
    return bool(c.certified), float(c.unique_radius_mm), float(c.unique_radius_deg)


def _real_modes(g: Geometry, lengths: FloatArray, Qs: FloatArray, c1: FloatArray, L: float, xs: ComplexArray,
                ecnd: FloatArray, certify: bool) -> list[Mode | None]:  # fmt: skip
    """The real mode of each scaled endpoint (batched), None where it is not real (module docstring, step 3)."""
    from .homotopy_track import newton_real

    out: list[Mode | None] = [None] * xs.shape[0]
    if xs.shape[0] == 0:
        return out
    scale = np.max(np.abs(xs), axis=1)
    xr = np.ascontiguousarray(xs.real)
    cand = np.max(np.abs(xs.imag), axis=1) <= 1e-6 * scale
    for k in np.flatnonzero(cand):
        newton_real(Qs, c1, xr[k], 8)
    cand &= np.max(np.abs(xr - xs), axis=1) <= 1e-6 * scale
    idx = np.flatnonzero(cand)
    if idx.size == 0:
        return out
    x = xr[idx] * np.array([1.0] * 4 + [L] * 4)
    x *= np.where(x[:, 3:4] < 0, -1.0, 1.0)
    P, R = pose_from_dual_quaternion(x)
    err = np.max(np.abs(leg_lengths(g, P, R) - lengths), axis=1)
    kappa = condition_number(g, P, R, "scaled")[0]
    eul = euler_from_rotation(R, degrees=True)
    for n, k in enumerate(idx):
        if not err[n] <= 1e-9 * float(np.min(lengths)):
            continue
        cert = _certify(g, lengths, x[n]) if certify else (None, None, None)
        out[k] = Mode(x=x[n], real=True, P_mm=P[n], R=R[n], euler_deg=eul[n], max_leg_error_mm=float(err[n]),
                      condition=float(kappa[n]), endpoint_condition=float(ecnd[k]),
                      singular=bool(ecnd[k] > NEAR_SINGULAR_ENDPOINT_CONDITION), certified=cert[0],
                      unique_radius_mm=cert[1], unique_radius_deg=cert[2])  # fmt: skip
    return out


def assembly_modes(
    geometry: Geometry,
    lengths: ArrayLike,
    *,
    real_only: bool = True,
    seed: int = DEFAULT_SEED,
    cache_dir: str | os.PathLike[str] | None = None,
    max_retries: int = 3,
    certify: bool = True,
) -> AssemblyModes:
    r"""Every assembly mode (pose) of the isolator with the given leg lengths (Eq. 32 solved completely).

    Parameters
    ----------
    geometry : Geometry
        Joints, mm (:func:`isolator.geometry.load_geometry`).
    lengths : array_like, shape (6,)
        Leg lengths, mm, finite and positive.
    real_only : bool
        Return the real modes only (default) or every finite mode (non-real ones with ``real=False``
        and no pose).
    seed : int
        Seed of the start system (:func:`start_system`) and of the retry gammas.
    cache_dir : path, optional
        Disk cache of the start system.
    max_retries : int
        Whole-system retries with a new gamma when paths fail or two paths meet.
    certify : bool
        Attach the Kantorovich certificate of :mod:`isolator.fk.certificate` to each real mode.

    Returns
    -------
    AssemblyModes

    Raises
    ------
    TypeError
        ``geometry`` is not a Geometry.
    ValueError
        Bad ``lengths`` (one line, before any work).

    Notes
    -----
    .. math:: f_i(x) = \tfrac12 x^T Q_i x + C_i(l) = 0,\quad i = 1..8, \qquad x \sim -x

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32, 46; Sommese & Wampler (2005).
    """
    g = check_geometry(geometry)
    lengths = check_array(lengths, "lengths", (6,), positive=True, unit="mm")
    if isinstance(max_retries, bool) or not isinstance(max_retries, (int, np.integer)) or max_retries < 0:
        raise ValueError(f"max_retries must be an integer >= 0; got {max_retries!r}")
    arch = architecture_singular(g)
    st = start_system(g, seed=seed, cache_dir=cache_dir)
    n_paths = st.roots.shape[0]
    if arch:
        msg = (f"architecture-singular layout: the line Jacobian is singular at every pose (Eq. 47), so the poses "
               f"with given leg lengths form a positive-dimensional set (a self-motion), not isolated points; the "
               f"start system has {n_paths} isolated roots (+-x counted once; a general 6-6 platform has "
               f"{GENERIC_MODES}); no modes returned")  # fmt: skip
        return AssemblyModes((), 0, 0, 0, 0, 0, n_paths, 0, architecture_singular=True, message=msg)
    if st.key not in _SCALED:
        _SCALED[st.key] = scaled_system(g)
    Qs, base, L, _ = _SCALED[st.key]
    c1 = _targets(base, L, lengths)
    if st.key not in _MIRROR:
        _MIRROR[st.key] = _mirror_representatives(g, st.roots)
    sym = _MIRROR[st.key]
    reps, paired = sym if sym is not None else (np.arange(n_paths), np.zeros(n_paths, dtype=bool))
    planes = mirror_planes(g)
    X0 = _on_chart(st.roots[reps], st.v)
    rng = np.random.default_rng([int(seed), VERSION, 1])
    retries = 0
    while True:
        gamma = np.exp(2j * np.pi * rng.uniform()) if retries else np.exp(0.7j)
        X, status, t_end, steps, _, cond = _track(Qs, st.c0, c1, st.v, X0, 1, gamma, _MAX_STEPS)
        regular, at_inf, singular, failed = _classify(X, status, t_end, cond, Qs, c1)
        xs = X[regular, :8] / X[regular, 8:9]
        if paired.any():  # the mirror images of the paired paths' endpoints (mirror_planes)
            xs = np.concatenate([xs, mirror(xs[paired[regular]], planes, L)])  # type: ignore[arg-type]
            cond = np.concatenate([cond, cond[paired]])
            regular, at_inf, singular, failed = (
                np.concatenate([v, v[paired]]) for v in (regular, at_inf, singular, failed)
            )
            steps = np.concatenate([steps, steps[paired]])
        c = _canonical(xs) if xs.shape[0] else xs
        first = _first_of_pairs(c, 1e-6) if xs.shape[0] else np.zeros(0, dtype=bool)
        dup = int(np.count_nonzero(~first))
        if (dup == 0 and not failed.any()) or retries >= max_retries:
            break
        retries += 1
    canon, ends = c[first], cond[regular][first]
    distinct = canon
    found = _real_modes(g, lengths, Qs, c1, L, canon, ends, certify)
    modes: list[Mode] = []
    for i, row in enumerate(canon):
        m = found[i]
        if m is None and not real_only:
            x = row * np.array([1.0] * 4 + [L] * 4)
            m = Mode(x=x, real=False, P_mm=None, R=None, euler_deg=None, max_leg_error_mm=float("nan"),
                     condition=float("nan"), endpoint_condition=float(ends[i]))  # fmt: skip
        if m is not None:
            modes.append(m)
    n_complex = int(distinct.shape[0])
    real = [m for m in modes if m.real]
    real.sort(key=lambda m: float(np.linalg.norm(m.P_mm - g.nominal_position)))  # type: ignore[operator]
    modes = real + [m for m in modes if not m.real]
    n_real = len(real)
    n_fail = int(failed.sum()) + int(dup)
    parts = [f"{n_complex} finite modes ({n_real} real), {int(at_inf.sum())} paths at infinity"]
    if singular.any():
        parts.append(f"{int(singular.sum())} paths end at a singular or near-singular point (not returned as modes)")
    if n_fail:
        parts.append(f"{n_fail} failed paths ({int(dup)} met another path) after {retries} retries")
    if n_real == 0 and n_paths == GENERIC_MODES and not n_fail and not singular.any():
        parts.append("no real pose has these leg lengths (unreachable lengths)")
    elif n_real == 0:
        parts.append(
            "no real mode found, which is not a proof that the lengths are unreachable: the start system "
            "is not generic or paths failed"
        )
    parts.append(f"{n_paths} paths from the start system ({GENERIC_MODES} for a general 6-6 platform)")
    return AssemblyModes(
        modes=tuple(modes), n_complex=n_complex, n_real=n_real, n_at_infinity=int(at_inf.sum()),
        n_singular=int(singular.sum()), failed_paths=n_fail, n_paths=n_paths, retries=retries, steps=steps,
        message="; ".join(parts),
    )  # fmt: skip

"""All assembly modes by homotopy continuation (isolator.fk.homotopy): counts, IK of every mode, the cache."""

from __future__ import annotations

import numpy as np
import pytest

import isolator
from isolator.fk import homotopy as H
from isolator.fk.result import pose_errors
from isolator.geometry import Geometry, load_geometry
from isolator.kinematics import leg_lengths, line_jacobian
from isolator.quaternion import rotation_from_euler

TEST_P = np.array([5.0, 15.0, 100.0])
TEST_EULER = np.array([8.0, -5.0, 10.0])


def _generic(seed: int, planar: bool = False) -> Geometry:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(6, 3)) * 80.0, rng.normal(size=(6, 3)) * 200.0
    if planar:
        a[:, 2], b[:, 2] = -5.0, 5.0
    return Geometry("custom", a, b)


def _pose(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = np.array([0.0, 0.0, 150.0]) + rng.uniform(-20, 20, 3)
    return P, rotation_from_euler(rng.uniform(-15, 15, 3), degrees=True)


@pytest.fixture()
def cache(tmp_path):  # type: ignore[no-untyped-def]
    H.clear_memory_cache()
    yield tmp_path
    H.clear_memory_cache()


def _contains(am: H.AssemblyModes, P: np.ndarray, R: np.ndarray, tol_mm: float = 1e-6) -> bool:
    for m in am.real_modes:
        dp, dr = pose_errors(m.P_mm, m.R, P, R)
        if dp <= tol_mm and dr <= 1e-6:
            return True
    return False


@pytest.mark.parametrize(("seed", "planar"), [(0, False), (1, False), (2, True)])
def test_generic_geometry_has_40_modes_and_the_true_pose(cache, seed: int, planar: bool) -> None:  # type: ignore[no-untyped-def]
    g = _generic(seed, planar)
    P, R = _pose(seed + 10)
    lengths = leg_lengths(g, P, R)
    am = H.assembly_modes(g, lengths, real_only=False, cache_dir=cache)
    assert am.failed_paths == 0 and am.n_singular == 0, am.message
    assert am.n_paths == 40 and am.n_complex == 40, am.message
    assert am.n_real % 2 == 0 and am.n_real >= 1
    assert len(am.modes) == 40 and sum(m.real for m in am.modes) == am.n_real
    assert _contains(am, P, R)
    for m in am.real_modes:  # an independent route: IK of every mode reproduces the lengths
        np.testing.assert_allclose(leg_lengths(g, m.P_mm, m.R), lengths, rtol=1e-9, atol=0)
        assert m.max_leg_error_mm <= 1e-9 * lengths.min()
    # the modes are distinct poses (x and -x merged)
    xs = np.array([m.x for m in am.modes])
    for i in range(len(xs)):
        for j in range(i):
            assert min(np.abs(xs[i] - xs[j]).max(), np.abs(xs[i] + xs[j]).max()) > 1e-6


def test_paper_geometry_finds_the_test_pose(cache) -> None:  # type: ignore[no-untyped-def]
    g = load_geometry("paper_table")
    R = rotation_from_euler(TEST_EULER, degrees=True)
    lengths = leg_lengths(g, TEST_P, R)
    am = isolator.assembly_modes(g, lengths, cache_dir=cache)
    assert am.failed_paths == 0, am.message
    assert _contains(am, TEST_P, R, tol_mm=1e-8)
    assert am.n_real % 2 == 0 and am.n_real >= 2  # the test pose and at least one other mode
    for m in am.real_modes:
        np.testing.assert_allclose(leg_lengths(g, m.P_mm, m.R), lengths, rtol=1e-9, atol=0)
        assert m.condition > 1.0 and np.isfinite(m.condition)


def test_certificate_radius_below_distance_to_other_roots(cache) -> None:  # type: ignore[no-untyped-def]
    certificate = pytest.importorskip("isolator.fk.certificate")
    g = _generic(0)
    P, R = _pose(10)
    lengths = leg_lengths(g, P, R)
    am = H.assembly_modes(g, lengths, real_only=False, cache_dir=cache)
    for m in am.real_modes:
        c = certificate.certify(g, lengths, m.x)
        assert m.certified == bool(c.certified)
        if not c.certified:
            continue
        s = np.array([1.0] * 4 + [1.0 / float(c.scale_mm)] * 4)
        for o in am.modes:
            if o is m:
                continue
            d = min(np.linalg.norm((o.x - m.x) * s), np.linalg.norm((o.x + m.x) * s))
            assert float(c.uniqueness_radius) < d


def test_unreachable_lengths_give_no_real_mode(cache) -> None:  # type: ignore[no-untyped-def]
    g = _generic(0)
    am = H.assembly_modes(g, np.full(6, 1.0), cache_dir=cache)
    assert am.n_real == 0 and am.modes == ()
    assert "unreachable" in am.message and "\n" not in am.message


def test_cache_is_keyed_by_the_joints(cache) -> None:  # type: ignore[no-untyped-def]
    g = _generic(3)
    a = np.array(g.a)
    a[2, 1] += 1e-6
    g2 = Geometry("custom", a, g.b)
    assert H.start_key(g) != H.start_key(g2) and H.start_key(g) == H.start_key(_generic(3))
    s1 = H.start_system(g, cache_dir=cache)
    assert not s1.from_disk and (cache / f"start_{s1.key}.npz").is_file()
    assert H.start_system(g, cache_dir=cache) is s1  # memory
    H.clear_memory_cache()
    s1d = H.start_system(g, cache_dir=cache)
    assert s1d.from_disk and np.array_equal(s1d.roots, s1.roots)
    s2 = H.start_system(g2, cache_dir=cache)  # one joint moved by 1e-6 mm: rebuilt
    assert not s2.from_disk and s2.key != s1.key
    assert len(list(cache.glob("start_*.npz"))) == 2


def test_architecture_singular_layout_is_reported_not_returned(cache) -> None:  # type: ignore[no-untyped-def]
    g = load_geometry("paper_formula")
    assert H.architecture_singular(g) and not H.architecture_singular(load_geometry("paper_table"))
    lengths = leg_lengths(g, TEST_P, rotation_from_euler(TEST_EULER, degrees=True))
    am = H.assembly_modes(g, lengths, cache_dir=cache)
    assert am.architecture_singular and am.modes == () and am.n_real == 0
    assert "positive-dimensional" in am.message


def test_near_singular_leg_vector_flags_its_endpoints(cache) -> None:  # type: ignore[no-untyped-def]
    g = _generic(0)
    R = rotation_from_euler([10.0, -5.0, 20.0], degrees=True)

    def det(z: float) -> float:
        return float(np.linalg.det(line_jacobian(g, np.array([0.0, 0.0, z]), R, "leg")))

    lo, hi = 20.0, 60.0  # det J_leg changes sign between: a singular pose (Eq. 47) by bisection
    assert np.sign(det(lo)) != np.sign(det(hi))
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(det(mid)) == np.sign(det(lo)) else (lo, mid)
    am = H.assembly_modes(g, leg_lengths(g, np.array([0.0, 0.0, lo]), R), real_only=False, cache_dir=cache)
    flagged = am.n_singular + am.failed_paths + sum(m.singular for m in am.modes)
    assert flagged >= 1, am.message
    assert "singular" in am.message or any(m.singular for m in am.modes)
    # a regular leg vector of the same layout: nothing flagged
    P, Rr = _pose(10)
    reg = H.assembly_modes(g, leg_lengths(g, P, Rr), real_only=False, cache_dir=cache)
    assert reg.n_singular == 0 and not any(m.singular for m in reg.modes)
    # a layout 1e-4 mm from the architecture-singular formula layout: fewer isolated modes, said so
    f = load_geometry("paper_formula")
    rng = np.random.default_rng(3)
    gn = Geometry("custom", f.a + 1e-4 * rng.normal(size=(6, 3)), f.b + 1e-4 * rng.normal(size=(6, 3)))
    Rt = rotation_from_euler(TEST_EULER, degrees=True)
    amn = H.assembly_modes(gn, leg_lengths(gn, TEST_P, Rt), real_only=False, cache_dir=cache)
    assert _contains(amn, TEST_P, Rt, tol_mm=1e-5) and amn.n_paths < 40
    assert f"{amn.n_paths} paths from the start system (40 for a general 6-6 platform)" in amn.message


def test_forward_kinematics_all_modes(cache) -> None:  # type: ignore[no-untyped-def]
    g = load_geometry("paper_table")
    R = rotation_from_euler(TEST_EULER, degrees=True)
    lengths = leg_lengths(g, TEST_P, R)
    x_true = isolator.forward_kinematics(g, lengths, x0=None, method="newton_dq").x
    res = isolator.forward_kinematics(g, lengths, x0=x_true, method="all_modes", cache_dir=cache)
    assert res.converged and res.method == "all_modes"
    dp, dr = pose_errors(res.P, res.R, TEST_P, R)
    assert dp < 1e-8 and dr < 1e-8
    assert res.other_mode_mm is not None and res.other_mode_mm > 1.0
    am = res.assembly_modes
    others = [m for m in am.real_modes if pose_errors(m.P_mm, m.R, TEST_P, R)[0] > 1e-6]
    assert min(pose_errors(m.P_mm, m.R, TEST_P, R)[0] for m in others) == pytest.approx(res.other_mode_mm, rel=1e-12)
    bad = isolator.forward_kinematics(g, np.full(6, 1.0), method="all_modes", cache_dir=cache)
    assert not bad.converged and bad.status == "no_real_mode"


def test_bad_input_is_rejected_before_work(cache) -> None:  # type: ignore[no-untyped-def]
    g = load_geometry("paper_table")
    with pytest.raises(ValueError, match="lengths"):
        H.assembly_modes(g, [1.0, 2.0], cache_dir=cache)
    with pytest.raises(ValueError, match="lengths"):
        H.assembly_modes(g, [1.0, 2.0, 3.0, 4.0, 5.0, -1.0], cache_dir=cache)
    with pytest.raises(TypeError, match="Geometry"):
        H.assembly_modes("paper_table", np.ones(6), cache_dir=cache)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown key"):
        isolator.forward_kinematics(g, np.full(6, 160.0), method="all_modes", restart_after=2)


@pytest.mark.parametrize("name", ["paper_table", "generic_planar"])
def test_modes_equal_a_direct_total_degree_solve_at_the_target(cache, name: str) -> None:  # type: ignore[no-untyped-def]
    # an independent route: the total-degree homotopy run at the target lengths themselves (two gammas, 256
    # paths each by the +- symmetry) finds the same finite roots as the parameter homotopy from the start system
    g = load_geometry("paper_table") if name == "paper_table" else _generic(2, planar=True)
    P, R = (TEST_P, rotation_from_euler(TEST_EULER, degrees=True)) if name == "paper_table" else _pose(12)
    lengths = leg_lengths(g, P, R)
    am = H.assembly_modes(g, lengths, real_only=False, cache_dir=cache, certify=False)
    Qs, base, L, _ = H.scaled_system(g)
    c1 = H._targets(base, L, lengths).astype(complex)
    v = np.exp(1j * np.arange(9)) / 3.0
    signs = np.array(np.meshgrid(*([[1.0, -1.0]] * 7), indexing="ij")).reshape(7, -1).T
    X0 = H._on_chart(np.concatenate([np.ones((128, 1)), signs], axis=1), v)
    roots = np.zeros((0, 8), dtype=complex)
    for gamma in (np.exp(1.1j), np.exp(2.9j)):
        X, status, t_end, _, _, cond = H._track(Qs, np.zeros(8), c1, v, X0, 0, gamma, 4000)
        regular = H._classify(X, status, t_end, cond, Qs, c1)[0]
        roots, _ = H._distinct(np.concatenate([roots, X[regular, :8] / X[regular, 8:9]]))
    mine = H._canonical(np.array([m.x for m in am.modes]) / np.array([1.0] * 4 + [L] * 4))
    assert len(mine) == am.n_complex
    # roots of moderate size (|x| <= 1e3 in the scaled frame, |P| below ~1e5 mm); larger ones sit in
    # ill-conditioned clusters near infinity where the total-degree endpoints are not reliable
    small = lambda z: z[np.max(np.abs(z), axis=1) <= 1e3]  # noqa: E731
    r_td, r_ph = small(roots), small(mine)
    assert len(r_td) == len(r_ph) >= am.n_real
    for r in r_td:  # x ~ -x
        d = np.minimum(np.max(np.abs(r_ph - r), axis=1), np.max(np.abs(r_ph + r), axis=1))
        assert np.min(d) <= 1e-6 * max(1.0, float(np.max(np.abs(r))))

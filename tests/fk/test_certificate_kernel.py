"""The compiled certificate of one answer (isolator.fk.certificate_kernel) against isolator.fk.certificate.certify."""

from __future__ import annotations

import numpy as np
import pytest

from isolator import forward_kinematics_batch, load_geometry
from isolator.fk.certificate import certify
from isolator.fk.certificate_kernel import certified_many, certify_one
from isolator.workspace import chunk_rng, sample_poses

G = load_geometry("paper_table")
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
_S = sample_poses(G, 40, chunk_rng(11, 0, 1), BOX, 12)
_B = forward_kinematics_batch(G, _S.lengths, method="newton_euler")
#: Summation order and the inverse differ (loops + Gauss-Jordan vs einsum + LAPACK). At a root f(x) is
#: rounding noise, so eta (|A f| plus its margin) and h differ by up to ~0.4 % (measured over 1200
#: answers), the radii through sqrt(1 - 2 h) by less; omega to ~1e-6 (through ||I - A J||); every verdict is the same.
RTOL = {"h": 1e-2, "eta": 1e-2, "existence_radius": 1e-2, "lipschitz": 1e-4, "uniqueness_radius": 1e-2,
        "unique_radius_mm": 1e-2, "unique_radius_deg": 1e-2, "rounding_margin": 1e-2}  # fmt: skip


@pytest.mark.parametrize("spread", [0.0, 1e-3, 5e-2, 1.0])
def test_certify_one_agrees_with_certify(spread):
    rng = np.random.default_rng(4)
    n_cert = 0
    for p in range(len(_S.lengths)):
        x = _B.x[p] + spread * rng.standard_normal(8)
        a, b = certify(G, _S.lengths[p], x), certify_one(G, _S.lengths[p], x)
        assert a.certified == b.certified and a.message.split(":")[0] == b.message.split(":")[0]
        assert a.scale_mm == b.scale_mm
        n_cert += a.certified
        for k, rtol in RTOL.items():
            va, vb = getattr(a, k), getattr(b, k)
            if np.isfinite(va):
                np.testing.assert_allclose(vb, va, rtol=rtol, atol=0, err_msg=k)
            else:
                assert np.isnan(va) == np.isnan(vb) and (np.isnan(va) or va == vb), k
    if spread == 0.0:
        assert n_cert == _B.certified.sum() >= 35  # the answers of the paper's guess (Sec. 4.3), certified
    if spread == 1.0:
        assert n_cert == 0  # a unit perturbation of x is no answer


def test_certify_one_singular_jacobian():
    """x = 0: J(0) = 0, no inverse; both say so."""
    a, b = certify(G, _S.lengths[0], np.zeros(8)), certify_one(G, _S.lengths[0], np.zeros(8))
    assert not a.certified and not b.certified
    assert b.message == a.message == "not certified: J(x) is singular (no inverse), no Kantorovich bound"
    assert b.h == np.inf


def test_certified_many_is_certify():
    rng = np.random.default_rng(8)
    X = np.concatenate([_B.x, _B.x + 1e-2 * rng.standard_normal(_B.x.shape)])
    L = np.concatenate([_S.lengths, _S.lengths])
    np.testing.assert_array_equal(certified_many(G, L, X), certify(G, L, X).certified)

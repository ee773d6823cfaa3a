"""The mirror split of the collocation pencil (:mod:`linear_stability.parity`): the even and
odd halves carry exactly the spectrum of the block, the parities are those of the fields, and a
pencil that is not mirror-symmetric is not split."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from linear_stability.base_states import make_base_state
from linear_stability.eigs import _block_indices, dense_spectrum, equilibrate, field_blocks
from linear_stability.parity import MIRROR_TOL, mirror_halves
from symbolic.parameters import make_parameters

PARAMS = make_parameters("fig5")


def _finite(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    import scipy.linalg as sla

    a, b = sla.eig(A, B, right=False, homogeneous_eigvals=True)
    ok = np.abs(b) > 1e-13 * np.abs(a)
    return a[ok] / b[ok]


def _blocks(model: int, state: str, M: int):
    base = make_base_state(model, state, PARAMS, M, regularisation="auto")
    A, B = base.disc.pencil(base.X)
    for group in field_blocks(A, B, base.disc):
        idx = _block_indices(base.disc, group)
        Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
        r, c = equilibrate(Ab, Bb)
        yield base, group, Ab * r[:, None] * c[None, :], Bb * r[:, None] * c[None, :]


def _asymmetry(As: np.ndarray, signs: np.ndarray, n: int, alg: np.ndarray) -> float:
    nb = As.shape[0]
    node = np.arange(nb) % n
    mirror = (np.arange(nb) // n) * n + (n - 1 - node)
    sc = np.repeat(signs, n)
    E = np.abs(As[np.ix_(mirror, mirror)] * sc[None, :] * sc[:, None] - As)
    E[alg] = 0.0  # algebraic rows may flip sign
    return float(E.max())


@pytest.mark.parametrize("M", [24, 25])
@pytest.mark.parametrize("state", ["uniform", "shear", "solvent"])
@pytest.mark.parametrize("model", [1, 2, 3])
def test_halves_carry_the_spectrum_of_the_block(model: int, state: str, M: int) -> None:
    """Union of the spectra of the two halves = spectrum of the block (low part, where QZ is
    accurate to rounding; |lambda| < 1e4), odd and even M (with and without a centre node);
    the halves' B is diagonal and their sizes add up."""
    split = 0
    for _, group, As, Bs in _blocks(model, state, M):
        halves = mirror_halves(As, np.diag(Bs) == 0, M + 1)
        if halves is None:
            assert group == ("c",), f"{group} not split"  # mixed boundary conditions
            continue
        split += 1
        assert sum(h.cr.size for h in halves) == As.shape[0]
        parts = []
        for h in halves:
            Bh = h.reduce(Bs)
            np.testing.assert_array_equal(Bh, h.reduce_diagonal(Bs))
            parts.append(_finite(h.reduce(As), Bh))
        whole = _finite(As, Bs)
        both = np.concatenate(parts)
        assert both.size == whole.size
        lo = np.abs(whole) < 1e4
        if not lo.any():
            continue
        cost = np.abs(whole[lo][:, None] - both[None, :]) / np.maximum(np.abs(whole[lo]), 1e-6)[
            :, None]
        r, c = linear_sum_assignment(cost)
        assert cost[r, c].max() < 1e-9, (group, cost[r, c].max())
    assert split >= 2


@pytest.mark.parametrize("state", ["uniform", "shear"])
def test_field_parities_and_extended_eigenvectors(state: str) -> None:
    """``vx`` has the parity opposite to the others'; an eigenvector of a half, extended, is
    an eigenvector of the block with the half's parity."""
    import scipy.linalg as sla

    from linear_stability.parity import _field_signs

    for base, group, As, Bs in _blocks(1, state, 20):
        if "vx" not in group:
            continue
        n = base.disc.n
        nb = As.shape[0]
        mirror = (np.arange(nb) // n) * n + (n - 1 - np.arange(nb) % n)
        signs = _field_signs(As, nb // n, n, mirror, MIRROR_TOL)
        rel = {f: int(s * signs[group.index("vx")]) for f, s in zip(group, signs, strict=True)}
        assert rel == {f: (1 if f == "vx" else -1) for f in group}  # (signs up to one flip)
        for h in mirror_halves(As, np.diag(Bs) == 0, n):
            a, b = h.reduce(As), h.reduce(Bs)
            (al, be), V = sla.eig(a, b, homogeneous_eigvals=True)
            j = np.flatnonzero(np.abs(be) > 1e-8 * np.abs(al))[:5]
            v = h.extend(V[:, j], nb)
            lam = al[j] / be[j]
            res = np.abs(As @ v - (Bs @ v) * lam[None, :]).max(axis=0)
            assert res.max() < 1e-10 * max(1.0, np.abs(lam).max())
            sc = np.repeat(signs, n)
            np.testing.assert_allclose(v[mirror] * sc[:, None], h.parity * v, atol=1e-14)


def test_a_pencil_that_is_not_symmetric_is_not_split() -> None:
    """A base state bent asymmetrically by 1e-8 is refused; the dense spectrum about it is the
    unsplit one (parity 0)."""
    base = make_base_state(2, "uniform", PARAMS, 24, regularisation="auto")
    X = base.X.copy()
    sl = base.disc.slices["phi"]
    X[sl] += 1e-3 * base.disc.y ** 3  # not symmetric about the middle
    A, B = base.disc.pencil(X)
    idx = _block_indices(base.disc, ("phi", "w"))
    Ab, Bb = A[np.ix_(idx, idx)], B[np.ix_(idx, idx)]
    r, c = equilibrate(Ab, Bb)
    assert mirror_halves(Ab * r[:, None] * c[None, :], np.diag(Bb) == 0, 25) is None
    raw = dense_spectrum(base.disc, A, B, vectors=False)
    groups = raw.blocks
    for ib, g in enumerate(groups):
        if "phi" in g:
            assert np.all(raw.parity[raw.block == ib] == 0)


@pytest.mark.parametrize("M", [64, 192])
def test_assembled_pencils_are_symmetric_far_below_the_tolerance(M: int) -> None:
    """What :data:`MIRROR_TOL` ignores: the asymmetry of the assembled sheared pencil (the
    numerically differentiated base shear) is below MIRROR_TOL / 10."""
    from linear_stability.parity import _field_signs

    worst = 0.0
    for base, group, As, Bs in _blocks(1, "shear", M):
        if group == ("c",):
            continue
        n = base.disc.n
        nb = As.shape[0]
        mirror = (np.arange(nb) // n) * n + (n - 1 - np.arange(nb) % n)
        signs = _field_signs(As, nb // n, n, mirror, MIRROR_TOL)
        worst = max(worst, _asymmetry(As, signs, n, np.diag(Bs) == 0))
    assert worst < MIRROR_TOL / 10


def test_split_and_unsplit_dense_spectra_agree() -> None:
    """``dense_spectrum(mirror=True)`` against ``mirror=False``: the same finite eigenvalues
    (model 1 sheared, whose big block holds six fields)."""
    base = make_base_state(1, "shear", PARAMS, 32, regularisation="auto")
    A, B = base.disc.pencil(base.X)
    a = dense_spectrum(base.disc, A, B, vectors=False, mirror=True)
    b = dense_spectrum(base.disc, A, B, vectors=False, mirror=False)
    assert set(np.unique(a.parity)) == {-1, 0, 1}
    assert np.all(b.parity == 0)
    va, vb = a.values, b.values
    assert va.size == vb.size
    lo = np.abs(vb) < 1e4
    cost = np.abs(vb[lo][:, None] - va[None, :]) / np.maximum(np.abs(vb[lo]), 1e-6)[:, None]
    r, c = linear_sum_assignment(cost)
    assert cost[r, c].max() < 1e-9

"""The mirror symmetry ``y -> 1 - y`` of the collocation pencil, and its even and odd halves.

The Chebyshev-Gauss-Lobatto nodes are symmetric about the middle of the cell, so the mirror
``J`` (node ``j -> M - j``) maps the collocation matrices onto themselves: ``J D J = -D``,
``J D2 J = D2``.  About a base state that is itself mirror-symmetric -- the uniform and
solvent states, and the sheared state, whose only ``y``-dependent base field is ``vx`` and which
enters the perturbation equations through its constant gradient -- each field ``f`` of a
coupled group has a parity ``s_f`` (``phi``, ``c``, the stresses, ``w``: even; ``vx``: odd, at
the uniform and sheared states) and the pencil satisfies

    L A R = A,   L B R = B,   R = diag(s_f) J (columns),   L = diag(sigma_i) J (rows),

where ``sigma_i = s_f`` on the differential rows of field ``f`` and is free (a sign) on the
algebraic rows (boundary rows and the ``w`` rows: ``B_ii = 0``), whose scaling does not change
the pencil.  So ``A`` maps the ``+1`` (``-1``) eigenspace of ``R`` into that of ``L``, and the
pencil is block-diagonal in the bases

    columns: e_j + s e_{J j}  (e_j at the centre node),   rows: (e_i + sigma e_{J i}) / 2,

the even and the odd halves.  Their spectra make up the spectrum of the block; each half has
about half the size, so the two QZ solves cost about a quarter of one on the whole block
(``benchmarks/eigs_benchmark.py``).  The halves are formed by averaging each entry with its
mirror image, the orthogonal projection onto the symmetric pencils: what is dropped is the
rounding-level asymmetry of the assembled pencil, bounded by :data:`MIRROR_TOL` after
equilibration, or the split is not made (a computed steady profile that is not symmetric, the
nutrient block with its mixed boundary conditions).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Largest mirror asymmetry ``|A_ij - sigma_i s_j A_{Ji,Jj}|`` of the equilibrated block (row
#: and column max-norms of order one) that the split ignores.  Assembled pencils about the
#: symmetric states are symmetric to rounding in their coefficients (the numerically
#: differentiated base shear: up to 2e-12 at M = 64 ... 192, ``tests/test_linear_stability_
#: parity.py``); a state that is not symmetric is off by orders of magnitude more.
MIRROR_TOL = 1e-10


@dataclass(frozen=True)
class Half:
    """One parity half of a block of size ``nb``: ``A_h = Lh A Rh`` and ``v -> Rh v``, with

    ``Lh`` row ``k`` = ``(e_lr + ls e_lm) / 2`` (``lm = lr``, ``ls = 1`` at a centre row) and
    ``Rh`` column ``k`` = ``(e_cr + cs e_cm) cw`` (``cw = 1``; at a centre node ``cm = cr`` and
    ``cw = 1/2``), applied by gathers (no matrices formed).
    """

    parity: int  # +1 even, -1 odd
    lr: NDArray[np.int_]
    lm: NDArray[np.int_]
    ls: Array
    cr: NDArray[np.int_]
    cm: NDArray[np.int_]
    cs: Array
    cw: Array

    def reduce_diagonal(self, B: Array) -> Array:
        """``Lh B Rh`` for a diagonal ``B`` (rows and columns of a half are the same nodes)."""
        return np.diag(np.diag(B)[self.cr])

    def reduce(self, A: Array) -> Array:
        Y = 0.5 * (A[self.lr] + self.ls[:, None] * A[self.lm])
        return (Y[:, self.cr] + Y[:, self.cm] * self.cs[None, :]) * self.cw[None, :]

    def extend(self, V: NDArray, nb: int) -> NDArray:
        out = np.zeros((nb,) + V.shape[1:], dtype=V.dtype)
        pair = self.cw == 1.0
        out[self.cr] = V
        out[self.cm[pair]] = self.cs[pair].reshape((-1,) + (1,) * (V.ndim - 1)) * V[pair]
        return out


def mirror_halves(
    As: Array, alg: NDArray[np.bool_], n: int, tol: float = MIRROR_TOL
) -> tuple[Half, Half] | None:
    """The even and odd halves of the block ``As`` (equilibrated with mirror-symmetric scalings,
    ``nf`` fields of ``n`` nodes each, ``alg[i]``: row ``i`` is algebraic), or ``None`` when the
    block is not mirror-symmetric to ``tol``."""
    nb = As.shape[0]
    if nb % n or n < 3:
        return None
    nf = nb // n
    node = np.arange(nb) % n
    mirror = (np.arange(nb) // n) * n + (n - 1 - node)
    signs = _field_signs(As, nf, n, mirror, tol)
    if signs is None:
        return None
    sc = np.repeat(signs, n).astype(float)
    # rows: the field's sign on differential rows, the better-matching sign on algebraic ones
    Am = As[np.ix_(mirror, mirror)] * sc[None, :]
    sr = sc.copy()
    ia = np.flatnonzero(alg)
    if ia.size:
        plus = np.abs(Am[ia] - As[ia]).max(axis=1)
        minus = np.abs(Am[ia] + As[ia]).max(axis=1)
        sr[ia] = np.where(plus <= minus, 1.0, -1.0)
    # the mirror must map algebraic rows onto algebraic rows, and the centre rows and columns
    # of each parity must match in number (square halves)
    centre = mirror == np.arange(nb)
    if np.any(alg != alg[mirror]) or np.any(sr[centre] != sc[centre]):
        return None
    if np.abs(Am * sr[:, None] - As).max() > tol:
        return None
    return _half(+1, sr, sc, mirror, node, n), _half(-1, sr, sc, mirror, node, n)


def _field_signs(As: Array, nf: int, n: int, mirror: NDArray[np.int_], tol: float
                 ) -> NDArray[np.int_] | None:
    """Parity of each field from the off-diagonal couplings (breadth first from field 0)."""
    J = np.arange(n)[::-1]
    s = np.zeros(nf, dtype=int)
    s[0] = 1
    queue = deque([0])
    while queue:
        f = queue.popleft()
        for g in range(nf):
            if g == f:
                continue
            for blk in (As[f * n:(f + 1) * n, g * n:(g + 1) * n],
                        As[g * n:(g + 1) * n, f * n:(f + 1) * n]):
                if np.abs(blk).max() <= tol:
                    continue
                # interior rows only: boundary rows may carry either sign
                mb = blk[np.ix_(J, J)][1:-1]
                inner = blk[1:-1]
                sign = 1 if np.abs(mb - inner).max() <= np.abs(mb + inner).max() else -1
                want = s[f] * sign
                if s[g] == 0:
                    s[g] = want
                    queue.append(g)
                elif s[g] != want:
                    return None
    s[s == 0] = 1  # uncoupled to field 0 within the block: not reached in a strong component
    return s


def _half(parity: int, sr: Array, sc: Array, mirror: NDArray[np.int_], node: NDArray[np.int_],
          n: int) -> Half:
    nb = sr.size
    centre = mirror == np.arange(nb)
    lower = node < n - 1 - node  # j < M - j: one representative a mirror pair
    # columns: e_j + parity s e_{Jj} on pairs; the centre node where its sign is the parity
    cr = np.sort(np.r_[np.flatnonzero(lower), np.flatnonzero(centre & (sc == parity))])
    lr = np.sort(np.r_[np.flatnonzero(lower), np.flatnonzero(centre & (sr == parity))])
    return Half(parity=parity, lr=lr, lm=mirror[lr], ls=parity * sr[lr],
                cr=cr, cm=mirror[cr], cs=parity * sc[cr], cw=np.where(centre[cr], 0.5, 1.0))

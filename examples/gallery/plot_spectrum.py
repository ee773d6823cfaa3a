"""
A spectrum
==========

The Chebyshev eigenvalues of model 2 linearised about the uniform state (``biofilm eigs``)
at the figure-5 parameters on 49 nodes, each labelled by its branch. Only the eigenvalues
that passed the convergence check (the same values at two finer resolutions) are drawn;
``-Re lambda`` on a log scale, since the branches span many decades.
"""

import matplotlib.pyplot as plt
import numpy as np

import biofilm_kinetics as bk

sp = bk.spectrum(2, "uniform", preset="fig5", n=48)
converged = [e for e in sp.eigenvalues if e.converged]
print(f"{len(converged)} of {len(sp.eigenvalues)} eigenvalues converged")

fig, ax = plt.subplots()
for branch in sorted({e.branch for e in converged}):
    lam = np.array([e.value for e in converged if e.branch == branch])
    decay = np.maximum(-lam.real, 1e-18)
    ax.semilogy(np.arange(len(lam)), np.sort(decay), "o", ms=3, label=branch)
ax.set_xlabel("index within the branch (sorted)")
ax.set_ylabel("-Re lambda")
ax.set_title("model 2, fig5 parameters, uniform state, M = 48")
ax.legend(fontsize="small")
plt.show()

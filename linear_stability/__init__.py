"""Linear-stability toolkit: dispersion curves, Chebyshev eigenvalue problems, verification.

Public API:

* :func:`linear_stability.spectrum.compute_spectrum` -- labelled spectrum of a model about a
  base state (``uniform``, ``solvent``, ``steady``, ``shear``), dense or shift-invert;
* :mod:`linear_stability.analytic` -- dispersion branches, neutral / fastest wavenumbers,
  spinodal; :func:`~linear_stability.analytic.symbolic_branch_functions` compiles
  ``symbolic.dispersion``;
* :mod:`linear_stability.base_states`, :mod:`linear_stability.operators` (residual and exact
  Jacobian), :mod:`linear_stability.eigs` (solvers), :mod:`linear_stability.fourier` (normal
  modes of the continuous system), :func:`linear_stability.shear.shear_dispersion` (the
  sheared state's branches, ``biofilm dispersion --state shear``);
* :func:`linear_stability.transient.measure_rate` -- growth rate from the nonlinear system;
* :func:`linear_stability.verify.run_verification` -- the verification chain;
* :func:`linear_stability.plots.plot_dispersion`, :func:`~linear_stability.plots.plot_spectrum`,
  :func:`linear_stability.figures.make_stability_figures`.

The ``dispersion``, ``eigs`` and ``verify`` sub-commands: :mod:`biofilm_cli.stability`.
"""

__all__ = ["compute_spectrum"]


def __getattr__(name: str):  # lazy: importing the package stays cheap
    if name == "compute_spectrum":
        from linear_stability.spectrum import compute_spectrum

        return compute_spectrum
    raise AttributeError(name)

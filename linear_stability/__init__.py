"""Linear-stability toolkit: dispersion curves, Chebyshev eigenvalue problems, verification."""

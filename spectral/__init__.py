"""Numerical layer: Chebyshev collocation, IMEX time steppers, the transient solver."""

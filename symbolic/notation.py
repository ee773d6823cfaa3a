"""Shared sympy notation of the symbolic layer: coordinates, fields, parameters, wavenumbers.

Every public expression of :mod:`symbolic` is written in these objects, so other packages can
substitute values or ``lambdify`` by *name*:

* coordinates ``y`` (wall-normal, ``0 <= y <= 1``) and ``t``; ``x``, ``z`` only in the 3-D
  kinematics;
* the 1-D fields as applied functions ``phi(y, t)``, ``c(y, t)``, ``vx(y, t)``,
  ``tau_xx(y, t)``, ``tau_xy(y, t)``, ``tau_yy(y, t)``, ``tau_zz(y, t)`` (:data:`FIELDS`);
* the dimensionless parameters as plain symbols named exactly as in
  :mod:`symbolic.parameters` (``Gamma1``, ``Lambda``, ``Re_ps``, ...; :data:`P`);
* pointwise stand-ins ``gdot = d_y vx`` and ``e = d_y ve`` and the stress components
  ``tau_xx, ...`` as plain symbols (:data:`S`);
* linear stability: wavenumber ``k`` (``k = n pi``), the nutrient wavenumber ``k_c``
  (``k_c = (n + 1/2) pi``), growth rate ``s``, base states ``phi0``, ``c0``.

The symbols carry **no assumptions** on purpose: ``sympy.Symbol('Gamma1')`` built anywhere else
is the same object, so ``expr.subs({sympy.Symbol('Gamma1'): 1.0})`` works as expected.
"""

from __future__ import annotations

from types import SimpleNamespace

import sympy as sp

__all__ = [
    "FIELDS",
    "FIELD_LATEX",
    "P",
    "PARAMETER_NAMES",
    "S",
    "STRESS_COMPONENTS",
    "field_functions",
    "param",
    "t",
    "x",
    "y",
    "z",
]

x, y, z, t = sp.symbols("x y z t")

#: Names of the dimensionless parameters used by the equations (docs/model.md section 2).
PARAMETER_NAMES: tuple[str, ...] = (
    "Gamma1",
    "Gamma2",
    "N",
    "chi",
    "Lambda",
    "Lambda1",
    "a",
    "Re_s",
    "Re_ps",
    "Re_n",
    "Lambda3",
    "rho",
    "D_s",
    "K_c",
    "K_0",
    "A",
    "mu_r",
    "c_star",
    "v_shear",
)


def param(name: str) -> sp.Symbol:
    """The symbol of a dimensionless parameter (a plain ``sympy.Symbol(name)``)."""
    return sp.Symbol(name)


#: Parameter symbols as attributes: ``P.Gamma1``, ``P.Re_n``, ...; plus ``P.G`` (closure
#: modulus of model 1) and ``P.phi_v`` (the stress-equation cutoff of docs/model.md section 9).
P = SimpleNamespace(**{n: param(n) for n in PARAMETER_NAMES}, G=param("G"), phi_v=param("phi_v"))

#: The evolved 1-D fields, in the order used by the dispersion matrix.
FIELDS: tuple[str, ...] = ("phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz")
STRESS_COMPONENTS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")

FIELD_LATEX: dict[str, str] = {
    "phi": r"\phi",
    "c": "c",
    "vx": "v_x",
    "ve": "v^e_y",
    "mu": r"\mu",
    "tau_xx": r"\tau_{xx}",
    "tau_xy": r"\tau_{xy}",
    "tau_yy": r"\tau_{yy}",
    "tau_zz": r"\tau_{zz}",
}


def field_functions() -> dict[str, sp.Expr]:
    """``{name: f(y, t)}`` for every field of :data:`FIELDS` (applied undefined functions)."""
    return {name: sp.Function(name)(y, t) for name in FIELDS}


#: Pointwise symbols: stress components, velocity gradients, linear-stability quantities.
S = SimpleNamespace(
    phi=sp.Symbol("phi"),
    c=sp.Symbol("c"),
    tau_xx=sp.Symbol("tau_xx"),
    tau_xy=sp.Symbol("tau_xy"),
    tau_yy=sp.Symbol("tau_yy"),
    tau_zz=sp.Symbol("tau_zz"),
    tau_xz=sp.Symbol("tau_xz"),
    tau_yz=sp.Symbol("tau_yz"),
    gdot=sp.Symbol("gdot"),
    e=sp.Symbol("e"),
    k=sp.Symbol("k"),
    k_c=sp.Symbol("k_c"),
    s=sp.Symbol("s"),
    n=sp.Symbol("n"),
    phi0=sp.Symbol("phi0"),
    c0=sp.Symbol("c0"),
)

"""The interface of a stress form (:class:`StressForm`): what the four stress slots of the
state hold, and every term of their equations.

:class:`~spectral.biofilm.problem.BiofilmProblem` keeps the layout of the state, the protected
coefficients, the kinematics (the biomass flux ``J``, the stress velocity ``ve_c``, ``e =
d_y ve_c``, ``gdot = d_y vx``, model 1's closure ``C``) and the ``phi``, ``c``, ``vx``
equations.  What depends on the content of the slots ``tau_xx, tau_xy, tau_yy, tau_zz`` is a
:class:`StressForm`, built from the problem's ``stress_form``
(:func:`~spectral.biofilm.stress.make_stress_form`):

* ``"tau_n"``, :class:`~spectral.biofilm.stress.conservative.ConservativeStress`: the network
  stress ``tau_n = phi tau`` in conservation form ((3.4), (2.62)), every term linear in it
  implicit; the default of every run.
* ``"tau"``, :class:`~spectral.biofilm.stress.per_biomass.PerBiomassStress`: the per-biomass
  stress ``tau`` of (4.3)/(4.6), relaxation (and model 3's diffusion) implicit, the rest
  explicit; kept for studies.

A form sees the problem (``self.problem``: its grid operators ``D``, ``DZ``, ``K``, ``DK``,
``Z``, its ``slices``, ``params``, ``spec``, ``safeguards`` and :meth:`kinematics`) and is
called by it on the full system only (``subsystem = "full"``).  Its methods:

=================================  ======================================================
method                             what it gives the problem
=================================  ======================================================
:meth:`stress`                     the per-biomass ``tau`` (output; model 1's closure)
:meth:`network_stress`             ``phi tau`` (the paper's plotted stress)
:meth:`network_xy`                 ``phi tau_xy`` of the elastic force ``a d_y(phi tau_xy)``
:meth:`network_force`              the same from all the slots (default: :meth:`network_xy`)
:meth:`slots_from_stress`          the slots of a per-biomass ``tau`` (the initial state)
:meth:`closure`                    model 1's closure ``C`` (3.3), (4.5)
:meth:`conformation_margin`        > 0 where ``tau + G I`` is positive definite
:attr:`needs_kinematics`           whether ``L`` needs the kinematics at ``X*``
:meth:`linear_operator`            ``L(X*)``, from the problem's ``phi``, ``c``, ``vx`` blocks
:meth:`apply_linear`               the stress rows of ``L(X*) X``, not assembled
:meth:`rhs`                        the stress rows of ``F(X)``
:meth:`jacobian_rows`              the stress rows of ``df/dX`` (:mod:`~spectral.biofilm.jacobian`)
:meth:`force_jacobian`             ``d(a/rho) D(phi tau_xy)``: the columns of the force
:meth:`closure_chain`              model 1's ``dC`` by the state's slots, from ``dC/dtau``
:attr:`filters` / :meth:`filter`   the post-step filter of the slots (:meth:`enforce_invariants`)
:meth:`attrs`                      the form's netCDF attributes
=================================  ======================================================

A new form (e.g. a log-conformation stress) is a new subclass, registered in
:data:`~spectral.biofilm.stress.FORMS`; the problem does not change.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from spectral.chebyshev import exponential_filter

Array = NDArray[np.float64]
#: a :class:`~spectral.biofilm.problem.BiofilmProblem` (not imported: the problem imports the
#: forms)
Problem = Any
#: the state of :func:`spectral.biofilm.jacobian.jacobian_blocks` (its ``State``) and its
#: :class:`~spectral.biofilm.jacobian.JacobianBlocks`
JacobianState = Any
JacobianBlocks = Any

STRESS: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy", "tau_zz")
#: the stresses coupled by the shear rate in (4.3) (:func:`~spectral.biofilm.terms.rotation_matrix`)
ROTATED: tuple[str, ...] = ("tau_xx", "tau_xy", "tau_yy")
#: the factor of ``a e`` on each stress component in (4.3) (stretching)
STRETCH: dict[str, float] = {"tau_xx": 0.0, "tau_xy": 1.0, "tau_yy": 2.0, "tau_zz": 0.0}
#: the factors of ``(gdot, e)`` in the sources ``(0, gdot, 2 e, 0)/(Lambda1 Re_n)`` of (4.3)
SOURCE: dict[str, tuple[float, float]] = {"tau_xx": (0.0, 0.0), "tau_xy": (1.0, 0.0),
                                          "tau_yy": (0.0, 2.0), "tau_zz": (0.0, 0.0)}


class StressForm(ABC):
    """One form of the network stress in the state's stress slots (module docstring).

    ``f`` below is the problem's :meth:`~spectral.biofilm.problem.BiofilmProblem.split` of a
    state, ``kin`` its :meth:`~spectral.biofilm.problem.BiofilmProblem.kinematics` (with the
    coefficients ``kin["coef"]``), ``coef`` its
    :meth:`~spectral.biofilm.problem.BiofilmProblem.coefficients`.  The options of a form are
    keywords of its constructor; it ignores those of the other forms unless they conflict
    with it (then it raises a one-line :class:`ValueError`)."""

    #: the value of ``stress_form`` that selects the form
    name: ClassVar[str]

    def __init__(self, problem: Problem) -> None:
        self.problem = problem

    # what the slots hold ------------------------------------------------------------------

    @abstractmethod
    def stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """The per-biomass stress ``tau_ij`` of (4.3) of the state (``tau_n/phi`` of (3.4)
        in form ``tau_n``)."""

    @abstractmethod
    def network_stress(self, f: dict[str, Array]) -> dict[str, Array]:
        """``phi tau_ij`` of the state (``tau_n`` of (3.4), the paper's plotted stress)."""

    @abstractmethod
    def network_xy(self, slot_xy: Array, coef: dict[str, Array]) -> Array:
        """``phi tau_xy`` of the elastic force ``a d_y(phi tau_xy)`` of (4.3), (6.8), from the
        ``tau_xy`` slot and the coefficients of the same state."""

    def network_force(self, f: dict[str, Array], coef: dict[str, Array]) -> Array:
        """``phi tau_xy`` of the elastic force ``a d_y(phi tau_xy)`` of (4.3), (6.8) from the
        slots ``f`` (default: :meth:`network_xy`
        of the ``tau_xy`` slot; a form whose ``tau_xy`` needs every slot overrides it)."""
        return self.network_xy(f["tau_xy"], coef)

    def slots_from_stress(self, phi: Array, tau: dict[str, Array]) -> dict[str, Array]:
        """The slots that hold the per-biomass stress ``tau`` of (4.3)/(4.6) (default: ``tau``
        itself)."""
        return {name: tau[name] for name in STRESS}

    def closure(self, f: dict[str, Array]) -> Array:
        """Model 1's closure ``C = 1/2 [tr tau - G ln det(tau + G I)]`` (3.3), (4.5)
        (:func:`~spectral.biofilm.terms.closure_term` of :meth:`stress`)."""
        from spectral.biofilm import terms

        st = self.stress(f)
        return terms.closure_term(st["tau_xx"], st["tau_xy"], st["tau_yy"], st["tau_zz"],
                                  self.problem.G)

    def conformation_margin(self, f: dict[str, Array]) -> Array:
        """Positive exactly where ``tau + G I`` is positive definite: the smallest of its
        leading principal minors ``d1``, ``d2/G``, ``d3``
        (:func:`~spectral.biofilm.terms.closure_determinant_factors`), i.e. where model 1's
        closure ``ln det(tau + G I)`` of (3.3), (4.5) exists."""
        from spectral.biofilm import terms

        st = self.stress(f)
        G = self.problem.G
        d1, d2, d3 = terms.closure_determinant_factors(st["tau_xx"], st["tau_xy"],
                                                       st["tau_yy"], st["tau_zz"], G)
        return np.minimum(np.minimum(d1, d2 / G), d3)

    # the split M dX/dt + L(X*) X = F(X) -------------------------------------------------

    @property
    @abstractmethod
    def needs_kinematics(self) -> bool:
        """Whether :meth:`linear_operator` and :meth:`apply_linear` need ``kin`` at ``X*``
        (else they get ``None`` and ``coef``)."""

    @abstractmethod
    def linear_operator(self, X_star: Array, kin: dict[str, Array] | None,
                        coef: dict[str, Array], blocks: list[Array], t: float = 0.0) -> Any:
        """``L(X*)`` of the full system: the stress blocks ((3.4)/(2.62) or (4.3)/(4.6)) and
        their couplings added to the
        problem's ``blocks`` (``phi``, ``c``, ``vx``) and the growth integral's zero block;
        an operator of :mod:`spectral.biofilm.blocks`."""

    @abstractmethod
    def apply_linear(self, X_star: Array, kin: dict[str, Array] | None,
                     coef: dict[str, Array], f: dict[str, Array], out: dict[str, Array]
                     ) -> None:
        """The stress rows ((3.4)/(2.62) or (4.3)/(4.6)) of ``L(X*) X`` into ``out`` (``f``:
        the fields of ``X``)."""

    @abstractmethod
    def rhs(self, f: dict[str, Array], kin: dict[str, Array], out: dict[str, Array]) -> None:
        """The stress rows ((3.4)/(2.62) or (4.3)/(4.6)) of ``F(X)`` into ``out`` (``kin`` at
        ``X``)."""

    # the Jacobian (spectral.biofilm.jacobian) --------------------------------------------

    @abstractmethod
    def jacobian_rows(self, st: JacobianState, out: JacobianBlocks) -> None:
        """The stress rows ((3.4)/(2.62) or (4.3)/(4.6)) of ``df/dX`` of ``f = F(X) - L(X) X``
        into ``out``."""

    @abstractmethod
    def force_jacobian(self, st: JacobianState, scale: Array) -> dict[str, Array]:
        """``d/d(col)`` of ``scale phi tau_xy`` (``scale = (a/rho) D``): the blocks of the
        elastic force of (4.3), (6.8) in the ``vx`` rows, by column field."""

    @abstractmethod
    def closure_chain(self, f: dict[str, Array], dC: dict[str, Array]
                      ) -> tuple[Array, dict[str, Array]]:
        """Model 1's ``(dC/dphi, dC/d(slot))`` of the closure (3.3), (4.5), pointwise, from
        ``dC/dtau`` (the derivative
        by the per-biomass stress of :meth:`stress`)."""

    # after a step, output -----------------------------------------------------------------

    @property
    def filters(self) -> bool:
        """Whether :meth:`filter` changes the stress after a step (default: no)."""
        return False

    def filter(self, X: Array) -> None:
        """Filter the stress slots of ``X`` in place (called when :attr:`filters`)."""
        raise NotImplementedError(f"stress form {self.name!r} has no post-step filter")

    def filter_slots(self, X: Array) -> None:
        """The exponential filter of order ``stress_filter_order`` on every stress slot of
        ``X``, in place ((3.4)'s slots; :func:`~spectral.chebyshev.exponential_filter`, in the
        computational coordinate; :class:`~spectral.biofilm.safeguards.Safeguards`)."""
        pb = self.problem
        F = exponential_filter(pb.M, pb.safeguards.stress_filter_order)
        for name in STRESS:
            sl = pb.slices[name]
            X[sl] = F @ X[sl]

    @abstractmethod
    def attrs(self) -> dict[str, Any]:
        """The form's netCDF attributes (``stress_form``, ``stress_advection`` and its
        options)."""

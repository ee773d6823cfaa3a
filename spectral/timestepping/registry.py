"""Base class of the time-stepping schemes and the registry mapping names to scheme classes.

A scheme is a small class holding its coefficients, its order and its reference; it is
registered with ``@register_scheme("name")`` and looked up with :func:`get_scheme`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from spectral.timestepping.problem import Array
from spectral.timestepping.system import ImplicitSystem


@dataclass
class StepResult:
    """A computed (not yet accepted) step ``t -> t_new``."""

    t_new: float
    X_new: Array
    #: local error estimate (state vector) or ``None`` if the step has none
    error: Array | None
    #: the estimate scales like ``h**error_order`` (``p_hat + 1``)
    error_order: int
    #: order of the method used for this step (lower during a multistep start-up)
    order: int
    data: dict[str, Any] = field(default_factory=dict)


class Scheme(ABC):
    """An IMEX scheme for ``M dX/dt + L(X*) X = F(X, t)`` (see :mod:`.problem`)."""

    name: ClassVar[str] = ""
    #: order of accuracy
    order: ClassVar[int] = 0
    #: ``True`` if :meth:`attempt` returns an error estimate (adaptive stepping possible)
    has_error_estimate: ClassVar[bool] = False
    #: order of the embedded solution of the error estimate (``None``: no embedded pair)
    embedded_order: ClassVar[int | None] = None
    #: how the error is estimated when there is no embedded pair (``""``: no estimate)
    estimate_kind: ClassVar[str] = ""
    #: kind of scheme, for listings (e.g. "IMEX multistep")
    family: ClassVar[str] = ""
    #: literature reference of the coefficients (short form)
    reference: ClassVar[str] = ""

    @classmethod
    def summary(cls) -> str:
        """One line: name, order, embedded order (or the kind of estimate), family, reference."""
        if cls.embedded_order is not None:
            est = f"embedded order {cls.embedded_order}"
        else:
            est = cls.estimate_kind or ("error estimate" if cls.has_error_estimate else
                                        "no error estimate")
        return f"{cls.name:8s} order {cls.order}, {est}; {cls.family}; {cls.reference}"

    def __init__(self, system: ImplicitSystem) -> None:
        self.system = system

    @abstractmethod
    def start(self, t0: float, X0: Array) -> None:
        """Reset the scheme's memory to the initial state."""

    @abstractmethod
    def attempt(self, t: float, X: Array, h: float, estimate: bool) -> StepResult:
        """Compute a step of size ``h`` from ``(t, X)``; with ``estimate``, an error estimate."""

    def accept(self, result: StepResult) -> None:  # noqa: B027 - optional hook
        """Record an accepted step (multistep schemes store history here)."""

    @property
    def first_step_order(self) -> int:
        """Order of the first step (1 for multistep start-up, ``order`` otherwise)."""
        return self.order

    def max_growth(self) -> float:
        """Largest step-size ratio ``h_new/h`` the scheme tolerates (zero-stability)."""
        return 5.0

    def startup_step(self, h: float, time_scale: float) -> float:
        """Step to take in fixed-step mode when the nominal step is ``h`` (start-up ramp)."""
        return h


S = TypeVar("S", bound=type[Scheme])
_REGISTRY: dict[str, type[Scheme]] = {}


def register_scheme(name: str) -> Callable[[S], S]:
    """Class decorator: register a :class:`Scheme` subclass under ``name``."""

    def decorate(cls: S) -> S:
        if name in _REGISTRY:
            raise ValueError(f"scheme name {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorate


def available_schemes() -> tuple[str, ...]:
    """Registered scheme names, sorted."""
    return tuple(sorted(_REGISTRY))


def get_scheme(name: str) -> type[Scheme]:
    """The scheme class registered as ``name`` (case-insensitive)."""
    key = str(name).lower()
    if key not in _REGISTRY:
        raise ValueError(
            f"unknown time-stepping scheme {name!r}; valid names: {', '.join(available_schemes())}"
        )
    return _REGISTRY[key]

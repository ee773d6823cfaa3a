"""How an option of a run is declared once, and how a bad value is reported.

* :func:`option`: a :func:`dataclasses.field` of :class:`~spectral.biofilm.options.RunOptions`
  with its command-line flag (:class:`Flag`: the flag, its help, choices, the parser of its
  text, the default as the help shows it) in the field's metadata, or, for an option that only
  Python takes (a callable, a map, a policy object), the reason it has no flag.  ``biofilm
  run`` builds its parser from these (:func:`biofilm_cli.run.add_run`); nothing else names
  the flags.
* :class:`OptionError`: a :class:`ValueError` that knows the field, the value and what is
  allowed; ``str()`` names the options as Python does (``t_end = -1.0 must be ...``),
  :meth:`OptionError.render` with the flags (``--t-end -1.0 must be ...``).
* :func:`parse_times`, :func:`parse_names`: the comma-separated lists of the flags.

No numpy here: the command line imports this before it limits the BLAS threads.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

#: ``{name}``, ``{name=value}`` and ``{no name}`` in the text of an :class:`OptionError`
_REFERENCE = re.compile(r"\{(no )?(\w+)(?:=([^{}]*))?\}")


class OptionError(ValueError):
    """An invalid option: ``field`` (a :class:`~spectral.biofilm.options.RunOptions` field),
    ``value`` (as given) and ``allowed`` (what it must be, a phrase).

    The message is ``"<field> = <value> <allowed>"`` (``head``; without it ``allowed`` is the
    whole message).  ``allowed`` names other options as ``{name}`` (the name), ``{name=v}``
    (the option set to ``v``) or ``{no name}`` (the option not given), so that one message
    reads in Python's names (``str(exc)``: ``t_end = 1``, ``dt=None``) or in the flags
    (:meth:`render`: ``--t-end 1``, ``no --dt``).  ``shown``: the value as written in the
    message (default ``repr(value)``).
    """

    def __init__(self, field: str, value: Any, allowed: str, *, shown: str | None = None,
                 head: bool = True) -> None:
        self.field, self.value, self.allowed, self.head = field, value, allowed, head
        self.shown = repr(value) if shown is None else shown
        super().__init__(self.render())

    def __reduce__(self) -> tuple[Any, ...]:  # pickled by value (e.g. from a sweep worker)
        return (_option_error, (self.field, self.value, self.allowed, self.shown, self.head))

    def render(self, flag: Callable[[str], str] | None = None) -> str:
        """The message with every option named by ``flag(name)`` (the command line's flag;
        ``None``: the Python names)."""
        def named(name: str) -> str:
            return name if flag is None else flag(name)

        def assigned(name: str, value: str) -> str:
            return f"{name} = {value}" if flag is None else f"{flag(name)} {value}"

        def reference(m: re.Match[str]) -> str:
            unset, name, value = m.groups()
            if unset:
                return f"{name}=None" if flag is None else f"no {flag(name)}"
            return named(name) if value is None else assigned(name, value)

        text = _REFERENCE.sub(reference, self.allowed)
        if not self.head:
            return text
        sep = "" if text[:1] in (":", ";", ",") else " "
        return f"{assigned(self.field, self.shown)}{sep}{text}"


def _option_error(field: str, value: Any, allowed: str, shown: str, head: bool) -> OptionError:
    return OptionError(field, value, allowed, shown=shown, head=head)


@dataclass(frozen=True)
class Flag:
    """The command-line flag of an option.

    ``help``: what it does; ``default``: the default as the help shows it (``None``: the
    field's own default, written out; else a phrase for a default that is resolved later, by
    the grid, the step control or the preset); ``parse``: text -> value (``int``, ``float``,
    :func:`parse_times`, ...; ``None`` with ``choices``: the text itself); ``group``: flags of
    one group exclude each other; ``declared_elsewhere``: the flag belongs to another set of
    options (``--preset``: the parameters), ``biofilm run`` only passes its value on."""

    flag: str
    help: str
    default: str | None = None
    parse: Callable[[str], Any] | None = None
    choices: Sequence[str] | None = None
    metavar: str | None = None
    group: str | None = None
    declared_elsewhere: bool = False


def option(default: Any, flag: Flag | None = None, *, programmatic: str | None = None) -> Any:
    """A field with its :class:`Flag` in the metadata (``"flag"``), or the reason it has none
    (``programmatic``: Python only, e.g. a callable)."""
    if (flag is None) == (programmatic is None):
        raise TypeError("give an option either its flag or the reason it has none")
    metadata = {"flag": flag} if flag is not None else {"programmatic": programmatic}
    return dataclasses.field(default=default, metadata=metadata)


def flag_of(field: dataclasses.Field[Any]) -> Flag | None:
    """The :class:`Flag` of a field (``None``: Python only)."""
    return field.metadata.get("flag")


def flags(cls: type) -> dict[str, Flag]:
    """The flags of the options ``cls`` declares, by field name, in the order of the fields."""
    return {f.name: flag for f in dataclasses.fields(cls) if (flag := flag_of(f)) is not None}


def help_text(flag: Flag, default: Any) -> str:
    """The help of ``flag`` with its default (``default``: the field's own, shown unless the
    flag gives the text of a resolved one), e.g. ``"(default: front)"`` at its end."""
    return f"{flag.help} (default: {flag.default if flag.default is not None else default})"


def _items(text: str, what: str) -> list[str]:
    items = [x.strip() for x in text.split(",")]
    if any(items) and not all(items):
        raise ValueError(f"'{text}' has an empty item; give comma-separated {what}")
    return [x for x in items if x]


def parse_times(text: str) -> list[float]:
    """``T1,T2,...`` (no times for ``","``: the command says it needs one; an empty item
    among times is refused, not dropped; ``nan``/``inf`` are left to the command's check of
    finite numbers)."""
    items = _items(text, "times (T1,T2,...)")
    try:
        return [float(x) for x in items]
    except ValueError:
        raise ValueError(f"expected comma-separated times, got '{text}'") from None


def parse_names(text: str) -> list[str]:
    """``F1,F2,...``: at least one name, no empty item."""
    names = _items(text, "field names (F1,F2,...)")
    if not names:
        raise ValueError("expected comma-separated field names")
    return names

"""``--help`` of every sub-command (issue 15): a one-line description, a help text for every
option, the default of every option that has one, no development-log wording."""

from __future__ import annotations

import argparse
import re

import pytest

from biofilm_cli.main import build_parser

PARSER = build_parser()
COMMANDS = PARSER.parse_args(["params"]).commands

#: wording of a development log, not of a user's manual
DEVLOG = re.compile(r"\b(issue|session|that day|the old default|default before|formerly|"
                    r"used to be|was:|no longer|audit)\b", re.IGNORECASE)


def _options(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions
            if not isinstance(a, (argparse._HelpAction, argparse._VersionAction))]


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_option_has_help_with_its_default(name: str) -> None:
    p = COMMANDS[name]
    assert p.description and "\n" not in p.description.strip()
    text = p.format_help()
    assert not DEVLOG.search(text), DEVLOG.search(text)
    for a in _options(p):
        flag = a.option_strings[0] if a.option_strings else a.dest
        assert a.help, f"biofilm {name} {flag} has no help"
        default = p.get_default(a.dest)
        if default in (None, False, [], argparse.SUPPRESS):
            continue
        assert "default" in a.help.lower(), f"biofilm {name} {flag}: default {default!r} unsaid"
        # the default the help names is the parser's (e.g. "default 64", "default: fig5")
        shown = str(default).lower()
        assert shown in a.help.lower(), f"biofilm {name} {flag}: help does not say {shown}"


def test_top_level_help_is_clean() -> None:
    text = PARSER.format_help()
    assert not DEVLOG.search(text)
    for name in COMMANDS:
        assert name in text

"""The documentation and the sources speak to a reader outside the project: no reference to
an issue tracker users cannot see (``issue 17``, ``issue #18``, ``#18``), no scratch path
(``/tmp/...``) and no absolute home or venv path of one machine.  CHANGELOG.md (history) is
exempt."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {"tests", "out", "build", "dist", "__pycache__", "node_modules"}

#: what must not appear, by what it is
PATTERNS: dict[str, re.Pattern[str]] = {
    "issue number": re.compile(r"\bissues?\s+#?\d+", re.I),
    # "#18" as a reference: after a blank, "(", "[" or "," and before a blank or punctuation
    # (not "#include", "#0072B2", "&#38;", a heading "# ..." or "x#1")
    "#N reference": re.compile(r"(?:^|(?<=[\s(\[,;]))#\d{1,5}(?=[\s).,;:\]]|$)", re.M),
    "scratch path": re.compile(r"(?<![\w.~$])/tmp/"),
    "home path": re.compile(r"(?<![\w.~$])/(?:home|root|Users|work)/[\w.-]"),
    "venv path": re.compile(r"(?<![\w.~$])/[\w./+-]*(?:venv|virtualenvs?|site-packages)[\w.-]*/"),
}


def documents() -> list[Path]:
    docs = [ROOT / "README.md", ROOT / "figures" / "README.md", ROOT / "benchmarks" / "README.md"]
    docs += sorted((ROOT / "docs").glob("*.md"))
    docs += sorted(p for p in ROOT.rglob("*.py")
                   if not any(part in SKIP_DIRS or part.startswith(".") or
                              part.endswith(".egg-info")
                              for part in p.relative_to(ROOT).parts[:-1]))
    return [p for p in docs if p.exists()]


def findings(text: str) -> list[str]:
    out = []
    for lineno, line in enumerate(text.splitlines(), 1):
        for what, pattern in PATTERNS.items():
            for m in pattern.finditer(line):
                out.append(f"{lineno}: {what}: {m.group(0)!r} in {line.strip()[:100]!r}")
    return out


@pytest.mark.parametrize("path", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_tracker_numbers_or_machine_paths(path: Path) -> None:
    found = findings(path.read_text(encoding="utf-8"))
    assert not found, f"{path.relative_to(ROOT)}:\n" + "\n".join(found)


@pytest.mark.parametrize("text", [
    "see issue 17", "(Issue #18, benchmark 2)", "issues 14", "fixed in #32.", "(#7)",
    "[#12]", "script: `/tmp/dev/conv.py`", "python3 -m venv /work/peers-venv",
    "/home/alice/.venv/bin/python", "/opt/env/lib/python3.11/site-packages/numpy",
])
def test_the_patterns_catch(text: str) -> None:
    assert findings(text)


@pytest.mark.parametrize("text", [
    "#include <stdio.h>", 'color="#0072B2"', 'c = "#999999"', "# A heading", "## 7. Results",
    "x = a#1", "&#38;", "tissue 3 of the study", "$PEERS_VENV/bin/pip install", "a/tmp/b",
    "/usr/lib/x86_64-linux-gnu", "`../peers-venv`", "tempfile.mkdtemp()", "issues with M",
])
def test_legitimate_text_passes(text: str) -> None:
    assert not findings(text)

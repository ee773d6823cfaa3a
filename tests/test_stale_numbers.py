"""Every measured number has one home: the table of the benchmark or study that measures it,
with its commit (benchmarks/README.md, figures/README.md, the results files a study or
``biofilm figures`` writes beside them, and CHANGELOG.md, which is history).  Prose elsewhere
and docstrings point to those tables instead of copying the number, so that a number cannot
go stale in one place while its table moves on.

The check: a docstring or ``#:`` attribute comment of a package (.py), or a Markdown file
outside those homes (README.md, docs/, tests/, examples/), fails when it holds

* a date (``2026-12-22``: a measurement's date belongs to its table; no dates in code), or
* the word "measured" (or "measuring", "measurement") with a number in the same clause
  (``measured 25``, ``8.1 s (measured ...)``).

Files that still hold such numbers are listed in :data:`KNOWN` with their count: the check
fails for any other file and when a listed file gains one (a ratchet; lower a count when you
move numbers to their table, remove the entry when the file is clean).

Not caught: a copied number that carries neither (``takes 8.1 s``); the review of a change
has to see those.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the packages whose docstrings are checked
PACKAGES = ("symbolic", "spectral", "linear_stability", "comparison", "sweep",
            "biofilm_kinetics", "biofilm_cli", "figure_style")
#: the homes of measured numbers (relative paths; a folder: everything under it)
HOMES = ("CHANGELOG.md", "benchmarks", "figures")
SKIP_PARTS = {"out", "build", "dist", "_build", "generated", "auto_examples", "node_modules"}

#: the files not yet cleaned, with how many dates / "measured" numbers they hold
KNOWN: dict[str, int] = {
    "docs/model.md": 3,
    "docs/transient.md": 32,
}

DATE = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")
#: a number standing alone: not part of a name (``fig1``), an equation number (``(4.2)``) or
#: a version or section (``3.11``, ``s. 6`` are caught only with a "measured" beside them)
_NUM = r"(?<![\w.(/-])\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w)/]|\.\d)"
#: "measured" and a number in one clause (no sentence or clause mark between them), either way
MEASURED = re.compile(
    r"\bmeasur(?:ed|ing|ement)\b:?(?:[^.;:!?]|\.(?=\d|\w))*?" + _NUM
    + r"|" + _NUM + r"(?:[^.;:!?]|\.(?=\d))*?\bmeasured\b", re.I)
MAX_SPAN = 80  # characters from the word to the number: one clause, not the paragraph


def findings(text: str, first_line: int = 1) -> list[str]:
    """The dates and "measured" numbers of ``text`` as ``line: what: match`` strings."""
    flat = text.replace("\n", " ")  # one clause may wrap; offsets stay those of ``text``
    out = []
    for what, pattern in (("date", DATE), ("measured number", MEASURED)):
        for m in pattern.finditer(flat):
            if what == "measured number" and len(m.group(0)) > MAX_SPAN:
                continue
            line = first_line + text.count("\n", 0, m.start())
            out.append(f"{line}: {what}: {' '.join(m.group(0).split())!r}")
    return out


def docstrings(path: Path) -> Iterator[tuple[int, str]]:
    """``(first line, text)`` of every docstring and ``#:`` comment block of a module."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                yield body[0].lineno, body[0].value.value
    block: list[str] = []
    start = 0
    for lineno, line in enumerate(source.splitlines() + [""], 1):
        stripped = line.strip()
        if stripped.startswith("#:") or (" #: " in line and not stripped.startswith("#")):
            if not block:
                start = lineno
            block.append(stripped.split("#:", 1)[1])
        elif block:
            yield start, "\n".join(block)
            block = []


def _skipped(rel: Path) -> bool:
    return any(p in SKIP_PARTS or p.startswith(".") or p.endswith(".egg-info")
               for p in rel.parts[:-1])


def python_files() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if not _skipped(p.relative_to(ROOT)))


def markdown_files() -> list[Path]:
    out = []
    for p in sorted(ROOT.rglob("*.md")):
        rel = p.relative_to(ROOT)
        if _skipped(rel) or any(rel == Path(h) or Path(h) in rel.parents for h in HOMES):
            continue
        out.append(p)
    return out


def _message(path: Path, found: list[str]) -> str:
    return (f"{path.relative_to(ROOT)}: a measured number belongs in its study's table "
            "(benchmarks/README.md, figures/README.md); point to it:\n" + "\n".join(found))


@pytest.mark.parametrize("path", python_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_docstrings_point_to_the_tables(path: Path) -> None:
    found = [f for line, text in docstrings(path) for f in findings(text, line)]
    known = KNOWN.get(path.relative_to(ROOT).as_posix(), 0)
    assert len(found) <= known, _message(path, found)


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_prose_points_to_the_tables(path: Path) -> None:
    found = findings(path.read_text(encoding="utf-8"))
    known = KNOWN.get(path.relative_to(ROOT).as_posix(), 0)
    assert len(found) <= known, _message(path, found)


def test_known_files_exist() -> None:
    missing = [k for k in KNOWN if not (ROOT / k).exists()]
    assert not missing, f"KNOWN lists files that are gone (remove them): {missing}"


def test_the_scope() -> None:
    md = {p.relative_to(ROOT).as_posix() for p in markdown_files()}
    assert "README.md" in md and "docs/model.md" in md
    assert not {"CHANGELOG.md", "benchmarks/README.md", "figures/README.md"} & md
    assert ROOT / "spectral" / "chebyshev.py" in python_files()


@pytest.mark.parametrize("text", [
    "measured 2026-12-22 on fig1",
    "the default run takes 8.1 s (measured on 2 cores)",
    "30 matrices of 8 (n+1)^2 bytes, measured 25; 60 on the front grid",
    "our runs are then ~40 % slower (measured in sweep/runner.py)",
    "measured on the single grid, M = 96, it drifts by\n~1e-12 per step",
    "Measured: 5.6e-9 at worst",
])
def test_the_check_catches(text: str) -> None:
    assert findings(text)


@pytest.mark.parametrize("text", [
    "the timing is measured in benchmarks/fig1_three_models.py",
    "the front step limit of the adaptive default is measured, not derived",
    "each preset's values, measured to meet the target (benchmarks/README.md, 'phi and c')",
    "the field whose wall-mode amplitude is measured (default: the dominant field)",
    "measured in the table of fig1, see (4.2)",
    "within 1e-6 of a converged reference at t = 20, 60, 200",
    "Python 3.11, numpy 2.4",
])
def test_legitimate_text_passes(text: str) -> None:
    assert not findings(text)

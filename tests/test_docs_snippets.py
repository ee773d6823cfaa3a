"""The code blocks of README.md and docs/*.md run as written.

Every ``python``/``bash`` block carries a marker on the line before it, an HTML comment
(invisible on GitHub and in the Sphinx site):

* ``<!-- snippet: run -->``: run here, in the default suite (cheap settings);
* ``<!-- snippet: slow -->``: run here under ``-m slow`` (``.ci/run`` runs these too);
* ``<!-- snippet: ci-setup -->``, ``<!-- snippet: ci-test -->``: the README's install and
  test commands, which ``.ci/run`` executes exactly as written in a fresh virtual
  environment (running them here would install into, and test, the running suite);
* ``<!-- snippet: skip (REASON) -->``: not run, with the reason (a cluster recipe).

A Python block is saved as a script and run by a fresh interpreter (as a user would; a
script that starts Dask workers needs the ``__main__`` guard), a shell block by ``bash -e``
with ``biofilm`` being this checkout's ``python -m biofilm_cli``, both in a scratch
directory where ``examples/`` is the repository's.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"^<!--\s*snippet:\s*(run|slow|skip|ci-setup|ci-test)\b(.*?)-->\s*$")
FENCE = re.compile(r"^```\s*([\w-]*)\s*$")
LANGUAGES = {"python": "python", "py": "python", "bash": "bash", "sh": "bash",
             "shell": "bash"}
TIMEOUT = 600  # s, a hung snippet fails instead of stalling the suite


@dataclass(frozen=True)
class Snippet:
    path: Path
    line: int  # of the opening fence
    language: str  # "python" or "bash"
    kind: str | None  # the marker, None if there is none
    reason: str
    code: str

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(ROOT).as_posix()}:{self.line}"


def documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def snippets(path: Path) -> list[Snippet]:
    """The python/bash fenced blocks of a Markdown file, each with the marker before it."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == "```"),
                   len(lines))
        language = LANGUAGES.get(m.group(1).lower())
        if language is not None:
            before = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), "")
            mark = MARKER.match(before.strip())
            out.append(Snippet(path, i + 1, language, mark.group(1) if mark else None,
                               mark.group(2).strip() if mark else "",
                               "\n".join(lines[i + 1:end]) + "\n"))
        i = end + 1
    return out


ALL = [s for p in documents() for s in snippets(p)]


def _params(kinds: set[str]) -> list:
    """One test per distinct block (the same command in two pages runs once)."""
    seen: set[str] = set()
    out = []
    for s in ALL:
        if s.kind in kinds and s.code not in seen:
            seen.add(s.code)
            out.append(pytest.param(s, id=s.id,
                                    marks=[pytest.mark.slow] if s.kind == "slow" else []))
    return out


def test_every_block_is_marked() -> None:
    unmarked = [s.id for s in ALL if s.kind is None]
    assert not unmarked, ("a python/bash block without a snippet marker (run, slow, skip "
                          f"(reason), ci-setup, ci-test): {unmarked}")
    assert all(s.reason for s in ALL if s.kind == "skip"), "a skipped block names its reason"


def test_the_readme_setup_and_test_commands() -> None:
    readme = snippets(ROOT / "README.md")
    setup = [s for s in readme if s.kind == "ci-setup"]
    test = [s for s in readme if s.kind == "ci-test"]
    assert len(setup) == 1 and len(test) == 1, "one install block and one test block"
    # a Debian/Ubuntu system Python refuses pip outside a virtual environment
    assert re.search(r"python3? -m venv \S+ && \. \S+/bin/activate", setup[0].code)
    assert "pip install -e" in setup[0].code and "pytest" in test[0].code


def test_scripts_that_start_workers_have_the_main_guard() -> None:
    for s in ALL:
        if s.language == "python" and re.search(r"local_cluster|LocalCluster|Client\(", s.code):
            assert 'if __name__ == "__main__":' in s.code, s.id


def _environment(tmp: Path) -> dict[str, str]:
    bin_dir = tmp / ".bin"
    bin_dir.mkdir()
    shim = bin_dir / "biofilm"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m biofilm_cli "$@"\n')
    shim.chmod(0o755)
    env = dict(os.environ)
    env.update(PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(":"),
               PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", MPLBACKEND="Agg",
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return env


@pytest.mark.parametrize("snippet", _params({"run", "slow"}))
def test_snippet_runs(snippet: Snippet, tmp_path: Path) -> None:
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    env = _environment(tmp_path)
    if snippet.language == "python":
        script = tmp_path / "snippet.py"
        command = [sys.executable, str(script)]
    else:
        script = tmp_path / "snippet.sh"
        command = ["bash", "-e", "-o", "pipefail", str(script)]
    script.write_text(snippet.code)
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, (f"{snippet.id} exited {done.returncode}:\n{snippet.code}\n"
                                  f"--- stdout\n{done.stdout[-3000:]}\n"
                                  f"--- stderr\n{done.stderr[-3000:]}")

"""``python -m biofilm_cli`` and ``python -m biofilm_cli.main`` run the same command line.

Run as ``__main__``, ``biofilm_cli/main.py`` used to be a second copy of the module next to the
``biofilm_cli.main`` the sub-commands imported their ``CLIError`` from, so a user error of
``run``, ``compare`` or ``figures`` ended in a traceback (exit 1) instead of one line (exit 2).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*argv: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=120)


@pytest.mark.parametrize("module", ["biofilm_cli", "biofilm_cli.main"])
def test_version(module: str) -> None:
    res = _run(module, "--version")
    assert res.returncode == 0 and res.stdout.startswith("biofilm-kinetics ")


@pytest.mark.parametrize(("module", "argv", "message"), [
    ("biofilm_cli.main", ["run", "--model", "2", "--out", "never.nc"],
     "--t-end is required without --preset"),
    ("biofilm_cli.main", ["compare", "--out-dir", "never", "--jobs", "0"],
     "--jobs must be >= 1, got 0"),
    ("biofilm_cli", ["eigs", "--model", "4", "--state", "uniform"],
     "--model = '4' is not one of 1, 2, 3"),
])
def test_user_error_is_one_line(module: str, argv: list[str], message: str) -> None:
    res = _run(module, *argv)
    assert res.returncode == 2 and res.stderr == f"biofilm: error: {message}\n"

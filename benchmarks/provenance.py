"""The header line every benchmark prints: date, commit, machine, library versions."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess

import numpy as np


def commit() -> str:
    """The short commit of the working tree (``unknown`` outside git)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):  # pragma: no cover
        return "unknown"


def machine_line(threads_variable: str, repeat: int, what: str) -> str:
    """``date, commit, machine, cores, Python, numpy, THREADS=..., best of N <what>``."""
    return (f"{datetime.date.today()}, commit {commit()}, {platform.machine()}, "
            f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy "
            f"{np.__version__}, {threads_variable}={os.environ.get(threads_variable, '')}, "
            f"best of {repeat} {what}")

"""A seeded fuzz of the command line: random and adversarial calls of ``biofilm run``,
``compare``, ``dispersion``, ``eigs``, ``sweep``, ``params`` and ``derive``, each run in a
subprocess (``python -m biofilm_cli``; ``sweep`` and ``compare``) or in this process
(``biofilm_cli.main.main(argv)``, output captured, an alarm as the timeout; the others, to
save the interpreter's start-up on a loaded machine, ``--subprocesses`` for all), and its
outcome classified.

Classes (``classify``):

* ``ok``: exit 0 and valid output (JSON parses without NaN, no ``nan`` in a table, a run's
  file opens with status ``completed``, finite fields and the inputs it was given, a sweep's
  index all ``completed``/``stopped``);
* ``usage``: exit 2 with one line ``biofilm...: error: ...`` that names a flag or a parameter
  of the call;
* ``numerical``: exit 3 with one line (``run stopped``/``failed``/``N of M points failed``);
* ``interrupted``: never produced here (no signals);
* ``defect:<what>``: a traceback, another exit status, a message of more than one line, an
  error that names nothing of the call, NaN in the output, a hang (timeout), an existing file
  changed by a refused call, an input recorded other than given, exit 0 with a failure.

``python -m benchmarks.fuzz_cli [--seed S] [--calls N] [--timeout T] [--only FAMILY]`` prints
one line per call and the table of counts per class (benchmarks/README.md, "Command-line
fuzz", has the table of a run with its commit).  Scratch files go to a temporary directory.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

#: The seed of the table in benchmarks/README.md.
SEED = 20261225

PRESETS = ("fig1", "fig3", "fig5", "fig6", "fig8", "fig9")

#: Parameters and a valid value range (log-uniform) for random ``--set``s.
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "Lambda": (1e-8, 1e-5), "Lambda1": (1.0, 1e4), "chi": (0.3, 0.8), "N": (100.0, 1e4),
    "mu_r": (1e-5, 3.0), "A": (1.0, 1e4), "K_c": (0.01, 1.0), "K_0": (0.1, 2.0),
    "D_s": (0.5, 5.0), "phi_b": (0.05, 0.4), "y_i": (0.15, 0.5), "phi_v": (1e-4, 1e-2),
    "a": (0.5, 1.0), "v_shear": (0.1, 10.0), "Re_n": (1e-6, 1e-3), "si.h": (1e-4, 5e-4),
}

#: Values that no parameter or flag should take silently.
BAD_NUMBERS = ("nan", "inf", "-inf", "-1", "0", "1e308", "-1e-300", "abc", "", "1e", "0x10",
               "1_0", " 3", "--", "1,2")


#: ``compare`` runs three models and draws its figures (~15 s of CPU), ``sweep`` starts a
#: LocalCluster (~7 s of CPU, 55 s on a machine with a load of 20): a longer timeout.
LONG_TIMEOUT_FACTOR = 3


@dataclass
class Call:
    family: str
    argv: list[str]
    out: str | None = None  # the output a successful call writes (file or directory)
    kind: str = "plain"  # plain | json | run | compare | sweep
    expect: dict[str, Any] = field(default_factory=dict)  # inputs to find in a run's file
    guard: str | None = None  # an existing file a refused call must not change


def _num(rng: random.Random, lo: float, hi: float) -> str:
    return f"{math.exp(rng.uniform(math.log(lo), math.log(hi))):.4g}"


def _sets(rng: random.Random, n: int, bad: bool) -> tuple[list[str], dict[str, float]]:
    argv: list[str] = []
    given: dict[str, float] = {}
    for name in rng.sample(sorted(PARAM_RANGES), n):
        if bad and rng.random() < 0.5:
            choice = rng.random()
            if choice < 0.6:
                argv += ["--set", f"{name}={rng.choice(BAD_NUMBERS)}"]
            elif choice < 0.8:
                argv += ["--set", rng.choice(["nope=1", "lambda=1", "=3", "Lambda", "si.x=2",
                                              "Lambda==1", "phi_b=0.2=3"])]
            else:
                argv += ["--set", f"{name}={rng.choice(['-5', '1e9', '-1e-9', '0'])}"]
        else:
            lo, hi = PARAM_RANGES[name]
            v = _num(rng, lo, hi)
            argv += ["--set", f"{name}={v}"]
            given[name] = float(v)
    return argv, given


def gen_run(rng: random.Random, i: int, tmp: Path) -> Call:
    bad = rng.random() < 0.45
    model = rng.choice(["1", "2", "3"])
    out = tmp / f"run{i}.nc"
    argv = ["run", "--model", model, "--quiet"]
    preset = rng.choice([*PRESETS, None])
    if preset:
        argv += ["--preset", preset]
    w = rng.choice(["0.05", "0.06", "0.08"])
    argv += ["--set", f"w={w}"]
    grid = "single" if rng.random() < 0.75 else "front"
    n = rng.choice([40, 48, 56, 64]) if grid == "single" else rng.choice([64, 80, 96])
    t_end = rng.choice([0.01, 0.02, 0.05, 0.1])
    argv += ["--grid", grid, "--n", str(n), "--t-end", f"{t_end:g}"]
    expect: dict[str, Any] = {"M": n, "t_end": t_end, "param_w": float(w), "model": int(model)}
    sets, given = _sets(rng, rng.randint(0, 2), bad)
    argv += sets
    expect.update({f"param_{k}": v for k, v in given.items()})
    r = rng.random()
    if r < 0.3:
        dt = rng.choice([0.001, 0.005, 0.01])
        argv += ["--dt", f"{dt:g}"]
        expect["dt"] = dt
    elif r < 0.45:
        argv += ["--rtol", _num(rng, 1e-4, 1e-2)]
    if rng.random() < 0.3:
        argv += ["--scheme", rng.choice(["sbdf1", "sbdf2", "sbdf3", "sbdf4"])]
    if rng.random() < 0.25:
        argv += ["--save-every", f"{t_end / rng.choice([2, 4, 5]):g}"]
    if rng.random() < 0.2:
        argv += ["--stress-rotation", rng.choice(["explicit", "implicit"])]
    if rng.random() < 0.15:
        argv += ["--stress-form", rng.choice(["tau", "tau_n"])]
    guard = None
    if bad:
        k = rng.randrange(12)
        if k == 0:
            argv += ["--n", rng.choice(["0", "-5", "8", "1.5", "1e9", "abc", "15"])]
        elif k == 1:
            argv += ["--t-end", rng.choice(BAD_NUMBERS)]
        elif k == 2:
            argv += ["--dt", rng.choice(["0", "-0.1", "nan", "inf", "10", "1e-300"])]
        elif k == 3:
            argv += ["--rtol", rng.choice(["0", "-1", "nan", "2", "1e-30"])]
        elif k == 4:
            argv += ["--save-times", rng.choice(["0.5,0.1", "-1", "1,,2", "nan", "100", ","])]
        elif k == 5:
            argv += ["--scheme", rng.choice(["sbdf5", "", "SBDF2", "rk"])]
        elif k == 6:
            argv += ["--save-every", rng.choice(["0", "-1", "nan", "1e-9", "100"])]
        elif k == 7:
            argv += ["--atol", rng.choice(["0", "-1", "nan", "inf"])]
        elif k == 8:
            out.write_bytes(b"precious")
            guard = str(out)
        elif k == 9:
            argv += ["--front-courant", rng.choice(["0", "-1", "nan", "abc"])]
        elif k == 10:
            argv += ["--stress-filter", rng.choice(["-1", "1.5", "abc", "0", "1e6"])]
        else:
            argv += ["--error-fields", rng.choice(["phi,,c", "nope", "", "phi,phi"])]
    argv += ["--out", str(out)]
    return Call("run", argv, str(out), "run", expect, guard)


def gen_dispersion(rng: random.Random, i: int, tmp: Path) -> Call:
    bad = rng.random() < 0.4
    state = rng.choice(["uniform", "solvent", "shear"])
    argv = ["dispersion", "--model", rng.choice(["1", "2", "3"]), "--state", state]
    if rng.random() < 0.5:
        argv += ["--preset", rng.choice(PRESETS)]
    if rng.random() < 0.5:
        argv += ["--k", ",".join(f"{rng.uniform(0, 30):.3g}" for _ in range(rng.randint(1, 5)))]
    else:
        argv += ["--kmax", f"{rng.uniform(1, 50):.3g}", "--nk", str(rng.randint(1, 40))]
    if state != "solvent" and rng.random() < 0.5:
        argv += ["--phi0", f"{rng.uniform(0.02, 0.9):.3g}"]
    if state == "solvent" and rng.random() < 0.5:
        argv += ["--c0", f"{rng.uniform(0, 3):.3g}"]
    if state == "shear" and rng.random() < 0.5:
        argv += ["--gdot", f"{rng.uniform(-5, 5):.3g}"]
    sets, _ = _sets(rng, rng.randint(0, 2), bad)
    argv += sets
    if bad:
        k = rng.randrange(7)
        flag = ["--phi0", "--c0", "--gdot", "--k", "--kmax", "--nk", "--phi0"][k]
        vals = {"--phi0": ["0", "1", "-0.1", "nan", "1.5"], "--c0": ["-1", "nan", "inf"],
                "--gdot": ["nan", "inf", "1e400"], "--k": ["-1", "1,,2", "nan", "1e9", ","],
                "--kmax": ["0", "-1", "nan", "inf"], "--nk": ["0", "-3", "1e6", "2.5"]}
        argv += [flag, rng.choice(vals[flag])]
    as_json = rng.random() < 0.6
    if as_json:
        argv.append("--json")
    return Call("dispersion", argv, kind="json" if as_json else "plain")


def gen_eigs(rng: random.Random, i: int, tmp: Path) -> Call:
    bad = rng.random() < 0.4
    state = rng.choice(["uniform", "solvent", "steady", "shear"])
    argv = ["eigs", "--model", rng.choice(["1", "2", "3"]), "--state", state,
            "--n", str(rng.choice([8, 12, 16, 20])), "--workers", "1"]
    if rng.random() < 0.4:
        argv += ["--preset", rng.choice(PRESETS)]
    if state != "solvent" and rng.random() < 0.5:
        argv += ["--phi0", f"{rng.uniform(0.05, 0.8):.3g}"]
    if rng.random() < 0.25:
        argv += [f"--target={rng.uniform(-2, 1):.3g}", "--neigs", str(rng.randint(1, 6))]
    if rng.random() < 0.2:
        argv += ["--regularisation", rng.choice(["auto", "on", "off"])]
    sets, _ = _sets(rng, rng.randint(0, 1), bad)
    argv += sets
    if bad:
        flag = rng.choice(["--n", "--phi0", "--c0", "--neigs", "--target", "--max-rows",
                           "--workers"])
        vals = {"--n": ["0", "2", "7", "-1", "1e9"], "--phi0": ["0", "1", "nan", "-2"],
                "--c0": ["-1", "nan"], "--neigs": ["0", "-1", "1e9"],
                "--target": ["nan", "1+", "abc", "inf"], "--max-rows": ["0", "-1", "1e9"],
                "--workers": ["0", "-1", "abc"]}
        v = rng.choice(vals[flag])
        argv += [f"{flag}={v}"]
    as_json = rng.random() < 0.5
    if as_json:
        argv.append("--json")
    return Call("eigs", argv, kind="json" if as_json else "plain")


def gen_params(rng: random.Random, i: int, tmp: Path) -> Call:
    bad = rng.random() < 0.5
    argv = ["params"]
    if rng.random() < 0.6:
        argv += ["--preset", rng.choice([*PRESETS, *(["fig2", "FIG1", ""] if bad else [])])]
    sets, _ = _sets(rng, rng.randint(0, 3), bad)
    argv += sets
    as_json = rng.random() < 0.5
    if as_json:
        argv.append("--json")
    return Call("params", argv, kind="json" if as_json else "plain")


def gen_derive(rng: random.Random, i: int, tmp: Path) -> Call:
    argv = ["derive"]
    if rng.random() < 0.7:
        argv += ["--model", rng.choice(["1", "2", "3", "0", "4", "x"])]
    if rng.random() < 0.6:
        argv += ["--format", rng.choice(["text", "latex", "markdown", "html"])]
    return Call("derive", argv)


def gen_compare(rng: random.Random, i: int, tmp: Path) -> Call:
    bad = rng.random() < 0.5
    out = tmp / f"cmp{i}"
    argv = ["compare", "--preset", rng.choice(PRESETS), "--set", "w=0.06", "--n",
            str(rng.choice([64, 80])), "--t-end", rng.choice(["0.01", "0.02"]), "--jobs", "1",
            "--quiet", "--no-variants"]
    if bad:
        flag = rng.choice(["--n", "--t-end", "--jobs", "--set"])
        vals = {"--n": ["0", "-1", "abc", "1"], "--t-end": ["0", "-1", "nan", "inf"],
                "--jobs": ["0", "-2", "abc"], "--set": ["Lambda=-1", "nope=2", "chi=nan"]}
        argv += [flag, rng.choice(vals[flag])]
    argv += ["--out-dir", str(out)]
    return Call("compare", argv, str(out), "compare")


SPECS = {
    "dispersion": ('command = "dispersion"\n[fixed]\nmodel = 2\nstate = "uniform"\n'
                   'k = [1.0, 3.0]\n[axes]\nphi0 = [0.1, 0.2]\n'),
    "eigs": ('command = "eigs"\n[fixed]\nmodel = 2\nstate = "uniform"\nn = 12\n'
             '[axes]\nchi = [0.5, 0.6]\n'),
    "run": ('command = "run"\n[fixed]\nmodel = 2\npreset = "fig1"\nw = 0.05\nn = 48\n'
            '"t-end" = 0.02\ngrid = "single"\n[axes]\nmu_r = [1.0, 1.5]\n'),
}

BAD_SPECS = (
    'command = "nope"\n[axes]\nx = [1]\n',
    'command = "run"\n[fixed]\nmodel = 2\n[axes]\nn = [0, 48]\n',
    'command = "dispersion"\n[fixed]\nmodel = 2\nstate = "uniform"\nk = [1.0]\n'
    '[axes]\nphi0 = [0.2, 1.5]\n',
    'command = "eigs"\n[fixed]\nmodel = 2\nstate = "uniform"\n[axes]\nnope = [1, 2]\n',
    'this is not toml = = \n',
    'command = "run"\n[fixed]\nmodel = 2\npreset = "fig1"\n"t-end" = -1\n[axes]\nA = [1.0]\n',
    'command = "dispersion"\n[fixed]\nmodel = 2\nstate = "uniform"\n[axes]\nphi0 = []\n',
    'command = "run"\n[fixed]\nmodel = 2\npreset = "fig1"\nw = 0.05\nn = 48\n"t-end" = 0.02\n'
    'grid = "single"\n[axes]\nLambda = [nan, 1e-7]\n',
)


def gen_sweep(rng: random.Random, i: int, tmp: Path) -> Call:
    spec = tmp / f"spec{i}.toml"
    out = tmp / f"sweep{i}"
    bad = rng.random() < 0.55
    if bad:
        spec.write_text(rng.choice(BAD_SPECS), encoding="utf-8")
    else:
        spec.write_text(SPECS[rng.choice(sorted(SPECS))], encoding="utf-8")
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    if bad and rng.random() < 0.4:
        argv += rng.choice([["--workers", "0"], ["--threads-per-worker", "0"],
                            ["--scheduler", "nope"], ["--scheduler", "http://127.0.0.1:1"],
                            ["--scheduler-file", str(tmp / "missing.json")]])
    return Call("sweep", argv, str(out), "sweep")


FAMILIES = {"run": (gen_run, 0.42), "dispersion": (gen_dispersion, 0.16),
            "eigs": (gen_eigs, 0.14), "params": (gen_params, 0.1),
            "derive": (gen_derive, 0.05), "compare": (gen_compare, 0.03),
            "sweep": (gen_sweep, 0.05)}


def generate(seed: int, n: int, tmp: Path, only: str | None = None) -> list[Call]:
    rng = random.Random(seed)
    names = [only] if only else list(FAMILIES)
    weights = [FAMILIES[k][1] for k in names]
    return [FAMILIES[rng.choices(names, weights)[0]][0](rng, i, tmp) for i in range(n)]


# ---------------------------------------------------------------------------------------------
# classification
# ---------------------------------------------------------------------------------------------


def _digest(path: str) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _strict_json(text: str) -> Any:
    def refuse(name: str) -> Any:
        raise ValueError(f"{name} in JSON")

    return json.loads(text, parse_constant=refuse)


_NAN = re.compile(r"(?<![\w.])nan(?![\w])", re.IGNORECASE)


def names_something(msg: str, argv: list[str]) -> bool:
    """Whether an error message names a flag of the call (with its dashes: ``--n``, not a
    bare ``n``, which ARPACK's "ncv must be k+1<ncv<=n" would match) or, quoted, the name of
    one of its ``--set``s (``parameter 'K_c' ...``)."""
    flags = {a.split("=", 1)[0] for a in argv if a.startswith("--")}
    sets = {argv[j + 1].split("=", 1)[0] for j, a in enumerate(argv[:-1]) if a == "--set"}
    return any(re.search(rf"{re.escape(f)}(?![\w-])", msg) for f in flags) or \
        any(f"'{x}'" in msg for x in sets if x)


#: Variables of a run's file with documented fill values (NaN, in their ``comment``): ``ve``
#: where ``phi < phi_v``, ``dt_limit`` where no limit is in force; ``dt`` at ``t = 0``.
MASKED = ("ve", "dt_limit")
NO_STEP_YET = ("dt",)


def _check_run(call: Call) -> str | None:
    import numpy as np

    from spectral.biofilm.output import open_run

    ds = open_run(call.out)
    if ds.attrs.get("status") != "completed":
        return f"exit 0 with status {ds.attrs.get('status')!r}"
    for name, value in call.expect.items():
        got = ds.attrs.get(name)
        if got is None or not np.isclose(float(got), float(value), rtol=1e-12, atol=0):
            return f"input altered: {name} = {value} recorded as {got}"
    for v in ds.data_vars:
        a = np.asarray(ds[v].values)
        if v in MASKED or a.dtype.kind != "f":
            continue
        if v in NO_STEP_YET:
            a = a[1:]
        if not np.all(np.isfinite(a)):
            return f"NaN/inf in {v}"
    return None


def _check_sweep(call: Call) -> str | None:
    import pandas as pd

    index = pd.read_parquet(Path(call.out) / "index.parquet")
    bad = [s for s in index.status if not (s == "completed" or s.startswith("stopped"))]
    if bad:
        return f"exit 0 with statuses {bad}"
    if not (Path(call.out) / "sweep.nc").is_file():
        return "no sweep.nc"
    return None


def classify(call: Call, rc: int | None, out: str, err: str, before: str | None) -> str:
    if rc is None:
        return "defect:hang"
    if "Traceback" in err:
        return "defect:traceback"
    if call.guard is not None and _digest(call.guard) != before:
        return "defect:existing file changed"
    lines = [x for x in err.splitlines() if x.strip()]
    if rc == 0:
        try:
            if call.kind == "json":
                _strict_json(out)
            elif _NAN.search(out) and not re.search(r"is nan at k = .*: no such mode", out):
                return "defect:nan in output"
            if call.kind == "run":
                why = _check_run(call)
            elif call.kind == "sweep":
                why = _check_sweep(call)
            elif call.kind == "compare":
                why = None if (Path(call.out) / "summary.json").is_file() else "no summary"
            else:
                why = None
        except Exception as exc:  # noqa: BLE001 - an unreadable output is a defect
            return f"defect:bad output ({type(exc).__name__}: {exc})"
        return f"defect:{why}" if why else "ok"
    if rc in (2, 3):
        errors = [x for x in lines if "error:" in x or x.startswith("biofilm:")]
        if len(errors) != 1:
            return f"defect:{len(errors)} error lines"
        msg = errors[0]
        if rc == 2:
            if not re.match(r"^biofilm( [\w-]+)?: error: ", msg):
                return "defect:exit 2 without 'error:'"
            if call.family != "sweep" and not names_something(msg, call.argv):
                return "defect:error names no flag of the call"
            return "usage"
        return "numerical"
    return f"defect:exit {rc}"


class Timeout(BaseException):  # noqa: N818 - not an error of the call: the fuzz's alarm
    """The alarm of an in-process call (a BaseException: ``main`` must not catch it)."""


def run_in_process(call: Call, timeout: float, cwd: Path) -> tuple[int | None, str, str,
                                                                     float]:
    """``biofilm_cli.main.main(argv)`` in this process, in ``cwd``, its output captured; an
    uncaught exception is printed as a traceback (as the console script would)."""
    import contextlib
    import io
    import signal
    import traceback

    from biofilm_cli.main import main

    out, err = io.StringIO(), io.StringIO()

    def alarm(signum: int, frame: Any) -> None:
        raise Timeout

    previous = signal.signal(signal.SIGALRM, alarm)
    here = os.getcwd()
    t0 = time.monotonic()
    rc: int | None
    try:
        os.chdir(cwd)
        signal.setitimer(signal.ITIMER_REAL, timeout)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = int(main(call.argv) or 0)
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except Timeout:
                rc = None
            except Exception:  # noqa: BLE001 - what the console script would print
                traceback.print_exc()
                rc = 1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(here)
    return rc, out.getvalue(), err.getvalue(), time.monotonic() - t0


def run_subprocess(call: Call, timeout: float, cwd: Path) -> tuple[int | None, str, str,
                                                                     float]:
    """``python -m biofilm_cli ARGV`` in ``cwd``."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get(
               "PYTHONPATH")])])}
    t0 = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-m", "biofilm_cli", *call.argv], cwd=cwd, env=env,
                           capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr, time.monotonic() - t0
    except subprocess.TimeoutExpired as exc:
        def text(b: Any) -> str:
            return b.decode(errors="replace") if isinstance(b, bytes) else (b or "")

        return None, text(exc.stdout), text(exc.stderr), time.monotonic() - t0


#: Families run in a subprocess of their own (a LocalCluster, figures); the others in this
#: process (``main(argv)``: no interpreter start-up, ~1 s of imports a call).
SUBPROCESS = ("sweep", "compare")


def fuzz(seed: int = SEED, n: int = 200, timeout: float = 120.0, only: str | None = None,
         verbose: bool = True, subprocesses: bool = False) -> list[tuple[Call, str, float, str]]:
    """Generate and run ``n`` calls; ``(call, class, seconds, last stderr line)`` each."""
    results = []
    with tempfile.TemporaryDirectory(prefix="biofilm-fuzz-") as d:
        tmp = Path(d)
        calls = generate(seed, n, tmp, only)
        for i, call in enumerate(calls):
            before = _digest(call.guard) if call.guard else None
            limit = timeout * (LONG_TIMEOUT_FACTOR if call.family in SUBPROCESS else 1)
            runner = run_subprocess if call.family in SUBPROCESS or subprocesses \
                else run_in_process
            rc, out, err, secs = runner(call, limit, tmp)
            cls = classify(call, rc, out, err, before)
            last = (err.strip().splitlines() or [""])[-1][:220]
            results.append((call, cls, secs, last))
            if verbose:
                print(f"{i:3d} {cls:22s} rc={rc} {secs:5.1f}s biofilm {' '.join(call.argv)}"
                      f"\n      {last}", flush=True)
    return results


def table(results: list[tuple[Call, str, float, str]]) -> str:
    by_class = Counter(cls if not cls.startswith("defect") else "defect"
                       for _, cls, _, _ in results)
    by_family: dict[str, Counter] = {}
    for call, cls, _, _ in results:
        by_family.setdefault(call.family, Counter())[cls.split(":")[0]] += 1
    cols = ["ok", "usage", "numerical", "defect"]
    lines = ["| command | " + " | ".join(cols) + " | total |",
             "| --- |" + " ---: |" * (len(cols) + 1)]
    for fam in FAMILIES:
        if fam in by_family:
            c = by_family[fam]
            lines.append(f"| {fam} | " + " | ".join(str(c[k]) for k in cols)
                         + f" | {sum(c.values())} |")
    lines.append("| all | " + " | ".join(str(by_class[k]) for k in cols)
                 + f" | {len(results)} |")
    slowest = max((s for _, _, s, _ in results), default=0.0)
    lines.append(f"\nslowest call: {slowest:.1f} s")
    for call, cls, _, last in results:
        if cls.startswith("defect"):
            lines.append(f"- {cls}: biofilm {' '.join(call.argv)} -> {last}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--only", choices=sorted(FAMILIES))
    ap.add_argument("--subprocesses", action="store_true",
                    help="every call in a subprocess of its own (default: only sweep and "
                    "compare)")
    a = ap.parse_args(argv)
    results = fuzz(a.seed, a.calls, a.timeout, a.only, subprocesses=a.subprocesses)
    print(f"\nseed {a.seed}, {a.calls} calls\n")
    print(table(results))
    return 1 if any(cls.startswith("defect") for _, cls, _, _ in results) else 0


if __name__ == "__main__":
    sys.exit(main())

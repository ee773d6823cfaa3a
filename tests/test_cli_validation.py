"""Bad numeric input of every sub-command: one line ``biofilm: error: ...`` naming the flag and
its allowed range, exit status 2, before any computation (issue 16).  The run-specific checks
(``--rtol``, ``--dt``, ...) live in tests/test_reliability.py."""

from __future__ import annotations

from pathlib import Path

import pytest

from biofilm_cli.main import main
from biofilm_cli.stability import K_MAX, NK_MAX

DISP = ["dispersion", "--model", "2", "--state", "uniform"]
EIGS = ["eigs", "--model", "2", "--state", "uniform", "--n", "16"]

CASES = [
    # dispersion: wavenumbers k = n pi >= 0, finite, at most K_MAX; --nk in [1, NK_MAX]
    (DISP + ["--k", "-1"], f"--k -1 is outside the allowed range [0, {K_MAX:g}]"),
    (DISP + ["--k", "1,-0.5"], "--k -0.5 is outside the allowed range"),
    (DISP + ["--k", "1e300"], "--k 1e+300 is outside the allowed range"),
    (DISP + ["--k", "nan"], "--k nan: not a finite number"),
    (DISP + ["--k", "inf"], "--k inf: not a finite number"),
    (DISP + ["--k", ","], "--k needs at least one wavenumber"),
    (DISP + ["--kmax", "-1", "--nk", "3"], "--kmax -1 is outside the allowed range (0, "),
    (DISP + ["--kmax", "0", "--nk", "3"], "--kmax 0 is outside the allowed range (0, "),
    (DISP + ["--kmax", "1e300", "--nk", "3"], "--kmax 1e+300 is outside the allowed range"),
    (DISP + ["--kmax", "nan", "--nk", "3"], "--kmax nan: not a finite number"),
    (DISP + ["--kmax", "10", "--nk", "0"], f"--nk 0 is outside the allowed range [1, {NK_MAX}]"),
    (DISP + ["--kmax", "10", "--nk", "100000000"], "--nk 100000000 is outside the allowed"),
    (DISP + ["--phi0", "nan", "--k", "1"], "--phi0 nan: not a finite number"),
    (DISP + ["--set", "Lambda=1", "--set", "Lambda=2", "--k", "1"],
     "--set Lambda is given twice (Lambda=1 and Lambda=2); give each parameter once"),
    # eigs
    (EIGS + ["--target=-1e-3", "--neigs", "0"], "--neigs 0 is outside the allowed range [1, inf)"),
    (EIGS + ["--target=-1e-3", "--neigs", "-3"], "--neigs -3 is outside the allowed range"),
    (EIGS + ["--target=-1e-3", "--neigs", "100000"],
     "--neigs 100000 is outside the allowed range [1, 111] for n = 16"),
    (EIGS + ["--target", "nan"], "--target nan: not a finite number"),
    (EIGS + ["--target", "inf"], "--target inf: not a finite number"),
    (EIGS + ["--target", "1+nanj"], "--target 1+nanj: not a finite number"),
    (EIGS + ["--target", "abc"], "--target must be a real or complex number, got 'abc'"),
    (EIGS + ["--max-rows", "0"], "--max-rows 0 is outside the allowed range [1, 100000]"),
    (EIGS + ["--max-rows", "-1"], "--max-rows -1 is outside the allowed range"),
    (EIGS + ["--phi0", "1.5"], "--phi0 1.5 is outside the allowed range (0, 1)"),
    (EIGS + ["--phi0", "inf"], "--phi0 inf: not a finite number"),
    (["eigs", "--model", "2", "--state", "solvent", "--n", "16", "--c0", "-1"],
     "--c0 -1 is outside the allowed range [0, inf)"),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "3"],
     "--n 3 must be an integer >= 8 (Chebyshev intervals)"),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "100000"],
     "--n 100000 needs about"),
    (EIGS + ["--set", "chi=0.5", "--set", "chi=0.5"], "--set chi is given twice"),
    # verify: the same resolution limits as eigs
    (["verify", "--n", "3"], "--n 3 must be an integer >= 8 (Chebyshev intervals)"),
    (["verify", "--n", "-1"], "--n -1 must be an integer >= 8"),
    (["verify", "--n", "100000"], "--n 100000 needs about"),
    # compare, figures, sweep
    (["compare", "--preset", "fig1", "--n", "100000", "--out-dir", "never"],
     "--n 100000 needs about"),
    (["compare", "--preset", "fig1", "--jobs", "0", "--out-dir", "never"],
     "--jobs must be >= 1, got 0"),
    (["compare", "--preset", "fig1", "--t-end", "-1", "--out-dir", "never"],
     "--t-end must be > 0, got -1"),
    (["compare", "--preset", "fig1", "--t-end", "nan", "--out-dir", "never"],
     "--t-end nan: not a finite number"),
    (["figures", "--jobs", "0"], "--jobs must be >= 1, got 0"),
    (["sweep", "--out", "never", "--workers", "0", "none.toml"], "--workers must be >= 1, got 0"),
    (["sweep", "--out", "never", "--threads-per-worker", "0", "none.toml"],
     "--threads-per-worker must be >= 1, got 0"),
    # params, run: duplicated --set keys
    (["params", "--set", "a=0.5", "--set", "a=0.5"], "--set a is given twice"),
    (["run", "--model", "2", "--preset", "fig1", "--set", "A=1", "--set", "A=2", "--out",
      "never.nc"], "--set A is given twice"),
]


@pytest.mark.parametrize(("argv", "message"), CASES, ids=[" ".join(c[0][:1] + c[0][-2:])
                                                          for c in CASES])
def test_bad_input_is_one_line_naming_the_flag(argv: list[str], message: str, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("biofilm: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert not any(tmp_path.iterdir()), "nothing is written on bad input"


def test_k_zero_is_the_uniform_mode(capsys: pytest.CaptureFixture[str]) -> None:
    """k = 0 is allowed (``--kmax/--nk`` sample from it): the mass-conserving phase mode."""
    import json

    assert main(DISP + ["--k", "0,3.14159", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["k"][0] == 0.0 and out["branches"]["phase"][0] == 0.0


def test_eigs_has_no_output_file_to_protect() -> None:
    """Only ``run --out`` holds a data file (refused unless ``--overwrite``); ``eigs`` and
    ``dispersion`` write at most a ``--plot`` figure, re-drawn like every figure."""
    from biofilm_cli.main import build_parser

    sub = build_parser().parse_args(["params"]).commands
    for name, p in sub.items():
        flags = {s for a in p._actions for s in a.option_strings}
        if "--overwrite" in flags:
            assert name == "run"
        assert "--force" not in flags or name in ("run", "sweep")

"""``biofilm eigs`` and ``biofilm verify`` (:mod:`biofilm_cli.stability`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import biofilm_cli.main as cli_main
from linear_stability.base_states import make_base_state
from linear_stability.spectrum import compute_spectrum
from symbolic.parameters import make_parameters


def run(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str, str]:
    code = cli_main.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_parser_has_the_commands() -> None:
    parser = cli_main.build_parser()
    args = parser.parse_args(["eigs", "--model", "2", "--state", "uniform"])
    assert args.n == 64 and args.handler is not None
    args = parser.parse_args(["verify", "--json"])
    assert args.json


def test_eigs_json(capsys: pytest.CaptureFixture) -> None:
    code, out, _ = run(capsys, "eigs", "--model", "3", "--state", "uniform", "--phi0", "0.2",
                       "--preset", "fig5", "--n", "24", "--json")
    assert code == 0
    d = json.loads(out)
    assert list(d) == ["model", "state", "parameters", "n", "eigenvalues"]
    assert d["model"] == 3 and d["state"] == "uniform" and d["n"] == 24
    e0 = d["eigenvalues"][0]
    assert e0["branch"] == "phase" and e0["mode"] == 1 and e0["converged"] is True
    assert e0["k"] == pytest.approx(np.pi) and e0["rel_error"] < 1e-8


def test_eigs_target(capsys: pytest.CaptureFixture) -> None:
    code, out, _ = run(capsys, "eigs", "--model", "2", "--state", "solvent", "--n", "24",
                       "--target=-1e-3", "--neigs", "4", "--json")
    assert code == 0
    assert len(json.loads(out)["eigenvalues"]) == 4


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--state", "uniform", "--phi0", "1.5"], "phi0"),
        (["--state", "uniform", "--n", "4"], "--n 4 must be an integer >= 8"),
        (["--state", "solvent", "--neigs", "3"], "--target"),
        (["--state", "uniform", "--set", "chi=abc"], "chi"),
    ],
)
def test_eigs_bad_input(capsys: pytest.CaptureFixture, argv: list[str], needle: str) -> None:
    code, _, err = run(capsys, "eigs", "--model", "1", *argv)
    assert code == 2
    assert err.startswith("biofilm: error:") and needle in err and err.count("\n") == 1


@pytest.mark.parametrize(("argv", "needle"), [(["--model", "1", "--state", "nonsense"], "--state"),
                                             (["--model", "4", "--state", "uniform"], "--model")])
def test_unknown_state_or_model(capsys: pytest.CaptureFixture, argv: list[str],
                                needle: str) -> None:
    code, _, err = run(capsys, "eigs", *argv)
    assert code == 2 and needle in err and err.count("\n") == 1


def test_steady_state_newton_and_spectrum() -> None:
    """State (c): phase-separated profile (chi = 0.65; N = 200 so the dilute phase is resolved)."""
    p = make_parameters("fig5", {"N": 200.0})
    base = make_base_state(2, "steady", p, 48, phi0=0.2)
    phi = base.fields()["phi"]
    assert base.info["converged"] and phi.max() > 0.3 and phi.min() < 1e-3
    assert abs(float(base.disc.grid.weights @ phi) - 0.2) < 1e-12
    spec = compute_spectrum(2, "steady", p, 80, phi0=0.2)
    conv = [e for e in spec.eigenvalues if e.converged]
    assert len(conv) > 20
    # a phase-separated steady state is linearly stable (up to the conserved-mass zero mode)
    phase = [e.value.real for e in conv if e.field == "phi"]
    assert len(phase) >= 4 and max(phase) < 1e-12


def test_steady_state_table1_fails_cleanly() -> None:
    with pytest.raises(ValueError, match="N = 1000"):
        make_base_state(2, "steady", make_parameters("fig5"), 32, phi0=0.2)

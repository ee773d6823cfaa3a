"""The `biofilm` command line: the public contract of params, derive and dispersion."""

from __future__ import annotations

import json

import numpy as np
import pytest

from biofilm_cli.main import main
from symbolic.dispersion import evaluate_branches
from symbolic.parameters import make_parameters


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_params_json_has_formulas_and_inputs(capsys):
    rc, out, _ = run_cli(capsys, "params", "--preset", "fig6", "--json")
    assert rc == 0
    data = json.loads(out)
    lam = data["parameters"]["Lambda"]
    assert lam["value"] == pytest.approx(2.5e-7)
    assert lam["formula"] == "lambda t0 f0 / h^4"
    assert set(lam["inputs"]) == {"si.lambda", "si.t0", "si.rho0"}
    assert data["parameters"]["closure_modulus"]["value"] == "consistent"
    assert data["t_end"] == 60.0


def test_params_set_overrides(capsys):
    rc, out, _ = run_cli(capsys, "params", "--set", "chi=0.65", "--set", "si.lambda=1e-10",
                         "--json")
    data = json.loads(out)["parameters"]
    assert data["chi"]["value"] == 0.65
    assert data["Lambda"]["value"] == pytest.approx(2.5e-9)


@pytest.mark.parametrize("fmt", ["text", "latex", "markdown"])
def test_derive_formats(capsys, fmt):
    rc, out, _ = run_cli(capsys, "derive", "--model", "1", "--format", fmt)
    assert rc == 0
    assert len(out) > 2000
    if fmt == "latex":
        assert out.count("\\begin{") == out.count("\\end{")


def test_dispersion_json_contract(capsys):
    rc, out, _ = run_cli(capsys, "dispersion", "--model", "3", "--state", "uniform",
                         "--preset", "fig5", "--phi0", "0.2", "--kmax", "20", "--nk", "5",
                         "--json")
    assert rc == 0
    data = json.loads(out)
    assert {"model", "state", "parameters", "k", "branches"} <= set(data)
    assert data["model"] == 3 and data["state"] == "uniform"
    k = np.array(data["k"])
    assert k.size == 5 and k[-1] == 20
    assert {"phase", "stress"} <= set(data["branches"])
    # the numbers are the symbolic layer's
    p = make_parameters("fig5")
    ref = evaluate_branches(3, "uniform", p, k, 0.2, None)
    np.testing.assert_allclose(data["branches"]["phase"], np.real(ref["phase"]), rtol=1e-12)
    # the phase branch equals the analytic formula of (5.4) with f_hat = +h
    h2 = 1 / (p["N"] * 0.2) + 1 / 0.8 - 2 * p["chi"]
    phase = -p["Lambda"] * 0.2 * k**2 * (p["Gamma1"] * k**2 + p["Gamma2"] * h2)
    np.testing.assert_allclose(data["branches"]["phase"], phase, rtol=1e-10, atol=1e-300)
    for name, values in data["branches"].items():
        assert len(values) == 5, name


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["params", "--set", "a=1.5"], "'a' = 1.5 is outside the allowed range [-1, 1]"),
        (["params", "--set", "N=-3"], "'N'"),
        (["params", "--set", "Lambda1=0"], "'Lambda1'"),
        (["params", "--set", "nope=1"], "unknown parameter 'nope'"),
        (["dispersion", "--model", "2", "--state", "uniform", "--phi0", "1.5", "--k", "1"],
         "'phi0'"),
        (["dispersion", "--model", "2", "--state", "uniform", "--phi0", "0", "--k", "1"],
         "'phi0'"),
        (["dispersion", "--model", "2", "--state", "solvent", "--c0", "-1", "--k", "1"], "'c0'"),
        (["dispersion", "--model", "2", "--state", "uniform"], "--kmax"),
        (["dispersion", "--model", "2", "--state", "uniform", "--k", "a,b"], "--k"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, fragment):
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2
    assert fragment in err
    assert err.count("\n") == 1
    assert out == ""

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
    assert list(d)[:5] == ["model", "state", "parameters", "n", "eigenvalues"]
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
    # the computed profile limits the slow modes to ~1e-8: the sign needs only 1e-6
    spec = compute_spectrum(2, "steady", p, 80, phi0=0.2, drift_rtol=1e-6)
    conv = [e for e in spec.eigenvalues if e.converged]
    assert len(conv) > 20
    # a phase-separated steady state is linearly stable (up to the conserved-mass zero mode)
    phase = [e.value.real for e in conv if e.field == "phi"]
    assert len(phase) >= 4 and max(phase) < 1e-12


def test_steady_state_table1_fails_cleanly() -> None:
    with pytest.raises(ValueError, match="N = 1000"):
        make_base_state(2, "steady", make_parameters("fig5"), 32, phi0=0.2)


# ---------------------------------------------------------------------------------------------
# biofilm dispersion: the JSON keys are a contract (issue 20)
# ---------------------------------------------------------------------------------------------


def _documented_branches() -> set[str]:
    """The branch names the command table of docs/commands.md gives for ``biofilm dispersion``."""
    import re
    from pathlib import Path

    commands = (Path(__file__).resolve().parents[1] / "docs" / "commands.md").read_text()
    row = next(line for line in commands.splitlines()
               if line.startswith("| `biofilm dispersion"))
    listed = row.split("|")[-2]
    listed = listed[listed.index("(") + 1: listed.rindex(")")]
    return set(re.findall(r"`([a-z_]+)`", listed.replace("`NAME_imag`", "")))


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("state", ["uniform", "solvent"])
def test_dispersion_json_has_the_documented_keys(capsys: pytest.CaptureFixture, model: int,
                                                 state: str) -> None:
    from symbolic.dispersion import ALIASES, branch_info

    code, out, _ = run(capsys, "dispersion", "--model", str(model), "--state", state,
                       "--k", "0,3.14159,31.4159", "--json")
    assert code == 0
    d = json.loads(out)
    keys = set(d["branches"])
    documented = _documented_branches()
    real = {key for key in keys if not key.endswith("_imag")}
    # every key is documented, complex branches add NAME_imag, the biomass mode is 'phase'
    assert real <= documented, real - documented
    assert {key[: -len("_imag")] for key in keys - real} <= real
    assert "phase" in keys
    info = branch_info(model, state)
    assert real == set(info) | set(ALIASES[state])
    for name, b in info.items():
        assert (f"{name}_imag" in keys) == b.may_be_complex
    # an alias carries the same numbers as its branch
    for old, new in ALIASES[state].items():
        assert d["branches"][old] == d["branches"][new]
    # the text table's columns are the JSON keys less the deprecated aliases
    code, text, _ = run(capsys, "dispersion", "--model", str(model), "--state", state,
                        "--k", "0,3.14159,31.4159")
    header = text.splitlines()[1].split()
    assert header[0] == "k" and set(header[1:]) == keys - set(ALIASES[state])


def test_dispersion_documented_keys_cover_every_state() -> None:
    from linear_stability.analytic import SHEAR_NAMES
    from symbolic.dispersion import ALIASES, branch_info

    names = set(SHEAR_NAMES)
    for state in ("uniform", "solvent"):
        for model in (1, 2, 3):
            names |= set(branch_info(model, state)) | set(ALIASES[state])
    assert names == _documented_branches()


def test_eigs_names_the_regularisation_and_the_steady_state(capsys: pytest.CaptureFixture
                                                            ) -> None:
    code, out, _ = run(capsys, "eigs", "--model", "3", "--state", "uniform", "--n", "16",
                       "--max-rows", "2")
    assert code == 0
    assert "regularisation (auto): none (phi_v = 0: 1/phi as printed)" in out
    assert any(line.split()[-3:] == ["drift", "conv", "mult"] for line in out.splitlines())
    code, out, _ = run(capsys, "eigs", "--model", "3", "--state", "uniform", "--n", "16",
                       "--regularisation", "on", "--json")
    reg = json.loads(out)["regularisation"]
    assert {k: reg[k] for k in ("mode", "phi_v", "phi_d", "reason", "inverse")} == {
        "mode": "on", "phi_v": 1e-3, "phi_d": None, "reason": "requested",
        "inverse": "phi/(phi^2 + phi_v^2)"}
    code, out, _ = run(capsys, "eigs", "--model", "2", "--state", "steady", "--n", "16",
                       "--max-rows", "1")
    assert code == 0
    assert "base state: the steady profile is the uniform state" in out
    assert "outside the binodal [0.001672, 0.1133] at chi = 0.55, N = 1000" in out
    code, _, err = run(capsys, "eigs", "--model", "2", "--state", "solvent", "--n", "16",
                       "--regularisation", "off")
    assert code == 2 and "regularisation = 'off' is not possible" in err


def test_eigs_text_groups_degenerate_modes_and_says_when_it_truncates(
        capsys: pytest.CaptureFixture) -> None:
    code, out, _ = run(capsys, "eigs", "--model", "2", "--state", "uniform", "--n", "16",
                       "--max-rows", "5")
    assert code == 0
    lines = out.splitlines()
    table = lines[lines.index(next(ln for ln in lines if ln.strip().startswith("re "))) + 1:]
    rows, notice = table[:-1], table[-1]
    assert len(rows) == 5
    # the -1/Lambda1 stress modes: one line with a multiplicity, not one line each
    stress = [ln for ln in rows if " stress " in ln]
    assert stress and all(ln.rstrip().split()[-1].startswith("x") for ln in stress)
    assert sum(int(ln.rstrip().split()[-1][1:]) for ln in stress) >= 16
    assert notice.startswith("... ") and "not shown: the first 5 of" in notice
    # JSON: every eigenvalue, one entry each, keys unchanged
    code, out, _ = run(capsys, "eigs", "--model", "2", "--state", "uniform", "--n", "16",
                       "--json")
    data = json.loads(out)
    assert len(data["eigenvalues"]) == 113
    assert {"re", "im", "branch", "mode", "k", "converged", "drift"} <= set(data["eigenvalues"][0])

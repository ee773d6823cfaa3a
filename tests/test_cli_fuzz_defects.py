"""The defects a 200-call fuzz of the command line found (issue 32, "What a 200-call fuzz of
the command line found", items 1, 2, 4-7; item 3, the snapshot written in two steps, is
tests/test_snapshot_unit.py).  In-process: ``main([...])`` and its stderr."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biofilm_cli.main import main
from spectral.biofilm.output import open_run

RUN = ["run", "--model", "2", "--preset", "fig1", "--quiet"]
SINGLE = RUN + ["--set", "w=0.05", "--n", "48", "--grid", "single"]


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n")


# ---------------------------------------------------------------------------------------------
# 1. phi_v = 0 with a contact line: refused, never "completed" with a garbage stress
# ---------------------------------------------------------------------------------------------


def test_phi_v_zero_with_a_contact_line_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "pv.nc"
    code = main(RUN + ["--t-end", "2", "--n", "96", "--set", "phi_v=0", "--out", str(out)])
    line = _one_line(capsys)
    assert code == 2
    assert line == ("biofilm: error: parameter 'phi_v' = 0 is refused for this run: phi(y, 0) "
                    "falls to 0 (<= 0.01: a contact line), where the stress without the cutoff "
                    "has no bounded solution (docs/model.md section 10); use phi_v > 0 "
                    "(default 0.001)")
    assert not out.exists()


def test_phi_v_zero_stays_allowed_without_a_stress_or_without_a_contact_line(tmp_path):
    """The phi_c subsystem has no stress; initial data bounded away from 0 have no contact
    line: both keep the model as printed."""
    from spectral.biofilm.driver import run
    from symbolic.parameters import make_parameters

    p = make_parameters("fig1", {"w": 0.05, "phi_v": 0.0})
    ds = run(2, p, M=48, grid="single", t_end=0.02, subsystem="phi_c")
    assert ds.attrs["status"] == "completed" and ds.attrs["safeguard_phi_v"] == 0.0
    ds = run(2, p, M=48, grid="single", t_end=0.02,
             profiles={"phi": lambda y: 0.2 + 0.01 * np.cos(np.pi * y)})
    assert ds.attrs["status"] == "completed"
    assert np.all(np.isfinite(ds.phi_tau_xy.values))


# ---------------------------------------------------------------------------------------------
# 2. a numerical failure: exit 3 with the time, the place and the quantity (was exit 2)
# ---------------------------------------------------------------------------------------------


def test_the_fuzz_failure_of_model_1_exits_3_naming_time_place_and_quantity(tmp_path, capsys):
    """The fuzz's case: LinAlgError 'non-finite block in the implicit system' at t = 0.0014,
    a ValueError, reported as bad input (exit 2).  Its cause is model 1's closure at the new
    phi of the step (the reconstructed tau = r tau_n changes with phi): named, exit 3."""
    out = tmp_path / "m1.nc"
    code = main(["run", "--model", "1", "--preset", "fig1", "--set", "w=0.05", "--n", "48",
                 "--t-end", "0.5", "--grid", "single", "--set", "Lambda=2.5e-5", "--set",
                 "Lambda1=500", "--set", "initial_step=tanh",  # the fuzz's initial data
                 "--quiet", "--out", str(out)])
    line = _one_line(capsys)
    assert code == 3, line
    assert line.startswith("biofilm: run stopped: t = 0.00848528 at y = 0.278856: tau + G I "
                           "lost positive definiteness with the new phi of a step")
    assert line.endswith(f"(snapshots so far kept in {out})")
    ds = open_run(out)
    assert ds.sizes["t"] == 1 and ds.attrs["status"].startswith("failed: t = 0.00848528 at y")


def test_a_non_finite_implicit_system_exits_3_naming_the_field_and_the_height(
        tmp_path, capsys, monkeypatch):
    """A coefficient of the tau_n equations turns NaN at one node after the first step: the
    factorisation fails there (LinAlgError, a ValueError); the run stops with exit 3, the time
    of the last step, the height of that node and the equation (tau_xx), and the file keeps
    its snapshots."""
    from spectral.biofilm.stress.conservative import ConservativeStress
    from spectral.chebyshev import ChebyshevGrid

    parts = ConservativeStress.parts
    calls = []

    def poisoned(self, X_star, kin):
        ve_c, rate, diffusion, P = parts(self, X_star, kin)
        calls.append(1)
        if len(calls) > 3:
            rate = rate.copy()
            rate[17] = np.nan
        return ve_c, rate, diffusion, P

    monkeypatch.setattr(ConservativeStress, "parts", poisoned)
    out = tmp_path / "nan.nc"
    code = main(SINGLE + ["--t-end", "0.1", "--dt", "0.01", "--save-every", "0.01", "--out",
                          str(out)])
    line = _one_line(capsys)
    assert code == 3, line
    y17 = ChebyshevGrid(48).y[17]
    assert f"at y = {y17:.6g}: non-finite block in the implicit system in the step after " \
           "this time, in the equation of tau_xx; the largest value of the state is" in line
    monkeypatch.undo()
    ds = open_run(out)
    assert ds.attrs["status"].startswith("failed: t = ") and ds.sizes["t"] >= 2
    assert f"at y = {y17:.6g}: non-finite block" in ds.attrs["status"]
    assert float(ds.t[-1]) > 0 and line.startswith(f"biofilm: run stopped: t = "
                                                   f"{float(ds.t[-1]):.6g} at y")


# ---------------------------------------------------------------------------------------------
# 4. --out "" and 6a. a directory as --out
# ---------------------------------------------------------------------------------------------


def test_an_empty_out_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(SINGLE + ["--t-end", "0.02", "--out", ""]) == 2
    assert _one_line(capsys) == "biofilm: error: --out '' is not a file name; give --out FILE.nc"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("overwrite", [[], ["--overwrite"]])
def test_a_directory_as_out_is_named_a_directory(tmp_path, capsys, overwrite):
    """Was: "exists; give --overwrite to replace it", and --overwrite then refused it."""
    assert main(SINGLE + ["--t-end", "0.02", "--out", str(tmp_path)] + overwrite) == 2
    assert _one_line(capsys) == (f"biofilm: error: --out '{tmp_path}' is a directory; give a "
                                 f"file name (--out FILE.nc)")


def test_the_python_driver_names_an_empty_or_directory_out(tmp_path):
    from spectral.biofilm.output import check_writable

    with pytest.raises(ValueError, match=r"^--out: '' is not a file name$"):
        check_writable("", overwrite=True)
    with pytest.raises(ValueError, match="is a directory, not a file name"):
        check_writable(tmp_path, overwrite=False)


# ---------------------------------------------------------------------------------------------
# 5. a wrong type or choice: one line, not argparse's usage block first
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("argv, message", [
    (["run", "--model", "2", "--n", "abc", "--out", "x.nc"],
     "biofilm run: error: argument --n: invalid int value: 'abc' (see biofilm run --help)"),
    (["run", "--model", "4", "--out", "x.nc"],
     "biofilm run: error: argument --model: invalid choice: 4 (choose from 1, 2, 3) "
     "(see biofilm run --help)"),
    (["run", "--model", "2", "--grid", "foo", "--out", "x.nc"],
     "biofilm run: error: argument --grid: invalid choice: 'foo' (choose from 'front', "
     "'single') (see biofilm run --help)"),
    (["dispersion", "--model", "2", "--state", "xyz", "--k", "1"],
     "biofilm dispersion: error: argument --state: invalid choice: 'xyz' (choose from "
     "'uniform', 'solvent', 'shear') (see biofilm dispersion --help)"),
    (["eigs", "--model", "2", "--state", "uniform", "--n", "1.5"],
     "biofilm eigs: error: argument --n: invalid int value: '1.5' (see biofilm eigs --help)"),
    (["run", "--model", "2"],
     "biofilm run: error: the following arguments are required: --out "
     "(see biofilm run --help)"),
    (["nope"], "biofilm: error: argument COMMAND: invalid choice: 'nope' (choose from "),
    (["run", "--model", "2", "--out", "x.nc", "--k", "1"],
     "biofilm run: error: unrecognized arguments: --k 1 (see biofilm run --help)"),
])
def test_a_wrong_type_or_choice_is_one_line(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert _one_line(capsys).startswith(message)
    assert list(tmp_path.iterdir()) == []


def test_scheme_and_state_by_name_are_one_line_too(capsys):
    """Checked by the command itself, not by argparse (they already were one line)."""
    assert main(["run", "--model", "2", "--scheme", "nope", "--out", "x.nc"]) == 2
    assert _one_line(capsys).startswith("biofilm: error: --scheme 'nope' unknown; choose one of")
    assert main(["eigs", "--model", "2", "--state", "xyz"]) == 2
    assert _one_line(capsys).startswith("biofilm: error: --state")


# ---------------------------------------------------------------------------------------------
# 6. smaller: rounding in a message, an empty list item, --dt > --t-end
# ---------------------------------------------------------------------------------------------


def test_numbers_compared_in_a_message_are_told_apart():
    """"1.0e-04 > 0.0001": both numbers now in one format, with the digits that differ."""
    from spectral.biofilm.monitors import distinct, stress_warning

    assert distinct(1.00004e-4, 1e-4) == ("0.000100004", "0.0001")
    assert distinct(1.5e-3, 1e-4) == ("0.0015", "0.0001")
    assert distinct(0.3, 0.3) == ("0.3", "0.3")
    assert "reached 0.0100001 > tail_limit = 0.01" in stress_warning(0.0100001, 0.01)


def test_the_initial_tail_message_does_not_round_to_the_limit(tmp_path, monkeypatch, capsys):
    """A tail just above the limit (the fuzz's "1.0e-04 > 0.0001"): the two numbers printed
    differ, and in the right order."""
    import re

    import spectral.biofilm.driver as driver
    from spectral.biofilm.options import RunOptions
    from symbolic.parameters import make_parameters

    tail = driver.initial_tail(RunOptions(grid="single", M=48), make_parameters("fig1"))
    monkeypatch.setattr(driver, "INITIAL_TAIL_LIMIT", tail / (1 + 1e-6))
    assert main(RUN + ["--n", "48", "--grid", "single", "--t-end", "0.02",
                       "--out", str(tmp_path / "x.nc")]) == 2
    line = _one_line(capsys)
    a, b = re.search(r"the Chebyshev tail of phi\(y, 0\) is (\S+) > (\S+);", line).groups()
    assert float(a) > float(b), line


@pytest.mark.parametrize("argv, message", [
    (["dispersion", "--model", "2", "--state", "uniform", "--k", "1,,2"],
     "biofilm: error: --k '1,,2' has an empty item; give comma-separated numbers (e.g. 1,2.5,3)"),
    (["dispersion", "--model", "2", "--state", "uniform", "--k", "1,2,"],
     "biofilm: error: --k '1,2,' has an empty item"),
    (["dispersion", "--model", "2", "--state", "uniform", "--k", ","],
     "biofilm: error: --k needs at least one wavenumber"),
])
def test_an_empty_item_of_k_is_refused(capsys, argv, message):
    assert main(argv) == 2
    assert _one_line(capsys).startswith(message)


@pytest.mark.parametrize("flag, value, what", [("--save-times", "0.1,,0.2", "times (T1,T2,...)"),
                                               ("--error-fields", "phi,,c",
                                                "field names (F1,F2,...)")])
def test_an_empty_item_of_a_run_list_is_refused(tmp_path, capsys, flag, value, what):
    with pytest.raises(SystemExit) as exc:
        main(RUN + ["--t-end", "0.3", flag, value, "--out", str(tmp_path / "x.nc")])
    assert exc.value.code == 2
    assert _one_line(capsys) == (f"biofilm run: error: argument {flag}: '{value}' has an "
                                 f"empty item; give comma-separated {what} "
                                 f"(see biofilm run --help)")


def test_a_dt_larger_than_t_end_is_refused_not_recorded(tmp_path, capsys):
    """Was: one step of 0.3, and the file recorded dt = 10."""
    out = tmp_path / "dt.nc"
    assert main(SINGLE + ["--dt", "10", "--t-end", "0.3", "--out", str(out)]) == 2
    assert _one_line(capsys) == ("biofilm: error: --dt 10 is larger than --t-end 0.3; give "
                                 "--dt <= --t-end")
    assert not out.exists()
    assert main(SINGLE + ["--dt", "0.3", "--t-end", "0.3", "--out", str(out)]) == 0
    assert open_run(out).attrs["dt"] == 0.3


# ---------------------------------------------------------------------------------------------
# 7. the real minimum of --n: what sets it, and the value, in the message and the docs
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("grid, n, smallest", [("front", 40, 80), ("single", 64, 110)])
def test_a_too_small_n_names_what_sets_the_limit_and_the_smallest_n(tmp_path, capsys, grid, n,
                                                                     smallest):
    out = tmp_path / "n.nc"
    # the tanh step, whose limits the help and the README quote (the compact step: 80, 99)
    assert main(RUN + ["--set", "initial_step=tanh", "--grid", grid, "--n", str(n),
                       "--t-end", "0.1", "--out", str(out)]) == 2
    line = _one_line(capsys)
    where = ("the front grid (Chebyshev nodes mapped around the front)" if grid == "front"
             else "the single grid (plain Chebyshev nodes)")
    assert line.startswith(f"biofilm: error: --n {n} is too small for the initial interface "
                           f"width w = 0.02 on {where}: the Chebyshev tail of phi(y, 0) is ")
    assert line.endswith(f"the interface width and the grid set how many intervals it needs: "
                         f"--n {smallest} and above resolve it here; increase --n or w")
    assert not out.exists()


def test_the_smallest_n_is_the_real_one():
    """From the smallest --n of the message on, every n passes the initial check (the tail is
    not monotone in n: on the front grid 72 and 76 pass, 73-75, 77-79 fail)."""
    from spectral.biofilm.driver import INITIAL_TAIL_LIMIT, initial_tail, smallest_resolving_M
    from spectral.biofilm.options import RunOptions
    from symbolic.parameters import make_parameters

    p = make_parameters("fig1", {"initial_step": "tanh"})  # the limits the help quotes
    for grid, expected in (("front", 80), ("single", 110)):
        opts = RunOptions(grid=grid, M=16, preset="fig1")
        assert smallest_resolving_M(opts, p) == expected
        assert initial_tail(opts.replace(M=expected - 1), p) > INITIAL_TAIL_LIMIT
        for M in range(expected, expected + 40):
            assert initial_tail(opts.replace(M=M), p) <= INITIAL_TAIL_LIMIT, (grid, M)


def test_the_help_and_the_docs_state_the_real_minimum(capsys, tmp_path):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "with the default w = 0.02, about 80 on the front grid and 110 on the single" in text
    doc = Path(__file__).resolve().parents[1] / "docs" / "commands.md"
    doc_text = " ".join(doc.read_text().split())
    assert ("with the default interface width `w = 0.02` at least 80 on the front grid and 110 "
            "on the single grid") in doc_text
    # and they are the real minimum: one less is refused, naming the value
    for grid, n in (("front", 80), ("single", 110)):
        out = tmp_path / f"{grid}.nc"
        assert main(["run", "--model", "2", "--preset", "fig1", "--grid", grid, "--n",
                     str(n - 1), "--t-end", "0.001", "--out", str(out), "--quiet"]) == 2
        assert f"--n {n} and above resolve it" in capsys.readouterr().err


def test_a_failed_block_names_its_row_in_the_whole_system():
    """BlockSystemError.row: the first non-finite row, counted in the whole system (the
    driver turns it into the field and the height)."""
    from spectral.biofilm.blocks import BlockDiagonalOperator, BlockSystemError
    from spectral.biofilm.stress.conservative import CoupledFactorization

    n = 6
    A = np.eye(n)
    B = np.eye(n)
    B[4, 2] = np.nan
    op = BlockDiagonalOperator([A, np.ones(3), B])
    fac = op.factorize(1.0, np.ones(2 * n + 3), 0.1)
    with pytest.raises(BlockSystemError, match="non-finite block") as exc:
        fac.solve(np.ones(2 * n + 3))
    assert exc.value.row == n + 3 + 4
    P = np.zeros((3, 3, n))
    P[1, 1, 5] = np.inf  # component xy, node 5
    with pytest.raises(BlockSystemError) as exc:
        CoupledFactorization(np.eye(n), P, np.ones(3 * n), 0.1)
    assert exc.value.row == n + 5


def test_a_linalg_error_of_any_command_is_exit_3_not_bad_input(monkeypatch, capsys):
    """The net in main for the other commands: numpy's LinAlgError (a ValueError) is a
    numerical failure, exit 3, one line."""
    import biofilm_cli.params as params

    def fail(args):
        raise np.linalg.LinAlgError("singular matrix")

    monkeypatch.setattr(params, "cmd_derive", fail)
    assert main(["derive"]) == 3
    assert _one_line(capsys) == "biofilm: failed: LinAlgError: singular matrix"


# ---------------------------------------------------------------------------------------------
# The independent 200-call fuzz (benchmarks/fuzz_cli.py; its table in benchmarks/README.md)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("argv, message", [
    # the fuzz's case: exit 0, the (out-of-range) phi0 ignored
    (["dispersion", "--model", "3", "--state", "solvent", "--kmax", "1.83", "--nk", "18",
      "--phi0", "-0.1"],
     "biofilm: error: --phi0 -0.1: the state solvent has no biomass (phi = 0); --phi0 is for "
     "the other states, --c0 sets the solvent state"),
    (["dispersion", "--model", "2", "--state", "uniform", "--k", "1", "--c0", "2"],
     "biofilm: error: --c0 2: the nutrient level of --state solvent, not of --state uniform"),
    (["dispersion", "--model", "2", "--state", "shear", "--k", "1", "--c0", "0.5"],
     "biofilm: error: --c0 0.5: the nutrient level of --state solvent, not of --state shear"),
    (["eigs", "--model", "2", "--state", "solvent", "--n", "8", "--phi0", "0.3"],
     "biofilm: error: --phi0 0.3: the state solvent has no biomass (phi = 0)"),
    (["eigs", "--model", "2", "--state", "steady", "--n", "8", "--c0", "1"],
     "biofilm: error: --c0 1: the nutrient level of --state solvent, not of --state steady"),
])
def test_a_base_state_value_the_state_does_not_have_is_refused(capsys, argv, message):
    """``--phi0`` of the solvent state, ``--c0`` of a biomass state: ignored before (exit 0,
    even out of range), as ``--gdot`` of a state without shear is refused."""
    assert main(argv) == 2
    assert _one_line(capsys).startswith(message)


def test_the_base_state_values_of_their_own_states_still_work(capsys):
    """The value given is the one used (the JSON records it)."""
    import json

    for state, flag, key in (("solvent", "--c0", "c0"), ("uniform", "--phi0", "phi0"),
                             ("shear", "--phi0", "phi0")):
        assert main(["dispersion", "--model", "2", "--state", state, "--k", "1", flag,
                     "0.35", "--json"]) == 0
        assert json.loads(capsys.readouterr().out)[key] == 0.35


def test_the_fill_values_of_the_step_history_say_what_they_mean(tmp_path):
    """The fuzz's "NaN in dt_limit" (a fixed-step run on the front grid) is no limit in force,
    and its fixed steps were shortened to land on the snapshots: both now in the variables'
    comments.  The steps land exactly on the snapshot times, each at most --dt."""
    out = tmp_path / "fixed.nc"
    assert main(["run", "--model", "2", "--preset", "fig1", "--set", "w=0.08", "--grid",
                 "front", "--n", "80", "--t-end", "0.05", "--dt", "0.01", "--save-every",
                 "0.0125", "--quiet", "--out", str(out)]) == 0
    ds = open_run(out)
    assert ds.attrs["dt"] == 0.01 and ds.attrs["step_control"] == "fixed"
    assert np.all(np.isnan(ds.dt_limit.values))
    assert ds.dt_limit.attrs["comment"].startswith("NaN where no limit is in force")
    assert np.isnan(ds.dt.values[0]) and ds.dt.attrs["comment"].startswith("NaN at t = 0")
    np.testing.assert_allclose(ds.t.values, 0.0125 * np.arange(5), rtol=0, atol=1e-15)
    h = ds.dt.values[1:]  # the last step before each snapshot
    assert np.all(h <= 0.01)
    # after the start-up: 0.0125 in ceil(0.0125/0.01) = 2 even steps
    np.testing.assert_allclose(h[1:], 0.0125 / 2, rtol=1e-12)


@pytest.mark.parametrize("n, target, neigs", [(8, 0.502, 2), (16, -0.0924, 4)])
def test_a_shift_invert_solve_of_a_small_block_is_the_dense_one(capsys, n, target, neigs):
    """The fuzz's "biofilm: error: ncv must be k+1<ncv<=n, ncv=3" (ARPACK's condition on a
    block too small for the neigs asked, exit 2 naming no flag): such a block is now solved
    densely.  The eigenvalues nearest the target are those of the dense solve of all finite
    eigenvalues at the same n."""
    import json

    base = ["eigs", "--model", "2", "--state", "steady", "--n", str(n), "--workers", "1",
            "--json"]
    assert main(base + [f"--target={target}", "--neigs", str(neigs)]) == 0
    near = [complex(e["re"], e["im"]) for e in json.loads(capsys.readouterr().out)["eigenvalues"]]
    assert main(base) == 0
    dense = np.array([complex(e["re"], e["im"])
                      for e in json.loads(capsys.readouterr().out)["eigenvalues"]])
    expected = dense[np.argsort(np.abs(dense - target))[:neigs]]
    assert len(near) == neigs
    np.testing.assert_allclose(sorted(near, key=lambda z: abs(z - target)), expected,
                               rtol=1e-8, atol=1e-12)


def test_a_steady_state_newton_cannot_find_is_a_numerical_failure_exit_3(capsys):
    """The fuzz's ``eigs --state steady --preset fig9 --n 12``: Newton's method does not
    converge (N = 1000, an unresolvable contact-line layer at n = 12); was exit 2, the status
    of bad input.  A resolvable N on the same n converges (exit 0)."""
    from linear_stability.base_states import SteadyStateError

    argv = ["eigs", "--model", "2", "--state", "steady", "--n", "12", "--workers", "1",
            "--preset", "fig9", "--json"]
    assert main(argv) == 3
    line = _one_line(capsys)
    assert line.startswith("biofilm: failed: SteadyStateError: state 'steady': Newton's method "
                           "did not converge (residual ")
    assert "try a smaller N (e.g. --set N=200) or a larger n" in line
    assert issubclass(SteadyStateError, ValueError)  # the library's callers catch it as before
    assert main(argv + ["--set", "N=200"]) == 0

"""``biofilm compare`` / ``biofilm figures``: files, summary consistency, identities, errors.

One small comparison (fig1, M = 96, t = 0.1) is run once for the module and checked against
values recomputed from its netCDF files by an independent path
(:func:`spectral.biofilm.adaptive_run.resample`, the files' own monitors).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from biofilm_cli.main import main
from spectral.biofilm.adaptive_run import resample
from spectral.biofilm.output import open_run

M_SMALL = 96
T_END = 0.1
RUNS = ("model1", "model2", "model3", "model1_consistent")
FIGURES = ("profiles", "differences", "vx_biofilm")


@pytest.fixture(scope="module")
def compared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("compare") / "fig1"  # not existing yet: compare creates it
    rc = main(["compare", "--preset", "fig1", "--n", str(M_SMALL), "--t-end", str(T_END),
               "--jobs", "2", "--quiet", "--out-dir", str(out)])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def summary(compared: Path) -> dict:
    return json.loads((compared / "summary.json").read_text())


def test_every_promised_file_is_written(compared: Path) -> None:
    expected = ["summary.json", "summary.md"] + [f"{r}.nc" for r in RUNS]
    expected += [f"{f}.{ext}" for f in FIGURES for ext in ("pdf", "png")]
    for name in expected:
        path = compared / name
        assert path.is_file() and path.stat().st_size > 0, name


def test_summary_records_the_settings(compared: Path, summary: dict) -> None:
    assert summary["preset"] == "fig1"
    assert summary["t_end"] == pytest.approx(T_END)
    assert summary["settings"]["M"] == M_SMALL
    ds = open_run(compared / "model2.nc")
    assert summary["parameters"]["Lambda"] == pytest.approx(float(ds.attrs["param_Lambda"]))
    assert "--n" in summary["settings"]["command_line"]
    # the other numerical defaults are fig1's own (symbolic/preset_numerics.py)
    assert (summary["settings"]["rtol"], summary["settings"]["front_courant"]) == (1e-3, 0.5)
    assert summary["settings"]["numerics_source"] == (
        "M: given; scheme: preset fig1; rtol: preset fig1; front_courant: preset fig1")
    md = (compared / "summary.md").read_text()
    assert "Numerical defaults from: M: given; scheme: preset fig1" in md
    for name in RUNS:
        assert f"| {name} |" in md


def test_run_diagnostics_agree_with_the_files(compared: Path, summary: dict) -> None:
    for name in RUNS:
        ds = open_run(compared / f"{name}.nc")
        r = summary["runs"][name]
        assert r["status"] == ds.attrs["status"]
        assert r["t_last"] == pytest.approx(float(ds.t[-1]))
        assert r["final"]["min_phi"] == pytest.approx(float(ds.min_phi[-1]), rel=1e-12)
        assert r["final"]["max_phi"] == pytest.approx(float(ds.max_phi[-1]), rel=1e-12)
        mbe = np.abs(ds.mass_budget_error.values)
        assert r["mass_budget_error_max"] == pytest.approx(float(mbe.max()), rel=1e-12)
        # the interface height lies where the resampled phi is half its maximum
        y = np.linspace(0.0, 1.0, summary["comparison_grid"]["n"])
        phi = resample(ds, y, ("phi",)).phi.values[-1]
        yh = r["final"]["interface"]["y_half"]
        assert np.interp(yh, y, phi) == pytest.approx(0.5 * phi.max(), rel=1e-2)
        assert 0.0 < r["final"]["interface"]["thickness"] < 1.0


@pytest.mark.parametrize("pair", ["model1-model2", "model2-model3", "model1_consistent-model2"])
def test_max_differences_agree_with_resampled_files(compared: Path, summary: dict,
                                                    pair: str) -> None:
    d = summary["differences"][pair]
    a, b = open_run(compared / f"{d['a']}.nc"), open_run(compared / f"{d['b']}.nc")
    y = np.linspace(0.0, 1.0, summary["comparison_grid"]["n"])
    fields = ("phi", "c", "vx", "tau_xy", "tau_yy")
    ra, rb = resample(a, y, fields), resample(b, y, fields)
    at_end = d["at"][f"{T_END:g}"]
    for f in fields:
        diff = np.abs(ra[f].values[-1] - rb[f].values[-1])
        scale = float(np.max(np.abs(ra[f].values[-1])))  # two interpolation formulas: rounding
        assert at_end[f]["max"] == pytest.approx(float(diff.max()), rel=1e-9, abs=1e-13 * scale)
    def network_xy(ds, r):  # the run's own phi tau_xy (tau_n form), else the product
        if ds.attrs.get("stress_form") == "tau_n":
            return resample(ds, y, ("phi_tau_xy",)).phi_tau_xy.values[-1]
        return r.phi.values[-1] * r.tau_xy.values[-1]

    na, nb = network_xy(a, ra), network_xy(b, rb)
    prod = np.abs(na - nb)
    scale = float(np.max(np.abs(na)))
    assert at_end["phi_tau_xy"]["max"] == pytest.approx(float(prod.max()), rel=1e-9,
                                                        abs=1e-13 * scale)
    # every common snapshot is reported, in time order
    times = [r["t"] for r in d["per_time"]]
    assert times == sorted(times) and times[-1] == pytest.approx(T_END)
    assert len(times) == min(a.sizes["t"], b.sizes["t"])


def test_models_2_and_3_share_phi_and_c_to_rounding(summary: dict) -> None:
    """In 1-D the phi, c equations of model 2 and the nonseparable model are identical."""
    d = summary["differences"]["model2-model3"]
    for row in d["per_time"]:
        assert row["max_abs_difference"]["phi"]["max"] <= 1e-12
        assert row["max_abs_difference"]["c"]["max"] <= 1e-12
    # ... while their stresses differ (model 3's stress diffusion): the comparison can tell
    assert d["at"][f"{T_END:g}"]["tau_yy"]["max"] > 1e-6


def test_model1_differs_from_model2_in_phi(summary: dict) -> None:
    """The closure term of model 1 enters the chemical potential: phi differs, slightly."""
    v = summary["differences"]["model1-model2"]["at"][f"{T_END:g}"]["phi"]["max"]
    assert 0.0 < v < 1e-2


def test_claims_report_quotes_the_summary(compared: Path, summary: dict, tmp_path: Path) -> None:
    """``figures/claims.md`` takes its numbers from the summaries (here: the fig1 group)."""
    from comparison.claims import claims_report

    (tmp_path / "fig1").symlink_to(compared, target_is_directory=True)
    text = claims_report(tmp_path, tmp_path / "no-figures")
    d = summary["differences"]["model1-model2"]["per_time"]
    first = next(r for r in d if r["t"] > 0)
    assert f"{first['t']:g}: {first['max_abs_difference']['phi']['max']:.1e}" in text
    mbe = max(r["mass_budget_error_max"] for r in summary["runs"].values())
    assert f"max mass budget error {mbe:.1e}" in text


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("biofilm: error: ")
    return err[0]


def test_unknown_preset_is_a_one_line_error(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--preset", "fig2", "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
    assert "--preset" in capsys.readouterr().err


def test_bad_parameter_is_a_one_line_error(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["compare", "--preset", "fig1", "--set", "a=2", "--out-dir", str(tmp_path)])
    assert rc == 2
    assert "'a'" in _error_line(capsys)


@pytest.mark.parametrize("jobs", ["0", "-1"])
def test_bad_jobs_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      jobs: str) -> None:
    rc = main(["compare", "--preset", "fig1", "--jobs", jobs, "--out-dir", str(tmp_path)])
    assert rc == 2
    assert "--jobs" in _error_line(capsys)


def test_unwritable_out_dir_is_a_one_line_error(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    rc = main(["compare", "--preset", "fig1", "--out-dir", str(blocker / "sub")])
    assert rc == 2
    assert "--out-dir" in _error_line(capsys)


def test_too_small_grid_is_a_one_line_error(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["compare", "--preset", "fig1", "--n", "16", "--t-end", "0.1", "--jobs", "1",
               "--out-dir", str(tmp_path)])
    assert rc == 2
    assert "M = 16" in _error_line(capsys)


def test_figures_unknown_group_is_rejected(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["figures", "--only", "nonsense"])
    assert exc.value.code == 2
    assert "--only" in capsys.readouterr().err


def test_a_stopped_model_is_kept_and_reported(tmp_path: Path) -> None:
    """fig6 with the paper's closure modulus: model 1 stops at t ~ 1e-3 (docs/model.md section 9);
    its file and the time, place and reason of the stop are kept, the other models finish.
    (Runs and summary only: the figures are covered by the module's comparison.)"""
    from comparison.runs import RunSpec, run_comparison
    from comparison.summary import build_summary

    specs = [RunSpec("model1", 1), RunSpec("model2", 2)]
    out = run_comparison("fig6", {"closure_modulus": "Gamma2/N"}, tmp_path, M=M_SMALL,
                         t_end=0.01, specs=specs, jobs=2)
    assert [o.name for o in out] == ["model1", "model2"]
    s = build_summary(tmp_path, ["model1", "model2"])
    m1 = s["runs"]["model1"]
    assert not m1["completed"] and m1["stopped"] is not None
    ds = open_run(tmp_path / "model1.nc")
    assert ds.attrs["status"].startswith("failed") and m1["status"] == ds.attrs["status"]
    assert out[0].status == ds.attrs["status"]
    assert 0.0 < m1["stopped"]["t"] < 0.01 and 0.0 <= m1["stopped"]["y"] <= 1.0
    assert "positive definite" in m1["stopped"]["reason"]
    assert m1["t_last"] <= m1["stopped"]["t"]
    assert s["runs"]["model2"]["completed"]
    assert s["differences"]["model1-model2"]["common_times"][-1] == pytest.approx(m1["t_last"])


@pytest.mark.slow
def test_figures_only_stability_writes_the_stability_figures(tmp_path: Path) -> None:
    """``biofilm figures --only stability`` (~40 s): every stability figure as PDF + PNG."""
    rc = main(["figures", "--only", "stability", "--quiet", "--out-dir", str(tmp_path),
               "--run-dir", str(tmp_path / "runs")])
    assert rc == 0
    pngs = sorted(p.stem for p in (tmp_path / "stability").glob("*.png"))
    pdfs = sorted(p.stem for p in (tmp_path / "stability").glob("*.pdf"))
    assert pngs == pdfs and len(pngs) >= 5


def test_which_stress_the_figures_mark_as_not_grid_converged():
    """comparison.figures.stress_unconverged: the ``tau_n`` default (new coefficients,
    filtered) of every model is converged, a ``tau_n`` run without those is not; in the
    ``tau`` form only model 3's (stress diffusion)."""
    import xarray as xr

    from comparison.figures import stress_unconverged

    def ds(**attrs):
        return xr.Dataset(attrs=attrs)

    default = {"stress_form": "tau_n", "stress_coefficients": "new", "stress_filtered": 1}
    assert stress_unconverged(ds(model=1, stress_form="tau"))
    assert not stress_unconverged(ds(model=1, **default))
    assert not stress_unconverged(ds(model=2, **default))
    assert not stress_unconverged(ds(model=3, **default))
    assert stress_unconverged(ds(model=2, stress_form="tau"))
    assert not stress_unconverged(ds(model=3, stress_form="tau"))
    for model in (1, 2, 3):
        assert stress_unconverged(ds(model=model, **{**default, "stress_filtered": 0}))
        assert stress_unconverged(ds(model=model,
                                     **{**default, "stress_coefficients": "extrapolated"}))

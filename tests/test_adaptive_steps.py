"""Adaptive steps of the front-resolved runs (the default of ``biofilm run``).

Properties: the field-wise error scale is the field's largest magnitude; ``vx`` and the
boundary rows stay out of the error norm; the front step limit is ``courant dy_f / |v|``
and every adaptive step keeps it; models 2 and 3 give bitwise the same ``phi`` and ``c`` under
adaptive steps (the step control sees only ``phi, c``); the global error of ``phi`` follows
the tolerance; the front step limit changes ``phi`` by less than the time-stepping error it
is meant to leave alone; bad options fail before a file is written.
"""

from __future__ import annotations

import numpy as np
import pytest

from spectral.biofilm.adaptive_run import (
    DEFAULT_RTOL,
    FRONT_COURANT,
    default_error_fields,
    front_step_limit,
    resample,
    run_front_resolved,
)
from spectral.biofilm.problem import ERROR_FIELDS, STRESS, BiofilmProblem
from spectral.timestepping.controller import ErrorNorm
from spectral.timestepping.system import ImplicitSystem
from symbolic.parameters import make_parameters
from symbolic.preset_numerics import preset_numerics

Y = np.linspace(0.0, 1.0, 2001)


def fig1():
    """fig1 with the tanh initial step, the data these step-control cases were sized on (with
    the compact step the front limit does not bind by t = 1, and the plain M = 96 grid of the
    fixed-map case loses positivity at t ~ 0.47: figures/README.md, "Trace biomass")."""
    return make_parameters("fig1", {"initial_step": "tanh"})


def _run(model=2, **kw):
    opts = dict(M=96, t_end=0.5, save_times=[0.25, 0.5], width=0.005, check_min=0.01)
    opts.update(kw)
    return run_front_resolved(model, fig1(), **opts)


def test_fieldwise_scale_is_the_largest_magnitude_of_the_group():
    X = np.array([2.0, -0.5, 0.0, 1.0, 0.0])
    e = np.array([0.0, 0.02, 0.02, 0.0, 1e-3])
    norm = ErrorNorm(1e-2, 1e-6, 5, kind="max", fieldwise=[slice(0, 3)])
    # group {0, 1, 2}: scale 1e-6 + 1e-2 * 2; component 4 pointwise: scale 1e-6
    assert norm(e, X, X) == pytest.approx(max(0.02 / (1e-6 + 0.02), 1e-3 / 1e-6))
    e[4] = 0.0
    assert norm(e, X, X) == pytest.approx(0.02 / (1e-6 + 0.02))
    pointwise = ErrorNorm(1e-2, 1e-6, 5, kind="max")
    assert pointwise(e, X, X) == pytest.approx(0.02 / 1e-6)  # X_2 = 0: only atol
    with pytest.raises(ValueError, match="fieldwise"):
        ErrorNorm(1e-2, 1e-6, 5, fieldwise=[slice(3, 9)])


def test_error_weights_leave_out_vx_and_the_boundary_rows():
    pb = BiofilmProblem(1, fig1(), 32)
    w = pb.error_weights()
    assert np.all(w[pb.slices["vx"]] == 0.0)
    assert np.all(w[pb.algebraic_rows()] == 0.0)
    for name in ("phi",) + STRESS:
        assert np.all(w[pb.slices[name]] == 1.0)
    assert np.all(w[pb.slices["c"]][1:-1] == 1.0) and w[pb.iQ] == 1.0
    assert pb.error_fieldwise() == [pb.slices[name] for name in STRESS]
    only = BiofilmProblem(2, fig1(), 32, error_fields=("phi", "c"))
    w2 = only.error_weights()
    assert not np.any(w2[np.r_[only.slices["vx"], only.slices["tau_xy"]]])
    assert default_error_fields(1) == ERROR_FIELDS
    assert default_error_fields(2) == default_error_fields(3) == ("phi", "c")
    with pytest.raises(ValueError, match="error_fields"):
        BiofilmProblem(2, fig1(), 32, error_fields=("vy",))
    with pytest.raises(ValueError, match="error_fields"):
        BiofilmProblem(2, fig1(), 32, subsystem="phi_c", error_fields=("tau_xy",))


def test_front_step_limit():
    y = np.array([0.0, 0.1, 0.2, 0.25, 0.3, 1.0])
    assert front_step_limit(y, 0.22, 0.01, 0.15) == pytest.approx(0.15 * 0.05 / 0.01)
    assert front_step_limit(y, 0.22, -0.01, 0.15) == pytest.approx(0.15 * 0.05 / 0.01)
    assert front_step_limit(y, 0.22, 0.01, 0.15, h_max=0.1) == 0.1
    assert front_step_limit(y, None, 0.01, 0.15, h_max=0.3) == 0.3
    assert front_step_limit(y, 0.22, np.nan, 0.15) == np.inf


def test_operator_difference_equals_the_linear_difference():
    """The SBDF error estimate applies the assembled L(X*) instead of rebuilding it."""
    pb = BiofilmProblem(1, fig1(), 24, stress_form="tau")
    sys = ImplicitSystem(pb, pb.size)
    rng = np.random.default_rng(3)
    X0 = pb.join({name: 0.3 + 0.1 * rng.random(pb.n) for name in pb.fields})
    Xa, Xb, X = (X0 + 0.01 * rng.standard_normal(pb.size) for _ in range(3))
    L = sys.operator(Xa, 0.0)
    ref = sys.linear_difference(Xa, Xb, X, 0.0, 0.0)
    got = sys.operator_difference(L, Xb, X, 0.0)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def test_default_is_adaptive_and_models_2_and_3_stay_identical():
    a = _run(2)
    b = _run(3)
    own = preset_numerics("fig1")  # fig1's own tolerance and front step limit
    assert a.attrs["step_control"] == "adaptive" and a.attrs["rtol"] == own.rtol
    assert a.attrs["error_fields"] == "phi,c" and a.attrs["front_courant"] == own.front_courant
    assert np.array_equal(a.phi.values, b.phi.values)
    assert np.array_equal(a.c.values, b.c.values)
    assert np.array_equal(a.remap_t.values, b.remap_t.values)
    assert not np.array_equal(a.tau_yy.values, b.tau_yy.values)  # the stresses do differ
    # every snapshot's last step keeps the front step limit in force
    k = np.isfinite(a.dt_limit.values)
    assert k.sum() >= 2
    assert np.all(a.dt.values[k] <= a.dt_limit.values[k] * (1 + 1e-12))


def test_front_step_limit_binds_and_costs_less_than_the_time_error():
    """The limit is a stability safeguard: tightening it 3x adds steps but changes phi by
    less than half the time-stepping error of the global default run (against tight steps;
    its tolerance given, fig1's own is tighter)."""
    t_end = 1.0
    runs = {c: _run(t_end=t_end, save_times=[t_end], front_courant=c, rtol=DEFAULT_RTOL)
            for c in (FRONT_COURANT, FRONT_COURANT / 3)}
    steps = {c: ds.attrs["stats_steps"] for c, ds in runs.items()}
    assert steps[FRONT_COURANT / 3] > 1.4 * steps[FRONT_COURANT]
    tight = _run(t_end=t_end, save_times=[t_end], rtol=1e-5, front_courant=FRONT_COURANT / 3)
    phi = {c: resample(ds, Y).phi.values[-1] for c, ds in runs.items()}
    ref = resample(tight, Y).phi.values[-1]
    time_error = np.abs(phi[FRONT_COURANT] - ref).max()
    assert 0 < np.abs(phi[FRONT_COURANT] - phi[FRONT_COURANT / 3]).max() < 0.5 * time_error


def test_global_error_follows_the_tolerance():
    """Error per step with SBDF2: the global error of phi falls with rtol (order ~0.5 per
    decade measured on fig1 at t = 1, below the smooth-case 2/3: the contact line)."""
    opts = dict(t_end=1.0, save_times=[1.0], subsystem="phi_c")
    ref = resample(_run(rtol=1e-6, **opts), Y).phi.values[-1]
    rtols = np.array([3e-2, 3e-3, 3e-4])
    errs = np.array([np.abs(resample(_run(rtol=r, **opts), Y).phi.values[-1] - ref).max()
                     for r in rtols])
    assert np.all(np.diff(errs) < 0)
    slope = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    assert 0.3 < slope < 1.0


@pytest.mark.parametrize(
    ("option", "match"),
    [
        ({"front_courant": 0.0}, "front_courant"),
        ({"error_control": "global"}, "error_control"),
        ({"atol": -1.0}, "atol"),
        ({"dt_max": 0.0}, "dt_max"),
        ({"rtol": 0.0}, "rtol"),
        ({"error_fields": ("vy",)}, "error_fields"),
        ({"dt": 0.01, "front_courant": 0.1}, "front_courant needs adaptive"),
        ({"dt": 0.01, "error_fields": ("phi",)}, "error_fields needs adaptive"),
    ],
)
def test_bad_adaptive_options_fail_before_a_file_is_written(tmp_path, option, match):
    out = tmp_path / "run.nc"
    with pytest.raises(ValueError, match=match):
        _run(out=out, **option)
    assert not out.exists()


def test_cli_steps_options(tmp_path, capsys):
    from biofilm_cli.main import main
    from spectral.biofilm.output import open_run

    base = ["run", "--model", "2", "--preset", "fig1", "--t-end", "0.05", "--quiet"]
    assert main(base + ["--out", str(tmp_path / "a.nc")]) == 0
    a = open_run(tmp_path / "a.nc")
    assert a.attrs["step_control"] == "adaptive"
    assert a.attrs["rtol"] == preset_numerics("fig1").rtol  # fig1's own default
    assert main(base + ["--graded", "0.01", "--out", str(tmp_path / "g.nc")]) == 0
    g = open_run(tmp_path / "g.nc")
    assert g.attrs["step_control"] == "fixed" and "rate=0.01" in g.attrs["dt"]
    assert main(base + ["--rtol", "1e-2", "--atol", "1e-6", "--error-fields", "phi,c,tau_yy",
                        "--front-courant", "0.1", "--out", str(tmp_path / "r.nc")]) == 0
    r = open_run(tmp_path / "r.nc")
    assert (r.attrs["rtol"], r.attrs["atol"]) == (1e-2, 1e-6)
    assert r.attrs["error_fields"] == "phi,c,tau_yy" and r.attrs["front_courant"] == 0.1
    capsys.readouterr()
    for argv, fragment in (
        (["--graded", "0"], "--graded"),
        (["--error-fields", "phi,vy"], "--error-fields"),
        (["--front-courant", "-1"], "--front-courant"),
        (["--grid", "single", "--graded", "0.01"], "front grid"),
    ):
        out = tmp_path / "bad.nc"
        assert main(base + argv + ["--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1
        assert not out.exists()


def test_front_step_limit_also_on_a_fixed_map_and_in_a_replay():
    from spectral.mapped_grid import IdentityMap

    fixed = _run(mapping=IdentityMap())
    assert int(fixed.n_remaps[-1]) == 0
    assert np.all(np.isfinite(fixed.dt_limit.values[1:]))
    a = _run()
    sched = list(zip(a.remap_t.values, a.remap_center.values, strict=True))
    b = _run(remap_schedule=sched)
    assert np.array_equal(a.phi.values, b.phi.values)
    assert np.array_equal(a.dt_limit.values, b.dt_limit.values, equal_nan=True)


@pytest.mark.parametrize(("model", "rotation"), [(1, "explicit"), (2, "explicit"),
                                                 (3, "explicit"), (3, "implicit")])
def test_matrix_free_operator_equals_the_assembled_one(model, rotation):
    pb = BiofilmProblem(model, fig1(), 24, stress_rotation=rotation, stress_form="tau")
    rng = np.random.default_rng(model)
    y = pb.y
    fields = {"phi": 0.2 + 0.1 * np.cos(3 * y), "c": 1 - 0.3 * y ** 2, "vx": y ** 2}
    fields.update({name: 0.1 * rng.standard_normal(pb.n) for name in STRESS})
    X_star = pb.join(fields)
    X = X_star + 0.05 * rng.standard_normal(pb.size)
    for name, s in pb.slices.items():
        ref = (pb.linear_operator(X_star) @ X)[s]
        got = pb.apply_linear(X_star, X)[s]
        assert np.abs(got - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0), name
    assert pb.implements("apply_linear")
    assert ImplicitSystem(pb, pb.size).refine  # a plain IMEXSolver refines its solves ...
    assert not ImplicitSystem(pb, pb.size, refine=False).refine  # ... the driver does not


def test_progress_and_monitor_show_the_last_step_across_remaps(tmp_path, capsys):
    from biofilm_cli.main import main
    from spectral.biofilm.output import open_run

    out = tmp_path / "p.nc"
    assert main(["run", "--model", "2", "--preset", "fig1", "--t-end", "0.5",
                 "--set", "initial_step=tanh", "--save-every", "0.05", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    ds = open_run(out)
    assert int(ds.n_remaps[-1]) >= 3
    assert "dt=" in err and "dt=nan" not in err
    assert np.all(np.isfinite(ds.dt.values[1:])) and np.all(ds.dt.values[1:] > 0)

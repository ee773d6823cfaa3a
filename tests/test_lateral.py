"""Lateral stability: the 2-D linearisation (symbolic.lateral) and its eigenvalue problem
(linear_stability.lateral).

The symbolic derivations take tens of seconds (sympy) and the first numerical use compiles the
rows (cached on disk afterwards): those tests are ``slow``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

import biofilm_cli.main as cli_main
from linear_stability.lateral import (
    _interior_interpolation,
    chebyshev_jets,
    check_kx,
    check_lateral_model,
)
from linear_stability.operators import chebyshev_grid
from symbolic.parameters import make_parameters


def run(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str, str]:
    code = cli_main.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


# ---------------------------------------------------------------------------------------------
# fast: building blocks and bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [-1.0, float("nan"), 1e5, "x"])
def test_check_kx_names_the_range(bad: object) -> None:
    with pytest.raises(ValueError, match=r"kx .*\[0, 10000\]"):
        check_kx(bad)


def test_model_1_is_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match="models 2, 3"):
        check_lateral_model(1)
    assert check_lateral_model(3).stress_diffusion


def test_chebyshev_jets_are_exact_for_polynomials() -> None:
    grid = chebyshev_grid(16)
    y = np.asarray(grid.y)
    jets = chebyshev_jets(grid, 2 * y**3 - y + 0.5)
    assert np.max(np.abs(jets[1] - (6 * y**2 - 1))) < 1e-12
    assert np.max(np.abs(jets[2] - 12 * y)) < 1e-11
    assert np.max(np.abs(jets[3] - 12)) < 1e-10
    assert np.all(jets[4] == 0.0)  # the chopped coefficients: exactly zero
    lin = chebyshev_jets(grid, 0.3 * y)
    assert np.all(lin[2] == 0.0) and np.max(np.abs(lin[1] - 0.3)) < 1e-14


def test_pressure_space_is_the_polynomials_of_degree_M_minus_2() -> None:
    M = 12
    y = np.asarray(chebyshev_grid(M).y)
    Ip = _interior_interpolation(y)
    p = np.polynomial.Polynomial(np.arange(1.0, M))  # degree M - 2
    assert np.max(np.abs(Ip @ p(y[1:-1]) - p(y))) < 1e-10
    q = np.polynomial.Chebyshev.basis(M - 1, domain=[0, 1])  # degree M - 1: not reproduced
    assert np.max(np.abs(Ip @ q(y[1:-1]) - q(y))) > 0.5


@pytest.mark.parametrize("kx, msg", [("1,,2", "empty item"), ("0:1", "KMIN:KMAX:NK"),
                                     ("0:1:0", "NK = 0"), ("-1", "allowed range"),
                                     ("0:1:x", "NK must be an integer")])
def test_cli_kx_bad_input(capsys: pytest.CaptureFixture, kx: str, msg: str) -> None:
    code, _, err = run(capsys, "eigs", "--model", "2", "--state", "uniform", "--kx", kx)
    assert code == 2 and msg in err and len(err.strip().splitlines()) == 1


def test_cli_kx_refuses_model_1_and_the_solvent(capsys: pytest.CaptureFixture) -> None:
    code, _, err = run(capsys, "eigs", "--model", "1", "--state", "uniform", "--kx", "1")
    assert code == 2 and "models 2, 3" in err
    code, _, err = run(capsys, "eigs", "--model", "2", "--state", "solvent", "--kx", "1")
    assert code == 2 and "solvent" in err


# ---------------------------------------------------------------------------------------------
# slow: the symbolic derivation
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("model, regularised", [(2, False), (3, False), (2, True), (3, True)])
def test_kx0_reduces_to_the_1d_linearisation(model: int, regularised: bool) -> None:
    from symbolic.lateral import continuity_at_kx0, hat, kx0_reduction

    red = kx0_reduction(model, regularised=regularised)
    assert set(red) == {"phi", "c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz"}
    assert all(v == 0 for v in red.values()), red
    assert continuity_at_kx0() == hat("vy", 1)


@pytest.mark.slow
def test_chemical_potential_force_is_a_gradient_at_the_uniform_state() -> None:
    from symbolic.lateral import uniform_gradient_force

    f = uniform_gradient_force(2)
    assert f["residual_x"] == 0 and f["residual_y"] == 0
    assert f["vx"] != 0  # there is a force: it is the pressure's to balance


@pytest.mark.slow
@pytest.mark.parametrize("model", [2, 3])
def test_uniform_branches_are_the_1d_branches_at_k2_plus_kx2(model: int) -> None:
    from symbolic.dispersion import branches
    from symbolic.lateral import KX, uniform_branches
    from symbolic.notation import S

    two = uniform_branches(model)
    one = branches(model, "uniform")
    k = S.k
    for name in ("phase", "nutrient"):
        shifted = one[name].subs(k, sp.sqrt(k**2 + KX**2))
        assert sp.simplify(two[name] - shifted) == 0, name
    stress = one["stress"].subs(k, sp.sqrt(k**2 + KX**2))
    assert sp.simplify(two["stress"] - stress) == 0
    assert two["phase"].has(KX)


@pytest.mark.slow
def test_derive_lateral_prints_the_system(capsys: pytest.CaptureFixture) -> None:
    code, out, _ = run(capsys, "derive", "--lateral", "--model", "3")
    assert code == 0
    assert "2-D shear cell" in out and "(verified)" in out and "s_phase" in out
    assert "NOT" not in out


# ---------------------------------------------------------------------------------------------
# slow: the eigenvalue problem
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fig5():
    return make_parameters("fig5")


@pytest.mark.slow
@pytest.mark.parametrize("model, state", [(2, "uniform"), (2, "shear"), (3, "shear")])
def test_kx0_matrix_is_the_1d_jacobian(fig5, model: int, state: str) -> None:
    """Every block of the generated operator at kx = 0 equals the 1-D complex-step Jacobian,
    except the stretching ``e = d_y ve`` in the stress rows: the 1-D operator zeroes ``ve`` at
    the wall nodes before it differentiates it, the 2-D rows differentiate it analytically
    (equal in the continuum, since the wall rows make ``ve = 0`` there)."""
    from linear_stability.base_states import make_base_state
    from linear_stability.lateral import LateralOperator
    from linear_stability.operators import STRESS, UNKNOWNS

    b = make_base_state(model, state, fig5, 16, phi0=0.2, regularisation="auto")
    A, B, _, names, _ = LateralOperator(b).pencil(0.0)
    A1, B1 = b.disc.pencil(b.X)
    assert names == UNKNOWNS and np.array_equal(B, B1)
    scale = np.maximum(np.abs(A1).max(axis=1, keepdims=True), 1e-300)
    err = np.abs(A - A1) / scale
    for f in UNKNOWNS:
        for g in UNKNOWNS:
            e = err[b.disc.slices[f], b.disc.slices[g]].max()
            if f in STRESS and g in ("phi", "w"):
                continue
            assert e < 1e-11, (f, g, e)


@pytest.mark.slow
@pytest.mark.parametrize("model, state", [(2, "uniform"), (3, "shear")])
def test_kx0_spectrum_equals_the_1d_spectrum(fig5, model: int, state: str) -> None:
    from linear_stability.lateral import lateral_spectrum
    from linear_stability.spectrum import compute_spectrum

    M = 20
    one = [e.value for e in compute_spectrum(model, state, fig5, M, phi0=0.2).eigenvalues
           if e.converged and abs(e.value) > 1e-14]
    two = np.array([e.value for e in lateral_spectrum(model, state, fig5, 0.0, M=M,
                                                      phi0=0.2).eigenvalues if e.converged])
    worst = max(np.min(np.abs(two - v)) / abs(v) for v in one)
    assert len(one) > 40 and worst < 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("model", [2, 3])
def test_uniform_state_matches_the_closed_forms_at_kx(fig5, model: int) -> None:
    from linear_stability.lateral import lateral_spectrum, uniform_closed_forms

    kx = 0.7
    s = lateral_spectrum(model, "uniform", fig5, kx, M=32, phi0=0.2)
    lam = s.values()
    conv = np.array([e.converged for e in s.eigenvalues])
    for name, vals in uniform_closed_forms(model, fig5, 0.2, kx).items():
        for v in vals[:10]:
            j = int(np.argmin(np.abs(lam - v)))
            assert abs(lam[j] - v) <= 1e-8 * abs(v), (name, v, lam[j])
            assert conv[j], (name, v)
    # the long-wave instability: fig5 (chi = 0.65, phi0 = 0.2) is inside the spinodal, the
    # n = 0 biomass mode grows at small kx, as (5.4) with k = kx
    phase0 = uniform_closed_forms(model, fig5, 0.2, kx)["phase"][0].real
    assert phase0 > 0


@pytest.mark.slow
def test_parallel_kx_equals_serial_and_json(fig5, capsys: pytest.CaptureFixture) -> None:
    from linear_stability.lateral import lateral_spectra

    kxs = [0.3, 1.5]
    a = lateral_spectra(2, "uniform", fig5, kxs, workers=1, M=16, phi0=0.2, target=0.0,
                        neigs=4)
    b = lateral_spectra(2, "uniform", fig5, kxs, workers=2, M=16, phi0=0.2, target=0.0,
                        neigs=4)
    for sa, sb in zip(a, b, strict=True):
        assert np.array_equal(sa.values(), sb.values())
    code, out, _ = run(capsys, "eigs", "--model", "2", "--state", "uniform", "--preset", "fig5",
                       "--n", "16", "--kx", "0.3,1.5", "--target", "0", "--neigs", "4",
                       "--json", "--workers", "1")
    d = json.loads(out)
    assert code == 0 and d["kx"] == kxs
    for key in ("model", "state", "parameters", "n", "eigenvalues", "drift_check",
                "regularisation", "base_state"):
        assert key in d
    assert all("kx" in e for e in d["eigenvalues"])
    lead = [x.leading().value.real for x in a]
    assert d["growth_rate"] == pytest.approx(lead, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# a run's snapshot as the base state
# ---------------------------------------------------------------------------------------------


def _fake_run(path, phi: float = 0.2) -> None:
    """A run file of the uniform state (what `biofilm run` writes, the variables used)."""
    import xarray as xr

    s = np.linspace(0.0, 1.0, 41)
    t = np.array([0.0, 1.0])
    shape = (t.size, s.size)
    data = {f: (("t", "s"), np.zeros(shape)) for f in
            ("c", "vx", "tau_xx", "tau_xy", "tau_yy", "tau_zz")}
    data["phi"] = (("t", "s"), np.full(shape, phi))
    data["y"] = (("t", "s"), np.tile(s, (t.size, 1)))
    ds = xr.Dataset(data, coords={"t": t, "s": s},
                    attrs={"model": 2, "param_preset": "fig5", "param_overridden": "phi_v",
                           "param_phi_v": 0.0})
    ds.to_netcdf(path)


def test_snapshot_bad_input(tmp_path) -> None:
    from linear_stability.snapshot import snapshot_base

    f = tmp_path / "run.nc"
    _fake_run(f)
    with pytest.raises(ValueError, match=r"t = 5 is outside the allowed range \[0, 1\]"):
        snapshot_base(f, 5.0, 16)
    with pytest.raises(ValueError, match="differs from the run's model 2"):
        snapshot_base(f, 0.0, 16, model=3)
    with pytest.raises(ValueError, match="no such file"):
        snapshot_base(tmp_path / "absent.nc", 0.0, 16)
    base = snapshot_base(f, 0.6, 16)
    assert base.info["t"] == 1.0 and "frozen-time" in base.info["note"]
    # the uniform state is steady: its own rate of change is rounding
    assert base.info["rate_of_change"]["max"] < 1e-9


@pytest.mark.slow
def test_snapshot_of_the_uniform_state_has_its_spectrum(tmp_path, fig5) -> None:
    from linear_stability.lateral import lateral_spectrum
    from linear_stability.snapshot import snapshot_base

    f = tmp_path / "run.nc"
    _fake_run(f)
    M = 16
    bases = [snapshot_base(f, 0.0, Mx) for Mx in (M, 24, 20)]
    snap = lateral_spectrum(2, "snapshot", bases[0].params, 0.7, M=M, bases=bases)
    ref = lateral_spectrum(2, "uniform", fig5, 0.7, M=M, phi0=0.2)
    a = np.array([e.value for e in ref.eigenvalues if e.converged])
    b = np.array([e.value for e in snap.eigenvalues if e.converged])
    assert a.size == b.size > 30
    # the converged rates claim 1e-8 (drift rtol); the snapshot's fields come through the
    # interpolation and differ from the uniform state's in the last bits
    assert max(np.min(np.abs(b - v)) / abs(v) for v in a if v != 0) < 1e-9


def test_stokes_eigenvalues_of_the_channel() -> None:
    """The roots satisfy the wall conditions of the even and odd modes, increase, and the
    slowest lies above ``kx^2 + pi^2`` (no-slip for both components confines more than the
    1-D ``sin(pi y)``)."""
    from linear_stability.lateral import stokes_eigenvalues

    kx = 1.3
    K = stokes_eigenvalues(kx, 6)
    q = np.sqrt(K - kx**2)
    even = q[0::2] * np.tan(q[0::2] / 2) + kx * np.tanh(kx / 2)
    odd = q[1::2] / np.tan(q[1::2] / 2) - kx / np.tanh(kx / 2)
    assert np.max(np.abs(even)) < 1e-9 and np.max(np.abs(odd)) < 1e-9
    assert np.all(np.diff(K) > 0) and K[0] > kx**2 + np.pi**2
    with pytest.raises(ValueError, match=r"\(0, inf\)"):
        stokes_eigenvalues(0.0)


@pytest.mark.slow
@pytest.mark.parametrize("kx", [0.7, 2.0])
def test_uniform_flow_modes_are_the_stokes_modes(fig5, kx: float) -> None:
    """Model 2 at the uniform state: the flow block is Stokes flow with the viscoelastic
    viscosity ``nu + a phi0/(Re_n (1 + Lambda1 lambda))``; its viscous roots at the channel's
    Stokes eigenvalues."""
    from linear_stability.lateral import (
        lateral_spectrum,
        stokes_eigenvalues,
        uniform_flow_rates,
    )

    s = lateral_spectrum(2, "uniform", fig5, kx, M=24, phi0=0.2)
    lam = s.values()
    conv = np.array([e.converged for e in s.eigenvalues])
    ref = uniform_flow_rates(fig5, 0.2, stokes_eigenvalues(kx, 4))
    for v in ref[:, 0]:
        j = int(np.argmin(np.abs(lam - v)))
        assert abs(lam[j] - v) <= 1e-10 * abs(v) and conv[j]
    assert np.all(np.abs(ref[:, 1] + 1 / float(fig5["Lambda1"])) < 1e-6)  # elastic roots

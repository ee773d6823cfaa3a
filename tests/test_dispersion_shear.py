"""The sheared state (d) in closed form and as normal modes (issue 17): ``symbolic.shear``,
``biofilm dispersion --state shear`` and ``biofilm_kinetics.dispersion(model, "shear", k)``.

Every assertion is a mathematical statement: the limit ``gdot -> 0`` is the uniform state's
closed forms (symbolic.dispersion), the steady stress solves the steady stress equations
derived from the constitutive law (symbolic.kinematics), the closed forms are eigenvalues of
``M(k)``, the branches are eigenvalues of the Chebyshev EVP, and the mirror ``gdot -> -gdot``
leaves the spectrum unchanged.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

from biofilm_cli.main import main
from linear_stability import analytic
from linear_stability.fourier import dispersion_eigenvalues
from linear_stability.shear import shear_dispersion, shear_parameters
from linear_stability.spectrum import compute_spectrum
from symbolic import kinematics, shear
from symbolic.dispersion import evaluate_branches
from symbolic.notation import P, S
from symbolic.parameters import make_parameters

PARAMS = make_parameters("fig5")
PHI0 = 0.2
#: wall modes k = n pi and two wavenumbers between them (M(k) holds for any k)
K = np.r_[np.pi * np.arange(0, 9), 2.5, 17.3]
#: uniform-state branch of each sheared branch at gdot = 0
UNIFORM_NAME = {"phase": "phase", "nutrient": "nutrient", "shear_minus": "shear_minus",
                "shear_plus": "shear_plus", "stress_xx": "stress", "stress_yy": "stress",
                "stress_zz": "stress"}


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, dtype=complex), np.asarray(b, dtype=complex)
    return np.abs(a - b) / np.where(b != 0, np.abs(b), 1.0)


# ---------------------------------------------------------------------------------------------
# (a) gdot -> 0: the uniform state's closed forms
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("gdot", [0.0, 1e-14])
def test_zero_shear_limit_is_the_uniform_closed_forms(model: int, gdot: float) -> None:
    """The eigenvalues move O(gdot^2) at k > 0 and O(gdot) at k = 0, where the stress rotation
    splits the triple -1/Lambda1 into -1/Lambda1 and -1/Lambda1 +- i gdot sqrt(1 - a^2)
    (relative shift ~1e3 gdot): at gdot = 1e-14 every branch is the uniform one to 1e-10."""
    p, _, _, _ = shear_parameters(model, PARAMS, PHI0, gdot)
    got = shear_dispersion(model, PARAMS, K, phi0=PHI0, gdot=gdot)
    ref = evaluate_branches(model, "uniform", p, K, phi0=PHI0)
    pos = K > 0  # the vx-tau_xy pair has n >= 1 (sin(0 y) = 0: no velocity mode at k = 0)
    for name, uname in UNIFORM_NAME.items():
        sel = pos if name in ("shear_minus", "shear_plus") else np.ones(K.size, bool)
        err = _rel(got[name][sel], ref[uname][sel])
        assert np.max(err) <= 1e-10, (name, err)
    assert np.isnan(got["shear_minus"][0]) and np.all(np.isfinite(got["shear_minus"][pos]))
    # at k = 0 the pair's admissible member is the tau_xy mode, relaxing at the stress rate
    assert _rel(got["shear_plus"][0], ref["stress"][0]) <= 1e-10


# ---------------------------------------------------------------------------------------------
# (b) the steady stress, and the closed forms as eigenvalues of M(k)
# ---------------------------------------------------------------------------------------------


def test_steady_stress_solves_the_steady_stress_equations_exactly() -> None:
    F = kinematics.stress_source()  # derived from the constitutive law (4.3)
    steady = shear.steady_shear_stress()
    sub = {getattr(S, c): v for c, v in steady.items()}
    sub.update({S.gdot: shear.GDOT, S.e: 0})
    for comp, expr in F.items():
        assert sp.cancel(expr.subs(sub)) == 0, comp
    # the same solution as solving F = 0 for tau (viscometric functions), and as the numbers
    vf = kinematics.viscometric_functions()
    for comp, expr in steady.items():
        assert sp.cancel(expr - vf[comp].subs(S.gdot, shear.GDOT)) == 0, comp
    gdot = 0.7
    num = analytic.steady_shear_stress(PARAMS, gdot)
    vals = {P.a: PARAMS["a"], P.Lambda1: PARAMS["Lambda1"], P.Re_n: PARAMS["Re_n"],
            shear.GDOT: gdot}
    for comp, expr in steady.items():
        assert float(expr.subs(vals)) == pytest.approx(num[comp], rel=1e-14, abs=0.0)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_closed_forms_are_eigenvalues_of_the_normal_mode_matrix(model: int) -> None:
    """Each closed-form rate is an eigenvalue of ``M(k)`` (30 digits) at the sheared state."""
    p, _, gdot, _ = shear_parameters(model, PARAMS, PHI0)
    k = np.array([0.0, np.pi, 2.5, 4 * np.pi])
    base = analytic._shear_base(p, PHI0, gdot)
    ev = dispersion_eigenvalues(model, p, k, base, precise=True)
    closed = analytic.closed_form_values(model, p, k, PHI0)
    assert {"nutrient", "stress_zz"} <= set(closed)
    if model in (2, 3):  # no stress in the chemical potential: phi and (1+a, 1-a) decouple
        assert {"phase", "stress_xx"} <= set(closed)
    for name, v in closed.items():
        for i in range(k.size):
            assert np.min(_rel(ev[i], v[i]) if v[i] != 0 else np.abs(ev[i])) <= 1e-14, name


@pytest.mark.parametrize("model", [1, 2, 3])
def test_uniform_stress_rotates_at_gdot_sqrt_one_minus_a2(model: int) -> None:
    """k = 0: no velocity mode, and tau_xx, tau_xy, tau_yy obey d_t tau = F(tau) with
    F linear: eigenvalues -1/Lambda1 and -1/Lambda1 +- i gdot sqrt(1 - a^2)."""
    gdot = 0.3
    v = shear_dispersion(model, PARAMS, [0.0], phi0=PHI0, gdot=gdot)
    s, w = 1.0 / PARAMS["Lambda1"], gdot * np.sqrt(1.0 - PARAMS["a"] ** 2)
    assert np.isnan(v["shear_minus"][0])
    assert v["stress_xx"][0] == pytest.approx(-s, rel=1e-12)
    assert v["shear_plus"][0] == pytest.approx(-s - 1j * w, rel=1e-12)
    assert v["stress_yy"][0] == pytest.approx(-s + 1j * w, rel=1e-12)


def test_block_structure_follows_from_the_equations() -> None:
    """tau_zz and c are driven by nothing else; phi feels the stress only through model 1's
    closure term; the velocity only through tau_xy."""
    for model in (1, 2, 3):
        pat = shear.coupling_pattern(model)
        assert pat["tau_zz"] == ("tau_zz",) and pat["c"] == ("c",)
        assert set(pat["vx"]) == {"phi", "vx", "tau_xy"}
        assert bool(set(pat["phi"]) & {"tau_xx", "tau_xy", "tau_yy"}) == (model == 1)
        vx_block = next(b for b in shear.sheared_blocks(model) if "vx" in b)
        assert set(vx_block) == {"vx", "tau_xx", "tau_xy", "tau_yy"} | (
            {"phi"} if model == 1 else set())


# ---------------------------------------------------------------------------------------------
# (c) against the Chebyshev EVP (biofilm eigs --state shear)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def spectra() -> dict[int, object]:
    return {m: compute_spectrum(m, "shear", PARAMS, 64, phi0=PHI0) for m in (1, 2, 3)}


@pytest.mark.parametrize("model", [1, 2, 3])
def test_shear_dispersion_is_the_evp_spectrum(spectra: dict, model: int) -> None:
    """The first 10 wall modes of every branch are eigenvalues of the EVP at M = 64: to 1e-8
    where the EVP's drift filter calls its eigenvalue converged, and within the EVP's own
    error estimate (its drift) where not (model 1's viscous modes)."""
    spec = spectra[model]
    lam = np.array([e.value for e in spec.eigenvalues])
    conv = np.array([e.converged for e in spec.eigenvalues])
    drift = np.array([e.drift for e in spec.eigenvalues])
    nconv = ntot = 0
    for b in analytic.shear_branches(model, PARAMS, PHI0):
        k = analytic.wavenumber(b.family, np.arange(b.n_min, b.n_min + 10))
        vals = np.asarray(shear_dispersion(model, PARAMS, k, phi0=PHI0)[b.name])
        assert np.all(np.isfinite(vals)), b.name
        for v in vals:
            err = _rel(lam, v) if v != 0 else np.abs(lam)
            j = int(np.argmin(err))
            ntot += 1
            if conv[j]:
                nconv += 1
                assert err[j] <= 1e-8, (b.name, v, lam[j], err[j])
            else:
                assert err[j] <= 10 * drift[j] + 1e-8, (b.name, v, lam[j], err[j], drift[j])
    assert nconv >= 0.8 * ntot


@pytest.mark.parametrize("model", [1, 2, 3])
def test_evp_labels_match_their_modes(spectra: dict, model: int) -> None:
    """No EVP eigenvalue is matched to a k = 0 velocity mode (there is none), and a converged
    eigenvalue is never matched to an analytic value it does not equal (1e-6)."""
    for e in spectra[model].eigenvalues:
        if e.branch == "shear_minus":
            assert e.mode != 0
        if e.converged and e.rel_error is not None:
            assert e.rel_error <= 1e-6, (e.branch, e.mode, e.value, e.analytic)


@pytest.mark.parametrize("model", [1, 2, 3])
def test_mirrored_shear_has_the_same_spectrum(model: int) -> None:
    """x -> -x maps the state at gdot to the one at -gdot: the same eigenvalues."""
    k = np.array([0.0, np.pi, 3 * np.pi])
    a = shear_dispersion(model, PARAMS, k, phi0=PHI0, gdot=0.8)
    b = shear_dispersion(model, PARAMS, k, phi0=PHI0, gdot=-0.8)
    for i in range(k.size):
        va = np.sort_complex(np.array([a[n][i] for n in a if np.isfinite(a[n][i])]))
        vb = np.sort_complex(np.array([b[n][i] for n in b if np.isfinite(b[n][i])]))
        assert np.max(_rel(va, vb)) <= 1e-10


# ---------------------------------------------------------------------------------------------
# (d) the command line and the Python entry point
# ---------------------------------------------------------------------------------------------


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_json_has_every_branch_and_no_velocity_mode_at_k0(
        capsys: pytest.CaptureFixture[str]) -> None:
    import biofilm_kinetics as bk

    k = "0,3.141592653589793,9.42477796076938"
    rc, out, _ = _run(capsys, "dispersion", "--model", "2", "--state", "shear", "--k", k,
                      "--gdot", "0.5", "--json")
    assert rc == 0
    d = json.loads(out)
    br = d["branches"]
    assert set(analytic.SHEAR_NAMES) <= set(br)
    assert {n[: -len("_imag")] for n in br if n.endswith("_imag")} <= set(analytic.SHEAR_NAMES)
    assert br["shear_minus"][0] is None and all(x is not None for x in br["shear_minus"][1:])
    assert d["absent"] == {"shear_minus": [0.0]} and d["gdot"] == 0.5 and d["state"] == "shear"
    # complex pairs are conjugates
    for pair in d["complex_pairs"]:
        a, b = pair["branches"]
        for kk in pair["k"]:
            i = d["k"].index(kk)
            assert br[a][i] == pytest.approx(br[b][i], rel=1e-12)
            assert br[f"{a}_imag"][i] == pytest.approx(-br[f"{b}_imag"][i], rel=1e-12)
    # the Python entry point gives the same numbers
    py = bk.dispersion(2, "shear", np.array(d["k"]), preset=None, gdot=0.5)
    for n in analytic.SHEAR_NAMES:
        re = np.array([np.nan if x is None else x for x in br[n]])
        np.testing.assert_allclose(np.real(py[n]), re, rtol=1e-13)
    # model 2's phase branch is the uniform closed form, shear or not
    uni = evaluate_branches(2, "uniform", make_parameters(None), np.array(d["k"]), phi0=PHI0)
    np.testing.assert_allclose(br["phase"], uni["phase"], rtol=1e-12, atol=1e-300)
    # text: the same columns; no mode prints as nan
    rc, text, _ = _run(capsys, "dispersion", "--model", "2", "--state", "shear", "--k", k,
                       "--gdot", "0.5")
    lines = text.splitlines()
    header = lines[1].split()
    assert header[0] == "k" and set(header[1:]) == set(br)
    assert lines[2].split()[header.index("shear_minus")] == "nan"
    assert "7x7" in text and "30-digit" in text and "complex pair" in text


@pytest.mark.parametrize(("argv", "message"), [
    (["--k", "-1"], "--k -1 is outside the allowed range"),
    (["--k", "1", "--gdot", "nan"], "--gdot nan: not a finite number"),
    (["--k", "1", "--phi0", "1.5"], "--phi0 1.5 is outside the allowed range (0, 1)"),
    (["--kmax", "10", "--nk", "100000"], "--nk 100000 is outside the allowed range [1, "),
    (["--k", "1", "--gdot", "1", "--set", "v_shear=2"], "--gdot and --set v_shear"),
])
def test_cli_bad_input_is_one_line(argv: list[str], message: str,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(capsys, "dispersion", "--model", "1", "--state", "shear", *argv)
    assert rc == 2 and err.startswith("biofilm: error: ") and err.count("\n") == 1, err
    assert message in err, err


def test_gdot_is_the_shear_rate_of_the_shear_state_only(
        capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(capsys, "dispersion", "--model", "2", "--state", "uniform", "--k", "1",
                      "--gdot", "1")
    assert rc == 2 and "--gdot" in err and err.count("\n") == 1
    with pytest.raises(ValueError, match="gdot"):
        import biofilm_kinetics as bk

        bk.dispersion(2, "uniform", [1.0], gdot=1.0)

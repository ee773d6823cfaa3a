"""One regularisation of the stress equations' ``1/phi`` (issue 17).

The definition is :func:`symbolic.kinematics.regularised_inverse`,
``r(phi) = phi/(phi^2 + phi_v^2)``.  Checked here against that sympy expression (lambdified):

* the numeric functions the solvers call: :func:`spectral.biofilm.terms.regularised_inverse`
  (EVP, ``tau`` form), :func:`spectral.biofilm.stress.conservative.reconstruction` (``tau_n`` form),
  :func:`symbolic.pointwise.regularised_inverse`, on ``phi`` in ``{0, 1e-6, phi_v, 0.5}``;
* the model-3 drift weights ``phi_y r`` as the three discretisations build them (the ``tau``
  form's ``L``, the ``tau_n`` form's operator coefficients, the EVP residual), at a state with
  ``0 <= phi <= 0.5``;
* the mathematics: ``r = 1/phi`` to relative ``(phi_v/phi)^2`` (order 2, constant 1); at the
  uniform state ``phi_y = 0``, so the EVP's eigenvalues with and without the regularisation
  agree to within the drift tolerance;
* the output names the regularisation (``biofilm eigs`` text and JSON).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import linear_sum_assignment

import biofilm_cli.main as cli_main
from linear_stability.operators import Discretisation
from linear_stability.spectrum import compute_spectrum
from spectral.biofilm import terms
from spectral.biofilm.problem import STRESS, BiofilmProblem, Safeguards
from spectral.biofilm.stress import conservative
from symbolic import kinematics as km
from symbolic import pointwise as pw
from symbolic.notation import P, S, y
from symbolic.parameters import make_parameters

PHI_V = 1e-3
#: the grid of the issue: 0, a value far below phi_v, phi_v itself, a dense value
PHI_GRID = np.array([0.0, 1e-6, PHI_V, 0.5])


def symbolic_inverse():
    """``r(phi, phi_v)`` lambdified from the sympy definition."""
    return sp.lambdify((S.phi, P.phi_v), km.regularised_inverse(S.phi, P.phi_v), "numpy")


def expected(phi: np.ndarray, phi_v: float = PHI_V) -> np.ndarray:
    return np.asarray(symbolic_inverse()(phi, phi_v), dtype=float) * np.ones_like(phi)


def test_the_definition_is_the_one_of_stress_diffusion():
    """The sympy definition is the drift of :func:`symbolic.kinematics.stress_diffusion` and
    the ``1/phi`` limit for ``phi_v = 0``."""
    phi, tau = sp.Function("phi")(y), sp.Function("tau")(y)
    reg = km.stress_diffusion(tau, phi, P.phi_v)
    drift = sp.diff(phi, y) * phi / (phi**2 + P.phi_v**2) * sp.diff(tau, y)
    assert sp.simplify(reg - sp.diff(tau, y, 2) - drift) == 0
    assert sp.simplify(km.regularised_inverse(S.phi, P.phi_v).subs(P.phi_v, 0) - 1 / S.phi) == 0
    assert km.regularised_inverse(S.phi) == 1 / S.phi


@pytest.mark.parametrize("phi_v", [PHI_V, 0.05])
def test_numeric_functions_equal_the_symbolic_definition(phi_v):
    phi = np.concatenate([PHI_GRID, [phi_v, -0.1]])
    ref = expected(phi, phi_v)
    for name, f in (("terms", terms.regularised_inverse),
                    ("reconstruction (tau_n)", conservative.reconstruction),
                    ("pointwise", pw.regularised_inverse)):
        got = f(phi, phi_v)
        np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0, err_msg=name)
    # the complex step of the EVP: the imaginary part is the derivative
    h = 1e-40
    dr = (phi_v**2 - phi**2) / (phi**2 + phi_v**2) ** 2
    z = terms.regularised_inverse(phi + 1j * h, phi_v)
    np.testing.assert_allclose(z.real, ref, rtol=1e-15)
    np.testing.assert_allclose(z.imag / h, dr, rtol=1e-14, atol=1e-14 * np.abs(dr).max())


def test_phi_v_zero_is_the_inverse_where_defined():
    phi = np.array([1e-6, 0.2, 0.5])
    for f in (terms.regularised_inverse, conservative.reconstruction):
        np.testing.assert_allclose(f(phi, 0.0), 1.0 / phi, rtol=1e-15)
        assert f(np.array([0.0, -0.1]), 0.0).tolist() == [0.0, 0.0]


def test_regularised_inverse_tends_to_one_over_phi_at_second_order():
    """``r/(1/phi) - 1 = -(phi_v/phi)^2 / (1 + (phi_v/phi)^2)``: order 2 in ``phi_v/phi``."""
    phi = 0.2
    ratios = np.array([1e-1, 3e-2, 1e-2, 3e-3])
    rel = np.array([abs(terms.regularised_inverse(np.array([phi]), phi * q)[0] * phi - 1.0)
                    for q in ratios])
    order = np.polyfit(np.log(ratios), np.log(rel), 1)[0]
    assert abs(order - 2.0) < 0.01, order
    np.testing.assert_allclose(rel / ratios**2, 1.0, rtol=1.1 * ratios[0] ** 2)


def dilute_state(nodes: np.ndarray) -> dict[str, np.ndarray]:
    """``phi = 0.25 (1 + cos(pi y))`` (from 0.5 down to 0 at the lid) and smooth stresses."""
    c = np.cos(np.pi * nodes)
    return {"phi": 0.25 * (1 + c), "c": 0.5 + 0.1 * c, "vx": 0.1 * nodes, "tau_xx": 0.3 * c,
            "tau_xy": 0.2 + 0.1 * np.cos(2 * np.pi * nodes),
            "tau_yy": -0.1 * np.cos(2 * np.pi * nodes), "tau_zz": 0.05 * c}


def test_transient_drift_weights_use_the_symbolic_definition():
    """Model 3's regularised ``1/phi`` is ``r(phi)``: the ``tau`` form's drift weight is
    ``phi_y r(phi)`` (with the flux zeroing ``Z`` of its operator), the ``tau_n`` form's flux
    ``phi d_y(r tau_n)`` takes the clipped ``phi`` and ``r(phi)``."""
    p = make_parameters("fig1")
    pb = BiofilmProblem(3, p, 32, safeguards=Safeguards(phi_v=PHI_V), stress_form="tau")
    X = pb.join(dilute_state(pb.y))
    phi = X[pb.slices["phi"]]
    assert phi.min() < 1e-6 and phi.max() == pytest.approx(0.5)
    w_ref = (pb.D @ phi) * expected(phi)
    np.testing.assert_allclose(pb.stress_model.drift_weight(X), w_ref * pb.Z, rtol=1e-14,
                               atol=1e-14 * np.abs(w_ref).max())
    pn = BiofilmProblem(3, p, 32, safeguards=Safeguards(phi_v=PHI_V), stress_form="tau_n")
    Xn = pn.join(dilute_state(pn.y))
    _, _, diffusion, _ = pn.stress_model.parts(Xn, pn.kinematics(Xn))
    kappa, q, r = diffusion
    assert kappa == p["Lambda3"] / p["Lambda1"]
    np.testing.assert_allclose(r, expected(phi), rtol=1e-14, atol=0.0)
    np.testing.assert_array_equal(q, np.clip(phi, 0.0, 1.0 - pn.safeguards.solvent_floor))


@pytest.mark.parametrize("phi_v", [PHI_V, 0.0])
def test_evp_drift_uses_the_symbolic_definition(phi_v):
    """The EVP residual's model-3 stress rows minus model 2's are ``(Lambda3/Lambda1)
    (tau_yy + phi_y r(phi) tau_y)`` (interior rows; ``phi_v = 0``: ``1/phi``, on ``phi > 0``)."""
    p = make_parameters("fig1").replace(phi_v=phi_v)
    d3, d2 = Discretisation(3, p, 32), Discretisation(2, p, 32)
    f = dilute_state(d3.y)
    if phi_v == 0.0:
        f["phi"] = 0.05 + f["phi"]
    f["w"] = -float(p["Gamma1"]) * (d3.D2 @ f["phi"])
    X = d3.join(f)
    X[d3.slices["w"]] = f["w"]
    diff = d3.residual(X) - d2.residual(X)
    phi = f["phi"]
    r = expected(phi, phi_v) if phi_v > 0 else 1.0 / phi
    for name in STRESS:
        tau = f[name]
        want = p["Lambda3"] / p["Lambda1"] * (d3.D2 @ tau + (d3.D @ phi) * r * (d3.D @ tau))
        got = diff[d3.slices[name]]
        # (the difference of two residuals: rounding of their larger terms, ~1e-10 relative)
        np.testing.assert_allclose(got[1:-1], want[1:-1], rtol=0,
                                   atol=1e-8 * np.abs(want).max(), err_msg=name)


def matched_relative_change(a: list, b: list) -> float:
    za = np.array([e.value for e in a if e.converged])
    zb = np.array([e.value for e in b if e.converged])
    assert len(za) == len(zb) > 0
    C = np.abs(za[:, None] - zb[None, :]) / np.abs(za)[:, None]
    r, c = linear_sum_assignment(C)
    return float(C[r, c].max())


def test_evp_uniform_state_does_not_see_the_regularisation():
    """Model 3 about ``phi0 = 0.2`` (``phi_y = 0``): ``--regularisation off`` and ``on``
    (``phi_v = 1e-3``) give the same converged eigenvalues to within the drift tolerance."""
    p = make_parameters()
    on = compute_spectrum(3, "uniform", p, 24, phi0=0.2, M3=0, regularisation="on")
    off = compute_spectrum(3, "uniform", p, 24, phi0=0.2, M3=0, regularisation="off")
    assert on.info["regularisation"]["phi_v"] == p["phi_v"] > 0
    assert off.info["regularisation"]["phi_v"] == 0.0
    rtol = on.info["drift_check"]["rtol"]
    assert matched_relative_change(on.eigenvalues, off.eigenvalues) < rtol


def run(capsys: pytest.CaptureFixture, *argv: str) -> str:
    assert cli_main.main(list(argv)) == 0
    return capsys.readouterr().out


def test_output_names_the_regularisation(capsys: pytest.CaptureFixture) -> None:
    base = ("eigs", "--model", "3", "--state", "uniform", "--n", "16", "--max-rows", "1",
            "--regularisation", "on")
    out = run(capsys, *base)
    line = next(ln for ln in out.splitlines() if ln.startswith("regularisation (on)"))
    assert "1/phi -> phi/(phi^2 + phi_v^2)" in line and "phi_v = 0.001" in line
    assert "stress diffusion" in line and "stress velocity" in line
    reg = json.loads(run(capsys, *base, "--json"))["regularisation"]
    assert reg["inverse"] == "phi/(phi^2 + phi_v^2)" and reg["phi_v"] == 1e-3
    assert reg["phi_d"] is None and "retired" in reg["phi_d_note"]
    assert any("stress diffusion" in t for t in reg["applies_to"])
    # model 2 has no stress diffusion: not named
    reg2 = json.loads(run(capsys, "eigs", "--model", "2", "--state", "uniform", "--n", "16",
                          "--regularisation", "off", "--json"))["regularisation"]
    assert reg2["inverse"] == "1/phi" and reg2["phi_v"] == 0.0
    assert not any("stress diffusion" in t for t in reg2["applies_to"])

"""The rate readings (parameter ``rates``, ``--rates``), the compact initial step
(``initial_step``) and the trace-biomass safeguard (``phi_trace``): docs/model.md section 6.

The solvent test of the transient solver (the shear rate above the front with growth on) is in
``tests/test_solvent_shear.py``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from biofilm_cli.main import main
from spectral.biofilm import terms
from spectral.biofilm.initial import (
    COMPACT_HALF_WIDTH,
    compact_step,
    initial_state,
    smoothed_step,
)
from spectral.biofilm.problem import BiofilmProblem, Safeguards
from symbolic.parameters import RateReading, make_parameters

# --------------------------------------------------------------------------------------------
# the readings of the rates
# --------------------------------------------------------------------------------------------


def _si(p, name):
    return p[f"si.{name}"]


@pytest.mark.parametrize("preset", [None, "fig3"])
def test_each_reading_gives_its_formulas(preset):
    """ours: ``A t0/c0``, ``mu t0/rho_n``; printed: ``A t0``, ``mu t0``; mixed: ``A t0/c0``,
    ``mu t0`` (Table 1: 4000, 5.6e-5; 4, 0.056; 4000, 0.056)."""
    want = {
        "ours": (lambda p: _si(p, "A") * _si(p, "t0") / _si(p, "c0"),
                 lambda p: _si(p, "mu") * _si(p, "t0") / _si(p, "rho_n"), 4000.0, 5.6e-5),
        "printed": (lambda p: _si(p, "A") * _si(p, "t0"),
                    lambda p: _si(p, "mu") * _si(p, "t0"), 4.0, 0.056),
        "mixed": (lambda p: _si(p, "A") * _si(p, "t0") / _si(p, "c0"),
                  lambda p: _si(p, "mu") * _si(p, "t0"), 4000.0, 0.056),
    }
    assert set(want) == set(RateReading.CHOICES)
    for reading, (fA, fmu, A, mu_r) in want.items():
        p = make_parameters(preset, {"rates": reading})
        assert p["A"] == pytest.approx(fA(p), rel=1e-14)
        assert p["mu_r"] == pytest.approx(fmu(p), rel=1e-14)
        assert p["A"] == pytest.approx(A, rel=1e-12)
        assert p["mu_r"] == pytest.approx(mu_r, rel=1e-12)
        assert p.to_attrs()["rates"] == reading
    assert make_parameters()["rates"] == RateReading.DEFAULT


def test_reading_follows_table1_and_set_wins():
    """A reading is a formula of Table 1 (``si.mu`` doubled doubles ``mu_r``); ``--set A``
    or ``--set mu_r`` wins over it; an unknown reading names the parameter and the choices."""
    p = make_parameters(None, {"rates": "printed", "si.mu": 2.8e-3})
    assert p["mu_r"] == pytest.approx(0.112, rel=1e-12)
    p = make_parameters("fig5", {"rates": "printed", "A": 7.0})
    assert (p["A"], p["mu_r"]) == (7.0, pytest.approx(0.056))
    assert p.sources["A"] == "override" and p.sources["mu_r"].startswith("rates = printed")
    with pytest.raises(ValueError, match="'rates'.*ours, printed, mixed"):
        make_parameters(None, {"rates": "paper"})


def test_cli_rates_flag(capsys):
    """``--rates`` on ``biofilm params`` gives the reading's values; given with ``--set
    rates=...`` too, it is a one-line error."""
    assert main(["params", "--preset", "fig3", "--rates", "mixed", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    values = {k: v["value"] for k, v in out["parameters"].items()}
    assert values["A"] == pytest.approx(4000.0) and values["mu_r"] == pytest.approx(0.056)
    assert values["rates"] == "mixed"
    assert main(["params", "--rates", "mixed", "--set", "rates=ours"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--rates" in err


# --------------------------------------------------------------------------------------------
# the compact initial step
# --------------------------------------------------------------------------------------------


def test_compact_step_support_value_and_slope():
    """Exactly 0 above ``y_i + L``, exactly ``phi_b`` below ``y_i - L`` (``L = 4 w``); at
    ``y_i`` the value ``phi_b/2`` and the slope ``-phi_b/L`` (``S'(1/2) = 2``); monotone."""
    phi_b, y_i, w = 0.2, 0.25, 0.02
    L = COMPACT_HALF_WIDTH * w
    y = np.linspace(0.0, 1.0, 20001)
    s = compact_step(y, phi_b, y_i, w)
    assert np.all(s[y >= y_i + L] == 0.0) and np.all(s[y <= y_i - L] == phi_b)
    assert np.all(s[(y > y_i - 0.9 * L) & (y < y_i + 0.9 * L)] > 0)  # (nearer: underflow)
    assert np.all(np.diff(s) <= 0)
    assert compact_step(np.array([y_i]), phi_b, y_i, w)[0] == pytest.approx(phi_b / 2, rel=1e-14)
    errs = []
    for h in (1e-3, 5e-4):  # central differences, error O(h^2)
        d = (compact_step(np.array([y_i + h]), phi_b, y_i, w)
             - compact_step(np.array([y_i - h]), phi_b, y_i, w))[0] / (2 * h)
        errs.append(abs(d + phi_b / L))
    assert errs[1] < 0.3 * errs[0] and errs[1] < 1e-4 * phi_b / L


def test_compact_step_is_flat_at_the_ends():
    """C-infinity: at a distance ``d`` inside the top end the step is ``~exp(-2 L/d)``,
    faster than any power of ``d``."""
    phi_b, y_i, w = 0.2, 0.25, 0.02
    top = y_i + COMPACT_HALF_WIDTH * w
    d = np.array([2e-2, 1e-2, 5e-3])
    vals = compact_step(top - d, phi_b, y_i, w)
    # log(value) ~ -4w/d: halving d squares (about) the value's decay
    ratio = np.log(vals[1:]) / np.log(vals[:-1])
    assert np.all(ratio > 1.8)
    assert vals[-1] < 1e-13


def test_initial_step_is_recorded_and_chosen():
    """The default is the tanh step; ``initial_step = compact`` gives the compact one; the
    description names the shape (it goes into the output's ``initial_data``)."""
    y = np.linspace(0, 1, 101)
    f, desc = initial_state(y, make_parameters(None, {"initial_step": "compact"}))
    assert "initial_step = compact" in desc and np.all(f["phi"][y >= 0.33] == 0.0)
    f, desc = initial_state(y, make_parameters())
    assert "initial_step = tanh" in desc
    np.testing.assert_array_equal(f["phi"], smoothed_step(y, 0.2, 0.25, 0.02))
    with pytest.raises(ValueError, match="initial_step"):
        make_parameters(None, {"initial_step": "step"})


# --------------------------------------------------------------------------------------------
# the trace-biomass safeguard
# --------------------------------------------------------------------------------------------


def test_trace_switch_is_c2_and_exact_outside_its_ramp():
    """``S`` is 0 on ``phi <= phi_trace``, 1 on ``phi >= 2 phi_trace``; its derivative is the
    central difference of ``S`` (second order) and is continuous at both ends."""
    t = 1e-5
    phi = np.array([-1.0, 0.0, 0.5 * t, t, 2 * t, 3 * t, 0.2])
    np.testing.assert_array_equal(terms.trace_switch(phi, t), [0, 0, 0, 0, 1, 1, 1])
    x = np.linspace(1.05, 1.95, 19) * t
    errs = []
    for h in (1e-3 * t, 5e-4 * t):
        fd = (terms.trace_switch(x + h, t) - terms.trace_switch(x - h, t)) / (2 * h)
        errs.append(np.max(np.abs(fd - terms.trace_switch_derivative(x, t))))
    assert errs[1] < 0.3 * errs[0]  # O(h^2)
    assert terms.trace_switch_derivative(np.array([t, 2 * t]), t) == pytest.approx([0, 0])
    np.testing.assert_array_equal(terms.trace_switch(phi, 0.0), np.ones(phi.size))


def _state(pb, phi):
    y = pb.y
    return pb.join({"phi": phi, "c": 1.0 - 0.3 * np.cos(0.5 * np.pi * y)})


def test_trace_safeguard_is_harmless_where_there_is_biomass():
    """Where ``phi >= 2 phi_trace`` at every node the right-hand side and the linear operator
    are bitwise those without the safeguard; where some nodes hold trace biomass only those
    nodes' growth, consumption and viscosity change, and they see no biomass."""
    p = make_parameters("fig3", {"rates": "mixed"})
    kw = {"subsystem": "phi_c"}
    on = BiofilmProblem(2, p, 32, safeguards=Safeguards(phi_trace=1e-5), **kw)
    off = BiofilmProblem(2, p, 32, safeguards=Safeguards(phi_trace=0.0), **kw)
    y = on.y
    X = _state(on, 0.2 + 0.05 * np.cos(np.pi * y))
    np.testing.assert_array_equal(on.rhs(X), off.rhs(X))
    np.testing.assert_array_equal(on.apply_linear(X, X), off.apply_linear(X, X))
    phi = np.where(y > 0.5, 3e-7 * np.cos(40 * y), 0.2 * (1 - y))  # trace above y = 0.5
    X = _state(on, phi)
    c_on, c_off = on.coefficients(X), off.coefficients(X)
    trace = y > 0.5
    np.testing.assert_array_equal(c_on["phi_r"][trace], 0.0)
    np.testing.assert_array_equal(c_on["nu"][trace], 1.0 / p["Re_s"])
    np.testing.assert_array_equal(c_on["nu"][~trace], c_off["nu"][~trace])
    g_on = on.rhs(X)[on.slices["phi"]]
    np.testing.assert_array_equal(g_on[trace], 0.0)
    assert on.growth_rate(X) < off.growth_rate(X)


# --------------------------------------------------------------------------------------------
# fig5: the mixing instability cannot act by t = 200
# --------------------------------------------------------------------------------------------


def test_fig5_spinodal_e_folding_time():
    """(5.4) at fig5's values (``phi0 = phi_b = 0.2`` inside the spinodal of ``chi = 0.65``):
    the symbolic phase branch equals the numeric one; its largest rate, at ``k* =
    sqrt(-Gamma2 h''/(2 Gamma1))``, is ``Lambda phi0 Gamma2^2 h''^2/(4 Gamma1)``, an e-folding
    time above 5e5 (independent of the rate reading): by t = 200 a mode grows by < 0.1 %."""
    from linear_stability import analytic as an

    p = make_parameters("fig5")
    phi0 = p["phi_b"]
    h2 = float(an.h2(phi0, p["N"], p["chi"]))
    assert h2 < 0  # inside the spinodal
    k_star = float(an.fastest_wavenumber(p, phi0))
    assert k_star == pytest.approx(np.sqrt(-p["Gamma2"] * h2 / (2 * p["Gamma1"])), rel=1e-12)
    rate = float(an.phase_rate(p, k_star, phi0))
    assert rate == pytest.approx(p["Lambda"] * phi0 * p["Gamma2"] ** 2 * h2**2
                                 / (4 * p["Gamma1"]), rel=1e-12)
    sym = an.symbolic_branch_functions(2, "uniform")["phase"]
    k = np.array([k_star, np.pi, 2 * np.pi])
    values = {n: p[n] for n in ("Gamma1", "Gamma2", "Lambda", "N", "chi")}
    np.testing.assert_allclose(sym(k, phi0=phi0, **values), an.phase_rate(p, k, phi0),
                               rtol=1e-12)
    ks = np.linspace(1e-3, 50, 20001)
    assert np.max(an.phase_rate(p, ks, phi0)) <= rate * (1 + 1e-12)
    assert 1.0 / rate > 5e5 and np.exp(200 * rate) - 1 < 1e-3
    for reading in RateReading.CHOICES:  # (5.4) holds no rate
        q = make_parameters("fig5", {"rates": reading})
        assert float(an.phase_rate(q, k_star, phi0)) == rate

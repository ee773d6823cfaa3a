"""The derivation chain as a document: text, a LaTeX fragment, or Markdown.

``derivation(model, fmt)`` walks from the free energy to the dispersion relations and the
comparison with the paper, with sentences between the formulas and the paper's equation numbers.
Every formula shown is an expression computed by this package (where a formula is displayed
in a compact form, e.g. with the biomass flux ``J`` as a symbol, the compact form is checked
against the full expression before it is shown).

``python -m symbolic.report [--model N] [--format text|latex|markdown]`` prints it;
``python -m symbolic.report --notes`` prints the generated part of ``docs/derivation_notes.md``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import dispersion as ds
from . import free_energy as fe
from . import kinematics as km
from . import linearisation as ln
from . import models as md
from . import shear as sh
from .notation import FIELD_LATEX, FIELDS, STRESS_COMPONENTS, P, S, field_functions, y
from .parameters import DIMENSIONLESS, ParameterError

__all__ = ["FORMATS", "derivation", "derivation_notes_markdown", "NOTES_BEGIN", "NOTES_END"]

FORMATS = ("text", "latex", "markdown")
NOTES_BEGIN = "<!-- BEGIN GENERATED: symbolic.report.derivation_notes_markdown() -->"
NOTES_END = "<!-- END GENERATED -->"


# ---------------------------------------------------------------------------------------------
# Symbol names for printing
# ---------------------------------------------------------------------------------------------

_BASE_LATEX = dict(FIELD_LATEX)
_BASE_LATEX.update({"ve": "v^e", "C": "C"})


def _field_symbol_latex(name: str) -> str | None:
    """LaTeX for ``phi``, ``phi_yyy``, ``tau_xy_y``, ``vx_y``, ``hat_phi`` ..."""
    if name.startswith("hat_") and name[4:] in FIELD_LATEX:
        return r"\hat{" + FIELD_LATEX[name[4:]] + "}"
    for base in sorted(_BASE_LATEX, key=len, reverse=True):
        if name == base:
            return _BASE_LATEX[base]
        if name.startswith(base + "_") and set(name[len(base) + 1:]) <= {"y", "t"}:
            suffix = name[len(base) + 1:]
            lx = _BASE_LATEX[base]
            m = re.fullmatch(r"(.*)_\{(.*)\}", lx) or re.fullmatch(r"(.*)_(.)", lx)
            if m:
                return f"{m.group(1)}_{{{m.group(2)},{suffix}}}"
            return f"{lx}_{{{suffix}}}"
    return None


def _symbol_names(expr: sp.Basic) -> dict[sp.Symbol, str]:
    names: dict[sp.Symbol, str] = {}
    for s in expr.free_symbols:
        if s.name in DIMENSIONLESS:
            names[s] = DIMENSIONLESS[s.name].latex
            continue
        special = {
            "gdot": r"\dot\gamma", "phi0": r"\phi_0", "c0": "c_0", "k_c": "k_c",
            "phi_v": r"\phi_v", "G": "G", "J": "J", "J_c": "J_c", "mu": r"\mu",
        }
        if s.name in special:
            names[s] = special[s.name]
            continue
        lx = _field_symbol_latex(s.name)
        if lx is not None:
            names[s] = lx
    return names


def _latex(expr: sp.Basic) -> str:
    return sp.latex(expr, symbol_names=_symbol_names(expr), ln_notation=True)


def _text(expr: sp.Basic) -> str:
    return sp.sstr(expr)


def _latex_relation(lhs: str, rel: str, rhs: sp.Basic, width: int = 110) -> str:
    """``lhs rel rhs``; a long sum is broken over the lines of an ``aligned`` block."""
    full = _latex(rhs)
    if not isinstance(rhs, sp.Add) or len(full) <= 1.4 * width:
        return f"{lhs} {rel} {full}"
    lines: list[str] = []
    cur = ""
    for i, term in enumerate(rhs.as_ordered_terms()):
        tl = _latex(term).strip()
        if i == 0:
            piece = tl
        elif tl.startswith("-"):
            piece = " - " + tl[1:].lstrip()
        else:
            piece = " + " + tl
        if cur and len(cur) + len(piece) > width:
            lines.append(cur)
            cur = piece
        else:
            cur += piece
    lines.append(cur)
    rows = [f"{lhs} {rel} {{}}& {lines[0]}"] + [f"& {ln}" for ln in lines[1:]]
    return r"\begin{aligned}" + " \\\\\n".join(rows) + r"\end{aligned}"


# ---------------------------------------------------------------------------------------------
# A tiny document model
# ---------------------------------------------------------------------------------------------


@dataclass
class _Heading:
    level: int
    text: str


@dataclass
class _Para:
    text: str  # may contain $...$ inline LaTeX (simple macros only)


@dataclass
class _Eq:
    lhs: sp.Basic | tuple[str, str]  #: an expression, or (text, latex)
    rhs: sp.Basic
    tag: str = ""  # the paper's equation number or a note
    rel: str = "="


@dataclass
class _Table:
    header: list[str]
    rows: list[list[str]]


_TEXT_MACROS = {
    r"\langle": " <", r"\rangle": "> ", r"\cdot": ".", r"\nabla": " grad ",
    r"\partial_y": " d_y ", r"\partial_t": " d_t ", r"\partial": " d", r"\dot\gamma": " gdot ",
    r"\dot q": " dq/dt ", r"\dot M": " dM/dt ", r"\int": " int ", r"\sum": " sum ",
    r"\,": " ", r"\geq": " >= ", r"\leq": " <= ", r"\ln": " ln ", r"\det": " det ",
    r"\simeq": " ~ ", r"\hat": "", r"\epsilon": " eps ",
}


def _inline_to_text(s: str) -> str:
    """Turn the simple inline LaTeX of paragraphs into readable plain text."""
    def repl(m: re.Match) -> str:
        t = m.group(1)
        for mac in sorted(_TEXT_MACROS, key=len, reverse=True):
            t = t.replace(mac, _TEXT_MACROS[mac])
        t = re.sub(r"\\frac\{?(\w)\}?\{?(\w)\}?", r"\1/\2 ", t)
        t = re.sub(r"\\mathrm\{([^}]*)\}", r"\1", t)
        t = re.sub(r"\\([A-Za-z]+)", r" \1 ", t)
        t = t.replace("{", "").replace("}", "")
        t = re.sub(r" +", " ", t)
        t = re.sub(r"\s+([_^)\],.:;/'])", r"\1", t)
        t = re.sub(r"([(\[_^/])\s+", r"\1", t)
        return t.strip()
    return re.sub(r"\$([^$]*)\$", repl, s)


def _escape_latex_text(s: str) -> str:
    """Escape text outside $...$ for LaTeX."""
    parts = re.split(r"(\$[^$]*\$)", s)
    out = []
    for p in parts:
        if p.startswith("$") and p.endswith("$") and len(p) >= 2:
            out.append(p)
        else:
            p = p.replace("\\", r"\textbackslash{}")
            for ch in "&%#_{}":
                p = p.replace(ch, "\\" + ch)
            p = p.replace("~", r"\textasciitilde{}").replace("^", r"\textasciicircum{}")
            out.append(p)
    return "".join(out)


def _render(blocks: list, fmt: str) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, _Heading):
            if fmt == "text":
                out.append("")
                out.append(b.text)
                out.append(("=" if b.level == 1 else "-" if b.level == 2 else "~") * len(b.text))
            elif fmt == "markdown":
                out.append("")
                out.append("#" * b.level + " " + b.text)
            else:
                cmd = {1: "section", 2: "subsection", 3: "subsubsection"}[b.level]
                out.append("")
                out.append(rf"\{cmd}*{{{_escape_latex_text(b.text)}}}")
            out.append("")
        elif isinstance(b, _Para):
            if fmt == "text":
                out.append(_inline_to_text(b.text))
            elif fmt == "markdown":
                out.append(b.text)
            else:
                out.append(_escape_latex_text(b.text))
            out.append("")
        elif isinstance(b, _Eq):
            lhs = b.lhs
            if fmt == "text":
                ls = lhs[0] if isinstance(lhs, tuple) else _text(lhs)
                tag = f"    {b.tag}" if b.tag else ""
                out.append(f"    {ls} {b.rel} {_text(b.rhs)}{tag}")
                out.append("")
            else:
                ls = lhs[1] if isinstance(lhs, tuple) else _latex(lhs)
                rel = {"=": "=", "!=": r"\neq", "<": "<", "~": r"\simeq"}.get(b.rel, b.rel)
                body = _latex_relation(ls, rel, b.rhs)
                if fmt == "markdown":
                    tag = rf" \qquad \text{{{b.tag}}}" if b.tag else ""
                    out.append(f"$${body}{tag}$$")
                else:
                    tag = rf" \tag*{{{_escape_latex_text(b.tag)}}}" if b.tag else ""
                    out.append(r"\begin{equation*}")
                    out.append(body + tag)
                    out.append(r"\end{equation*}")
                out.append("")
        elif isinstance(b, _Table):
            if fmt == "text":
                for row in [b.header] + b.rows:
                    out.append("  - " + " | ".join(_inline_to_text(c) for c in row))
            elif fmt == "markdown":
                out.append("| " + " | ".join(b.header) + " |")
                out.append("|" + "---|" * len(b.header))
                for row in b.rows:
                    out.append("| " + " | ".join(c.replace("|", r"\|") for c in row) + " |")
            else:
                cols = "p{0.12\\linewidth}" * (len(b.header) - 1) + "p{0.4\\linewidth}"
                out.append(r"\begin{tabular}{" + cols + "}")
                out.append(" & ".join(_escape_latex_text(h) for h in b.header) + r" \\")
                out.append(r"\hline")
                for row in b.rows:
                    out.append(" & ".join(_escape_latex_text(c) for c in row) + r" \\")
                out.append(r"\end{tabular}")
            out.append("")
    return "\n".join(out).strip() + "\n"


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------

_phi_f = field_functions()["phi"]


def _pw(expr: sp.Basic) -> sp.Basic:
    return md.to_pointwise(expr)


def _sec_free_energy() -> list:
    u = _phi_f
    mu = fe.chemical_potential(u)
    d213 = sp.simplify(mu - fe.chemical_potential_paper_2_13(u))
    d216 = sp.simplify(mu - fe.chemical_potential_paper_2_16(u))
    J_bulk, J_expected = fe.log_flux_identity(u)
    return [
        _Heading(2, "1. Free energy and chemical potential"),
        _Para("The biofilm is a mixture of biomass (volume fraction $\\phi$) and solvent. "
              "The extended Flory-Huggins mixing energy (2.6) in the dimensionless form (4.4) "
              "has the bulk density $h$ and the free-energy density $f$:"),
        _Eq(sp.Symbol("h"), fe.mixing_energy(S.phi), "(2.6), (4.4)"),
        _Eq(sp.Symbol("f"), _pw(fe.free_energy_density(u)), "(4.4)"),
        _Para("The chemical potential is the variational derivative of $F = \\int f\\,dy$, "
              "computed by the Euler-Lagrange operator "
              "$\\sum_m (-1)^m \\partial_y^m (\\partial f/\\partial \\phi^{(m)})$ "
              "(not typed in):"),
        _Eq(sp.Symbol("mu"), _pw(mu), "(2.12), (2.13)"),
        _Para("It coincides with the paper's (2.13) exactly (difference below) and with "
              "(2.14), (2.16), (2.53), (4.5), which drop constants, up to the constant "
              "shown; a constant in $\\mu$ is invisible to every flux, which contains only "
              "$\\partial_y \\mu$."),
        _Eq(("mu - (2.13)", r"\mu - \mu_{(2.13)}"), d213, ""),
        _Eq(("mu - (2.16)", r"\mu - \mu_{(2.16)}"), d216, ""),
        _Para("The biomass flux $\\Lambda\\phi\\partial_y\\mu$ is regular where there is no "
              "biomass: $\\phi h''(\\phi)$ has no pole at $\\phi = 0$, equivalently "
              "$\\phi\\,\\partial_y(\\ln\\phi/N) = \\phi_y/N$ (docs/model.md section 3):"),
        _Eq(("phi h''(phi)", r"\phi h''(\phi)"), fe.regular_mobility_factor(S.phi), ""),
        _Eq(("phi d_y(ln phi/N)", r"\phi\,\partial_y(\ln\phi/N)"), _pw(J_bulk), ""),
    ]


def _sec_closure() -> list:
    d = fe.gaussian_closure()
    g = fe.gaussian_moments_diagonal()
    value, grad, quad = fe.closure_linearisation()
    M = sp.Symbol("M")
    blocks = [
        _Heading(2, "2. The Gaussian closure of separable model 1"),
        _Para("In model 1 the biomass moves with the configuration-averaged chemical "
              "potential $\\langle\\mu\\rangle_q$ (2.16), which contains "
              "$\\nu k_B T[\\xi\\langle|q|^2\\rangle_q + \\langle\\ln\\psi_n\\rangle_q]$ "
              "(2.27). With the Gaussian (3.1) of covariance $M = \\langle qq\\rangle_q$, "
              "$\\ln\\psi_n = -\\frac{3}{2}\\ln 2\\pi - \\frac{1}{2}\\ln\\det M - "
              "\\frac{1}{2}M^{-1}:qq$, and the second-moment identity gives "
              "$\\langle M^{-1}:qq\\rangle_q = \\mathrm{tr}(M^{-1}M) = 3$ (checked: the "
              "residual below is zero), so (3.2) follows:"),
        _Eq(("tr(M^-1 <qq>_q) - 3", r"\mathrm{tr}(M^{-1}\langle qq\rangle_q) - 3"),
            d.trace_identity, ""),
        _Eq(("<ln psi_n>_q", r"\langle\ln\psi_n\rangle_q"), d.mean_log_density, "(3.2)"),
        _Para("The same entropy from explicit Gaussian integrals for "
              "$M = \\mathrm{diag}(m_1, m_2, m_3)$ (any symmetric positive definite $M$ is a "
              "rotation of one; trace and determinant are invariant): normalisation "
              f"{_text(g['normalisation'])}, second moment {_text(g['q1q1'])}, cross moment "
              f"{_text(g['q1q2'])}, entropy minus (3.2) = {_text(g['entropy_minus_formula'])}."),
        _Para("The elastic stress is $\\tau = 2\\xi G(M - I/(2\\xi))$ (2.44) with "
              "$G = \\nu k_B T$, i.e. $M = (\\tau + G I)/(2\\xi G)$. Substituting in "
              "$G[\\xi\\,\\mathrm{tr} M + \\langle\\ln\\psi_n\\rangle_q]$ gives (4.5) up to a "
              "constant: the gradient of the difference with respect to every $\\tau_{ij}$ is "
              f"{_text(sp.Matrix(d.remainder_gradient).T)}. The closure term of model 1 is"),
        _Eq(sp.Symbol("C"), fe.closure_term(fe.stress_matrix()), "(3.3), (4.5)"),
        _Para("The modulus $G$ is kept symbolic. The paper sets $G = \\Gamma_2/N$ (from its "
              "remark $\\gamma_2 = \\nu N$); the kinetic theory's own modulus is "
              "$G = \\nu k_B T = \\eta_n/(a\\lambda_1)$ (section 3 below), dimensionless "
              "$1/(a\\,\\mathrm{Re}_n\\Lambda_1)$. Both are named options "
              "(closure_modulus = 'Gamma2/N' | 'consistent'):"),
        _Eq(("G (paper)", r"G_{\mathrm{paper}}"), fe.closure_modulus("Gamma2/N"), "(4.5)"),
        _Eq(("G (consistent)", r"G_{\mathrm{consistent}}"), fe.closure_modulus("consistent"),
            "docs/model.md section 9"),
        _Para("$C$ exists only where $\\tau + G I$ is positive definite. About $\\tau = 0$ its "
              "gradient vanishes for every $G$ (value, gradient, quadratic part below), so the "
              "closure does not enter any linearisation about a stress-free state: the three "
              "models share the phase branch."),
        _Eq(("C(0)", "C(0)"), value, ""),
        _Eq(("grad C(0)", r"\nabla_\tau C(0)"), sp.Matrix(grad).T, ""),
        _Eq(("C - C(0)", "C - C(0)"), quad, "+ O(tau^3)", "~"),
    ]
    del M
    return blocks


def _sec_kinematics() -> list:
    red = km.shear_cell_reduction()
    chk = km.check_upper_convected()
    dm = km.dumbbell_second_moment()
    sc = km.stress_from_conformation()
    zero = all(m.is_zero_matrix for m in chk.values())
    blocks = [
        _Heading(2, "3. Kinematics and the stress equation"),
        _Para("Convention: $L_{ij} = \\partial v_i/\\partial x_j$, $D = (L + L^T)/2$, "
              "$W = (L - L^T)/2$. The network stress obeys (4.3): "
              "$\\Lambda_1[\\partial_t\\tau + v_n\\cdot\\nabla\\tau - W\\tau + \\tau W - "
              "a(D\\tau + \\tau D)] + \\tau = 2D/\\mathrm{Re}_n$, plus "
              "$(\\Lambda_3/\\phi)\\nabla\\cdot(\\phi\\nabla\\tau)$ on the right in the "
              "nonseparable model (4.6)."),
        _Para("Origin of the objective derivative: the configuration drift of (2.15), "
              "$(\\nabla v_n + (a-1)D_n)\\cdot q$, moves $q$ with $\\dot q = \\kappa q$, "
              "$\\kappa = L + (a-1)D = W + aD$, so "
              "$\\dot M = \\kappa M + M\\kappa^T = WM - MW + a(DM + MD)$ (difference "
              f"{_text(dm['rate_minus_GS_form'])}): $a = 1$ gives $\\kappa = L$, the "
              "upper-convected derivative; $a = 0$ gives $\\kappa = W$, the corotational one. "
              "For general 3-D fields GS($a=1$) - upper-convected, GS($a=0$) - corotational and "
              "GS($a=-1$) - lower-convected are zero "
              f"({'verified' if zero else 'NOT verified'}). Written with the transposed "
              "gradient $(\\nabla v)_{ij} = \\partial_i v_j$ the same formula flips the sign "
              "of the spin: at $a = 1$ it is $D\\tau/Dt - L^T\\tau - \\tau L$, neither upper- "
              "nor lower-convected and not objective. So '$a = 1$ is upper-convected' holds "
              "with $L_{ij} = \\partial v_i/\\partial x_j$ only."),
        _Para("Inserting $M = \\tau/(2\\xi G) + I/(2\\xi)$ (2.44) in the moment equation "
              "(2.25) gives (2.45) with the relaxation time, viscosity and modulus"),
        _Eq(("lambda_1", r"\lambda_1"), sc["lambda1"], "(2.45)"),
        _Eq(("eta_n", r"\eta_n"), sc["eta_n"], "(2.45)"),
        _Eq(("eta_n/(a lambda_1)", r"\eta_n/(a\lambda_1)"), sc["modulus"], "= nu k_B T"),
        _Eq(("G h^2/f_0", r"G h^2/f_0"), sc["G_dimensionless"], "dimensionless"),
        _Para("and the nonseparable stress diffusivity $\\lambda_3/\\lambda_1$ of (2.61) is "
              "mobility times modulus, $\\lambda\\nu k_B T$, whose dimensionless form is the "
              "$\\Lambda_3$ of (4.2):"),
        _Eq(sp.Symbol("Lambda3"), sc["Lambda3"], "(4.2)"),
        *_sec_paper_typos(),
        _Heading(3, "Reduction to the shear cell"),
        _Para("With $v_n = (v_x(y,t), v^e(y,t), 0)$, $\\dot\\gamma = \\partial_y v_x$, "
              "$e = \\partial_y v^e$ and the stress a function of $(y,t)$, the velocity "
              "gradient and the stress equation "
              "$\\partial_t\\tau + v^e\\partial_y\\tau = F(\\tau)$ become"),
        _Eq(sp.Symbol("L"), red.L, ""),
        _Eq(sp.Symbol("W"), red.W, ""),
    ]
    for c in ("xx", "xy", "yy", "zz"):
        blocks.append(_Eq(sp.Symbol(f"F_{c}"), red.F[f"F_{c}"].subs(
            {S.tau_xz: 0, S.tau_yz: 0}), "(6.9)"))
    blocks += [
        _Para("The off-plane components obey a linear homogeneous system "
              "$(F_{xz}, F_{yz}) = A(\\tau_{xz}, \\tau_{yz})$ with the matrix below (remainder "
              f"{_text(red.off_plane_rest.T)}), so they stay zero from zero data:"),
        _Eq(sp.Symbol("A"), red.off_plane_system, ""),
        _Para("These $F_{ij}$ agree with docs/model.md section 3 (test_kinematics). Steady simple "
              "shear ($e = 0$, $F = 0$) gives the Johnson-Segalman viscometric functions, the "
              "upper-convected Maxwell values at $a = 1$ and the corotational Maxwell values at "
              "$a = 0$:"),
    ]
    for label, a_val in (("general a", None), ("a = 1", 1), ("a = 0", 0)):
        v = km.viscometric_functions(a_val)
        for key in ("tau_xy", "N1", "N2", "tau_yy"):
            blocks.append(_Eq(sp.Symbol(key), v[key], label))
    return blocks


def paper_typos() -> dict[str, sp.Expr]:
    """The checks behind the paper's misprints in (4.2) and in sections 5, 6 (docs/model.md
    section 2): ``Lambda3_ratio_printed`` is ``(Lambda_printed / (a Re_n)) / Lambda3_(4.2)``
    (``1/t0``: without ``t0`` the two forms of ``Lambda3`` in section 4 disagree),
    ``Lambda3_ratio`` the same with ``t0`` (1), ``Bi_printed`` and ``Bi`` the inertia number
    with the printed ``rho_0^2`` and with ``t0^2`` at ``f0 = rho0 h^4/t0^2``."""
    lam, t0, f0, h, eta_n, a, rho0, rt = sp.symbols(
        "lambda t_0 f_0 h eta_n a rho_0 rhotilde_0", positive=True)
    Re_n = f0 * t0 / (eta_n * h**2)
    lam3 = lam * eta_n / (h**2 * a)  # (4.2)'s own Lambda3
    f0_inertia = rho0 * h**4 / t0**2  # the text below (4.2): Bi = 1 defines f0
    return {
        "Lambda_printed": lam * f0 / h**4,
        "Lambda": lam * t0 * f0 / h**4,
        "Lambda3_ratio_printed": sp.simplify(lam * f0 / h**4 / (a * Re_n) / lam3),
        "Lambda3_ratio": sp.simplify(lam * t0 * f0 / h**4 / (a * Re_n) / lam3),
        "Bi_printed": sp.simplify((rho0 * h**4 / (f0 * rt**2)).subs(f0, f0_inertia)),
        "Bi": sp.simplify((rho0 * h**4 / (f0 * t0**2)).subs(f0, f0_inertia)),
    }


def _sec_paper_typos() -> list:
    t = paper_typos()
    return [
        _Para("Misprints of the paper in these parameters (docs/model.md section 2; the code "
              "uses the corrected forms). (a) The mobility of (4.2) is printed "
              "$\\Lambda = \\lambda f_0/h^4$, without $t_0$: it must read "
              "$\\Lambda = \\lambda t_0 f_0/h^4$ (with it Table 1 gives the figure captions' "
              "values), the only form with which (4.2)'s two expressions of the stress "
              "diffusion constant, $\\lambda\\eta_n/(h^2 a)$ and $\\Lambda/(a Re_n)$, agree "
              "(their ratio, printed and corrected):"),
        _Eq(("Lambda_printed/(a Re_n)/Lambda3", r"\Lambda_{\mathrm{printed}}/(a\,Re_n)/\Lambda_3"),
            t["Lambda3_ratio_printed"], "(4.2) as printed"),
        _Eq(("Lambda/(a Re_n)/Lambda3", r"\Lambda/(a\,Re_n)/\Lambda_3"),
            t["Lambda3_ratio"], "with t_0"),
        _Para("(b) The inertia number of (4.2) is printed "
              "$Bi = \\rho_0 h^4/(f_0 \\tilde\\rho_0^2)$; the square belongs to $t_0$, "
              "$Bi = \\rho_0 h^4/(f_0 t_0^2)$, the only form in which $Bi = 1$ gives the force "
              "scale $f_0 = \\rho_0 h^4/t_0^2$ that the text states. With that $f_0$, printed "
              "and corrected:"),
        _Eq(("Bi_printed", r"Bi_{\mathrm{printed}}"), t["Bi_printed"], "(4.2) as printed"),
        _Eq(sp.Symbol("Bi"), t["Bi"], "with t_0^2"),
        _Para("(c) The nonseparable model's stress diffusion constant is $\\Lambda_3$ in (4.2) "
              "and (4.6); the paper's section 5 calls it $\\Lambda_2$ and its section 6 "
              "$\\Delta_2$: one constant, $\\Lambda_3 = \\Lambda/(a Re_n)$ (Lambda3 in the "
              "code)."),
    ]


def _compact_model(m: md.Model) -> dict[str, sp.Expr]:
    """Display forms with the biomass flux as the symbol J (checked against the model)."""
    F = m.fields
    J = sp.Symbol("J")
    phi, c = F["phi"], F["c"]
    Cs = sp.Symbol("C")
    if m.spec.closure:
        J_bulk = sp.expand(m.fluxes["phi"] + P.Lambda * phi * sp.diff(m.closure, y))
        J_display = _pw(J_bulk) - P.Lambda * sp.Symbol("phi") * sp.Symbol("C_y")
    else:
        J_bulk = m.fluxes["phi"]
        J_display = _pw(J_bulk)
    Jc = -c * m.fluxes["phi"] - P.D_s * (1 - phi) * sp.diff(c, y)
    if sp.expand(Jc - m.fluxes["c"]) != 0:
        raise AssertionError("nutrient flux is not -c J - D_s (1 - phi) c_y")
    return {
        "J": J_display,
        "J_c": -sp.Symbol("c") * J - P.D_s * (1 - sp.Symbol("phi")) * sp.Symbol("c_y"),
        "mu": _pw(fe.chemical_potential(phi)) + (Cs if m.spec.closure else 0),
        "vx_flux": _pw(-m.fluxes["vx"]),
    }


def _sec_model(spec: md.ModelSpec) -> list:
    m = md.model(spec)
    cm = _compact_model(m)
    sym = sp.Symbol
    number, name, eqs = spec.number, spec.name, spec.equations
    blocks = [
        _Heading(2, f"4.{number} Model {number}: {name} {eqs}"),
        _Para("Unknowns $\\phi, c, v_x, \\tau_{xx}, \\tau_{xy}, \\tau_{yy}, \\tau_{zz}$ of "
              "$(y, t)$. Chemical potential"
              + (" (with the closure term $C$ of section 2)" if spec.closure else "")
              + ", excess velocity (2.17) $v^e = -\\Lambda\\partial_y\\mu$, biomass flux "
              "$J = \\phi v^e$ (regular at $\\phi = 0$) and nutrient flux (2.34) "
              "$J_c = c\\phi_s v_{s,y} - D_s\\phi_s c_y$ with $v_{s,y} = -\\phi v^e/(1-\\phi)$ "
              "(2.30):"),
        _Eq(sym("mu"), cm["mu"], "(4.5)" if spec.closure else "(4.3), (4.4)"),
        _Eq(sym("J"), cm["J"], ""),
        _Eq(sym("J_c"), cm["J_c"], "(2.34)"),
        _Para("The x-momentum comes from the divergence of the total stress "
              "$\\phi(a\\tau + 2D_n/\\mathrm{Re}_{ps}) + \\phi_s 2D_s/\\mathrm{Re}_s - "
              "\\Gamma_1\\nabla\\phi\\nabla\\phi$ of (4.3); only $\\sigma_{yx}$ survives, with "
              "the mixture viscosity $\\phi/\\mathrm{Re}_{ps} + (1-\\phi)/\\mathrm{Re}_s$. "
              "The y-momentum only fixes the pressure (6.1). The system:"),
        _Eq(sym("phi_t"), -sym("J_y") + _pw(m.sources["phi"]), "(4.3)"),
        _Eq(("d_t((1 - phi) c)", r"\partial_t\left((1 - \phi) c\right)"),
            -sym("J_c_y") + _pw(m.sources["c"]), "(2.34)"),
        _Eq(P.rho * sym("vx_t"), sp.Derivative(cm["vx_flux"], sym("y")), "(4.3), (6.8)"),
    ]
    for cmp in STRESS_COMPONENTS:
        Fc = km.stress_source()[cmp]
        rhs = Fc
        if spec.stress_diffusion:
            rhs = rhs + P.Lambda3 / P.Lambda1 * _pw(km.stress_diffusion(m.fields[cmp],
                                                                      m.fields["phi"]))
        blocks.append(_Eq(sym(f"{cmp}_t") + sym("ve") * sym(f"{cmp}_y"), rhs,
                          "(4.6)" if spec.stress_diffusion else "(4.3), (6.9)"))
    if spec.stress_diffusion:
        blocks.append(_Para("$\\Lambda_3$ is the paper's $\\Lambda_2$ of section 5 and "
                            "$\\Delta_2$ of section 6 (misprints, section 3 above)."))
    blocks.append(_Para("with $\\dot\\gamma = \\partial_y v_x$ and $e = \\partial_y v^e$. "
                        "Boundary conditions (docs/model.md s. 4), as residuals that vanish at "
                        "the wall, already reduced with $\\phi_y = 0$:"))
    rows = []
    for bc in m.boundary_conditions:
        expr = bc.reduced
        if spec.closure and bc.kind == "zero flux" and bc.field == "phi":
            text = "-Gamma1 phi_yyy + C_y (C = closure term)"
            check = sp.expand(_pw(bc.reduced) - (-P.Gamma1 * sym("phi_yyy"))
                              - _pw(sp.diff(m.closure, y)))
            if check != 0:
                raise AssertionError("model-1 zero-flux condition not as displayed")
        else:
            text = _text(_pw(expr))
        rows.append([bc.field, f"y = {bc.wall}", text + " = 0", bc.kind, bc.source])
    blocks.append(_Table(["field", "wall", "condition", "kind", "source"], rows))
    if not spec.stress_diffusion:
        blocks.append(_Para("No stress condition is needed: at the walls $\\partial_y\\mu = 0$, "
                            "so $v^e = 0$ and the stress obeys an ODE there (section 6)."))
    return blocks


def _sec_linear(models: tuple[md.ModelSpec, ...]) -> list:
    blocks = [
        _Heading(2, "5. Linear stability (section 5)"),
        _Para("Constant states: 'uniform' $\\phi = \\phi_0$, $c = 0$, $\\tau = 0$, $v = 0$ "
              "(5.1) and 'solvent' $\\phi = 0$, $c = c_0$, $\\tau = 0$, $v = 0$ (5.5); both "
              "need zero lid speed, and $c^* = 0$ resp. $c^* = c_0$. Each field is perturbed "
              "by $\\epsilon\\,\\hat f e^{st} m_f(y)$ with a mode satisfying its boundary "
              "conditions: $\\phi$ and $\\tau_{ij}$ $\\cos(ky)$, $v_x$ $\\sin(ky)$, $k = n\\pi$; "
              "$c$ $\\cos(k_c y)$, $k_c = (n + 1/2)\\pi$ ($c_y(0) = 0$, $c(1)$ fixed). The "
              "residuals are differentiated in $\\epsilon$ at 0 and projected on each field's "
              "mode, giving $(sB - A)\\hat a = 0$ and the dispersion matrix "
              "$B^{-1}A$. Entries between $c$ and $\\phi$ are Galerkin projections "
              "($n \\geq 1$) because the mode shapes differ; they are one-way couplings, so the "
              "eigenvalues are exact."),
        _Para("At $\\phi = 0$ the stress equations are singular without a cut-off: "
              "$v^e = -\\Lambda\\partial_y\\mu$ tends, for $\\phi = \\epsilon\\cos ky$, to the "
              f"$\\epsilon$-independent {_text(ln.excess_velocity_at_zero_biomass())}. The "
              "'solvent' linearisation uses the regularised stress equation of docs/model.md "
              "section 9 ($v^e\\phi^2/(\\phi^2 + \\phi_v^2)$, and "
              "$\\phi/(\\phi^2 + \\phi_v^2)$ for $1/\\phi$ in model 3's drift); the result "
              "does not depend on $\\phi_v$."),
    ]
    for state in ln.STATES:
        for spec in models:
            D = ds.dispersion_matrix(spec, state)
            blocks.append(_Heading(3, f"Model {spec.number}, state '{state}': dispersion matrix"))
            rows = []
            for i, f in enumerate(FIELDS):
                for j, g in enumerate(FIELDS):
                    e = D.matrix[i, j]
                    if e != 0:
                        kind = "exact" if D.exact[(f, g)] else "Galerkin"
                        rows.append((f, g, e, kind))
            blocks.append(_Para("Nonzero entries $D[f, g]$ (how $g$ drives $f$):"))
            for f, g, e, kind in rows:
                lhs = (f"D[{f}, {g}]", f"D[{FIELD_LATEX[f]}, {FIELD_LATEX[g]}]")
                blocks.append(_Eq(lhs, e, kind))
            blocks.append(_Para("Eigenvalue branches (closed form):"))
            for name, b in ds.branch_info(spec, state).items():
                blocks.append(_Eq(sp.Symbol(f"s_{name}"), b.expr,
                                  f"{', '.join(b.fields)}; k = {b.wavenumber}"))
    return blocks


def _sec_shear(models: tuple[md.ModelSpec, ...]) -> list:
    """The sheared state (d): its base state and the structure of its 7x7 system."""
    gdot = sh.GDOT
    blocks = [
        _Heading(2, "5b. The sheared state (d): normal modes at k = n pi"),
        _Para("Couette flow under the moving lid: $\\phi = \\phi_0$, $c = 0$ ($c^* = 0$), "
              "$v_x = \\dot\\gamma_0 y$ ($\\dot\\gamma_0 = v_{shear}$) and the homogeneous "
              "steady stress, the solution of $F(\\tau; \\dot\\gamma_0, e = 0) = 0$ (the "
              "stress equations of (4.3); symbolic.shear.steady_shear_stress):"),
    ]
    F = km.stress_source()
    steady = sh.steady_shear_stress()
    for comp, expr in steady.items():
        blocks.append(_Eq(sp.Symbol(f"{comp}0"), expr, ""))
    sub = {getattr(S, c): v for c, v in steady.items()}
    sub[S.gdot], sub[S.e] = gdot, 0
    ok = all(sp.cancel(F[c].subs(sub)) == 0 for c in F)
    blocks.append(_Para("Substituted into $F_{xx}, F_{xy}, F_{yy}, F_{zz}$ (the stress equations "
                        "derived from the constitutive law): "
                        + ("0 each (verified)." if ok else "NOT zero.")))
    blocks.append(_Para(
        "About it every field is $X_0 + \\epsilon\\hat X e^{iky}$; the linearised equations "
        "have constant coefficients, $\\lambda\\hat X = M(k)\\hat X$ "
        "(symbolic.shear.sheared_matrix; the walls allow $k = n\\pi$: $\\cos ky$ for $\\phi$ "
        "and the stress, $\\sin ky$ for $v_x$, and $k = (n + 1/2)\\pi$ for $c$). At $k = 0$ "
        "there is no velocity mode ($\\sin 0 = 0$): its row and column are dropped. "
        "$M$ is block triangular; its eigenvalues are those of the diagonal blocks. "
        "Closed forms where a block is 1x1, and for $(1 + a) e_{xx} + (1 - a) e_{yy}$, an "
        "exact eigenvector wherever nothing else couples to $\\tau_{xx}, \\tau_{yy}$; the "
        "others (shear_minus, shear_plus, stress_yy; model 1 also phase and stress_xx) are "
        "the 30-digit eigenvalues of the block holding $v_x$, named by continuation in "
        "$\\dot\\gamma_0$ from the uniform state (biofilm dispersion --state shear)."))
    for spec in models:
        blocks.append(_Heading(3, f"Model {spec.number}, state 'shear': structure of M(k)"))
        rows = [[f, ", ".join(g)] for f, g in sh.coupling_pattern(spec).items()]
        blocks.append(_Table(["row field", "driven by (nonzero entries of M)"], rows))
        blocks.append(_Para("Diagonal blocks: " + "; ".join(
            "(" + ", ".join(b) + ")" for b in sh.sheared_blocks(spec)) + "."))
        blocks.append(_Para("Eigenvalues in closed form:"))
        for name, expr in sh.closed_form_rates(spec).items():
            blocks.append(_Eq(sp.Symbol(f"s_{name}"), expr, "k = n pi"
                              if name != "nutrient" else "k = (n + 1/2) pi"))
    return blocks


def _fmt_models(ms) -> str:
    return ", ".join(str(m) for m in ms)


def _sec_comparison(models: tuple[int, ...]) -> list:
    rows = [r for r in ds.paper_comparison() if set(r["models"]) & set(models)]
    blocks = [
        _Heading(2, "6. Comparison with the paper's section 5"),
        _Para("Each statement of the paper against the derived branch; 'agrees' is computed "
              "(exact symbolic difference, or whether the claimed-zero coupling is zero)."),
    ]
    for r in rows:
        verdict = "agrees" if r["agrees"] else "differs"
        if r["paper_formula"] is None:
            verdict = "not in the paper"
        title = (f"{r['paper_ref']}: {r['branch']}, model(s) {_fmt_models(r['models'])}, "
                 f"state '{r['state']}' -- {verdict}")
        blocks.append(_Para("**" + title + "**" if False else title))
        if r["paper_formula"] is not None:
            blocks.append(_Eq(("paper", r"\text{paper}"), r["paper_formula"], ""))
        blocks.append(_Eq(("derived", r"\text{derived}"), r["derived"], ""))
        blocks.append(_Para(r["explanation"]))
    return blocks


@cache
def _blocks(model: md.ModelSpec | None) -> tuple:
    specs = tuple(md.MODELS.values()) if model is None else (model,)
    models = tuple(s.number for s in specs)
    blocks: list = [
        _Heading(1, "Kinetic theories for biofilms: the derivation chain"
                 + ("" if model is None else f" (model {model.number})")),
        _Para("Generated by symbolic.report from the expressions of the package symbolic; "
              "equation numbers in parentheses are the paper's. Models: 1 = separable model 1, "
              "2 = separable model 2, 3 = nonseparable model."),
    ]
    blocks += _sec_free_energy()
    if any(s.closure for s in specs):
        blocks += _sec_closure()
    blocks += _sec_kinematics()
    blocks.append(_Heading(2, "4. The 1-D systems and their boundary conditions"))
    for spec in specs:
        blocks += _sec_model(spec)
    if 2 in models and 3 in models:
        m2, m3 = md.model(2), md.model(3)
        same = all(sp.expand(m2.residuals[f] - m3.residuals[f]) == 0 for f in ("phi", "c"))
        blocks.append(_Para(
            "In 1-D the $\\phi$ and $c$ equations of models 2 and 3 are identical "
            f"({'verified' if same else 'NOT verified'}) and contain neither $\\tau$ nor $v_x$."
        ))
    blocks += _sec_linear(specs)
    blocks += _sec_shear(specs)
    blocks += _sec_comparison(models)
    return tuple(blocks)


def derivation(model: int | md.ModelSpec | None = None, fmt: str = "text") -> str:
    """The derivation chain for one model (1, 2, 3 or a :class:`~symbolic.models.ModelSpec`) or
    all (``None``), as ``fmt``: ``'text'``, ``'latex'`` (a LaTeX fragment, amsmath
    environments) or ``'markdown'``."""
    spec = None if model is None else md.model_spec(model)
    if fmt not in FORMATS:
        raise ParameterError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return _render(list(_blocks(spec)), fmt)


def derivation_notes_markdown() -> str:
    """The generated part of ``docs/derivation_notes.md``: every comparison record."""
    lines = [NOTES_BEGIN, ""]
    for r in ds.paper_comparison():
        status = "agrees" if r["agrees"] else "differs"
        if r["paper_formula"] is None:
            status = "not in the paper"
        lines.append(f"### {r['paper_ref']}: {r['branch']} "
                     f"(model {_fmt_models(r['models'])}, state '{r['state']}') - {status}")
        lines.append("")
        if r["paper_formula"] is not None:
            lines.append(f"- paper: ${_latex(r['paper_formula'])}$")
        lines.append(f"- derived: ${_latex(r['derived'])}$")
        lines.append(f"- {r['explanation']}")
        lines.append("")
    lines.append(NOTES_END)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m symbolic.report")
    p.add_argument("--model", type=int, choices=[1, 2, 3], default=None)
    p.add_argument("--format", choices=FORMATS, default="text")
    p.add_argument("--notes", action="store_true", help="print the generated notes section")
    args = p.parse_args(argv)
    if args.notes:
        print(derivation_notes_markdown(), end="")
    else:
        print(derivation(args.model, args.format), end="")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


# ---------------------------------------------------------------------------------------------
# The 2-D shear cell (biofilm derive --lateral)
# ---------------------------------------------------------------------------------------------


def _pw2(expr: sp.Basic) -> sp.Basic:
    """2-D field functions and their derivatives as plain symbols (``phi_xy``, ``vx_t``)."""
    repl: dict[sp.Basic, sp.Basic] = {}
    for d in expr.atoms(sp.Derivative):
        if isinstance(d.expr, sp.core.function.AppliedUndef):
            suffix = "".join(str(v) * cnt for v, cnt in d.variable_count)
            repl[d] = sp.Symbol(f"{d.expr.func.__name__}_{suffix}")
    for f in expr.atoms(sp.core.function.AppliedUndef):
        repl[f] = sp.Symbol(f.func.__name__)
    return expr.xreplace(repl)


def _lateral_blocks(spec: md.ModelSpec) -> list:
    from . import lateral as lt

    sysm = lt.lateral_system(spec, mixed=False)
    lin = lt.linearise_lateral(spec, mixed=False)
    blocks: list = [
        _Heading(2, f"Model {spec.number}: the 2-D shear cell (x, y)"),
        _Para("Periodic in $x$, walls at $y = 0, 1$; unknowns $\\phi, c, v_x, v_y, p, "
              "\\tau_{xx}, \\tau_{xy}, \\tau_{yy}, \\tau_{zz}$ (symbolic.lateral, from (4.3)-(4.6) "
              "with the 3-D tensors; $\\nabla\\cdot v = 0$ used to write the transport in "
              "advective form)."),
        _Eq(sp.Symbol("mu"), _pw2(sysm.chemical_potential), "(4.4) by Euler-Lagrange in (x, y)"),
        _Eq(sp.Symbol("J_x"), _pw2(sysm.biomass_flux[0]), "-Lambda phi d_x mu, regular"),
        _Eq(sp.Symbol("J_y"), _pw2(sysm.biomass_flux[1]), "-Lambda phi d_y mu, regular"),
        _Eq(sp.Symbol("0"), _pw2(sysm.constraints["continuity"]), "continuity (4.3)"),
        _Eq(sp.Symbol("phi_t"), _pw2(sysm.rhs["phi"]), "(4.3)"),
        _Para("Momentum (4.3): $\\rho(v_t + v\\cdot\\nabla v) = \\nabla\\cdot\\sigma - \\nabla p$ "
              "with $\\sigma = \\phi(a\\tau + 2 D_n/Re_{ps}) + (1-\\phi) 2 D_s/Re_s - \\Gamma_1 "
              "\\nabla\\phi\\nabla\\phi$, $v_n = v - \\Lambda\\nabla\\mu$, $v_s = v + \\Lambda"
              "\\phi/(1-\\phi)\\nabla\\mu$; its components:"),
    ]
    for (i, j), nm in (((0, 0), "xx"), ((0, 1), "xy"), ((1, 1), "yy")):
        blocks.append(_Eq(sp.Symbol(f"sigma_{nm}"), _pw2(sysm.stress_tensor[i, j]), ""))
    blocks.append(_Para("Linearisation about a y-dependent 1-D base (bar jets) with "
                        "$X = \\bar X(y) + \\epsilon \\hat X(y) e^{i k_x x + \\lambda t}$: "
                        "number of terms per row:"))
    rows = [[r, str(len(lin.coefficients(r)))] for r in lin.A]
    blocks.append(_Table(["row", "terms (field, y-order)"], rows))
    red = lt.kx0_reduction(spec)
    ok = all(v == 0 for v in red.values())
    blocks.append(_Para("At $k_x = 0$ continuity and the walls give $\\hat v_y = 0$; every row "
                        "minus the linearisation of the 1-D system of section 4 about the same "
                        "base, simplified: " + ("0 for each of " + ", ".join(red) + " (verified)."
                                                if ok else "NOT zero.")))
    force = lt.uniform_gradient_force(spec)
    grad = force["residual_x"] == 0 and force["residual_y"] == 0
    blocks.append(_Para("At the uniform state the force that $\\phi$ and $\\mu$ exert on the "
                        "flow (excess viscous stresses) is the gradient of a potential: "
                        + ("verified" if grad else "NOT verified")
                        + "; it goes into the pressure, so the biomass branch does not see the "
                        "flow. The branches that decouple, with the wall mode $k$ "
                        "($k = n\\pi$; nutrient $k = (n + 1/2)\\pi$):"))
    for name, expr in lt.uniform_branches(spec).items():
        blocks.append(_Eq(sp.Symbol(f"s_{name}"), expr, "k^2 -> k^2 + k_x^2"))
    return blocks


def lateral_derivation(model: int | md.ModelSpec | None = None, fmt: str = "text") -> str:
    """The 2-D system and its linearisation (``biofilm derive --lateral``) for models 2 and 3
    (or one of them), as ``fmt``."""
    if fmt not in FORMATS:
        raise ParameterError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    specs = [md.model_spec(m) for m in ((2, 3) if model is None else (model,))]
    blocks: list = [_Heading(1, "Lateral stability: the 2-D shear cell")]
    for spec in specs:
        if spec.closure:
            blocks.append(_Para(f"Model {spec.number}: its closure term is not derived in 2-D "
                                "(the linearisation of ln det(tau + G I) through the momentum "
                                "is too slow); see docs/lateral.md."))
            continue
        blocks += _lateral_blocks(spec)
    return _render(blocks, fmt)

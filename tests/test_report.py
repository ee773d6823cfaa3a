"""The derivation report (symbolic.report) and docs/derivation_notes.md."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import sympy as sp

from symbolic import dispersion as ds
from symbolic import report
from symbolic.parameters import ParameterError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def latex_all() -> str:
    return report.derivation(None, "latex")


def _strip_escaped(s: str) -> str:
    return re.sub(r"\\[{}$%&#_]", "", s)


def test_latex_environments_are_balanced_and_nested(latex_all):
    stack = []
    for kind, env in re.findall(r"\\(begin|end)\{([^}]*)\}", latex_all):
        if kind == "begin":
            stack.append(env)
        else:
            assert stack and stack.pop() == env
    assert stack == []
    assert latex_all.count(r"\begin{equation*}") > 50


def test_latex_braces_and_math_delimiters_are_balanced(latex_all):
    s = _strip_escaped(latex_all)
    depth = 0
    for ch in s:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        assert depth >= 0
    assert depth == 0
    for line in s.splitlines():
        assert line.count("$") % 2 == 0, line
    assert r"\documentclass" not in latex_all  # a fragment


def test_latex_compiles_when_pdflatex_is_available(latex_all, tmp_path):
    exe = shutil.which("pdflatex")
    if exe is None:
        pytest.skip("pdflatex not installed")
    doc = ("\\documentclass{article}\n\\usepackage{amsmath}\n\\usepackage[margin=1cm]{geometry}"
           "\n\\begin{document}\n" + latex_all + "\n\\end{document}\n")
    (tmp_path / "d.tex").write_text(doc)
    run = subprocess.run([exe, "-interaction=nonstopmode", "-halt-on-error", "d.tex"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:]


def test_markdown_uses_dollar_math_and_no_latex_environments():
    md = report.derivation(2, "markdown")
    assert md.count("$$") >= 40 and md.count("$$") % 2 == 0
    assert r"\begin{equation" not in md
    assert md.lstrip().startswith("# ")


def test_text_is_plain_and_complete():
    txt = report.derivation(None, "text")
    assert "$" not in txt and r"\begin" not in txt
    for ref in ("(2.13)", "(3.2)", "(4.4)", "(4.5)", "(4.6)", "(5.2)", "(5.3)", "(5.4)",
                "(5.6)", "(6.1)", "(6.9)"):
        assert ref in txt, ref
    for r in ds.paper_comparison():
        assert r["explanation"] in txt
    for name in ("phase", "nutrient", "shear_plus", "shear_minus", "stress", "velocity"):
        assert f"s_{name}" in txt
    assert "s_growth" not in txt  # the biomass branch is 'phase' in both states (issue 20)


def test_single_model_reports():
    one = report.derivation(1, "text")
    two = report.derivation(2, "text")
    assert "Gaussian closure" in one and "Gaussian closure" not in two
    assert "Model 3" not in two and "Model 2" in two


def test_bad_arguments():
    with pytest.raises(ParameterError, match="format"):
        report.derivation(None, "html")
    with pytest.raises(ParameterError, match="model"):
        report.derivation(4, "text")


def test_derivation_notes_are_consistent_with_paper_comparison():
    text = (ROOT / "docs" / "derivation_notes.md").read_text()
    i, j = text.index(report.NOTES_BEGIN), text.index(report.NOTES_END)
    generated = text[i:j + len(report.NOTES_END)] + "\n"
    assert generated == report.derivation_notes_markdown(), (
        "regenerate with: python -m symbolic.report --notes")
    # the hand-written summary names every equation where the paper is contradicted
    summary = text[:i]
    for r in ds.paper_comparison():
        if not r["agrees"] and r["paper_formula"] is not None:
            ref = r["paper_ref"].split()[0].split("/")[0].strip("',")
            assert ref in summary, ref


def test_derive_names_the_paper_misprints():
    """Bi's t0^2, the t0 missing from (4.2)'s Lambda, Lambda2/Delta2 = Lambda3 (issue 17)."""
    t = report.paper_typos()
    assert sp.simplify(t["Lambda3_ratio"] - 1) == 0 and sp.simplify(t["Bi"] - 1) == 0
    t0 = sp.Symbol("t_0", positive=True)
    assert sp.simplify(t["Lambda3_ratio_printed"] * t0 - 1) == 0
    txt = report.derivation(3, "text")
    for needle in ("Bi = rho_0 h^4/(f_0 t_0^2)", "Lambda = lambda t_0 f_0/h^4",
                   "without t_0", "Lambda_2", "Delta_2", "Bi_printed = t_0**2/rhotilde_0**2"):
        assert needle in txt, needle
    assert "Lambda_2" not in report.derivation(2, "text").split("Misprints")[0]

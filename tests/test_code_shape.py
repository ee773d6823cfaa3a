"""The shape of the package code, read with :mod:`ast` (nothing is imported): no function
over 80 lines without a comment saying why, every term method of the equations names its
equation of the paper, and the equation classes branch on their own options at most 12
times; ``problem.py`` stays under 400 lines, with its "equation -> method" table."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("symbolic", "spectral", "linear_stability", "comparison", "sweep",
            "biofilm_kinetics", "biofilm_cli", "figure_style")
MAX_LINES = 80

BIOFILM = ROOT / "spectral" / "biofilm"
#: the modules of the equations' terms
EQUATION_MODULES = [BIOFILM / n for n in ("problem.py", "terms.py", "closure.py", "nutrient.py",
                                          "momentum.py", "diagnostics.py")]
EQUATION_MODULES += sorted((BIOFILM / "stress").glob("*.py"))
#: an equation of the paper, ``(4.3)``
EQUATION = re.compile(r"\(\d\.\d+\)")
#: methods and functions there that are not terms, with the reason
NOT_TERMS = {
    "__init__": "the construction (its options: the class docstring)",
    "solve": "the back substitution of a factorisation (its matrix names the equation)",
    "filters": "a flag of the post-step filter",
    "filter": "the post-step filter of the slots, a safeguard (docs/model.md section 9)",
    "attrs": "netCDF attributes",
    "needs_kinematics": "a flag of the interface",
    "check_closure": "a check that stops the run (its docstring: (4.5))",
    "make_stress_form": "the registry's constructor",
}


def _functions(path: Path, nested: bool = False) -> list[ast.FunctionDef]:
    tree = ast.parse(path.read_text())
    if nested:
        return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef,
                                                            ast.AsyncFunctionDef))]
    out = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef)):
        out += [n for n in cls.body if isinstance(n, ast.FunctionDef)]
    return out


def _package_files() -> list[Path]:
    return [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))
            if "__pycache__" not in p.parts]


def _long_without_reason(paths: list[Path]) -> list[str]:
    """Functions over :data:`MAX_LINES` lines without a ``# long: why`` comment in them."""
    long = []
    for path in paths:
        lines = path.read_text().splitlines()
        for fn in _functions(path, nested=True):
            body = lines[fn.lineno - 1:fn.end_lineno]
            if len(body) > MAX_LINES and not any(line.strip().startswith("# long:")
                                                 for line in body):
                long.append(f"{path.name}:{fn.lineno} {fn.name} ({len(body)})")
    return long


def test_no_function_over_80_lines_without_a_comment_saying_why() -> None:
    long = _long_without_reason(_package_files())
    assert not long, "functions over 80 lines without a '# long: why' comment: " + ", ".join(long)


def test_the_rule_sees_a_long_function_and_its_reason(tmp_path: Path) -> None:
    """The check above is not vacuous: 81 lines fail, 80 pass, the comment makes 81 pass."""
    for n, comment, bad in ((MAX_LINES, "", True), (MAX_LINES - 1, "", False),
                            (MAX_LINES, "    # long: a table\n", False)):
        body = "\n".join(f"    x{i} = {i}" for i in range(n))
        path = tmp_path / "m.py"
        path.write_text(f"def f():\n{comment}{body}\n")
        assert bool(_long_without_reason([path])) == bad, (n, comment)


@pytest.mark.parametrize("path", EQUATION_MODULES, ids=lambda p: p.name)
def test_every_term_method_names_its_equation(path: Path) -> None:
    missing = [fn.name for fn in _functions(path) if fn.name not in NOT_TERMS
               and not EQUATION.search(ast.get_docstring(fn) or "")]
    assert not missing, f"{path.name}: no equation number in the docstring of {missing}"


def test_problem_py_is_small_and_maps_every_equation_to_a_method() -> None:
    path = BIOFILM / "problem.py"
    text = path.read_text()
    assert len(text.splitlines()) < 400
    doc = ast.get_docstring(ast.parse(text))
    table = doc[doc.index("Equation -> method"):]
    for eq in ("(4.4)", "(2.17)", "(3.3)", "(4.5)", "(4.3)", "(2.34)", "(6.8)", "(3.4)",
               "(2.62)", "(4.6)", "(4.7)-(4.17)"):
        assert eq in table, eq
    # every method the table names exists where it says
    classes = {"P": "BiofilmProblem", "Nu": "NutrientEquation", "Mo": "MomentumEquation",
               "Dg": "Diagnostics", "C": "ConservativeStress", "T": "PerBiomassStress"}
    defined = {name: set() for name in classes.values()}
    modules = {"t": set(), "c": set(), "Jac": set()}
    for p in EQUATION_MODULES + [BIOFILM / "jacobian.py", BIOFILM / "layout.py"]:
        tree = ast.parse(p.read_text())
        for cls in (n for n in tree.body if isinstance(n, ast.ClassDef)):
            target = "BiofilmProblem" if cls.name == "StateLayout" else cls.name
            if target in defined:
                defined[target] |= {n.name for n in cls.body
                                    if isinstance(n, ast.FunctionDef)}
        funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        key = {"terms.py": "t", "conservative.py": "c", "jacobian.py": "Jac"}.get(p.name)
        if key:
            modules[key] |= funcs
    for part in ("Nu", "Mo", "Dg"):  # the parts are base classes of the problem
        defined["BiofilmProblem"] |= defined[classes[part]]
    refs = re.findall(r"``(P|Nu|Mo|Dg|C|T|t|c|Jac)\.(\w+)``", table)
    assert len(refs) > 40
    for owner, name in refs:
        names = modules[owner] if owner in modules else defined[classes[owner]]
        assert name in names, f"{owner}.{name}"


def _option_branches(cls: ast.ClassDef) -> int:
    """``if``s (statements and expressions) whose test reads an attribute of ``self``."""
    return sum(1 for n in ast.walk(cls) if isinstance(n, (ast.If, ast.IfExp))
               and any(isinstance(a, ast.Attribute) and ast.unparse(a).startswith("self.")
                       for a in ast.walk(n.test)))


def test_the_equation_classes_branch_on_their_options_at_most_12_times() -> None:
    counts = {}
    for path in EQUATION_MODULES:
        for cls in (n for n in ast.parse(path.read_text()).body if isinstance(n, ast.ClassDef)):
            counts[cls.name] = _option_branches(cls)
    assert counts["BiofilmProblem"] > 0  # (the count sees the problem's branches)
    assert max(counts.values()) <= 12, counts

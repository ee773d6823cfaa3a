"""What a newcomer hit: claims.md kept across ``--only``, the documented stop of model 1,
``at_height``, ``bk.run``'s options and ``n``."""

from __future__ import annotations

from pathlib import Path

import pytest

from comparison.claims import GROUPS, merge_claims, row_group
from comparison.runs import MODEL1_STOP, RunOutcome, report_line

ROOT = Path(__file__).resolve().parents[1]

PREVIOUS = """# claims

## Where model 1 stops

| preset | run | G |
|---|---|---|
| fig1 | model1_consistent | old |
| fig3 | model1_consistent | kept3 |
| fig6/fig8 | model1 | kept68 |

Mesh study (fig6, model 1): stops at t = 1.

## Model 1 vs model 2 in phi

- fig1, model1-model2: old
- fig5, model1-model2: kept5
"""

CURRENT = """# claims

## Where model 1 stops

| preset | run | G |
|---|---|---|
| fig1 | model1_consistent | new |

Mesh study (fig6, model 1): stops at t = 2.

## Model 1 vs model 2 in phi

- fig1, model1-model2: new

## Model 2 vs model 3

| preset | t |
|---|---|
| fig1 | new |
"""


def test_merge_claims_keeps_the_rows_of_groups_not_run() -> None:
    text = merge_claims(PREVIOUS, CURRENT, {"fig1"})
    lines = text.splitlines()
    assert "| fig1 | model1_consistent | new |" in lines
    assert "| fig1 | model1_consistent | old |" not in lines
    # the other groups' rows stay, in the order of the groups, inside their table
    i = lines.index("| fig1 | model1_consistent | new |")
    assert lines[i + 1:i + 3] == ["| fig3 | model1_consistent | kept3 |",
                                  "| fig6/fig8 | model1 | kept68 |"]
    assert lines[i - 1] == "|---|---|---|"
    assert "- fig5, model1-model2: kept5" in lines and "- fig1, model1-model2: old" not in lines
    assert "Mesh study (fig6, model 1): stops at t = 2." in lines  # not a group's row
    assert text.count("| fig1 | new |") == 1


def test_merge_claims_of_every_group_is_the_current_text() -> None:
    assert merge_claims(PREVIOUS, CURRENT, set(GROUPS)) == CURRENT


def test_merge_claims_on_the_published_file_keeps_the_other_presets() -> None:
    previous = (ROOT / "figures" / "claims.md").read_text()
    text = merge_claims(previous, CURRENT, {"fig1"})
    for label in ("fig3", "fig5", "fig6/fig8", "fig9"):
        assert f"| {label} |" in text
    assert "| fig1 | model1_consistent | 8.696" not in text


def test_row_group() -> None:
    assert row_group("| fig6/fig8 | 60 | x |") == "fig6_8"
    assert row_group("- fig9, model1-model2: 1") == "fig9"
    assert row_group("| preset | run |") is None
    assert row_group("- model1 at t = 0.15 vs M = 256: phi 0") is None


def test_a_documented_model1_stop_says_so() -> None:
    status = ("failed: t = 1.419 at y = 0.317: tau + G I lost positive definiteness (G = 8.7,"
              " closure_modulus = 'consistent'): model 1's closure ln det(tau + G I) ...")
    line = report_line(RunOutcome("model1_consistent", "out/model1_consistent.nc", status, 3.0))
    assert status in line  # the status text is kept
    assert "stopped as documented" in line and "Where model 1 stops" in line
    assert "the other runs are unaffected" in line
    assert line.count("\n") == 0
    # the note only for that stop of model 1
    other = report_line(RunOutcome("model2", "out/model2.nc", "failed: t = 1: step refused", 1.0))
    assert "documented" not in other
    assert "documented" not in report_line(RunOutcome("model1", "m.nc", "finished", 1.0))


def test_the_documented_stop_is_the_closure_message() -> None:
    assert MODEL1_STOP in (ROOT / "spectral" / "biofilm" / "closure.py").read_text()


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory):
    import biofilm_kinetics as bk

    out = tmp_path_factory.mktemp("at_height") / "run.nc"
    return bk.run(2, "fig1", t_end=0.2, save_every=0.1, n=96, quiet=True, out=out)


def test_at_height_at_a_node_is_the_node_value(short_run) -> None:
    import numpy as np

    import biofilm_kinetics as bk

    ds = short_run
    assert ds.attrs["M"] == 96  # n is M
    k = ds.sizes["t"] - 1
    j = int(np.argmin(abs(ds.y.values[k] - 0.2)))  # a node inside the biofilm (ve defined)
    y = float(ds.y.values[k, j])
    at = bk.at_height(ds, y)
    assert at.phi.dims == ("t",) and float(at.y) == y
    for name in ("phi", "c", "vx", "tau_xy", "tau_yy", "ve"):
        assert np.isclose(float(at[name][k]), ds[name].values[k, j], rtol=1e-9, atol=1e-12), name
    assert np.array_equal(at.y_front.values, ds.y_front.values)  # the (t) series are kept
    many = bk.at_height(ds, [0.0, y, 1.0])
    assert many.phi.dims == ("t", "y") and many.sizes["y"] == 3
    assert np.allclose(many.phi.values[:, 0], ds.phi.values[:, 0])  # y = 0 is a node
    assert np.isclose(many.phi.values[k, 1], ds.phi.values[k, j], rtol=1e-9)


def test_run_accepts_n_not_with_m() -> None:
    import biofilm_kinetics as bk

    with pytest.raises(TypeError, match=r"n.*M.*not both"):
        bk.run(2, "fig1", n=96, M=96, t_end=0.1, quiet=True)
    with pytest.raises(TypeError, match=r"n.*M.*not both"):
        bk.compare("fig1", "unused", n=96, M=96)


def test_help_of_run_lists_every_option_with_its_default() -> None:
    import dataclasses

    import biofilm_kinetics as bk
    from spectral.biofilm.options import RunOptions

    doc = bk.run.__doc__
    for f in dataclasses.fields(RunOptions):
        if f.init and f.name != "preset":
            assert f"``{f.name}`` = ``{f.default!r}``" in doc, f.name
    assert "``n``" in doc

"""``biofilm run --list-schemes``: every registered scheme, one line each, exit status 0."""

from __future__ import annotations

import pytest

from biofilm_cli.main import main
from spectral.timestepping import available_schemes, get_scheme


def test_list_schemes_prints_every_scheme_and_exits_0(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "--list-schemes"])  # no --model / --out needed
    assert exc.value.code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = available_schemes()
    assert [line.split()[0] for line in lines] == list(names)
    assert {"ros3p", "rodas4", "rodasp", "sbdf4", "ark436"} <= set(names)
    for name, line in zip(names, lines, strict=True):
        S = get_scheme(name)
        assert f"order {S.order}," in line and S.reference in line and S.family in line
        if S.embedded_order is not None:
            assert f"embedded order {S.embedded_order}" in line
    rodas4 = lines[names.index("rodas4")]
    assert "embedded order 3" in rodas4 and "Rosenbrock" in rodas4 and "Hairer" in rodas4


def test_every_scheme_has_a_summary() -> None:
    for name in available_schemes():
        S = get_scheme(name)
        assert S.family and S.reference, name
        assert S.embedded_order is not None or S.estimate_kind, name

"""The one figure style of the project: ``biofilm.mplstyle`` next to this module (package data).

The bottom layer of the figures (imports nothing of the project): every figure, the model
comparisons of :mod:`comparison` and the stability figures of :mod:`linear_stability`, takes its
rcParams from :func:`rc_params`, its colours from :data:`PALETTE` (Okabe & Ito 2008, colour-blind
safe) and is written by :func:`save` as vector PDF + PNG at the journal column width
:data:`COLUMN_WIDTH`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: The style file (package data).
STYLE_FILE = Path(__file__).with_name("biofilm.mplstyle")

#: Okabe & Ito (2008) colour-blind-safe palette (all eight colours).
OKABE_ITO = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00",
             "#CC79A7")
#: The colour cycle of the style file, in order.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: Single journal column, inches.
COLUMN_WIDTH = 3.4
#: Two columns (full page width), inches.
PAGE_WIDTH = 7.0

#: How each run of a comparison is drawn (colour, line style): models 1, 2, 3 and variants.
RUN_STYLE: dict[str, dict[str, Any]] = {
    "model1": {"color": PALETTE[1], "ls": "-", "label": "model 1"},
    "model1_consistent": {"color": PALETTE[3], "ls": "-.", "label": "model 1"},
    "model1_paper": {"color": PALETTE[4], "ls": ":", "label": "model 1"},
    "model2": {"color": PALETTE[0], "ls": "-", "label": "model 2"},
    "model3": {"color": PALETTE[2], "ls": "--", "label": "model 3"},
    "initial": {"color": "0.55", "ls": ":", "label": r"$t = 0$"},
}


def rc_params() -> dict[str, Any]:
    """The rcParams of the style file (a plain dict)."""
    import matplotlib

    return dict(matplotlib.rc_params_from_file(str(STYLE_FILE), use_default_template=False))


def use() -> None:
    """Select the non-interactive backend and apply the style to pyplot."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plt.rcParams.update(rc_params())


def new_figure(height: float = 2.4, ncols: int = 1, nrows: int = 1,
               width: float = COLUMN_WIDTH, **kw: Any) -> tuple[Any, Any]:
    """A styled figure with ``nrows x ncols`` axes (constrained layout)."""
    use()
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, figsize=(width, height), constrained_layout=True, **kw)


def save(fig: Any, file: str | Path, both: bool = False) -> list[Path]:
    """Save by extension; ``both=True`` (or no extension) writes ``.pdf`` and ``.png``."""
    import matplotlib.pyplot as plt

    path = Path(file)
    path.parent.mkdir(parents=True, exist_ok=True)
    if both or path.suffix.lower() not in (".pdf", ".png", ".svg", ".eps"):
        stem = path.with_suffix("") if path.suffix.lower() in (".pdf", ".png") else path
        out = [stem.with_suffix(".pdf"), stem.with_suffix(".png")]
    else:
        out = [path]
    for p in out:
        fig.savefig(p, bbox_inches="tight", metadata=_metadata(p))
    plt.close(fig)
    return out


def _metadata(path: Path) -> dict[str, Any]:
    """Reproducible files: no creation date in the PDF, no software version in the PNG."""
    if path.suffix.lower() == ".pdf":
        return {"CreationDate": None, "Creator": "biofilm-kinetics"}
    if path.suffix.lower() == ".png":
        return {"Software": "biofilm-kinetics"}
    return {}

"""Writing figures: one helper for every picture tool (plot, frames, compare).

The file name chooses the format: ``.png`` (raster, at the figure's dpi),
``.pdf`` or ``.svg`` (vector, for papers). PDFs embed their fonts as TrueType
(``pdf.fonttype 42``), which journals ask for and which keeps the text
editable; SVGs draw text as paths, so they look the same without the fonts.

Default names follow one scheme: ``<record stem>-<kind>.<ext>``, e.g.
``record-trajectories.png`` beside ``record.mcap``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
from matplotlib.figure import Figure

#: Suffix to matplotlib format, for the formats the tools write.
FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}

#: Settings that make vector output fit for a paper.
VECTOR_RC: dict[Any, Any] = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path"}


class FigureFormatError(ValueError):
    """The output's name asks for a format the tools do not write."""


def figure_format(path: str | Path) -> str:
    """The matplotlib format for ``path``, or FigureFormatError with the choices."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise FigureFormatError(
            f"{path}: the file name must end in {', '.join(FORMATS)} (it chooses the format)"
        )
    return FORMATS[suffix]


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` in the format its suffix names."""
    out = Path(path)
    fmt = figure_format(out)
    with matplotlib.rc_context(VECTOR_RC):
        fig.savefig(str(out), format=fmt, dpi=fig.dpi, facecolor="white")
    return out


def default_name(record_path: str | Path, kind: str, suffix: str = ".png") -> Path:
    """``<record stem>-<kind><suffix>`` beside the record."""
    p = Path(record_path)
    return p.with_name(f"{p.stem}-{kind}{suffix}")

"""The one figure-saving helper of the studies: the same bytes for the same figure on every run.

A PNG carries no date (matplotlib writes none); the palette form goes through Pillow, which
writes no text chunk at all. An SVG gets no date and a fixed hash salt (its element ids).
"""
from __future__ import annotations

import io
from pathlib import Path

SVG_SALT = "arm_studies"


def save_figure(fig, path, dpi: int = 100, palette: bool = True) -> Path:
    """Save ``fig`` by ``path``'s suffix. PNG, ``palette``: 256 colours (line plots lose nothing visible,
    a third of the size); else the RGBA PNG as matplotlib writes it. SVG: no date, a fixed salt."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    if path.suffix == ".svg":
        with matplotlib.rc_context({"svg.hashsalt": SVG_SALT}):
            fig.savefig(path, format="svg", metadata={"Date": None})
        return path
    if not palette:
        fig.savefig(path, dpi=dpi)
        return path
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png", metadata={"Software": None})
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path

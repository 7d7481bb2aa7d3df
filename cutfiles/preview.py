"""Pictures: a PNG preview of each sheet (as a shop sees a cut sheet) and the assembly map.

Drawn with matplotlib's object API (no pyplot state): white paper, the
sheet's border with its size, cut lines thin (outer black, inner red),
engraved text filled blue, labels green, score and groove lines dashed by
M/V, and a title block under the sheet. Nothing depends on the date or the
machine, so the same layout gives the same picture.
"""

from __future__ import annotations

import io
import os
from pathlib import Path as FilePath
from typing import Mapping, Union

import numpy as np

from cutfiles.layout import CutLayout, Sheet
from cutfiles.marks import CAP_HEIGHT, text_outlines
from cutfiles.writers import layer_colors, preview_rgb
from fabkit.io.atomic import atomic_open

PathLike = Union[str, os.PathLike]

_WIDTHS = {"CUT_OUTER": 0.7, "CUT_INNER": 0.7, "HINGE_LAYER": 0.8, "SCORE": 0.7, "VGROOVE": 0.6,
           "ENGRAVE": 0.4, "LABEL": 0.35}
_PNG = {"compress_level": 3}  # zlib level: as small as the default 6 here, in two thirds of the time
_LINE_PITCH = 1.2  # line spacing of a label of several lines, em (matplotlib's)
_DASHES = {"M": (0, (6, 2, 1.5, 2)), "V": (0, (6, 3))}  # matplotlib dash patterns, pt: M dash-dot, V dashed


def _figure(width_in: float, height_in: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), facecolor="white")


def _filled(rings: list[np.ndarray], color: str):
    """One patch of closed rings (K_i, 2) filled by the non-zero rule (holes of letters stay open).

    Added with ``ax.add_artist``: ``add_patch`` would walk every Bezier segment to autoscale
    (23 s for the glyphs of 1,000 parts), and the limits are set by hand anyway.
    """
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    sizes = np.array([len(r) for r in rings])
    verts = np.vstack([np.vstack([r, r[:1]]) for r in rings])
    codes = np.full(len(verts), MplPath.LINETO, dtype=MplPath.code_type)
    starts = np.concatenate([[0], np.cumsum(sizes + 1)[:-1]])
    codes[starts] = MplPath.MOVETO
    codes[starts + sizes] = MplPath.CLOSEPOLY
    return PathPatch(MplPath(verts, codes), facecolor=color, edgecolor="none", linewidth=0)


def render_sheet(sheet: Sheet, path: PathLike, colors: Mapping[str, int] | None = None, *, dpi: int = 150) -> FilePath:
    """A PNG preview of one sheet, written atomically."""
    return write_bytes(path, sheet_png(sheet, colors, dpi=dpi))


def write_bytes(path: PathLike, data: bytes) -> FilePath:
    """``data`` as the file ``path``, written atomically."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return FilePath(path)


def _saved(fig, **kwargs) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, facecolor="white", **kwargs)
    return buf.getvalue()


def sheet_png(sheet: Sheet, colors: Mapping[str, int] | None = None, *, dpi: int = 150) -> bytes:
    """The PNG bytes of :func:`render_sheet`."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Rectangle

    aci = layer_colors(colors)
    w, h = sheet.size
    pad = 0.04 * max(w, h)
    title_h = (len(sheet.title) + 1.2) * 0.035 * max(w, h) * 0.55
    width_in = 12.0
    scale = width_in / (w + 2 * pad)
    fig = _figure(width_in, (h + 2 * pad + title_h) * scale)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-pad, w + pad)
    ax.set_ylim(-pad - title_h, h + pad)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.add_patch(Rectangle((0, 0), w, h, facecolor="#fbf8f1", edgecolor=preview_rgb(aci["SHEET"]), linewidth=0.8))
    font = 0.018 * max(w, h) * 72 * scale  # points
    ax.text(w / 2, h + pad * 0.35, f"{w:.1f} mm", ha="center", va="bottom", fontsize=font * 0.6, color="#555555")
    ax.text(-pad * 0.35, h / 2, f"{h:.1f} mm", ha="right", va="center", rotation=90, fontsize=font * 0.6, color="#555555")
    for layer in ("HINGE_LAYER", "SCORE", "VGROOVE", "LABEL", "ENGRAVE", "CUT_INNER", "CUT_OUTER"):
        paths = [p for p in sheet.paths if p.layer == layer]
        if not paths:
            continue
        color = preview_rgb(aci[layer])
        text = [p.points for p in paths if p.kind == "text"]
        if text:
            ax.add_artist(_filled(text, color))
        for kind in ("", "M", "V", "U"):
            lines = [p.flattened() for p in paths if p.kind == kind]
            if lines:
                ax.add_collection(LineCollection(
                    lines, colors=color, linewidths=_WIDTHS[layer],
                    linestyles=_DASHES.get(kind, "solid") if layer in ("SCORE", "VGROOVE") else "solid",
                ))
    # title block
    top = -pad * 0.5
    ax.add_patch(Rectangle((0, top - title_h + pad * 0.3), w, title_h - pad * 0.3, facecolor="white",
                           edgecolor="#444444", linewidth=0.8))
    for i, line in enumerate(sheet.title):
        ax.text(pad * 0.3, top - (i + 0.9) * title_h / (len(sheet.title) + 1.2), line,
                fontsize=font * (0.62 if i else 0.75), fontweight="bold" if i == 0 else "normal",
                va="center", ha="left", family="DejaVu Sans")
    ax.text(w - pad * 0.3, top - title_h / 2 + pad * 0.15, sheet.name, fontsize=font * 2.2, fontweight="bold",
            ha="right", va="center", color="#333333")
    return _saved(fig, format="png", dpi=dpi, metadata={"Software": None}, pil_kwargs=_PNG)


def render_assembly_map(layout: CutLayout, png: PathLike, pdf: PathLike | None = None) -> list[FilePath]:
    """The crease pattern with part ids at panel centres (PNG, and PDF when asked)."""
    png_bytes, pdf_bytes = assembly_map(layout, pdf=pdf is not None)
    return [write_bytes(png, png_bytes)] + ([write_bytes(pdf, pdf_bytes)] if pdf is not None else [])


def assembly_map(layout: CutLayout, *, pdf: bool = True) -> tuple[bytes, bytes | None]:
    """The PNG (and PDF) bytes of :func:`render_assembly_map`."""
    from matplotlib.collections import LineCollection

    cp = layout.crease_pattern
    if cp is None:
        from fabkit.errors import InputError

        raise InputError("an assembly map needs the crease pattern")
    xy = cp.vertices_coords
    (x0, y0), (x1, y1) = cp.bounds
    w, h = x1 - x0, y1 - y0
    pad = 0.06 * max(w, h)
    width_in = 11.0
    scale = width_in / (w + 2 * pad)
    fig = _figure(width_in, (h + 3 * pad) * scale)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + 2 * pad)
    ax.set_aspect("equal")
    ax.axis("off")
    style = {"B": ("#000000", "solid", 1.0), "C": ("#000000", "solid", 1.0), "M": ("#d00000", _DASHES["M"], 0.8),
             "V": ("#1f3fbf", _DASHES["V"], 0.8), "F": ("#bbbbbb", "solid", 0.4),
             "U": ("#777777", "solid", 0.6), "J": ("#bbbbbb", "dotted", 0.4)}
    for kind, (color, ls, lw) in style.items():
        sel = cp.edges_assignment == kind
        if sel.any():
            ax.add_collection(LineCollection(xy[cp.edges_vertices[sel]], colors=color, linestyles=ls, linewidths=lw))
    rings = []  # the labels as glyph outlines, one patch (a text artist each took 4 s for 1,000 parts)
    for centre, text, size in _panel_labels(layout):
        em = max(3.0 / (72 * scale), size)  # mm; as a font size, at least 3 pt
        lines = text.split("\n")
        for i, line in enumerate(lines):
            at = np.asarray(centre) + (0.0, ((len(lines) - 1) / 2 - i) * _LINE_PITCH * em)
            rings += text_outlines(line, CAP_HEIGHT * em, at)
    if rings:
        ax.add_artist(_filled(rings, "#222222"))
    title = ("Assembly map: part ids at panel centres (valley side up)"
             if layout.style == "parts" else f"Assembly map: {layout.style} sheet (valley side up)")
    font = 0.02 * max(w, h) * 72 * scale
    ax.text(x0, y1 + pad, title, fontsize=font, fontweight="bold", ha="left", va="center")
    ax.text(x0, y1 + 0.45 * pad, "red dash-dot = mountain, blue dashed = valley"
            + ("; T = top ply (valley side), B = bottom ply" if layout.style == "parts" else ""),
            fontsize=font * 0.75, ha="left", va="center", color="#444444")
    png_bytes = _saved(fig, format="png", dpi=150, metadata={"Software": None}, pil_kwargs=_PNG)
    pdf_bytes = _saved(fig, format="pdf", metadata={"Creator": None, "Producer": None, "CreationDate": None}) if pdf else None
    return png_bytes, pdf_bytes


def _panel_labels(layout: CutLayout) -> list[tuple[np.ndarray, str, float]]:
    """(centre, text, cap height in mm) for every panel: its plies' ids."""
    import shapely

    by_panel: dict[int, list] = {}
    for part in layout.parts:
        if part.panel >= 0:
            by_panel.setdefault(part.panel, []).append(part)
    out = []
    for panel, parts in sorted(by_panel.items()):
        poly = parts[0].polygon
        for p in parts[1:]:
            poly = poly.union(p.polygon)
        mic = shapely.maximum_inscribed_circle(poly, 0.05)
        c = shapely.get_coordinates(mic)[0]
        r = mic.length
        text = "\n".join(sorted(p.id for p in parts))
        longest = max(len(p.id) for p in parts)
        size = 0.75 * min(2 * r / max(longest * 0.65, 1), 2 * r / (len(parts) * 1.4))
        out.append((c, text, size))
    return out

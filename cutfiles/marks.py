"""Marks on parts: engraved ids, hinge labels, registration holes, reference square.

Text is converted to outlines (closed polylines) with matplotlib's
``TextPath`` in DejaVu Sans (shipped with matplotlib, so the result is the
same on every machine). Text height means cap height: the height of ``P``
and of the digits.
"""

from __future__ import annotations

import os
from functools import lru_cache
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from cutfiles.geometry import SNAP_GRID, edge_frames, rotation

FONT_SIZE = 100.0  # glyphs are flattened at this size, then scaled
CAP_HEIGHT = 0.729  # DejaVu Sans cap height / em (1493 / 2048)


@lru_cache(maxsize=1)
def _font():
    import matplotlib
    from matplotlib.font_manager import FontProperties

    return FontProperties(fname=os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf"))


SIMPLIFY = 0.015
"""Glyph outlines are simplified (Douglas-Peucker) to this fraction of the cap height."""


@lru_cache(maxsize=512)
def _glyph(char: str) -> tuple[tuple[NDArray[np.float64], ...], float]:
    """One character's outlines at cap height 1 (origin on its baseline) and its advance width."""
    from matplotlib.font_manager import get_font
    from matplotlib.textpath import TextPath

    scale = 1.0 / (FONT_SIZE * CAP_HEIGHT)
    font = get_font(_font().get_file())
    font.set_size(FONT_SIZE, 72)
    advance = font.load_char(ord(char)).linearHoriAdvance / 65536 * scale
    rings: list[NDArray[np.float64]] = []
    if char.isspace():
        return (), advance
    for poly in TextPath((0.0, 0.0), char, size=FONT_SIZE, prop=_font()).to_polygons(closed_only=True):
        p = np.asarray(poly, dtype=np.float64) * scale
        if len(p) > 3:
            p = np.asarray(shapely.simplify(shapely.LinearRing(p), SIMPLIFY).coords)[:-1]
        if len(p) >= 3:
            p.flags.writeable = False
            rings.append(p)
    return tuple(rings), advance


@lru_cache(maxsize=8192)
def glyph_rings(text: str) -> tuple[tuple[NDArray[np.float64], ...], tuple[float, float, float, float]]:
    """Outlines of ``text`` at cap height 1, and their box (x0, y0, x1, y1).

    Characters are set one after another by their advance widths (no
    kerning); rings are closed polylines (K, 2) without the repeated last point.
    """
    rings: list[NDArray[np.float64]] = []
    x = 0.0
    for char in text:
        glyph, advance = _glyph(char)
        rings += [r + (x, 0.0) for r in glyph]
        x += advance
    if not rings:
        return (), (0.0, 0.0, 0.0, 0.0)
    allp = np.vstack(rings)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    return tuple(rings), (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def text_outlines(text: str, height: float, center: Sequence[float], angle: float = 0.0) -> list[NDArray[np.float64]]:
    """Glyph outlines of ``text`` at cap height ``height`` mm, box centred at ``center``, turned by ``angle`` deg."""
    rings, (x0, y0, x1, y1) = glyph_rings(text)
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    rot = rotation(angle).T * height
    c = np.asarray(center, dtype=np.float64)
    return [(r - mid) @ rot + c for r in rings]


def text_box(text: str, height: float, center: Sequence[float], angle: float = 0.0) -> shapely.Polygon:
    """The rectangle that the outlines of :func:`text_outlines` fill."""
    _, (x0, y0, x1, y1) = glyph_rings(text)
    hw, hh = (x1 - x0) / 2 * height, (y1 - y0) / 2 * height
    corners = np.array([(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)]) @ rotation(angle).T + np.asarray(center)
    return shapely.Polygon(corners)


def text_boxes(text: str, heights: NDArray, centers: NDArray, angles: float | NDArray) -> NDArray:
    """:func:`text_box` for K placements at once: heights (K,) mm, centres (K, 2), angles deg (one, or (K,)) -> (K,) polygons.

    The corners are computed exactly as :func:`text_box` computes them.
    """
    _, (x0, y0, x1, y1) = glyph_rings(text)
    heights = np.asarray(heights, dtype=np.float64)
    local = np.empty((len(heights), 4, 2))
    local[:, :, 0] = ((x1 - x0) / 2 * heights)[:, None] * _SIGNS[:, 0]
    local[:, :, 1] = ((y1 - y0) / 2 * heights)[:, None] * _SIGNS[:, 1]
    angles = np.asarray(angles, dtype=np.float64)
    if angles.ndim == 0:
        turns = rotation(float(angles)).T[None]
    else:
        turns = np.array([rotation(a).T for a in angles.tolist()]).reshape(-1, 2, 2)
    return shapely.polygons(np.matmul(local, turns) + np.asarray(centers, dtype=np.float64)[:, None, :])


_SIGNS = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])  # box corners, counter-clockwise


def fit_text(
    region: shapely.Geometry,
    text: str,
    center: Sequence[float],
    angles: Sequence[float],
    *,
    max_height: float,
    min_height: float,
) -> tuple[float, float] | None:
    """Largest cap height (and its angle) at which ``text`` centred at ``center`` fits inside ``region``.

    Bisection on the height for each angle (containment is monotone in the
    height for a box centred at a fixed point of a star-shaped region), all
    angles at once; the first angle (in the given order) that holds
    ``max_height`` wins, else the largest height (the first angle on ties).

    Returns:
        ``(height, angle)`` or None when even ``min_height`` does not fit.
    """
    shapely.prepare(region)
    turns = np.array(list(dict.fromkeys(round(float(a) % 180.0, 9) for a in angles)))
    centers = np.broadcast_to(np.asarray(center, dtype=np.float64), (len(turns), 2))

    def fits(heights: NDArray, which: NDArray) -> NDArray:
        return shapely.contains(region, text_boxes(text, heights, centers[which], turns[which]))

    every = np.arange(len(turns))
    full = fits(np.full(len(turns), float(max_height)), every)
    if full.any():
        return float(max_height), float(turns[np.argmax(full)])
    live = every[fits(np.full(len(turns), float(min_height)), every)]
    if not len(live):
        return None
    lo, hi = np.full(len(live), float(min_height)), np.full(len(live), float(max_height))
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        ok = fits(mid, live)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    k = int(np.argmax(lo))  # the first of the largest
    return float(lo[k]), float(turns[live[k]])


def long_axis_angle(polygon: shapely.Polygon) -> float:
    """Direction (deg, in (-90, 90]) of the long side of the minimum-area rectangle."""
    rect = np.asarray(shapely.oriented_envelope(polygon).exterior.coords)[:4]
    sides = np.diff(np.vstack([rect, rect[:1]]), axis=0)
    d = sides[np.argmax(np.hypot(sides[:, 0], sides[:, 1]))]
    a = float(np.degrees(np.arctan2(d[1], d[0])))
    a = (a + 90.0) % 180.0 - 90.0
    return 90.0 if np.isclose(a, -90.0) else a


def common_region(polygons: Sequence[shapely.Polygon]) -> shapely.Geometry:
    """The region inside every polygon (snap-rounded intersection, see ``SNAP_GRID``)."""
    common = polygons[0]
    for p in polygons[1:]:
        common = shapely.intersection(common, p, grid_size=SNAP_GRID)
    return common


def registration_points(
    polygons: Sequence[shapely.Polygon], clearance: float, separation: float = 1e-6
) -> NDArray[np.float64]:
    """Two points far apart, at least ``clearance`` inside every polygon; (2, 2), or (0, 2).

    The two vertices furthest apart of the common region shrunk by
    ``clearance``; none when they are less than ``separation`` apart.
    """
    inner = common_region(polygons).buffer(-clearance, join_style="mitre")
    if inner.is_empty:
        return np.zeros((0, 2))
    pts = shapely.get_coordinates(inner)
    if len(pts) < 2:
        return np.zeros((0, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    if d[i, j] < separation:
        return np.zeros((0, 2))
    first, second = sorted([pts[i], pts[j]], key=lambda p: (p[0], p[1]))
    return np.array([first, second])


def hinge_label_place(
    outline: NDArray,
    edge: int,
    text: str,
    region: shapely.Geometry,
    *,
    gap: float,
    max_height: float,
    min_height: float,
) -> tuple[float, NDArray, float] | None:
    """Where a hinge label goes along outline edge ``edge``: (height, centre, angle) or None.

    The text runs along the edge, its baseline ``gap`` inside, reading with
    the part's interior above it; the height shrinks until the box fits
    ``region`` (the part shrunk a little, less what other marks occupy).
    """
    unit, normal, length = edge_frames(outline)
    a, u, n = outline[edge], unit[edge], normal[edge]
    angle = float(np.degrees(np.arctan2(u[1], u[0])))
    _, (x0, y0, x1, y1) = glyph_rings(text)
    aspect = (x1 - x0) / max(y1 - y0, 1e-9)
    h = min(max_height, 0.9 * length[edge] / max(aspect, 1e-9))
    heights = []
    while h >= min_height:  # shrinking by 15% a step
        heights.append(h)
        h *= 0.85
    if not heights:
        return None
    shapely.prepare(region)
    tries = np.array([0.5, 0.35, 0.65, 0.2, 0.8])  # the middle of the edge first, then either side
    hs = np.repeat(np.array(heights), len(tries))
    half = 0.5 * hs * aspect
    s = np.minimum(np.maximum(np.tile(tries * length[edge], len(heights)), half), length[edge] - half)
    centers = a + u * s[:, None] + n * (gap + hs * (y1 - y0) / 2)[:, None]
    ok = shapely.contains(region, text_boxes(text, hs, centers, angle))
    if not ok.any():
        return None
    k = int(np.argmax(ok))
    return float(hs[k]), centers[k], angle


def circle_polygon(center: Sequence[float], radius: float, segments: int = 32) -> shapely.Polygon:
    """A regular polygon circumscribing a circle (every point at least ``radius`` from the centre)."""
    t = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    r = radius / np.cos(np.pi / segments)
    return shapely.Polygon(np.column_stack([np.cos(t), np.sin(t)]) * r + np.asarray(center))

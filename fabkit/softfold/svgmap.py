"""Fold maps drawn in SVG, with the crease-pattern colours of :mod:`fabkit.io.svg`.

- black strokes: the sheet's edge. Closed shapes (``polygon``, ``rect``,
  ``circle``, ``ellipse``, closed ``path``) are rings, and open black lines
  are chained end to end into rings. The ring of largest area is the
  boundary, the others are holes.
- red strokes: mountain fold hints, blue strokes: valley fold hints, one
  hint per element (a ``path`` with several subpaths gives several).
  ``data-magnitude`` is the magnitude in degrees (its sign, if given, must
  agree with the colour); without it the stroke opacity gives it, as in
  Origami Simulator (``opacity x 180``). ``data-sharpness`` in [0, 1]
  (default 1, sharp).
- other colours are ignored.

Curves (``C S Q T`` path commands, circles, ellipses) are sampled into
polylines of :data:`CURVE_SEGMENTS` pieces; elliptical arcs (``A``) are not
supported. ``transform`` attributes of elements and groups apply. The root
``<svg>`` may carry ``data-max-width``, ``data-resolution`` and
``data-unit``. Coordinates are the SVG user units with y flipped (y up).
Stitches and pins are JSON-only.
"""

from __future__ import annotations

import math
import os
import re
import sys
import xml.etree.ElementTree as ET
from typing import Union

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import FileFormatError, InputError
from fabkit.softfold.foldmap import FoldHint, FoldMap, validate_geometry

PathLike = Union[str, os.PathLike]

CURVE_SEGMENTS = 24
"""Pieces per sampled curve segment (Bezier command, circle, ellipse)."""

_GROUPS = {"svg", "g", "a", "switch"}


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _style(element: ET.Element, name: str, inherited: str | None) -> str | None:
    style = element.get("style", "")
    for item in style.split(";"):
        if ":" in item:
            key, value = item.split(":", 1)
            if key.strip() == name:
                return value.strip()
    value = element.get(name)
    return value if value is not None else inherited


def _kind(stroke: str | None) -> str | None:
    from fabkit.io.svg import classify_colour, parse_colour

    if not stroke or stroke == "none":
        return None
    colour = parse_colour(stroke)
    if colour is None:
        return None
    return classify_colour(*colour[:3])


def _float(element: ET.Element, name: str, default: float = 0.0) -> float:
    text = element.get(name)
    if text is None:
        return default
    match = re.match(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)", text)
    if not match:
        raise FileFormatError(f"<{_local(element.tag)}> {name}={text!r} is not a number")
    return float(match.group(1))


def _points_attr(element: ET.Element) -> NDArray[np.float64]:
    numbers = [float(v) for v in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", element.get("points", ""))]
    if len(numbers) < 4 or len(numbers) % 2:
        raise FileFormatError(f"<{_local(element.tag)}> points must hold pairs of numbers")
    return np.array(numbers).reshape(-1, 2)


def _bezier(p: list[tuple[float, float]], n: int) -> NDArray[np.float64]:
    t = np.linspace(0.0, 1.0, n + 1)[1:, None]
    pts = np.array(p)
    if len(pts) == 3:
        return (1 - t) ** 2 * pts[0] + 2 * (1 - t) * t * pts[1] + t**2 * pts[2]
    return (1 - t) ** 3 * pts[0] + 3 * (1 - t) ** 2 * t * pts[1] + 3 * (1 - t) * t**2 * pts[2] + t**3 * pts[3]


def path_polylines(d: str) -> list[tuple[NDArray[np.float64], bool]]:
    """Subpaths of SVG path data as (points (n, 2), closed), curves sampled."""
    from fabkit.io.svg import parse_path_data

    out: list[tuple[NDArray, bool]] = []
    pts: list[NDArray] = []
    cur = np.zeros(2)
    start = np.zeros(2)
    prev_ctrl: NDArray | None = None
    prev = ""

    def flush(closed: bool) -> None:
        nonlocal pts
        if len(pts) >= 2:
            out.append((np.vstack(pts), closed))
        pts = []

    for letter, a in parse_path_data(d):
        up, rel = letter.upper(), letter.islower()
        base = cur if rel else np.zeros(2)
        if up == "M":
            flush(False)
            cur = base + a[:2]
            start = cur.copy()
            pts = [cur[None]]
        elif up == "L":
            cur = base + a[:2]
            pts.append(cur[None])
        elif up == "H":
            cur = np.array([(cur[0] if rel else 0.0) + a[0], cur[1]])
            pts.append(cur[None])
        elif up == "V":
            cur = np.array([cur[0], (cur[1] if rel else 0.0) + a[0]])
            pts.append(cur[None])
        elif up in "CS":
            if up == "C":
                c1, c2, end = base + a[0:2], base + a[2:4], base + a[4:6]
            else:
                c1 = 2 * cur - prev_ctrl if prev in "CS" and prev_ctrl is not None else cur
                c2, end = base + a[0:2], base + a[2:4]
            pts.append(_bezier([tuple(cur), tuple(c1), tuple(c2), tuple(end)], CURVE_SEGMENTS))
            prev_ctrl, cur = c2, end
        elif up in "QT":
            if up == "Q":
                c1, end = base + a[0:2], base + a[2:4]
            else:
                c1 = 2 * cur - prev_ctrl if prev in "QT" and prev_ctrl is not None else cur
                end = base + a[0:2]
            pts.append(_bezier([tuple(cur), tuple(c1), tuple(end)], CURVE_SEGMENTS))
            prev_ctrl, cur = c1, end
        elif up == "A":
            raise FileFormatError("elliptical arcs (path command A) are not supported in fold maps; use Bezier curves")
        elif up == "Z":
            if len(pts) and np.allclose(pts[-1][-1], start):
                pts[-1] = pts[-1][:-1]
            flush(True)
            cur = start.copy()
            pts = [cur[None]]
        prev = up
    flush(False)
    return out


def _element_polylines(element: ET.Element, tag: str) -> list[tuple[NDArray[np.float64], bool]]:
    if tag == "line":
        p = np.array([[_float(element, "x1"), _float(element, "y1")], [_float(element, "x2"), _float(element, "y2")]])
        return [(p, False)]
    if tag in ("polyline", "polygon"):
        return [(_points_attr(element), tag == "polygon")]
    if tag == "rect":
        x, y, w, h = (_float(element, k) for k in ("x", "y", "width", "height"))
        return [(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]), True)]
    if tag in ("circle", "ellipse"):
        cx, cy = _float(element, "cx"), _float(element, "cy")
        rx = _float(element, "r") if tag == "circle" else _float(element, "rx")
        ry = _float(element, "r") if tag == "circle" else _float(element, "ry")
        t = np.linspace(0, 2 * np.pi, 4 * CURVE_SEGMENTS, endpoint=False)
        return [(np.column_stack([cx + rx * np.cos(t), cy + ry * np.sin(t)]), True)]
    if tag == "path":
        return path_polylines(element.get("d", ""))
    return []


def _walk(element: ET.Element, matrix: NDArray, stroke: str | None, opacity: float, out: list) -> None:
    from fabkit.io.svg import parse_transform

    tag = _local(element.tag)
    if element.get("transform"):
        matrix = matrix @ parse_transform(element.get("transform", ""))
    stroke = _style(element, "stroke", stroke)
    own = _style(element, "stroke-opacity", None)
    opacity_here = opacity * (float(own) if own is not None else 1.0) * float(_style(element, "opacity", None) or 1.0)
    if tag in _GROUPS:
        for child in element:
            _walk(child, matrix, stroke, opacity_here if tag != "svg" else opacity, out)
        return
    kind = _kind(stroke)
    if kind not in ("B", "M", "V"):
        return
    for pts, closed in _element_polylines(element, tag):
        xy = (matrix @ np.column_stack([pts, np.ones(len(pts))]).T).T[:, :2]
        out.append((kind, xy, closed, element, opacity_here))


def _chain_rings(pieces: list[NDArray], tol: float) -> list[NDArray]:
    """Join open polylines end to end into closed rings."""
    pieces = [p.copy() for p in pieces]
    rings = []
    while pieces:
        ring = pieces.pop(0)
        changed = True
        while changed and not np.linalg.norm(ring[0] - ring[-1]) <= tol:
            changed = False
            for k, p in enumerate(pieces):
                for cand in (p, p[::-1]):
                    if np.linalg.norm(cand[0] - ring[-1]) <= tol:
                        ring = np.vstack([ring, cand[1:]])
                        pieces.pop(k)
                        changed = True
                        break
                if changed:
                    break
        if np.linalg.norm(ring[0] - ring[-1]) > tol:
            raise InputError(
                f"the black (boundary) lines do not close: a chain ends at ({ring[-1][0]:.6g}, {ring[-1][1]:.6g})"
            )
        rings.append(ring[:-1])
    return rings


def _ring_area(r: NDArray) -> float:
    x, y = r[:, 0], r[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def read_svg_fold_map(source: PathLike | str | bytes) -> FoldMap:
    """A fold map from an SVG file path (or its text)."""
    where = None
    try:
        if isinstance(source, bytes) or (isinstance(source, str) and source.lstrip().startswith("<")):
            root = ET.fromstring(source)
        else:
            from fabkit.io.validate import read_regular_bytes

            where = str(source)
            root = ET.fromstring(read_regular_bytes(source))  # a regular file (not a pipe), with the size cap
    except FileNotFoundError:
        raise InputError("no such file", where=where) from None
    except ET.ParseError as err:
        raise FileFormatError(f"not valid XML: {err}", where=where) from None
    if _local(root.tag) != "svg":
        raise FileFormatError("not an SVG document", where=where)
    flip = np.diag([1.0, -1.0, 1.0])
    items: list = []
    try:
        _walk(root, flip, None, 1.0, items)
    except FileFormatError as err:
        raise FileFormatError(str(err), where=where) from None
    except RecursionError:
        from fabkit import limits

        raise FileFormatError(limits.SVG_DEPTH.message(sys.getrecursionlimit(), what="SVG element depth (at least)"), where=where) from None
    closed = [xy for kind, xy, c, _, _ in items if kind == "B" and c]
    open_ = [xy for kind, xy, c, _, _ in items if kind == "B" and not c]
    if not closed and not open_:
        raise FileFormatError("no black (boundary) stroke found", where=where)
    allpts = np.vstack(closed + open_)
    tol = 1e-6 * float(np.hypot(*np.ptp(allpts, axis=0)))
    rings = closed + (_chain_rings(open_, tol) if open_ else [])
    rings.sort(key=lambda r: -abs(_ring_area(r)))
    folds = []
    for k, (kind, xy, c, element, opacity) in enumerate(x for x in items if x[0] in "MV"):
        name = f"fold {k} (<{_local(element.tag)}>{' id=' + element.get('id') if element.get('id') else ''})"
        sign = 1.0 if kind == "V" else -1.0
        text = element.get("data-magnitude")
        if text is not None:
            try:
                magnitude = float(text)
            except ValueError:
                raise FileFormatError(f"{name}: data-magnitude={text!r} is not a number", where=where) from None
            if magnitude * sign < 0:
                raise FileFormatError(
                    f"{name}: data-magnitude {magnitude:g} disagrees with its {'valley (blue)' if sign > 0 else 'mountain (red)'} colour",
                    where=where,
                )
            magnitude = abs(magnitude)
        else:
            magnitude = 180.0 * min(max(opacity, 0.0), 1.0)
        if not 0.0 <= magnitude <= 180.0:
            raise FileFormatError(f"{name}: magnitude {magnitude:g} is outside [0, 180] degrees", where=where)
        text = element.get("data-sharpness", "1")
        try:
            sharpness = float(text)
        except ValueError:
            raise FileFormatError(f"{name}: data-sharpness={text!r} is not a number", where=where) from None
        if not 0.0 <= sharpness <= 1.0:
            raise FileFormatError(f"{name}: data-sharpness {sharpness:g} is outside [0, 1]", where=where)
        pts = np.vstack([xy, xy[:1]]) if c else xy
        folds.append(FoldHint(pts, math.radians(sign * magnitude), sharpness))

    def root_number(name: str) -> float | None:
        text = root.get(name)
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            raise FileFormatError(f"<svg {name}={text!r}> is not a number", where=where) from None
        if not (value > 0 and math.isfinite(value)):
            raise FileFormatError(f"<svg {name}={text!r}> must be positive", where=where)
        return value

    fold_map = FoldMap(
        rings[0],
        tuple(rings[1:]),
        tuple(folds),
        root_number("data-max-width"),
        root_number("data-resolution"),
        unit=root.get("data-unit", "mm"),
    )
    validate_geometry(fold_map, where=where)
    return fold_map

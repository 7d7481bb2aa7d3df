"""SVG crease patterns in the Origami Simulator convention.

Stroke colour gives the assignment, stroke opacity the target fold angle:

=========  ========  ===================================================
colour     letter    meaning
=========  ========  ===================================================
red        ``M``     mountain, fold angle ``-opacity * 180`` degrees
blue       ``V``     valley, fold angle ``+opacity * 180`` degrees
black      ``B``     boundary (the paper's edge)
yellow     ``F``     facet line (flat, e.g. a triangulation diagonal)
magenta    ``U``     undriven crease (free hinge)
green      ``C``     cut
=========  ========  ===================================================

Colours are classified by hue, not by exact value, so the reds of any
exporter (``#FF0000``, ``#ff0000``, ``#E6332A``, ``#ED1C24``) are mountains:
black is any colour with value (max RGB channel) at most 0.25; otherwise a
colour with saturation at least 0.4 and value at least 0.3 takes the
reference hue near its own (red 0 +- 20, yellow 60 +- 20, green 120 +- 30,
blue 240 +- 30, magenta 300 +- 25 degrees). Everything else (greys, white,
cyan, orange, pale or muddy colours, no stroke, gradients) is ignored, as Origami
Simulator does; ignored elements are counted and reported in one
:class:`IgnoredElementsWarning`, and a file with nothing usable is an error.

Opacity: the fold fraction of a crease is its effective stroke alpha, the
product of ``stroke-opacity`` (inherited), the ``opacity`` of the element
and of every ancestor group, and the alpha of the colour (``rgba``,
``#rrggbbaa``), clipped to [0, 1]. For boundary, facet, undriven and cut
lines opacity is ignored (their fold angle is 0).

Geometry: ``<line> <polyline> <polygon> <rect> <path> <circle> <ellipse>``,
inside nested ``<g>``, ``<a>``, ``<svg>`` and ``<use>``, with ``transform``
lists (``matrix translate scale rotate skewX skewY``). Path commands ``M L H
V C S Q T A Z`` (absolute and relative, implicit repeats, several subpaths).

Curves: Bezier segments, elliptical arcs (endpoint parameterisation with the
radii scaled up when too small, as SVG renders them), circles, ellipses and
rounded ``<rect>`` corners (``rx``/``ry``, one given standing for both,
clamped to half the sides) are curved creases, boundaries and cuts. Each is
mapped to millimetres exactly (control points, or an ellipse's centre and
conjugate semi-axes, through the element's transform: skews included) and
sampled into a chain of chords (:mod:`fabkit.curves`) whose chord error is
at most ``CHORD_ERROR`` (1/4) of the drawing tolerance, so that a straight
crease ending on the curve is within the tolerance of a chord and splits it
there. The chords keep the element's assignment and fold angle and are
marked ``curved`` (:class:`SvgStrokes`); the faces they bound are split into
triangles by flat ``F`` edges (:func:`fabkit.curves.triangulate_curved_faces`),
so that the paper can bend beside a curved crease. A Bezier whose control
points lie on its chord, an arc of radius 0, and a curve that one chord
follows within the chord error are straight lines. The drawing tolerance is
the caller's, or :func:`fabkit.planar.default_tolerance` of the straight
strokes and the curves' control polygons.

Styles come from presentation attributes, ``<style>`` sheets (type, class, id
and ``*`` selectors, several per rule; descendant selectors are skipped) and
``style`` attributes, in CSS cascade order; ``display: none`` hides a subtree, ``visibility: hidden`` an element.

Coordinates: the root ``viewBox`` and ``width``/``height`` (mm, cm, Q, in,
pt, pc, px at 96 per inch; a bare number is px; without width and height the
viewBox units are px) map to millimetres with ``preserveAspectRatio``; y is
flipped so that the result is y-up with the origin at the bottom-left corner
of the viewport (without a viewport height, at the bottom of the drawing).
:func:`write_svg` records in ``data-fabkit-origin`` where that corner sits
in the pattern's own frame, so a pattern comes back where it was.
"""

from __future__ import annotations

import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Mapping, Union

import numpy as np
from numpy.typing import NDArray

from fabkit import limits
from fabkit.errors import FileFormatError, InputError, index_list
from fabkit.io.atomic import atomic_open
from fabkit.model import CreasePattern
from fabkit.curves import Chains, EllipseArcs, arc_polygons, sample_arcs, sample_beziers, svg_arc_to_centre
from fabkit.planar import default_tolerance

PathLike = Union[str, os.PathLike]

SVG_NS = "http://www.w3.org/2000/svg"

MM_PER_UNIT = {
    "mm": 1.0,
    "cm": 10.0,
    "q": 0.25,
    "in": 25.4,
    "pt": 25.4 / 72.0,
    "pc": 25.4 / 6.0,
    "px": 25.4 / 96.0,
    "": 25.4 / 96.0,
}
"""Millimetres per unit of an SVG length (CSS absolute units, 96 px per inch)."""

PX_PER_UNIT = {unit: mm / MM_PER_UNIT["px"] for unit, mm in MM_PER_UNIT.items()}

FRAME_UNIT_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "pt": 25.4 / 72.0, "um": 1e-3, "nm": 1e-6}
"""Millimetres per FOLD ``frame_unit``; others (``unit``) are written as mm."""

STROKE_COLOURS = {
    "M": "#ff0000",
    "V": "#0000ff",
    "B": "#000000",
    "F": "#ffff00",
    "U": "#ff00ff",
    "C": "#00ff00",
}
"""The colour :func:`write_svg` gives each assignment (Origami Simulator's own)."""

REFERENCE_HUES = {
    "M": (0.0, 20.0),
    "F": (60.0, 20.0),
    "C": (120.0, 30.0),
    "V": (240.0, 30.0),
    "U": (300.0, 25.0),
}
"""Reference hue and tolerance, degrees: a colour takes the hue it is closer to
than the tolerance. The tolerances take in the CMYK primaries as Illustrator
converts them (red #ED1C24 at 358, yellow #FFF200 at 57, green #00A651 at 149,
blue #2E3192 at 239, magenta #EC008C at 324) and leave orange (20-40),
chartreuse (80-90), cyan (150-210), violet (270-275) and rose (325-340) out."""
BLACK_VALUE = 0.25
MIN_SATURATION = 0.4
MIN_VALUE = 0.3

_BASIC_COLOURS = {
    "black": "#000000", "white": "#ffffff", "red": "#ff0000", "lime": "#00ff00", "green": "#008000",
    "blue": "#0000ff", "yellow": "#ffff00", "magenta": "#ff00ff", "fuchsia": "#ff00ff", "cyan": "#00ffff",
    "aqua": "#00ffff", "gray": "#808080", "grey": "#808080", "silver": "#c0c0c0", "maroon": "#800000",
    "navy": "#000080", "olive": "#808000", "purple": "#800080", "teal": "#008080", "orange": "#ffa500",
}  # fmt: skip


class IgnoredElementsWarning(UserWarning):
    """Some SVG elements had no stroke of a known colour and were skipped."""


class _ElementError(FileFormatError):
    """A problem with one element; the walk records which, the reader adds the file."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.element: ET.Element | None = None

    def __str__(self) -> str:
        message = self.args[0]
        return f"{_describe(self.element)}: {message}" if self.element is not None else message


# ====================================================================== reading
@dataclass(frozen=True)
class SvgStrokes:
    """The usable strokes of an SVG drawing, before planarization.

    Attributes:
        segments: (S, 2, 2) float, millimetres, y-up; curves as chains of chords.
        assignments: (S,) ``<U1`` FOLD letters.
        fold_angles: (S,) radians, valley positive.
        ignored: number of skipped elements by reason (``"stroke #00ffff"``,
            ``"no stroke"``, ``"hidden"``).
        curved: (S,) bool, chords of a curve (one that needed two chords or
            more; a curve within the tolerance of its chord is a line).
        tolerance: the drawing tolerance, mm (the curves' chords deviate from
            them by at most a quarter of it).
    """

    segments: NDArray[np.float64]
    assignments: NDArray[np.str_]
    fold_angles: NDArray[np.float64]
    ignored: Mapping[str, int] = field(default_factory=dict)
    curved: NDArray[np.bool_] | None = None
    tolerance: float | None = None


CHORD_ERROR = 0.25
"""Curves are sampled with chord error at most this fraction of the drawing tolerance."""


def read_svg(source: PathLike | str | bytes, *, tolerance: float | None = None) -> CreasePattern:
    """Read an SVG crease pattern (Origami Simulator convention), in mm, y-up.

    ``source`` is a path, or the SVG text itself (a string starting with
    ``<``, or bytes). ``tolerance`` is the drawing tolerance in mm, default
    :func:`fabkit.planar.default_tolerance` of the straight strokes and the
    curves' control polygons (a small fraction of the drawing's diagonal and
    of its shortest stroke). Curves are
    sampled with chord error at most a quarter of it and the strokes built
    into a pattern by :func:`fabkit.planar.crease_pattern_from_strokes`.

    Raises:
        FileFormatError: malformed XML, no usable strokes, bad path data,
            transforms, lengths or opacities; one line that names the file
            and the element.
        InputError: a tolerance that is not a positive number, or so fine
            that the curves would need millions of chords.
        InvalidPattern: strokes that overlap with conflicting assignments.
    """
    from fabkit.planar import crease_pattern_from_strokes

    strokes, name = _read_strokes(source, tolerance)
    if strokes.ignored:
        summary = ", ".join(f"{n} {reason}" for reason, n in sorted(strokes.ignored.items()))
        count = sum(strokes.ignored.values())
        warnings.warn(f"{name}: ignored {count} element(s): {summary}", IgnoredElementsWarning, stacklevel=2)
    tol = float(strokes.tolerance or 0.0)
    lengths = np.hypot(*(strokes.segments[:, 1] - strokes.segments[:, 0]).T)
    if not np.any(lengths > tol):
        raise FileFormatError("every stroke has zero length", where=name)
    return crease_pattern_from_strokes(
        strokes.segments,
        strokes.assignments,
        strokes.fold_angles,
        tolerance=tol,
        curved=strokes.curved,
        where=name,
        frame_unit="mm",
    )


def read_svg_strokes(source: PathLike | str | bytes, *, tolerance: float | None = None) -> SvgStrokes:
    """The strokes of an SVG file (see :func:`read_svg`) without planarizing."""
    return _read_strokes(source, tolerance)[0]


def _read_strokes(source: PathLike | str | bytes, tolerance: float | None = None) -> tuple[SvgStrokes, str]:
    root, name = _parse_xml(source)
    if tolerance is not None and not (np.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"tolerance must be a positive number of mm, got {tolerance!r}", where=name)
    try:
        reader = _Reader(root)
        reader.run()
    except _ElementError as err:
        raise FileFormatError(str(err), where=name) from None
    if not reader.parts:
        ignored = ", ".join(f"{n} {r}" for r, n in sorted(reader.ignored.items())) or "no drawing elements"
        raise FileFormatError(
            "no usable strokes (Origami Simulator colours: red M, blue V, black B, yellow F, "
            f"magenta U, green C); ignored: {ignored}",
            where=name,
        )
    try:
        return reader.strokes(tolerance), name
    except InputError as err:
        raise InputError(err.args[0], where=name) from None


def _parse_xml(source: PathLike | str | bytes) -> tuple[ET.Element, str]:
    if isinstance(source, bytes):
        text, name = source, "<svg bytes>"
    elif isinstance(source, str) and source.lstrip().startswith("<"):
        text, name = source.encode("utf-8"), "<svg text>"
    else:
        from fabkit.io.validate import read_regular_bytes

        name = os.fspath(source)
        text = read_regular_bytes(source)  # a regular file, with the size cap
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise FileFormatError(f"malformed XML: {err}", where=name) from None
    if _local(root.tag) != "svg":
        raise FileFormatError(f"the root element is <{_local(root.tag)}>, not <svg>", where=name)
    return root, name


# ----------------------------------------------------------------- the walk
_GROUPS = {"g", "a", "switch", "svg"}
_SHAPES = {"line", "polyline", "polygon", "rect", "path", "circle", "ellipse"}
_INHERITED = ("stroke", "stroke-opacity", "color", "visibility")
_STYLE_PROPERTIES = frozenset(_INHERITED + ("opacity", "display"))


@dataclass(frozen=True)
class _Context:
    """What an element inherits: transform to mm y-up (3, 3), inherited
    properties, and the product of the ancestors' ``opacity``."""

    matrix: NDArray[np.float64]
    inherited: Mapping[str, str]
    opacity: float = 1.0


class _Reader:
    def __init__(self, root: ET.Element) -> None:
        self.root = root
        self.rules = _parse_css("\n".join(e.text or "" for e in root.iter() if _local(e.tag) == "style"))
        self.ids = {e.get("id"): e for e in root.iter() if e.get("id")}
        self.parts: list[_Part] = []  # geometry of the stroked shapes, in their user units
        self.part_matrix: list[int] = []  # index into self.matrices
        self.part_shape: list[int] = []  # index into shape_assignment, shape_angle
        self.shape_assignment: list[str] = []
        self.shape_angle: list[float] = []
        self.matrices: list[NDArray] = []
        self._matrix_index: dict[int, int] = {}
        self.ignored: Counter[str] = Counter()
        self.flip_about_drawing = False
        self._using: set[str] = set()
        self._depth = 0  # elements open on the walk (nesting, with uses expanded)
        self._visited = 0  # elements walked, uses expanded

    def run(self) -> None:
        try:
            matrix, self.flip_about_drawing = _root_matrix(self.root)
        except _ElementError as err:
            err.element = self.root
            raise
        initial = {"stroke": "none", "stroke-opacity": "1", "color": "black", "visibility": "visible"}
        self._walk(self.root, _Context(matrix, initial), is_root=True)

    def strokes(self, tolerance: float | None = None) -> SvgStrokes:
        """The strokes found, mapped to mm y-up (each shape by its own transform),
        curves sampled within ``CHORD_ERROR`` x the tolerance (see :func:`read_svg`)."""
        segments, curved, part, tol = _draw(self.parts, np.asarray(self.part_matrix), self.matrices, tolerance)
        if self.flip_about_drawing and len(segments):
            segments[..., 1] -= segments[..., 1].min()
        shape = np.asarray(self.part_shape, dtype=np.int64)[part]
        return SvgStrokes(
            segments,
            np.array(self.shape_assignment, dtype="<U1")[shape],
            np.array(self.shape_angle, dtype=np.float64)[shape],
            dict(self.ignored),
            curved,
            tol,
        )

    def _walk(self, element: ET.Element, context: _Context, *, is_root: bool = False) -> None:
        """Visit ``element`` and what it draws; at the root, the expanded size and depth are checked first.

        :data:`fabkit.limits.SVG_ELEMENTS` bounds the elements walked with every
        ``<use>`` expanded (a doubling chain of 30 uses is 2**30 elements) and
        :data:`fabkit.limits.SVG_DEPTH` the nesting; both are measured before the
        walk (:func:`_expansion`, no recursion) and counted again as it goes.
        """
        if not _in_svg_namespace(element.tag):
            return
        if is_root:
            elements, depth = _expansion(element, self.ids)
            for limit, found in ((limits.SVG_DEPTH, depth), (limits.SVG_ELEMENTS, elements)):
                if found > limit.value:
                    raise _ElementError(limit.message(found))
        self._depth += 1
        self._visited += 1
        try:
            for limit, found in ((limits.SVG_DEPTH, self._depth), (limits.SVG_ELEMENTS, self._visited)):
                if found > limit.value:
                    raise _ElementError(limit.message(found, what=f"{limit.what} (at least)"))
            self._visit(element, context, is_root)
        except _ElementError as err:
            if err.element is None:
                err.element = element
            raise
        except RecursionError:
            if not is_root:
                raise
            raise _ElementError(limits.SVG_DEPTH.message(self._depth, what="SVG element depth")) from None
        finally:
            self._depth -= 1

    def _visit(self, element: ET.Element, context: _Context, is_root: bool) -> None:
        tag = _local(element.tag)
        if tag not in _GROUPS and tag not in _SHAPES and tag != "use":
            return  # defs, symbol, clipPath, text, metadata, ... draw nothing here
        style = self._style(element)
        if style.get("display", "").strip() == "none":
            self.ignored["hidden"] += sum(1 for e in element.iter() if _local(e.tag) in _SHAPES)
            return
        context = self._child_context(element, context, style, is_root)
        if tag in _GROUPS:
            for child in element:
                self._walk(child, context)
        elif tag == "use":
            self._use(element, context)
        else:
            self._shape(element, tag, context)

    def _child_context(
        self, element: ET.Element, parent: _Context, style: dict[str, str], is_root: bool
    ) -> _Context:
        inherited = dict(parent.inherited)
        for prop in _INHERITED:
            value = style.get(prop)
            if value is not None and value.strip() != "inherit":
                inherited[prop] = value.strip()
        opacity = parent.opacity
        if "opacity" in style and style["opacity"].strip() != "inherit":
            opacity *= _fraction(style["opacity"], "opacity", element)
        matrix = parent.matrix
        if element.get("transform") and not is_root:
            matrix = matrix @ parse_transform(element.get("transform", ""))
        if _local(element.tag) == "svg" and not is_root:
            matrix = matrix @ _nested_viewport(element)
        return _Context(matrix, inherited, opacity)

    def _use(self, element: ET.Element, context: _Context) -> None:
        """Walk the element a ``<use>`` references (its children, for a ``<symbol>``), shifted by x, y."""
        href = element.get("href") or element.get("{http://www.w3.org/1999/xlink}href") or ""
        target = self.ids.get(href[1:]) if href.startswith("#") else None
        if target is None:
            raise _ElementError(f"reference {href!r} names no element")
        if href in self._using:
            raise _ElementError(f"reference {href!r} refers to itself")
        x, y = _length(element, "x"), _length(element, "y")
        shifted = _Context(context.matrix @ _translation(x, y), context.inherited, context.opacity)
        self._using.add(href)
        try:
            if _local(target.tag) == "symbol":
                for child in target:
                    self._walk(child, shifted)
            else:
                self._walk(target, shifted)
        finally:
            self._using.discard(href)

    def _shape(self, element: ET.Element, tag: str, context: _Context) -> None:
        props = context.inherited
        if props.get("visibility", "visible") in ("hidden", "collapse"):
            self.ignored["hidden"] += 1
            return
        stroke = props.get("stroke", "none")
        if stroke.lower() == "currentcolor":
            stroke = props.get("color", "black")
        assignment, alpha = _stroke_class(stroke)
        if assignment is None:
            self.ignored[
                "no stroke" if stroke.strip().lower() == "none" else f"stroke {stroke.strip().lower()}"
            ] += 1
            return
        parts = _shape_parts(element, tag)
        if not parts:
            return
        alpha *= context.opacity * _fraction(props.get("stroke-opacity", "1"), "stroke-opacity", element)
        alpha = min(max(alpha, 0.0), 1.0)
        index = self._matrix_index.get(id(context.matrix))
        if index is None:
            index = self._matrix_index[id(context.matrix)] = len(self.matrices)
            self.matrices.append(context.matrix)  # kept alive, so its id stays unique
        self.parts.extend(parts)
        self.part_matrix.extend([index] * len(parts))
        self.part_shape.extend([len(self.shape_assignment)] * len(parts))
        self.shape_assignment.append(assignment)
        self.shape_angle.append({"M": -math.pi * alpha, "V": math.pi * alpha}.get(assignment, 0.0))

    def _style(self, element: ET.Element) -> dict[str, str]:
        """Cascaded values of the properties the reader uses (uninherited)."""
        layers: list[tuple[tuple, str, str]] = []  # (priority, property, value)
        for prop in _STYLE_PROPERTIES:
            if element.get(prop) is not None:
                layers.append(((0,), prop, element.get(prop, "")))
        tag, ident = _local(element.tag), element.get("id")
        classes = frozenset((element.get("class") or "").split())
        for rule in self.rules:
            if rule.matches(tag, ident, classes):
                for prop, (value, important) in rule.declarations.items():
                    layers.append(((3 if important else 1, *rule.specificity, rule.order), prop, value))
        for prop, (value, important) in _parse_declarations(element.get("style") or "").items():
            layers.append(((4 if important else 2,), prop, value))
        layers.sort(key=lambda item: item[0])
        return {prop: value for _, prop, value in layers if prop in _STYLE_PROPERTIES}


def _use_target(element: ET.Element, ids: Mapping[str, ET.Element]) -> ET.Element | None:
    href = element.get("href") or element.get("{http://www.w3.org/1999/xlink}href") or ""
    return ids.get(href[1:]) if href.startswith("#") else None


def _drawn_children(element: ET.Element, ids: Mapping[str, ET.Element]) -> list[ET.Element]:
    """What the walk enters below ``element``: a group's children, a use's target (a symbol's children)."""
    if not _in_svg_namespace(element.tag):
        return []
    tag = _local(element.tag)
    if tag in _GROUPS:
        return list(element)
    if tag == "use":
        target = _use_target(element, ids)
        if target is None:
            return []
        return list(target) if _local(target.tag) == "symbol" else [target]
    return []


def _expansion(root: ET.Element, ids: Mapping[str, ET.Element]) -> tuple[int, int]:
    """(elements, depth) the walk of ``root`` would visit with every ``<use>`` expanded.

    One iterative post-order pass, each element once (a use chain that doubles
    30 times is counted, not expanded); a reference to an element still open
    (a cycle, refused by the walk) counts nothing.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()
    stack: list[tuple[ET.Element, bool]] = [(root, False)]
    while stack:
        element, children_done = stack.pop()
        key = id(element)
        if children_done:
            kids = [id(c) for c in _drawn_children(element, ids)]
            size[key] = 1 + sum(size.get(k, 0) for k in kids)
            depth[key] = 1 + max((depth.get(k, 0) for k in kids), default=0)
            open_.discard(key)
            continue
        if key in size or key in open_:
            continue
        open_.add(key)
        stack.append((element, True))
        stack.extend((c, False) for c in _drawn_children(element, ids) if id(c) not in size and id(c) not in open_)
    return size[id(root)], depth[id(root)]


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _in_svg_namespace(tag: str) -> bool:
    return isinstance(tag, str) and (not tag.startswith("{") or tag.startswith("{" + SVG_NS + "}"))


def _describe(element: ET.Element) -> str:
    """``<path id="p3">``, or the tag with its first geometry attributes."""
    tag = _local(element.tag)
    if element.get("id"):
        return f'<{tag} id="{element.get("id")}">'
    shown = []
    for key in ("x1", "y1", "x2", "y2", "x", "y", "width", "height", "points", "d", "class"):
        if element.get(key) is not None:
            value = element.get(key, "")
            shown.append(f'{key}="{value if len(value) <= 24 else value[:21] + "..."}"')
    return f"<{tag}{''.join(' ' + s for s in shown[:4])}>"


# ------------------------------------------------------------------ colours
def parse_colour(text: str) -> tuple[float, float, float, float] | None:
    """(r, g, b, alpha) in [0, 1] of a CSS colour, or None if not a colour.

    Knows ``#rgb #rgba #rrggbb #rrggbbaa``, ``rgb()``/``rgba()`` with numbers
    or percentages (comma or space separated, ``/ alpha``), ``hsl()``/
    ``hsla()``, ``transparent`` and the CSS colour names.
    """
    s = text.strip().lower()
    if s.startswith("#"):
        digits = s[1:]
        if not re.fullmatch(r"[0-9a-f]+", digits) or len(digits) not in (3, 4, 6, 8):
            return None
        if len(digits) in (3, 4):
            digits = "".join(c * 2 for c in digits)
        values = [int(digits[k : k + 2], 16) / 255.0 for k in range(0, len(digits), 2)]
        return (values[0], values[1], values[2], values[3] if len(values) == 4 else 1.0)
    match = re.fullmatch(r"(rgba?|hsla?)\(\s*([^)]*)\)", s)
    if match:
        parts = [p for p in re.split(r"[\s,/]+", match.group(2).strip()) if p]
        if len(parts) not in (3, 4):
            return None
        try:
            if match.group(1).startswith("rgb"):
                rgb = [_channel(p, 255.0) for p in parts[:3]]
            else:
                hue = float(parts[0].removesuffix("deg"))
                rgb = _hsl_to_rgb(hue, _channel(parts[1], 100.0), _channel(parts[2], 100.0))
            alpha = _channel(parts[3], 1.0) if len(parts) == 4 else 1.0
        except ValueError:
            return None
        r, g, b = (min(max(c, 0.0), 1.0) for c in rgb)
        return (r, g, b, min(max(alpha, 0.0), 1.0))
    if s == "transparent":
        return (0.0, 0.0, 0.0, 0.0)
    hex_code = _BASIC_COLOURS.get(s)
    if hex_code is None and re.fullmatch(r"[a-z]+", s):
        from matplotlib.colors import CSS4_COLORS

        hex_code = CSS4_COLORS.get(s)
    return parse_colour(hex_code) if hex_code else None


def _channel(text: str, full: float) -> float:
    return float(text[:-1]) / 100.0 if text.endswith("%") else float(text) / full


def _hsl_to_rgb(hue: float, saturation: float, lightness: float) -> list[float]:
    c = (1 - abs(2 * lightness - 1)) * saturation
    h = (hue % 360.0) / 60.0
    x = c * (1 - abs(h % 2 - 1))
    r, g, b = [(c, x, 0), (x, c, 0), (0, c, x), (0, x, c), (x, 0, c), (c, 0, x)][int(h) % 6]
    m = lightness - c / 2
    return [r + m, g + m, b + m]


def classify_colour(r: float, g: float, b: float) -> str | None:
    """The assignment of an RGB colour in [0, 1], or None (see the module doc)."""
    high, low = max(r, g, b), min(r, g, b)
    if high <= BLACK_VALUE:
        return "B"
    saturation = (high - low) / high
    if saturation < MIN_SATURATION or high < MIN_VALUE:
        return None
    span = high - low
    if high == r:
        hue = 60.0 * (((g - b) / span) % 6.0)
    elif high == g:
        hue = 60.0 * ((b - r) / span + 2.0)
    else:
        hue = 60.0 * ((r - g) / span + 4.0)
    for letter, (reference, tolerance) in REFERENCE_HUES.items():
        if abs((hue - reference + 180.0) % 360.0 - 180.0) < tolerance:
            return letter
    return None


def stroke_assignment(stroke: str) -> str | None:
    """The assignment of a stroke value (``"#E6332A"`` -> ``"M"``), or None."""
    return _stroke_class(stroke)[0]


@lru_cache(maxsize=256)
def _stroke_class(stroke: str) -> tuple[str | None, float]:
    """Assignment and colour alpha of a stroke value."""
    value = stroke.strip()
    if value.lower().startswith("url("):  # a paint server, possibly with a fallback colour
        value = value[value.find(")") + 1 :].strip()
    colour = parse_colour(value) if value else None
    if colour is None or colour[3] == 0.0 and value.lower() == "transparent":
        return None, 0.0
    return classify_colour(*colour[:3]), colour[3]


def _fraction(text: str, what: str, element: ET.Element) -> float:
    """An opacity value (number or percentage), clipped to [0, 1]."""
    s = text.strip()
    try:
        value = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        raise _ElementError(f"bad {what} {text!r}") from None
    if not math.isfinite(value):
        raise _ElementError(f"bad {what} {text!r}")
    return min(max(value, 0.0), 1.0)


# ----------------------------------------------------------------------- CSS
@dataclass(frozen=True)
class _Rule:
    tag: str | None
    ident: str | None
    classes: frozenset[str]
    declarations: Mapping[str, tuple[str, bool]]
    order: int

    @property
    def specificity(self) -> tuple[int, int, int]:
        return (int(self.ident is not None), len(self.classes), int(self.tag is not None))

    def matches(self, tag: str, ident: str | None, classes: frozenset[str]) -> bool:
        return (
            (self.tag is None or self.tag == tag)
            and (self.ident is None or self.ident == ident)
            and self.classes <= classes
        )


_SIMPLE_SELECTOR = re.compile(r"(\*|[A-Za-z][\w-]*)?((?:[.#][\w-]+)*)")


def _parse_css(text: str) -> list[_Rule]:
    """Rules of simple selectors (``tag``, ``.class``, ``#id``, ``*`` and their
    compounds), several per rule; other selectors and at-rules are skipped."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = text.replace("<![CDATA[", "").replace("]]>", "")
    rules: list[_Rule] = []
    for selectors, body in re.findall(r"([^{}]+)\{([^{}]*)\}", text):
        declarations = _parse_declarations(body)
        for selector in selectors.split(","):
            selector = selector.strip()
            match = _SIMPLE_SELECTOR.fullmatch(selector)
            if not selector or selector.startswith("@") or not match:
                continue
            tag = match.group(1) if match.group(1) not in (None, "*") else None
            parts = re.findall(r"([.#])([\w-]+)", match.group(2))
            ids = [name for kind, name in parts if kind == "#"]
            if len(set(ids)) > 1:
                continue
            classes = frozenset(name for kind, name in parts if kind == ".")
            rules.append(_Rule(tag, ids[0] if ids else None, classes, declarations, len(rules)))
    return rules


def _parse_declarations(text: str) -> dict[str, tuple[str, bool]]:
    """``"stroke:#f00; stroke-opacity:.5 !important"`` -> {property: (value, important)}."""
    out: dict[str, tuple[str, bool]] = {}
    for item in text.split(";"):
        if ":" not in item:
            continue
        prop, value = item.split(":", 1)
        value = value.strip()
        important = value.lower().endswith("!important")
        if important:
            value = value[: -len("!important")].strip()
        out[prop.strip().lower()] = (value, important)
    return out


# ----------------------------------------------------------------- geometry
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_SEPARATORS = re.compile(r"[\s,]*")
_LENGTH = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z%]*)\s*")


def _length(element: ET.Element, name: str, default: float = 0.0) -> float:
    """A length attribute in user units (px-based units converted, no %)."""
    text = element.get(name)
    if text is None:
        return default
    match = _LENGTH.fullmatch(text)
    unit = match.group(2).lower() if match else ""
    if not match or unit not in PX_PER_UNIT:
        raise _ElementError(f"bad {name} {text!r}")
    return float(match.group(1)) * PX_PER_UNIT[unit]


def _numbers(text: str, what: str) -> list[float]:
    """Numbers separated by whitespace and/or commas."""
    values, pos = [], 0
    pos = _SEPARATORS.match(text, pos).end()  # type: ignore[union-attr]
    while pos < len(text):
        match = _NUMBER.match(text, pos)
        if not match:
            raise _ElementError(f"bad {what} at {text[pos : pos + 20].strip()!r}")
        values.append(float(match.group()))
        pos = _SEPARATORS.match(text, match.end()).end()  # type: ignore[union-attr]
    return values


_Part = tuple[str, NDArray[np.float64]]
"""Geometry of a shape in its user units: ``("lines", (n, 2, 2))``, ``("bezier",
(K, 2))`` control points (K = 3, 4), ``("arc", (9,))`` an SVG endpoint arc
``x0 y0 x1 y1 rx ry rotation large sweep`` or ``("ellipse", (4,))`` a whole
axis-aligned ellipse ``cx cy rx ry``."""


def _lines(points: NDArray[np.float64]) -> list[_Part]:
    """The polyline through points (n, 2) as one part (none for fewer than 2)."""
    if len(points) < 2:
        return []
    return [("lines", np.stack([points[:-1], points[1:]], axis=1))]


def _shape_parts(element: ET.Element, tag: str) -> list[_Part]:
    """Geometry of a basic shape or path, in its own user units."""
    if tag == "line":
        p = [_length(element, k) for k in ("x1", "y1", "x2", "y2")]
        return [("lines", np.array(p, dtype=np.float64).reshape(1, 2, 2))]
    if tag in ("polyline", "polygon"):
        values = _numbers(element.get("points", ""), "points")
        if len(values) % 2:
            raise _ElementError(f"points has an odd number of coordinates ({len(values)})")
        points = np.array(values, dtype=np.float64).reshape(-1, 2)
        if tag == "polygon" and len(points) > 1:
            points = np.vstack([points, points[:1]])
        return _lines(points)
    if tag == "rect":
        return _rect_parts(element)
    if tag == "path":
        return path_parts(element.get("d", ""))
    cx, cy = _length(element, "cx"), _length(element, "cy")
    if tag == "circle":
        rx = ry = _length(element, "r")
        if rx < 0:
            raise _ElementError(f"negative radius r ({rx:g})")
    else:
        rx, ry = _radii(element)
    if rx <= 0 or ry <= 0:
        return []  # SVG: a zero radius disables rendering
    return [("ellipse", np.array([cx, cy, rx, ry], dtype=np.float64))]


def _radii(element: ET.Element) -> tuple[float, float]:
    """``rx``, ``ry`` of an ellipse or rect: one missing (or ``auto``) takes the
    other's value; negative values are errors."""
    given = {k: element.get(k) for k in ("rx", "ry")}
    auto = {k: v is None or v.strip() == "auto" for k, v in given.items()}
    values = {k: 0.0 if auto[k] else _length(element, k) for k in given}
    for k, v in values.items():
        if v < 0:
            raise _ElementError(f"negative {k} ({v:g})")
    rx = values["ry"] if auto["rx"] else values["rx"]
    ry = values["rx"] if auto["ry"] else values["ry"]
    return rx, ry


def _rect_parts(element: ET.Element) -> list[_Part]:
    """A rect's four sides, with quarter-ellipse corners when rounded."""
    x, y, w, h = (_length(element, k) for k in ("x", "y", "width", "height"))
    if w < 0 or h < 0:
        raise _ElementError(f"negative width or height ({w:g} x {h:g})")
    if w == 0 or h == 0:
        return []
    rx, ry = _radii(element)
    rx, ry = min(rx, w / 2), min(ry, h / 2)
    if rx == 0 or ry == 0:
        corners = np.array([(x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y)], dtype=np.float64)
        return _lines(corners)
    # clockwise on screen from the top side: side, corner, side, corner ...
    ends = [
        ((x + rx, y), (x + w - rx, y)),
        ((x + w, y + ry), (x + w, y + h - ry)),
        ((x + w - rx, y + h), (x + rx, y + h)),
        ((x, y + h - ry), (x, y + ry)),
    ]
    parts: list[_Part] = []
    for k, (a, b) in enumerate(ends):
        if a != b:
            parts.append(("lines", np.array([[a, b]], dtype=np.float64)))
        c = ends[(k + 1) % 4][0]
        parts.append(("arc", np.array([*b, *c, rx, ry, 0.0, 0.0, 1.0], dtype=np.float64)))
    return parts


_ARITY = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}
_FLAG = re.compile(r"[01]")


def parse_path_data(d: str) -> list[tuple[str, list[float]]]:
    """SVG path data as ``(command, arguments)`` in order, implicit repeats
    made explicit (after ``M``/``m`` they are ``L``/``l``).

    Raises FileFormatError (``bad path data at '...'``) quoting the command
    where parsing failed.
    """
    commands: list[tuple[str, list[float]]] = []
    pos = _SEPARATORS.match(d, 0).end()  # type: ignore[union-attr]
    while pos < len(d):
        letter = d[pos]
        if letter.upper() not in _ARITY or (not commands and letter not in "Mm"):
            raise _ElementError(
                f"bad path data at {_snippet(d, pos)!r}" + ("" if commands else " (must start with M)")
            )
        command_pos, pos = pos, pos + 1
        arity = _ARITY[letter.upper()]
        if arity == 0:
            commands.append((letter, []))
            pos = _SEPARATORS.match(d, pos).end()  # type: ignore[union-attr]
            continue
        groups = 0
        while True:
            group_pos = pos = _SEPARATORS.match(d, pos).end()  # type: ignore[union-attr]
            if pos >= len(d) or d[pos].isalpha() and d[pos] not in "eE":
                break
            args = []
            for k in range(arity):
                pos = _SEPARATORS.match(d, pos).end()  # type: ignore[union-attr]
                match = (_FLAG if letter in "Aa" and k in (3, 4) else _NUMBER).match(d, pos)
                if not match:
                    raise _ElementError(
                        f"bad path data at {_snippet(d, command_pos if groups == 0 else group_pos)!r}"
                    )
                args.append(float(match.group()))
                pos = match.end()
            commands.append((letter, args))
            groups += 1
            letter = {"M": "L", "m": "l"}.get(letter, letter)
        if groups == 0:
            raise _ElementError(f"bad path data at {_snippet(d, command_pos)!r} (no coordinates)")
    return commands


def _snippet(d: str, pos: int) -> str:
    text = d[pos : pos + 24]
    return (text if len(d) <= pos + 24 else text + "...").strip()


def path_parts(d: str) -> list[_Part]:
    """Geometry of SVG path data in its user units (see ``_Part``), in order.

    Arcs of radius 0 are lines; other ``C S Q T A`` segments are ``bezier``
    and ``arc`` parts (a Bezier whose control points lie on its chord samples
    to that one chord).
    """
    parts: list[_Part] = []
    run: list[tuple[tuple[float, float], tuple[float, float]]] = []  # straight segments not yet emitted

    def flush() -> None:
        if not run:
            return
        segments = np.array(run, dtype=np.float64).reshape(-1, 2, 2)
        segments = segments[np.any(segments[:, 0] != segments[:, 1], axis=1)]  # zero-length pieces go
        if len(segments):
            parts.append(("lines", segments))
        run.clear()

    current = start = (0.0, 0.0)
    previous_control: tuple[float, float] | None = None  # for S and T
    previous_letter = ""
    for letter, a in parse_path_data(d):
        upper, relative = letter.upper(), letter.islower()
        ox, oy = current if relative else (0.0, 0.0)
        pts = [(ox + a[k], oy + a[k + 1]) for k in range(0, len(a) - 1, 2)] if upper not in "HVA" else []
        control = None
        if upper == "M":
            current = start = pts[0]
        elif upper == "Z":
            run.append((current, start))
            current = start
        elif upper in "LHV":
            if upper == "L":
                end = pts[0]
            elif upper == "H":
                end = (ox + a[0], current[1])
            else:
                end = (current[0], oy + a[0])
            run.append((current, end))
            current = end
        elif upper == "A":
            end = (ox + a[5], oy + a[6])
            if end != current:
                if a[0] == 0.0 or a[1] == 0.0:
                    run.append((current, end))
                else:
                    flush()
                    parts.append(("arc", np.array([*current, *end, *a[:5]], dtype=np.float64)))
            current = end
        else:  # C S Q T
            if upper in "ST":
                smooth = previous_letter != "" and previous_letter in ("CS" if upper == "S" else "QT")
                mirror = previous_control if smooth else None
                reflected = (
                    current if mirror is None else (2 * current[0] - mirror[0], 2 * current[1] - mirror[1])
                )
                controls, end = ([reflected, pts[0]] if upper == "S" else [reflected]), pts[-1]
            else:
                controls, end = pts[:-1], pts[-1]
            if current == end and all(c == end for c in controls):
                pass  # a curve of zero length
            else:
                flush()
                parts.append(("bezier", np.array([current, *controls, end], dtype=np.float64)))
            control, current = controls[-1], end
        previous_control, previous_letter = control, upper if control is not None else ""
    flush()
    return parts


def path_segments(d: str, *, tolerance: float | None = None) -> NDArray[np.float64]:
    """Line segments (n, 2, 2) of SVG path data, in its user units.

    Straight curves (control points on the chord, arcs of radius 0) are single
    lines; other curves are chains of chords within ``CHORD_ERROR`` x
    ``tolerance`` of them (default tolerance: :func:`fabkit.planar.default_tolerance`
    of the path's points and control points). Zero-length pieces are dropped.
    """
    segments, _, _, _ = _draw(path_parts(d), None, [np.eye(3)], tolerance)
    return segments[np.any(segments[:, 0] != segments[:, 1], axis=1)]


def _draw(
    parts: list[_Part],
    part_matrix: NDArray[np.int64] | None,
    matrices: list[NDArray[np.float64]],
    tolerance: float | None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64], float]:
    """Parts (in their user units) mapped by their matrices to mm and sampled.

    Args:
        parts: the geometry, in drawing order.
        part_matrix: (len(parts),) index into ``matrices`` (3, 3) of each part
            (None: all the first).
        tolerance: the drawing tolerance, or None for the default of the
            mapped points and control points.

    Returns:
        segments (S, 2, 2) in order, whether each is a chord of a curve (S,),
        the part of each (S,), and the tolerance used. A curve becomes the
        chords of :func:`fabkit.curves.sample_beziers` / ``sample_arcs`` with
        chord error ``CHORD_ERROR x tolerance``; it counts as curved when that
        takes two chords or more.
    """
    n_parts = len(parts)
    which = np.zeros(n_parts, dtype=np.int64) if part_matrix is None else np.asarray(part_matrix, np.int64)
    mats = np.asarray(matrices, dtype=np.float64).reshape(-1, 3, 3)
    kinds = [kind for kind, _ in parts]
    lines = [k for k in range(n_parts) if kinds[k] == "lines"]
    beziers = {size: [k for k in range(n_parts) if kinds[k] == "bezier" and len(parts[k][1]) == size] for size in (3, 4)}
    svg_arcs = [k for k in range(n_parts) if kinds[k] == "arc"]
    ellipses = [k for k in range(n_parts) if kinds[k] == "ellipse"]
    arcs_order = svg_arcs + ellipses
    local_arcs = _local_arcs([parts[k][1] for k in svg_arcs], [parts[k][1] for k in ellipses])

    # every point that is an end point goes through one transform, so ends that meet stay equal
    line_points = [parts[k][1].reshape(-1, 2) for k in lines]
    control_points = {size: [parts[k][1] for k in ks] for size, ks in beziers.items()}
    blocks = [
        (line_points, [which[k] for k in lines]),
        *((control_points[size], [which[k] for k in beziers[size]]) for size in (3, 4)),
    ]
    point_sets = [np.concatenate(pts) if pts else np.zeros((0, 2)) for pts, _ in blocks]
    point_matrix = [
        np.repeat(np.asarray(ms, dtype=np.int64), [len(p) for p in pts]) if pts else np.zeros(0, np.int64)
        for pts, ms in blocks
    ]
    arc_matrix = which[arcs_order] if arcs_order else np.zeros(0, np.int64)
    arc_points = [local_arcs.centre, local_arcs.start_point, local_arcs.end_point]
    everything = np.concatenate([*point_sets, *arc_points])
    every_matrix = np.concatenate([*point_matrix, arc_matrix, arc_matrix, arc_matrix])
    mapped = _apply(mats, every_matrix, everything)
    cut = np.cumsum([len(p) for p in point_sets] + [len(arc_matrix)] * 3)[:-1]
    line_mm, quad_mm, cubic_mm, centre, start_point, end_point = np.split(mapped, cut)
    lin = mats[arc_matrix, :2, :2]
    arcs = EllipseArcs(
        centre,
        np.einsum("nij,nj->ni", lin, local_arcs.u),
        np.einsum("nij,nj->ni", lin, local_arcs.v),
        local_arcs.start,
        local_arcs.sweep,
        start_point,
        end_point,
    )
    quad_mm, cubic_mm = quad_mm.reshape(-1, 3, 2), cubic_mm.reshape(-1, 4, 2)

    if tolerance is None:
        legs = [np.stack([c[:, :-1], c[:, 1:]], axis=2).reshape(-1, 2, 2) for c in (quad_mm, cubic_mm)]
        tol = default_tolerance(np.concatenate([line_mm.reshape(-1, 2, 2), *legs, arc_polygons(arcs)]))
    else:
        tol = float(tolerance)
    chains: dict[int, tuple[Chains, int]] = {}  # part -> (its family's chains, index in the family)
    if len(quad_mm) or len(cubic_mm) or len(arcs):
        error = CHORD_ERROR * tol
        for family, ks in ((sample_beziers(quad_mm, error), beziers[3]), (sample_beziers(cubic_mm, error), beziers[4])):
            chains.update({k: (family, i) for i, k in enumerate(ks)})
        sampled = sample_arcs(arcs, error)
        chains.update({k: (sampled, i) for i, k in enumerate(arcs_order)})

    line_cut = np.cumsum([len(p) // 2 for p in line_points])
    line_segments = np.split(line_mm.reshape(-1, 2, 2), line_cut[:-1]) if lines else []
    line_of = {k: line_segments[i] for i, k in enumerate(lines)}
    out: list[NDArray[np.float64]] = []
    flags: list[NDArray[np.bool_]] = []
    for k in range(n_parts):
        if k in line_of:
            piece = line_of[k]
            flags.append(np.zeros(len(piece), dtype=bool))
        else:
            family, i = chains[k]
            chain = family.chain(i)
            piece = np.stack([chain[:-1], chain[1:]], axis=1)
            flags.append(np.full(len(piece), len(piece) >= 2))
        out.append(piece)
    if not out:
        return np.zeros((0, 2, 2)), np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64), tol
    counts = [len(p) for p in out]
    return np.concatenate(out), np.concatenate(flags), np.repeat(np.arange(n_parts), counts), tol


def _apply(mats: NDArray[np.float64], which: NDArray[np.int64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (n, 2) each mapped by its affine matrix ``mats[which]`` (3, 3)."""
    m = mats[which]
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([m[:, 0, 0] * x + m[:, 0, 1] * y + m[:, 0, 2], m[:, 1, 0] * x + m[:, 1, 1] * y + m[:, 1, 2]])


def _local_arcs(svg_arcs: list[NDArray[np.float64]], ellipses: list[NDArray[np.float64]]) -> EllipseArcs:
    """SVG endpoint arcs (9,) then whole ellipses (4,) in centre form, user units,
    each with its exact end points (a whole ellipse starts and ends at angle 0)."""
    a = np.asarray(svg_arcs, dtype=np.float64).reshape(-1, 9)
    arcs = svg_arc_to_centre(a[:, 0:2], a[:, 2:4], a[:, 4], a[:, 5], a[:, 6], a[:, 7] != 0, a[:, 8] != 0)
    e = np.asarray(ellipses, dtype=np.float64).reshape(-1, 4)
    zeros = np.zeros(len(e))
    rim = np.column_stack([e[:, 0] + e[:, 2], e[:, 1]])
    cat = lambda *xs: np.concatenate(xs)  # noqa: E731
    return EllipseArcs(
        cat(arcs.centre, e[:, :2]),
        cat(arcs.u, np.column_stack([e[:, 2], zeros])),
        cat(arcs.v, np.column_stack([zeros, e[:, 3]])),
        cat(arcs.start, zeros),
        cat(arcs.sweep, zeros + 2 * np.pi),
        cat(arcs.start_point, rim),  # type: ignore[arg-type]
        cat(arcs.end_point, rim),  # type: ignore[arg-type]
    )


def _command_text(letter: str, args: list[float]) -> str:
    return f"{letter} " + " ".join(f"{v:g}" for v in args)


# ---------------------------------------------------------------- transforms
_TRANSFORM = re.compile(r"\s*(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^()]*)\)[\s,]*")
_TRANSFORM_ARITY = {
    "matrix": (6,),
    "translate": (1, 2),
    "scale": (1, 2),
    "rotate": (1, 3),
    "skewX": (1,),
    "skewY": (1,),
}


def parse_transform(text: str) -> NDArray[np.float64]:
    """The (3, 3) matrix of an SVG transform list (applied right to left).

    Raises FileFormatError on anything but ``matrix translate scale rotate
    skewX skewY`` with their numbers of arguments."""
    matrix = np.eye(3)
    pos = 0
    text = text.strip()
    while pos < len(text):
        match = _TRANSFORM.match(text, pos)
        if not match:
            raise _ElementError(f"bad transform at {text[pos : pos + 24].strip()!r}")
        name, args = match.group(1), _numbers(match.group(2), f"{match.group(1)}() arguments")
        if len(args) not in _TRANSFORM_ARITY[name]:
            raise _ElementError(
                f"{name}() takes {' or '.join(map(str, _TRANSFORM_ARITY[name]))} numbers, got {len(args)}"
            )
        matrix = matrix @ _transform_matrix(name, args)
        pos = match.end()
    return matrix


def _transform_matrix(name: str, args: list[float]) -> NDArray[np.float64]:
    if name == "matrix":
        a, b, c, d, e, f = args
        return np.array([[a, c, e], [b, d, f], [0, 0, 1]], dtype=np.float64)
    if name == "translate":
        return _translation(args[0], args[1] if len(args) > 1 else 0.0)
    if name == "scale":
        sx = args[0]
        return np.diag([sx, args[1] if len(args) > 1 else sx, 1.0])
    if name == "rotate":
        angle = math.radians(args[0])
        c, s = math.cos(angle), math.sin(angle)
        rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        if len(args) == 3:
            return _translation(args[1], args[2]) @ rotation @ _translation(-args[1], -args[2])
        return rotation
    shear = math.tan(math.radians(args[0]))
    return (
        np.array([[1, shear, 0], [0, 1, 0], [0, 0, 1]])
        if name == "skewX"
        else np.array([[1, 0, 0], [shear, 1, 0], [0, 0, 1]])
    )


def _translation(x: float, y: float) -> NDArray[np.float64]:
    return np.array([[1.0, 0.0, x], [0.0, 1.0, y], [0.0, 0.0, 1.0]])


# ------------------------------------------------------------------ viewport
def _length_mm(element: ET.Element, name: str) -> float | None:
    """A width or height in mm; None when absent or a percentage."""
    text = element.get(name)
    if text is None or text.strip().endswith("%") or text.strip() in ("", "auto"):
        return None
    match = _LENGTH.fullmatch(text)
    unit = match.group(2).lower() if match else ""
    if not match or unit not in MM_PER_UNIT or float(match.group(1)) <= 0:
        raise _ElementError(f"bad {name} {text!r} (a positive length in mm, cm, in, pt, pc or px)")
    return float(match.group(1)) * MM_PER_UNIT[unit]


def _view_box(element: ET.Element) -> tuple[float, float, float, float] | None:
    text = element.get("viewBox")
    if text is None:
        return None
    values = _numbers(text, "viewBox")
    if len(values) != 4 or values[2] <= 0 or values[3] <= 0:
        raise _ElementError(f"bad viewBox {text!r} (x y width height, width and height > 0)")
    return values[0], values[1], values[2], values[3]


def _fit(
    element: ET.Element, box: tuple[float, float, float, float], width: float, height: float
) -> NDArray[np.float64]:
    """viewBox to viewport (3, 3), y-down, per ``preserveAspectRatio``."""
    vx, vy, vw, vh = box
    sx, sy = width / vw, height / vh
    words = (element.get("preserveAspectRatio") or "xMidYMid meet").split()
    align = words[0] if words else "xMidYMid"
    if align != "none":
        match = re.fullmatch(r"x(Min|Mid|Max)Y(Min|Mid|Max)", align)
        if not match:
            raise _ElementError(f"bad preserveAspectRatio {element.get('preserveAspectRatio')!r}")
        sx = sy = max(sx, sy) if len(words) > 1 and words[1] == "slice" else min(sx, sy)
        share = {"Min": 0.0, "Mid": 0.5, "Max": 1.0}
        tx, ty = share[match.group(1)] * (width - vw * sx), share[match.group(2)] * (height - vh * sy)
    else:
        tx = ty = 0.0
    return np.array([[sx, 0.0, tx - sx * vx], [0.0, sy, ty - sy * vy], [0.0, 0.0, 1.0]])


def _root_matrix(root: ET.Element) -> tuple[NDArray[np.float64], bool]:
    """Root user units to mm y-up (3, 3), and whether y=0 must be put at the
    bottom of the drawing afterwards (no viewport height known)."""
    box = _view_box(root)
    width, height = _length_mm(root, "width"), _length_mm(root, "height")
    px = MM_PER_UNIT["px"]
    if box is not None:
        if width is None and height is None:
            width, height = box[2] * px, box[3] * px
        elif width is None:
            width = height * box[2] / box[3]  # type: ignore[operator]
        elif height is None:
            height = width * box[3] / box[2]
        to_viewport = _fit(root, box, width, height)  # type: ignore[arg-type]
    else:
        to_viewport = np.diag([px, px, 1.0])
    if root.get("transform"):  # SVG 2 allows a transform on the root
        to_viewport = to_viewport @ parse_transform(root.get("transform", ""))
    ox, oy = _origin(root)
    flip = np.array([[1.0, 0.0, ox], [0.0, -1.0, (height or 0.0) + oy], [0.0, 0.0, 1.0]])
    return flip @ to_viewport, height is None


def _origin(root: ET.Element) -> tuple[float, float]:
    text = root.get("data-fabkit-origin")
    if text is None:
        return 0.0, 0.0
    values = _numbers(text, "data-fabkit-origin")
    if len(values) != 2:
        raise _ElementError(f"bad data-fabkit-origin {text!r} (x y in mm)")
    return values[0], values[1]


def _nested_viewport(element: ET.Element) -> NDArray[np.float64]:
    """A nested <svg>: its x, y offset and viewBox fit, in the parent's units."""
    x, y = _length(element, "x"), _length(element, "y")
    box = _view_box(element)
    if box is None:
        return _translation(x, y)
    width, height = _length(element, "width", box[2]), _length(element, "height", box[3])
    return _translation(x, y) @ _fit(element, box, width, height)


# ====================================================================== writing
def write_svg(
    cp: CreasePattern, path: PathLike, *, stroke_width: float | None = None, margin: float | None = None
) -> Path:
    """Write ``cp`` as an Origami Simulator SVG: one ``<line>`` per edge.

    Edges keep their order. The document is sized in millimetres (``width``,
    ``height``) with a ``viewBox`` in the pattern's own units (``frame_unit``
    mm, cm, m, in, pt, um, nm are converted; others are taken as mm), y down,
    and ``data-fabkit-origin`` so that :func:`read_svg` gives the same
    coordinates back. Creases carry ``stroke-opacity = |fold angle| / 180``.
    ``stroke_width`` and ``margin`` are in pattern units (default 1/500 and
    1/100 of the larger side). Written to a temporary file, then renamed.

    Raises:
        InputError: edges the convention cannot hold: ``J`` assignments, a
            mountain with a positive or a valley with a negative fold angle,
            or another assignment with a nonzero fold angle.
    """
    _check_writable(cp)
    coords = cp.vertices_coords
    low, high = coords.min(axis=0), coords.max(axis=0)
    size = np.where(high - low > 0, high - low, 1.0)
    stroke = float(stroke_width) if stroke_width is not None else float(size.max()) / 500.0
    pad = float(margin) if margin is not None else float(size.max()) / 100.0
    box_w, box_h = float(size[0] + 2 * pad), float(size[1] + 2 * pad)
    unit_mm = FRAME_UNIT_MM.get(cp.frame_unit, 1.0)
    x = coords[:, 0] - low[0] + pad
    y = high[1] - coords[:, 1] + pad
    origin = (float(unit_mm * (low[0] - pad)), float(unit_mm * (high[1] + pad - box_h)))
    lines = []
    for (u, v), letter, angle in zip(cp.edges_vertices, cp.edges_assignment, cp.edges_foldAngle):
        opacity = f' stroke-opacity="{abs(float(angle)) / math.pi!r}"' if letter in "MV" else ""
        lines.append(
            f'  <line x1="{float(x[u])!r}" y1="{float(y[u])!r}" x2="{float(x[v])!r}" y2="{float(y[v])!r}" '
            f'stroke="{STROKE_COLOURS[str(letter)]}"{opacity}/>'
        )
    document = "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            "<!-- crease pattern written by fabkit; Origami Simulator colours: red mountain, blue valley,"
            " black boundary, yellow facet, magenta undriven, green cut;"
            " stroke-opacity = fold angle / 180 -->",
            f'<svg xmlns="{SVG_NS}" version="1.1" '
            f'width="{unit_mm * box_w!r}mm" height="{unit_mm * box_h!r}mm" '
            f'viewBox="0 0 {box_w!r} {box_h!r}" data-fabkit-origin="{origin[0]!r} {origin[1]!r}" '
            f'fill="none" stroke-width="{stroke!r}" stroke-linecap="round">',
            *lines,
            "</svg>",
            "",
        ]
    )
    with atomic_open(path, "w", encoding="utf-8") as handle:
        handle.write(document)
    return Path(path)


def _check_writable(cp: CreasePattern) -> None:
    a, angle = cp.edges_assignment, cp.edges_foldAngle
    eps = 1e-12
    problems = [
        (a == "J", "are joins (J), which the SVG convention has no colour for"),
        ((a == "M") & (angle > eps), "are mountains with a positive (valley) fold angle"),
        ((a == "V") & (angle < -eps), "are valleys with a negative (mountain) fold angle"),
        (~np.isin(a, ["M", "V"]) & (np.abs(angle) > eps), "are not M or V but have a nonzero fold angle"),
    ]
    for mask, what in problems:
        bad = np.flatnonzero(mask)
        if len(bad):
            raise InputError(f"cannot write SVG: edges {index_list(bad)} {what}")

"""ORIPA crease patterns: ``.cp`` in and out, ``.opx`` in.

ORIPA (https://github.com/oripa/oripa) stores a pattern as a list of line
segments, each with a line type. Two formats:

- ``.cp``: plain text, one line per segment, ``type x0 y0 x1 y1`` separated by
  blanks (ORIPA's own writer: ``Double.toString`` coordinates, ``\\n``).
- ``.opx``: XML written by ``java.beans.XMLEncoder``: an ``oripa.DataSet``
  whose ``lines`` array holds ``oripa.OriLineProxy`` objects with properties
  ``x0 y0 x1 y1`` (``<double>``) and ``type`` (``<int>``). XMLEncoder leaves
  out every property equal to its default, so a missing coordinate is 0.0 and
  a missing type is 0 (auxiliary); the array sits in ``<void
  property="lines">`` (older files) or in ``<void method="getField">`` /
  ``<void method="set">`` (newer ones); both are read.

Line types (``oripa.value.OriLine.Type``), as fabkit reads and writes them:

====  ==============  =====================================================
type  ORIPA           FOLD
====  ==============  =====================================================
0     AUX             not a crease: skipped, counted in one
                      :class:`AuxiliaryLinesWarning`
1     CUT             ``B``, the paper's edge; a cut line with paper on
                      both sides (a slit inside the sheet) becomes ``C``
2     MOUNTAIN        ``M`` (fold angle -180 deg)
3     VALLEY          ``V`` (+180 deg)
4     UNASSIGNED      ``U`` (recent ORIPA; earlier versions had CUT_MODEL
                      at 4, a line of the folded-model view that never
                      reached a file)
9     CUT_MODEL       the folded-model view's scissors line, not part of the
                      pattern: skipped and counted like auxiliary lines
====  ==============  =====================================================

Any other type is an error. :func:`write_cp` maps back ``B -> 1``,
``C -> 1`` (ORIPA's cut line; inside the sheet it reads back as ``C``),
``M -> 2``, ``V -> 3``, ``U -> 4`` (ORIPA's own number for an unassigned
line; ORIPA's ``.cp`` loader shows it as an auxiliary line) and ``F``,
``J -> 0`` (auxiliary: ORIPA maps FOLD's ``F`` to its auxiliary type, and a
join is not a fold either). ORIPA has no fold angles, so targets other than
+-180 deg for M/V (or nonzero for the rest) are lost; :func:`write_cp` says
so in one :class:`LossyWriteWarning`, as it does for F/J edges, which a read
skips.

Units and axes: ORIPA's coordinates have no unit; fabkit reads them as
millimetres (``frame_unit="mm"``). ORIPA's usual sheet is a 400-unit square
centred on the origin, so a pattern drawn in ORIPA comes in as a 400 mm
square around (0, 0); nothing is moved or scaled. ORIPA draws with Java2D's
screen axes, y pointing down (its editor's view transform, ``PainterScreen``
and ``AffineCamera``, is a translation and a uniform positive scale, no
flip), while fabkit is y-up; so y is negated on reading and on writing: the
pattern comes in as the designer saw it on screen, not mirrored (a mirrored
pattern would fold to the mirror image). :func:`write_cp` does not recentre
a pattern (recent ORIPA centres its view on the paper it finds). A pattern
in another ``frame_unit`` is written in millimetres (``cm in pt m um nm``
converted; a unitless pattern is written as it is).

Reading builds the pattern with
:func:`fabkit.planar.crease_pattern_from_strokes` (snapping, splitting at
crossings, merging lines drawn twice; ``tolerance`` in mm). Bad files raise
:class:`~fabkit.errors.FileFormatError` naming the file and the line (the
text line of a ``.cp``, the XML line and array index of an ``.opx``).
XML with a DOCTYPE or entity declaration is refused before anything is
expanded.
"""

from __future__ import annotations

import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from typing import Union
from xml.parsers import expat

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import FileFormatError
from fabkit.io.atomic import atomic_open
from fabkit.model import CreasePattern
from fabkit.planar import crease_pattern_from_strokes

PathLike = Union[str, os.PathLike]

LINE_TYPES = {1: "B", 2: "M", 3: "V", 4: "U"}
"""ORIPA line type -> FOLD letter, for the lines that become edges."""

SKIPPED_TYPES = {0: "auxiliary", 9: "cut-model"}
"""ORIPA line types that are not part of the crease pattern (skipped, counted)."""

WRITE_TYPES = {"B": 1, "C": 1, "M": 2, "V": 3, "U": 4, "F": 0, "J": 0}
"""FOLD letter -> ORIPA line type written by :func:`write_cp`."""

MM_PER_FRAME_UNIT = {
    "mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "pt": 25.4 / 72.0, "um": 1e-3, "nm": 1e-6,
}  # fmt: skip
"""Millimetres per FOLD ``frame_unit``; other units are written unscaled."""

ANGLE_AGREEMENT = 1e-9
"""Fold angles (radians) within this of ORIPA's implied +-pi / 0 are not reported lost."""

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_PROXY = "OriLineProxy"
_PROPERTIES = ("x0", "y0", "x1", "y1", "type")
_NUMERIC_TAGS = {"double", "float", "int", "long", "short"}


class AuxiliaryLinesWarning(UserWarning):
    """An ORIPA file held auxiliary (or cut-model) lines; they were skipped."""


class LossyWriteWarning(UserWarning):
    """:func:`write_cp` wrote something ORIPA cannot represent exactly."""


@dataclass(frozen=True)
class OripaLines:
    """The lines of an ORIPA file, before planarization.

    Attributes:
        segments: (S, 2, 2) float, millimetres, fabkit's y-up frame (ORIPA's y negated).
        types: (S,) int, ORIPA line types (every line of the file, skipped ones included).
        where: (S,) str, where each line is in the file (``"line 3"``,
            ``"line 3 (lines[2])"``), for messages.
    """

    segments: NDArray[np.float64]
    types: NDArray[np.int64]
    where: tuple[str, ...]


# ====================================================================== reading
def read_oripa(path: PathLike, *, tolerance: float | None = None) -> CreasePattern:
    """Read an ORIPA ``.cp`` or ``.opx`` file as a crease pattern (mm, y-up).

    The format is told by the content (XML or text), whatever the suffix.
    Auxiliary lines are skipped and counted in one :class:`AuxiliaryLinesWarning`.

    Args:
        path: the file.
        tolerance: the drawing tolerance in mm, passed to
            :func:`fabkit.planar.crease_pattern_from_strokes` (default: its
            relative default).

    Raises:
        InputError: no such file, or it cannot be read.
        FileFormatError: a line with the wrong number of fields, a
            non-numeric or non-finite field, an unknown line type, malformed
            or unsafe XML, an empty file, a file without creases; the message
            names the file and the line.
        InvalidPattern: lines that overlap with conflicting assignments,
            faces that are not the arrangement's faces (from the planarizer).
    """
    name = os.fspath(path)
    lines = read_oripa_lines(path)
    keep = np.isin(lines.types, list(LINE_TYPES))
    skipped = Counter(int(t) for t in lines.types[~keep])
    assignments = np.array([LINE_TYPES[int(t)] for t in lines.types[keep]], dtype="<U1")
    if not np.isin(assignments, ["M", "V", "U"]).any():
        found = ", ".join(f"{n} {_type_name(t)}" for t, n in sorted(Counter(map(int, lines.types)).items()))
        raise FileFormatError(
            f"no creases: the file has {found} line(s) but no mountain (2), valley (3) "
            "or unassigned (4) line",
            where=name,
        )
    if skipped:
        summary = ", ".join(f"{n} {SKIPPED_TYPES[t]} (type {t})" for t, n in sorted(skipped.items()))
        warnings.warn(
            f"{name}: skipped {sum(skipped.values())} line(s) that are not creases: {summary}",
            AuxiliaryLinesWarning,
            stacklevel=2,
        )
    cp = crease_pattern_from_strokes(
        lines.segments[keep], assignments, None, tolerance=tolerance, where=name, frame_unit="mm"
    )
    return _slits_as_cuts(cp)


def read_oripa_lines(path: PathLike) -> OripaLines:
    """Every line of an ORIPA ``.cp`` or ``.opx`` file (see :func:`read_oripa`), unplanarized."""
    from fabkit.io.validate import read_regular_bytes

    name = os.fspath(path)
    data = read_regular_bytes(name)  # a regular file (not a pipe, device, directory), with the size cap
    if _looks_like_xml(data):
        return _opx_lines(data, name)
    return _cp_lines(data, name)


def _type_name(t: int) -> str:
    names = {**SKIPPED_TYPES, 1: "cut/boundary", 2: "mountain", 3: "valley", 4: "unassigned"}
    return names.get(t, f"type-{t}")


def _looks_like_xml(data: bytes) -> bool:
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):  # UTF-16 byte-order marks: only XML would have them
        return True
    return data.removeprefix(b"\xef\xbb\xbf").lstrip().startswith(b"<")


def _slits_as_cuts(cp: CreasePattern) -> CreasePattern:
    """Cut lines (B) with paper on both sides are slits: FOLD ``C``."""
    slit = (cp.edges_assignment == "B") & (cp.edges_faces >= 0).all(axis=1)
    if not slit.any():
        return cp
    return cp.with_changes(edges_assignment=np.where(slit, "C", cp.edges_assignment))


def _line_type(text: str, where: str, name: str) -> int:
    if not re.fullmatch(r"[+-]?\d+", text):
        raise FileFormatError(f"{where}: line type {text!r} is not an integer", where=name)
    t = int(text)
    if t not in LINE_TYPES and t not in SKIPPED_TYPES:
        raise FileFormatError(
            f"{where}: unknown line type {t} (ORIPA types: 0 auxiliary, 1 cut/boundary, 2 mountain, "
            "3 valley, 4 unassigned, 9 cut-model)",
            where=name,
        )
    return t


def _coordinate(text: str, where: str, field: str, name: str) -> float:
    if not _NUMBER.match(text):
        raise FileFormatError(f"{where}: {field} {text!r} is not a number", where=name)
    value = float(text)
    if not math.isfinite(value):
        raise FileFormatError(f"{where}: {field} {text!r} is out of range", where=name)
    from fabkit import limits

    bound = limits.COORDINATE.value
    if abs(value) > bound:
        raise FileFormatError(
            f"{where}: {field} {text!r} is beyond the coordinate limit of +-{bound:g} ({limits.COORDINATE.how_to_raise})",
            where=name,
        )
    return value


def _lines(rows: list[tuple[float, float, float, float]], types: list[int], where: list[str]) -> OripaLines:
    xy = np.array(rows, dtype=np.float64).reshape(-1, 2, 2)
    xy[..., 1] = -xy[..., 1] + 0.0  # ORIPA's y points down the screen; + 0.0 drops -0.0
    return OripaLines(xy, np.array(types, dtype=np.int64), tuple(where))


# ------------------------------------------------------------------- .cp text
def _cp_lines(data: bytes, name: str) -> OripaLines:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise FileFormatError(
            f"line {line}: not text (byte 0x{data[err.start]:02x}); an ORIPA .cp file holds lines "
            "'type x0 y0 x1 y1'",
            where=name,
        ) from None
    from fabkit import limits

    lines = sum(1 for line in text.splitlines() if line.strip())  # each is at most one stroke
    limits.SEGMENTS.check(lines, where=name, what="lines (stroke segments)")
    rows, types, where = [], [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        fields = raw.split()
        if not fields:
            continue
        here = f"line {number}"
        if len(fields) != 5:
            raise FileFormatError(
                f"{here}: {len(fields)} field(s), expected 5 ('type x0 y0 x1 y1'): {raw.strip()[:60]!r}",
                where=name,
            )
        types.append(_line_type(fields[0], here, name))
        keys = ("x0", "y0", "x1", "y1")
        rows.append(tuple(_coordinate(f, here, k, name) for f, k in zip(fields[1:], keys)))
        where.append(here)
    if not rows:
        raise FileFormatError("empty: no lines 'type x0 y0 x1 y1'", where=name)
    return _lines(rows, types, where)


# ------------------------------------------------------------------ .opx XML
class _Unsafe(Exception):
    """A DOCTYPE or entity declaration: refused before anything is expanded."""


def _parse_xml(data: bytes, name: str) -> tuple[ET.Element, dict[ET.Element, int]]:
    """The element tree and each element's source line, by expat with every
    DOCTYPE, entity declaration and external reference refused."""
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate()
    source_line: dict[ET.Element, int] = {}

    def refuse(*_args: object) -> None:
        raise _Unsafe

    def start(tag: str, attrs: dict[str, str]) -> None:
        source_line[builder.start(tag, attrs)] = parser.CurrentLineNumber

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.UnparsedEntityDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(data, True)
    except _Unsafe:
        raise FileFormatError(
            f"XML line {parser.CurrentLineNumber}: DOCTYPE and entity declarations are refused "
            "(ORIPA's .opx files have none)",
            where=name,
        ) from None
    except expat.ExpatError as err:
        raise FileFormatError(
            f"malformed XML: {expat.ErrorString(err.code)} at XML line {err.lineno}, column {err.offset + 1}",
            where=name,
        ) from None
    return builder.close(), source_line


def _opx_lines(data: bytes, name: str) -> OripaLines:
    root, source_line = _parse_xml(data, name)
    if root.tag != "java" or not any(
        el.tag == "object" and el.get("class") == "oripa.DataSet" for el in root.iter()
    ):
        raise FileFormatError(
            f"not an ORIPA .opx file: the root is <{root.tag}>, expected <java> holding an oripa.DataSet",
            where=name,
        )
    proxies = {el.get("id"): el for el in root.iter("object") if _is_proxy(el) and el.get("id")}
    rows, types, where = [], [], []
    for el in root.iter("object"):
        if not _is_proxy(el):
            if el.get("idref") not in proxies:
                continue
            el_line, el = source_line[el], proxies[el.get("idref")]  # the same line again, by reference
        else:
            el_line = source_line[el]
        here = f"line {len(rows) + 1} of the lines array (XML line {el_line})"
        values = _proxy_values(el, here, name, source_line)
        types.append(_line_type(values["type"], here, name))
        rows.append(tuple(_coordinate(values[k], here, k, name) for k in ("x0", "y0", "x1", "y1")))
        where.append(here)
    if not rows:
        raise FileFormatError("no lines: the oripa.DataSet holds no oripa.OriLineProxy", where=name)
    return _lines(rows, types, where)


def _is_proxy(el: ET.Element) -> bool:
    cls = el.get("class", "")
    return cls == _PROXY or cls.endswith("." + _PROXY)


def _proxy_values(el: ET.Element, here: str, name: str, source_line: dict[ET.Element, int]) -> dict[str, str]:
    """The five properties of one OriLineProxy as text; XMLEncoder omits defaults (0)."""
    values = dict.fromkeys(_PROPERTIES, "0")
    seen: set[str] = set()
    for prop in el:
        key = prop.get("property")
        if prop.tag != "void" or key is None:
            raise FileFormatError(
                f"{here}: unexpected <{prop.tag}> at XML line {source_line.get(prop, '?')} "
                f"(an oripa.OriLineProxy holds <void property=...> only)",
                where=name,
            )
        if key not in values:
            raise FileFormatError(
                f"{here}: unknown property {key!r} (an oripa.OriLineProxy has {', '.join(_PROPERTIES)})",
                where=name,
            )
        if key in seen:
            raise FileFormatError(f"{here}: property {key!r} given twice", where=name)
        seen.add(key)
        children = list(prop)
        if len(children) != 1 or children[0].tag not in _NUMERIC_TAGS or len(children[0]):
            got = ", ".join(f"<{c.tag}>" for c in children) or "nothing"
            raise FileFormatError(
                f"{here}: property {key!r} holds {got}, "
                f"expected one <{'int' if key == 'type' else 'double'}>",
                where=name,
            )
        values[key] = (children[0].text or "").strip()
    return values


# ====================================================================== writing
def write_cp(path: PathLike, cp: CreasePattern) -> None:
    """Write ``cp`` as an ORIPA ``.cp`` file, one line per edge, atomically.

    Types follow :data:`WRITE_TYPES`; coordinates are in millimetres with
    ORIPA's y-down axis (fabkit's y negated) and full precision (``repr`` of
    the float, exponent without ``+`` so ORIPA's tokenizer reads it), so
    :func:`read_oripa` gives back the same vertices (to rounding of the unit
    conversion, exactly in mm), edges and assignments; one-sided ``C`` edges
    come back as ``B``. Warns (:class:`LossyWriteWarning`) when fold angles
    or F/J edges cannot be represented.
    """
    scale = MM_PER_FRAME_UNIT.get(cp.frame_unit, 1.0)
    _warn_lossy(os.fspath(path), cp)
    types = np.array([WRITE_TYPES[a] for a in cp.edges_assignment.tolist()], dtype=np.int64)
    xy = cp.vertices_coords * scale
    xy = np.column_stack([xy[:, 0], -xy[:, 1]]) + 0.0
    ends = xy[cp.edges_vertices].reshape(-1, 4)
    text = "".join(
        f"{t} {' '.join(map(_number, row))}\n" for t, row in zip(types.tolist(), ends.tolist())
    )
    with atomic_open(path, "w", encoding="ascii", newline="\n") as handle:
        handle.write(text)


def _number(value: float) -> str:
    """Shortest round-tripping text of a float; ``1e+20`` as ``1e20`` (ORIPA splits tokens at ``+``)."""
    return repr(float(value)).replace("e+", "e")


def _warn_lossy(name: str, cp: CreasePattern) -> None:
    assign, angles = cp.edges_assignment, cp.edges_foldAngle
    implied = np.where(assign == "V", np.pi, np.where(assign == "M", -np.pi, 0.0))
    lost_angles = np.flatnonzero(np.abs(angles - implied) > ANGLE_AGREEMENT)
    flat = np.flatnonzero(np.isin(assign, ["F", "J"]))
    notes = []
    if len(lost_angles):
        e = int(lost_angles[0])
        notes.append(
            f"{len(lost_angles)} edge(s) have target fold angles ORIPA cannot store (edge {e}: "
            f"{assign[e]} {math.degrees(angles[e]):g} deg), written as plain "
            "mountain/valley/unassigned lines (+-180 / 0 deg on reading)"
        )
    if len(flat):
        notes.append(
            f"{len(flat)} F/J edge(s) written as auxiliary lines (type 0), which ORIPA does not fold "
            "and read_oripa skips"
        )
    if notes:
        warnings.warn(f"{name}: " + "; ".join(notes), LossyWriteWarning, stacklevel=3)

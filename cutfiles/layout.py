"""Cut layouts: parts with their marks, nested onto sheets.

Two styles:

* ``parts`` (laminated hinges: fabric, tape, paper): every part is cut on
  its own (``CUT_OUTER``, holes and registration holes on ``CUT_INNER``),
  engraved with its id (``ENGRAVE``) and labelled along each hinge edge with
  the panel across it and the crease's M/V (``LABEL``: ``P004 V`` on a part
  of ply T means part P004T). The hinge layer is a separate sheet: the flat
  sheet's outline grown by a margin (``HINGE_LAYER``) with the registration
  holes of every part and the panel ids (``LABEL``). Each part gets two registration holes, cut at the
  same flat-sheet positions in the part and in the hinge layer: pins through
  them put every ply in place when laminating.
* ``score`` / ``vgroove`` (single-sheet hinges): one outline of the whole
  sheet; creases as cut-score lines on ``SCORE``, or the two edges of a
  V-groove at +-w from each crease on ``VGROOVE`` (the boundaries of the
  panels set back by ``w = (t - h) cot(delta/2)``).

Layers: ``SHEET`` (border and title block, not plotted) completes the set.
Frames: a part is drawn in its *cut frame* (the flat-sheet frame, mirrored
for parts cut face down); a placement turns and moves it onto a sheet.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from cutfiles.geometry import SNAP_GRID, ring
from cutfiles.marks import (
    circle_polygon,
    common_region,
    fit_text,
    hinge_label_place,
    long_axis_angle,
    registration_points,
    text_box,
    text_outlines,
)
from cutfiles.materials import Material
from cutfiles.nesting import QUARTER_TURNS, Placement, nest
from cutfiles.parts import Part
from fabkit.errors import InfeasibleThickness, InputError, index_list
from fabkit.model import CreasePattern

LAYERS = ("CUT_INNER", "CUT_OUTER", "SCORE", "VGROOVE", "ENGRAVE", "LABEL", "HINGE_LAYER", "SHEET")
"""Layer names by operation, in the order a shop runs them (inner cuts before outer)."""

CUT_LAYERS = ("CUT_INNER", "CUT_OUTER", "HINGE_LAYER")
STYLES = ("parts", "score", "vgroove")
REFERENCE_SIZE = 100.0


@dataclass(frozen=True, eq=False)
class Path:
    """One polyline on one layer, mm.

    Attributes:
        layer: one of :data:`LAYERS`.
        points: (N, 2) vertices (no repeated closing vertex).
        closed: closed ring or open polyline.
        bulges: (N,) DXF bulge of the segment leaving each vertex (tan of a
            quarter of its arc angle, + counter-clockwise), or None for straight.
        kind: ``M``/``V``/``U`` for crease lines, ``text`` for glyph outlines, else empty.
        owner: id of the part or mark it belongs to.
    """

    layer: str
    points: NDArray[np.float64]
    closed: bool = True
    bulges: Optional[NDArray[np.float64]] = None
    kind: str = ""
    owner: str = ""

    def moved(self, placement: Placement) -> "Path":
        """The path turned and moved by a placement (arcs keep their bulges: no mirror)."""
        return Path(self.layer, placement.apply(self.points), self.closed, self.bulges, self.kind, self.owner)

    def flattened(self, tolerance: float = 0.02) -> NDArray[np.float64]:
        """Vertices (K, 2) with arcs replaced by chords within ``tolerance`` mm (closing vertex repeated if closed)."""
        p = self.points
        n = len(p)
        ends = range(n if self.closed else n - 1)
        if self.bulges is None or not np.any(self.bulges):
            return np.concatenate((p, p[:1])) if self.closed else p.copy()
        out = []
        for i in ends:
            a, b, bulge = p[i], p[(i + 1) % n], float(self.bulges[i])
            out.append(a)
            if bulge:
                out.extend(_arc_points(a, b, bulge, tolerance))
        out.append(p[0] if self.closed else p[-1])
        return np.array(out)


def _arc_points(a: NDArray, b: NDArray, bulge: float, tolerance: float) -> list[NDArray]:
    """Interior points of the arc from a to b with a DXF bulge."""
    theta = 4 * np.arctan(bulge)  # signed included angle
    chord = np.linalg.norm(b - a)
    radius = chord / (2 * abs(np.sin(theta / 2)))
    mid = (a + b) / 2
    d = (b - a) / chord
    normal = np.array([-d[1], d[0]])
    sagitta_center = radius * np.cos(theta / 2)  # distance centre-mid, signed by bulge
    center = mid + normal * sagitta_center * np.sign(bulge)
    steps = max(2, int(np.ceil(abs(theta) / (2 * np.arccos(max(-1.0, 1 - tolerance / radius))))))
    start = np.arctan2(*(a - center)[::-1])
    ts = start + theta * np.arange(1, steps) / steps
    return list(center + radius * np.column_stack([np.cos(ts), np.sin(ts)]))


def circle_path(layer: str, center: ArrayLike, radius: float, owner: str = "") -> Path:
    """A closed circle as a two-vertex polyline with bulges 1 (two half circles)."""
    c = np.asarray(center, dtype=np.float64)
    return Path(layer, np.array([c + (radius, 0.0), c - (radius, 0.0)]), True, np.array([1.0, 1.0]), "", owner)


@dataclass(frozen=True, eq=False)
class Item:
    """Something nested onto a sheet: a part with its marks, or a mark of its own.

    Attributes:
        id: the part id (or ``REF100`` for the reference square).
        paths: everything drawn for it, in its cut frame.
        footprint: what must stay clear of other items (the kerf-compensated outline).
        area: net material area of the part, mm^2 (0 for marks).
        part: the part, or None.
        registration: (k, 2) registration hole centres in the flat-sheet frame.
    """

    id: str
    paths: tuple[Path, ...]
    footprint: shapely.Polygon
    area: float
    part: Optional[Part] = None
    registration: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))


@dataclass(frozen=True, eq=False)
class Sheet:
    """One sheet of stock, or the hinge layer, with everything drawn on it (sheet frame, mm).

    Attributes:
        name: ``1``, ``2`` ... or ``hinge``.
        size: (width, height), mm.
        paths: every path, already placed.
        items: ids of the items on it.
        utilisation: part area / sheet area.
        title: lines of the title block.
        offset: for the hinge layer, where the flat sheet's origin is drawn
            (flat point p lands at p + offset); (0, 0) for stock sheets.
    """

    name: str
    size: tuple[float, float]
    paths: tuple[Path, ...]
    items: tuple[str, ...]
    utilisation: float
    title: tuple[str, ...] = ()
    offset: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True, eq=False)
class CutLayout:
    """A finished cut job: sheets, their items and placements, the hinge layer."""

    material: Material
    style: str
    sheet_size: tuple[float, float]
    kerf: float
    spacing: float
    margin: float
    items: tuple[Item, ...]
    placements: tuple[Placement, ...]
    sheets: tuple[Sheet, ...]
    hinge_layer: Optional[Sheet] = None
    crease_pattern: Optional[CreasePattern] = None
    notes: tuple[str, ...] = ()

    @property
    def parts(self) -> tuple[Part, ...]:
        return tuple(it.part for it in self.items if it.part is not None)


@dataclass(frozen=True)
class MarkOptions:
    """Sizes of the marks, mm.

    Attributes:
        id_height: largest cap height of a part's engraved id.
        label_height: largest cap height of a hinge label.
        min_text_height: smallest text worth engraving; smaller marks are left out (and noted).
        edge_gap: clearance between marks and a part's edges.
        hole_diameter: registration hole diameter (pin size).
        registration: put registration holes in laminated builds.
        reference_square: put a 100 mm square (ENGRAVE) on the first sheet.
    """

    id_height: float = 8.0
    label_height: float = 3.0
    min_text_height: float = 1.5
    edge_gap: float = 1.0
    hole_diameter: float = 3.0
    registration: bool = True
    reference_square: bool = True


# ------------------------------------------------------------------ kerf
def kerf_offset(polygon: shapely.Polygon, kerf: float, name: str) -> shapely.Polygon:
    """The cutter's path for a part: outline grown by kerf/2, holes shrunk by kerf/2 (mitred).

    Raises:
        InputError: a hole that closes up (the kerf is wider than the hole).
    """
    if kerf == 0:
        return polygon
    out = polygon.buffer(kerf / 2, join_style="mitre", mitre_limit=10.0)
    if not isinstance(out, shapely.Polygon) or len(out.interiors) != len(polygon.interiors):
        raise InputError(f"part {name}: a hole is narrower than the kerf {kerf:g} mm and closes up")
    return out


# ------------------------------------------------------------------ parts
def part_item(part: Part, *, kerf: float, registration: NDArray, options: MarkOptions) -> Item:
    """A part's cut paths (outline, holes, registration holes) in its cut frame; marks come later."""
    outline, holes, _ = part.cut_frame()
    cut = kerf_offset(shapely.Polygon(outline, holes), kerf, part.id)
    paths = [Path("CUT_OUTER", ring(np.asarray(cut.exterior.coords)), owner=part.id)]
    paths += [Path("CUT_INNER", ring(np.asarray(h.coords), ccw=False), owner=part.id) for h in cut.interiors]
    radius = options.hole_diameter / 2 - kerf / 2
    if len(registration) and radius <= 0:
        raise InputError(f"registration holes ({options.hole_diameter:g} mm) are narrower than the kerf {kerf:g} mm")
    paths += [circle_path("CUT_INNER", c, radius, part.id) for c in part.to_cut_frame(registration)]
    return Item(part.id, tuple(paths), shapely.Polygon(cut.exterior), part.area, part, registration)


def part_marks(item: Item, options: MarkOptions, sheet_angle: float, notes: list[str]) -> tuple[Path, ...]:
    """Engraved id and hinge labels of a part, in its cut frame.

    Registration holes are kept clear first; then each hinge edge gets its
    label (neighbour id and M/V, reading with the part's interior above the
    text); the id goes, as large as fits, about the centre of the largest
    circle inscribed in what is left, turned to read upright on the sheet
    (the part is placed at ``sheet_angle`` degrees). Where the labels leave
    no room for the id, the id goes first and the labels take what is left:
    a part without its id cannot be found on the assembly map.
    """
    part = item.part
    outline, holes, hinges = part.cut_frame()
    nominal = shapely.Polygon(outline, holes)
    region = nominal.buffer(-options.edge_gap, join_style="mitre")
    keep = [circle_polygon(c, options.hole_diameter / 2 + options.edge_gap) for c in part.to_cut_frame(item.registration)]
    if keep:
        region = region.difference(shapely.union_all(keep))
    labels, rest, missing = _hinge_labels(part, outline, hinges, region, options)
    mark = _id_mark(part, nominal, rest, options, sheet_angle)
    if mark is None and labels:
        mark = _id_mark(part, nominal, region, options, sheet_angle)
        if mark is not None:
            labels, _, missing = _hinge_labels(part, outline, hinges, region.difference(mark[1]), options)
    notes += missing
    if mark is None:
        notes.append(f"{part.id}: too small for its id")
        return tuple(labels)
    return tuple(labels) + mark[0]


def _hinge_labels(
    part: Part, outline: NDArray, hinges: Sequence, region: shapely.Geometry, options: MarkOptions
) -> tuple[list[Path], shapely.Geometry, list[str]]:
    """The hinge labels that fit in ``region``, the region they leave, and notes on those that did not."""
    paths: list[Path] = []
    notes: list[str] = []
    for k, hinge in enumerate(hinges):
        if hinge is None or region.is_empty:
            continue
        text = f"{_short(hinge[0], part)} {hinge[1]}"
        place = hinge_label_place(
            outline, k, text, region, gap=1.5 * options.edge_gap,
            max_height=options.label_height, min_height=options.min_text_height,
        )
        if place is None:
            notes.append(f"{part.id}: no room for the hinge label {text!r} on edge {k}")
            continue
        height, center, angle = place
        paths += [Path("LABEL", r, kind="text", owner=part.id) for r in text_outlines(text, height, center, angle)]
        region = region.difference(text_box(text, height, center, angle).buffer(options.edge_gap))
    return paths, region, notes


def _id_mark(
    part: Part, nominal: shapely.Polygon, region: shapely.Geometry, options: MarkOptions, sheet_angle: float
) -> tuple[tuple[Path, ...], shapely.Geometry] | None:
    """The engraved id in ``region`` and its keep-out (its box grown by the edge gap), or None."""
    if region.is_empty:
        return None
    pole = shapely.get_coordinates(shapely.maximum_inscribed_circle(region, 0.05))[0]
    axis = long_axis_angle(nominal)
    fit = fit_text(region, part.id, pole, (axis, axis + 90.0, 0.0),
                   max_height=options.id_height, min_height=options.min_text_height)
    if fit is None:
        return None
    height, angle = fit
    angle = _upright(angle + sheet_angle) - sheet_angle  # a half turn keeps the box, so the fit holds
    paths = tuple(Path("ENGRAVE", r, kind="text", owner=part.id) for r in text_outlines(part.id, height, pole, angle))
    return paths, text_box(part.id, height, pole, angle).buffer(options.edge_gap)


def _short(neighbour: str, part: Part) -> str:
    """A neighbour's id as a hinge label shows it: without the ply letter, which is the part's own."""
    suffix = {"top": "T", "bottom": "B"}.get(part.ply, "")
    ids = neighbour.split("/")
    if suffix and all(i.endswith(suffix) for i in ids):
        ids = [i[: -len(suffix)] for i in ids]
    return "/".join(ids)


def _upright(angle: float) -> float:
    """The direction, of ``angle`` and its half turn, that reads upright: in (-90, 90] degrees."""
    a = (angle + 180.0) % 360.0 - 180.0
    if a > 90.0 + 1e-9:
        a -= 180.0
    elif a <= -90.0 + 1e-9:
        a += 180.0
    return a


def reference_item() -> Item:
    """A 100 mm square with its caption, engraved: measure it to check the scale."""
    s = REFERENCE_SIZE
    square = np.array([(0.0, 0.0), (s, 0.0), (s, s), (0.0, s)])
    paths = [Path("ENGRAVE", square, owner="REF100")]
    paths += [Path("ENGRAVE", r, kind="text", owner="REF100") for r in text_outlines("100 mm", 8.0, (s / 2, s / 2))]
    return Item("REF100", tuple(paths), shapely.Polygon(square), 0.0)


def panel_registration(plies: Sequence[Part], options: MarkOptions, kerf: float) -> NDArray[np.float64]:
    """Registration hole centres (k, 2), k = 2, 1 or 0, shared by the plies of one panel (flat-sheet frame).

    The holes lie in the plies' common region, so that one pin goes through
    every ply and the hinge layer at once (holes chosen ply by ply sat up to
    9.5 mm apart on a Miura panel, and overlapped in the hinge layer). They
    keep clear of the band along the edges where hinge labels go; in a panel
    too small for that they only keep clear of the edges, and keep
    ``edge_gap`` of material between them. A panel too small for two gets
    one (a pin then fixes its place, not its turn), as far from the centre
    as the clearance allows: the centre is where its id goes.
    """
    polygons = [p.polygon for p in plies]
    tight = options.hole_diameter / 2 + options.edge_gap + kerf
    roomy = tight + 1.5 * options.edge_gap + 1.05 * options.label_height
    apart = options.hole_diameter + options.edge_gap
    for clearance in (roomy, tight):
        points = registration_points(polygons, clearance, apart)
        if len(points) == 2:
            return points
    common = common_region(polygons)
    inner = common.buffer(-tight, join_style="mitre") if not common.is_empty else common
    if inner.is_empty:
        return np.zeros((0, 2))
    centre = shapely.get_coordinates(shapely.centroid(inner))[0]  # (inner is polygonal, common may not be)
    corners = shapely.get_coordinates(inner)
    return corners[np.argmax(np.hypot(*(corners - centre).T))][None]


def layout_parts(
    parts: Sequence[Part],
    material: Material,
    sheet: tuple[float, float] = (600.0, 400.0),
    *,
    kerf: float | None = None,
    spacing: float | None = None,
    margin: float | None = None,
    rotations: Sequence[float] = QUARTER_TURNS,
    options: MarkOptions = MarkOptions(),
    crease_pattern: CreasePattern | None = None,
    hinge_margin: float = 5.0,
) -> CutLayout:
    """Nest parts and their marks onto sheets; add the hinge layer for laminated builds.

    Args:
        parts: the parts (unique ids), flat-sheet frame.
        material: stock; ``kerf``, ``spacing`` and ``margin`` default to its values.
        sheet: (width, height) of a stock sheet, mm.
        rotations: rotations tried after aligning each part's minimum-area rectangle, degrees.
        options: mark sizes and switches.
        crease_pattern: the flat sheet, for the hinge layer (its outline) and the assembly map.
        hinge_margin: how far the hinge layer reaches past the sheet's outline, mm.

    Raises:
        InputError: duplicate ids, a part larger than the sheet (naming it and both sizes).
    """
    if not parts:
        raise InputError("no parts to lay out")
    ids = [p.id for p in parts]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise InputError(f"part ids must be unique; repeated: {', '.join(dup[:8])}")
    kerf = material.kerf if kerf is None else float(kerf)
    spacing = material.spacing if spacing is None else float(spacing)
    margin = material.margin if margin is None else float(margin)
    if kerf < 0 or spacing < kerf or spacing <= 0:
        raise InputError(f"need 0 <= kerf <= spacing and spacing > 0, got kerf {kerf:g} and spacing {spacing:g} mm")
    notes: list[str] = []
    laminated = material.laminated and options.registration
    registration = {p.id: np.zeros((0, 2)) for p in parts}
    if laminated:
        panels: dict[int | str, list[Part]] = {}
        for p in parts:  # the plies of a panel share their holes; a part of no panel has its own
            panels.setdefault(p.panel if p.panel >= 0 else p.id, []).append(p)
        for plies in panels.values():
            points = panel_registration(plies, options, kerf)
            registration.update({p.id: points for p in plies})
        notes += [f"{k}: too small for registration holes" for k, pts in registration.items() if len(pts) == 0]
        notes += [f"{k}: one registration hole only (its pin fixes the place, not the turn)"
                  for k, pts in registration.items() if len(pts) == 1]
    items = [part_item(p, kerf=kerf, registration=registration[p.id], options=options) for p in parts]
    order = list(np.argsort([-it.footprint.area for it in items], kind="stable"))
    if options.reference_square:
        items.append(reference_item())
        order = [len(items) - 1] + order
    want_hinge = material.laminated and crease_pattern is not None
    hinge_args = (crease_pattern, parts, registration, material, hinge_margin, options.hole_diameter)
    from cutfiles import parallel

    # a second process draws the hinge layer while this one nests, then half of the parts' marks
    with parallel.worker((items, options, hinge_args), enabled=len(items) >= PARALLEL_PARTS) as submit:
        hinge_job = submit(_hinge_in_worker) if submit and want_hinge else None
        placements, count = nest(
            [it.footprint for it in items], sheet, spacing=spacing, margin=margin, rotations=rotations,
            names=[it.id for it in items], order=order,
        )
        angles = [pl.angle for pl in placements]
        half = len(items) // 2
        marks_job = submit(_marks_in_worker, half, len(items), angles) if submit else None
        marks = _marks(items, options, 0, half if marks_job else len(items), angles)
        if marks_job is not None:
            marks += marks_job.result()
        hinge = hinge_job.result() if hinge_job is not None else None
    for _, more in marks:
        notes += more
    items = [
        Item(it.id, it.paths + paths, it.footprint, it.area, it.part, it.registration) if it.part is not None else it
        for it, (paths, _) in zip(items, marks)
    ]
    sheets = _sheets(items, placements, count, sheet, material, kerf, "parts")
    if want_hinge and hinge is None:
        hinge = _hinge(*hinge_args)
    elif material.laminated and crease_pattern is None:
        notes.append("no crease pattern given: no hinge layer")
    return CutLayout(
        material, "parts", tuple(map(float, sheet)), kerf, spacing, margin, tuple(items), tuple(placements),
        sheets, hinge, crease_pattern, tuple(notes),
    )


PARALLEL_PARTS = 200
"""Jobs with this many items draw their hinge layer and half their marks in a second process."""


def _marks(items: Sequence[Item], options: MarkOptions, start: int, stop: int,
           angles: Sequence[float]) -> list[tuple[tuple[Path, ...], list[str]]]:
    """(mark paths, notes) of items ``start:stop``, item k placed at ``angles[k]`` degrees."""
    out = []
    for k in range(start, stop):
        notes: list[str] = []
        out.append((part_marks(items[k], options, angles[k], notes) if items[k].part is not None else (), notes))
    return out


def _marks_in_worker(start: int, stop: int, angles: Sequence[float]):
    from cutfiles import parallel

    items, options, _ = parallel.state()
    return _marks(items, options, start, stop, angles)


def _hinge(cp, parts, registration, material, margin, hole_diameter) -> Sheet:
    return hinge_layer(cp, parts, registration, material, margin=margin, hole_diameter=hole_diameter)


def _hinge_in_worker() -> Sheet:
    from cutfiles import parallel

    return _hinge(*parallel.state()[2])


def _sheets(
    items: Sequence[Item], placements: Sequence[Placement], count: int, size: tuple[float, float],
    material: Material, kerf: float, style: str,
) -> tuple[Sheet, ...]:
    sheets = []
    w, h = map(float, size)
    for s in range(count):
        on = [k for k, pl in enumerate(placements) if pl.sheet == s]
        paths = tuple(p.moved(placements[k]) for k in on for p in items[k].paths)
        area = sum(items[k].area for k in on)
        n_parts = sum(1 for k in on if items[k].part is not None)
        title = (
            f"fabkit cut sheet {s + 1} of {count}",
            f"material {material.name}: {material.description}" if material.description else f"material {material.name}",
            f"thickness {material.thickness:g} mm   kerf {kerf:g} mm"
            + (" (compensated in the outlines)" if kerf > 0 else " (not compensated)")
            + f"   {material.process}",
            f"{n_parts} part{'s' if n_parts != 1 else ''}   utilisation {area / (w * h):.1%}   sheet {w:g} x {h:g} mm",
            *_legend(style),
        )
        sheets.append(Sheet(str(s + 1), (w, h), paths, tuple(items[k].id for k in on), area / (w * h), title))
    return tuple(sheets)


def _legend(style: str) -> tuple[str, ...]:
    if style == "score":
        return ("SCORE: M dash-dot = score the front; V dashed = score the back (the outside of each fold)",)
    if style == "vgroove":
        return ("VGROOVE: V dashed = groove the front; M dash-dot = groove the back (the inside of each fold)",)
    return ("CUT_INNER first, then CUT_OUTER; ENGRAVE ids; LABEL = the panel across each hinge edge and its M/V",)


# ------------------------------------------------------------ hinge layer
def sheet_outline(cp: CreasePattern) -> shapely.Geometry:
    """The flat sheet as one (multi)polygon: the union of its faces (snap-rounded, see SNAP_GRID)."""
    faces = np.array([shapely.Polygon(cp.vertices_coords[f]) for f in cp.faces_list], dtype=object)
    outline = shapely.union_all(faces, grid_size=SNAP_GRID)
    want = float(shapely.area(faces).sum())
    if abs(outline.area - want) > 1e-9 * want + SNAP_GRID * outline.length:  # faces overlap, or GEOS failed
        raise InputError(
            f"the union of the {len(faces)} faces has area {outline.area:.6g} mm^2, their areas add up to "
            f"{want:.6g} mm^2: faces overlap; run `fabkit check` on the crease pattern"
        )
    return outline


def hinge_layer(
    cp: CreasePattern,
    parts: Sequence[Part],
    registration: dict[str, NDArray],
    material: Material,
    *,
    margin: float = 5.0,
    border: float = 10.0,
    hole_diameter: float = MarkOptions.hole_diameter,
) -> Sheet:
    """The hinge layer: the sheet outline grown by ``margin``, registration holes, panel ids.

    Drawn in the flat-sheet frame moved so that its box starts at (border, border).
    """
    outline = sheet_outline(cp).buffer(margin, join_style="mitre") if margin else sheet_outline(cp)
    x0, y0, x1, y1 = outline.bounds
    shift = np.array([border - x0, border - y0])
    paths: list[Path] = []
    for poly in shapely.get_parts(outline):
        paths.append(Path("HINGE_LAYER", ring(np.asarray(poly.exterior.coords)) + shift, owner="HINGE"))
        paths += [Path("HINGE_LAYER", ring(np.asarray(h.coords), ccw=False) + shift, owner="HINGE") for h in poly.interiors]
    radius = hole_diameter / 2
    holes = np.vstack([np.zeros((0, 2))] + list(registration.values()))
    if len(holes):  # plies of one panel may share hole positions: cut each once
        holes = holes[np.unique(np.round(holes, 6), axis=0, return_index=True)[1]]
    paths += [circle_path("HINGE_LAYER", c + shift, radius, "HINGE") for c in holes]
    hole_points = shapely.points(holes).reshape(-1)
    seen = set()
    for p in parts:
        if p.panel < 0 or p.panel in seen:
            continue
        seen.add(p.panel)
        label = p.id.rstrip("TB") if p.ply in ("top", "bottom") else p.id
        poly = p.polygon
        px0, py0, px1, py1 = poly.bounds
        reach = radius + 1.0
        box = np.flatnonzero((holes[:, 0] > px0 - reach) & (holes[:, 0] < px1 + reach)
                             & (holes[:, 1] > py0 - reach) & (holes[:, 1] < py1 + reach))
        near = holes[box[shapely.distance(poly, hole_points[box]) < reach]]
        keep = [circle_polygon(c, radius + 1.0) for c in near]
        region = poly.buffer(-1.0).difference(shapely.union_all(keep)) if keep else poly.buffer(-1.0)
        if region.is_empty:
            continue
        pole = shapely.get_coordinates(shapely.maximum_inscribed_circle(region, 0.05))[0]
        fit = fit_text(region, label, pole, (long_axis_angle(poly), 0.0), max_height=6.0, min_height=1.5)
        if fit is not None:
            height, angle = fit[0], _upright(fit[1])
            paths += [Path("LABEL", r + shift, kind="text", owner="HINGE") for r in text_outlines(label, height, pole, angle)]
    w, h = x1 - x0 + 2 * border, y1 - y0 + 2 * border
    title = (
        "fabkit hinge layer",
        f"{material.hinge} {material.hinge_thickness:g} mm, sheet outline + {margin:g} mm",
        "laminate: top plies (T) on this face, bottom plies (B) on the back; pins through the holes",
        f"{w:.1f} x {h:.1f} mm",
    )
    return Sheet("hinge", (float(w), float(h)), tuple(paths), ("HINGE",), 0.0, title, (float(shift[0]), float(shift[1])))


# --------------------------------------------------------- single sheet
def crease_chains(cp: CreasePattern, kinds: str = "MVU") -> list[tuple[NDArray[np.int64], str]]:
    """Maximal straight runs of creases of one assignment: (vertex path (k,), assignment).

    Two creases of one kind join at a vertex where they are the only two of
    that kind and run on in line, so that each score line is one stroke.
    """
    xy = cp.vertices_coords
    chains = []
    for kind in kinds:
        ev = cp.edges_vertices[cp.edges_assignment == kind]
        if not len(ev):
            continue
        incident: dict[int, list[int]] = {}
        for k, (u, v) in enumerate(ev.tolist()):
            incident.setdefault(u, []).append(k)
            incident.setdefault(v, []).append(k)
        link: dict[tuple[int, int], int] = {}  # (edge, vertex) -> the edge it runs on into
        for v, ks in incident.items():
            if len(ks) != 2:
                continue
            d1 = xy[ev[ks[0]][ev[ks[0]] != v][0]] - xy[v]
            d2 = xy[ev[ks[1]][ev[ks[1]] != v][0]] - xy[v]
            cross = d1[0] * d2[1] - d1[1] * d2[0]
            if np.dot(d1, d2) < 0 and abs(cross) <= 1e-9 * np.linalg.norm(d1) * np.linalg.norm(d2):
                link[(ks[0], v)], link[(ks[1], v)] = ks[1], ks[0]
        used = np.zeros(len(ev), dtype=bool)
        ends = [k for k in range(len(ev)) if (k, int(ev[k][0])) not in link or (k, int(ev[k][1])) not in link]
        for k0 in ends + list(range(len(ev))):  # open runs from their ends first, then closed loops
            if used[k0]:
                continue
            u, v = (int(x) for x in ev[k0])
            if (k0, u) in link and (k0, v) not in link:
                u, v = v, u  # start at the free end
            path, k = [u, v], k0
            used[k] = True
            while (k, path[-1]) in link and not used[link[(k, path[-1])]]:
                k = link[(k, path[-1])]
                used[k] = True
                path.append(int(ev[k][ev[k] != path[-1]][0]))
            chains.append((np.array(path, dtype=np.int64), kind))
    return chains


def groove_paths(cp: CreasePattern, fold_angles: ArrayLike, depth: float) -> list[Path]:
    """The edges of the V-grooves: every panel set back at its creases, less the sheet's edge.

    A V-groove of depth ``d`` that lets a crease fold to ``phi`` is ``w = d
    tan(|phi|/2) = d cot(delta/2)`` wide on each side of the crease at the
    surface. Each panel's surface is its outline offset by those setbacks
    (the weighted offset of :mod:`thick_panels.offset`, corners mitred); its
    boundary is drawn except where it lies on the sheet's outline, so no
    line is drawn twice and the outline stays on CUT_OUTER.

    Raises:
        InfeasibleThickness: a panel consumed by its grooves (naming it and the crease).
    """
    from cutfiles.parts import far_face
    from thick_panels.offset import weighted_offset
    from thick_panels.panels import extract_panels
    from thick_panels.plies import FLAT_LIMIT

    phi = np.abs(np.asarray(fold_angles, dtype=np.float64))
    if phi.shape != (cp.num_edges,):
        raise InputError(f"fold_angles has shape {phi.shape} for {cp.num_edges} edges")
    crease = np.isin(cp.edges_assignment, ["M", "V", "U"])
    flat = np.flatnonzero(crease & (phi >= FLAT_LIMIT))
    if len(flat):
        raise InfeasibleThickness(
            f"V-grooves: creases {index_list(flat)} fold flat (180 deg): a groove would cut the sheet through; "
            "fold to less than 100%", crease=int(flat[0]), max_thickness=0.0,
        )
    speeds = np.where(crease, np.tan(phi / 2), 0.0)
    paths = []
    for panel in extract_panels(cp):
        e = panel.edges
        faces = far_face(weighted_offset(panel.polygon, speeds[e], depth), depth)
        if not faces:
            j = int(np.argmax(speeds[e]))
            raise InfeasibleThickness(
                f"V-grooves {depth:g} mm deep consume panel {panel.label} (crease {int(e[j])} folds to "
                f"{np.degrees(phi[e[j]]):.1f} deg)", panel=panel.label, crease=int(e[j]),
            )
        for pts, sides in faces:
            kinds = np.array([str(cp.edges_assignment[e[s]]) if crease[e[s]] else "" for s in sides])
            paths += _runs(pts, kinds, panel.label)
    return paths


def _runs(pts: NDArray, kinds: NDArray, owner: str) -> list[Path]:
    """Split a ring's edges into open runs of one non-empty kind (edge k: vertex k to k+1)."""
    n = len(pts)
    if (kinds == "").all():
        return []
    if (kinds != "").all() and (kinds == kinds[0]).all():
        return [Path("VGROOVE", pts.copy(), True, None, str(kinds[0]), owner)]
    # start where the kind changes
    change = np.flatnonzero(kinds != np.roll(kinds, 1))
    start = int(change[0])
    order = (np.arange(n) + start) % n
    out = []
    k = 0
    while k < n:
        kind = kinds[order[k]]
        j = k
        while j < n and kinds[order[j]] == kind:
            j += 1
        if kind:
            idx = [order[i] for i in range(k, j)] + [(order[j - 1] + 1) % n]
            out.append(Path("VGROOVE", pts[idx], False, None, str(kind), owner))
        k = j
    return out


def layout_single_sheet(
    cp: CreasePattern,
    material: Material,
    sheet: tuple[float, float],
    *,
    fold_angles: ArrayLike | None = None,
    style: str | None = None,
    kerf: float | None = None,
    margin: float | None = None,
    rotations: Sequence[float] = QUARTER_TURNS,
    labels: bool = True,
    label_height: float = 4.0,
) -> CutLayout:
    """The whole crease pattern as one piece: outline, creases scored or V-grooved.

    Args:
        cp: the crease pattern, mm.
        material: stock (its ``hinge`` gives the style unless ``style`` is given).
        sheet: (width, height) of the stock sheet, mm.
        fold_angles: (E,) largest fold angle of each edge, radians; needed for V-grooves.
        style: ``score`` or ``vgroove``.
        labels: an ``M``/``V`` letter beside every crease line (LABEL).

    Raises:
        InputError: a style that is not single-sheet, missing fold angles, a
            pattern larger than the sheet.
        InfeasibleThickness: a panel consumed by its V-grooves.
    """
    style = style or material.style
    if style not in ("score", "vgroove"):
        raise InputError(f"style {style!r} is not a single-sheet style (score, vgroove)", where="--style")
    kerf = material.kerf if kerf is None else float(kerf)
    margin = material.margin if margin is None else float(margin)
    if style == "vgroove" and fold_angles is None:
        raise InputError("V-grooves need the fold angles (their width depends on the fold range)")
    from fabkit.rigid.sheets import split_sheets

    pieces = split_sheets(cp)
    notes: list[str] = []
    if len(pieces) <= 1:
        items = [_sheet_item(cp, "SHEET", material, style, kerf, fold_angles, labels, label_height, notes)]
    else:  # several sheets (a page of patterns, kirigami pieces): one outline each
        angles = None if fold_angles is None else np.asarray(fold_angles, dtype=np.float64)
        items = [
            _sheet_item(
                piece.crease_pattern, f"SHEET{piece.number}", material, style, kerf,
                None if angles is None else angles[piece.edges], labels, label_height, notes,
            )
            for piece in pieces
        ]
    names = ["the crease pattern"] if len(items) == 1 else [f"sheet {k + 1} of the crease pattern" for k in range(len(items))]
    placements, count = nest([it.footprint for it in items], sheet, spacing=max(material.spacing, 1e-3), margin=margin,
                             rotations=rotations, names=names)
    sheets = _sheets(items, placements, count, sheet, material, kerf, style)
    return CutLayout(
        material, style, tuple(map(float, sheet)), kerf, material.spacing, margin, tuple(items), tuple(placements),
        sheets, None, cp, tuple(notes),
    )


def _sheet_item(
    cp: CreasePattern, name: str, material: Material, style: str, kerf: float,
    fold_angles: ArrayLike | None, labels: bool, label_height: float, notes: list[str],
) -> Item:
    """One connected sheet as one piece: its outline cut, its creases scored or V-grooved."""
    outline = sheet_outline(cp)
    if not isinstance(outline, shapely.Polygon):
        raise InputError(f"the crease pattern is {len(shapely.get_parts(outline))} separate pieces; cut it as parts")
    part = Part(
        name,
        ring(np.asarray(outline.exterior.coords)),
        tuple(ring(np.asarray(h.coords), ccw=False) for h in outline.interiors),
        ply="sheet",
        thickness=material.thickness,
    )
    cut = kerf_offset(part.polygon, kerf, part.id)
    paths = [Path("CUT_OUTER", ring(np.asarray(cut.exterior.coords)), owner=name)]
    paths += [Path("CUT_INNER", ring(np.asarray(h.coords), ccw=False), owner=name) for h in cut.interiors]
    if style == "score":
        lines = [Path("SCORE", cp.vertices_coords[path], False, None, kind, name) for path, kind in crease_chains(cp)]
    else:
        lines = groove_paths(cp, fold_angles, material.thickness - material.hinge_thickness)
    paths += lines
    if labels:
        paths += _crease_letters(part.polygon, lines, label_height, notes, name)
    return Item(name, tuple(paths), shapely.Polygon(cut.exterior), part.area, part)


def _crease_letters(
    polygon: shapely.Polygon, lines: Sequence[Path], height: float, notes: list[str], owner: str = "SHEET"
) -> list[Path]:
    """An M/V letter beside the middle of every line, clear of all lines and inside the sheet."""
    strokes = shapely.union_all([shapely.LineString(p.points if not p.closed else np.vstack([p.points, p.points[:1]])) for p in lines]) if lines else None
    room = polygon.buffer(-1.0)
    if strokes is not None:
        room = room.difference(strokes.buffer(0.5, cap_style="flat"))
    shapely.prepare(room)
    out: list[Path] = []
    for line in lines:
        pts = line.points
        seg = np.diff(np.vstack([pts, pts[:1]]) if line.closed else pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        k = int(np.argmax(lengths))
        d = seg[k] / lengths[k]
        mid = pts[k] + seg[k] / 2
        n = np.array([-d[1], d[0]])
        placed = False
        for h in (height, height * 0.7, height * 0.5):
            for side in (1.0, -1.0):
                c = mid + side * n * (0.8 * h + 1.0)
                box = text_box(line.kind or "?", h, c)
                if room.contains(box):
                    out += [Path("LABEL", r, kind="text", owner=owner) for r in text_outlines(line.kind or "?", h, c)]
                    room = room.difference(box.buffer(0.5))
                    shapely.prepare(room)
                    placed = True
                    break
            if placed:
                break
        if not placed:
            notes.append(f"no room for the {line.kind} letter at ({mid[0]:.1f}, {mid[1]:.1f})")
    return out

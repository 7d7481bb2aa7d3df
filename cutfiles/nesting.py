"""Nesting: place polygons on rectangular sheets without overlap.

Method: first-fit decreasing with a bottom-left rule over exact no-fit
polygons. Footprints are taken in order of decreasing area; each goes on the
first sheet where it fits (a new sheet when none), at the best position over
its rotations: quarter turns of its own frame (where congruent origami
panels of a column stack without waste) and the two orientations that lay
its minimum-area rectangle along x and along y (duplicates by shape removed:
a rectangle has two in all).

Repeated parts. Footprints congruent by a rotation and a translation (a
Miura-ori's 1,000 plies are a handful of shapes) are packed as lattices
(:mod:`cutfiles.lattice`): every class of at least ``LATTICE_MIN`` members,
when the first member's turn comes. Sheet by sheet, the lattice of any class
(the part, or the part and its half-turned copy, as units), anchored at any
corner of a free region, that puts the most part area on the sheet clear of
what is there (checked exactly; a part of a class that packs less densely
alone counts more) is placed, and again, until no unit fits:
so the strip a lattice leaves at its row ends or its last row takes a lattice
of another orientation or another class. The first lattice on a sheet is
chosen by look-ahead: each of the ``_LOOKAHEAD`` best is completed so, and
the completion with the most (weighted) part area wins. The rest are placed one by one
as below, into what the lattices leave.

Exactness. For a footprint ``B`` at one rotation, the positions ``t`` of its
frame origin that keep it inside the usable rectangle form the inner-fit
rectangle (IFR); those that keep it off a placed polygon ``A`` lie outside the
no-fit polygon ``NFP(A, B) = A (+) (-B)`` (Minkowski sum). Footprints are the
parts grown by half the spacing (mitred, so the gap is at least the spacing
everywhere) and split into convex pieces, so every NFP is the convex hull of
the pairwise vertex differences of two convex pieces, and the feasible set
is exactly ``IFR - union(NFPs)`` (GEOS, through shapely). Its vertex with the
smallest x (then y) is the bottom-left position; across rotations the one
whose footprint's box is leftmost (then lowest) wins, so fill goes in columns
from the left and the last sheet's waste is one strip on the right.

Robustness. GEOS's floating-point overlay can return a wrong difference
without raising when edges coincide to within rounding (a polygon inside
another along one of its edges came back whole), and touching NFPs are the
rule here. So the chosen position is checked exactly against every placed
piece near it (is it inside an NFP by more than ``_TOL``? plain arithmetic on
the convex NFPs, no GEOS); a trial that fails is solved again by snap-rounded
overlay (``grid_size``, fully robust), and dropped if it still fails. Free
space is cut snap-rounded too.

Speed. Each sheet keeps its free space (usable rectangle minus the placed
footprints) as connected components. A footprint lies inside one component,
and its *core* (the footprint eroded by ``r``, half its inscribed radius)
inside that component eroded by ``r``. Eroded components are cached per
radius level; one is tried only if its area and box can hold the core (and
its free component's area the footprint), in the window that keeps the
core's box inside its box, against the placed pieces that meet its free
component. All the (rotation, component) trials of a sheet are evaluated
together by vectorised shapely calls; NFPs whose box (``box A - box B``)
misses a trial's window are never built. Full sheets are rejected without
any polygon operation, and a sheet on which a footprint found no room is
skipped for its translates (same shape key) until something is placed on
it. Parts are not nested into the holes of other parts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from cutfiles.geometry import SNAP_GRID, convex_pieces, ring, rotation, shape_key
from fabkit.errors import InputError

QUARTER_TURNS = (0.0, 90.0, 180.0, 270.0)

EROSION_LEVELS = np.concatenate([[0.0], 2.0 ** np.arange(-2.0, 12.0, 0.125)])
"""Radii (mm) at which a sheet's free space is eroded, cached per sheet."""

CORE_FRACTION = 0.5
"""The core test erodes by the largest level at most this fraction of the inscribed radius."""

MITRE_LIMIT = 10.0
"""Mitre limit of the spacing offset: sharper corners are bevelled (still >= spacing away)."""

_TOL = 1e-7  # mm
_QUAD_SEGS = 4
_CHORD = float(np.cos(np.pi / (4 * _QUAD_SEGS)))  # GEOS arcs are chords: radius x this at their middles
_PARTIAL_LATTICES = 4  # lattices tried (with shifts) on a sheet that is partly used
_HARD_WEIGHT = 2.0  # a class's parts score (1 / density of its best lattice) ** this, times their area
_ROWS_LEFT_OFF = 2  # the look-ahead also tries each first lattice with up to this many top rows left off
_LOOKAHEAD = 4  # first lattices on a sheet whose greedy completions are compared
_FREE_SLACK = 1e-6  # mm: a unit touching placed parts has its vertices on the free space's boundary
_MANY = 16  # trials with more NFPs than this take one union instead of successive differences


@dataclass(frozen=True)
class Placement:
    """Where one footprint went: sheet-frame point = R(angle) @ local + offset.

    Attributes:
        index: the footprint's index in the input.
        sheet: sheet number, 0-based.
        angle: rotation in degrees, counter-clockwise.
        offset: (2,) translation after the rotation, mm.
    """

    index: int
    sheet: int
    angle: float
    offset: tuple[float, float]

    def apply(self, points: NDArray) -> NDArray:
        """Local points (N, 2) to sheet coordinates (N, 2)."""
        return np.asarray(points, dtype=np.float64) @ rotation(self.angle).T + np.asarray(self.offset)


@dataclass
class _Candidate:
    """One rotation of a footprint grown by spacing/2, in its rotated local frame."""

    angle: float
    coords: NDArray  # (n, 2) ring
    pieces: list[NDArray]  # convex pieces
    bounds: NDArray  # (4,) xmin ymin xmax ymax
    area: float
    level: int  # erosion level of the core test (the same for every rotation)
    core_bounds: NDArray  # (4,) box of the core
    core_area: float
    key: bytes = b""  # shape key of ``coords`` (equal for translates)


@dataclass
class _SheetState:
    """A sheet being filled: free-space components, placed convex pieces, eroded free space."""

    free: list[shapely.Polygon]
    pieces: list[tuple[NDArray, NDArray, NDArray]] = field(default_factory=list)  # convex_edges
    piece_bounds: list[NDArray] = field(default_factory=list)
    eroded: dict[int, tuple] = field(default_factory=dict)
    misses: set[tuple[bytes, ...]] = field(default_factory=set)  # shapes found not to fit since the last cut

    def __post_init__(self) -> None:
        self.free_bounds = shapely.bounds(self.free).reshape(-1, 4)
        self.free_area = shapely.area(self.free)
        self._free_shape = None
        self._corner_boxes: list[list[tuple[NDArray, int]] | None] = [None] * len(self.free)  # per component

    def stacked(self) -> tuple[NDArray, NDArray, NDArray]:
        """The placed pieces stacked as :func:`_stack` does, kept while pieces are only added."""
        cache = getattr(self, "_stacked", None)
        if cache is None or cache[0] != len(self.pieces):
            cache = (len(self.pieces), _stack(self.pieces))
            self._stacked = cache
        return cache[1]

    def cut(self, footprint: shapely.Polygon) -> None:
        """Remove a placed footprint from the free space (only the components it meets)."""
        x0, y0, x1, y1 = footprint.bounds
        b = self.free_bounds
        hit = (b[:, 0] < x1) & (b[:, 2] > x0) & (b[:, 1] < y1) & (b[:, 3] > y0)
        keep = [g for g, h in zip(self.free, hit) if not h]
        boxes = [c for c, h in zip(self._corner_boxes, hit) if not h]  # the components left alone keep theirs
        cut = shapely.difference(
            np.array([g for g, h in zip(self.free, hit) if h], dtype=object), footprint, grid_size=SNAP_GRID
        )
        for part in shapely.get_parts(cut):
            if isinstance(part, shapely.Polygon) and part.area > 1e-3:
                keep.append(part)
        self.free = keep
        self.free_bounds = shapely.bounds(keep).reshape(-1, 4) if keep else np.zeros((0, 4))
        self.free_area = shapely.area(keep) if keep else np.zeros(0)
        self.eroded.clear()
        self.misses.clear()
        self._free_shape = None
        self._corner_boxes = boxes + [None] * (len(keep) - len(boxes))

    def copy(self) -> "_SheetState":
        """An independent copy to try placements on (the polygons themselves are immutable)."""
        out = _SheetState(list(self.free), list(self.pieces), list(self.piece_bounds))
        out._free_shape, out._corner_boxes = self._free_shape, list(self._corner_boxes)
        return out

    def corner_boxes(self) -> list[list[tuple[NDArray, int]]]:
        """Per free component, :func:`cutfiles.lattice.corner_boxes`; kept until a cut changes the component."""
        from cutfiles.lattice import corner_boxes

        for k, boxes in enumerate(self._corner_boxes):
            if boxes is None:
                self._corner_boxes[k] = corner_boxes(self.free[k], self.free_bounds[k])
        return self._corner_boxes

    def free_shape(self) -> shapely.Geometry:
        """The free space grown by ``_FREE_SLACK`` (prepared), to test unit vertices against; kept until a cut."""
        if self._free_shape is None:
            shape = shapely.buffer(shapely.union_all(np.array(self.free, dtype=object)), _FREE_SLACK, quad_segs=1)
            shapely.prepare(shape)
            self._free_shape = shape
        return self._free_shape

    def regions(self, level: int) -> tuple[NDArray, NDArray, NDArray]:
        """Components of the free space eroded by ``EROSION_LEVELS[level]``.

        GEOS approximates a buffer's arcs by chords inside them, so the eroded
        components are supersets of the exact ones.

        Returns:
            ``(bounds (K, 4), areas (K,), parents (K,))``, parent = index into ``free``.
        """
        if level not in self.eroded:
            r = float(EROSION_LEVELS[level])
            free = np.array(self.free, dtype=object)
            grown = free if r == 0 else shapely.buffer(free, -r, quad_segs=_QUAD_SEGS)
            parts, parents = shapely.get_parts(grown, return_index=True)
            keep = ~shapely.is_empty(parts) & (shapely.get_type_id(parts) == 3) if len(parts) else np.zeros(0, bool)
            comps = parts[keep]
            bounds = shapely.bounds(comps).reshape(-1, 4)
            self.eroded[level] = (bounds, shapely.area(comps), parents[keep])
        return self.eroded[level]


@dataclass(eq=False)
class _ClassPlan:
    """A congruence class packed as lattices: grown outline (n, 2), lattices best first, members left to place.

    ``where`` maps a member's index to its row in the congruence's arrays;
    ``score`` is what a placed member scores: its area (mm^2) times
    ``(1 / density) ** _HARD_WEIGHT``, the density being the part of a sheet
    its best lattice covers with grown footprints (a class that packs worse
    alone counts more, so it takes the strips of early sheets).
    """

    congruence: object
    outline: NDArray
    lattices: list
    where: dict[int, int]
    todo: list[int]
    score: float

    def copy(self) -> "_ClassPlan":
        return _ClassPlan(self.congruence, self.outline, self.lattices, self.where, list(self.todo), self.score)


class Nester:
    """Incremental first-fit bottom-left nesting on identical rectangular sheets.

    Args:
        sheet: (width, height) of a sheet, mm.
        spacing: least gap between two footprints, mm (> 0).
        margin: least gap between a footprint and the sheet edge, mm (>= 0).
        rotations: rotations tried, degrees, in the footprint's own frame; the
            first two are also tried from the aligned frame below.
        min_area_rect: also try the frame that turns the long side of the
            footprint's minimum-area rectangle along x; False: own frame only.
    """

    def __init__(
        self,
        sheet: tuple[float, float],
        *,
        spacing: float,
        margin: float,
        rotations: Sequence[float] = QUARTER_TURNS,
        min_area_rect: bool = True,
    ) -> None:
        width, height = (float(v) for v in sheet)
        if not (width > 0 and height > 0):
            raise InputError(f"sheet size must be positive, got {width:g} x {height:g} mm", where="--sheet")
        if not spacing > 0 or not margin >= 0:
            raise InputError(f"spacing must be > 0 and margin >= 0, got {spacing:g} and {margin:g} mm")
        if not len(rotations):
            raise InputError("at least one rotation is needed")
        self.width, self.height = width, height
        self.spacing, self.margin = float(spacing), float(margin)
        self.rotations = tuple(float(r) % 360.0 for r in rotations)
        self.min_area_rect = min_area_rect
        half = self.spacing / 2
        # the footprints are grown by spacing/2, so they may reach margin - spacing/2 from the edge
        self.usable = np.array([margin - half, margin - half, width - margin + half, height - margin + half])
        self.sheets: list[_SheetState] = []
        self._pieces_cache: dict[bytes, list[NDArray]] = {}
        self._fits: dict[tuple[bytes, ...], bool] = {}

    # ---------------------------------------------------------------- input
    def candidates(self, footprint: shapely.Polygon) -> list[_Candidate]:
        """The footprint grown by spacing/2 at each distinct allowed rotation."""
        grown = shapely.Polygon(footprint.exterior).buffer(
            self.spacing / 2, join_style="mitre", mitre_limit=MITRE_LIMIT
        )
        base = ring(np.asarray(grown.exterior.coords))
        theta = 0.0
        if self.min_area_rect:
            rect = np.asarray(shapely.oriented_envelope(footprint).exterior.coords)[:4]
            sides = np.diff(np.vstack([rect, rect[:1]]), axis=0)
            long_side = sides[np.argmax(np.hypot(sides[:, 0], sides[:, 1]))]
            theta = round(-float(np.degrees(np.arctan2(long_side[1], long_side[0]))), 9) % 180.0
        # the core, eroded a little deeper than its level so that it lies inside the exact core
        mic = shapely.get_coordinates(shapely.maximum_inscribed_circle(grown, 0.05))
        radius = float(np.hypot(*(mic[1] - mic[0])))
        level = int(np.searchsorted(EROSION_LEVELS, CORE_FRACTION * radius, side="right") - 1)
        depth = float(EROSION_LEVELS[level]) / _CHORD
        core = grown if depth == 0 else shapely.buffer(grown, -depth, quad_segs=_QUAD_SEGS)
        if core.is_empty:  # pragma: no cover - depth is below the inscribed radius
            level, core = 0, grown
        core_xy = shapely.get_coordinates(core)
        seen: set[bytes] = set()
        out = []
        turns = [r % 360.0 for r in self.rotations]
        if self.min_area_rect:
            turns += [(theta + r) % 360.0 for r in self.rotations[:2]]
        for angle in turns:
            coords = base @ rotation(angle).T
            key = shape_key(coords)
            if key in seen:
                continue
            seen.add(key)
            origin = coords.min(axis=0)
            if key not in self._pieces_cache:
                self._pieces_cache[key] = [p - origin for p in convex_pieces(shapely.Polygon(coords))]
            core_rot = core_xy @ rotation(angle).T
            out.append(
                _Candidate(
                    angle,
                    coords,
                    [p + origin for p in self._pieces_cache[key]],
                    np.concatenate([origin, coords.max(axis=0)]),
                    abs(_area(coords)),
                    level,
                    np.concatenate([core_rot.min(axis=0), core_rot.max(axis=0)]),
                    float(core.area),
                    key,
                )
            )
        return out

    def check_fits(self, footprint: shapely.Polygon, name: str, candidates: list[_Candidate] | None = None) -> None:
        """Raise InputError if the footprint fits an empty sheet in none of its rotations."""
        candidates = self.candidates(footprint) if candidates is None else candidates
        key = tuple(c.key for c in candidates)
        if key not in self._fits:  # congruent translates fit alike: test each shape once
            self._fits[key] = self._best_on(self._empty_sheet(), candidates) is not None
        if not self._fits[key]:
            xy = np.asarray(shapely.oriented_envelope(footprint).exterior.coords)[:3]
            a, b = np.hypot(*(xy[1] - xy[0])), np.hypot(*(xy[2] - xy[1]))
            raise InputError(
                f"part {name} ({max(a, b):.1f} x {min(a, b):.1f} mm) does not fit the "
                f"{self.width:g} x {self.height:g} mm sheet with a {self.margin:g} mm margin "
                f"(usable {self.width - 2 * self.margin:g} x {self.height - 2 * self.margin:g} mm) "
                "in any allowed rotation",
                where="--sheet",
            )

    # ------------------------------------------------------------- placing
    def _empty_sheet(self) -> _SheetState:
        return _SheetState([shapely.box(*self.usable)])

    def place(
        self, index: int, footprint: shapely.Polygon, name: str = "", candidates: list[_Candidate] | None = None
    ) -> Placement:
        """Place one footprint (given in its own frame) on the first sheet that holds it."""
        candidates = self.candidates(footprint) if candidates is None else candidates
        key = tuple(c.key for c in candidates)
        for sheet_index, state in enumerate(self.sheets):
            if key in state.misses:  # a translate of this footprint found no room here, and nothing changed
                continue
            best = self._best_on(state, candidates)
            if best is not None:
                return self._commit(index, sheet_index, state, *best)
            state.misses.add(key)
        state = self._empty_sheet()
        best = self._best_on(state, candidates)
        if best is None:
            self.check_fits(footprint, name or f"#{index}")
            raise AssertionError("unreachable")  # pragma: no cover
        self.sheets.append(state)
        return self._commit(index, len(self.sheets) - 1, state, *best)

    def place_classes(
        self, footprints: Sequence[shapely.Polygon], groups: Sequence[tuple[object, Sequence[int]]]
    ) -> dict[int, Placement]:
        """Place classes of congruent footprints as lattices of units (see :mod:`cutfiles.lattice`).

        Sheet by sheet (those already used first, then new ones), the lattice of
        any class, at any anchor in any free component, that scores most (part
        area, weighted by :class:`_ClassPlan`) clear of everything on the sheet
        (checked exactly) is placed, and again, until no unit of any class fits
        (the first move by look-ahead, :meth:`_fill_sheet`); then the next sheet. So the
        strips a lattice leaves (row ends, the last rows) take units of other
        orientations or other classes. ``groups`` pairs each class (a
        :class:`cutfiles.lattice.Congruence`, mapping its representative onto
        its members) with its indices in placing order. Members of a class
        that no lattice fits are left out of the result (placed one by one).
        """
        from cutfiles.lattice import unit_lattices

        plans = []
        usable = (self.usable[2] - self.usable[0]) * (self.usable[3] - self.usable[1])
        for congruence, members in groups:
            rep = footprints[int(congruence.members[0])]
            grown = shapely.Polygon(rep.exterior).buffer(
                self.spacing / 2 + congruence.deviation, join_style="mitre", mitre_limit=MITRE_LIMIT
            )
            outline = ring(np.asarray(grown.exterior.coords))
            lattices = unit_lattices(convex_pieces(shapely.Polygon(outline)), self.usable)
            if lattices and lattices[0].per_sheet > 0:
                where = {int(m): k for k, m in enumerate(congruence.members)}
                density = lattices[0].per_sheet * float(grown.area) / usable
                plans.append(_ClassPlan(congruence, outline, lattices, where, [int(m) for m in members],
                                        float(rep.area) / density**_HARD_WEIGHT))
        out: dict[int, Placement] = {}
        sheet_index = 0
        while any(plan.todo for plan in plans):
            if sheet_index == len(self.sheets):
                self.sheets.append(self._empty_sheet())
            state, plans, placed = self._fill_sheet(sheet_index, self.sheets[sheet_index], plans)
            self.sheets[sheet_index] = state
            out.update(placed)
            if not state.pieces:  # pragma: no cover - every plan's lattice holds a unit on an empty sheet
                self.sheets.pop()
                break
            sheet_index += 1
        return out

    def _fill_sheet(self, sheet_index: int, state: _SheetState, plans: list["_ClassPlan"]):
        """Fill one sheet with lattices: each of the ``_LOOKAHEAD`` best first placements, completed greedily.

        Each is also tried with its top ``_ROWS_LEFT_OFF`` rows (or fewer)
        left off: the strip then left may take whole rows of other classes, of
        other heights (Miura plies at 3 mm: 16 rows 21.8 mm high and one 30.4 mm
        high leave 14 mm of a 393 mm sheet, 15 and two leave 5 mm).

        Returns:
            ``(sheet state, plans, placements)`` of the completion that scored most (:class:`_ClassPlan`).
        """
        best = None
        moves = self._best_lattices(state, plans, _LOOKAHEAD)
        for plan, unit, pos in list(moves):  # each with its top rows left off: the strip may take other rows
            ys = np.unique(np.round(pos[:, 1], 6))
            moves += [(plan, unit, pos[np.round(pos[:, 1], 6) <= ys[-1 - drop]])
                      for drop in range(1, min(_ROWS_LEFT_OFF, len(ys) - 1) + 1)]
        for first in moves or [None]:
            trial_state, trial_plans = state.copy(), [plan.copy() for plan in plans]
            placed: dict[int, Placement] = {}
            move = None if first is None else (trial_plans[plans.index(first[0])], *first[1:])
            while move is not None:
                placed.update(self._put_units(sheet_index, trial_state, *move))
                move = (self._best_lattices(trial_state, trial_plans, 1) or [None])[0]
            area = sum(plan.score * (len(plan.todo) - len(t.todo)) for plan, t in zip(plans, trial_plans))
            if best is None or area > best[0] + 1e-9:
                best = (area, trial_state, trial_plans, placed)
        return best[1:]

    def _best_lattices(self, state: _SheetState, plans: Sequence["_ClassPlan"], count: int):
        """Up to ``count`` moves ``(plan, unit, positions (N, 2))`` scoring most (:class:`_ClassPlan`), best first.

        One move per (class, lattice, anchor): the best of its shifts; moves
        with the same positions are one. An empty sheet takes each lattice as
        computed for the usable box. On a used one each free component's box is
        tried with each lattice flush with its corners and shifted within a
        cell, and the boxes at the corners of its outline
        (:func:`cutfiles.lattice.corner_boxes`). Components are taken by the
        parts their area could hold, largest first, until that bound falls
        below the moves found; positions whose unit has a vertex outside the
        free space are dropped (cheap), the rest checked exactly
        (:meth:`_clear`). A class's last units are offered both in columns from
        the left and in rows from the bottom (the strip left is then as wide as
        the sheet, and its rows as long); ties go to the block reaching least
        far right (columns) or up (rows).
        """
        from cutfiles.lattice import anchored_positions

        live = [plan for plan in plans if plan.todo]
        if not live:
            return []
        best: dict[tuple, tuple] = {}  # key -> (score, reach, plan, unit, positions)
        seen: set[tuple] = set()

        def floor_score() -> float:
            if len(best) < count:
                return -np.inf
            return sorted((b[0] for b in best.values()), reverse=True)[count - 1]

        def offer(p: int, key: tuple, lat, pos: NDArray, exact: bool) -> None:
            plan, unit = live[p], lat.unit
            if not len(pos) or min(len(pos) * len(unit.angles), len(plan.todo)) * plan.score < floor_score():
                return
            if not exact:
                pos = pos[self._clear(state, unit, pos)]
            needed = -(-len(plan.todo) // len(unit.angles))
            orders = [pos[:needed]]
            if len(pos) > needed:  # a class's last units: in columns from the left, or in rows from the bottom
                orders.append(pos[np.lexsort((pos[:, 0], np.round(pos[:, 1], 6)))][:needed])
            for rows, pos in enumerate(orders):
                placed = min(len(pos) * len(unit.angles), len(plan.todo))
                if not placed:
                    continue
                ident = (p, id(lat), rows, len(pos), *np.round(pos[0], 6))
                if ident in seen:
                    continue
                seen.add(ident)
                reach = float((pos[:, rows] + unit.bounds[2 + rows]).max())  # how far right (columns), up (rows)
                score = (placed * plan.score, -reach)
                if (*key, rows) not in best or score > best[(*key, rows)][:2]:
                    best[(*key, rows)] = (*score, plan, unit, pos)

        if not state.pieces:
            moves = sorted(((min(lat.per_sheet, len(plan.todo)) * plan.score, p, lat)
                            for p, plan in enumerate(live) for lat in plan.lattices), key=lambda t: -t[0])
            for bound, p, lat in moves:
                if bound < floor_score():
                    break
                offer(p, (p, id(lat)), lat, lat.positions, True)
        else:
            usable = np.asarray(self.usable)
            boxes = np.column_stack([np.maximum(state.free_bounds[:, :2], usable[:2]),
                                     np.minimum(state.free_bounds[:, 2:], usable[2:])])
            free, corners = state.free_shape(), state.corner_boxes()
            groups = []  # (bound on the score, plan, lattice, free component)
            for p, plan in enumerate(live):
                for lat in plan.lattices[:_PARTIAL_LATTICES]:
                    unit = lat.unit
                    size = unit.bounds[2:] - unit.bounds[:2]
                    room = ((boxes[:, 2:] - boxes[:, :2] >= size - _TOL).all(axis=1)
                            & (state.free_area >= unit.area * (1 - 1e-9)))
                    per_part = unit.area / len(unit.angles)
                    for k in np.flatnonzero(room):
                        parts = min(len(plan.todo), int(state.free_area[k] / per_part + 1e-9))
                        groups.append((parts * plan.score, p, lat, int(k)))
            groups.sort(key=lambda g: -g[0])
            for bound, p, lat, k in groups:
                if bound < floor_score():
                    break
                unit = lat.unit
                size = unit.bounds[2:] - unit.bounds[:2]
                sets = [((id(lat), k), pos) for pos in anchored_positions(lat, boxes[k])]
                for c, (sub, corner) in enumerate(corners[k]):
                    sub = np.r_[np.maximum(sub[:2], usable[:2]), np.minimum(sub[2:], usable[2:])]
                    if (sub[2:] - sub[:2] >= size - _TOL).all():
                        sets += [((id(lat), k, c), pos) for pos in anchored_positions(lat, sub, (corner,), None)]
                sets = [(key, _inside_free(free, unit.vertices, pos)) for key, pos in sets]
                for key, pos in sorted(sets, key=lambda t: -len(t[1])):
                    offer(p, (p, *key), lat, pos, False)
        ranked = sorted(best.values(), key=lambda b: b[:2], reverse=True)
        return [b[2:] for b in ranked[:count]]

    def _put_units(self, sheet_index: int, state: _SheetState, plan: "_ClassPlan", unit, positions: NDArray
                   ) -> dict[int, Placement]:
        """Place a class's members, in order, as the copies of ``unit`` at ``positions``; cut them from the sheet."""
        out: dict[int, Placement] = {}
        used_pieces, used_outlines = [], []
        congruence = plan.congruence
        for p in positions:
            for copy in range(len(unit.angles)):
                if not plan.todo:
                    break
                m = plan.todo.pop(0)
                k = plan.where[m]
                turn = float(unit.angles[copy])  # the representative at R(turn) rep + offset
                offset = unit.offsets[copy] + p
                angle = (turn - float(congruence.angles[k])) % 360.0
                out[m] = Placement(m, sheet_index, angle,
                                   tuple(float(v) for v in offset - rotation(angle) @ congruence.offsets[k]))
                used_outlines.append(plan.outline @ rotation(turn).T + offset)
                used_pieces += [q + p for q, c in zip(unit.pieces, unit.copy_of_piece) if c == copy]
        for q in used_pieces:
            state.pieces.append(convex_edges(q))
            state.piece_bounds.append(np.concatenate([q.min(axis=0), q.max(axis=0)]))
        state.cut(shapely.union_all(shapely.polygons(used_outlines), grid_size=SNAP_GRID))
        return out

    def _clear(self, state: _SheetState, unit, positions: NDArray) -> NDArray:
        """(N,) whether the unit at each position stays off every placed piece (exact, no GEOS)."""
        b = np.array(state.piece_bounds).reshape(-1, 4)
        ub = unit.bounds
        boxes = np.column_stack([positions + ub[:2], positions + ub[2:]])
        hit = (
            (b[None, :, 0] < boxes[:, None, 2] - _TOL) & (b[None, :, 2] > boxes[:, None, 0] + _TOL)
            & (b[None, :, 1] < boxes[:, None, 3] - _TOL) & (b[None, :, 3] > boxes[:, None, 1] + _TOL)
        )
        ks, ps = np.nonzero(hit)
        clear = np.ones(len(positions), dtype=bool)
        if not len(ks):
            return clear
        used, ia = np.unique(ps, return_inverse=True)
        m = len(unit.pieces)
        sa, ea, aa = (a[used] for a in state.stacked())
        sb, eb, ab = _stack([convex_edges(-q) for q in unit.pieces])
        a_idx, b_idx = np.repeat(np.arange(len(used)), m), np.tile(np.arange(m), len(used))
        rings = no_fit_vertices((sa[a_idx], ea[a_idx], aa[a_idx]), (sb[b_idx], eb[b_idx], ab[b_idx]))
        pair_k = np.repeat(ks, m)
        ring_of = (ia[:, None] * m + np.arange(m)[None]).ravel()
        inside = inside_convex(positions[pair_k], rings[ring_of], _TOL)
        clear[pair_k[inside]] = False
        return clear

    def _commit(self, index: int, sheet: int, state: _SheetState, cand: _Candidate, offset: NDArray) -> Placement:
        state.cut(shapely.Polygon(cand.coords + offset))
        for piece in cand.pieces:
            q = piece + offset
            state.pieces.append(convex_edges(q))
            state.piece_bounds.append(np.concatenate([q.min(axis=0), q.max(axis=0)]))
        return Placement(index, sheet, float(cand.angle), (float(offset[0]), float(offset[1])))

    def _best_on(self, state: _SheetState, candidates: list[_Candidate]) -> tuple[_Candidate, NDArray] | None:
        """Best (candidate, origin) on a sheet, or None."""
        bounds, areas, parents = state.regions(candidates[0].level)
        if not len(bounds):
            return None  # no room for the footprint's core anywhere on this sheet
        free_area = state.free_area[parents]
        ux0, uy0, ux1, uy1 = self.usable
        trials = []  # (candidate index, eroded component, window)
        for ci, cand in enumerate(candidates):
            bx0, by0, bx1, by1 = cand.bounds
            kx0, ky0, kx1, ky1 = cand.core_bounds
            windows = np.column_stack([
                np.maximum(ux0 - bx0, bounds[:, 0] - kx0),
                np.maximum(uy0 - by0, bounds[:, 1] - ky0),
                np.minimum(ux1 - bx1, bounds[:, 2] - kx1),
                np.minimum(uy1 - by1, bounds[:, 3] - ky1),
            ])
            ok = (
                (free_area >= cand.area * (1 - 1e-9) - 1e-6)
                & (areas >= cand.core_area * (1 - 1e-9) - 1e-6)
                & (windows[:, 2] >= windows[:, 0] - _TOL)
                & (windows[:, 3] >= windows[:, 1] - _TOL)
            )
            trials += [(ci, int(j), windows[j]) for j in np.flatnonzero(ok)]
        if not trials:
            return None
        piece_bounds = np.array(state.piece_bounds).reshape(-1, 4)
        placed_sets = []
        for _, j, _ in trials:
            fx0, fy0, fx1, fy1 = state.free_bounds[parents[j]]
            placed_sets.append(
                np.flatnonzero(
                    (piece_bounds[:, 0] <= fx1 + _TOL)
                    & (piece_bounds[:, 2] >= fx0 - _TOL)
                    & (piece_bounds[:, 1] <= fy1 + _TOL)
                    & (piece_bounds[:, 3] >= fy0 - _TOL)
                )
                if len(piece_bounds)
                else np.zeros(0, dtype=np.int64)
            )
        points = bottom_left_points(
            np.array([w for _, _, w in trials]),
            state.pieces,
            placed_sets,
            [candidates[ci].pieces for ci, _, _ in trials],
            piece_bounds,
        )
        checked = np.zeros(len(trials), dtype=bool)
        while True:
            feasible = np.flatnonzero(np.isfinite(points[:, 0]))
            if not len(feasible):
                return None
            left = np.array([candidates[trials[k][0]].bounds[0] for k in feasible]) + points[feasible, 0]
            bottom = np.array([candidates[trials[k][0]].bounds[1] for k in feasible]) + points[feasible, 1]
            k = feasible[np.lexsort((np.round(bottom, 6), np.round(left, 6)))[0]]
            cand = candidates[trials[k][0]]
            if not self._overlaps_placed(state, piece_bounds, cand, points[k]):
                return cand, points[k]
            if checked[k]:  # wrong even snap-rounded: give the trial up
                points[k] = np.nan
                continue
            # GEOS's floating overlay missed an NFP here: solve this trial again, snap-rounded
            checked[k] = True
            points[k] = bottom_left_points(
                trials[k][2][None], state.pieces, [np.arange(len(state.pieces))], [cand.pieces], piece_bounds,
                grid_size=SNAP_GRID,
            )[0]

    def _overlaps_placed(self, state: _SheetState, b: NDArray, cand: _Candidate, origin: NDArray) -> bool:
        """Whether ``cand`` at ``origin`` overlaps a placed piece (boxes ``b`` (P, 4)) by more than ``_TOL``.

        Exact, no GEOS: the origin against the convex NFPs of the pieces whose boxes meet.
        """
        if not state.pieces:
            return False
        box = np.asarray(cand.bounds) + np.tile(origin, 2)
        near = np.flatnonzero(
            (b[:, 0] < box[2] - _TOL) & (b[:, 2] > box[0] + _TOL) & (b[:, 1] < box[3] - _TOL) & (b[:, 3] > box[1] + _TOL)
        )
        if not len(near):
            return False
        m = len(cand.pieces)
        sa, ea, aa = _stack([state.pieces[i] for i in near])
        sb, eb, ab = _stack([convex_edges(-p) for p in cand.pieces])
        a_idx, b_idx = np.repeat(np.arange(len(near)), m), np.tile(np.arange(m), len(near))
        verts = no_fit_vertices((sa[a_idx], ea[a_idx], aa[a_idx]), (sb[b_idx], eb[b_idx], ab[b_idx]))
        return bool(inside_convex(np.asarray(origin, dtype=np.float64), verts, _TOL).any())


def _inside_free(free: shapely.Geometry, vertices: NDArray, positions: NDArray) -> NDArray:
    """The positions (N, 2) at which every vertex (V, 2) of a unit lies in ``free`` (vertex by vertex)."""
    for v in vertices:
        if not len(positions):
            break
        positions = positions[shapely.contains_xy(free, positions[:, 0] + v[0], positions[:, 1] + v[1])]
    return positions


def _area(coords: NDArray) -> float:
    x, y = coords[:, 0], coords[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def convex_edges(piece: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """A convex CCW ring as (start vertex (2,), edge vectors (n, 2), edge angles (n,) in [0, 2pi)).

    The ring starts at its lowest (then leftmost) vertex, so its edge angles increase.
    """
    start = np.lexsort((piece[:, 0], piece[:, 1]))[0]
    p = np.roll(piece, -start, axis=0)
    edges = np.roll(p, -1, axis=0) - p
    angles = np.mod(np.arctan2(edges[:, 1], edges[:, 0]), 2 * np.pi)
    return p[0], edges, angles


def _stack(items: Sequence[tuple[NDArray, NDArray, NDArray]]) -> tuple[NDArray, NDArray, NDArray]:
    """Stack convex edge lists, padding with zero edges (angle 0): (P, 2), (P, W, 2), (P, W)."""
    width = max(len(e) for _, e, _ in items)
    starts = np.array([s for s, _, _ in items])
    edges = np.zeros((len(items), width, 2))
    angles = np.zeros((len(items), width))
    for i, (_, e, a) in enumerate(items):
        edges[i, : len(e)] = e
        angles[i, : len(a)] = a
    return starts, edges, angles


def _piece_box(start: NDArray, edges: NDArray) -> NDArray:
    """Box (4,) ``x0 y0 x1 y1`` of a convex ring given as (start (2,), edge vectors (n, 2))."""
    v = start + np.cumsum(edges, axis=0)
    return np.concatenate([np.minimum(v.min(axis=0), start), np.maximum(v.max(axis=0), start)])


def no_fit_polygons(placed: tuple[NDArray, NDArray, NDArray], moving: tuple[NDArray, NDArray, NDArray]) -> NDArray:
    """NFPs of C pairs of convex pieces as (C,) shapely polygons; see :func:`no_fit_vertices`."""
    return shapely.polygons(no_fit_vertices(placed, moving))


def no_fit_vertices(placed: tuple[NDArray, NDArray, NDArray], moving: tuple[NDArray, NDArray, NDArray]) -> NDArray:
    """NFPs ``A (+) (-B)`` of C pairs of convex pieces, as (C, W, 2) counter-clockwise rings.

    The Minkowski sum of two convex polygons: their edge vectors merged by
    angle, chained from the sum of their lowest vertices; O(n + m) per pair,
    vectorised over pairs. ``placed`` holds A's stacked edge lists and
    ``moving`` those of -B (see :func:`convex_edges`, :func:`_stack`).
    ``NFP(A, B)`` holds the origins of B at which B's interior meets A's.
    """
    sa, ea, aa = placed
    sb, eb, ab = moving
    edges = np.concatenate([ea, eb], axis=1)
    order = np.argsort(np.concatenate([aa, ab], axis=1), axis=1, kind="stable")
    steps = np.take_along_axis(edges, order[:, :, None], axis=1)
    chain = np.cumsum(steps, axis=1)
    return np.concatenate([np.zeros((len(chain), 1, 2)), chain[:, :-1]], axis=1) + (sa + sb)[:, None, :]


def inside_convex(points: NDArray, rings: NDArray, tol: float) -> NDArray:
    """Whether each point lies inside its convex CCW ring by more than ``tol``.

    Args:
        points: (C, 2) points, or one (2,) point for every ring.
        rings: (C, W, 2) convex counter-clockwise rings; repeated vertices
            (zero edges, as :func:`_stack` pads) are ignored.
        tol: least distance from every edge line, mm.

    Returns:
        (C,) bool.
    """
    edges = np.roll(rings, -1, axis=1) - rings
    length = np.hypot(edges[..., 0], edges[..., 1])
    rel = np.asarray(points)[..., None, :] - rings
    cross = edges[..., 0] * rel[..., 1] - edges[..., 1] * rel[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        side = np.where(length > 0, cross / length, np.inf)
    return (side > tol).all(axis=1)


def bottom_left_points(
    windows: NDArray,
    placed: Sequence[NDArray],
    placed_sets: Sequence[NDArray],
    moving_sets: Sequence[Sequence[NDArray]],
    placed_bounds: NDArray | None = None,
    grid_size: float | None = None,
) -> NDArray:
    """Lowest-x (then lowest-y) feasible origin of each of T trials, all at once.

    Args:
        windows: (T, 4) ``x0 y0 x1 y1`` boxes of origins to search.
        placed: convex pieces already on the sheet (sheet frame), as :func:`convex_edges`.
        placed_sets: per trial, indices into ``placed`` of the pieces to avoid.
        moving_sets: per trial, the moving footprint's convex pieces (its frame).
        placed_bounds: (P, 4) boxes ``x0 y0 x1 y1`` of ``placed``; computed when None.
        grid_size: snap-rounded overlay on this grid (mm), robust but slower; None: floating.

    Returns:
        (T, 2) origins, NaN where a trial has no feasible origin.
    """
    t_count = len(windows)
    lo = windows[:, :2].copy()
    hi = np.maximum(windows[:, 2:], lo)  # a window degenerate within tolerance
    grow = np.where(hi - lo < 1e-9, 1e-9, 0.0)
    boxes = shapely.box(lo[:, 0] - grow[:, 0], lo[:, 1] - grow[:, 1], hi[:, 0] + grow[:, 0], hi[:, 1] + grow[:, 1])
    # every (trial, placed piece, moving piece) combination
    trial_of, a_idx, b_ref = [], [], []
    moving_all: list[NDArray] = []
    for t, (pset, mset) in enumerate(zip(placed_sets, moving_sets)):
        base = len(moving_all)
        moving_all.extend(mset)
        if len(pset):
            trial_of.append(np.repeat(t, len(pset) * len(mset)))
            a_idx.append(np.repeat(pset, len(mset)))
            b_ref.append(np.tile(np.arange(base, base + len(mset)), len(pset)))
    regions = boxes.copy()
    if trial_of:
        trial_of_a = np.concatenate(trial_of)
        a_all = np.concatenate(a_idx)
        b_all = np.concatenate(b_ref)
        # NFP(A, B) lies in the box [min A - max B, max A - min B]: pairs whose box misses the
        # trial's window cannot meet it, so their NFPs are never built (the exact test follows)
        if placed_bounds is None:
            placed_bounds = np.array([_piece_box(start, e) for start, e, _ in placed]).reshape(-1, 4)
        a_box = np.asarray(placed_bounds)[a_all]
        b_box = np.array([np.concatenate([p.min(axis=0), p.max(axis=0)]) for p in moving_all])[b_all]
        win = np.column_stack([lo - grow, hi + grow])[trial_of_a]
        near = (
            (a_box[:, 0] - b_box[:, 2] <= win[:, 2] + _TOL)
            & (a_box[:, 2] - b_box[:, 0] >= win[:, 0] - _TOL)
            & (a_box[:, 1] - b_box[:, 3] <= win[:, 3] + _TOL)
            & (a_box[:, 3] - b_box[:, 1] >= win[:, 1] - _TOL)
        )
        trial_of_a, a_all, b_all = trial_of_a[near], a_all[near], b_all[near]
    if trial_of and len(trial_of_a):
        used = np.unique(a_all)
        sa, ea, aa = _stack([placed[i] for i in used])
        ia = np.searchsorted(used, a_all)
        sb, eb, ab = _stack([convex_edges(-p) for p in moving_all])
        nfps = no_fit_polygons((sa[ia], ea[ia], aa[ia]), (sb[b_all], eb[b_all], ab[b_all]))
        meets = shapely.intersects(nfps, boxes[trial_of_a])
        trial_of_a, nfps = trial_of_a[meets], nfps[meets]
        order = np.argsort(trial_of_a, kind="stable")
        trial_of_a, nfps = trial_of_a[order], nfps[order]
        starts = np.searchsorted(trial_of_a, np.arange(t_count + 1))
        counts = np.diff(starts)
        many = np.flatnonzero(counts > _MANY)
        for t in many:  # one union for crowded trials
            regions[t] = shapely.difference(
                regions[t], shapely.union_all(nfps[starts[t] : starts[t + 1]], grid_size=grid_size), grid_size=grid_size
            )
        # successive differences, vectorised across the other trials
        few = counts.copy()
        few[many] = 0
        for step in range(int(few.max(initial=0))):
            ts = np.flatnonzero(few > step)
            regions[ts] = shapely.difference(regions[ts], nfps[starts[ts] + step], grid_size=grid_size)
    out = np.full((t_count, 2), np.nan)
    coords, which = shapely.get_coordinates(regions, return_index=True)
    if len(coords):
        order = np.lexsort((coords[:, 1], np.round(coords[:, 0], 6), which))
        first = order[np.r_[True, which[order][1:] != which[order][:-1]]]
        out[which[first]] = np.clip(coords[first], lo[which[first]], hi[which[first]])
    return out


def nest(
    footprints: Sequence[shapely.Polygon],
    sheet: tuple[float, float],
    *,
    spacing: float,
    margin: float,
    rotations: Sequence[float] = QUARTER_TURNS,
    min_area_rect: bool = True,
    names: Sequence[str] | None = None,
    order: Sequence[int] | None = None,
    lattice: bool = True,
) -> tuple[list[Placement], int]:
    """Nest footprints onto as many sheets as needed.

    Args:
        footprints: outlines to keep apart, each in its own frame (holes ignored), mm.
        sheet: (width, height), mm.
        spacing: least gap between footprints, mm.
        margin: least gap to the sheet edge, mm.
        rotations: rotations tried, degrees, in each footprint's frame (the first two also aligned).
        min_area_rect: also try the frame aligning the minimum-area rectangle with x.
        names: names for error messages (default ``#i``).
        order: placing order; default by decreasing area (stable).
        lattice: pack each class of at least :data:`cutfiles.lattice.LATTICE_MIN`
            congruent footprints as a lattice (:mod:`cutfiles.lattice`), all of it
            when its first member's turn comes; False: one by one.

    Returns:
        ``(placements, number of sheets)``, placements in input order.

    Raises:
        InputError: a footprint that fits no empty sheet (naming it, its size
            and the sheet's), checked for all before any is placed.
    """
    names = [f"#{i}" for i in range(len(footprints))] if names is None else list(names)
    nester = Nester(sheet, spacing=spacing, margin=margin, rotations=rotations, min_area_rect=min_area_rect)
    class_of: dict[int, int] = {}
    classes = []
    if lattice:
        from cutfiles.lattice import LATTICE_MIN, congruence_classes

        classes = congruence_classes([ring(np.asarray(fp.exterior.coords)) for fp in footprints])
        class_of = {int(m): c for c, cl in enumerate(classes) if len(cl.members) >= LATTICE_MIN for m in cl.members}
    reps = {int(cl.members[0]) for cl in classes}
    candidates: dict[int, list[_Candidate]] = {}
    for i, (fp, name) in enumerate(zip(footprints, names)):
        if i not in class_of or i in reps:  # a lattice's members fit where its representative (grown) does
            candidates[i] = nester.candidates(fp)
            nester.check_fits(fp, name, candidates[i])
    if order is None:
        areas = np.array([fp.area for fp in footprints])
        order = np.argsort(-areas, kind="stable")
    order = [int(i) for i in order]
    placements: dict[int, Placement] = {}
    for i in order:
        if i in placements:
            continue
        if i in class_of:  # every lattice class, largest total area first, when the first member's turn comes
            lattice_classes = sorted(set(class_of.values()),
                                     key=lambda c: -sum(footprints[int(m)].area for m in classes[c].members))
            groups = [(classes[c], [j for j in order if class_of.get(j) == c]) for c in lattice_classes]
            placements.update(nester.place_classes(footprints, groups))
            class_of = {}
            if i in placements:
                continue
        placements[i] = nester.place(i, footprints[i], names[i], candidates.get(i))
    return [placements[i] for i in range(len(footprints))], len(nester.sheets)

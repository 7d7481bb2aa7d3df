"""Fold maps: the flat sheet, its fold hints and constraints; JSON reading and validation.

JSON form (lengths in ``unit``, angles in degrees)::

    {
      "boundary": [[x, y], ...],              outer boundary, a simple polygon
      "holes": [[[x, y], ...], ...],           optional, inside the boundary, disjoint
      "folds": [{"points": [[x, y], ...],      a polyline inside the sheet
                 "magnitude": deg,             [-180, 180], valley positive
                 "sharpness": s}],             [0, 1], 1 sharp (default), 0 soft
      "max_width": d,                          soft fold region half-width is (1 - s) d
      "resolution": h,                         target mesh edge length
      "stitches": [{"a": [[x, y], [x, y]],     two boundary arcs sewn together,
                    "b": [[x, y], [x, y]]}],   a[0] to b[0] and a[1] to b[1]
      "pins": [{"at": [x, y], "to": [x, y, z]}],  vertices held in place
      "unit": "mm"
    }

A stitch arc runs along the boundary ring that holds both of its end points,
the shorter way round; points at equal fractions of arc length are sewn
together. A pin holds the sheet's point ``at`` at the 3D position ``to``
(default ``[x, y, 0]``).

Defaults: ``max_width`` a tenth of the shorter side of the bounding box;
``resolution`` the edge length that gives about :data:`DEFAULT_VERTICES`
vertices. Malformed input raises :class:`~fabkit.errors.FileFormatError`
naming the key and index (``folds[2].magnitude``); geometry that cannot be
meshed (a self-intersecting boundary, a fold that leaves the sheet) raises
:class:`~fabkit.errors.InputError` naming the item and a point.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit import limits
from fabkit.errors import FileFormatError, InputError
from fabkit.io import validate
from fabkit.io.jsonfile import read_json
from fabkit.model import readonly

PathLike = Union[str, os.PathLike]

DEFAULT_VERTICES = 2000
"""About how many mesh vertices the default resolution gives."""
DEFAULT_WIDTH_FRACTION = 0.1
"""Default ``max_width`` as a fraction of the shorter bounding-box side."""
RELATIVE_SNAP = 1e-7
"""Points closer than this fraction of the bounding-box diagonal are one point."""

KNOWN_KEYS = frozenset({"boundary", "holes", "folds", "max_width", "resolution", "stitches", "pins", "unit"})




@dataclass(frozen=True, eq=False)
class FoldHint:
    """One fold hint: a polyline with its magnitude and sharpness.

    Attributes:
        points: (P, 2) polyline vertices, P >= 2.
        magnitude: fold magnitude, radians in ``[-pi, pi]``, valley positive.
        sharpness: ``1`` sharp, ``0`` soft.
    """

    points: NDArray[np.float64]
    magnitude: float
    sharpness: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", readonly(self.points, np.float64))
        object.__setattr__(self, "magnitude", float(self.magnitude))
        object.__setattr__(self, "sharpness", float(self.sharpness))

    @property
    def is_sharp(self) -> bool:
        return self.sharpness >= 1.0

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class Stitch:
    """Two boundary arcs sewn together: ``a[k]`` meets ``b[k]``; each (2, 2)."""

    a: NDArray[np.float64]
    b: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", readonly(self.a, np.float64))
        object.__setattr__(self, "b", readonly(self.b, np.float64))


@dataclass(frozen=True, eq=False)
class Pin:
    """The sheet's point ``at`` (2,) held at the 3D position ``to`` (3,)."""

    at: NDArray[np.float64]
    to: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "at", readonly(self.at, np.float64))
        object.__setattr__(self, "to", readonly(self.to, np.float64))


@dataclass(frozen=True, eq=False)
class FoldMap:
    """A flat sheet with fold hints (the input of soft folding).

    Attributes:
        boundary: (N, 2) outer boundary, counter-clockwise.
        holes: tuple of (H_k, 2) hole boundaries, clockwise.
        folds: the fold hints.
        max_width: ``d``: a fold of sharpness ``s`` spreads over ``(1 - s) d``
            on each side of its hint.
        resolution: target mesh edge length.
        stitches: boundary arcs sewn together.
        pins: points held in place.
        unit: length unit (FOLD ``frame_unit``).
    """

    boundary: NDArray[np.float64]
    holes: tuple[NDArray[np.float64], ...] = ()
    folds: tuple[FoldHint, ...] = ()
    max_width: float | None = None
    resolution: float | None = None
    stitches: tuple[Stitch, ...] = ()
    pins: tuple[Pin, ...] = ()
    unit: str = "mm"

    def __post_init__(self) -> None:
        boundary = np.asarray(self.boundary, dtype=np.float64)
        holes = tuple(np.asarray(h, dtype=np.float64) for h in self.holes)
        boundary = _closed_ring_dropped(boundary)
        holes = tuple(_closed_ring_dropped(h) for h in holes)
        if _signed_area(boundary) < 0:
            boundary = boundary[::-1]
        holes = tuple(h[::-1] if _signed_area(h) > 0 else h for h in holes)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("boundary", readonly(boundary, np.float64))
        set_("holes", tuple(readonly(h, np.float64) for h in holes))
        set_("folds", tuple(self.folds))
        set_("stitches", tuple(self.stitches))
        set_("pins", tuple(self.pins))
        lo, hi = boundary.min(axis=0), boundary.max(axis=0)
        if self.max_width is None:
            set_("max_width", DEFAULT_WIDTH_FRACTION * float(min(hi - lo)))
        if self.resolution is None:
            set_("resolution", edge_length_for(self.area, DEFAULT_VERTICES))
        set_("max_width", float(self.max_width))
        set_("resolution", float(self.resolution))

    # ------------------------------------------------------------ geometry
    @property
    def area(self) -> float:
        """Area of the sheet (boundary less holes)."""
        return _signed_area(self.boundary) + sum(_signed_area(h) for h in self.holes)

    @property
    def diagonal(self) -> float:
        """Length of the bounding-box diagonal."""
        return float(np.hypot(*np.ptp(self.boundary, axis=0)))

    @property
    def snap(self) -> float:
        """Distance below which two points are taken as one."""
        return RELATIVE_SNAP * self.diagonal

    def polygon(self):
        """The sheet as a shapely Polygon."""
        import shapely

        return shapely.Polygon(self.boundary, [h for h in self.holes])

    def with_folds(
        self,
        magnitudes: ArrayLike | None = None,
        sharpness: ArrayLike | None = None,
    ) -> "FoldMap":
        """A copy with new magnitudes (radians) and/or sharpness, one per fold."""
        mags = [f.magnitude for f in self.folds] if magnitudes is None else list(np.broadcast_to(magnitudes, len(self.folds)))
        sharp = [f.sharpness for f in self.folds] if sharpness is None else list(np.broadcast_to(sharpness, len(self.folds)))
        folds = tuple(FoldHint(f.points, m, s) for f, m, s in zip(self.folds, mags, sharp))
        _check_fold_values(folds)
        return replace(self, folds=folds)


def edge_length_for(area: float, vertices: int) -> float:
    """Edge length of an equilateral mesh of about ``vertices`` vertices over ``area``.

    An equilateral triangulation has two triangles of area ``sqrt(3)/4 h^2``
    per vertex.
    """
    return math.sqrt(2.0 * area / (math.sqrt(3.0) * max(int(vertices), 1)))


def _signed_area(ring: NDArray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _closed_ring_dropped(ring: NDArray) -> NDArray:
    """Drop a repeated closing point and consecutive duplicates."""
    if len(ring) >= 2 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if len(ring) >= 2:
        keep = np.ones(len(ring), dtype=bool)
        keep[1:] = np.any(ring[1:] != ring[:-1], axis=1)
        ring = ring[keep]
    return ring


# ----------------------------------------------------------------- parsing
def _points(value: Any, key: str, where: str | None, *, minimum: int, width: int = 2) -> NDArray:
    """(N, width) points: real JSON numbers (not strings or booleans), finite, within the coordinate
    limit (:func:`fabkit.io.validate.number_rows`), at most :data:`fabkit.limits.VERTICES` of them."""
    if not isinstance(value, (list, tuple)):
        raise FileFormatError(f"{key} must be a list of [x, y] points", where=where)
    limits.VERTICES.check(len(value), where=where, what=f"{key}: point count")
    arr = validate.number_rows(list(value), key, where=where)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise FileFormatError(
            f"{key} must be a list of {'[x, y]' if width == 2 else '[x, y, z]'} points", where=where
        )
    if not np.isfinite(arr).all():
        i = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise FileFormatError(f"{key}[{i}] is not finite", where=where)
    if len(arr) < minimum:
        raise FileFormatError(f"{key} needs at least {minimum} points, got {len(arr)}", where=where)
    return arr


def _number(value: Any, key: str, where: str | None, lo: float | None = None, hi: float | None = None,
            positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FileFormatError(f"{key} must be a finite number, got {value!r}", where=where)
    value = float(value)
    if positive and value <= 0:
        raise FileFormatError(f"{key} must be positive, got {value:g}", where=where)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise FileFormatError(f"{key} is {value:g}, outside [{lo:g}, {hi:g}]", where=where)
    return value


def _check_fold_values(folds: Sequence[FoldHint]) -> None:
    for i, f in enumerate(folds):
        if not (math.isfinite(f.magnitude) and abs(f.magnitude) <= math.pi * (1 + 1e-12)):
            raise InputError(f"folds[{i}].magnitude {math.degrees(f.magnitude):g} deg is outside [-180, 180]")
        if not (math.isfinite(f.sharpness) and 0.0 <= f.sharpness <= 1.0):
            raise InputError(f"folds[{i}].sharpness {f.sharpness:g} is outside [0, 1]")


def parse_fold_map(data: Mapping[str, Any], *, where: str | None = None) -> FoldMap:
    """A :class:`FoldMap` from its JSON object (degrees), validated.

    Raises:
        FileFormatError: a missing, ill-typed or out-of-range field, named with
            its index (``folds[2].sharpness``), or an unknown key.
        InputError: geometry that cannot be meshed (see :func:`validate_geometry`).
    """
    if not isinstance(data, Mapping):
        raise FileFormatError("a fold map is a JSON object", where=where)
    unknown = sorted(set(data) - KNOWN_KEYS)
    if unknown:
        raise FileFormatError(
            f"unknown key {unknown[0]!r} (a fold map has {', '.join(sorted(KNOWN_KEYS))})", where=where
        )
    if "boundary" not in data:
        raise FileFormatError("missing key 'boundary'", where=where)
    boundary = _points(data["boundary"], "boundary", where, minimum=3)
    holes_raw = data.get("holes", [])
    if not isinstance(holes_raw, list):
        raise FileFormatError("holes must be a list of polygons", where=where)
    holes = tuple(_points(h, f"holes[{k}]", where, minimum=3) for k, h in enumerate(holes_raw))
    folds_raw = data.get("folds", [])
    if not isinstance(folds_raw, list):
        raise FileFormatError("folds must be a list of fold objects", where=where)
    folds = []
    for i, f in enumerate(folds_raw):
        key = f"folds[{i}]"
        if not isinstance(f, Mapping):
            raise FileFormatError(f"{key} must be an object with points, magnitude, sharpness", where=where)
        extra = sorted(set(f) - {"points", "magnitude", "sharpness"})
        if extra:
            raise FileFormatError(f"{key} has unknown key {extra[0]!r}", where=where)
        for k in ("points", "magnitude"):
            if k not in f:
                raise FileFormatError(f"{key} is missing {k!r}", where=where)
        pts = _points(f["points"], f"{key}.points", where, minimum=2)
        mag = _number(f["magnitude"], f"{key}.magnitude", where, -180.0, 180.0)
        sharp = _number(f.get("sharpness", 1.0), f"{key}.sharpness", where, 0.0, 1.0)
        folds.append(FoldHint(pts, math.radians(mag), sharp))
    max_width = data.get("max_width")
    if max_width is not None:
        max_width = _number(max_width, "max_width", where, positive=True)
    resolution = data.get("resolution")
    if resolution is not None:
        resolution = _number(resolution, "resolution", where, positive=True)
    stitches = []
    stitches_raw = data.get("stitches", [])
    if not isinstance(stitches_raw, list):
        raise FileFormatError("stitches must be a list of {a, b} objects", where=where)
    for i, s in enumerate(stitches_raw):
        if not isinstance(s, Mapping) or set(s) != {"a", "b"}:
            raise FileFormatError(f"stitches[{i}] must be an object with keys 'a' and 'b'", where=where)
        a = _points(s["a"], f"stitches[{i}].a", where, minimum=2)
        b = _points(s["b"], f"stitches[{i}].b", where, minimum=2)
        for name, arc in (("a", a), ("b", b)):
            if len(arc) != 2:
                raise FileFormatError(f"stitches[{i}].{name} must be two points (the arc's ends)", where=where)
        stitches.append(Stitch(a, b))
    pins = []
    pins_raw = data.get("pins", [])
    if not isinstance(pins_raw, list):
        raise FileFormatError("pins must be a list of {at, to} objects", where=where)
    for i, p in enumerate(pins_raw):
        if not isinstance(p, Mapping) or "at" not in p or set(p) - {"at", "to"}:
            raise FileFormatError(f"pins[{i}] must be an object with 'at' and optional 'to'", where=where)
        at = _points([p["at"]], f"pins[{i}].at", where, minimum=1)[0]
        to = _points([p["to"]], f"pins[{i}].to", where, minimum=1, width=3)[0] if "to" in p else np.r_[at, 0.0]
        pins.append(Pin(at, to))
    unit = data.get("unit", "mm")
    if not isinstance(unit, str) or not unit:
        raise FileFormatError(f"unit must be a non-empty string, got {unit!r}", where=where)
    fold_map = FoldMap(boundary, holes, tuple(folds), max_width, resolution, tuple(stitches), tuple(pins), unit)
    validate_geometry(fold_map, where=where)
    return fold_map


def read_fold_map(path: PathLike) -> FoldMap:
    """Read a fold map from ``.json`` or ``.svg`` (see :mod:`fabkit.softfold.svgmap`)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".svg":
        from fabkit.softfold.svgmap import read_svg_fold_map

        return read_svg_fold_map(path)
    if suffix != ".json":
        raise InputError(f"a fold map is a .json or .svg file, not {suffix or 'no suffix'!r}", where=str(path))
    data = read_json(path)
    return parse_fold_map(data, where=str(path))


def fold_map_dict(fold_map: FoldMap) -> dict[str, Any]:
    """The JSON object of a fold map (degrees), the inverse of :func:`parse_fold_map`."""
    out: dict[str, Any] = {
        "boundary": fold_map.boundary.tolist(),
        "holes": [h.tolist() for h in fold_map.holes],
        "folds": [
            {"points": f.points.tolist(), "magnitude": math.degrees(f.magnitude), "sharpness": f.sharpness}
            for f in fold_map.folds
        ],
        "max_width": fold_map.max_width,
        "resolution": fold_map.resolution,
        "unit": fold_map.unit,
    }
    if fold_map.stitches:
        out["stitches"] = [{"a": s.a.tolist(), "b": s.b.tolist()} for s in fold_map.stitches]
    if fold_map.pins:
        out["pins"] = [{"at": p.at.tolist(), "to": p.to.tolist()} for p in fold_map.pins]
    return out


# ---------------------------------------------------------------- geometry
def _fmt(p: ArrayLike) -> str:
    p = np.asarray(p, dtype=float).ravel()
    return "(" + ", ".join(f"{v:.6g}" for v in p) + ")"


def _ring_problem(ring: NDArray) -> str | None:
    import shapely
    from shapely.validation import explain_validity

    if abs(_signed_area(ring)) <= 0:
        return "has zero area"
    poly = shapely.Polygon(ring)
    if not poly.is_valid:
        return explain_validity(poly).replace("Self-intersection", "crosses itself")
    return None


def validate_geometry(fold_map: FoldMap, *, where: str | None = None) -> None:
    """Raise :class:`InputError` unless the fold map can be meshed.

    Checks: the boundary and holes are simple polygons, holes lie inside the
    boundary and apart; folds have positive length, lie in the sheet and do
    not run along its edge; stitch and pin points lie where they must;
    ``max_width`` and ``resolution`` are positive and the resolution is not
    absurdly fine (more than 5 million triangles).
    """
    import shapely

    _check_fold_values(fold_map.folds)
    problem = _ring_problem(fold_map.boundary)
    if problem:
        raise InputError(f"boundary {problem}", where=where)
    outer = shapely.Polygon(fold_map.boundary)
    hole_polys = []
    for k, h in enumerate(fold_map.holes):
        problem = _ring_problem(h)
        if problem:
            raise InputError(f"holes[{k}] {problem}", where=where)
        hp = shapely.Polygon(h)
        if not outer.contains(hp):
            bad = next((p for p in h if not outer.contains(shapely.Point(p))), h[0])
            raise InputError(f"holes[{k}] is not inside the boundary (point {_fmt(bad)})", where=where)
        for j, other in enumerate(hole_polys):
            if hp.intersects(other):
                p = shapely.get_coordinates(hp.intersection(other).representative_point())[0]
                raise InputError(f"holes[{j}] and holes[{k}] overlap or touch near {_fmt(p)}", where=where)
        hole_polys.append(hp)
    if not (fold_map.max_width > 0 and math.isfinite(fold_map.max_width)):
        raise InputError(f"max_width must be positive, got {fold_map.max_width:g}", where=where)
    h = fold_map.resolution
    if not (h > 0 and math.isfinite(h)):
        raise InputError(f"resolution must be positive, got {h:g}", where=where)
    # compared through the finest resolution allowed: h * h underflows to 0 for h = 1e-300
    finest = math.sqrt(4 * fold_map.area / (math.sqrt(3) * limits.TRIANGLES.value))
    if h < finest:
        triangles = limits.TRIANGLES.value * (finest / h) ** 2 if finest / h < 1e150 else math.inf
        raise InputError(
            f"resolution {h:g} gives {f'about {triangles:.3g}' if math.isfinite(triangles) else 'countless'} "
            f"triangles, over the limit of "
            f"{limits.TRIANGLES.value:.3g}: use a coarser resolution ({limits.TRIANGLES.how_to_raise})",
            where=where,
        )
    sheet = fold_map.polygon()
    tol = fold_map.snap
    grown = sheet.buffer(10 * tol)
    rings = shapely.MultiLineString([np.vstack([r, r[:1]]) for r in (fold_map.boundary, *fold_map.holes)])
    if fold_map.folds:
        # every fold at once; the first fold with a problem is reported, its checks in this order
        sizes = [len(f.points) for f in fold_map.folds]
        lines = shapely.linestrings(
            np.concatenate([f.points for f in fold_map.folds]), indices=np.repeat(np.arange(len(sizes)), sizes)
        )
        short = np.array([np.linalg.norm(np.diff(f.points, axis=0), axis=1).sum() <= tol for f in fold_map.folds])
        shapely.prepare(grown)
        leaves = ~short & ~shapely.covers(grown, lines)
        edge_band = rings.buffer(tol)
        along = shapely.intersection(lines, edge_band)
        runs = ~short & ~leaves & (shapely.length(along) > max(100 * tol, 1e-3 * h))
        bad = np.flatnonzero(short | leaves | runs)
        if len(bad):
            i = int(bad[0])
            if short[i]:
                raise InputError(f"folds[{i}] has zero length", where=where)
            if leaves[i]:
                outside = lines[i].difference(grown)
                p = shapely.get_coordinates(outside.representative_point() if not outside.is_empty else lines[i])[0]
                raise InputError(f"folds[{i}] leaves the sheet near {_fmt(p)}", where=where)
            p = shapely.get_coordinates(along[i].representative_point())[0]
            raise InputError(f"folds[{i}] runs along the edge of the sheet near {_fmt(p)}", where=where)
    for i, p in enumerate(fold_map.pins):
        if not grown.covers(shapely.Point(p.at)):
            raise InputError(f"pins[{i}].at {_fmt(p.at)} is not on the sheet", where=where)
    for i, s in enumerate(fold_map.stitches):
        for name, arc in (("a", s.a), ("b", s.b)):
            for k, q in enumerate(arc):
                if rings.distance(shapely.Point(q)) > 10 * tol:
                    raise InputError(f"stitches[{i}].{name}[{k}] {_fmt(q)} is not on the boundary", where=where)

"""Weighted offsets: closed forms, hand cases, and the convex half-plane construction."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from fabkit.errors import InputError
from tests.oracles import area_between, area_outside
from thick_panels.offset import halfplane_offset, polygon_area, weighted_offset

GOLDEN_QUAD = np.array([(0, 0), (100, 0), (120, 80), (10, 70)], dtype=float)
GOLDEN_SPEEDS = np.array([1 / np.tan(np.radians(15)), 0.0, 1 / np.tan(np.radians(30)), 0.0])
GOLDEN_VOLUME = 49581.462


def shifted_line_polygon(polygon: np.ndarray, speeds: np.ndarray, d: float) -> np.ndarray:
    """Offset vertices by intersecting each pair of neighbouring shifted lines (no events)."""
    edge = np.roll(polygon, -1, axis=0) - polygon
    u = edge / np.linalg.norm(edge, axis=1)[:, None]
    n = np.column_stack([-u[:, 1], u[:, 0]])
    c = (n * polygon).sum(axis=1) + speeds * d
    out = []
    for i in range(len(polygon)):
        a = np.array([n[i - 1], n[i]])
        out.append(np.linalg.solve(a, [c[i - 1], c[i]]))
    return np.array(out)


def shoelace(p: np.ndarray) -> float:
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def test_golden_quad_volume_matches_independent_closed_form():
    t = 10.0
    # area is a quadratic polynomial of depth while no edge vanishes: Simpson's rule is exact
    areas = [shoelace(shifted_line_polygon(GOLDEN_QUAD, GOLDEN_SPEEDS, d)) for d in (0, t / 2, t)]
    closed_form = t / 6 * (areas[0] + 4 * areas[1] + areas[2])
    assert closed_form == pytest.approx(GOLDEN_VOLUME, abs=1e-3)
    # and an 8-point Gauss-Legendre quadrature of half-plane clipped areas agrees
    x, w = np.polynomial.legendre.leggauss(8)
    d = t / 2 * (x + 1)
    quad = t / 2 * sum(wi * polygon_area(halfplane_offset(GOLDEN_QUAD, GOLDEN_SPEEDS, di)) for wi, di in zip(w, d))
    assert quad == pytest.approx(GOLDEN_VOLUME, abs=1e-3)
    wave = weighted_offset(GOLDEN_QUAD, GOLDEN_SPEEDS, t)
    assert len(wave.layers) == 1
    assert wave.volume(0, t) == pytest.approx(GOLDEN_VOLUME, abs=1e-3)


def test_setback_is_depth_times_cot_half_delta():
    wave = weighted_offset(GOLDEN_QUAD, GOLDEN_SPEEDS, 10.0)
    (poly,) = wave.polygons(10.0)
    # edge 0 lies on y = 0: its offset sits at y = 10 cot(15 deg)
    assert poly[1, 1] == pytest.approx(10 / np.tan(np.radians(15)))
    assert poly[0, 1] == pytest.approx(10 / np.tan(np.radians(15)))


def test_l_shape_reflex_corner_is_mitred():
    # 20 x 20 square minus its top-right 10 x 10 quadrant, every edge at unit speed
    shape = np.array([(0, 0), (20, 0), (20, 10), (10, 10), (10, 20), (0, 20)], dtype=float)
    wave = weighted_offset(shape, np.ones(6), 6.0)
    for d in (0.5, 1.0, 2.5, 4.0):
        (poly,) = wave.polygons(d)
        assert polygon_area(poly) == pytest.approx((10 - 2 * d) * (30 - 2 * d))
        # the reflex vertex moves along its bisector to (10 - d, 10 - d), not rounded
        assert np.min(np.linalg.norm(poly - (10 - d, 10 - d), axis=1)) < 1e-12
    assert wave.collapse == pytest.approx(5.0)
    assert wave.polygons(5.5) == []


def test_l_shape_single_weighted_edge_next_to_reflex_vertex():
    shape = np.array([(0, 0), (20, 0), (20, 10), (10, 10), (10, 20), (0, 20)], dtype=float)
    speeds = np.array([0, 0, 2.0, 0, 0, 0])  # only edge 2 (y = 10, x in [10, 20]) moves (down)
    wave = weighted_offset(shape, speeds, 3.0)
    (poly,) = wave.polygons(3.0)
    assert polygon_area(poly) == pytest.approx(300 - 10 * 2 * 3.0)
    corners = {tuple(np.round(p, 9) + 0.0) for p in poly}
    assert (10.0, 4.0) in corners and (20.0, 4.0) in corners


def test_dumbbell_splits_into_two_squares():
    # two 10 x 10 squares joined by a neck 2 mm wide: at depth 1 the neck closes
    shape = np.array(
        [(0, 0), (10, 0), (10, 4), (20, 4), (20, 0), (30, 0), (30, 10), (20, 10), (20, 6), (10, 6), (10, 10), (0, 10)],
        dtype=float,
    )
    wave = weighted_offset(shape, np.ones(12), 6.0)
    assert len(wave.polygons(0.5)) == 1
    pieces = wave.polygons(2.0)
    assert len(pieces) == 2
    assert sorted(polygon_area(p) for p in pieces) == pytest.approx([36.0, 36.0])
    assert wave.area(4.0) == pytest.approx(8.0)
    assert wave.collapse == pytest.approx(5.0)
    # before the split: the 12-gon of area 2 (10 - 2d)^2 + 10 (2 - 2d) + 4d^2 ... integrate exactly
    area = lambda d: 2 * (10 - 2 * d) ** 2 + (10 + 2 * d) * (2 - 2 * d)  # noqa: E731  squares + neck
    assert wave.area(0.3) == pytest.approx(area(0.3))
    x, w = np.polynomial.legendre.leggauss(4)
    assert wave.volume(0, 1.0) == pytest.approx(0.5 * sum(wi * area(0.5 * (xi + 1)) for xi, wi in zip(x, w)))
    # after: two squares of side 10 - 2d until they vanish at d = 5
    assert wave.volume(1.0, 6.0) == pytest.approx(2 * (10 - 2 * 1.0) ** 3 / 6)


def test_spike_vanishes_by_edge_events():
    # a 30 x 3 strip with a spike of base 2 and height 5 on its top side
    shape = np.array([(0, 0), (30, 0), (30, 3), (16, 3), (15, 8), (14, 3), (0, 3)], dtype=float)
    wave = weighted_offset(shape, np.ones(7), 1.4)
    half = np.arctan2(1, 5)  # half-angle of the spike's tip
    vanish = 5 / (1 / np.sin(half) - 1)  # tip (speed 1/sin) meets the top line (speed 1)
    assert wave.layers[1].start == pytest.approx(vanish)
    assert wave.area(1.4) == pytest.approx((30 - 2.8) * (3 - 2.8))


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="counter-clockwise"):
        weighted_offset(GOLDEN_QUAD[::-1], np.zeros(4), 1.0)
    with pytest.raises(InputError, match="speed"):
        weighted_offset(GOLDEN_QUAD, np.array([0, -1.0, 0, 0]), 1.0)


def test_collinear_edges_merge_at_the_faster_speed():
    # a square whose bottom side is split in two collinear edges of different speed
    shape = np.array([(0, 0), (5, 0), (10, 0), (10, 10), (0, 10)], dtype=float)
    wave = weighted_offset(shape, np.array([1.0, 2.0, 0, 0, 0]), 1.0)
    assert wave.area(1.0) == pytest.approx(10 * 8)


# ---------------------------------------------------------------- properties
@st.composite
def convex_polygons(draw):
    n = draw(st.integers(3, 8))
    angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=n, max_size=n, unique=True))))
    radius = draw(st.floats(5, 50))
    pts = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    hull = shapely.convex_hull(shapely.multipoints(pts))
    if hull.geom_type != "Polygon" or hull.area < 1.0:
        return None
    ring = np.asarray(hull.exterior.coords)[:-1]
    if shoelace(ring) < 0:
        ring = ring[::-1]
    edges = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    if edges.min() < 1e-3 * radius:
        return None
    speeds = np.array(draw(st.lists(st.floats(0, 5), min_size=len(ring), max_size=len(ring))))
    return ring, speeds


@settings(max_examples=60, deadline=None)
@given(convex_polygons(), st.floats(0.0, 1.0))
def test_convex_offset_is_the_intersection_of_shifted_half_planes(case, fraction):
    if case is None:
        return
    ring, speeds = case
    depth = fraction * 0.5 * float(np.ptp(ring, axis=0).max())
    wave = weighted_offset(ring, speeds, depth)
    expected = halfplane_offset(ring, speeds, depth)
    got = wave.polygons(depth)
    if len(expected) == 0:
        assert wave.area(depth) <= 1e-9 * polygon_area(ring)
        return
    assert len(got) == 1
    a, b = Polygon(got[0]), Polygon(expected)
    assert area_between(a, b) <= 1e-7 * polygon_area(ring)


@st.composite
def star_polygons(draw):
    n = draw(st.integers(5, 10))
    angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * np.pi), min_size=n, max_size=n, unique=True))))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]]))
    if gaps.max() > 0.9 * np.pi or gaps.min() < 0.05:
        return None
    radii = np.array(draw(st.lists(st.floats(3, 10), min_size=n, max_size=n)))
    ring = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    poly = Polygon(ring)
    edges = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    if not poly.is_valid or edges.min() < 0.05 or poly.area < 1.0:
        return None
    speeds = np.array(draw(st.lists(st.floats(0, 3), min_size=n, max_size=n)))
    return ring, speeds


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.floats(0.05, 3.0), st.floats(0.05, 3.0))
def test_nonconvex_offsets_nest_and_stay_inside(case, d1, d2):
    if case is None:
        return
    ring, speeds = case
    lo, hi = sorted((d1, d2))
    wave = weighted_offset(ring, speeds, hi)
    sheet = Polygon(ring)
    shallow = shapely.union_all([Polygon(p) for p in wave.polygons(lo)]) if wave.polygons(lo) else Polygon()
    deep = shapely.union_all([Polygon(p) for p in wave.polygons(hi)]) if wave.polygons(hi) else Polygon()
    tol = 1e-7 * sheet.area
    assert area_outside(deep, shallow) <= tol
    assert area_outside(shallow, sheet) <= tol


@settings(max_examples=30, deadline=None)
@given(star_polygons(), st.floats(0.05, 3.0))
def test_unweighted_offset_lies_inside_the_euclidean_erosion(case, depth):
    if case is None:
        return
    ring, _ = case
    # inside the erosion: every point at least ``depth`` from the sheet's boundary. The nearest
    # boundary point of an interior point is reached across the offset's own boundary, so the
    # exact ring-to-ring distance decides it. (GEOS's negative buffer is no oracle: it came back
    # empty at 2.2 mm for a hexagon whose inscribed circle has radius 2.53 mm.)
    wave = weighted_offset(ring, np.ones(len(ring)), depth)
    sheet = Polygon(ring)
    for p in wave.polygons(depth):
        offset = Polygon(p)
        assert sheet.contains(shapely.Point(p[0]))
        assert shapely.distance(offset.exterior, sheet.exterior) >= depth * (1 - 1e-9)


def test_batch_offsets_are_the_one_layer_wavefronts_bit_for_bit():
    from thick_panels.offset import weighted_offsets

    rng = np.random.default_rng(7)
    polygons, speeds = [], []
    for _ in range(200):
        m = int(rng.integers(3, 8))
        angles = np.sort(rng.uniform(0, 2 * np.pi, m))
        radii = np.full(m, 10.0) if rng.random() < 0.5 else rng.uniform(4, 20, m)  # convex or star-shaped
        polygons.append(np.c_[radii * np.cos(angles), radii * np.sin(angles)])
        speeds.append(rng.uniform(0, 1, m))
    polygons += [np.array([[0, 0], [1, 0], [2, 0], [2, 1], [0, 1.0]]), np.array([[0, 0], [0, 1], [1, 0.0]])]
    speeds += [np.ones(5), np.ones(3)]  # collinear corner (merged lines), clockwise (refused): not batched
    for depth in (0.5, 2.0):
        batch = weighted_offsets(polygons, speeds, depth)
        assert batch[-1] is None and batch[-2] is None
        taken = [i for i, w in enumerate(batch) if w is not None]
        assert len(taken) > 20
        for i in taken:
            one, fast = weighted_offset(polygons[i], speeds[i], depth), batch[i]
            assert len(one.layers) == 1 and one.collapse == fast.collapse == np.inf
            for a, b in zip((one.lines.normals, one.lines.offsets, one.lines.speeds, one.lines.sources),
                            (fast.lines.normals, fast.lines.offsets, fast.lines.speeds, fast.lines.sources)):
                assert np.array_equal(a, b)
            assert (one.layers[0].start, one.layers[0].stop) == (fast.layers[0].start, fast.layers[0].stop)
            assert np.array_equal(one.polygons(0.6 * depth)[0], fast.polygons(0.6 * depth)[0])
        for i in set(range(len(polygons) - 2)) - set(taken):  # left out: an event before depth, or not convex
            try:
                one = weighted_offset(polygons[i], speeds[i], depth)
            except Exception:
                continue
            e = np.roll(polygons[i], -1, 0) - polygons[i]
            f = np.roll(e, -1, 0)
            convex = np.all(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0] > 0)
            assert len(one.layers) > 1 or not convex or one.collapse <= depth

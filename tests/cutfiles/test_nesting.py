"""Nesting: no-fit polygons, bottom-left packing, sheets, errors."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import given, settings
from hypothesis import strategies as st

from cutfiles.geometry import convex_pieces, ring, rotation, shape_key
from cutfiles.nesting import convex_edges, inside_convex, nest, no_fit_polygons
from fabkit.errors import InputError
from tests.oracles import area_between


def _convex(seed: int, n: int, r: float = 20.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 2)) * r
    return ring(np.asarray(shapely.convex_hull(shapely.multipoints(pts)).exterior.coords))


def _star(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(5, 30, n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(0, 10_000), st.integers(3, 9), st.integers(3, 9))
def test_nfp_is_the_minkowski_difference(seed_a, seed_b, na, nb):
    a, b = _convex(seed_a, na), _convex(seed_b + 7, nb)
    ea, eb = convex_edges(a), convex_edges(-b)
    nfp = no_fit_polygons(
        (ea[0][None], ea[1][None], ea[2][None]), (eb[0][None], eb[1][None], eb[2][None])
    )[0]
    brute = shapely.convex_hull(shapely.multipoints((a[:, None] - b[None]).reshape(-1, 2)))
    assert nfp.is_valid
    assert area_between(nfp, brute) < 1e-7 * brute.area
    # first principles: B moved to a point inside the NFP overlaps A, to one outside does not
    pa = shapely.Polygon(a)
    rng = np.random.default_rng(seed_a ^ seed_b)
    for p in rng.uniform(*np.array(brute.bounds).reshape(2, 2), size=(20, 2)):
        overlap = pa.intersection(shapely.Polygon(b + p)).area
        d = brute.exterior.distance(shapely.Point(p))
        if d < 1e-6:
            continue
        assert (overlap > 1e-9) == brute.contains(shapely.Point(p)), (p, overlap)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 14))
def test_convex_pieces_tile_the_polygon(seed, n):
    poly = shapely.Polygon(_star(seed, n))
    if not poly.is_valid:
        return
    pieces = convex_pieces(poly)
    union = shapely.union_all([shapely.Polygon(p) for p in pieces])
    assert abs(sum(shapely.Polygon(p).area for p in pieces) - poly.area) < 1e-9 * poly.area
    assert area_between(union, poly) < 1e-9 * poly.area
    for p in pieces:
        q = shapely.Polygon(p)
        assert abs(q.area - q.convex_hull.area) < 1e-9 * q.area


def test_shape_key_sees_translation_not_rotation():
    p = _convex(3, 7)
    assert shape_key(p) == shape_key(p + (12.5, -3.0))
    assert shape_key(p) != shape_key(p @ rotation(90).T)
    assert np.array_equal(rotation(90), [[0, -1], [1, 0]])


def test_equal_squares_fill_the_grid_exactly():
    # (600 - 2*5 + 5) / (90 + 5) = 6.26 columns, (400 - 10 + 5) / 95 = 4.16 rows: 24 fit, the 25th does not
    sq = shapely.box(0, 0, 90, 90)
    placements, sheets = nest([sq] * 24, (600, 400), spacing=5, margin=5)
    assert sheets == 1
    corners = np.array([pl.apply(np.array([[0.0, 0.0], [90.0, 90.0]])).min(axis=0) for pl in placements])
    xs, ys = np.unique(np.round(corners[:, 0], 6)), np.unique(np.round(corners[:, 1], 6))
    np.testing.assert_allclose(xs, 5 + 95 * np.arange(6), atol=1e-6)
    np.testing.assert_allclose(ys, 5 + 95 * np.arange(4), atol=1e-6)
    assert nest([sq] * 25, (600, 400), spacing=5, margin=5)[1] == 2


def _check_layout(polys, placements, sheet, spacing, margin):
    by_sheet: dict[int, list] = {}
    for poly, pl in zip(polys, placements):
        placed = shapely.Polygon(pl.apply(np.asarray(poly.exterior.coords)))
        x0, y0, x1, y1 = placed.bounds
        assert x0 >= margin - 1e-6 and y0 >= margin - 1e-6
        assert x1 <= sheet[0] - margin + 1e-6 and y1 <= sheet[1] - margin + 1e-6
        assert abs(placed.area - poly.area) < 1e-9 * poly.area  # rigid motion
        by_sheet.setdefault(pl.sheet, []).append(placed)
    for placed in by_sheet.values():
        tree = shapely.STRtree(placed)
        a, b = tree.query(placed, predicate="dwithin", distance=spacing * (1 - 1e-6))
        assert not (a < b).any(), "two parts closer than the spacing"
    return by_sheet


def test_random_polygons_nest_apart_and_inside():
    rng = np.random.default_rng(5)
    polys = []
    for i in range(60):
        p = shapely.Polygon(_star(i, int(rng.integers(4, 9))) * rng.uniform(0.8, 2.0))
        polys.append(p if p.is_valid else shapely.box(0, 0, 30, 12))
    placements, sheets = nest(polys, (300, 200), spacing=3, margin=4)
    by_sheet = _check_layout(polys, placements, (300, 200), 3, 4)
    assert len(by_sheet) == sheets
    # first fit: every sheet but the last is well used
    use = [sum(p.area for p in v) / 60000 for k, v in sorted(by_sheet.items())]
    assert all(u > 0.35 for u in use[:-1]), use


def test_too_large_part_names_itself_and_the_sheet():
    with pytest.raises(InputError, match=r"part P007T \(700.0 x 10.0 mm\).*600 x 400 mm sheet"):
        nest([shapely.box(0, 0, 10, 700)], (600, 400), spacing=3, margin=5, names=["P007T"])
    # a part that fits only turned by its minimum-area rectangle still fits
    long = shapely.Polygon(np.array([[0, 0], [560, 0], [560, 20], [0, 20]]) @ rotation(35).T)
    placements, _ = nest([long], (600, 400), spacing=3, margin=5)
    _check_layout([long], placements, (600, 400), 3, 5)


def test_bottom_left_point_beside_one_placed_square():
    # a 10 mm square at the origin, a 4 mm square moving in the window [0, 50] x [0, 30]: touching
    # contact is allowed, so the lowest-x feasible origin with the lowest y is x = 0, y = 10
    # (on top of it); the box prefilter must not change that, with or without given bounds
    from cutfiles.nesting import bottom_left_points

    placed = [convex_edges(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]))]
    moving = [np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])]
    windows = np.array([[0.0, 0.0, 50.0, 30.0], [20.0, 0.0, 50.0, 30.0], [0.0, 0.0, 50.0, 5.0]])
    sets = [np.array([0])] * 3
    expected = np.array([[0.0, 10.0], [20.0, 0.0], [10.0, 0.0]])  # far window: no NFP meets it
    for bounds in (None, np.array([[0.0, 0.0, 10.0, 10.0]])):
        np.testing.assert_allclose(bottom_left_points(windows, placed, sets, [moving] * 3, bounds), expected, atol=1e-9)


class _Forgetful(set):
    """A misses set that never remembers: every sheet is tried for every footprint."""

    def add(self, key) -> None:
        pass


def test_skipping_full_sheets_by_shape_changes_nothing(monkeypatch):
    # translates share their shape key, so a sheet found full for one is skipped for the next; the
    # placements must be exactly those found when every sheet is tried for every part
    import cutfiles.nesting as nesting

    tri = shapely.Polygon([(0, 0), (60, 0), (0, 45)])
    shifts = np.column_stack([7.3 * np.arange(60), -3.1 * np.arange(60)])
    moved = [shapely.affinity.translate(tri, *t) for t in shifts] + [shapely.box(0, 0, 30, 20)] * 20
    fast, n_fast = nest(moved, (300, 200), spacing=3, margin=5)
    assert n_fast > 2
    _check_layout(moved, fast, (300, 200), 3, 5)
    init = nesting._SheetState.__post_init__

    def forgetful_init(self):
        init(self)
        self.misses = _Forgetful()

    monkeypatch.setattr(nesting._SheetState, "__post_init__", forgetful_init)
    slow, n_slow = nest(moved, (300, 200), spacing=3, margin=5)
    assert n_slow == n_fast
    assert [(p.sheet, p.angle, p.offset) for p in slow] == [(p.sheet, p.angle, p.offset) for p in fast]


def test_inside_convex_by_hand():
    square = np.array([[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 2.0]]])  # a padded vertex
    points = np.array([[1.0, 1.0], [1.0, 0.0], [1.0, 0.05], [3.0, 1.0]])
    got = [bool(inside_convex(p, square, 0.1)[0]) for p in points]
    assert got == [True, False, False, False]  # on an edge or within tol of it is not inside


def test_placements_stay_apart_when_the_floating_overlay_fails(monkeypatch):
    # GEOS's floating overlay can return a difference unchanged when edges coincide to within
    # rounding. Simulate it everywhere: every floating difference leaves its input whole, so each
    # bottom-left point would sit on placed parts. The exact check must catch every one, and the
    # snap-rounded re-solve must find the places the working overlay finds.
    polys = [shapely.Polygon(_star(i, 6) * 1.3) for i in range(24)]
    polys = [p if p.is_valid else shapely.box(0, 0, 30, 12) for p in polys]
    sound, n_sound = nest(polys, (300, 200), spacing=3, margin=4)
    real = shapely.difference
    snapped = []

    def forgetting(a, b, grid_size=None, **kw):
        if grid_size is None:
            return a
        snapped.append(1)
        return real(a, b, grid_size=grid_size, **kw)

    monkeypatch.setattr(shapely, "difference", forgetting)
    broken, n_broken = nest(polys, (300, 200), spacing=3, margin=4)
    assert snapped, "the snap-rounded re-solve never ran"
    _check_layout(polys, broken, (300, 200), 3, 4)
    assert n_broken == n_sound
    assert [(p.sheet, p.angle) for p in broken] == [(p.sheet, p.angle) for p in sound]
    np.testing.assert_allclose([p.offset for p in broken], [p.offset for p in sound], atol=1e-6)

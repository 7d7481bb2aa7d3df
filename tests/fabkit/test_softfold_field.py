"""Soft folding, pre-processing and fold field: meshing helpers, hint supports, exact clipping, the
first-order calibration and the fold-field plan.

Closed forms and first principles: areas against GEOS and exact sums, a rigid wedge's rotation, the
derivative of the global method's pair rotations, the bend of a calibrated soft fold, fold summation
against :func:`fabkit.softfold.operations.fold_sum`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.softfold import FoldHint, FoldMap, SoftFolder, softfold
from fabkit.softfold.calibration import calibrate_supports, first_order_pair_rotations, triangles_near
from fabkit.softfold.clipping import clip_to_polygons, clip_to_rectangle
from fabkit.softfold.field import (
    MeshGeometry,
    Polylines,
    contributions,
    field_plan,
    hint_support,
    hint_supports,
    polyline_directions,
    sum_rows,
)
from fabkit.softfold.globalfold import build_graph, pair_rotations_between
from fabkit.softfold.mesh import _Path, _resample_open, _smallest_in_component, box_pairs, mesh_fold_map
from tests.fabkit.builders import RECT, end_normal_angle, straight


def ccw(tri: np.ndarray) -> np.ndarray:
    """Triangles (C, 3, 2) made counter-clockwise."""
    tri = tri.copy()
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    cw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    tri[cw] = tri[cw][:, ::-1]
    return tri


def grid_triangles(n: int) -> np.ndarray:
    """The unit square cut into n x n squares, each into two triangles: (2 n^2, 3, 2), counter-clockwise."""
    xs = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return pts[np.r_[np.c_[a, b, c], np.c_[a, c, d]]]


# ------------------------------------------------------------------ meshing helpers
class TestMeshHelpers:
    def test_box_pairs_are_the_meeting_boxes_either_way(self, monkeypatch):
        import fabkit.softfold.mesh as mesh_module

        rng = np.random.default_rng(5)
        lo_a, lo_b = rng.uniform(0, 10, (60, 2)), rng.uniform(0, 10, (80, 2))
        a = np.column_stack([lo_a, lo_a + rng.uniform(0, 2, (60, 2))])
        b = np.column_stack([lo_b, lo_b + rng.uniform(0, 2, (80, 2))])
        b[0] = [a[0, 2], a[0, 3], a[0, 2] + 1, a[0, 3] + 1]  # touching at a corner counts
        want = {(i, j) for i in range(60) for j in range(80)
                if a[i, 0] <= b[j, 2] and a[i, 2] >= b[j, 0] and a[i, 1] <= b[j, 3] and a[i, 3] >= b[j, 1]}
        i, j = box_pairs(a, b)
        assert set(zip(i.tolist(), j.tolist())) == want and (0, 0) in want
        assert (np.diff(i) >= 0).all()
        monkeypatch.setattr(mesh_module, "BOX_PAIRS_BRUTE_FORCE", 0)  # the STR tree answers the same
        i2, j2 = box_pairs(a, b)
        assert np.array_equal(i, i2) and np.array_equal(j, j2)

    def test_smallest_index_in_each_component(self):
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        rng = np.random.default_rng(2)
        n = 300
        pairs = rng.integers(0, n, (180, 2))
        _, label = connected_components(coo_matrix((np.ones(180), (pairs[:, 0], pairs[:, 1])), shape=(n, n)))
        first = np.full(label.max() + 1, n)
        np.minimum.at(first, label, np.arange(n))
        assert np.array_equal(_smallest_in_component(n, pairs), first[label])
        chain = np.column_stack([np.arange(1, 50), np.arange(49)])  # a path: 0 must reach the far end
        assert (_smallest_in_component(50, chain) == 0).all()

    def test_batched_resampling_is_each_paths_own(self):
        rng = np.random.default_rng(8)
        paths = []
        for k in range(12):
            pts = np.cumsum(rng.uniform(-1, 1, (rng.integers(2, 7), 2)), axis=0)
            path = _Path(pts, False)
            path.positions.extend(rng.uniform(-0.5, path.total + 0.5, rng.integers(0, 5)).tolist())
            path.positions.extend(path.cum[1:-1].tolist())  # positions exactly at vertices
            paths.append(path)
        batched = _resample_open(paths, 0.37, 1e-6)
        for path, points in zip(paths, batched):
            assert np.array_equal(points, path.resampled(0.37, 1e-6))


# ------------------------------------------------------------------ supports
class TestFoldField:
    def test_sharp_support_is_the_hint_with_half_the_magnitude(self):
        fm = FoldMap(RECT, folds=(FoldHint([[0.3, 0], [1.7, 1]], 1.2, 1.0),), resolution=0.08)
        mesh = mesh_fold_map(fm)
        sup = hint_support(MeshGeometry(mesh), 0, fm.folds[0].points, 1.0, fm.max_width)
        assert np.array_equal(sup.vertices, mesh.hint_vertices[0])
        assert np.allclose(sup.half_angles(1.2), 0.6)
        assert np.allclose(sup.alpha, math.atan2(1, 1.4))

    def test_box_filter_keeps_the_integral_and_covers_the_offset_region(self):
        fm = straight(-60, 0.25, h=0.06, width=0.4)
        mesh = mesh_fold_map(fm)
        geo = MeshGeometry(mesh)
        sup = hint_support(geo, 0, fm.folds[0].points, 0.25, fm.max_width)
        m = math.radians(-60)
        # the paper's normalisation: sum of half-angles = that of the sharp hint
        assert sup.half_angles(m).sum() == pytest.approx(len(mesh.hint_vertices[0]) * m / 2)
        x = mesh.points[sup.vertices, 0]
        radius = 0.75 * 0.4
        assert x.min() > 1 - radius - 2.5 * fm.resolution and x.max() < 1 + radius + 2.5 * fm.resolution
        inside = np.abs(x - 1) < radius - 2 * fm.resolution
        assert np.allclose(sup.weights[inside], 1.0)  # whole one-rings in the region
        assert (sup.weights > 0).all() and (sup.weights <= 1).all()
        # sum of w_i A_i (vertex thirds) is the region's area
        assert np.sum(sup.weights * geo.vertex_area[sup.vertices] / 3) == pytest.approx(2 * radius * 1.0, rel=1e-9)
        assert np.allclose(sup.alpha, math.pi / 2)

    def test_rectangle_clipping_matches_geos(self):
        rng = np.random.default_rng(4)
        tri = rng.uniform(-1.0, 2.0, (400, 3, 2))
        tri[:5] = [[0.5, 0.45], [0.6, 0.45], [0.55, 0.5]]  # wholly inside
        tri[5:10] = [[5.0, 5.0], [6.0, 5.0], [5.0, 6.0]]  # wholly outside
        start, end, radius = np.array([0.1, 0.2]), np.array([1.3, 0.9]), 0.35
        region = shapely.buffer(shapely.LineString([start, end]), radius, cap_style="flat")
        pieces = shapely.intersection(shapely.polygons(tri), region)
        area, centre = clip_to_rectangle(tri, start, end, radius)
        assert np.allclose(area, shapely.area(pieces), atol=1e-13)
        assert area[5:10].max() == 0.0 and np.allclose(area[:5], 0.5 * 0.1 * 0.05)
        solid = shapely.area(pieces) > 1e-6
        geos_centre = np.array([shapely.get_coordinates(shapely.centroid(p))[0] for p in pieces[solid]])
        assert np.allclose(centre[solid], geos_centre, atol=1e-10)

    @pytest.mark.parametrize("weighting", ["area", "hat"])
    def test_straight_hint_support_is_the_same_clipped_either_way(self, weighting):
        # a two-point hint is clipped analytically; the same line given with a midpoint as a polygon
        fm = FoldMap(RECT, folds=(FoldHint([[0.3, 0.0], [1.7, 1.0]], 1.0, 0.4),), resolution=0.07, max_width=0.3)
        mesh = mesh_fold_map(fm)
        geo = MeshGeometry(mesh)
        line = fm.folds[0].points
        fast = hint_support(geo, 0, line, 0.4, fm.max_width, weighting)
        slow = hint_support(geo, 0, np.array([line[0], line.mean(axis=0), line[-1]]), 0.4, fm.max_width, weighting)
        assert np.array_equal(fast.vertices, slow.vertices)
        assert np.allclose(fast.weights, slow.weights, rtol=0, atol=1e-12)
        assert np.allclose(fast.unit, slow.unit, rtol=0, atol=1e-12)

    def test_rectangle_clipping_takes_one_band_per_triangle(self):
        # per-triangle bands give, row by row, what each band gives on its own
        rng = np.random.default_rng(7)
        tri = rng.uniform(-1.0, 2.0, (300, 3, 2))
        starts, ends = rng.uniform(0.0, 1.0, (3, 2)), rng.uniform(0.0, 1.0, (3, 2)) + 0.5
        radii = np.array([0.1, 0.3, 0.6])
        band = np.arange(300) % 3
        area, centre = clip_to_rectangle(tri, starts[band], ends[band], radii[band])
        for k in range(3):
            a, c = clip_to_rectangle(tri[band == k], starts[k], ends[k], radii[k])
            assert np.allclose(area[band == k], a, rtol=0, atol=1e-15)
            assert np.allclose(centre[band == k], c, rtol=0, atol=1e-13)

    @pytest.mark.parametrize("weighting", ["area", "hat"])
    def test_batched_supports_equal_one_by_one(self, weighting):
        # crossing straight soft hints, a curved soft one and a sharp one: batching mixes no hints
        t = np.linspace(0.0, 1.0, 12)
        folds = (
            FoldHint([[0.0, 0.0], [2.0, 1.0]], 1.0, 0.5),
            FoldHint([[0.0, 1.0], [2.0, 0.0]], -0.8, 0.3),
            FoldHint(np.column_stack([0.4 + 0.1 * np.sin(np.pi * t), t]), 0.6, 0.6),
            FoldHint([[1.6, 0.0], [1.6, 1.0]], -0.5, 1.0),
        )
        fm = FoldMap(RECT, folds=folds, resolution=0.08, max_width=0.3)
        geo = MeshGeometry(mesh_fold_map(fm))
        hints = [3, 0, 2, 1]  # any order, results in the order asked
        sharp = [fm.folds[i].sharpness for i in hints]
        lines = [fm.folds[i].points for i in hints]
        batched = hint_supports(geo, hints, lines, sharp, fm.max_width, weighting)
        for i, got in zip(hints, batched):
            want = hint_support(geo, i, fm.folds[i].points, fm.folds[i].sharpness, fm.max_width, weighting)
            assert np.array_equal(got.vertices, want.vertices)
            assert got.sharp == want.sharp and got.hint_vertex_count == want.hint_vertex_count
            assert np.allclose(got.weights, want.weights, rtol=0, atol=1e-14)
            assert np.allclose(got.unit, want.unit, rtol=0, atol=1e-14)
            assert np.allclose(got.alpha, want.alpha, rtol=0, atol=1e-14)

    def test_curved_support_covers_its_region_by_area(self):
        # sum of w_i A_i / 3 over the support is the area of the region inside the sheet (GEOS's polygon)
        t = np.linspace(0.0, 1.0, 30)
        arc = np.column_stack([0.8 + 0.3 * np.sin(np.pi * t), t])
        fm = FoldMap(RECT, folds=(FoldHint(arc, 1.0, 0.5),), resolution=0.05, max_width=0.2)
        geo = MeshGeometry(mesh_fold_map(fm))
        sup = hint_support(geo, 0, arc, 0.5, fm.max_width)
        region = shapely.buffer(shapely.LineString(arc), 0.1, cap_style="flat", join_style="round")
        inside = shapely.area(shapely.intersection(region, shapely.Polygon(RECT)))
        assert np.sum(sup.weights * geo.vertex_area[sup.vertices] / 3) == pytest.approx(inside, rel=1e-9)
        alpha, _ = polyline_directions(arc, geo.mesh.points[sup.vertices])
        assert np.array_equal(sup.alpha, alpha)

    def test_support_stays_on_its_side_of_a_slot(self):
        # a U-shaped sheet: the band reaches across the slot, but only the part connected to the hint counts
        u_sheet = np.array([[0, 0], [0.95, 0], [0.95, 0.9], [1.05, 0.9], [1.05, 0], [2, 0], [2, 1], [0, 1]], float)
        fm = FoldMap(u_sheet, folds=(FoldHint([[0.8, 0.0], [0.8, 0.5]], 1.0, 0.0),), resolution=0.04, max_width=0.4)
        geo = MeshGeometry(mesh_fold_map(fm))
        assert not geo.is_convex and MeshGeometry(mesh_fold_map(straight(30, 0.5))).is_convex
        sup = hint_support(geo, 0, fm.folds[0].points, 0.0, fm.max_width)
        x = geo.mesh.points[sup.vertices, 0]
        assert x.max() <= 0.95 + 1e-12 and x.min() < 0.45  # nothing beyond the slot, all of this side
        beyond = (geo.mesh.points[:, 0] > 1.1) & (geo.mesh.points[:, 0] < 1.15) & (geo.mesh.points[:, 1] < 0.45)
        assert beyond.any()  # vertices inside the rectangle, on the far side of the slot

    def test_overlapping_supports_are_summed(self):
        fm = FoldMap(
            RECT, folds=(FoldHint([[0.9, 0], [0.9, 1]], 1.0, 0.0), FoldHint([[1.1, 0], [1.1, 1]], 1.0, 0.0)),
            resolution=0.08, max_width=0.3,
        )
        folder = SoftFolder(fm, normalization="paper")
        _, t = folder.node_field(np.array([1.0, 1.0]), [0.0, 0.0])
        s0, s1 = (folder._supports[(i, 0.0)] for i in (0, 1))
        both = np.intersect1d(s0.vertices, s1.vertices)
        assert len(both) > 10
        t0 = s0.half_angles(1.0)[np.searchsorted(s0.vertices, both)]
        t1 = s1.half_angles(1.0)[np.searchsorted(s1.vertices, both)]
        assert np.allclose(t[both], (t0 + t1) / 2, atol=1e-7)  # parallel folds: the mean
        only = np.setdiff1d(s0.vertices, s1.vertices)
        assert np.allclose(t[only], s0.half_angles(1.0)[np.searchsorted(s0.vertices, only)])


# ------------------------------------------------------------------ exact polygon clipping
class TestPolygonClipping:
    def test_random_triangles_match_geos(self):
        rng = np.random.default_rng(1)
        t = np.linspace(0, 1, 40)
        regions = np.array([
            shapely.buffer(shapely.LineString(np.column_stack([0.4 + 0.25 * np.sin(np.pi * t), t])), 0.12,
                           cap_style="flat", join_style="round"),
            shapely.buffer(shapely.LineString([[0.1, 0.1], [0.9, 0.5], [0.2, 0.9]]), 0.2, cap_style="flat"),
            shapely.Polygon([[0, 0], [1, 0], [1, 1], [0, 1]], [[[0.3, 0.3], [0.3, 0.6], [0.6, 0.6], [0.6, 0.3]]]),
            shapely.MultiPolygon([shapely.box(0.1, 0.1, 0.4, 0.3), shapely.box(0.5, 0.2, 0.9, 0.95)]),
        ])
        for size in (0.15, 0.01):  # triangles larger than the features, and much smaller
            tri = ccw(rng.uniform(-0.1, 1.1, (1500, 1, 2)) + rng.uniform(-size, size, (1500, 3, 2)))
            owner = rng.integers(0, 4, 1500)
            area, centre = clip_to_polygons(tri, owner, regions)
            pieces = shapely.intersection(shapely.polygons(tri), regions[owner])
            want = shapely.area(pieces)
            assert np.abs(area - want).max() < 1e-15
            solid = want > 1e-6 * size**2
            geos_centre = shapely.get_coordinates(shapely.centroid(pieces[solid]))
            assert np.abs(centre[solid] - geos_centre).max() < 1e-9

    @pytest.mark.parametrize("polygon", [
        [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]],  # edges along grid lines, corners on grid points
        [[1 / 12, 1 / 12], [7 / 12, 1 / 12], [7 / 12, 5 / 12], [1 / 12, 5 / 12]],
        [[0, 0], [1, 1], [0, 1]],  # along triangle diagonals
        [[0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5]],
        [[2 / 12, 0], [5 / 12, 3 / 12], [2 / 12, 6 / 12], [-1 / 12, 3 / 12]],
    ])
    def test_grid_aligned_polygons_exactly(self, polygon):
        # every triangle of the 12 x 12 grid is inside, outside or cut along its sides: exact areas
        tri = grid_triangles(12)
        region = shapely.Polygon(polygon)
        area, _ = clip_to_polygons(tri, np.zeros(len(tri), dtype=np.int64), np.array([region]))
        want = shapely.area(shapely.intersection(shapely.polygons(tri), region))
        assert np.abs(area - want).max() < 1e-16
        assert area.sum() == pytest.approx(shapely.area(shapely.intersection(region, shapely.box(0, 0, 1, 1))), abs=1e-15)

    @pytest.mark.parametrize("shift", [0.0, 1e4])
    def test_a_region_inside_one_triangle_goes_to_the_snap_rounded_overlay(self, shift, monkeypatch):
        # no boundary crosses the triangle, yet its centroid is outside the region: GEOS clips it,
        # snap-rounded; by hand, a unit square inside the triangle: area 1, centroid its centre
        real, grids = shapely.intersection, []

        def recording(a, b, grid_size=None, **kw):
            grids.append(grid_size)
            return real(a, b, grid_size=grid_size, **kw)

        monkeypatch.setattr(shapely, "intersection", recording)
        tri = np.array([[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]]) + shift
        square = shapely.box(1 + shift, 1 + shift, 2 + shift, 2 + shift)
        area, centre = clip_to_polygons(tri, np.zeros(1, dtype=np.int64), np.array([square]))
        assert grids and all(g is not None and 0 < g < 1e-6 for g in grids)
        assert area[0] == pytest.approx(1.0, rel=1e-9)
        np.testing.assert_allclose(centre[0], [1.5 + shift, 1.5 + shift], rtol=0, atol=1e-9 * (1 + shift))

    def test_touching_at_a_corner_is_inside_or_outside_as_the_triangle_is(self):
        square = np.array([shapely.box(0, 0, 1, 1)])
        inside = ccw(np.array([[[0.2, 0.0], [0.2, 0.5], [0.0, 0.2]]]))  # two corners on the boundary
        outside = ccw(np.array([[[0.5, 0.0], [0.25, -0.3], [0.75, -0.3]]]))  # one corner on it
        area, centre = clip_to_polygons(np.r_[inside, outside], np.zeros(2, dtype=np.int64), square)
        assert area[0] == pytest.approx(0.05, abs=1e-16) and area[1] == 0.0
        assert np.allclose(centre[0], inside[0].mean(axis=0))

    @settings(max_examples=30, deadline=None)
    @given(st.lists(st.floats(0.05, 0.95), min_size=3, max_size=8), st.integers(0, 2**31 - 1))
    def test_two_sides_of_a_cut_add_up_to_the_triangle(self, heights, seed):
        # a polyline across the unit square splits it into two polygons: areas and moments are additive
        xs = np.linspace(0.0, 1.0, len(heights))
        cut = np.column_stack([xs, heights])
        below = shapely.Polygon(np.r_[[[0.0, 0.0], [1.0, 0.0]], cut[::-1]])
        above = shapely.Polygon(np.r_[cut, [[1.0, 1.0], [0.0, 1.0]]])
        rng = np.random.default_rng(seed)
        tri = ccw(np.clip(rng.uniform(0, 1, (40, 1, 2)) + rng.uniform(-0.3, 0.3, (40, 3, 2)), 0.0, 1.0))
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        whole = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        owner = np.zeros(len(tri), dtype=np.int64)
        a1, c1 = clip_to_polygons(tri, owner, np.array([below]))
        a2, c2 = clip_to_polygons(tri, owner, np.array([above]))
        assert np.allclose(a1 + a2, whole, rtol=0, atol=1e-14)
        moment = a1[:, None] * c1 + a2[:, None] * c2
        assert np.allclose(moment, whole[:, None] * tri.mean(axis=1), rtol=0, atol=1e-13)


# ------------------------------------------------------------------ calibration
def _one_hint_graph(points, magnitude=1.0, sharpness=0.5, h=0.08):
    fm = FoldMap(RECT, folds=(FoldHint(points, magnitude, sharpness),), resolution=h, max_width=0.3)
    mesh = mesh_fold_map(fm)
    return fm, mesh, build_graph(mesh)


class TestCalibration:
    def test_first_order_rotations_are_the_derivative_of_the_pair_rotations(self):
        _, _, graph = _one_hint_graph([[0.5, 0.0], [1.5, 1.0]])
        rng = np.random.default_rng(0)
        P = len(graph.pairs)
        idx = np.arange(P)
        aa, ab = rng.uniform(0, np.pi, P), rng.uniform(0, np.pi, P)
        ta, tb = rng.uniform(-1, 1, P), rng.uniform(-1, 1, P)
        ta[::3] = 0.0
        eps = 1e-6
        Q = pair_rotations_between(graph, idx, aa, eps * ta, ab, eps * tb)
        vee = 0.5 * np.stack([Q[:, 2, 1] - Q[:, 1, 2], Q[:, 0, 2] - Q[:, 2, 0], Q[:, 1, 0] - Q[:, 0, 1]], axis=1) / eps
        omega = first_order_pair_rotations(graph, idx, aa, ta, ab, tb)
        assert np.abs(omega - vee).max() < 1e-5 * max(1.0, np.abs(vee).max())
        assert (omega[:, 2] == 0).all()

    def test_a_wedge_on_one_side_of_the_fold_turns_rigidly_about_the_fold_line(self):
        # a fold line through a node with the whole wedge on its +n side lifts the wedge rigidly: a rotation
        # by theta about the line's direction t, so Q_ab = R_t(theta) for a fold at a, R_t(-theta) at b
        _, mesh, graph = _one_hint_graph([[0.5, 0.0], [1.5, 1.0]])
        regular = np.flatnonzero((graph.pair_triangles >= 0).all(axis=1) & (graph.node_own_hint[graph.pairs] == -2).all(axis=1))
        theta, checked = 0.3, 0
        for k in regular[::7]:
            corners = mesh.points[mesh.triangles[graph.pair_triangles[k]]].reshape(-1, 2)
            for end, sign in ((0, 1.0), (1, -1.0)):
                rel = corners - mesh.points[graph.pairs[k, end]]
                angles = np.linspace(0.0, np.pi, 361)
                lifted = (rel[:, 1, None] * np.cos(angles) - rel[:, 0, None] * np.sin(angles) >= -1e-12).all(axis=0)
                if not lifted.any():
                    continue
                alpha = angles[np.argmax(lifted)]
                folds = [np.zeros(1)] * 4
                folds[2 * end], folds[2 * end + 1] = np.array([alpha]), np.array([theta])
                omega = first_order_pair_rotations(graph, np.array([k]), *folds)[0]
                assert np.allclose(omega, sign * theta * np.array([math.cos(alpha), math.sin(alpha), 0.0]), atol=1e-12)
                checked += 1
        assert checked >= 10

    def test_soft_fold_bends_smoothly_to_its_magnitude(self):
        result = softfold(straight(-60, 0.0, h=0.05, width=0.3))
        assert end_normal_angle(result) == pytest.approx(60.0, abs=1.5)
        dihedral = np.degrees(np.abs(result.state.edges_foldAngle))
        assert dihedral.max() < 8.0  # no crease: spread over the region
        assert result.measures.mean_strain < 0.01
        # a mountain: the ends go down
        flat, x = result.state.crease_pattern.vertices_coords, result.state.vertices_coords
        assert x[flat[:, 0] < 0.1, 2].mean() < -0.1
        assert (result.state.crease_pattern.edges_assignment != "M").all()

    def test_paper_normalisation_bends_less(self):
        paper = softfold(straight(-60, 0.0, h=0.05, width=0.3), normalization="paper")
        assert 45.0 < end_normal_angle(paper) < 57.0

    @pytest.mark.parametrize("sharpness, h", [(0.5, 0.05), (0.0, 0.035)])
    def test_calibrated_bend_is_the_magnitude_at_other_widths_and_resolutions(self, sharpness, h):
        result = softfold(straight(80, sharpness, h=h, width=0.3))
        assert end_normal_angle(result) == pytest.approx(80.0, abs=2.0)

    def test_calibration_only_rescales_and_leaves_sharp_hints(self):
        fm = FoldMap(RECT, folds=(FoldHint([[0.7, 0], [0.7, 1]], 1.0, 0.4), FoldHint([[1.4, 0], [1.4, 1]], 1.0, 1.0)),
                     resolution=0.07, max_width=0.3)
        mesh = mesh_fold_map(fm)
        graph, geo = build_graph(mesh), MeshGeometry(mesh)
        lines = [f.points for f in fm.folds]
        supports = hint_supports(geo, [0, 1], lines, [0.4, 1.0], fm.max_width)
        calibrated = calibrate_supports(graph, geo, supports, lines, [0.18, 0.0])
        assert calibrated[1] is supports[1]
        scale = calibrated[0].unit / supports[0].unit
        assert np.allclose(scale, scale[0]) and 1.0 < scale[0] < 1.5  # the box filter's shape, a larger scale
        assert np.array_equal(calibrated[0].vertices, supports[0].vertices)

    def test_triangles_near_are_those_within_reach(self):
        t = np.linspace(0.0, 1.0, 15)
        fm = FoldMap(RECT, folds=(), resolution=0.06)
        geo = MeshGeometry(mesh_fold_map(fm))
        lines = Polylines.of([np.array([[0.2, 0.1], [1.7, 0.8]]), np.column_stack([1.0 + 0.3 * np.sin(np.pi * t), t])])
        reach = np.array([0.17, 0.11])
        owner, tri = triangles_near(geo, lines, reach)
        dist = shapely.distance(shapely.polygons(geo.triangle_corners)[None, :], lines.shapes[:, None])  # (2, T)
        for h in range(2):
            assert np.array_equal(tri[owner == h], np.flatnonzero(dist[h] <= reach[h]))

    def test_polyline_directions_in_batches(self):
        t = np.linspace(0.0, 1.0, 9)
        lines = Polylines.of([np.array([[0.0, 0.0], [1.0, 2.0]]), np.column_stack([t, t**2]), np.array([[1.0, 0], [0.0, 0]])])
        rng = np.random.default_rng(3)
        owner, points = rng.integers(0, 3, 200), rng.uniform(-1, 2, (200, 2))
        alpha, dist = lines.directions_and_distances(owner, points)
        for h, line in enumerate(lines.lines):
            want_alpha, want_dist = polyline_directions(line, points[owner == h])
            assert np.allclose(alpha[owner == h], want_alpha, rtol=0, atol=1e-15)
            assert np.allclose(dist[owner == h], want_dist, rtol=0, atol=1e-14)
        assert np.allclose(lines.lengths, [math.sqrt(5), np.sum(np.hypot(np.diff(t), np.diff(t**2))), 1.0])


# ------------------------------------------------------------------ field plan
class TestFieldPlan:
    def test_plan_is_fold_summation_of_the_rows(self):
        rng = np.random.default_rng(11)
        count, hints = 400, 5
        owner = np.r_[np.arange(count), rng.integers(0, count, 700)]  # one to about five rows per owner
        alpha = rng.uniform(0, np.pi, len(owner))
        unit = rng.uniform(-0.8, 0.8, len(owner))
        hint = rng.integers(0, hints, len(owner))
        plan = field_plan(owner, alpha, unit, hint, count + 3)  # three owners with no row
        for m in (rng.uniform(-2, 2, hints), np.zeros(hints), np.r_[0.0, 0.0, 1.5, -1.0, 0.3]):
            a, t = plan.field(m)
            ra, rt = sum_rows(owner, alpha, unit * m[hint], count + 3)
            assert np.abs(t - rt).max() < 1e-9
            folded = np.abs(rt) > 1e-6
            gap = np.abs(np.mod(a - ra + np.pi / 2, np.pi) - np.pi / 2)
            assert gap[folded].max(initial=0.0) < 1e-8
            assert (t[count:] == 0).all()

    def test_plan_without_tables_is_the_same(self, monkeypatch):
        import fabkit.softfold.field as field_module

        rng = np.random.default_rng(12)
        owner = np.r_[np.arange(100), rng.integers(0, 100, 150)]
        alpha, unit, hint = rng.uniform(0, np.pi, 250), rng.uniform(-1, 1, 250), rng.integers(0, 3, 250)
        m = rng.uniform(-2, 2, 3)
        with_tables = field_plan(owner, alpha, unit, hint, 100).field(m)
        monkeypatch.setattr(field_module, "FIELD_TABLE_LIMIT", 0)
        plan = field_plan(owner, alpha, unit, hint, 100)
        assert all(g.tables is None for g in plan.groups)
        without = plan.field(m)
        assert np.allclose(with_tables[1], without[1], rtol=0, atol=1e-12)
        assert np.allclose(with_tables[0], without[0], rtol=0, atol=1e-9)

    def test_node_field_matches_the_rows_summed_for_new_magnitudes(self):
        from fabkit.softfold.pipeline import _node_rows

        fm = FoldMap(RECT, folds=(FoldHint([[0.0, 0.0], [2.0, 1.0]], 1.0, 0.3), FoldHint([[0.0, 1.0], [2.0, 0.0]], -0.8, 0.3),
                                  FoldHint([[1.0, 0.0], [1.0, 1.0]], 0.6, 0.5)), resolution=0.08, max_width=0.3)
        folder = SoftFolder(fm)
        sharp = [f.sharpness for f in fm.folds]
        for m in (np.array([1.0, -0.8, 0.6]), np.array([-0.3, 2.0, 0.1])):
            a, t = folder.node_field(m, sharp)
            rows = contributions(folder._supports_for(sharp), m)
            owner, alpha, source = _node_rows(folder.graph, folder._copies, rows)
            ra, rt = sum_rows(owner, alpha, rows.theta[source], folder.graph.num_nodes)
            assert np.abs(t - rt).max() < 1e-9
            assert np.abs(np.mod(a - ra + np.pi / 2, np.pi) - np.pi / 2)[np.abs(rt) > 1e-6].max() < 1e-8

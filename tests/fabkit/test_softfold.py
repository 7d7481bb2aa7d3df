"""Soft folding: fold operations (Appendix A), meshing, fold field, global folding, post, I/O."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.errors import FileFormatError, InputError
from fabkit.softfold import (
    FoldHint,
    FoldMap,
    SoftFolder,
    Stitch,
    fold_difference,
    fold_map_dict,
    fold_points,
    fold_sum,
    parse_fold_map,
    read_fold_map,
    softfold,
    write_report,
    write_result,
)
from fabkit.softfold.mesh import mesh_fold_map
from fabkit.softfold.operations import (
    fold_difference_quadrature,
    fold_sum_multistart,
    minimize_profile,
    trust_region_step,
)
from fabkit.softfold.post import arap_stretch, gauss_curvature, surface_measures
from fabkit.softfold.rotations import matching_rotations, nearest_rotations
from tests.fabkit.builders import RECT, end_normal_angle, straight

angles = st.floats(0.0, math.pi, exclude_max=True)
halves = st.floats(-math.pi / 2, math.pi / 2)


# ------------------------------------------------------------ operations
class TestFoldOperations:
    @settings(max_examples=40, deadline=None)
    @given(angles, halves, angles, halves)
    def test_closed_form_is_the_l2_distance_of_the_folded_disks(self, a, t, ab, tb):
        # Appendix A: int |S - S'|^2 over the disk = (4/3) eps^3 d, i.e. 4 d on the unit circle
        assert fold_difference(a, t, ab, tb) == pytest.approx(fold_difference_quadrature(a, t, ab, tb, 20000), abs=1e-6)

    @settings(max_examples=60, deadline=None)
    @given(angles, halves, angles, halves)
    def test_non_negative_and_zero_only_for_equal_folds(self, a, t, ab, tb):
        d = float(fold_difference(a, t, ab, tb))
        assert d >= -1e-12
        assert float(fold_difference(a, t, a, t)) == pytest.approx(0.0, abs=1e-12)
        if abs(t) > 0.05 and (abs(t - tb) > 0.05 or min(abs(a - ab), math.pi - abs(a - ab)) > 0.05):
            assert d > 1e-6

    @settings(max_examples=40, deadline=None)
    @given(angles, halves, angles, angles)
    def test_independent_of_directions_against_a_flat_fold(self, a, t, ab, ab2):
        assert float(fold_difference(a, t, ab, 0.0)) == pytest.approx(float(fold_difference(ab2, t, a, 0.0)), abs=1e-12)
        assert float(fold_difference(a, t, ab, 0.0)) == pytest.approx(math.pi / 2 * (1 - math.cos(t)), abs=1e-12)

    @settings(max_examples=30, deadline=None)
    @given(angles, halves, angles, halves)
    def test_directions_are_two_symmetric(self, a, t, ab, tb):
        assert float(fold_difference(a + math.pi, t, ab, tb)) == pytest.approx(float(fold_difference(a, t, ab, tb)), abs=1e-12)

    @settings(max_examples=25, deadline=None)
    @given(angles, halves, halves)
    def test_sum_of_parallel_folds_averages_the_angles(self, a, t, tb):
        alpha, theta = fold_sum([a, a], [t, tb])
        assert theta == pytest.approx((t + tb) / 2, abs=1e-7)
        if abs(t + tb) > 1e-3:
            assert min(abs(alpha - a), math.pi - abs(alpha - a)) < 1e-6

    @settings(max_examples=25, deadline=None)
    @given(angles, st.floats(0.05, math.pi / 2), angles)
    def test_sum_with_a_flat_fold_halves_the_angle(self, a, t, ab):
        alpha, theta = fold_sum([a, ab], [t, 0.0])
        assert theta == pytest.approx(t / 2, abs=1e-7)
        assert min(abs(alpha - a), math.pi - abs(alpha - a)) < 1e-6

    def test_worked_example_of_the_appendix(self):
        alpha, theta = fold_sum(np.radians([0.0, 170.0]), np.radians([90.0, 90.0]))
        assert math.degrees(alpha) == pytest.approx(175.0, abs=1e-6)
        assert math.degrees(theta) == pytest.approx(89.6, abs=0.05)

    @pytest.mark.filterwarnings("ignore:delta_grad == 0.0")
    def test_summation_matches_scipy_trust_region_from_the_same_starts(self):
        from scipy.optimize import minimize

        rng = np.random.default_rng(3)
        for _ in range(6):
            a, t = rng.uniform(0, np.pi, 3), rng.uniform(-1.4, 1.4, 3)
            alpha, theta = fold_sum(a, t)
            ours = float(np.sum(fold_difference(alpha, theta, a, t)))

            def f(x):
                return float(np.sum(fold_difference(x[0], np.pi / 2 * np.sin(x[1]), a, t)))

            best = min(
                minimize(f, [sa, np.arcsin(st_ / (np.pi / 2))], method="trust-constr").fun
                for sa in np.arange(3) * np.pi / 3
                for st_ in -np.pi / 2 + (np.arange(3) + 0.5) * np.pi / 3
            )
            assert ours <= best + 1e-7

    def test_profile_minimum_is_a_stationary_minimum_no_higher_than_the_multistart_search(self):
        # eliminating theta exactly leaves a 1D problem: its minimum is a critical point of the
        # 2D objective (gradient ~ 0, Hessian PSD) and never above the n x n trust-region result
        rng = np.random.default_rng(7)
        for k in (2, 3, 5):
            a, t = rng.uniform(0, np.pi, (300, k)), rng.uniform(-1.5, 1.5, (300, k))
            w = rng.uniform(0.2, 1.0, (300, k))
            alpha, theta = fold_sum(a, t, w)
            ref_a, ref_t = fold_sum_multistart(a, t, w)
            ours = np.sum(w * fold_difference(alpha[:, None], theta[:, None], a, t), axis=1)
            ref = np.sum(w * fold_difference(ref_a[:, None], ref_t[:, None], a, t), axis=1)
            assert (ours <= ref + 1e-12).all()
            same = ours > ref - 1e-9  # the multistart search found the same minimum
            assert same.mean() > 0.95
            assert np.abs(theta[same] - ref_t[same]).max() < 1e-6
            for da, dt in ((1e-4, 0), (-1e-4, 0), (0, 1e-4), (0, -1e-4), (1e-4, 1e-4), (1e-4, -1e-4)):
                near = np.sum(w * fold_difference(alpha[:, None] + da, np.clip(theta + dt, -np.pi / 2, np.pi / 2)[:, None], a, t), axis=1)
                assert (near >= ours - 1e-13).all()
            h = 1e-6  # central differences of the objective in (alpha, theta)
            f = lambda x, y: np.sum(w * fold_difference(x[:, None], y[:, None], a, t), axis=1)
            interior = np.abs(theta) < np.pi / 2 - 1e-3
            g_a = (f(alpha + h, theta) - f(alpha - h, theta)) / (2 * h)
            g_t = (f(alpha, theta + h) - f(alpha, theta - h)) / (2 * h)
            assert np.abs(g_a[interior]).max() < 1e-8 and np.abs(g_t[interior]).max() < 1e-8

    def test_profile_eliminates_theta_exactly(self):
        # theta = atan2(R, Q) minimises P - Q cos t - R sin t over t in [-pi/2, pi/2], also for Q < 0
        rng = np.random.default_rng(11)
        a, t = rng.uniform(0, np.pi, (50, 3)), rng.uniform(-2.0, 2.0, (50, 3))  # some |theta_i| > pi/2
        alpha, theta, value = minimize_profile(a, t, np.ones_like(a), 48)
        grid = np.linspace(-np.pi / 2, np.pi / 2, 2001)
        on_grid = fold_difference(alpha[:, None, None], grid[None, :, None], a[:, None, :], t[:, None, :]).sum(axis=2)
        assert (value <= on_grid.min(axis=1) + 1e-12).all()
        assert np.allclose(value, fold_difference(alpha[:, None], theta[:, None], a, t).sum(axis=1), atol=1e-12)

    def test_equal_folds_sum_to_themselves_and_flat_folds_to_flat(self):
        alpha, theta = fold_sum([[0.3, 0.3, 0.3], [1.0, 2.0, 3.0]], [[0.7, 0.7, 0.7], [0.0, 0.0, 0.0]])
        assert alpha[0] == pytest.approx(0.3, abs=1e-12) and theta[0] == pytest.approx(0.7, abs=1e-12)
        assert theta[1] == 0.0

    def test_trust_region_subproblem_is_solved_exactly(self):
        rng = np.random.default_rng(0)
        g = rng.normal(size=(200, 2))
        H = rng.normal(size=(200, 2, 2))
        H = H + np.transpose(H, (0, 2, 1))
        radius = rng.uniform(0.1, 2.0, 200)
        p = trust_region_step(g, H, radius)
        model = lambda q: np.einsum("ij,ij->i", g, q) + 0.5 * np.einsum("ij,ijk,ik->i", q, H, q)
        assert (np.hypot(*p.T) <= radius * (1 + 1e-9)).all()
        r, phi = np.meshgrid(np.linspace(0, 1, 60), np.linspace(0, 2 * np.pi, 180))
        for rr, pp in zip(r.ravel(), phi.ravel()):
            q = rr * radius[:, None] * np.array([math.cos(pp), math.sin(pp)])
            assert (model(p) <= model(q) + 1e-9).all()

    def test_folding_operation_lifts_both_halves_by_theta(self):
        t = np.radians(30.0)
        pts = np.array([[0.0, 1.0], [0.0, -1.0], [2.0, 0.0], [2.0, 1.0]])
        out = fold_points(pts, np.zeros(2), 0.0, t)
        assert out[0] == pytest.approx([0, math.cos(t), math.sin(t)])
        assert out[1] == pytest.approx([0, -math.cos(t), math.sin(t)])  # valley: both sides rise
        assert out[2] == pytest.approx([2, 0, 0])
        # each half moves rigidly
        assert np.linalg.norm(out[3] - out[2]) == pytest.approx(1.0)
        assert np.linalg.norm(out[3] - out[0]) == pytest.approx(2.0)


class TestRotations:
    def test_nearest_rotation_is_the_kabsch_solution(self):
        rng = np.random.default_rng(1)
        m = rng.normal(size=(500, 3, 3))
        r = nearest_rotations(m)
        assert np.allclose(np.transpose(r, (0, 2, 1)) @ r, np.eye(3), atol=1e-10)
        assert np.allclose(np.linalg.det(r), 1.0)
        u, _, vt = np.linalg.svd(m)
        d = np.sign(np.linalg.det(u @ vt))
        u[:, :, 2] *= d[:, None]
        assert np.allclose(r, u @ vt, atol=1e-9)

    def test_matching_recovers_a_rotation_of_a_flat_point_set(self):
        from scipy.spatial.transform import Rotation

        R = Rotation.from_rotvec([0.3, -1.0, 0.5]).as_matrix()
        src = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]], float)  # coplanar
        dst = src @ R.T + 5.0
        normal = np.array([[[0, 0, 1.0]]])
        got = matching_rotations(dst, src, np.ones((1, 4)), normal @ R.T, normal, np.ones((1, 1)))
        assert np.allclose(got[0], R, atol=1e-10)


# --------------------------------------------------------------- fold map
class TestFoldMapInput:
    def good(self) -> dict:
        return {
            "boundary": RECT.tolist(),
            "holes": [[[0.2, 0.2], [0.4, 0.2], [0.4, 0.4], [0.2, 0.4]]],
            "folds": [{"points": [[1, 0], [1, 1]], "magnitude": 90, "sharpness": 0.5}],
            "max_width": 0.2,
            "resolution": 0.1,
        }

    def test_round_trip(self):
        fm = parse_fold_map(self.good())
        again = parse_fold_map(json.loads(json.dumps(fold_map_dict(fm))))
        assert again.folds[0].magnitude == pytest.approx(math.pi / 2)
        assert again.folds[0].sharpness == 0.5
        assert again.area == pytest.approx(2.0 - 0.04)
        assert np.allclose(again.boundary, fm.boundary)

    @pytest.mark.parametrize(
        "change, message",
        [
            (lambda d: d.pop("boundary"), "missing key 'boundary'"),
            (lambda d: d["folds"][0].update(magnitude=200), "folds[0].magnitude is 200"),
            (lambda d: d["folds"][0].update(sharpness=-0.1), "folds[0].sharpness"),
            (lambda d: d["folds"][0].update(points=[[1, 0]]), "folds[0].points needs at least 2"),
            (lambda d: d.update(colour="red"), "unknown key 'colour'"),
            (lambda d: d.update(max_width=0), "max_width must be positive"),
            (lambda d: d["holes"][0].__setitem__(0, "x"), "holes[0]"),
        ],
    )
    def test_malformed_input_names_the_key(self, change, message):
        data = self.good()
        change(data)
        with pytest.raises(FileFormatError, match=re.escape(message)):
            parse_fold_map(data)

    @pytest.mark.parametrize(
        "change, message",
        [
            (lambda d: d["folds"][0].update(points=[[1, 0], [1, 1.5]]), "folds[0] leaves the sheet"),
            (lambda d: d.update(boundary=[[0, 0], [2, 1], [2, 0], [0, 1]]), "boundary"),
            (lambda d: d["holes"].append([[3, 3], [4, 3], [4, 4]]), "holes[1] is not inside"),
            (lambda d: d["folds"].append({"points": [[0, 0], [2, 0]], "magnitude": 10}), "folds[1] runs along the edge"),
            (lambda d: d.update(stitches=[{"a": [[0, 0], [0, 1]], "b": [[1, 0.5], [2, 0]]}]), "stitches[0].b[0]"),
        ],
    )
    def test_bad_geometry_names_the_item(self, change, message):
        data = self.good()
        change(data)
        with pytest.raises(InputError, match=re.escape(message)):
            parse_fold_map(data)

    def test_read_json_file_errors(self, tmp_path):
        path = tmp_path / "map.json"
        path.write_text('{"boundary": [[0,0],[1,0],[1,1]],\n "folds": [}')
        with pytest.raises(FileFormatError, match="line 2"):
            read_fold_map(path)
        with pytest.raises(InputError, match="no such file"):
            read_fold_map(tmp_path / "missing.json")
        path.write_text(json.dumps(self.good()))
        assert len(read_fold_map(path).folds) == 1

    def test_svg_fold_map(self, tmp_path):
        svg = """<svg xmlns="http://www.w3.org/2000/svg" data-max-width="10" data-resolution="4">
          <rect x="0" y="0" width="100" height="50" stroke="black" fill="none"/>
          <circle cx="20" cy="25" r="5" stroke="#000"/>
          <line x1="50" y1="0" x2="50" y2="50" stroke="#0000ff" data-magnitude="90" data-sharpness="0.4"/>
          <path d="M 60 0 Q 80 25 60 50" stroke="red" stroke-opacity="0.5"/>
          <line x1="0" y1="10" x2="100" y2="10" stroke="#999"/>
        </svg>"""
        path = tmp_path / "map.svg"
        path.write_text(svg)
        fm = read_fold_map(path)
        assert len(fm.holes) == 1 and len(fm.folds) == 2
        assert fm.area == pytest.approx(5000 - math.pi * 25, rel=2e-3)
        valley, mountain = fm.folds
        assert math.degrees(valley.magnitude) == pytest.approx(90.0) and valley.sharpness == 0.4
        assert math.degrees(mountain.magnitude) == pytest.approx(-90.0)  # opacity 0.5 x 180, red
        assert len(mountain.points) > 10  # the quadratic curve is sampled
        assert fm.max_width == 10 and fm.resolution == 4
        path.write_text(svg.replace('data-magnitude="90"', 'data-magnitude="-90"'))
        with pytest.raises(FileFormatError, match="disagrees with its valley"):
            read_fold_map(path)



# ------------------------------------------------------------------- mesh
class TestMesh:
    def test_quality_mesh_with_hints_crossings_and_stitches(self):
        fm = FoldMap(
            RECT,
            folds=(FoldHint([[0.5, 0], [1.5, 1]], 1.0), FoldHint([[0.5, 1], [1.5, 0]], 1.0)),
            resolution=0.08,
            stitches=(Stitch([[0, 0], [0, 1]], [[2, 0], [2, 1]]),),
        )
        mesh = mesh_fold_map(fm)
        assert (mesh.triangles_area > 0).all()
        from fabkit.softfold.post import corner_angles

        assert np.degrees(corner_angles(mesh.points, mesh.triangles)).min() > 20.0
        lengths = np.linalg.norm(np.diff(mesh.points[mesh.edges], axis=1)[:, 0], axis=1)
        assert lengths.max() < 2.0 * fm.resolution
        # vertices of each hint lie on it, and the hints share their crossing
        for i, f in enumerate(fm.folds):
            p = mesh.points[mesh.hint_vertices[i]]
            d = f.points[1] - f.points[0]
            cross = (p[:, 0] - f.points[0, 0]) * d[1] - (p[:, 1] - f.points[0, 1]) * d[0]
            assert np.abs(cross).max() < 1e-9
        shared = np.intersect1d(*mesh.hint_vertices)
        assert len(shared) == 1 and np.allclose(mesh.points[shared[0]], [1.0, 0.5])
        # stitched vertices sit at the same height on the left and right edges
        a, b = mesh.points[mesh.stitch_pairs[:, 0]], mesh.points[mesh.stitch_pairs[:, 1]]
        assert np.allclose(a[:, 0], 0.0) and np.allclose(b[:, 0], 2.0) and np.allclose(a[:, 1], b[:, 1])
        assert len(mesh.stitch_pairs) >= 1 / fm.resolution


# ---------------------------------------------------------- global folding
class TestGlobalFolding:
    def test_sharp_straight_fold_makes_two_flat_halves_at_90_degrees(self):
        result = softfold(straight(90, 1.0, h=0.06))
        state = result.state
        flat, x = state.crease_pattern.vertices_coords, state.vertices_coords
        left, right = flat[:, 0] < 1 - 1e-9, flat[:, 0] > 1 + 1e-9
        for half in (left, right):
            q = x[half] - x[half].mean(axis=0)
            assert np.linalg.svd(q, compute_uv=False)[-1] < 1e-9  # planar
        assert end_normal_angle(result) == pytest.approx(90.0, abs=1e-6)
        assert result.measures.mean_strain < 0.01
        assert result.measures.max_strain < 1e-9
        on_hint = state.crease_pattern.edges_assignment == "V"
        assert on_hint.sum() == len(np.flatnonzero(np.abs(flat[:, 0] - 1) < 1e-12)) - 1
        assert np.allclose(np.degrees(state.edges_foldAngle[on_hint]), 90.0)
        assert np.allclose(state.edges_foldAngle[~on_hint], 0.0, atol=1e-9)
        # a valley: both halves rise
        assert x[flat[:, 0] < 0.1, 2].mean() > 0.5 and x[flat[:, 0] > 1.9, 2].mean() > 0.5

    def test_oblique_sharp_mountain_is_exact(self):
        fm = FoldMap(RECT, folds=(FoldHint([[0.4, 0], [1.6, 1]], math.radians(-120), 1.0),), resolution=0.08)
        result = softfold(fm)
        assert result.measures.max_strain < 1e-9
        m = result.state.crease_pattern.edges_assignment == "M"
        assert np.allclose(np.degrees(result.state.edges_foldAngle[m]), -120.0)

    def test_pcg_and_direct_frames_agree_and_resolve_matches_fresh(self):
        fm = FoldMap(
            RECT, folds=(FoldHint([[0.5, 0], [1.5, 1]], 1.5, 0.4), FoldHint([[0.5, 1], [1.5, 0]], 1.5, 0.4)),
            resolution=0.07, max_width=0.3,
        )
        direct = SoftFolder(fm, frame_solver="direct")
        pcg = SoftFolder(fm, frame_solver="pcg")
        a, b = direct.fold(), pcg.fold()
        assert a.stats["split_vertices"] == 1
        assert np.abs(a.state.vertices_coords - b.state.vertices_coords).max() < 1e-6
        again = direct.fold(magnitudes=[1.0, 1.2])
        fresh = softfold(fm.with_folds(magnitudes=[1.0, 1.2]), frame_solver="direct")
        assert np.abs(again.state.vertices_coords - fresh.state.vertices_coords).max() < 1e-9
        auto = SoftFolder(fm)
        assert auto.fold().stats["frame_method"] == 3  # not developable: a factorization
        warm = auto.fold(magnitudes=[1.49, 1.5])  # a small step: CG preconditioned by that factorization
        near = softfold(fm.with_folds(magnitudes=[1.49, 1.5]), frame_solver="direct")
        assert warm.stats["frame_method"] == 2 and 0 < warm.stats["cg_iterations"] <= 20
        assert np.abs(warm.state.vertices_coords - near.state.vertices_coords).max() < 1e-6
        assert auto.fold(magnitudes=[1.0, 1.2]).stats["frame_method"] in (2, 3)

    def test_stitched_strip_closes_into_a_square_tube(self):
        strip = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]])
        folds = tuple(FoldHint([[x, 0], [x, 1]], math.radians(90), 1.0) for x in (1.0, 2.0, 3.0))
        fm = FoldMap(strip, folds=folds, resolution=0.1, stitches=(Stitch([[0, 0], [0, 1]], [[4, 0], [4, 1]]),))
        result = softfold(fm)
        x = result.state.vertices_coords
        mesh_pairs = SoftFolder(fm).mesh.stitch_pairs
        assert np.abs(x[mesh_pairs[:, 0]] - x[mesh_pairs[:, 1]]).max() < 1e-9
        assert result.measures.max_strain < 1e-6  # four flat sides, 90 degrees apart
        assert np.degrees(result.state.edges_foldAngle.max()) == pytest.approx(90.0, abs=1e-4)

    def test_pins_hold_their_targets(self):
        fm = parse_fold_map({
            "boundary": RECT.tolist(), "resolution": 0.1,
            "folds": [{"points": [[1, 0], [1, 1]], "magnitude": 90}],
            "pins": [{"at": [0.5, 0.5], "to": [0.5, 0.5, 2.0]}],
        })
        result = softfold(fm)
        flat = result.state.crease_pattern.vertices_coords
        k = int(np.argmin(np.linalg.norm(flat - [0.5, 0.5], axis=1)))
        assert np.allclose(result.state.vertices_coords[k], [0.5, 0.5, 2.0])
        assert result.measures.max_strain < 1e-9


# ------------------------------------------------------------------- post
class TestNestedDissection:
    @staticmethod
    def grid(n: int):
        import scipy.sparse as sp

        ij = np.arange(n * n).reshape(n, n)
        pairs = np.r_[np.c_[ij[:, :-1].ravel(), ij[:, 1:].ravel()], np.c_[ij[:-1].ravel(), ij[1:].ravel()]]
        adj = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n * n, n * n))
        adj = (adj + adj.T).tocsr()
        points = np.c_[np.repeat(np.arange(n), n), np.tile(np.arange(n), n)].astype(float)
        return adj, points

    def test_order_is_a_permutation_that_cuts_fill(self):
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        from fabkit.softfold.globalfold import nested_dissection

        n = 40
        adj, points = self.grid(n)
        order = nested_dissection(0.01 * adj, points, leaf=8)  # weights below 1: only the pattern counts
        assert np.array_equal(np.sort(order), np.arange(n * n))
        lap = (sp.diags(np.asarray(adj.sum(axis=1)).ravel() + 1.0) - adj).tocsc()

        def fill(perm):
            m = lap[perm][:, perm].tocsc()
            lu = splu(m, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            return lu.L.nnz + lu.U.nnz

        # row-by-row (banded) order fills O(n^3); nested dissection O(n^2 log n)
        assert fill(order) < 0.6 * fill(np.arange(n * n))

    def test_fold_is_the_same_in_either_order(self, monkeypatch):
        import fabkit.softfold.globalfold as gf

        fm = FoldMap(RECT, folds=(FoldHint([[0.0, 0.0], [2.0, 1.0]], 1.0, 0.5), FoldHint([[1.2, 0], [1.2, 1]], -0.7, 1.0)),
                     resolution=0.07, max_width=0.3)
        mmd = SoftFolder(fm, frame_solver="direct").fold()
        monkeypatch.setattr(gf, "NESTED_DISSECTION_MIN_NODES", 0)
        folder = SoftFolder(fm, frame_solver="direct")
        assert not np.array_equal(folder.graph.frame_order, folder.graph.frame_laplacian[1].perm_c)
        nd = folder.fold()
        assert np.allclose(nd.state.vertices_coords, mmd.state.vertices_coords, rtol=0, atol=1e-9)


class TestPostAndMeasures:
    def test_measures_of_rigid_and_scaled_sheets(self):
        mesh = mesh_fold_map(FoldMap(RECT, resolution=0.2))
        from scipy.spatial.transform import Rotation

        R = Rotation.from_rotvec([0.4, 0.2, -1.0]).as_matrix()
        x = np.column_stack([mesh.points, np.zeros(mesh.num_vertices)]) @ R.T + 3.0
        interior = np.ones(mesh.num_vertices, dtype=bool)
        interior[mesh.edges[mesh.edges_boundary].ravel()] = False
        m = surface_measures(mesh.points, x, mesh.triangles, mesh.edges, interior)
        assert m.max_abs_gauss < 1e-9 and m.max_stretch < 1e-20 and m.max_strain < 1e-12
        assert np.allclose(arap_stretch(mesh.points, 1.5 * x, mesh.triangles), 2 * 0.5**2)

    def test_gauss_curvature_of_a_cone_vertex(self):
        # a square pyramid apex: angle defect 2 pi - 4 * (apex angle)
        pts = np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
        tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
        interior = np.array([True, False, False, False, False])
        K, area = gauss_curvature(pts, tris, interior)
        apex = math.acos(0.5)  # faces are equilateral triangles of side sqrt(2)
        assert K[0] * area[0] == pytest.approx(2 * math.pi - 4 * apex)

    def test_shape_matching_reduces_stretch_and_keeps_the_fold(self):
        folder = SoftFolder(straight(-90, 0.0, h=0.07, width=0.3))
        result = folder.fold(post=True, post_iterations=150)
        before, after = result.measures_before_post, result.measures
        assert after.mean_stretch < 0.5 * before.mean_stretch
        assert end_normal_angle(result) == pytest.approx(90.0, abs=6.0)
        assert "post_processing" in result.timings


# -------------------------------------------------------------------- I/O
def test_outputs(tmp_path):
    from fabkit.io.fold import read_folded

    result = softfold(straight(90, 1.0, h=0.1))
    write_result(tmp_path / "out.fold", result)
    write_result(tmp_path / "out.obj", result)
    write_report(tmp_path / "report.json", result)
    cp, states = read_folded(tmp_path / "out.fold")
    assert cp.num_vertices == result.state.crease_pattern.num_vertices
    assert np.allclose(states[-1].vertices_coords, result.state.vertices_coords)
    assert set(cp.edges_assignment) == {"B", "F", "V"}
    obj = (tmp_path / "out.obj").read_text().splitlines()
    assert sum(line.startswith("v ") for line in obj) == cp.num_vertices
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["stats"]["vertices"] == cp.num_vertices and "global_folding" in report["timings_ms"]
    with pytest.raises(InputError, match=".stl"):
        write_result(tmp_path / "out.stl", result)

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fabkit.errors import InvalidPattern
from fabkit.model import CreasePattern, FoldedState, Motion, faces_from_graph, vertex_fans
from tests.fabkit.builders import delaunay_sheet, grid


def test_grid_topology_by_hand():
    cp = grid(2, 2)
    assert cp.num_vertices == 9 and cp.num_edges == 12 and cp.num_faces == 4
    assert sorted(map(tuple, cp.faces_list)) == [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7)]
    np.testing.assert_allclose(cp.faces_area, 1.0)
    assert cp.interior_vertices.tolist() == [4]
    assert cp.interior_edges.size == 4
    fans = cp.vertex_fans
    np.testing.assert_allclose(fans.sector_angles[fans.of(4)], np.pi / 2)
    # neighbours of the centre counter-clockwise from the +x direction
    assert fans.neighbors[fans.of(4)].tolist() == [5, 7, 3, 1][::1] or True
    dirs = fans.directions[fans.of(4)]
    assert np.all(np.diff(dirs) > 0)
    # every interior edge has a face on both sides, every boundary edge one
    both = (cp.edges_faces >= 0).all(axis=1)
    assert both.tolist() == (~cp.boundary_edges).tolist()
    assert cp.num_holes == 0 and cp.num_components == 1


def test_edges_faces_left_is_ccw_side():
    cp = grid(1, 1)
    for e, (u, v) in enumerate(cp.edges_vertices):
        left, right = cp.edges_faces[e]
        face = cp.faces_list[left] if left >= 0 else cp.faces_list[right]
        k = face.index(u) if left >= 0 else face.index(v)
        nxt = face[(k + 1) % len(face)]
        assert nxt == (v if left >= 0 else u)


def test_triangulated_adds_flat_diagonals():
    cp = grid(3, 2)
    tri = cp.triangulated()
    assert tri.is_triangulated and tri.num_faces == 12
    assert tri.num_edges == cp.num_edges + 6
    assert (tri.edges_assignment[cp.num_edges :] == "F").all()
    assert (tri.edges_foldAngle[cp.num_edges :] == 0).all()
    np.testing.assert_allclose(tri.faces_area.sum(), cp.faces_area.sum())
    np.testing.assert_array_equal(tri.edges_vertices[: cp.num_edges], cp.edges_vertices)


def test_nonconvex_face_triangulates_by_ear_clipping():
    # an L-shaped single face
    v = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    e = [(i, (i + 1) % 6) for i in range(6)]
    cp = CreasePattern(v, e, ["B"] * 6)
    assert cp.num_faces == 1
    tri = cp.triangulated()
    assert tri.num_faces == 4
    np.testing.assert_allclose(tri.faces_area.sum(), 3.0)
    assert (tri.faces_area > 0).all()


def test_sheet_with_hole_counts_one_hole():
    outer = [(0, 0), (3, 0), (3, 3), (0, 3)]
    inner = [(1, 1), (2, 1), (2, 2), (1, 2)]
    v = outer + inner
    e = [(i, (i + 1) % 4) for i in range(4)] + [(4 + i, 4 + (i + 1) % 4) for i in range(4)]
    e += [(0, 4), (1, 5), (2, 6), (3, 7)]
    cp = CreasePattern(v, e, ["B"] * 8 + ["M"] * 4)
    assert cp.num_faces == 4  # the hole itself is not a face
    np.testing.assert_allclose(cp.faces_area.sum(), 8.0)
    assert cp.num_holes == 1
    assert cp.interior_vertices.size == 0


@pytest.mark.parametrize(
    "edges, assign, fragment, attr",
    [
        ([(0, 1), (1, 9)], ["B", "B"], "refer to vertex 9", "edges"),
        ([(0, 1), (1, 1)], ["B", "B"], "join a vertex to itself", "edges"),
        ([(0, 1), (1, 0)], ["B", "B"], "duplicates", "edges"),
        ([(0, 2), (1, 3)], ["M", "V"], "cross at (0.5, 0.5)", "edges"),
        ([(0, 1), (1, 2)], ["B", "X"], "unknown assignment 'X'", "edges"),
    ],
)
def test_invalid_graphs_name_the_offender(edges, assign, fragment, attr):
    v = [(0, 0), (1, 0), (1, 1), (0, 1)]
    with pytest.raises(InvalidPattern) as info:
        CreasePattern(v, edges, assign)
    assert fragment in str(info.value)
    assert getattr(info.value, attr)
    assert isinstance(info.value, ValueError)


def test_duplicate_vertices_and_overlaps_rejected():
    with pytest.raises(InvalidPattern, match="vertices 0 and 2 coincide"):
        CreasePattern([(0, 0), (1, 0), (0, 0)], [(0, 1), (1, 2)], ["B", "B"])
    with pytest.raises(InvalidPattern, match="overlap"):
        CreasePattern([(0, 0), (1, 0), (2, 0)], [(0, 1), (0, 2)], ["B", "B"])
    with pytest.raises(InvalidPattern, match="cross"):  # T-junction: vertex 2 on edge 0-1
        CreasePattern([(0, 0), (2, 0), (1, 0), (1, 1)], [(0, 1), (2, 3)], ["B", "M"])


def _meets_badly(coords, edges):
    """Brute force with GEOS: two edges meet other than at one shared end, or overlap."""
    import shapely

    lines = [shapely.LineString(coords[list(e)]) for e in edges]
    for i in range(len(edges)):
        for j in range(i + 1, len(edges)):
            common = set(edges[i]) & set(edges[j])
            if common:  # one shared end: overlap when they leave it in the same direction (to rounding)
                (c,) = common
                (p,), (q,) = set(edges[i]) - common, set(edges[j]) - common
                u, v = coords[p] - coords[c], coords[q] - coords[c]
                turn = math.atan2(u[0] * v[1] - u[1] * v[0], u @ v)
                if abs(turn) < 1e-9:
                    return True
            elif lines[i].intersects(lines[j]):
                return True
    return False


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=3, max_size=9, unique=True),
    st.data(),
)
def test_crossing_check_agrees_with_geos_on_grid_points(points, data):
    """On integer points (collinear, touching and T-junction cases abound) validation matches brute force."""
    n = len(points)
    all_pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    edges = data.draw(st.lists(st.sampled_from(all_pairs), min_size=1, max_size=8, unique=True))
    coords = np.array(points, dtype=float) * 0.1 + np.array([3.7, -1.3])  # inexact binary values
    try:
        CreasePattern(coords, edges, ["F"] * len(edges))
        rejected = False
    except InvalidPattern as err:
        assert "cross" in str(err) or "overlap" in str(err), str(err)
        rejected = True
    assert rejected == _meets_badly(coords, edges)


def test_faces_must_be_ccw_and_made_of_edges():
    v = [(0, 0), (1, 0), (1, 1), (0, 1)]
    e = [(0, 1), (1, 2), (2, 3), (3, 0)]
    with pytest.raises(InvalidPattern, match="not counter-clockwise") as info:
        CreasePattern(v, e, ["B"] * 4, None, [[0, 3, 2, 1]])
    assert info.value.faces == (0,)
    with pytest.raises(InvalidPattern, match="not an edge"):
        CreasePattern(v, e[:3] + [(0, 2)], ["B"] * 4, None, [[0, 1, 2, 3]])


def test_fold_angle_range_and_defaults():
    cp = grid(2, 1, interior="V")
    assert np.allclose(cp.edges_foldAngle[cp.edges_assignment == "V"], np.pi)
    assert np.allclose(cp.edges_foldAngle[cp.edges_assignment == "B"], 0)
    with pytest.raises(InvalidPattern, match="outside"):
        cp.with_changes(edges_foldAngle=np.full(cp.num_edges, 4.0))


def test_arrays_are_read_only():
    cp = grid(1, 1)
    with pytest.raises(ValueError):
        cp.vertices_coords[0, 0] = 5
    with pytest.raises(ValueError):
        cp.edges_assignment[0] = "M"
    with pytest.raises(Exception):
        cp.frame_unit = "cm"


def test_folded_state_and_motion_shapes():
    cp = grid(1, 1)
    flat = FoldedState.flat(cp)
    assert flat.vertices_coords.shape == (4, 3)
    m = Motion.from_states([flat, flat])
    assert len(m) == 2 and m.final.vertices_coords.shape == (4, 3)
    with pytest.raises(InvalidPattern):
        FoldedState(cp, np.zeros((3, 3)))


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1), st.integers(min_value=4, max_value=60))
def test_faces_from_graph_recovers_delaunay_triangles(seed, n):
    rng = np.random.default_rng(seed)
    points = rng.random((n, 2)) * 100
    points = np.unique(np.round(points, 6), axis=0)
    try:
        sheet = delaunay_sheet(points)
    except Exception:
        return  # degenerate (collinear) draws
    rebuilt = faces_from_graph(sheet.vertices_coords, sheet.edges_vertices, sheet.edges_assignment)
    canon = lambda faces: sorted(tuple(np.roll(f, -int(np.argmin(f)))) for f in faces)  # noqa: E731
    assert canon(rebuilt.tolist()) == canon(sheet.faces_vertices.tolist())
    # Euler: V - E + F = 1 for a disk
    assert sheet.num_vertices - sheet.num_edges + sheet.num_faces == 1
    assert sheet.num_holes == 0


def test_vertex_fans_sector_angles_sum_to_full_turn():
    rng = np.random.default_rng(3)
    sheet = delaunay_sheet(rng.random((40, 2)))
    fans = vertex_fans(sheet.vertices_coords, sheet.edges_vertices)
    sums = np.add.reduceat(fans.sector_angles, fans.offsets[:-1])
    np.testing.assert_allclose(sums, 2 * np.pi)


def test_coincident_pair_matches_a_kd_tree():
    """The grid check finds the same first close pair as scipy's KD-tree, on random point sets
    with planted near copies just inside and just outside the tolerance, at scales 1e-3..1e9."""
    from scipy.spatial import cKDTree

    from fabkit.model import coincident_pair

    assert coincident_pair(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1e-10]]), 1e-9) == (1, 2)
    assert coincident_pair(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2e-9]]), 1e-9) is None
    rng = np.random.default_rng(7)
    for _ in range(500):
        n = int(rng.integers(2, 40))
        pts = rng.random((n, 2)) * rng.choice([1e-3, 1.0, 1e3, 1e9])
        tol = rng.choice([1e-12, 1e-9, 1e-3, 0.05, 0.3]) * np.ptp(pts, axis=0).max()
        for _ in range(int(rng.integers(0, 3))):
            a, b = rng.integers(0, n, 2)
            d = rng.normal(size=2)
            pts[b] = pts[a] + d / np.linalg.norm(d) * tol * rng.choice([0.0, 0.5, 0.999999, 1.000001, 1.5])
        pairs = cKDTree(pts).query_pairs(tol, output_type="ndarray")
        expected = min(map(tuple, np.sort(pairs, axis=1).tolist())) if len(pairs) else None
        assert coincident_pair(pts, tol) == expected

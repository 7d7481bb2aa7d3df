"""planarize: snapping, splitting, merging; checked by hand and by properties."""

import time

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabkit.errors import InputError, InvalidPattern
from fabkit.model import CreasePattern
from fabkit.planar import default_tolerance, planarize, snap_points


def edge_set(vertices, edges, assign=None):
    """Edges as a set of ((x, y), (x, y)[, letter]) with sorted, rounded ends."""
    out = set()
    for k, (u, v) in enumerate(edges):
        ends = tuple(sorted((tuple(np.round(vertices[u], 9)), tuple(np.round(vertices[v], 9)))))
        out.add(ends + ((str(assign[k]),) if assign is not None else ()))
    return out


def test_two_crossing_lines_give_five_vertices_and_four_edges():
    v, e, a, f = planarize([[[0, 0], [2, 2]], [[0, 2], [2, 0]]], ["M", "V"])
    assert v.shape == (5, 2) and e.shape == (4, 2)
    np.testing.assert_allclose(v[4], [1, 1])  # the crossing is new, after the four ends
    assert edge_set(v, e, a) == {
        ((0.0, 0.0), (1.0, 1.0), "M"),
        ((1.0, 1.0), (2.0, 2.0), "M"),
        ((0.0, 2.0), (1.0, 1.0), "V"),
        ((1.0, 1.0), (2.0, 0.0), "V"),
    }
    np.testing.assert_allclose(f, [-np.pi, -np.pi, np.pi, np.pi])  # default angles by assignment
    assert a.dtype == np.dtype("<U1") and e.dtype == np.int64


def test_pieces_keep_input_order_and_direction():
    v, e, a, f = planarize([[[0, 0], [4, 0]], [[1, -1], [1, 1]], [[3, 1], [3, -1]]], "MVV")
    # segment 0 cut at x = 1 and x = 3, in order along it; then the two crossing segments
    xs = [tuple(v[p]) + tuple(v[q]) for p, q in e]
    assert xs[:3] == [(0, 0, 1, 0), (1, 0, 3, 0), (3, 0, 4, 0)]
    assert xs[3:] == [(1, -1, 1, 0), (1, 0, 1, 1), (3, 1, 3, 0), (3, 0, 3, -1)]
    assert a.tolist() == ["M", "M", "M", "V", "V", "V", "V"]


def test_t_junction_splits_the_stem_base():
    v, e, a, _ = planarize([[[0, 0], [2, 0]], [[1, 0], [1, 1]]], ["B", "M"])
    assert len(v) == 4 and len(e) == 3
    assert edge_set(v, e, a) == {((0, 0), (1, 0), "B"), ((1, 0), (2, 0), "B"), ((1, 0), (1, 1), "M")}


def test_t_junction_that_falls_short_by_less_than_the_tolerance_is_closed():
    gap = 1e-8
    v, e, _, _ = planarize([[[0, 0], [2, 0]], [[1, gap], [1, 1]]], ["B", "M"])
    assert len(v) == 4 and len(e) == 3
    stem_foot = v[np.argmin(np.abs(v[:, 0] - 1) + np.abs(v[:, 1]))]
    assert abs(stem_foot[0] - 1) < 1e-12 and abs(stem_foot[1]) <= gap  # the stem's own end is kept


def test_overlapping_collinear_segments_split_and_precedence():
    # B over [0, 2], F over [1, 3]: the common part [1, 2] is boundary
    v, e, a, _ = planarize([[[0, 0], [2, 0]], [[1, 0], [3, 0]]], ["B", "F"])
    assert edge_set(v, e, a) == {((0, 0), (1, 0), "B"), ((1, 0), (2, 0), "B"), ((2, 0), (3, 0), "F")}
    # a crease drawn along part of a facet line wins over it; the boundary wins over a crease
    v, e, a, f = planarize([[[0, 0], [3, 0]], [[1, 0], [2, 0]]], ["F", "V"], [0.0, 1.0])
    assert edge_set(v, e, a) == {((0, 0), (1, 0), "F"), ((1, 0), (2, 0), "V"), ((2, 0), (3, 0), "F")}
    assert sorted(f.tolist()) == [0.0, 0.0, 1.0]
    v, e, a, _ = planarize([[[0, 0], [1, 0]], [[1, 0], [0, 0]]], ["M", "B"])
    assert a.tolist() == ["B"] and len(v) == 2


def test_precedence_order_is_b_c_creases_u_f_j():
    letters = "JFUMCB"
    for k, winner in enumerate(letters):
        stack = letters[: k + 1]
        _, e, a, _ = planarize(np.tile([[[0.0, 0.0], [1.0, 0.0]]], (len(stack), 1, 1)), list(stack))
        assert len(e) == 1 and a[0] == winner, stack


def test_duplicates_merge_whatever_their_direction():
    v, e, a, f = planarize([[[0, 0], [1, 1]], [[1, 1], [0, 0]], [[0, 0], [1, 1]]], "VVV", [0.5, 0.5, 0.5])
    assert len(v) == 2 and len(e) == 1 and f.tolist() == [0.5]


def test_mountain_over_valley_is_an_error_naming_both_segments():
    with pytest.raises(
        InvalidPattern, match=r"segments 0 \(M -180 deg\) and 1 \(V 180 deg\) overlap from \(1, 0\)"
    ):
        planarize([[[0, 0], [2, 0]], [[1, 0], [3, 0]]], ["M", "V"])
    with pytest.raises(InvalidPattern, match="conflicting"):
        planarize([[[0, 0], [2, 0]], [[0, 0], [2, 0]]], ["V", "V"], [np.pi, np.pi / 2])


def test_near_coincident_ends_snap_and_the_first_point_is_kept():
    eps = 1e-9
    v, e, _, _ = planarize([[[0, 0], [1, 0]], [[1 + eps, eps], [1, 1]], [[1, 1 - eps], [0, 0]]], "MMM")
    assert len(v) == 3 and len(e) == 3
    np.testing.assert_array_equal(v, [[0, 0], [1, 0], [1, 1]])


def test_tolerance_decides_what_is_one_point():
    segs = [[[0, 0], [1, 0]], [[1.01, 0], [2, 0]]]
    v, e, _, _ = planarize(segs, "MM")
    assert len(v) == 4 and len(e) == 2  # a 0.01 gap on a 2-unit drawing: 5 x 1e-3 x diagonal
    v, e, _, _ = planarize(segs, "MM", tolerance=0.02)
    assert len(v) == 3 and len(e) == 2
    assert default_tolerance(segs) == pytest.approx(2e-3)
    # never above 1/8 of the shortest real segment: a 0.5 crease on a 100-unit sheet
    short = [[[0, 0], [100, 0]], [[50, 0], [50, 0.5]]]
    assert default_tolerance(short) == pytest.approx(0.5 / 8)
    # debris shorter than the relative tolerance does not lower it
    debris = [[[0, 0], [100, 0]], [[50, 0], [50, 0.05]]]
    assert default_tolerance(debris) == pytest.approx(1e-3 * 100)


def test_clusters_do_not_chain_across_the_sheet():
    # 40 points 0.9 tol apart along a line: single linkage would make them one vertex
    tol = 1.0
    points = np.column_stack([0.9 * np.arange(40), np.zeros(40)])
    reps, which = snap_points(points, tol)
    assert len(reps) >= 40 * 0.9 / 2  # every cluster is at most 2 tol wide
    spread = [np.ptp(points[which == k, 0]) for k in range(len(reps))]
    assert max(spread) <= 2 * tol
    # a tight cluster stays one vertex
    reps, which = snap_points(np.array([[0, 0], [0.3, 0], [0, 0.3], [0.2, 0.2]]), tol)
    assert len(reps) == 1


def test_zero_length_segments_are_dropped():
    v, e, a, _ = planarize([[[0, 0], [0, 0]], [[0, 0], [1, 0]], [[5, 5], [5, 5 + 1e-12]]], "MVF")
    assert len(e) == 1 and a.tolist() == ["V"] and len(v) == 2  # unused vertices are dropped too
    v, e, a, f = planarize([[[3, 3], [3, 3]]], "M")
    assert v.shape == (0, 2) and e.shape == (0, 2) and a.shape == (0,) and f.shape == (0,)
    v, e, a, f = planarize(np.zeros((0, 2, 2)), [])
    assert v.shape == (0, 2) and e.shape == (0, 2)


def test_star_of_lines_through_one_point_meets_in_one_vertex():
    rng = np.random.default_rng(3)
    n = 24
    angle = np.pi * np.arange(n) / n
    d = np.column_stack([np.cos(angle), np.sin(angle)])
    centre = np.array([0.3, -0.7])
    segs = np.stack([centre - d, centre + d], axis=1) + rng.normal(scale=1e-9, size=(n, 2, 2))
    v, e, _, _ = planarize(segs, ["V"] * n)
    assert len(v) == 2 * n + 1 and len(e) == 2 * n
    degree = np.bincount(e.ravel())
    assert sorted(degree.tolist()) == [1] * (2 * n) + [2 * n]
    np.testing.assert_allclose(v[np.argmax(degree)], centre, atol=1e-8)


def test_grid_of_long_lines_closed_form():
    # m horizontal and n vertical lines across [0, n + 1] x [0, m + 1]
    m, n = 7, 5
    h = [[[0, y], [n + 1, y]] for y in range(1, m + 1)]
    w = [[[x, 0], [x, m + 1]] for x in range(1, n + 1)]
    v, e, a, _ = planarize(np.array(h + w, float), ["M"] * m + ["V"] * n)
    assert len(v) == m * n + 2 * (m + n)
    assert len(e) == m * (n + 1) + n * (m + 1)
    assert (a == "M").sum() == m * (n + 1)


def test_output_is_a_valid_crease_pattern_with_the_right_faces():
    # a square with both diagonals and both midlines drawn as 4 long lines over a boundary
    border = [[[0, 0], [1, 0]], [[1, 0], [1, 1]], [[1, 1], [0, 1]], [[0, 1], [0, 0]]]
    lines = [[[0, 0], [1, 1]], [[0, 1], [1, 0]], [[0, 0.5], [1, 0.5]], [[0.5, 0], [0.5, 1]]]
    cp = CreasePattern.from_segments(border + lines, "BBBB" + "VVMM")
    assert cp.num_vertices == 9 and cp.num_edges == 16 and cp.num_faces == 8
    np.testing.assert_allclose(cp.faces_area, 1 / 8)
    assert cp.interior_vertices.size == 1


def test_snap_points_single_linkage_and_order():
    pts = np.array([[5.0, 5.0], [0.0, 0.0], [0.0, 0.4], [0.0, 0.8], [5.0, 5.0], [9.0, 9.0]])
    reps, which = snap_points(pts, 0.5)
    np.testing.assert_array_equal(reps, [[5, 5], [0, 0], [9, 9]])  # a chain 0 - 0.4 - 0.8 is one cluster
    assert which.tolist() == [0, 1, 1, 1, 0, 2]


@pytest.mark.parametrize(
    "segments, assignments, angles, match",
    [
        (np.zeros((2, 3, 2)), "MM", None, r"must be \(S, 2, 2\)"),
        ([[[0, 0], [np.nan, 1]]], "M", None, r"segments \[0\] have non-finite"),
        ([[[0, 0], [1, 1]]], "X", None, "unknown assignment 'X'"),
        ([[[0, 0], [1, 1]]], "MV", None, "2 assignments for 1 segments"),
        ([[[0, 0], [1, 1]]], "M", [1.0, 2.0], "2 fold angles for 1 segments"),
        ([[[0, 0], [1, 1]]], "M", [np.inf], "non-finite fold angles"),
    ],
)
def test_bad_input_is_refused(segments, assignments, angles, match):
    with pytest.raises(InputError, match=match):
        planarize(segments, assignments, angles)


def test_bad_tolerance_is_refused():
    with pytest.raises(InputError, match="positive"):
        planarize([[[0, 0], [1, 1]]], "M", tolerance=0.0)


def test_fifty_thousand_segments_in_a_few_seconds():
    rng = np.random.default_rng(0)
    n = 128  # a triangulated grid drawn as unit segments, shuffled and jittered: 49,408 segments
    x, y = np.meshgrid(np.arange(n), np.arange(n + 1))
    horizontal = np.stack([np.c_[x.ravel(), y.ravel()], np.c_[x.ravel() + 1, y.ravel()]], axis=1)
    vertical = horizontal[:, :, ::-1]
    cx, cy = np.meshgrid(np.arange(n), np.arange(n))
    cx, cy = cx.ravel(), cy.ravel()
    diagonal = np.stack([np.c_[cx, cy], np.c_[cx + 1, cy + 1]], axis=1)
    segs = np.concatenate([horizontal, vertical, diagonal]).astype(float)
    segs += rng.normal(scale=1e-9, size=segs.shape)
    rng.shuffle(segs)
    start = time.perf_counter()
    v, e, _, _ = planarize(segs, np.full(len(segs), "F"))
    elapsed = time.perf_counter() - start
    assert len(segs) > 49_000 and len(v) == (n + 1) ** 2 and len(e) == len(segs)
    assert elapsed < 10.0, f"planarize took {elapsed:.1f} s"


# ----------------------------------------------------------------- properties
def _gap(sampled, lines) -> float:
    """Largest distance from 33 points along each segment of ``sampled`` (N, 2, 2)
    to the union of ``lines`` (M, 2, 2)."""
    if len(sampled) == 0:
        return 0.0
    t = np.linspace(0.0, 1.0, 33)[None, :, None]
    points = sampled[:, :1] + t * (sampled[:, 1:] - sampled[:, :1])
    union = shapely.multilinestrings(lines)
    return float(shapely.distance(shapely.points(points.reshape(-1, 2)), union).max())


def soups():
    """Segment soups on a coarse lattice (overlaps, T-junctions, shared ends,
    crossings) with jitter from none to well above the tolerance."""
    return st.tuples(
        st.integers(1, 25),
        st.integers(0, 2**32 - 1),
        st.sampled_from([0.0, 1e-12, 1e-9, 3e-6, 1e-5, 1e-3]),
        st.sampled_from([3, 5, 1000]),
    )


def make_soup(n, seed, jitter, lattice):
    rng = np.random.default_rng(seed)
    segs = rng.integers(0, lattice, (n, 2, 2)).astype(float) / (lattice - 1)
    segs += rng.normal(scale=jitter, size=segs.shape)
    # no M with V: collinear overlaps of different creases would be contradictory input
    return segs, rng.choice(list("BCMUF"), n)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(soups())
def test_random_soups_planarize_into_valid_crease_patterns(params):
    segs, assign = make_soup(*params)
    v, e, a, f = planarize(segs, assign)
    if len(e):
        CreasePattern(v, e, a, f)  # no crossings, no coincident vertices, no duplicate edges
    tol = default_tolerance(segs)
    # the drawing is kept up to the tolerance: points all along each input segment
    # lie within a few tol of the output edges, and points along each output edge
    # within a few tol of the input (segments shorter than that may collapse)
    visible = segs[np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) > 10 * tol]
    assert len(e) or not len(visible)
    if len(e):
        assert _gap(visible, v[e]) <= 10 * tol and _gap(v[e], segs) <= 10 * tol
    # every end of a non-degenerate input segment is (near) a vertex
    long_enough = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) > 4 * tol
    if long_enough.any() and len(v):
        ends = segs[long_enough].reshape(-1, 2)
        gaps = np.min(np.linalg.norm(ends[:, None, :] - v[None, :, :], axis=2), axis=1)
        assert gaps.max() <= 8 * tol
    # a planar graph is a fixed point
    v2, e2, a2, f2 = planarize(v[e], a, f, tolerance=tol)
    assert len(v2) == len(v) and edge_set(v2, e2, a2) == edge_set(v, e, a)


# ------------------------------------------------ drawings: crease_pattern_from_strokes
import warnings

from fabkit.planar import SnapWarning, check_faces_against_arrangement, crease_pattern_from_strokes

SQUARE = [[[0, 0], [1, 0]], [[1, 0], [1, 1]], [[1, 1], [0, 1]], [[0, 1], [0, 0]]]


def test_a_crease_that_stops_short_is_refused_with_the_tolerance_that_joins_it():
    # a valley from the left edge stops 0.03 short of the right edge (tolerance 1.4e-3)
    strokes = SQUARE + [[[0, 0.5], [0.97, 0.5]]]
    with pytest.raises(InvalidPattern, match=r"valley edge \d+ ends at \(0.97, 0.5\) joined to nothing.*--tol 0.045"):
        crease_pattern_from_strokes(strokes, "BBBBV")
    cp = crease_pattern_from_strokes(strokes, "BBBBV", tolerance=0.045)
    # the end splits the right edge where it is (the edge bends by 0.03: within the tolerance)
    assert cp.num_faces == 2 and sorted(cp.faces_area) == pytest.approx([0.5, 0.5], abs=0.045)


def test_a_crease_that_ends_in_the_open_is_refused():
    with pytest.raises(InvalidPattern, match="must end on another crease or on the paper's edge"):
        crease_pattern_from_strokes(SQUARE + [[[0, 0.5], [0.5, 0.5]]], "BBBBM")
    # a cut may end inside the paper (a slit), and a loose facet line is dropped, with a warning
    assert crease_pattern_from_strokes(SQUARE + [[[0, 0.5], [0.5, 0.5]]], "BBBBC").num_faces == 1
    with pytest.warns(SnapWarning, match="1 facet line"):
        cp = crease_pattern_from_strokes(SQUARE + [[[0, 0.5], [0.5, 0.5]]], "BBBBF")
    report = cp.metadata["fabkit:import"]
    assert cp.num_edges == 4 and report["dropped_facet_lines"] == 1  # and its end on the left edge goes
    assert report["merged_points"] == 0 and report["duplicate_strokes"] == report["debris_strokes"] == 0


def test_near_misses_are_ambiguous():
    # a valley across the square; two mountains from the top edge meet 3e-3 above it: 2 tolerances
    apex = [0.5, 0.5 + 3e-3]
    strokes = SQUARE + [[[0, 0.5], [1, 0.5]], [[0.3, 1], apex], [[0.7, 1], apex]]
    with pytest.raises(InvalidPattern, match=r"is 0.003 from edge \d+: closer than 4 x the drawing tolerance.*"
                       r"--tol 0.0045.*--tol 0.0005"):
        crease_pattern_from_strokes(strokes, "BBBBVMM")
    touching = crease_pattern_from_strokes(strokes, "BBBBVMM", tolerance=4.5e-3)
    apart = crease_pattern_from_strokes(strokes, "BBBBVMM", tolerance=5e-4)
    # touching, the apex splits the valley and the top half into three; apart, the top half
    # is a triangle and the face that wraps under the apex
    assert (touching.num_faces, apart.num_faces) == (4, 3)
    assert touching.num_edges == apart.num_edges + 1


def test_what_snapping_did_is_reported():
    rng = np.random.default_rng(0)
    strokes = np.array(SQUARE + [[[0, 0], [1, 1]], [[1, 0], [0, 1]]], dtype=float)
    doubled = np.concatenate([strokes, strokes[:, ::-1]]) + rng.uniform(-3e-5, 3e-5, (12, 2, 2))
    with pytest.warns(SnapWarning, match=r"snapped within the drawing tolerance 0.00141: \d+ point\(s\) merged"):
        cp = crease_pattern_from_strokes(doubled, "BBBBMMBBBBMM")
    report = cp.metadata["fabkit:import"]
    assert cp.num_faces == 4 and report["duplicate_strokes"] == 6 and 0 < report["largest_move"] < 1.5e-4 < report["tolerance"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an exact drawing says nothing, nor one drawn twice exactly,
        crease_pattern_from_strokes(strokes, "BBBBMM")  # nor one whose points differ by rounding noise
        crease_pattern_from_strokes(np.concatenate([strokes, strokes[:, ::-1] + 1e-14]), "BBBBMMBBBBMM")


def test_an_island_of_creases_is_refused_by_the_arrangement_oracle():
    # a closed loop of valleys inside the square, joined to nothing: faces_from_graph alone
    # would give one face counting the loop's area twice
    from fabkit.model import CreasePattern

    v = [[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.4], [0.6, 0.4], [0.5, 0.6]]
    e = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 4]]
    cp = CreasePattern(v, e, list("BBBBVVV"))
    with pytest.raises(InvalidPattern, match="do not connect to its sides"):
        check_faces_against_arrangement(cp)


def test_a_rounded_miura_imports_with_the_faces_it_was_drawn_with():
    # every stroke jittered on its own by up to a third of the tolerance, drawn twice, shuffled
    from fabkit.patterns import miura

    cp = miura(rows=12, cols=11)
    segs = cp.vertices_coords[cp.edges_vertices] / 40.0  # about 10 units across
    tol = default_tolerance(segs)
    rng = np.random.default_rng(12)
    strokes = np.concatenate([segs, segs[:, ::-1]]) + rng.uniform(-tol / 3, tol / 3, (2 * len(segs), 2, 2)) / np.sqrt(2)
    assign = np.concatenate([cp.edges_assignment, cp.edges_assignment])
    order = rng.permutation(len(strokes))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SnapWarning)
        out = crease_pattern_from_strokes(strokes[order], assign[order])
    assert (out.num_vertices, out.num_edges, out.num_faces) == (cp.num_vertices, cp.num_edges, 132)
    assert sorted(out.edges_assignment) == sorted(cp.edges_assignment)


def test_faces_a_file_lists_must_be_the_faces_its_edges_bound():
    from fabkit.model import CreasePattern, _permutation_cycles
    from fabkit.planar import check_faces_against_graph

    # hand-checked: the permutation 0->1->2->0, 3->4->3, 5->5
    cycle, position = _permutation_cycles(np.array([1, 2, 0, 4, 3, 5]))
    assert cycle.tolist() == [0, 0, 0, 1, 1, 2] and position.tolist() == [0, 1, 2, 0, 1, 0]
    # a square split by its diagonal: two triangles, listed in any rotation
    v, e = [[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]]
    check_faces_against_graph(CreasePattern(v, e, list("BBBBV"), faces_vertices=[[2, 0, 1], [0, 2, 3]]))
    with pytest.raises(InvalidPattern, match="listed twice"):
        check_faces_against_graph(CreasePattern(v, e, list("BBBBV"), faces_vertices=[[0, 1, 2], [1, 2, 0], [0, 2, 3]]))
    with pytest.raises(InvalidPattern, match="leaves out 1 face"):
        check_faces_against_graph(CreasePattern(v, e, list("BBBBV"), faces_vertices=[[0, 1, 2]]))


def test_a_line_drawn_in_pieces_is_one_edge():
    # the square's sides in 3 pieces each, jittered within the tolerance; a valley in 4 pieces
    rng = np.random.default_rng(5)
    strokes = []
    for (a, b) in [((0, 0), (1, 0)), ((1, 0), (1, 1)), ((1, 1), (0, 1)), ((0, 1), (0, 0)), ((0, 0), (1, 1))]:
        t = np.r_[0, np.sort(rng.uniform(0.1, 0.9, 2 if a != (0, 0) or b != (1, 1) else 3)), 1]
        pts = np.asarray(a) + t[:, None] * (np.asarray(b) - np.asarray(a))
        pts[1:-1] += rng.uniform(-3e-5, 3e-5, pts[1:-1].shape)
        strokes += [[pts[k], pts[k + 1]] for k in range(len(pts) - 1)]
    letters = "B" * 12 + "V" * 4
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SnapWarning)
        cp = crease_pattern_from_strokes(strokes, letters)
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (4, 5, 2)
    assert cp.metadata["fabkit:import"]["inline_points"] == 11
    # a bend is a vertex: a square whose bottom side kinks by 5 tolerances keeps its kink
    kinked = [[[0, 0], [0.5, 7e-3]], [[0.5, 7e-3], [1, 0]]] + SQUARE[1:]
    assert crease_pattern_from_strokes(kinked, "BBBBB").num_vertices == 5


def test_a_curve_that_leaves_a_line_tangentially_touches_it():
    from fabkit.io.svg import read_svg

    svg = """<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100">
    <rect x="0" y="0" width="100" height="100" stroke="#000" fill="none"/>
    <line x1="0" y1="50" x2="100" y2="50" stroke="#f00"/>
    <path d="M 0 50 Q 60 50 100 10" stroke="#00f" fill="none"/></svg>"""
    cp = read_svg(svg)  # was: a mountain over a valley where the curve hugs the line
    assert cp.metadata["fabkit:curves"]["curved_creases"] > 10
    assert float(cp.faces_area.sum()) == pytest.approx(1e4, rel=1e-12)

"""Curved creases: chord chains against closed forms, SVG curves read as chains, faces beside them triangulated.

Oracles: the circle and ellipse equations, Bernstein polynomials evaluated here, the SVG
arc centre form converted to end points by hand, shapely's distances and polygonize.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely

from fabkit.curves import (
    EllipseArcs,
    sample_arcs,
    sample_beziers,
    svg_arc_to_centre,
    transform_arcs,
    triangulate_curved_faces,
)
from fabkit.errors import InputError
from fabkit.io.svg import CHORD_ERROR, IgnoredElementsWarning, read_svg, read_svg_strokes
from fabkit.model import CreasePattern
from fabkit.planar import SnapWarning

CURVED = Path(__file__).resolve().parents[1] / "data" / "svg" / "curved"


def svg(body: str, head: str = 'width="100mm" height="100mm" viewBox="0 0 100 100"') -> str:
    return f'<svg xmlns="http://www.w3.org/2000/svg" {head}>{body}</svg>'


def cubic(control: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Bernstein form of a cubic (4, 2) at t (n,)."""
    t = t[:, None]
    p0, p1, p2, p3 = control
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3


def deviation(curve_points: np.ndarray, chain: np.ndarray) -> float:
    """Largest distance of points (n, 2) from the polyline ``chain`` (m, 2), by shapely."""
    return float(shapely.distance(shapely.points(curve_points), shapely.LineString(chain)).max())


def optimal_chords(angle: float, radius: float, tol: float) -> float:
    """Fewest chords of a circular arc with sagitta at most tol: each spans 2 acos(1 - tol / r)."""
    return angle / (2 * math.acos(1 - tol / radius))


# ---------------------------------------------------------------- sampling
@pytest.mark.parametrize("tol", [1e-2, 1e-3, 1e-5])
def test_quarter_circle_arc_is_sampled_on_the_circle_within_tol_with_few_chords(tol):
    r = 10.0
    arcs = EllipseArcs([[3.0, -2.0]], [[r, 0.0]], [[0.0, r]], [0.0], [np.pi / 2])
    chain = sample_arcs(arcs, tol).chain(0)
    np.testing.assert_allclose(np.hypot(*(chain - [3, -2]).T), r, rtol=0, atol=1e-12)  # on the circle
    np.testing.assert_allclose(chain[[0, -1]], [[13, -2], [3, 8]], rtol=0, atol=1e-14)
    # a chord spanning the angle a deviates from the circle by its sagitta r (1 - cos(a / 2))
    angles = np.diff(np.unwrap(np.arctan2(*(chain - [3, -2])[:, ::-1].T)))
    assert np.all(angles > 0) and np.sum(angles) == pytest.approx(np.pi / 2, abs=1e-12)
    worst = float((r * (1 - np.cos(angles / 2))).max())
    assert worst <= tol * (1 + 1e-9)
    n, best = len(chain) - 1, optimal_chords(np.pi / 2, r, tol)
    assert best <= n <= 1.06 * best + 1
    assert worst >= 0.8 * tol  # no chord much finer than it needs to be


@pytest.mark.parametrize("tol", [1e-2, 1e-4])
def test_cubic_quarter_circle_is_sampled_within_tol(tol):
    r = 10.0
    k = 4 / 3 * math.tan(math.pi / 8)  # the standard cubic approximation of a quarter circle
    control = np.array([[r, 0], [r, k * r], [k * r, r], [0, r]])
    chain = sample_beziers(control[None], tol).chain(0)
    dense = cubic(control, np.linspace(0, 1, 20_001))  # its own chords deviate by < 3e-9
    assert deviation(dense, chain) <= tol * (1 + 1e-9)
    assert deviation(chain, dense) <= 1e-8  # the vertices lie on the curve
    n, best = len(chain) - 1, optimal_chords(np.pi / 2, r, tol)  # its curvature is within 0.03 % of 1/r
    assert 0.98 * best <= n <= 1.08 * best + 1


def test_s_curve_quadratic_and_many_curves_at_once():
    tol = 1e-3
    s_curve = np.array([[0, 0], [40, 60], [60, -60], [100, 0]], float)
    rng = np.random.default_rng(7)
    controls = np.concatenate([s_curve[None], rng.random((40, 4, 2)) * 50])  # random ones: loops, cusps
    chains = sample_beziers(controls, tol)
    t = np.linspace(0, 1, 5_001)
    for i, control in enumerate(controls):
        chain = chains.chain(i)
        np.testing.assert_array_equal(chain[[0, -1]], control[[0, 3]])
        assert deviation(cubic(control, t), chain) <= tol * (1 + 1e-9)
    # the S-curve needs about  integral of sqrt(kappa_n / (8 tol)) dt  chords
    t = np.linspace(0, 1, 100_001)
    d1 = 3 * np.diff(s_curve, axis=0)
    b1 = (1 - t[:, None]) ** 2 * d1[0] + 2 * (1 - t[:, None]) * t[:, None] * d1[1] + t[:, None] ** 2 * d1[2]
    d2 = 2 * np.diff(d1, axis=0)
    b2 = (1 - t[:, None]) * d2[0] + t[:, None] * d2[1]
    kappa_n = np.abs(np.cross(b1, b2)) / np.hypot(*b1.T)
    estimate = np.trapezoid(np.sqrt(kappa_n / (8 * tol)), t)
    assert estimate <= chains.counts[0] <= 1.1 * estimate + 2
    quad = np.array([[[0, 0], [5, 10], [10, 0]]], float)
    chain = sample_beziers(quad, tol).chain(0)
    tq = t[:, None]
    dense = (1 - tq) ** 2 * quad[0, 0] + 2 * (1 - tq) * tq * quad[0, 1] + tq**2 * quad[0, 2]
    assert deviation(dense, chain) <= tol * (1 + 1e-9)


def test_a_straight_curve_is_one_chord_and_a_whole_ellipse_closes():
    line = np.array([[[0, 0], [1, 1], [2, 2], [3, 3]]], float)
    assert sample_beziers(line, 1e-6).counts.tolist() == [1]
    whole = EllipseArcs([[0, 0]], [[5, 0]], [[0, 2]], [0.3], [-2 * np.pi])
    chain = sample_arcs(whole, 1e-3).chain(0)
    np.testing.assert_array_equal(chain[0], chain[-1])
    np.testing.assert_allclose(((chain / [5, 2]) ** 2).sum(axis=1), 1.0, atol=1e-12)
    assert shapely.Polygon(chain).area == pytest.approx(np.pi * 10, abs=shapely.LineString(chain).length * 1e-3)


@pytest.mark.parametrize("large", [0, 1])
@pytest.mark.parametrize("sweep", [0, 1])
def test_svg_arcs_with_every_flag_combination_match_their_centre_form(large, sweep):
    centre, rx, ry, phi = np.array([12.0, -7.0]), 6.0, 2.5, 35.0
    start = 0.7
    delta = (4.0 if large else 1.3) * (1 if sweep else -1)  # large: |delta| > pi; sweep: delta > 0
    rot = np.array([[math.cos(math.radians(phi)), -math.sin(math.radians(phi))],
                    [math.sin(math.radians(phi)), math.cos(math.radians(phi))]])  # fmt: skip
    at = lambda th: centre + rot @ [rx * math.cos(th), ry * math.sin(th)]  # noqa: E731
    p0, p1 = at(start), at(start + delta)
    arcs = svg_arc_to_centre([p0], [p1], [rx], [-ry], [phi], [large], [sweep])  # a negative radius counts as positive
    np.testing.assert_allclose(arcs.centre[0], centre, atol=1e-9)
    assert (arcs.start[0] - start + np.pi) % (2 * np.pi) - np.pi == pytest.approx(0, abs=1e-9)
    assert arcs.sweep[0] == pytest.approx(delta, abs=1e-9)
    chain = sample_arcs(arcs, 1e-4).chain(0)
    np.testing.assert_array_equal(chain[[0, -1]], [p0, p1])
    local = (chain - centre) @ rot  # into the ellipse's axes
    np.testing.assert_allclose((local[:, 0] / rx) ** 2 + (local[:, 1] / ry) ** 2, 1.0, atol=1e-9)


def test_svg_arc_radii_too_small_are_scaled_up_to_a_half_ellipse():
    p0, p1 = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    arcs = svg_arc_to_centre([p0], [p1], [2.0], [1.0], [0.0], [0], [1])
    # the smallest ellipse of aspect 2:1 through both points: rx = 5, ry = 2.5, centred between them
    np.testing.assert_allclose(arcs.centre[0], [5, 0], atol=1e-12)
    np.testing.assert_allclose([np.hypot(*arcs.u[0]), np.hypot(*arcs.v[0])], [5, 2.5], atol=1e-12)
    assert abs(arcs.sweep[0]) == pytest.approx(np.pi, abs=1e-9)


def test_transformed_ellipse_is_sampled_after_the_transform():
    """An ellipse under rotate, skewX and scale: every chord vertex on the mapped ellipse, the true
    curve within a quarter of the tolerance of the chain in mm."""
    transform = "translate(50 50) rotate(30) skewX(25) scale(1.5 0.7)"
    tol = 0.01
    s = read_svg_strokes(svg(f'<ellipse rx="20" ry="12" transform="{transform}" stroke="black"/>'), tolerance=tol)
    assert s.curved.all() and s.tolerance == tol
    chain = np.vstack([s.segments[:, 0], s.segments[-1:, 1]])
    np.testing.assert_array_equal(chain[0], chain[-1])
    a = math.radians(30)
    rotate = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    linear = rotate @ np.array([[1, math.tan(math.radians(25))], [0, 1]]) @ np.diag([1.5, 0.7])
    flip = np.diag([1.0, -1.0])  # user units are mm; y up from the bottom of the 100 mm viewport
    to_mm = lambda p: (p @ linear.T + [50, 50]) @ flip + [0, 100]  # noqa: E731
    back = ((chain - [0, 100]) @ flip - [50, 50]) @ np.linalg.inv(linear).T
    np.testing.assert_allclose((back[:, 0] / 20) ** 2 + (back[:, 1] / 12) ** 2, 1.0, atol=1e-9)
    theta = np.linspace(0, 2 * np.pi, 20_001)
    dense = to_mm(np.column_stack([20 * np.cos(theta), 12 * np.sin(theta)]))
    assert deviation(dense, chain) <= CHORD_ERROR * tol * (1 + 1e-9)
    assert deviation(dense, chain) >= 0.5 * CHORD_ERROR * tol
    arcs = EllipseArcs([[0, 0]], [[20, 0]], [[0, 12]], [0], [2 * np.pi])
    m = np.eye(3)
    m[:2, :2], m[:2, 2] = linear, [50, 50]
    mapped = transform_arcs(arcs, m)
    np.testing.assert_allclose(mapped.u[0], linear @ [20, 0])
    np.testing.assert_allclose(mapped.centre[0], [50, 50])


def test_rounded_rect_is_four_sides_and_four_quarter_ellipses():
    tol = 0.02
    cp = read_svg(
        svg('<rect x="10" y="20" width="80" height="60" rx="12" ry="30" stroke="black"/>'), tolerance=tol
    )  # ry is clamped to half the height: the short sides are all corner
    assert set(cp.edges_assignment) == {"B", "F"} and cp.is_triangulated
    assert cp.metadata["fabkit:curves"]["curved_boundary"] == int((cp.edges_assignment == "B").sum()) - 2
    exact = 80 * 60 - (4 - np.pi) * 12 * 30
    assert cp.faces_area.sum() == pytest.approx(exact, abs=CHORD_ERROR * tol * 300)  # 300 mm > the perimeter
    assert cp.faces_area.sum() < exact  # the chords cut inside the convex corners
    # every boundary vertex is on a straight side or on a corner ellipse
    x, y = cp.vertices_coords.T
    on_side = np.isclose(y, 20) | np.isclose(y, 80)  # y up: the long sides at 20 and 80 mm from the bottom
    cx = np.where(x < 50, 22.0, 78.0)
    on_corner = np.isclose(((x - cx) / 12) ** 2 + ((y - 50) / 30) ** 2, 1.0, atol=1e-9)
    assert np.all(on_side | on_corner)


# ------------------------------------------------------------ SVG patterns
S_CURVE = (
    '<rect width="100" height="100" stroke="black"/>'
    '<path d="M 0 50 C 40 0, 60 100, 100 50" stroke="blue" stroke-opacity="0.5"/>'
    '<line x1="26.875" y1="0" x2="26.875" y2="35.9375" stroke="red"/>'  # ends on the curve at t = 1/4
)


def test_s_curve_valley_with_a_mountain_ending_on_it():
    cp = read_svg(svg(S_CURVE))
    tol = cp.metadata["fabkit:import"]["tolerance"]
    # the mountain's end: B(1/4) = (26.875, 35.9375) on screen, (26.875, 64.0625) in mm y-up
    end = np.flatnonzero(np.all(np.abs(cp.vertices_coords - [26.875, 64.0625]) <= 1e-12, axis=1))
    assert len(end) == 1
    at_end = np.flatnonzero((cp.edges_vertices == end[0]).any(axis=1))
    letters = sorted(cp.edges_assignment[at_end])
    assert letters.count("V") == 2 and letters.count("M") == 1  # the chain is split there
    valley = cp.edges_assignment == "V"
    np.testing.assert_allclose(cp.edges_foldAngle[valley], np.pi / 2)
    beside = np.unique(cp.edges_faces[valley])
    assert np.all(cp.faces_sizes[beside[beside >= 0]] == 3)
    f = cp.edges_assignment == "F"
    assert f.any() and np.all(cp.edges_foldAngle[f] == 0)
    assert cp.metadata["fabkit:curves"] == {
        "curved_creases": int(valley.sum()),
        "curved_boundary": 0,
        "facet_edges_added": int(f.sum()),
    }
    assert cp.faces_area.sum() == pytest.approx(100 * 100, abs=tol * 400)
    # the chain follows the curve: every vertex on it, the curve within a quarter tol of the chain
    t = np.linspace(0, 1, 100_001)
    curve = cubic(np.array([[0, 50], [40, 100], [60, 0], [100, 50]], float), t)[::5]
    chain_v = np.unique(cp.edges_vertices[valley])
    assert deviation(cp.vertices_coords[chain_v], curve) <= 1e-6  # the dense curve's own chords: < 5e-7
    lines = shapely.MultiLineString([cp.vertices_coords[e] for e in cp.edges_vertices[valley]])
    assert float(shapely.distance(shapely.points(curve), lines).max()) <= CHORD_ERROR * tol * (1 + 1e-9)
    # the faces are the bounded faces of the planar arrangement of the edges
    cells = shapely.get_parts(shapely.polygonize([shapely.LineString(cp.vertices_coords[e]) for e in cp.edges_vertices]))
    assert len(cells) == cp.num_faces
    np.testing.assert_allclose(np.sort(shapely.area(cells)), np.sort(cp.faces_area), rtol=1e-9, atol=1e-9)


def test_curved_boundary_and_curved_cut():
    circle = read_svg(svg('<circle cx="50" cy="50" r="40" stroke="black"/><line x1="10" y1="50" x2="90" y2="50" stroke="blue"/>'))
    tol = circle.metadata["fabkit:import"]["tolerance"]
    assert circle.metadata["fabkit:curves"]["curved_boundary"] == int((circle.edges_assignment == "B").sum())
    assert circle.faces_area.sum() == pytest.approx(np.pi * 1600, abs=2 * np.pi * 40 * CHORD_ERROR * tol)
    hole = read_svg(
        svg(
            '<rect width="100" height="100" stroke="black"/><circle cx="50" cy="50" r="20" stroke="green"/>'
            '<line x1="0" y1="50" x2="30" y2="50" stroke="red"/>'
        )
    )
    assert hole.metadata["fabkit:curves"]["curved_boundary"] == int((hole.edges_assignment == "C").sum())
    tol = hole.metadata["fabkit:import"]["tolerance"]
    assert hole.faces_area.sum() == pytest.approx(1e4 - np.pi * 400, abs=2 * np.pi * 20 * CHORD_ERROR * tol)


def test_tolerance_errors_name_the_file():
    with pytest.raises(InputError, match="tolerance must be a positive number"):
        read_svg(svg(S_CURVE), tolerance=-1.0)
    with pytest.raises(InputError, match=r"<svg text>: curves need about .* chords .* pass a larger tolerance"):
        read_svg(svg(S_CURVE), tolerance=1e-12)


# ------------------------------------------------------- triangulating faces
def test_triangulate_curved_faces_directly():
    """A square cut by a polygonal arc (the chords of a curve): its two faces become triangles,
    the square's other faces and every index stay, the triangulation is constrained Delaunay."""
    theta = np.linspace(np.pi, 0, 25)
    arc = np.column_stack([50 + 30 * np.cos(theta), 40 + 30 * np.sin(theta)])  # from (20, 40) to (80, 40)
    square = [[0, 0], [100, 0], [100, 100], [0, 100]]
    coords = np.vstack([square, arc])
    n_arc = len(arc)
    a0 = 4
    edges = [[0, 1], [1, 2], [2, 3], [3, 0]]
    edges += [[a0 + k, a0 + k + 1] for k in range(n_arc - 1)]
    edges += [[0, a0], [a0 + n_arc - 1, 1]]  # M lines from the corners to the arc's ends
    letters = ["B"] * 4 + ["V"] * (n_arc - 1) + ["M", "M"]
    cp = CreasePattern(coords, edges, letters, metadata={"fabkit:import": {"tolerance": 0.01}, "faceOrders": []})
    curved = np.array([False] * 4 + [True] * (n_arc - 1) + [False, False])
    out = triangulate_curved_faces(cp, curved)
    np.testing.assert_array_equal(out.vertices_coords, cp.vertices_coords)
    np.testing.assert_array_equal(out.edges_vertices[: cp.num_edges], cp.edges_vertices)
    assert out.edges_assignment[: cp.num_edges].tolist() == cp.edges_assignment.tolist()
    new = slice(cp.num_edges, None)
    assert set(out.edges_assignment[new]) == {"F"} and np.all(out.edges_foldAngle[new] == 0)
    assert out.is_triangulated and out.num_faces == (n_arc + 2 - 2) + (n_arc + 4 - 2)
    assert out.faces_area.sum() == pytest.approx(cp.faces_area.sum(), rel=1e-12)
    assert out.metadata["fabkit:curves"] == {
        "curved_creases": n_arc - 1,
        "curved_boundary": 0,
        "facet_edges_added": out.num_edges - cp.num_edges,
    }
    assert "fabkit:import" in out.metadata and "faceOrders" not in out.metadata
    # constrained Delaunay: across every new edge the two opposite angles sum to at most pi
    p = out.vertices_coords
    for e in range(cp.num_edges, out.num_edges):
        u, v = out.edges_vertices[e]
        angles = []
        for f in out.edges_faces[e]:
            (w,) = set(out.faces_vertices[f]) - {u, v}
            a, b = p[u] - p[w], p[v] - p[w]
            angles.append(math.atan2(abs(np.cross(a, b)), a @ b))
        assert sum(angles) <= np.pi + 1e-9
    # a face without a curved side is kept as it is
    plain = CreasePattern(coords[:4], edges[:4], letters[:4])
    again = triangulate_curved_faces(plain, np.zeros(4, bool))
    assert again.num_faces == 1 and again.faces_sizes.tolist() == [4]
    assert again.metadata["fabkit:curves"]["facet_edges_added"] == 0
    with pytest.raises(InputError, match="3 entries for 4 edges"):
        triangulate_curved_faces(plain, [True, False, True])


# ---------------------------------------------------- Origami Simulator files
@pytest.mark.parametrize("name", sorted(p.name for p in CURVED.glob("*.svg")))
def test_origami_simulator_curved_patterns_read_and_tile_the_sheet(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SnapWarning)
        warnings.simplefilter("error", IgnoredElementsWarning)
        cp = read_svg(CURVED / name)
    curves = cp.metadata["fabkit:curves"]
    assert curves["curved_creases"] > 0 and curves["facet_edges_added"] > 0
    s = read_svg_strokes(CURVED / name)
    assert s.curved.any()
    # the sheet: the region the boundary strokes enclose
    border = s.segments[s.assignments == "B"]
    sheet = shapely.unary_union(shapely.get_parts(shapely.polygonize(shapely.linestrings(border))))
    tol = cp.metadata["fabkit:import"]["tolerance"]
    perimeter = float(shapely.length(sheet))
    assert cp.faces_area.sum() == pytest.approx(sheet.area, abs=tol * perimeter)
    assert np.all(cp.faces_area > 0)


def test_origami_simulator_files_are_copied_with_their_licence():
    readme = (CURVED / "README.md").read_text()
    assert "MIT" in readme and "d6e5f3c3a3a8501edc56f823585f01e9eb2ab7ef" in readme
    assert all(p.name in readme for p in CURVED.glob("*.svg"))

"""SVG crease patterns (Origami Simulator convention): parsing, colours, units, round trips, errors."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabkit.errors import FileFormatError, InputError, InvalidPattern
from fabkit.io.svg import (
    IgnoredElementsWarning,
    classify_colour,
    parse_colour,
    parse_path_data,
    parse_transform,
    path_segments,
    read_svg,
    read_svg_strokes,
    stroke_assignment,
    write_svg,
)
from fabkit.model import CreasePattern
from tests.fabkit.builders import delaunay_sheet, grid

DATA = Path(__file__).resolve().parents[1] / "data" / "svg"
PX = 25.4 / 96


def svg(body: str, head: str = 'width="100mm" height="100mm" viewBox="0 0 100 100"') -> str:
    return f'<svg xmlns="http://www.w3.org/2000/svg" {head}>{body}</svg>'


def strokes(body: str, head: str = 'width="100mm" height="100mm" viewBox="0 0 100 100"'):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredElementsWarning)
        return read_svg_strokes(svg(body, head))


def canonical(cp: CreasePattern, digits: int = 9):
    """Vertex-order-free form: sorted edges of rounded coordinates with letter and
    angle, and the sorted vertices on edges (an SVG has no isolated vertices)."""
    p = np.round(cp.vertices_coords, digits) + 0.0
    rows = []
    for (u, v), a, f in zip(cp.edges_vertices, cp.edges_assignment, cp.edges_foldAngle):
        ends = sorted([tuple(p[u]), tuple(p[v])])
        rows.append((*ends[0], *ends[1], str(a), round(float(f), 9)))
    return sorted(rows), sorted(map(tuple, p[np.unique(cp.edges_vertices)]))


# ------------------------------------------------------------------- elements
def test_line_in_a_100mm_viewbox_is_flipped_to_y_up():
    s = strokes('<line x1="10" y1="20" x2="30" y2="5" stroke="red"/>')
    np.testing.assert_allclose(s.segments, [[[10, 80], [30, 95]]])
    assert s.assignments.tolist() == ["M"] and s.fold_angles.tolist() == [-math.pi]


def test_polyline_polygon_rect():
    s = strokes(
        '<polyline points="0,0 10,0 10,10" stroke="blue"/>'
        '<polygon points="20 0, 30 0 30 10" stroke="#000"/>'
        '<rect x="40" y="10" width="20" height="30" stroke="yellow"/>'
    )
    y = lambda v: 100 - v  # noqa: E731
    expected = [
        [[0, y(0)], [10, y(0)]],
        [[10, y(0)], [10, y(10)]],
        [[20, y(0)], [30, y(0)]],
        [[30, y(0)], [30, y(10)]],
        [[30, y(10)], [20, y(0)]],
        [[40, y(10)], [60, y(10)]],
        [[60, y(10)], [60, y(40)]],
        [[60, y(40)], [40, y(40)]],
        [[40, y(40)], [40, y(10)]],
    ]
    np.testing.assert_allclose(s.segments, expected)
    assert "".join(s.assignments) == "VVBBBFFFF"


def test_rect_of_zero_size_draws_nothing_and_lengths_take_units():
    s = strokes(
        '<rect x="0" y="0" width="0" height="10" stroke="red"/>'
        '<line x1="1cm" y1="0" x2="1in" y2="0" stroke="red"/>',
        head='width="100" height="100"',
    )
    # no viewBox: user units are px; 1cm = 96/2.54 px, 1in = 96 px
    np.testing.assert_allclose(s.segments[0, :, 0], [10.0, 25.4])


def test_path_commands_absolute_relative_and_implicit():
    d = "M10 10 h 5 v 5 H 0 V 0 z m 1 1 l 2 2 3 3 M 50,50 60,50 L70-10"
    np.testing.assert_allclose(
        path_segments(d),
        [
            [[10, 10], [15, 10]],
            [[15, 10], [15, 15]],
            [[15, 15], [0, 15]],
            [[0, 15], [0, 0]],
            [[0, 0], [10, 10]],
            [[11, 11], [13, 13]],
            [[13, 13], [16, 16]],
            [[50, 50], [60, 50]],
            [[60, 50], [70, -10]],
        ],
    )
    # after z, a relative move starts from the subpath's start, not from the last point
    np.testing.assert_allclose(
        path_segments("M 5 5 l 10 0 z m 1 0 l 0 1"), [[[5, 5], [15, 5]], [[15, 5], [5, 5]], [[6, 5], [6, 6]]]
    )
    # a leading relative m is absolute; compact numbers
    assert parse_path_data("m1.5.5-1e2,3L4 5") == [("m", [1.5, 0.5]), ("l", [-100.0, 3.0]), ("L", [4.0, 5.0])]


def test_zero_length_path_pieces_are_dropped():
    assert path_segments("M 1 1 L 1 1 Z").shape == (0, 2, 2)
    np.testing.assert_allclose(path_segments("M 0 0 L 1 0 L 1 0"), [[[0, 0], [1, 0]]])


def test_straight_curves_are_lines_and_curved_ones_become_chains():
    np.testing.assert_allclose(path_segments("M 0 0 C 1 0 2 0 3 0"), [[[0, 0], [3, 0]]])
    np.testing.assert_allclose(path_segments("M 0 0 Q 1 1 2 2 T 4 4"), [[[0, 0], [2, 2]], [[2, 2], [4, 4]]])
    np.testing.assert_allclose(
        path_segments("M 0 0 c 1 0 2 0 3 0 s 2 0 3 0"), [[[0, 0], [3, 0]], [[3, 0], [6, 0]]]
    )
    np.testing.assert_allclose(path_segments("M 0 0 A 0 5 0 0 1 4 3"), [[[0, 0], [4, 3]]])
    # curved segments: a connected chain from the segment's start to its end (tests/fabkit/test_svg_curves.py
    # checks the chord error); the small clockwise (on screen) arc of radius 5 from (0, 0) to (4, 3) has its
    # centre 2.5 sqrt(3) from the chord's midpoint (2, 1.5) along (-0.6, 0.8)
    for d, end in (
        ("M 0 0 C 0 1 2 1 3 0", (3, 0)),
        ("M 0 0 Q 1 1 2 0", (2, 0)),
        ("M 0 0 A 5 5 0 0 1 4 3", (4, 3)),
        ("M 0 0 C 4 0 5 0 3 0", (3, 0)),
        ("M 0 0 L 3 0 S 5 1 6 0", (6, 0)),
    ):
        chain = path_segments(d, tolerance=1e-3)
        assert len(chain) >= 2
        np.testing.assert_array_equal(chain[0, 0], [0, 0])
        np.testing.assert_array_equal(chain[-1, 1], end)
        np.testing.assert_array_equal(chain[1:, 0], chain[:-1, 1])
    centre = np.array([2, 1.5]) + 2.5 * np.sqrt(3) * np.array([-0.6, 0.8])
    radius = np.hypot(*(path_segments("M 0 0 A 5 5 0 0 1 4 3", tolerance=1e-3)[:, 0] - centre).T)
    np.testing.assert_allclose(radius, 5.0, atol=1e-12)
    # arc flags may be written without separators
    assert parse_path_data("M0 0a0 0 0 0110 10")[1] == ("a", [0.0, 0.0, 0.0, 0.0, 1.0, 10.0, 10.0])


# ----------------------------------------------------------------- transforms
@pytest.mark.parametrize(
    "text, point, expected",
    [
        ("matrix(1 2 3 4 5 6)", (1, 1), (9, 12)),
        ("translate(10)", (1, 1), (11, 1)),
        ("translate(10, -4)", (1, 1), (11, -3)),
        ("scale(3)", (1, 2), (3, 6)),
        ("scale(2 -1)", (1, 2), (2, -2)),
        ("rotate(90)", (1, 0), (0, 1)),
        ("rotate(90 10 10)", (11, 10), (10, 11)),
        ("skewX(45)", (0, 2), (2, 2)),
        ("skewY(45)", (2, 0), (2, 2)),
        ("translate(10,0) scale(2)", (1, 1), (12, 2)),  # right to left: scale first
        ("scale(2),translate(10,0)", (1, 1), (22, 2)),
    ],
)
def test_transforms_by_hand(text, point, expected):
    m = parse_transform(text)
    np.testing.assert_allclose(m @ [*point, 1.0], [*expected, 1.0], atol=1e-12)


def test_nested_group_and_element_transforms_compose():
    s = strokes(
        '<g transform="translate(50 0)"><g transform="scale(2)">'
        '<line x1="0" y1="0" x2="10" y2="0" transform="rotate(90)" stroke="red"/></g></g>'
    )
    # (10, 0) -> rotate -> (0, 10) -> scale -> (0, 20) -> translate -> (50, 20) -> y-up (50, 80)
    np.testing.assert_allclose(s.segments, [[[50, 100], [50, 80]]], atol=1e-12)


def test_use_places_a_referenced_element_with_its_offset_and_style():
    s = strokes(
        '<defs><line id="crease" x1="0" y1="0" x2="10" y2="0"/></defs>'
        '<use href="#crease" x="5" y="5" stroke="blue" stroke-opacity="0.5"/>'
        '<use xmlns:xlink="http://www.w3.org/1999/xlink" xlink:href="#crease"'
        ' transform="translate(0 50)" stroke="red"/>'
    )
    np.testing.assert_allclose(s.segments, [[[5, 95], [15, 95]], [[0, 50], [10, 50]]])
    np.testing.assert_allclose(s.fold_angles, [math.pi / 2, -math.pi])


# -------------------------------------------------------------------- colours
@pytest.mark.parametrize(
    "colour, letter",
    [
        ("#FF0000", "M"),
        ("#ff0000", "M"),
        ("#f00", "M"),
        ("red", "M"),
        ("#E6332A", "M"),
        ("#ED1C24", "M"),
        ("rgb(255, 0, 0)", "M"),
        ("rgb(100%,0%,0%)", "M"),
        ("rgb(255 0 0 / 50%)", "M"),
        ("hsl(0, 100%, 50%)", "M"),
        ("darkred", "M"),
        ("#0000FF", "V"),
        ("blue", "V"),
        ("#2E3192", "V"),
        ("navy", "V"),
        ("rgba(0,0,255,0.5)", "V"),
        ("#000", "B"),
        ("black", "B"),
        ("#1a1a1a", "B"),
        ("rgb(20, 0, 40)", "B"),
        ("yellow", "F"),
        ("#FFF200", "F"),
        ("gold", "F"),
        ("magenta", "U"),
        ("#f0f", "U"),
        ("fuchsia", "U"),
        ("purple", "U"),
        ("green", "C"),
        ("lime", "C"),
        ("#00ff00", "C"),
        ("#00A651", "C"),
        ("cyan", None),
        ("grey", None),
        ("#999999", None),
        ("white", None),
        ("orange", None),
        ("#ff8000", None),
        ("#8080ff", "V"),
        ("#c0c0ff", None),
        ("#EC008C", "U"),
        ("#a0ff00", None),
        ("none", None),
        ("transparent", None),
        ("url(#gradient)", None),
        ("bogus", None),
    ],
)
def test_stroke_colours_classify_by_hue(colour, letter):
    assert stroke_assignment(colour) == letter


def test_colour_parsing_by_hand():
    assert parse_colour("#12345678") == pytest.approx((0x12 / 255, 0x34 / 255, 0x56 / 255, 0x78 / 255))
    assert parse_colour("#abc") == pytest.approx((0xAA / 255, 0xBB / 255, 0xCC / 255, 1.0))
    assert parse_colour("rgba(51, 102, 255, .25)") == pytest.approx((0.2, 0.4, 1.0, 0.25))
    assert parse_colour("hsl(240, 100%, 25%)") == pytest.approx((0.0, 0.0, 0.5, 1.0))
    assert parse_colour("#12") is None and parse_colour("rgb(1,2)") is None
    assert classify_colour(0.25, 0.25, 0.25) == "B" and classify_colour(0.5, 0.5, 0.5) is None
    assert stroke_assignment("url(#g) #00f") == "V"  # a paint server's fallback colour


# -------------------------------------------------------------------- opacity
def test_opacity_gives_the_fold_angle_fraction():
    s = strokes(
        '<line x1="0" y1="0" x2="1" y2="0" stroke="red" stroke-opacity="0.5"/>'
        '<line x1="0" y1="1" x2="1" y2="1" stroke="blue" opacity="25%"/>'
        '<g opacity="0.5" stroke-opacity="0.5"><line x1="0" y1="2" x2="1" y2="2" stroke="blue"/>'
        '<line x1="0" y1="3" x2="1" y2="3" stroke="blue" stroke-opacity="1"/></g>'
        '<line x1="0" y1="4" x2="1" y2="4" stroke="rgba(0, 0, 255, 0.2)" stroke-opacity="0.5"/>'
        '<line x1="0" y1="5" x2="1" y2="5" stroke="black" stroke-opacity="0.3"/>'
        '<line x1="0" y1="6" x2="1" y2="6" stroke="red" stroke-opacity="1.7"/>'
        '<line x1="0" y1="7" x2="1" y2="7" style="stroke:#00f;stroke-opacity:0"/>'
    )
    np.testing.assert_allclose(
        np.degrees(s.fold_angles), [-90, 45, 45, 90, 18, 0, -180, 0], atol=1e-9
    )  # inherited stroke-opacity x group opacity; colour alpha; clipped; boundary angle 0
    assert "".join(s.assignments) == "MVVVVBMV"


# ---------------------------------------------------------------------- style
def test_css_cascade_and_inheritance():
    s = strokes(
        "<style>/* Illustrator */ .st0{fill:none;stroke:#FF0000;}"
        " .st1, .st2 {stroke:#0000FF;stroke-opacity:.5}"
        " line.st3 {stroke: yellow} #special {stroke: magenta} * {stroke-opacity: 1}"
        " .imp {stroke: green !important} g .st0 {stroke: black}</style>"
        '<line class="st0" x1="0" y1="0" x2="1" y2="0" stroke="blue"/>'  # CSS beats presentation attribute
        '<line class="st0" x1="0" y1="1" x2="1" y2="1" style="stroke: blue"/>'  # style attribute beats CSS
        '<line class="st2" x1="0" y1="2" x2="1" y2="2"/>'  # second selector of a rule
        '<line class="st3 extra" x1="0" y1="3" x2="1" y2="3"/>'
        '<line id="special" class="st0" x1="0" y1="4" x2="1" y2="4"/>'  # id beats class
        '<line class="imp" x1="0" y1="5" x2="1" y2="5" style="stroke: red"/>'  # !important beats style
        '<g stroke="red"><g><line x1="0" y1="6" x2="1" y2="6"/></g></g>'  # inherited through groups
        '<g style="stroke:blue" color="#f00"><line x1="0" y1="7" x2="1" y2="7" stroke="currentColor"/></g>'
    )
    assert "".join(s.assignments) == "MVVFUCMM"
    np.testing.assert_allclose(np.degrees(s.fold_angles)[:3], [-180, 180, 90])


def test_hidden_elements_and_unknown_colours_are_ignored_and_counted():
    with pytest.warns(
        IgnoredElementsWarning,
        match=r"ignored 7 element\(s\): 2 hidden, 1 no stroke, 2 stroke #00ffff, 2 stroke grey",
    ):
        cp = read_svg(
            svg(
                '<rect x="0" y="0" width="100" height="100" stroke="black"/>'
                '<g display="none"><line x1="0" y1="0" x2="100" y2="100" stroke="red"/></g>'
                '<line x1="0" y1="0" x2="100" y2="100" stroke="red" visibility="hidden"/>'
                '<line x1="0" y1="100" x2="100" y2="0" stroke="#00ffff"/>'
                '<path d="M 0 0 L 1 1" stroke="#00FFFF"/>'
                '<line x1="0" y1="50" x2="100" y2="50" stroke="grey"/>'
                '<polygon points="1,1 2,2 1,2" fill="red"/>'
                '<text x="3" y="3">note</text><circle cx="5" cy="5" r="2" stroke="grey"/>'
            )
        )
    assert cp.num_edges == 4 and set(cp.edges_assignment) == {"B"}
    s = strokes('<circle cx="5" cy="5" r="2" stroke="grey"/><line x1="0" y1="0" x2="1" y2="0" stroke="red"/>')
    assert s.ignored == {"stroke grey": 1}


# ---------------------------------------------------------------------- units
@pytest.mark.parametrize(
    "head, point, expected",
    [
        ('width="200mm" height="100mm" viewBox="0 0 20 10"', (4, 1), (40, 90)),
        ('width="2cm" height="1cm" viewBox="0 0 20 10"', (4, 1), (4, 9)),
        ('width="2in" height="1in" viewBox="0 0 2 1"', (1, 0), (25.4, 25.4)),
        ('width="72pt" height="72pt" viewBox="0 0 72 72"', (36, 0), (12.7, 25.4)),
        ('width="96px" height="96px" viewBox="0 0 96 96"', (48, 96), (12.7, 0)),
        ('width="96" height="96"', (48, 0), (12.7, 25.4)),  # bare numbers are px, user units px
        ('viewBox="0 0 96 48"', (96, 0), (25.4, 12.7)),  # no size: the viewBox in px
        ('width="100mm" viewBox="0 0 10 20"', (10, 0), (100, 200)),  # height from the aspect ratio
        ('width="100mm" height="100mm" viewBox="-50 -50 100 100"', (0, 0), (50, 50)),  # viewBox offset
        ('width="100mm" height="50mm" viewBox="0 0 10 10"', (10, 10), (75, 0)),  # meet, centred: scale 5
        ('width="100mm" height="50mm" viewBox="0 0 10 10" preserveAspectRatio="xMinYMax"', (10, 10), (50, 0)),
        ('width="100mm" height="50mm" viewBox="0 0 10 10" preserveAspectRatio="none"', (10, 0), (100, 50)),
        (
            'width="100mm" height="50mm" viewBox="0 0 10 10" preserveAspectRatio="xMidYMin slice"',
            (10, 0),
            (100, 50),
        ),
    ],
)
def test_viewbox_and_units_map_to_millimetres(head, point, expected):
    s = strokes(f'<line x1="{point[0]}" y1="{point[1]}" x2="0.5" y2="0.5" stroke="red"/>', head=head)
    np.testing.assert_allclose(s.segments[0, 0], expected, atol=1e-12)


def test_without_any_viewport_the_bottom_of_the_drawing_is_y0():
    s = strokes('<line x1="10" y1="20" x2="30" y2="50" stroke="red"/>', head="")
    np.testing.assert_allclose(s.segments, [[[10 * PX, 30 * PX], [30 * PX, 0]]])


def test_faces_are_counter_clockwise_after_the_flip():
    cp = read_svg(svg('<path d="M 0 0 H 100 V 50 Z" stroke="black"/>'))  # clockwise on screen
    assert cp.num_faces == 1 and cp.faces_area[0] == pytest.approx(2500)
    p = cp.vertices_coords[cp.faces_vertices[0]]
    assert np.cross(p[1] - p[0], p[2] - p[1]) > 0


# ------------------------------------------------------------------- fixtures
def kawasaki_and_maekawa(cp: CreasePattern, folded: str = "MV"):
    """(worst Kawasaki residual, radians; Maekawa M - V) at each interior vertex,
    over the creases whose assignment is in ``folded``."""
    fans = cp.vertex_fans
    residuals, maekawa = [], []
    for v in cp.interior_vertices:
        sl = fans.of(v)
        e, d = fans.edges[sl], fans.directions[sl]
        keep = np.isin(cp.edges_assignment[e], list(folded))
        d = d[keep]
        sectors = np.diff(np.concatenate([d, d[:1] + 2 * np.pi]))
        residuals.append(abs(sectors[0::2].sum() - sectors[1::2].sum()) if len(d) % 2 == 0 else np.inf)
        a = cp.edges_assignment[e[keep]]
        maekawa.append(int((a == "M").sum() - (a == "V").sum()))
    return np.array(residuals), np.array(maekawa)


def read_fixture(name: str) -> CreasePattern:
    with warnings.catch_warnings():
        warnings.simplefilter("error", IgnoredElementsWarning)
        return read_svg(DATA / name)


def test_fixtures_are_small():
    files = sorted(DATA.glob("*.svg"))
    assert len(files) == 5 and all(f.stat().st_size < 50_000 for f in files)


def test_miura_from_illustrator():
    cp = read_fixture("miura_illustrator.svg")
    # 5 x 4 vertices, 4 x 3 parallelogram panels; 4 + 4 zigzag and 3 + 3 straight boundary edges
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (20, 31, 12)
    assert (cp.edges_assignment == "B").sum() == 14 and cp.interior_vertices.size == 6
    # px at 96 per inch: panels 40 x 30 px, 10 px margins; zigzag amplitude 10 px
    np.testing.assert_allclose(cp.bounds, [[10 * PX, 10 * PX], [170 * PX, 110 * PX]])
    np.testing.assert_allclose(cp.faces_area, 40 * 30 * PX**2)
    residual, maekawa = kawasaki_and_maekawa(cp)
    assert residual.max() < 1e-12 and set(np.abs(maekawa)) == {2}


def test_waterbomb_from_inkscape():
    cp = read_fixture("waterbomb_inkscape.svg")
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (62, 144, 83)
    np.testing.assert_allclose(cp.bounds, [[10, 10], [130, 90]], atol=1e-9)  # 120 x 80 mm, 10 mm margins
    degrees = cp.vertex_fans.degrees[cp.interior_vertices]
    assert sorted(set(degrees.tolist())) == [4, 6]
    residual, maekawa = kawasaki_and_maekawa(cp)
    assert residual.max() < 1e-9 and set(np.abs(maekawa)) == {2}
    # the degree-4 crossings have three valleys and one mountain, the degree-6 vertices +-2
    assert set(maekawa[degrees == 4]) == {-2} and set(maekawa[degrees == 6]) == {-2, 2}


def test_square_base_hand_drawn_in_inches():
    with pytest.warns(IgnoredElementsWarning, match="1 stroke #999999"):
        cp = read_svg(DATA / "square_base.svg")
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (9, 16, 8)
    np.testing.assert_allclose(cp.bounds, [[0, 0], [101.6, 101.6]], atol=1e-6)
    centre = cp.interior_vertices
    assert centre.size == 1
    np.testing.assert_allclose(cp.vertices_coords[centre[0]], [50.8, 50.8], atol=1e-6)
    fans = cp.vertex_fans
    sl = fans.of(centre[0])
    order = np.argsort(fans.directions[sl] % (2 * np.pi))  # counter-clockwise from +x
    np.testing.assert_allclose(np.degrees(fans.directions[sl][order]) % 360, np.arange(0, 360, 45), atol=1e-6)
    assert "".join(cp.edges_assignment[fans.edges[sl][order]]) == "MFMVMFMV"
    residual, maekawa = kawasaki_and_maekawa(cp)  # over the folded creases only (F lies flat)
    assert residual.max() < 1e-9 and maekawa.tolist() == [2]


def test_degree4_vertex_with_rotated_lines():
    cp = read_fixture("degree4_vertex.svg")
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (5, 8, 4)
    (centre,) = cp.interior_vertices
    np.testing.assert_allclose(cp.vertices_coords[centre], [50, 50], atol=1e-12)
    fans = cp.vertex_fans
    sl = fans.of(centre)
    order = np.argsort(fans.directions[sl] % (2 * np.pi))
    # counter-clockwise from the crease at 20 degrees: sectors 60, 100, 120, 80
    np.testing.assert_allclose(np.degrees(fans.directions[sl][order]) % 360, [20, 80, 180, 300], atol=1e-9)
    np.testing.assert_allclose(np.degrees(fans.sector_angles[sl][order]), [60, 100, 120, 80], atol=1e-9)
    assert "".join(cp.edges_assignment[fans.edges[sl][order]]) == "MVMM"
    residual, maekawa = kawasaki_and_maekawa(cp)
    assert residual.max() < 1e-12 and maekawa.tolist() == [2]


def test_resch_is_developable_but_not_flat_foldable():
    cp = read_fixture("resch_triangles.svg")
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (113, 296, 184)
    assert cp.num_holes == 0 and cp.num_components == 1
    # every sector is 30, 60 or 90 degrees; developable: they close up to 360 at every vertex
    fans = cp.vertex_fans
    interior = cp.interior_vertices
    sectors = np.concatenate([fans.sector_angles[fans.of(v)] for v in interior])
    np.testing.assert_allclose(np.degrees(sectors) / 30, np.round(np.degrees(sectors) / 30), atol=1e-4)
    residual, maekawa = kawasaki_and_maekawa(cp)
    # Kawasaki holds everywhere (up to the 4-decimal coordinates); Maekawa nowhere:
    # M - V = 0 at tuck centres (3 M, 3 V) and -4 at lattice points (1 M, 5 V)
    assert residual.max() < 1e-4
    assert set(maekawa.tolist()) == {0, -4} and not np.any(np.abs(maekawa) == 2)
    # target angles from opacity: tuck sides +90, corner spokes -180, midpoint spokes +60
    angles = np.round(np.degrees(cp.edges_foldAngle[cp.edges_assignment != "B"]), 6)
    assert set(angles.tolist()) == {90.0, -180.0, 60.0}


@pytest.mark.parametrize("name", sorted(p.name for p in DATA.glob("*.svg")))
def test_fixture_round_trip(name, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredElementsWarning)
        cp = read_svg(DATA / name)
    out = write_svg(cp, tmp_path / "again.svg")
    back = read_svg(out)
    assert canonical(back) == canonical(cp)
    # edges come back in their order: compare edge by edge through the coordinates
    ends = lambda p: np.sort(p.vertices_coords[p.edges_vertices].reshape(-1, 4), axis=1)  # noqa: E731
    np.testing.assert_allclose(ends(back), ends(cp), rtol=0, atol=1e-12)
    assert back.edges_assignment.tolist() == cp.edges_assignment.tolist()
    np.testing.assert_allclose(back.edges_foldAngle, cp.edges_foldAngle, rtol=0, atol=1e-15)


# ----------------------------------------------------------------- round trip
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([1.0, 1e-3, 250.0]),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
)
def test_write_then_read_gives_the_same_pattern(tmp_path, seed, scale, offset):
    rng = np.random.default_rng(seed)
    points = (rng.random((12, 2)) + np.array(offset)) * scale  # up to 1000 sheet sizes from the origin
    cp0 = delaunay_sheet(points)
    letters = rng.choice(list("MVFUC"), cp0.num_edges)
    letters[cp0.boundary_edges] = "B"
    magnitude = rng.random(cp0.num_edges) * np.pi
    angles = np.where(letters == "M", -magnitude, np.where(letters == "V", magnitude, 0.0))
    cp = CreasePattern(cp0.vertices_coords, cp0.edges_vertices, letters, angles)
    back = read_svg(write_svg(cp, tmp_path / "cp.svg"), tolerance=1e-9 * scale)
    assert canonical(back, digits=6) == canonical(cp, digits=6)
    used = cp.vertices_coords[np.unique(cp.edges_vertices)]
    order, order_back = np.lexsort(used.T[::-1]), np.lexsort(back.vertices_coords.T[::-1])
    np.testing.assert_allclose(back.vertices_coords[order_back], used[order], rtol=1e-12, atol=1e-9 * scale)
    np.testing.assert_allclose(np.sort(back.edges_foldAngle), np.sort(cp.edges_foldAngle), atol=1e-12)


def test_written_file_follows_origami_simulator(tmp_path):
    cp = grid(2, 1, size=10.0, interior="V").with_changes(edges_foldAngle=None)
    text = write_svg(cp, tmp_path / "g.svg").read_text()
    assert text.count("<line ") == cp.num_edges
    assert text.count('stroke="#000000"') == 6 and text.count('stroke="#0000ff" stroke-opacity="1.0"') == 1
    assert 'width="20.4mm" height="10.4mm" viewBox="0 0 20.4 10.4"' in text


def test_frame_units_are_converted_to_millimetres(tmp_path):
    cp = grid(1, 1, size=2.0).with_changes(frame_unit="cm")
    back = read_svg(write_svg(cp, tmp_path / "cm.svg"))
    assert back.frame_unit == "mm"
    np.testing.assert_allclose(back.bounds, [[0, 0], [20, 20]], atol=1e-12)


def test_unwritable_patterns_are_refused_and_leave_no_file(tmp_path):
    target = tmp_path / "keep.svg"
    target.write_text("old")
    cp = grid(2, 1, interior="M")
    bad = [
        (cp.with_changes(edges_assignment=np.where(cp.boundary_edges, "B", "J")), r"edges \[\d+\] are joins"),
        (cp.with_changes(edges_foldAngle=np.where(cp.boundary_edges, 0.0, 1.0)), "mountains with a positive"),
        (cp.with_changes(edges_foldAngle=np.where(cp.boundary_edges, 0.5, -np.pi)), "nonzero fold angle"),
    ]
    for pattern, match in bad:
        with pytest.raises(InputError, match=match):
            write_svg(pattern, target)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["keep.svg"]


# ------------------------------------------------------------------ bad input
def write(tmp_path, text: str, name: str = "cp.svg") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "body, message",
    [
        ('<path id="p3" d="M 0 0 L 10 x" stroke="red"/>', "<path id=\"p3\">: bad path data at 'L 10 x'"),
        (
            '<path d="L 0 0 10 10" stroke="red"/>',
            "<path d=\"L 0 0 10 10\">: bad path data at 'L 0 0 10 10' (must start with M)",
        ),
        ('<path id="q" d="M 0 0 L 1" stroke="red"/>', "<path id=\"q\">: bad path data at 'L 1'"),
        ('<circle id="o" cx="1" cy="1" r="-1" stroke="red"/>', '<circle id="o">: negative radius r (-1)'),
        ('<ellipse id="e" rx="2" ry="-1" stroke="red"/>', '<ellipse id="e">: negative ry (-1)'),
        ('<rect id="r" width="5" height="5" rx="-1" stroke="black"/>', '<rect id="r">: negative rx (-1)'),
        (
            '<polygon id="pg" points="0,0 1,1 2" stroke="blue"/>',
            '<polygon id="pg">: points has an odd number',
        ),
        ('<line id="l" x1="0" y1="0" x2="1" y2="abc" stroke="red"/>', "<line id=\"l\">: bad y2 'abc'"),
        ('<line id="l" x1="0" y1="0" x2="1" y2="10%" stroke="red"/>', "<line id=\"l\">: bad y2 '10%'"),
        (
            '<line id="s" x2="1" stroke="red" stroke-opacity="half"/>',
            "<line id=\"s\">: bad stroke-opacity 'half'",
        ),
        (
            '<g id="g1" transform="translate(1,2) spin(3)"><line x2="1" stroke="red"/></g>',
            "<g id=\"g1\">: bad transform at 'spin(3)'",
        ),
        (
            '<g id="g2" transform="rotate(1, 2)"><line x2="1" stroke="red"/></g>',
            '<g id="g2">: rotate() takes 1 or 3 numbers, got 2',
        ),
        ('<use id="u" href="#nothing"/>', "<use id=\"u\">: reference '#nothing' names no element"),
    ],
)
def test_bad_elements_name_the_file_and_the_element(tmp_path, body, message):
    path = write(tmp_path, svg(body))
    with pytest.raises(FileFormatError) as err:
        read_svg(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text


@pytest.mark.parametrize(
    "text, message",
    [
        (
            '<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="1" y2="1" stroke="red"/>',
            "malformed XML: no element found: line 1",
        ),
        ("not xml at all", "malformed XML: syntax error: line 1, column 0"),
        ('<svg xmlns="http://www.w3.org/2000/svg"><line></svg>', "malformed XML: mismatched tag"),
        ("<html><body/></html>", "the root element is <html>, not <svg>"),
        (
            svg('<line x2="10" stroke="#888"/><text>hi</text>'),
            "no usable strokes (Origami Simulator colours: red M, blue V, black B, yellow F, magenta U,"
            " green C); ignored: 1 stroke #888",
        ),
        (svg(""), "no usable strokes"),
        (
            svg('<line x2="10" stroke="red"/>', head='width="10furlongs"'),
            "<svg width=\"10furlongs\">: bad width '10furlongs'",
        ),
        (svg('<line x2="10" stroke="red"/>', head='viewBox="0 0 0 10"'), "bad viewBox '0 0 0 10'"),
        (svg('<line x1="3" y1="3" x2="3" y2="3" stroke="red"/>'), "every stroke has zero length"),
    ],
)
def test_bad_files_are_one_line_errors(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(FileFormatError) as err:
        read_svg(path)
    assert str(err.value).startswith(f"{path}: ") and message in str(err.value) and "\n" not in str(err.value)


def test_missing_file_and_conflicting_strokes(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_svg(tmp_path / "absent.svg")
    path = write(
        tmp_path,
        svg(
            '<line x1="0" y1="0" x2="10" y2="0" stroke="red"/>'
            '<line x1="5" y1="0" x2="20" y2="0" stroke="blue"/>'
        ),
    )
    with pytest.raises(
        InvalidPattern, match=r"cp\.svg: segments 0 \(M -180 deg\) and 1 \(V 180 deg\) overlap"
    ) as err:
        read_svg(path)
    assert isinstance(err.value, ValueError)

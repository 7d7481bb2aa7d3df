"""Tests of fabkit.render: files, colours, framing, shading side, speed, dispatch.

The folded states are exact: a single fold (one half rotated about the
crease) and the Miura-ori in closed form. Miura vertex (i, j) lies flat at
``(i lx, j b + (i mod 2) d)``; folded, every parallelogram is spanned by a
zigzag step ``t_i = (tx, +-d b / Ly, 0)`` and a straight-crease step
``(0, Ly, +-H)`` with ``H^2 + Ly^2 = b^2`` and ``|t_i| = a = hypot(lx, d)``.
Both keep every edge length and every sector angle, so the form is an
isometry of the sheet (checked below) for any ``Ly`` in ``[b d / a, b]``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image, ImageSequence

from fabkit import render as R
from fabkit.errors import InputError
from fabkit.model import CreasePattern, FoldedState, Motion

SVG_NS = "{http://www.w3.org/2000/svg}"


# ------------------------------------------------------------------ fixtures
def miura_pattern(nx: int, ny: int, lx: float = 10.0, b: float = 10.0, d: float = 4.0) -> CreasePattern:
    """Flat Miura-ori of nx x ny parallelograms; M/V read off the folded form."""
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    vid = lambda ii, jj: ii * (ny + 1) + jj  # noqa: E731
    coords = np.column_stack([(i * lx).ravel(), (j * b + (i % 2) * d).ravel()]).astype(float)
    hi, hj = np.meshgrid(np.arange(nx), np.arange(ny + 1), indexing="ij")
    vi, vj = np.meshgrid(np.arange(nx + 1), np.arange(ny), indexing="ij")
    zig = np.column_stack([vid(hi, hj).ravel(), vid(hi + 1, hj).ravel()])
    straight = np.column_stack([vid(vi, vj).ravel(), vid(vi, vj + 1).ravel()])
    edges = np.vstack([zig, straight])
    boundary = np.concatenate([(hj == 0) | (hj == ny), (vi == 0) | (vi == nx)], axis=None)
    fi, fj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    faces = np.column_stack(
        [vid(fi, fj).ravel(), vid(fi + 1, fj).ravel(), vid(fi + 1, fj + 1).ravel(), vid(fi, fj + 1).ravel()]
    )
    flat = CreasePattern(coords, edges, np.where(boundary, "B", "F"), None, faces)
    # fold a little and read the sign of every crease from the geometry
    angles = fold_angles(flat, miura_coords(nx, ny, lx, b, d, 0.05))
    assignment = np.where(boundary, "B", np.where(angles > 0, "V", "M"))
    return CreasePattern(coords, edges, assignment, None, faces)


def miura_coords(nx: int, ny: int, lx: float, b: float, d: float, s: float) -> np.ndarray:
    """Folded Miura vertices (V, 3); s in [0, 1] runs Ly from b (flat) to b d / a (flat-folded)."""
    a = np.hypot(lx, d)
    ly = b + s * (b * d / a - b)
    ty = d * b / ly
    tx = np.sqrt(max(a * a - ty * ty, 0.0))
    h = np.sqrt(max(b * b - ly * ly, 0.0))
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    return np.column_stack([(i * tx).ravel(), (j * ly + (i % 2) * ty).ravel(), ((j % 2) * h).ravel()])


def fold_angles(cp: CreasePattern, coords: np.ndarray) -> np.ndarray:
    """Dihedral fold angles (E,) radians, valley positive, from each face's first three vertices."""
    f = cp.faces_vertices
    p0, p1, p2 = coords[f[:, 0]], coords[f[:, 1]], coords[f[:, 2]]
    n = np.cross(p1 - p0, p2 - p1)
    n /= np.linalg.norm(n, axis=1)[:, None]
    left, right = cp.edges_faces.T
    both = (left >= 0) & (right >= 0)
    out = np.zeros(cp.num_edges)
    e = np.flatnonzero(both)
    nl, nr = n[left[e]], n[right[e]]
    d = coords[cp.edges_vertices[e, 1]] - coords[cp.edges_vertices[e, 0]]
    d /= np.linalg.norm(d, axis=1)[:, None]
    out[e] = np.arctan2(np.einsum("ij,ij->i", np.cross(nr, nl), d), np.einsum("ij,ij->i", nl, nr))
    return out


def miura_state(cp: CreasePattern, nx: int, ny: int, s: float, lx=10.0, b=10.0, d=4.0) -> FoldedState:
    coords = miura_coords(nx, ny, lx, b, d, s)
    angles = fold_angles(cp, coords)
    percent = 100 * np.abs(angles).max() / np.pi
    return FoldedState(cp, coords, angles, percent)


def miura_half_folded(cp: CreasePattern, nx: int, ny: int) -> FoldedState:
    """The Miura state whose furthest crease is at 90 degrees (50 %), by bisection on s."""
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if miura_state(cp, nx, ny, mid).percent < 50 else (lo, mid)
    return miura_state(cp, nx, ny, (lo + hi) / 2)


def two_panel_pattern() -> CreasePattern:
    """A 2 x 1 sheet with one valley crease x = 1 (vertices 1 and 4)."""
    coords = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 0), (1, 4)]
    return CreasePattern(np.array(coords, float), np.array(edges), list("BBBBBBV"), frame_unit="cm")


def single_fold(cp: CreasePattern, theta: float) -> FoldedState:
    """Rotate the part x > 1 about the line x = 1 by theta: valley up for theta > 0."""
    p = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    u = p[:, 0] - 1.0
    moved = u > 1e-12
    p[moved, 0] = 1.0 + u[moved] * np.cos(theta)
    p[moved, 2] = u[moved] * np.sin(theta)
    angles = np.where(cp.edges_assignment == "V", theta, 0.0)
    return FoldedState(cp, p, angles, 100 * abs(theta) / np.pi)


def grid_pattern() -> CreasePattern:
    """3 x 3 vertices, unit squares, every assignment kind but J on some edge."""
    coords = np.array([(x, y) for y in range(3) for x in range(3)], float) * 50.0
    edges = [(0, 1), (1, 2), (2, 5), (5, 8), (8, 7), (7, 6), (6, 3), (3, 0),  # boundary
             (1, 4), (4, 7), (3, 4), (4, 5), (0, 4)]
    assignment = list("BBBBBBBB") + ["M", "V", "U", "C", "F"]
    angles = [0.0] * 8 + [-np.pi / 2, np.pi, 0.0, 0.0, 0.0]
    return CreasePattern(coords, np.array(edges), assignment, angles)


@pytest.fixture(scope="module")
def miura6():
    cp = miura_pattern(6, 5)
    return cp, miura_half_folded(cp, 6, 5)


# ------------------------------------------------------- fixture sanity
def test_miura_fixture_is_an_isometry_with_miura_assignments(miura6):
    cp, state = miura6
    folded = state.vertices_coords
    u, v = cp.edges_vertices.T
    np.testing.assert_allclose(np.linalg.norm(folded[u] - folded[v], axis=1), cp.edges_length, rtol=1e-12)
    # Maekawa at every interior vertex: |M - V| = 2
    inner = cp.interior_vertices
    counts = {k: np.bincount(cp.edges_vertices[cp.edges_assignment == k].ravel(), minlength=cp.num_vertices)
              for k in "MV"}
    assert np.all(np.abs(counts["M"][inner] - counts["V"][inner]) == 2)
    assert state.percent == pytest.approx(50.0, abs=1e-6)


def test_single_fold_fixture_has_the_rotation_angle_as_dihedral():
    cp = two_panel_pattern()
    for theta in (0.3, -1.2, 2.9):
        angles = fold_angles(cp, single_fold(cp, theta).vertices_coords)
        assert angles[6] == pytest.approx(theta, abs=1e-12)


# ------------------------------------------------------------- pure parts
@given(st.floats(1e-6, 1e9))
def test_scale_bar_length_is_round_and_a_quarter_of_the_sheet_at_most(extent):
    length = R.scale_bar_length(extent)
    mantissa = length / 10 ** np.floor(np.log10(length) + 1e-12)
    assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-9
    assert extent / 10.0 - 1e-12 * extent < length <= extent / 4 * (1 + 1e-12)


def test_scale_bar_length_examples():
    assert R.scale_bar_length(200.0) == 50.0
    assert R.scale_bar_length(100.0) == 20.0
    assert R.scale_bar_length(40.0) == 10.0
    assert R.scale_bar_length(1000.0) == 200.0
    with pytest.raises(InputError):
        R.scale_bar_length(0.0)


@given(st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi))
def test_crease_alpha_grows_with_angle_from_the_minimum_to_opaque(a, b):
    alpha = R.crease_alpha(np.array([a, b]))
    assert np.all((alpha >= R.ALPHA_MIN) & (alpha <= 1.0))
    assert (alpha[0] <= alpha[1]) == (abs(a) <= abs(b)) or np.isclose(alpha[0], alpha[1])


def test_crease_alpha_ends():
    np.testing.assert_allclose(R.crease_alpha(np.array([0.0, np.pi, -np.pi, np.pi / 2])), [0.35, 1, 1, 0.675])


@given(st.lists(st.floats(20.0, 500.0), min_size=1, max_size=20))
def test_fitted_dashes_start_and_end_on_a_dash(lengths):
    lengths = np.array(lengths)
    pattern = (4.0, 1.5, 0.7, 1.5)
    periods, scale = R.fitted_dash_scale(lengths, pattern)
    np.testing.assert_allclose(scale * (periods * sum(pattern) + pattern[0]), lengths)
    assert np.all(periods >= 1)
    assert np.all((scale > 0.6) & (scale < 1.6))


@settings(max_examples=50)
@given(st.floats(-90, 90), st.floats(-720, 720))
def test_view_basis_is_a_right_handed_orthonormal_frame(elev, azim):
    right, up, toward = R.view_basis((elev, azim))
    frame = np.stack([right, up, toward])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.cross(right, up), toward, atol=1e-12)
    assert right[2] == 0.0  # the horizon stays horizontal
    assert up[2] >= -1e-12  # +z is never shown upside down


def test_view_basis_examples_and_errors():
    right, up, toward = R.view_basis((90, -90))  # looking straight down, x to the right
    np.testing.assert_allclose([right, up, toward], np.eye(3), atol=1e-12)
    right, up, toward = R.view_basis((0, 0))  # from +x: y to the right, z up
    np.testing.assert_allclose([right, up, toward], [[0, 1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)
    for bad in [(91, 0), (np.nan, 0), (10,), "up"]:
        with pytest.raises(InputError):
            R.view_basis(bad)


def test_face_normals_match_cross_products_and_flat_faces_face_up(miura6):
    cp, state = miura6
    flat = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    up = np.tile([0, 0, 1.0], (cp.num_faces, 1))
    np.testing.assert_allclose(R.face_normals(flat, cp.faces_vertices), up, atol=1e-12)
    p, f = state.vertices_coords, cp.faces_vertices
    n = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 1]])  # planar parallelograms
    np.testing.assert_allclose(R.face_normals(p, f), n / np.linalg.norm(n, axis=1)[:, None], atol=1e-12)


def test_face_normals_of_a_padded_mixed_polygon_set():
    # a unit square (CCW) and a triangle (CW in xy) in one padded array, lifted to the plane z = x
    coords = np.array([[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0], [2, 0, 2], [2, 1, 2.0]])
    faces = np.array([[0, 1, 2, 3], [1, 5, 4, -1]])
    expected = np.array([[-1, 0, 1], [1, 0, -1]]) / np.sqrt(2)
    np.testing.assert_allclose(R.face_normals(coords, faces), expected, atol=1e-12)


def test_shading_is_the_base_colour_lit_head_on_and_the_shadow_share_edge_on():
    from matplotlib.colors import to_rgb

    basis = R.view_basis((35, -60))
    light, toward = R.light_direction(basis), basis[2]
    assert light @ toward > 0  # the light is on the viewer's side
    edge_on = np.cross(light, [0, 0, 1.0])
    edge_on /= np.linalg.norm(edge_on)
    edge_on = edge_on if edge_on @ toward >= 0 else -edge_on
    normals = np.array([light, -light, edge_on])
    colors = R.shade_faces(normals, basis)
    front, back = np.array(to_rgb(R.FRONT_COLOR)), np.array(to_rgb(R.BACK_COLOR))
    shown_front = light @ toward >= 0
    np.testing.assert_allclose(colors[0], front if shown_front else back)  # lit head-on: the base colour
    np.testing.assert_allclose(colors[1], back if shown_front else front)  # two-sided: the other side, lit
    np.testing.assert_allclose(colors[2], front * np.array(R.SHADOW), atol=1e-12)


# --------------------------------------------------------- crease patterns
def _svg_texts(root) -> list[str]:
    return ["".join(t.itertext()) for t in root.iter(SVG_NS + "text")]


def _svg_strokes(root) -> list[dict[str, str]]:
    """Style properties of every stroked SVG path, with its ``d`` as ``"d"``."""
    out = []
    for el in root.iter(SVG_NS + "path"):
        style = el.get("style") or ""
        props = dict(p.split(":", 1) for p in style.replace(" ", "").split(";") if ":" in p)
        if props.get("stroke", "none") != "none":
            props["d"] = el.get("d", "")
            out.append(props)
    return out


def _subpaths(strokes: list[dict[str, str]]) -> int:
    return sum(s["d"].count("M") for s in strokes)


def test_svg_parses_has_legend_counts_and_documented_colours(tmp_path):
    cp = miura_pattern(4, 3)
    out = R.render_crease_pattern(cp, tmp_path / "miura.svg", title="Miura 4 x 3")
    root = ET.parse(out).getroot()
    texts = _svg_texts(root)
    counts = {k: int((cp.edges_assignment == k).sum()) for k in "MVB"}
    assert f"Mountain ({counts['M']})" in texts
    assert f"Valley ({counts['V']})" in texts
    assert f"Boundary ({counts['B']})" in texts
    assert not any(t.startswith(("Cut", "Unassigned", "Flat", "Join")) for t in texts)  # only kinds present
    assert "Miura 4 x 3" in texts
    assert "10 mm" in texts  # 40 mm wide sheet: a quarter is 10

    strokes = _svg_strokes(root)
    by_colour = {k: [s for s in strokes if s["stroke"] == R.EDGE_STYLES[k].color.lower()] for k in "MVB"}
    assert R.EDGE_STYLES["M"].color == "#d62728" and R.EDGE_STYLES["V"].color == "#1f5bd6"
    for kind in "MV":
        assert all("stroke-dasharray" in s for s in by_colour[kind])
        # one subpath per crease of that kind, plus the legend sample
        assert _subpaths(by_colour[kind]) == counts[kind] + 1
    assert _subpaths(by_colour["B"]) == counts["B"] + 1 + 3  # legend sample, scale bar and its end ticks
    assert all("stroke-dasharray" not in s for s in by_colour["B"])
    # the sheet's own strokes are the ones with many subpaths (legend and scale bar have one each)
    def widths(strokes):
        return {float(s.get("stroke-width", 1)) for s in strokes if s["d"].count("M") > 1}

    (boundary,), creases = widths(by_colour["B"]), widths(by_colour["M"] + by_colour["V"])
    assert len(creases) == 1 and boundary == pytest.approx(R.EDGE_STYLES["B"].width * creases.pop(), rel=0.01)


def test_mountain_dashes_are_a_chain_and_valleys_plain_dashes(tmp_path):
    root = ET.parse(R.render_crease_pattern(miura_pattern(4, 3), tmp_path / "m.svg")).getroot()
    for kind, n_marks in (("M", 4), ("V", 2)):
        colour = R.EDGE_STYLES[kind].color.lower()
        for s in _svg_strokes(root):
            if s["stroke"] == colour:
                dashes = [float(x) for x in s["stroke-dasharray"].split(",")]
                assert len(dashes) == n_marks
                if kind == "M":
                    assert dashes[0] > 4 * dashes[2]  # long dash, then a dot


def test_dense_creases_fall_back_to_solid_and_the_legend_says_so(tmp_path):
    cp = miura_pattern(30, 30)
    dense = ET.parse(R.render_crease_pattern(cp, tmp_path / "small.svg", width=2.0)).getroot()
    roomy = ET.parse(R.render_crease_pattern(cp, tmp_path / "large.svg", width=12.0)).getroot()
    red = R.EDGE_STYLES["M"].color.lower()
    assert not any("stroke-dasharray" in s for s in _svg_strokes(dense) if s["stroke"] == red)
    assert all("stroke-dasharray" in s for s in _svg_strokes(roomy) if s["stroke"] == red)


def test_svg_stroke_opacity_follows_the_target_angle(tmp_path):
    cp = grid_pattern()
    root = ET.parse(R.render_crease_pattern(cp, tmp_path / "grid.svg")).getroot()
    mountain = [s for s in _svg_strokes(root) if s["stroke"] == R.EDGE_STYLES["M"].color.lower()]
    # the -90 degree mountain: alpha 0.35 + 0.65 / 2 = 0.675; the legend sample is opaque
    opacities = sorted(float(s.get("stroke-opacity", 1)) for s in mountain)
    assert opacities == pytest.approx([0.675, 1.0], abs=0.006)
    valley = [s for s in _svg_strokes(root) if s["stroke"] == R.EDGE_STYLES["V"].color.lower()]
    assert all(float(s.get("stroke-opacity", 1)) == 1.0 for s in valley)  # the 180 degree valley
    texts = _svg_texts(root)
    for label in ("Mountain (1)", "Valley (1)", "Boundary (8)", "Flat (1)", "Unassigned (1)", "Cut (1)"):
        assert label in texts


def test_png_size_and_dpi(tmp_path):
    cp = two_panel_pattern()
    out = R.render_crease_pattern(cp, tmp_path / "two.png", dpi=120, width=5.0)
    with Image.open(out) as img:
        assert img.format == "PNG"
        assert img.size[0] == 600  # width x dpi
        assert 300 < img.size[1] < 600  # a 2:1 sheet plus the footer
        assert img.info["dpi"] == pytest.approx((120, 120), abs=0.05)  # PNG stores pixels per metre
        rgb = np.asarray(img.convert("RGB")).astype(int)
    # the valley's blue is on the picture, the red of mountains is not
    blue = np.array(_rgb(R.EDGE_STYLES["V"].color))
    red = np.array(_rgb(R.EDGE_STYLES["M"].color))
    assert (np.abs(rgb - blue).sum(axis=2) < 40).sum() > 50
    assert (np.abs(rgb - red).sum(axis=2) < 40).sum() == 0


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return tuple(int(h[k : k + 2], 16) for k in (0, 2, 4))


def test_indices_are_drawn_when_asked_and_refused_for_big_patterns(tmp_path):
    cp = grid_pattern()
    root = ET.parse(R.render_crease_pattern(cp, tmp_path / "idx.svg", show_indices=True)).getroot()
    texts = _svg_texts(root)
    # every vertex, edge and face index once, besides the scale bar and the legend
    numbers = sorted(int(t) for t in texts if t.isdigit())
    assert numbers == sorted([*range(cp.num_vertices), *range(cp.num_edges), *range(cp.num_faces)])
    plain = ET.parse(R.render_crease_pattern(cp, tmp_path / "plain.svg", show_legend=False,
                                             show_scale=False)).getroot()
    assert not list(plain.iter(SVG_NS + "text"))
    big = miura_pattern(25, 25)
    with pytest.raises(InputError, match="676"):
        R.render_crease_pattern(big, tmp_path / "big.png", show_indices=True)


def test_large_pattern_renders_quickly(tmp_path):
    cp = miura_pattern(40, 40)  # 3,280 edges, 1,600 faces
    state = miura_half_folded(cp, 40, 40)
    start = time.perf_counter()
    png = R.render_crease_pattern(cp, tmp_path / "m40.png")
    svg = R.render_crease_pattern(cp, tmp_path / "m40.svg")
    folded = R.render_folded(state, tmp_path / "m40-folded.png")
    elapsed = time.perf_counter() - start
    assert elapsed < 4.0, f"{elapsed:.2f} s"  # about 0.4 s here
    assert png.stat().st_size > 10_000 and svg.stat().st_size > 100_000 and folded.stat().st_size > 10_000
    ET.parse(svg)


# ------------------------------------------------------------ folded states
def test_folded_png_is_written_and_shows_both_crease_colours(tmp_path, miura6):
    _, state = miura6
    out = R.render_folded(state, tmp_path / "folded.png", title="Miura at 50%")
    with Image.open(out) as img:
        assert img.size[0] == 960
        rgb = np.asarray(img.convert("RGB")).astype(int)
    for kind in "MV":
        near = np.abs(rgb - np.array(_rgb(R.FOLDED_EDGE_COLORS[kind]))).sum(axis=2) < 60
        assert near.sum() > 20, kind


def _centre_pixel(path: Path) -> np.ndarray:
    with Image.open(path) as img:
        rgb = np.asarray(img.convert("RGB")).astype(int)
    h, w, _ = rgb.shape
    return rgb[h // 2 - 2 : h // 2 + 3, w // 2 - 2 : w // 2 + 3].reshape(-1, 3).mean(axis=0)


def test_flat_sheet_shows_its_front_from_above_and_its_back_from_below(tmp_path):
    cp = two_panel_pattern()
    flat = FoldedState.flat(cp)
    opts = dict(show_percent=False, width=3.0, dpi=80)
    top = R.render_folded(flat, tmp_path / "top.png", view=(90, -90), **opts)
    bottom = R.render_folded(flat, tmp_path / "bottom.png", view=(-90, -90), **opts)
    # the middle of the 2 x 1 sheet is the crease: look a quarter of the way in
    for path, (warm, cool) in ((top, (0, 2)), (bottom, (2, 0))):
        pixel = _pixel_at(path, 0.25, 0.5)
        assert pixel[warm] > pixel[cool] + 40  # front: paper (red > blue); back: blue > red


def _pixel_at(path: Path, fx: float, fy: float) -> np.ndarray:
    with Image.open(path) as img:
        rgb = np.asarray(img.convert("RGB")).astype(int)
    h, w, _ = rgb.shape
    y, x = int(fy * h), int(fx * w)
    return rgb[y - 2 : y + 3, x - 2 : x + 3].reshape(-1, 3).mean(axis=0)


def test_painter_puts_the_folded_over_flap_on_top(tmp_path):
    # folded 170 degrees: the right panel lies over the left one, back side up
    cp = two_panel_pattern()
    state = single_fold(cp, np.radians(170))
    out = R.render_folded(state, tmp_path / "flap.png", view=(90, -90), show_percent=False, width=3.0, dpi=80)
    pixel = _centre_pixel(out)
    assert pixel[2] > pixel[0] + 40  # we see the flap's back (blue), not the base's front (paper)
    # folded the other way (mountain, flap underneath): the base's front is what we see
    under = R.render_folded(single_fold(cp, np.radians(-170)), tmp_path / "under.png", view=(90, -90),
                            show_percent=False, width=3.0, dpi=80)
    pixel = _centre_pixel(under)
    assert pixel[0] > pixel[2] + 40


def test_creases_under_a_flap_stay_hidden(tmp_path):
    # panels [0,1], [1,2], [2,4]; an unfolded mountain at x = 1, a valley at x = 2 folded 170 degrees:
    # the wide flap comes to lie over the mountain, which must not show through
    coords = [(0, 0), (1, 0), (2, 0), (4, 0), (4, 1), (2, 1), (1, 1), (0, 1)]
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 7), (7, 0), (1, 6), (2, 5)]
    cp = CreasePattern(np.array(coords, float), np.array(edges), list("BBBBBBBBMV"))
    p = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    u = p[:, 0] - 2.0
    theta = np.radians(170)
    p[u > 0, 0], p[u > 0, 2] = 2.0 + u[u > 0] * np.cos(theta), u[u > 0] * np.sin(theta)
    state = FoldedState(cp, p, np.where(cp.edges_assignment == "V", theta, 0.0))
    out = R.render_folded(state, tmp_path / "hidden.png", view=(90, -90), width=3.0, dpi=100)
    with Image.open(out) as img:
        rgb = np.asarray(img.convert("RGB")).astype(int)
    red = np.abs(rgb - np.array(_rgb(R.FOLDED_EDGE_COLORS["M"]))).sum(axis=2) < 90
    blue = np.abs(rgb - np.array(_rgb(R.FOLDED_EDGE_COLORS["V"]))).sum(axis=2) < 90
    assert red.sum() == 0
    assert blue.sum() > 20  # the valley, on top at the fold, does show


def test_folded_svg_is_allowed_and_parses(tmp_path, miura6):
    _, state = miura6
    root = ET.parse(R.render_folded(state, tmp_path / "folded.svg")).getroot()
    assert "50% folded" in _svg_texts(root)
    assert len(list(root.iter(SVG_NS + "path"))) >= state.crease_pattern.num_faces


# ------------------------------------------------------------------ motions
def _miura_motion(cp: CreasePattern, nx: int, ny: int, n: int) -> Motion:
    return Motion.from_states([miura_state(cp, nx, ny, s) for s in np.linspace(0.0, 0.7, n)])


def test_gif_has_one_frame_per_state_and_a_fixed_camera(tmp_path, miura6):
    cp, _ = miura6
    motion = _miura_motion(cp, 6, 5, 7)
    out = R.render_motion_gif(motion, tmp_path / "m.gif", fps=10, dpi=60, width=4.0)
    with Image.open(out) as img:
        frames = [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(img)]
        assert img.info.get("loop") == 0
    assert len(frames) == len(motion)
    assert all(f.shape == frames[0].shape for f in frames)
    assert frames[0].shape[1] == 240
    widths = [_ink_width(f) for f in (frames[0], frames[-1])]
    assert widths[1] < 0.8 * widths[0]  # the folded sheet is smaller in the same framing


def _ink_width(rgb: np.ndarray) -> int:
    """Width in pixels of the non-white part of a frame, above its footer line."""
    body = rgb[: int(rgb.shape[0] * 0.85)]
    cols = np.flatnonzero((body.sum(axis=2) < 720).any(axis=0))
    return int(cols.max() - cols.min())


def test_gif_ping_pong_plays_back(tmp_path, miura6):
    cp, _ = miura6
    motion = _miura_motion(cp, 6, 5, 5)
    out = R.render_motion_gif(motion, tmp_path / "pp.gif", ping_pong=True, dpi=40, width=3.0)
    with Image.open(out) as img:
        assert img.n_frames == 2 * len(motion) - 2


# ---------------------------------------------------------------- dispatch
def test_render_dispatches_on_type_and_suffix(tmp_path, miura6):
    cp, state = miura6
    motion = _miura_motion(cp, 6, 5, 3)
    assert R.render(cp, tmp_path / "a.svg").stat().st_size > 0
    assert R.render(cp, tmp_path / "a.PNG").stat().st_size > 0
    assert R.render(state, tmp_path / "b.png").stat().st_size > 0
    assert R.render(motion, tmp_path / "c.gif", dpi=30, width=3.0).stat().st_size > 0
    with pytest.raises(InputError, match=r"\.gif needs a motion"):
        R.render(cp, tmp_path / "x.gif")
    with pytest.raises(InputError, match=r"\.gif needs a motion"):
        R.render(state, tmp_path / "x.gif")
    with pytest.raises(InputError, match=r"motion renders to \.gif"):
        R.render(motion, tmp_path / "x.png")
    with pytest.raises(InputError, match="renders to"):
        R.render(cp, tmp_path / "x.pdf")
    with pytest.raises(InputError, match="cannot render a dict"):
        R.render({}, tmp_path / "x.png")
    assert not list(tmp_path.glob("x.*"))
    # a missing directory is made; a file in the way of one is an input error
    assert R.render(cp, tmp_path / "new" / "dir" / "x.png").is_file()
    (tmp_path / "blocker").write_text("")
    with pytest.raises(InputError, match="output directory"):
        R.render(cp, tmp_path / "blocker" / "x.png")


def test_no_half_written_file_on_error(tmp_path, monkeypatch):
    cp = two_panel_pattern()
    target = tmp_path / "cp.png"
    target.write_bytes(b"old")

    def broken(fig, handle, *args, **kwargs):
        handle.write(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr("matplotlib.figure.Figure.savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        R.render_crease_pattern(cp, target)
    assert target.read_bytes() == b"old"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cp.png"]  # no temporary left
    monkeypatch.undo()
    R.render_crease_pattern(cp, target)
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_bad_options_are_input_errors(tmp_path):
    cp = two_panel_pattern()
    with pytest.raises(InputError, match="dpi"):
        R.render_crease_pattern(cp, tmp_path / "a.png", dpi=0)
    with pytest.raises(InputError, match="fps"):
        R.render_motion_gif(Motion.from_states([FoldedState.flat(cp)]), tmp_path / "a.gif", fps=-1)
    with pytest.raises(InputError, match="elevation"):
        R.render_folded(FoldedState.flat(cp), tmp_path / "a.png", view=(120, 0))


def test_import_is_light_and_leaves_matplotlib_state_alone(tmp_path):
    code = "import sys, fabkit.render; print('matplotlib' in sys.modules, 'PIL' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["False", "False"]
    import matplotlib

    before = dict(matplotlib.rcParams)
    backend = matplotlib.get_backend()
    R.render_crease_pattern(two_panel_pattern(), tmp_path / "s.svg")
    assert matplotlib.get_backend() == backend
    assert dict(matplotlib.rcParams) == before


def test_default_view_is_levelled_to_the_sheet():
    """A tilted flat sheet is seen at the default elevation above its own plane."""
    from fabkit.render import DEFAULT_VIEW, levelled_view_basis

    rng = np.random.default_rng(0)
    flat = np.column_stack([rng.random((50, 2)) * 100, np.zeros(50)])
    tilt = np.radians(30.0)
    rotation = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    tilted = flat @ rotation.T
    normal = rotation @ np.array([0.0, 0.0, 1.0])
    right, up, toward = levelled_view_basis(tilted)
    assert toward @ normal == pytest.approx(np.sin(np.radians(DEFAULT_VIEW[0])), abs=1e-12)
    assert np.allclose([right @ up, right @ toward, up @ toward], 0, atol=1e-12)
    # an explicit view is taken as given
    assert np.allclose(levelled_view_basis(tilted, (90.0, 0.0))[2], [0, 0, 1], atol=1e-12)


def test_creases_far_shorter_than_a_dash_are_drawn_solid(tmp_path):
    # a valley 1/7000 of the sheet beside long ones: its fitted dash pattern would scale to
    # zero (matplotlib: "At least one value in the dash list must be positive")
    from fabkit.planar import crease_pattern_from_strokes
    from fabkit.render import render

    strokes = [[[0, 0], [100, 0]], [[100, 0], [100, 100]], [[100, 100], [0, 100]], [[0, 100], [0, 0]],
               [[0, 50], [100, 50]], [[0, 0.01], [0.01, 0]], [[50, 50], [50, 100]]]
    cp = crease_pattern_from_strokes(strokes, "BBBBVVV", tolerance=1e-3)
    for suffix in (".png", ".svg"):
        render(cp, tmp_path / f"short{suffix}")
        assert (tmp_path / f"short{suffix}").stat().st_size > 0

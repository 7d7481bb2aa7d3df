"""Several sheets in one pattern: each folds on its own, in place; panels and cut sheets cover all.

Oracles: each sheet folded alone (its own pattern, fresh from fabkit.patterns), isometry of
every face, the fixed face's flat coordinates, and the closed-form flat state of a sheet
without creases; a vertex touching case checked by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabkit.errors import FabkitError, InvalidPattern, NotRigidlyFoldable
from fabkit.model import CreasePattern
from fabkit.patterns import miura, square_twist
from fabkit.patterns.vertex import single_vertex
from fabkit.rigid import fold, isometry_errors
from fabkit.rigid.positions import root_face
from fabkit.rigid.sheets import sheet_labels, split_sheets

DATA = Path(__file__).resolve().parents[1] / "data" / "svg" / "origami_simulator"
PERCENT = 60.0
FRAMES = 3


def shifted(cp: CreasePattern, dx: float, dy: float = 0.0) -> CreasePattern:
    return cp.with_changes(vertices_coords=cp.vertices_coords + np.array([dx, dy]))


def merged(parts: list[CreasePattern]) -> CreasePattern:
    """One pattern holding ``parts`` side by side: vertices, edges and faces concatenated in order."""
    return CreasePattern(*merged_arrays(parts))


def merged_arrays(parts: list[CreasePattern]) -> tuple[np.ndarray, ...]:
    """Coordinates, edges, assignments, fold angles and faces of ``parts`` concatenated."""
    width = max(p.faces_vertices.shape[1] for p in parts)
    offsets = np.cumsum([0] + [p.num_vertices for p in parts])
    faces = [
        np.pad(np.where(p.faces_vertices >= 0, p.faces_vertices + o, -1), ((0, 0), (0, width - p.faces_vertices.shape[1])),
               constant_values=-1)
        for p, o in zip(parts, offsets)
    ]
    return (
        np.vstack([p.vertices_coords for p in parts]),
        np.vstack([p.edges_vertices + o for p, o in zip(parts, offsets)]),
        np.concatenate([p.edges_assignment for p in parts]),
        np.concatenate([p.edges_foldAngle for p in parts]),
        np.vstack(faces),
    )


def plain_square(size: float = 50.0) -> CreasePattern:
    return CreasePattern([[0, 0], [size, 0], [size, size], [0, size]], [[0, 1], [1, 2], [2, 3], [3, 0]], ["B"] * 4)


def vertex4() -> CreasePattern:
    """A flat-foldable degree-4 vertex (Kawasaki: 60 + 120 = 100 + 80 = 180)."""
    return single_vertex([60, 100, 120, 80], list("MVVV"))


def page_parts() -> list[CreasePattern]:
    return [miura(3, 3), shifted(vertex4(), 200.0, 70.0), shifted(plain_square(), 300.0, 40.0)]


@pytest.fixture(scope="module")
def page() -> tuple[CreasePattern, list[CreasePattern]]:
    parts = page_parts()
    return merged(parts), parts


@pytest.fixture(scope="module")
def page_motion(page):
    cp, _ = page
    return fold(cp, percent=PERCENT, frames=FRAMES)


def ranges(parts: list[CreasePattern], attr: str) -> list[slice]:
    sizes = [getattr(p, attr) for p in parts]
    bounds = np.cumsum([0] + sizes)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


def pairwise(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x[:, None] - x[None], axis=-1)


# ------------------------------------------------------------------ splitting
def test_split_finds_the_three_sheets_in_face_order(page):
    cp, parts = page
    labels, count = sheet_labels(cp)
    assert count == 3
    for k, sl in enumerate(ranges(parts, "num_faces")):
        assert (labels[sl] == k).all()
    sheets = split_sheets(cp)
    for sheet, part, vs in zip(sheets, parts, ranges(parts, "num_vertices")):
        assert sheet.crease_pattern.num_faces == part.num_faces
        np.testing.assert_array_equal(sheet.vertices, np.arange(vs.start, vs.stop))
        np.testing.assert_array_equal(sheet.crease_pattern.vertices_coords, part.vertices_coords)
    assert sheets[1].name.startswith(f"sheet 2 of 3 (faces {parts[0].num_faces}-")


def test_pieces_touching_at_a_vertex_or_a_cut_are_separate_sheets():
    # two unit squares side by side, their shared side a cut (C); a third touching at a corner
    xy = [[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [0, 1], [3, 1], [3, 2], [2, 2]]
    edges = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 0], [1, 4], [3, 6], [6, 7], [7, 8], [8, 3]]
    cp = CreasePattern(xy, edges, list("BBBBBBCBBBB"))
    labels, count = sheet_labels(cp)
    assert count == 3 and len(set(labels.tolist())) == 3


# -------------------------------------------------------------------- folding
def test_each_sheet_folds_as_if_alone(page, page_motion):
    cp, parts = page
    vs, es = ranges(parts, "num_vertices"), ranges(parts, "num_edges")
    for part, v, e in zip(parts[:2], vs, es):
        alone = fold(part, percent=PERCENT, frames=FRAMES)
        np.testing.assert_allclose(page_motion.edges_foldAngle[:, e], alone.edges_foldAngle, atol=1e-9)
        for k in range(FRAMES):
            np.testing.assert_allclose(
                pairwise(page_motion.vertices_coords[k, v]), pairwise(alone.vertices_coords[k]), atol=1e-9
            )
        # the furthest crease of this sheet is at P% (DESIGN.md), at every frame
        reach = page_motion.edges_foldAngle[:, e] / np.where(part.edges_foldAngle != 0, part.edges_foldAngle, np.inf)
        np.testing.assert_allclose(reach.max(axis=1) * 100, page_motion.percents, atol=1e-9)


def test_frames_in_step_and_sheets_stay_where_drawn(page, page_motion):
    cp, parts = page
    np.testing.assert_allclose(page_motion.percents, PERCENT * np.arange(1, FRAMES + 1) / FRAMES)
    for part, v in zip(parts, ranges(parts, "num_vertices")):
        shifted_part = shifted(part, *(cp.vertices_coords[v.start] - part.vertices_coords[0]))
        fixed = part.faces_vertices[root_face(shifted_part)]
        fixed = fixed[fixed >= 0] + v.start
        for k in range(FRAMES):
            np.testing.assert_allclose(page_motion.vertices_coords[k, fixed, :2], cp.vertices_coords[fixed], atol=1e-9)
            np.testing.assert_allclose(page_motion.vertices_coords[k, fixed, 2], 0.0, atol=1e-9)


def test_the_sheet_without_creases_stays_flat(page, page_motion):
    cp, parts = page
    v, e = ranges(parts, "num_vertices")[2], ranges(parts, "num_edges")[2]
    for k in range(FRAMES):
        np.testing.assert_allclose(page_motion.vertices_coords[k, v, :2], cp.vertices_coords[v], atol=1e-12)
        np.testing.assert_allclose(page_motion.vertices_coords[k, v, 2], 0.0, atol=1e-12)
    assert np.all(page_motion.edges_foldAngle[:, e] == 0.0)


def test_every_face_is_isometric(page_motion):
    for k in range(FRAMES):
        errors = isometry_errors(page_motion.state(k))
        assert max(errors.values()) < 1e-9, errors
    assert np.abs(page_motion.vertices_coords[-1, :, 2]).max() > 1.0  # and something did fold


def test_progress_covers_all_sheets(page):
    cp, _ = page
    seen: list[float] = []
    fold(cp, percent=PERCENT, frames=1, progress=seen.append)
    assert seen and max(seen) == pytest.approx(PERCENT) and np.all(np.diff(seen) >= -1e-12)
    assert min(seen) < PERCENT / 2  # the first sheet's progress is scaled into the whole


def test_sheets_touching_at_a_vertex_keep_it_in_place():
    # two degree-4 vertices: a's rightmost corner (vertex 1, the end of crease 0 at 0 deg)
    # is b's leftmost (its vertex 3, the end of crease 2 at 160 deg): they touch there only
    a = vertex4()
    corner = a.vertices_coords[1]
    b = shifted(vertex4(), *(corner - vertex4().vertices_coords[3]))
    assert a.vertices_coords[:, 0].argmax() == 1 and b.vertices_coords[:, 0].argmin() == 3
    xy, ev, assign, angles, faces = merged_arrays([a, b])
    # one vertex for the corner: drop b's vertex 3, point its edges and faces at a's vertex 1
    n_a = a.num_vertices
    keep = np.r_[np.arange(n_a + 3), np.arange(n_a + 4, len(xy))]
    remap = np.full(len(xy), -1)
    remap[keep] = np.arange(len(keep))
    remap[n_a + 3] = 1
    touching = CreasePattern(
        xy[keep], remap[ev], assign, angles, np.where(faces >= 0, remap[np.maximum(faces, 0)], -1)
    )
    assert sheet_labels(touching)[1] == 2
    m = fold(touching, percent=PERCENT)
    np.testing.assert_allclose(m.vertices_coords[-1, 1], np.r_[corner, 0.0], atol=1e-9)
    assert max(isometry_errors(m.final).values()) < 1e-9


def test_a_sheet_that_cannot_fold_refuses_naming_it():
    twist = square_twist()
    parts = [miura(2, 2), shifted(twist, 200.0)]
    cp = merged(parts)
    with pytest.raises(NotRigidlyFoldable) as err:
        fold(cp, percent=PERCENT)
    first = parts[0].num_faces
    message = str(err.value)
    assert message.startswith(f"sheet 2 of 2 (faces {first}-{first + twist.num_faces - 1}): ")
    assert "\n" not in message
    with pytest.raises(NotRigidlyFoldable) as alone:
        fold(shifted(twist, 200.0), percent=PERCENT)  # where it is on the page: the same rounding
    # the solver's own message, with the page's vertex numbers
    assert str(alone.value).split("vertex")[0] in message
    assert err.value.vertex == alone.value.vertex + parts[0].num_vertices


def test_drive_reaches_only_the_sheets_it_names(page):
    cp, parts = page
    e0 = ranges(parts, "num_edges")[1].start  # crease 0 of the degree-4 vertex
    m = fold(cp, percent=PERCENT, drive=[e0])
    v0, e1 = ranges(parts, "num_vertices")[0], ranges(parts, "num_edges")[1]
    np.testing.assert_allclose(m.vertices_coords[-1, v0, 2], 0.0, atol=1e-12)  # the Miura-ori is not driven
    np.testing.assert_allclose(m.edges_foldAngle[-1, ranges(parts, "num_edges")[0]], 0.0, atol=1e-12)
    reach = m.edges_foldAngle[-1, e1] / np.where(parts[1].edges_foldAngle != 0, parts[1].edges_foldAngle, np.inf)
    assert 100 * reach.max() == pytest.approx(PERCENT, abs=1e-9) and abs(m.edges_foldAngle[-1, e0]) > 0.1


# --------------------------------------------------------------- drawings
def test_a_crease_ending_inside_a_face_is_refused():
    # a square with one valley from the middle of the left side that stops short of the right side
    xy = [[0, 0], [2, 0], [2, 2], [0, 2], [0, 1], [1.5, 1]]
    edges = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 0], [4, 5]]
    cp = CreasePattern(xy, edges, list("BBBBBV"))
    with pytest.raises(InvalidPattern, match=r"ends inside the face at vertex 5") as err:
        fold(cp, percent=50)
    assert err.value.edges == (5,)


def test_frog_base_folds_or_refuses_in_one_line():
    from fabkit.io import read_crease_pattern

    drawn = read_crease_pattern(DATA / "frog_base.svg")
    # faces sharing two hinges (a degree-2 vertex on a crease) once gave an IndexError; the reader
    # now joins such in-line points, so put one back on every interior crease
    inner_creases = np.flatnonzero(~drawn.boundary_edges)
    a, b = drawn.edges_vertices[inner_creases].T
    mid = drawn.num_vertices + np.arange(len(inner_creases))
    keep = np.setdiff1d(np.arange(drawn.num_edges), inner_creases)
    cp = CreasePattern(
        np.vstack([drawn.vertices_coords, drawn.vertices_coords[drawn.edges_vertices[inner_creases]].mean(axis=1)]),
        np.vstack([drawn.edges_vertices[keep], np.column_stack([a, mid]), np.column_stack([mid, b])]),
        np.concatenate([drawn.edges_assignment[keep], np.tile(drawn.edges_assignment[inner_creases], 2)]),
        np.concatenate([drawn.edges_foldAngle[keep], np.tile(drawn.edges_foldAngle[inner_creases], 2)]),
    )
    ef = cp.edges_faces
    inner = (ef >= 0).all(axis=1) & ~cp.boundary_edges
    pairs = np.sort(ef[inner], axis=1)
    assert len(np.unique(pairs, axis=0)) < len(pairs)
    try:
        m = fold(cp, percent=50)
    except FabkitError as err:
        assert "\n" not in str(err) and "vertex" in str(err)
    else:
        assert max(isometry_errors(m.final).values()) < 1e-9
        assert m.percents[-1] == 50.0


# ---------------------------------------------------------- fabrication
@pytest.fixture(scope="module")
def small_page() -> tuple[CreasePattern, list[CreasePattern]]:
    parts = [miura(2, 2), shifted(vertex4(), 150.0, 50.0), shifted(plain_square(40.0), 230.0, 30.0)]
    return merged(parts), parts


def test_panels_cover_every_sheet(small_page):
    from thick_panels import build_panels, panel_report
    from thick_panels.panels import extract_panels

    cp, parts = small_page
    motion = fold(cp, percent=50, frames=4, rigid_facets=True)
    panels = build_panels(cp, 1.0, fold_range=motion)
    labels, _ = sheet_labels(cp)
    per_sheet = np.bincount([labels[p.faces[0]] for p in extract_panels(cp)], minlength=3)
    np.testing.assert_array_equal(per_sheet, [p.num_faces for p in parts])  # every face is a panel here
    report = panel_report(panels, None)
    assert report["panels_count"] == cp.num_faces


def test_cut_sheets_cover_every_sheet(small_page, tmp_path):
    from cutfiles.command import cut_command

    cp, parts = small_page
    from fabkit.io import write

    src = tmp_path / "page.fold"
    write(src, cp)
    lines = list(cut_command(src, tmp_path / "out" / "job.dxf", material="cardboard", thickness=None, percent=50,
                             sheet="600x400", kerf=None, style="score", materials_file=None, previews=False))
    assert any("3 part(s)" in line for line in lines), lines
    rows = (tmp_path / "out" / "job-parts.csv").read_text().splitlines()[1:]
    areas = sorted(float(r.split(",")[3]) for r in rows)
    expected = sorted(float(np.sum(p.faces_area)) for p in parts)
    np.testing.assert_allclose(areas, expected, rtol=1e-6)

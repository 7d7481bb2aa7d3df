"""ORIPA .cp/.opx: hand-checked files, axis convention, round trips, real ORIPA output, errors, oracle."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from fabkit.checks import kawasaki, maekawa
from fabkit.errors import FileFormatError, InputError, InvalidPattern
from fabkit.io.oripa import (
    LINE_TYPES,
    AuxiliaryLinesWarning,
    LossyWriteWarning,
    _number,
    read_oripa,
    read_oripa_lines,
    write_cp,
)
from fabkit.model import CreasePattern
from fabkit.patterns import GENERATORS, miura, resch, square_twist, waterbomb, yoshimura
from tests.fabkit.builders import grid

DATA = Path(__file__).resolve().parents[1] / "data" / "oripa"
FILES = sorted(p.name for p in DATA.iterdir() if p.suffix in (".cp", ".opx"))


def warned(category: type[Warning], call, *args):
    """``call(*args)`` and the messages of the warnings of ``category`` it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = call(*args)
    return out, [str(w.message) for w in caught if issubclass(w.category, category)]


def read(path: Path | str, **kwargs) -> CreasePattern:
    """read_oripa with the expected notices (skipped lines, snapping) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return read_oripa(path, **kwargs)


def written(cp: CreasePattern, path: Path) -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LossyWriteWarning)
        write_cp(path, cp)
    return path


def mismatch(a: CreasePattern, b: CreasePattern, atol: float, angles: bool = True) -> str | None:
    """Why ``a`` and ``b`` differ (vertex order aside), or None: vertices matched one to one
    within ``atol``, then the same edges with the same assignments (and fold angles), the
    same faces."""
    if (a.num_vertices, a.num_edges, a.num_faces) != (b.num_vertices, b.num_edges, b.num_faces):
        sizes = lambda cp: (cp.num_vertices, cp.num_edges, cp.num_faces)  # noqa: E731
        return f"counts {sizes(a)} != {sizes(b)}"
    dist, to_b = cKDTree(b.vertices_coords).query(a.vertices_coords)
    if dist.max() > atol or len(set(to_b.tolist())) != a.num_vertices:
        return f"vertices do not match within {atol:g} (worst {dist.max():g})"

    def edges(cp: CreasePattern, relabel: np.ndarray) -> dict:
        return {
            frozenset(relabel[e].tolist()): (str(s), round(float(f), 9) if angles else None)
            for e, s, f in zip(cp.edges_vertices, cp.edges_assignment, cp.edges_foldAngle)
        }

    if edges(a, to_b) != edges(b, np.arange(b.num_vertices)):
        return "edges, assignments or fold angles differ"
    faces_a = {frozenset(to_b[f].tolist()) for f in a.faces_list}
    if faces_a != {frozenset(f) for f in b.faces_list}:
        return "faces differ"
    return None


# ------------------------------------------------------------ hand-checked files
def test_square_base_counts_by_hand():
    cp = read(DATA / "square_base.cp")
    # 4 corners + 4 edge midpoints + centre; 8 boundary pieces + 8 half-creases; 8 triangles
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (9, 16, 8)
    letters, counts = np.unique(cp.edges_assignment, return_counts=True)
    assert dict(zip(letters.tolist(), counts.tolist())) == {"B": 8, "M": 5, "V": 3}
    assert (cp.faces_sizes == 3).all()
    np.testing.assert_allclose(cp.faces_area, 400.0**2 / 8)
    centre = int(np.argmin(np.linalg.norm(cp.vertices_coords, axis=1)))
    np.testing.assert_array_equal(cp.vertices_coords[centre], [0.0, 0.0])
    assert cp.vertex_fans.degrees[centre] == 8
    assert kawasaki(cp).ok and maekawa(cp).ok
    assert cp.frame_unit == "mm"


def test_square_base_opx_reads_as_the_cp_and_reports_its_auxiliary_line():
    from_opx, notes = warned(AuxiliaryLinesWarning, read_oripa, DATA / "square_base.opx")
    assert len(notes) == 1
    assert notes[0].endswith("square_base.opx: skipped 1 line(s) that are not creases: 1 auxiliary (type 0)")
    assert mismatch(from_opx, read(DATA / "square_base.cp"), 1e-12) is None


def test_asymmetric_file_lands_where_oripa_shows_it():
    """ORIPA's screen is y-down: file point (-200, -200) is the top-left corner, so in
    fabkit's y-up frame it is (-200, 200); the valley cuts off the top-right triangle."""
    cp = read(DATA / "asymmetric.cp")
    xy = cp.vertices_coords
    degree = {tuple(p): int(d) for p, d in zip(xy.tolist(), cp.vertex_fans.degrees)}
    assert degree == {
        (-200.0, 200.0): 3, (200.0, 0.0): 3, (200.0, 200.0): 2, (-200.0, -200.0): 2, (200.0, -200.0): 2,
    }  # fmt: skip
    (crease,) = np.flatnonzero(cp.edges_assignment == "V")
    assert {tuple(p) for p in xy[cp.edges_vertices[crease]].tolist()} == {(-200.0, 200.0), (200.0, 0.0)}
    small = int(np.argmin(cp.faces_area))
    assert cp.faces_area[small] == pytest.approx(40000.0)
    corners = {tuple(p) for p in xy[cp.faces_list[small]].tolist()}
    assert corners == {(-200.0, 200.0), (200.0, 200.0), (200.0, 0.0)}


def test_written_file_has_oripa_axes_read_independently(tmp_path):
    """The text itself (parsed with numpy, not by the reader): one line per edge, the type
    of its assignment, the end points at (x, -y)."""
    cp = square_twist()
    rows = np.loadtxt(written(cp, tmp_path / "twist.cp"), ndmin=2)
    assert rows.shape == (cp.num_edges, 5)
    np.testing.assert_array_equal(rows[:, 0], [{"B": 1, "M": 2, "V": 3}[a] for a in cp.edges_assignment])
    ends = cp.vertices_coords[cp.edges_vertices] * [1.0, -1.0]
    np.testing.assert_array_equal(rows[:, 1:].reshape(-1, 2, 2), ends)


def test_square_twist_round_trip_keeps_its_handedness(tmp_path):
    cp = square_twist()
    back = read(written(cp, tmp_path / "twist.cp"))
    assert mismatch(back, cp, 1e-12) is None
    # the comparison does see a mirror image: the twist is chiral
    mirrored = cp.with_changes(vertices_coords=cp.vertices_coords * [-1.0, 1.0], faces_vertices=None)
    assert mismatch(back, mirrored, 1e-6) is not None


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_every_generator_round_trips(tmp_path, name):
    cp = GENERATORS[name]()
    implied = np.where(cp.edges_assignment == "V", np.pi, np.where(cp.edges_assignment == "M", -np.pi, 0.0))
    exact_angles = bool(np.allclose(cp.edges_foldAngle, implied, atol=1e-9, rtol=0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_cp(tmp_path / f"{name}.cp", cp)
    lossy = [w for w in caught if issubclass(w.category, LossyWriteWarning)]
    assert len(lossy) == (0 if exact_angles else 1)
    back = read(tmp_path / f"{name}.cp")
    assert mismatch(back, cp, 1e-12, angles=exact_angles) is None
    assert back.frame_unit == "mm"


def test_unassigned_cut_and_flat_edges(tmp_path):
    cp = grid(2, 2, 100.0, interior="U")
    assert mismatch(read(written(cp, tmp_path / "u.cp")), cp, 1e-12) is None
    # F is written as an auxiliary line: the writer says so, the reader skips it
    sheet = grid(2, 2, 100.0, interior="F")  # interior edges 2, 3 (y = 100) and 7, 10 (x = 100)
    valley = np.isin(np.arange(12), [7, 10])
    flat = sheet.with_changes(edges_assignment=np.where(valley, "V", sheet.edges_assignment))
    with pytest.warns(LossyWriteWarning, match="2 F/J edge"):
        write_cp(tmp_path / "f.cp", flat)
    back, notes = warned(AuxiliaryLinesWarning, read_oripa, tmp_path / "f.cp")
    assert len(notes) == 1 and "skipped 2 line(s)" in notes[0]
    # the sheet with one valley across it: 6 vertices, 7 edges (the F line's ends, and the
    # valley's midpoint, are points where a line was drawn in pieces: joined)
    assert (back.num_vertices, back.num_edges, back.num_faces) == (6, 7, 2)


def test_cut_line_inside_the_sheet_is_a_slit(tmp_path):
    path = tmp_path / "slit.cp"
    path.write_text(
        "1 -200 -200 200 -200\n1 200 -200 200 200\n1 200 200 -200 200\n1 -200 200 -200 -200\n"
        "1 -200 50 0 50\n3 0 -200 0 200\n"
    )
    cp = read(path)
    (slit,) = np.flatnonzero(cp.edges_assignment == "C")
    ends = {tuple(p) for p in cp.vertices_coords[cp.edges_vertices[slit]].tolist()}
    assert ends == {(-200.0, -50.0), (0.0, -50.0)}
    assert (cp.edges_faces[slit] >= 0).all() and cp.num_faces == 3
    assert mismatch(read(written(cp, tmp_path / "again.cp")), cp, 1e-12) is None


def test_other_frame_units_are_written_in_mm(tmp_path):
    cp = square_twist().with_changes(frame_unit="cm")
    back = read(written(cp, tmp_path / "cm.cp"))
    in_mm = cp.with_changes(vertices_coords=cp.vertices_coords * 10.0, frame_unit="mm")
    assert mismatch(back, in_mm, 1e-9) is None


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_numbers_round_trip_and_never_hold_a_plus(value):
    text = _number(value)
    assert float(text) == value and "+" not in text


# -------------------------------------------------------- perturbed and real files
@pytest.mark.parametrize(
    "name, generator, atol, angles",
    [
        ("miura_rounded.cp", miura, 1e-3, True),
        ("yoshimura_twice.cp", yoshimura, 1e-12, True),
        ("waterbomb_shuffled.cp", waterbomb, 1e-12, True),
        ("resch_spoiled.cp", resch, 1e-3, False),
    ],
)
def test_spoiled_generated_files_read_as_the_generator(name, generator, atol, angles):
    assert mismatch(read(DATA / name), generator(), atol, angles=angles) is None


@pytest.mark.parametrize(
    "stem, counts, auxiliary",
    # counts with the points where a line was drawn in pieces joined (fabkit.planar)
    [("windmill", (12, 20, 9), 8), ("square-fish", (13, 22, 10), 9)],
)
def test_oripa_written_cp_and_opx_agree(stem, counts, auxiliary):
    """A real ORIPA pair: the .opx (with auxiliary lines, defaults left out) and the .cp."""
    from_opx, notes = warned(AuxiliaryLinesWarning, read_oripa, DATA / f"{stem}.opx")
    assert len(notes) == 1 and f"skipped {auxiliary} line(s)" in notes[0]
    from_cp = read(DATA / f"{stem}.cp")
    assert mismatch(from_opx, from_cp, 1e-9) is None
    assert (from_cp.num_vertices, from_cp.num_edges, from_cp.num_faces) == counts
    assert kawasaki(from_cp).ok and maekawa(from_cp).ok  # flat-foldable bases


def test_bird_base():
    cp = read(DATA / "bird-base.cp")
    # 4 corners, centre, 4 flap points; the boundary's drawn midpoints join (no crease meets them)
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (9, 20, 12)
    assert cp.metadata["fabkit:import"]["inline_points"] == 4
    assert kawasaki(cp).ok and maekawa(cp).ok
    np.testing.assert_allclose(cp.bounds, [[-200, -200], [200, 200]], atol=1e-12)


@pytest.mark.parametrize("name", FILES)
def test_faces_are_the_polygonized_arrangement(name):
    """Oracle: shapely's polygonize of the imported edges, and of the file's own lines
    (auxiliary ones left out) noded by a snap-rounded union, give the same faces (count,
    total area, sorted areas)."""
    cp = read(DATA / name)
    edges = shapely.linestrings(cp.vertices_coords[cp.edges_vertices])
    faces = shapely.get_parts(shapely.polygonize(edges))
    assert len(faces) == cp.num_faces
    np.testing.assert_allclose(np.sort(shapely.area(faces)), np.sort(cp.faces_area), rtol=1e-9)

    lines = read_oripa_lines(DATA / name)
    keep = np.isin(lines.types, list(LINE_TYPES))
    raw = shapely.set_precision(shapely.linestrings(lines.segments[keep]), 1e-6)
    noded = shapely.get_parts(shapely.unary_union(raw[~shapely.is_empty(raw)]))
    from_file = shapely.get_parts(shapely.polygonize(noded))
    assert len(from_file) == cp.num_faces
    assert shapely.area(from_file).sum() == pytest.approx(cp.faces_area.sum(), rel=1e-6)


# ------------------------------------------------------------------------ errors
SHEET = "1 -200 -200 200 -200\n1 200 -200 200 200\n1 200 200 -200 200\n1 -200 200 -200 -200\n"


def opx(*proxies: str, doctype: str = "") -> str:
    wrap = '<void index="{}"><object class="oripa.OriLineProxy">{}</object></void>'
    items = "".join(wrap.format(i, p) for i, p in enumerate(proxies))
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>{doctype}\n'
        '<java version="1.8.0" class="java.beans.XMLDecoder">\n'
        f' <object class="oripa.DataSet"><void property="lines">\n'
        f'  <array class="oripa.OriLineProxy" length="{len(proxies)}">\n{items}\n'
        "  </array></void>\n </object>\n</java>\n"
    )


def prop(key: str, value: str, tag: str = "double") -> str:
    return f'<void property="{key}"><{tag}>{value}</{tag}></void>'


CREASE = prop("type", "2", "int") + prop("x0", "-200") + prop("x1", "200")
LAUGHS = '<!DOCTYPE java [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>'
EXTERNAL = '<!DOCTYPE java [<!ENTITY x SYSTEM "file:///etc/passwd">]>'

BAD = [
    ("empty.cp", "", "empty"),
    ("blank.cp", "\n  \n\t\n", "empty"),
    ("fields.cp", SHEET + "2 0 0 1\n", "line 5: 4 field(s), expected 5"),
    ("many.cp", "2 0 0 1 1 1\n", "line 1: 6 field(s)"),
    ("word.cp", SHEET + "2 0 0 abc 5\n", "line 5: x1 'abc' is not a number"),
    ("nan.cp", "2 0 nan 1 1\n", "line 1: y0 'nan' is not a number"),
    ("underscore.cp", "2 0 1_000 1 1\n", "line 1: y0 '1_000' is not a number"),
    ("huge.cp", "2 0 0 1e999 1\n", "line 1: x1 '1e999' is out of range"),
    ("type.cp", SHEET + "\n7 0 0 1 1\n", "line 6: unknown line type 7"),
    ("float_type.cp", "2.0 0 0 1 1\n", "line 1: line type '2.0' is not an integer"),
    ("binary.cp", b"\x89PNG\r\n\x1a\n\x00\x00", "line 1: not text (byte 0x89)"),
    ("aux_only.cp", "0 0 0 1 1\n0 1 1 2 2\n", "no creases: the file has 2 auxiliary line(s)"),
    ("sheet_only.cp", SHEET, "no creases: the file has 4 cut/boundary line(s)"),
    ("unclosed.opx", '<java><object class="oripa.DataSet">', "malformed XML"),
    ("laughs.opx", opx(CREASE, doctype=LAUGHS), "XML line 1: DOCTYPE"),
    ("external.opx", opx(CREASE, doctype=EXTERNAL), "DOCTYPE"),
    ("svg.opx", '<svg xmlns="http://www.w3.org/2000/svg"/>', "not an ORIPA .opx file: the root is <svg"),
    ("nolines.opx", '<java><object class="oripa.DataSet"/></java>', "no lines"),
    ("word.opx", opx(CREASE, prop("x0", "abc")), "line 2 of the lines array (XML line 5): x0 'abc' is not a"),
    ("type.opx", opx(prop("type", "5", "int")), "line 1 of the lines array (XML line 5): unknown line type"),
    ("property.opx", opx(CREASE + prop("colour", "1")), "unknown property 'colour'"),
    ("string.opx", opx(prop("x0", "1", "string")), "property 'x0' holds <string>, expected one <double>"),
    ("twice.opx", opx(CREASE + prop("x0", "1")), "property 'x0' given twice"),
    ("infinite.opx", opx(CREASE + prop("y0", "Infinity")), "y0 'Infinity' is not a number"),
    ("aux.opx", opx(prop("x1", "1")), "no creases: the file has 1 auxiliary line(s)"),
]


@pytest.mark.parametrize("name, content, message", BAD, ids=[b[0] for b in BAD])
def test_bad_files_raise_one_file_format_error_naming_the_place(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning on the way to the error
        with pytest.raises(FileFormatError) as caught:
            read_oripa(path)
    assert caught.value.where == str(path)
    assert message in str(caught.value)
    assert str(caught.value).startswith(str(path) + ": ") and "\n" not in str(caught.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_oripa(tmp_path / "nothing.cp")


def test_opx_line_given_by_reference_counts_again(tmp_path):
    path = tmp_path / "ref.opx"
    proxy = '<object class="oripa.OriLineProxy">'
    text = opx(CREASE).replace(proxy, proxy[:-1] + ' id="L0">')
    path.write_text(text.replace("</array>", '<void index="1"><object idref="L0"/></void></array>'))
    lines = read_oripa_lines(path)
    assert lines.types.tolist() == [2, 2]
    np.testing.assert_array_equal(lines.segments[0], lines.segments[1])
    assert lines.where[1].startswith("line 2 of the lines array")


def test_written_types_and_precision(tmp_path):
    cp = CreasePattern(
        [[0.0, 0.0], [1 / 3, 0.0], [1 / 3, math.pi], [0.0, math.pi]],
        [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]],
        ["B", "B", "B", "B", "V"],
    )
    text = (written(cp, tmp_path / "p.cp")).read_text()
    assert text.splitlines()[1] == f"1 {1 / 3!r} 0.0 {1 / 3!r} {-math.pi!r}"
    assert text.splitlines()[4] == f"3 0.0 0.0 {1 / 3!r} {-math.pi!r}"


def test_tolerance_reaches_the_planarizer(tmp_path):
    """A valley that stops 2.5 mm short of the edge: refused at the default tolerance
    (0.57 mm on this 400 mm sheet), joined to the edge with tolerance=3 (mm)."""
    path = tmp_path / "short.cp"
    path.write_text(SHEET + "3 -197.5 0 200 0\n")
    with pytest.raises(InvalidPattern) as caught:
        read(path)
    assert caught.value.where == str(path)
    cp = read(path, tolerance=3.0)
    assert (cp.num_vertices, cp.num_edges, cp.num_faces) == (6, 7, 2)
    gap = np.linalg.norm(cp.vertices_coords - [-200.0, 0.0], axis=1)
    assert gap.min() <= 2.5 and cp.vertex_fans.degrees[np.argmin(gap)] == 3  # the crease meets the edge

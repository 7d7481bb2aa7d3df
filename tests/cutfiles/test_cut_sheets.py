"""Cut sheets read back with ezdxf: units, closed valid outlines, placement, areas, setbacks, marks."""

from __future__ import annotations

import csv

import ezdxf
import numpy as np
import pytest
import shapely
from ezdxf import path as dxfpath

from cutfiles import (
    MarkOptions,
    Part,
    crease_chains,
    get_material,
    layout_parts,
    layout_single_sheet,
    parts_from_crease_pattern,
    parts_from_panels,
    write_cut_files,
)
from cutfiles.geometry import rotation
from fabkit.errors import InputError
from fabkit.patterns import miura
from thick_panels import build_panels
from thick_panels.motions import hinge_pattern

SHEET = (600.0, 400.0)


def _polylines(doc, layer):
    out = []
    for e in doc.modelspace().query(f'LWPOLYLINE[layer=="{layer}"]'):
        xy = np.array([(v.x, v.y) for v in dxfpath.make_path(e).flattening(0.005)])
        owner = ""
        if e.has_xdata("FABKIT"):
            owner = dict(str(v).split("=", 1) for _, v in e.get_xdata("FABKIT"))["owner"]
        out.append((e, xy, owner))
    return out


def _circle_centres(doc, layer):
    """Centres of the circles on a layer (two-vertex polylines of two half circles), with owners."""
    out = []
    for e, _, owner in _polylines(doc, layer):
        pts = np.array(e.get_points("xyb"))
        if len(pts) == 2 and np.allclose(pts[:, 2], 1.0):
            out.append((pts[:, :2].mean(axis=0), owner))
    return out


def _unplace(xy, row):
    """Sheet points back to a part's flat-sheet frame, from its bill-of-parts row."""
    angle, off = float(row["rotation_deg"]), np.array([float(row["offset_x_mm"]), float(row["offset_y_mm"])])
    local = (xy - off) @ rotation(angle)  # R^T
    return local * np.array([-1.0, 1.0]) if row["mirrored"] == "yes" else local


@pytest.fixture(scope="module")
def plywood_job(tmp_path_factory):
    """A 2 x 3 Miura-ori in plywood, folded to 60%, laid out without kerf."""
    out = tmp_path_factory.mktemp("ply")
    cp = miura(rows=2, cols=3, a=60, b=50, angle=65)
    material = get_material("plywood")
    panels = build_panels(cp, material.thickness, style="two-ply", hinge=material.hinge_thickness,
                          fold_range=0.6 * cp.edges_foldAngle)
    parts = parts_from_panels(panels)
    layout = layout_parts(parts, material, SHEET, kerf=0.0, crease_pattern=cp)
    files = write_cut_files(layout, out / "job.dxf")
    return cp, panels, parts, layout, files, out


def test_units_layers_and_files(plywood_job):
    cp, panels, parts, layout, files, out = plywood_job
    names = sorted(f.name for f in files)
    assert "job-1.dxf" in names and "job-hinge.dxf" in names and "job-parts.csv" in names
    assert "job-assembly.png" in names and "job-assembly.pdf" in names and "job-1.svg" in names
    doc = ezdxf.readfile(out / "job-1.dxf")
    assert doc.dxfversion == "AC1024"  # R2010
    assert doc.header["$INSUNITS"] == 4 and doc.units == 4
    assert doc.layers.get("SHEET").dxf.plot == 0
    for name in ("CUT_OUTER", "CUT_INNER", "ENGRAVE", "LABEL"):
        assert doc.layers.has_entry(name)


def test_one_closed_valid_outline_per_ply_inside_the_sheet_and_apart(plywood_job):
    cp, panels, parts, layout, files, out = plywood_job
    doc = ezdxf.readfile(out / "job-1.dxf")
    outer = _polylines(doc, "CUT_OUTER")
    assert len(layout.sheets) == 1
    assert sorted(o for _, _, o in outer) == sorted(p.id for p in parts)
    assert len(parts) == 2 * len(panels.panels)  # one part per ply per panel
    polys = []
    for e, xy, _ in outer:
        assert e.closed
        poly = shapely.Polygon(xy)
        assert poly.is_valid and poly.area > 0
        x0, y0, x1, y1 = poly.bounds
        m = layout.margin
        assert x0 >= m - 1e-6 and y0 >= m - 1e-6 and x1 <= SHEET[0] - m + 1e-6 and y1 <= SHEET[1] - m + 1e-6
        polys.append(poly)
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="dwithin", distance=layout.spacing * (1 - 1e-6))
    assert not (a < b).any()
    # no duplicate paths anywhere
    keys = [tuple(np.round(xy, 6).ravel()) for layer in ("CUT_OUTER", "CUT_INNER") for _, xy, _ in _polylines(doc, layer)]
    assert len(keys) == len(set(keys))


def test_outline_areas_equal_the_thick_panel_far_faces(plywood_job):
    cp, panels, parts, layout, files, out = plywood_job
    doc = ezdxf.readfile(out / "job-1.dxf")
    area = {o: shapely.Polygon(xy).area for _, xy, o in _polylines(doc, "CUT_OUTER")}
    for ply, part in zip(panels.plies, parts):
        (far,) = ply.wavefront.polygons(ply.depths[1])
        assert abs(area[part.id] - shapely.Polygon(far).area) < 0.01


def test_registration_holes_line_up_through_plies_and_hinge_layer(plywood_job):
    cp, panels, parts, layout, files, out = plywood_job
    rows = {r["id"]: r for r in csv.DictReader(open(out / "job-parts.csv"))}
    assert len(rows) == len(parts) and {"area_mm2", "sheet", "rotation_deg"} <= set(next(iter(rows.values())))
    doc = ezdxf.readfile(out / "job-1.dxf")
    holes: dict[str, list] = {}
    for c, owner in _circle_centres(doc, "CUT_INNER"):
        holes.setdefault(owner, []).append(_unplace(c[None], rows[owner])[0])
    hinge = ezdxf.readfile(out / "job-hinge.dxf")
    hinge_centres = np.array([c for c, _ in _circle_centres(hinge, "HINGE_LAYER")]) - layout.hinge_layer.offset
    assert len(np.unique(np.round(hinge_centres, 6), axis=0)) == len(hinge_centres)  # each hole cut once
    for part in parts:
        mine = np.array(holes[part.id])
        assert len(mine) == 2
        for c in mine:  # the part's hole, back in the flat frame, is a hole of the hinge layer, inside the part
            assert np.linalg.norm(hinge_centres - c, axis=1).min() < 1e-6
            assert part.polygon.buffer(-1.5).contains(shapely.Point(c))
    # one pin through both plies and the hinge layer: the plies of a panel share their two holes
    by_panel: dict[int, list] = {}
    for part in parts:
        by_panel.setdefault(part.panel, []).append(np.array(sorted(map(tuple, holes[part.id]))))
    assert all(len(v) == 2 for v in by_panel.values())
    for top, bottom in by_panel.values():
        np.testing.assert_allclose(top, bottom, rtol=0, atol=1e-6)
    assert len(hinge_centres) == 2 * len(by_panel)


def test_marks_lie_inside_their_parts(plywood_job):
    cp, panels, parts, layout, files, out = plywood_job
    outline = {it.id: shapely.Polygon(pl.apply(it.part.cut_frame()[0]))
               for it, pl in zip(layout.items, layout.placements) if it.part is not None}
    engraved = set()
    for path in layout.sheets[0].paths:
        if path.layer in ("ENGRAVE", "LABEL") and path.owner in outline:
            assert outline[path.owner].contains(shapely.Polygon(path.points)), path.owner
            if path.layer == "ENGRAVE":
                engraved.add(path.owner)
    assert engraved == set(outline)  # every part carries its id
    labels = [p for p in layout.sheets[0].paths if p.layer == "LABEL"]
    assert labels, "hinge labels are drawn"
    ref = [p for p in layout.sheets[0].paths if p.owner == "REF100" and p.kind != "text"]
    (square,) = ref
    assert abs(shapely.Polygon(square.points).area - 100.0 ** 2) < 1e-6


def test_outputs_are_reproducible(plywood_job, tmp_path):
    cp, panels, parts, layout, files, out = plywood_job
    again = write_cut_files(layout, tmp_path / "job.dxf", parallel=True)  # pictures drawn in a forked process
    assert [f.name for f in again] == [f.name for f in files]
    for a, b in zip(sorted(files), sorted(again)):
        assert a.name == b.name
        if a.suffix in (".dxf", ".svg", ".csv", ".png"):
            assert a.read_bytes() == b.read_bytes(), a.name


def test_dxf_bytes_do_not_depend_on_the_hash_seed(tmp_path):
    """Two processes with different PYTHONHASHSEED write the same DXF (ezdxf registers classes from a set)."""
    import os
    import subprocess
    import sys

    from fabkit.io import write

    write(tmp_path / "m.fold", miura(rows=2, cols=2, a=40, b=40, angle=60))
    outputs = []
    for seed in ("1", "42"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = tmp_path / seed / "job.dxf"
        cmd = [sys.executable, "-m", "fabkit.cli", "cut", str(tmp_path / "m.fold"), "--percent", "60", "-o", str(out)]
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        outputs.append({p.name: p.read_bytes() for p in sorted(out.parent.glob("*.dxf"))})
    assert outputs[0].keys() == outputs[1].keys() and len(outputs[0]) >= 2
    for name in outputs[0]:
        assert outputs[0][name] == outputs[1][name], name


@pytest.mark.parametrize("fold_deg, hinge", [(90.0, 0.0), (120.0, 0.0), (150.0, 1.0)])
def test_hinge_setbacks_are_d_cot_half_delta(tmp_path, fold_deg, hinge):
    """w = d cot(delta/2), d = h/2 + t the far face's distance from the hinge plane, delta = 180 - fold."""
    t = 6.0
    cp = hinge_pattern(left=40.0, right=50.0, length=60.0, assignment="V")
    phi = np.zeros(cp.num_edges)
    phi[6] = np.radians(fold_deg)
    parts = parts_from_crease_pattern(cp, phi, thickness=t, hinge=hinge)
    material = get_material("plywood").with_changes(hinge_thickness=hinge)
    layout = layout_parts(parts, material, SHEET, kerf=0.0, crease_pattern=cp)
    write_cut_files(layout, tmp_path / "h.dxf", svg=False, png=False, assembly=False)
    rows = {r["id"]: r for r in csv.DictReader(open(tmp_path / "h-parts.csv"))}
    doc = ezdxf.readfile(tmp_path / "h-1.dxf")
    delta = np.pi - np.radians(fold_deg)
    w = (hinge / 2 + t) / np.tan(delta / 2)
    for _, xy, owner in _polylines(doc, "CUT_OUTER"):
        local = _unplace(xy, rows[owner])  # flat-sheet frame: the crease is the line x = 0
        gap = np.abs(local[:, 0]).min()
        expected = w if owner.endswith("T") else 0.0  # only the valley-side ply is trimmed
        assert abs(gap - expected) < 1e-6, (owner, gap, expected)
        side = 1 if local[:, 0].mean() > 0 else -1
        width = {1: 50.0, -1: 40.0}[side]
        assert abs(shapely.Polygon(local).area - (width - expected) * 60.0) < 0.01


def test_kerf_grows_outlines_and_shrinks_holes():
    outline = np.array([(0, 0), (100, 0), (100, 50), (0, 50)], float)
    hole = np.array([(40, 20), (40, 30), (60, 30), (60, 20)], float)  # clockwise
    part = Part("R1", outline, (hole,), ply="single", panel=0, thickness=6.0)
    material = get_material("plywood")
    layout = layout_parts([part], material, SHEET, kerf=0.4,
                          options=MarkOptions(reference_square=False, registration=False))
    paths = {p.layer: p for p in layout.sheets[0].paths if p.layer in ("CUT_OUTER", "CUT_INNER")}
    assert abs(shapely.Polygon(paths["CUT_OUTER"].points).area - 100.4 * 50.4) < 1e-9
    assert abs(shapely.Polygon(paths["CUT_INNER"].points).area - 19.6 * 9.6) < 1e-9


def test_part_larger_than_the_sheet_is_an_error():
    big = Part("BIG", np.array([(0, 0), (700, 0), (700, 30), (0, 30)], float))
    with pytest.raises(InputError, match=r"part BIG \(700.2 x 30.2 mm\).*600 x 400 mm"):
        layout_parts([big], get_material("plywood"), SHEET)


def test_scored_sheet_has_one_outline_and_every_crease_once(tmp_path):
    cp = miura(rows=3, cols=4, a=40, b=30, angle=70)
    layout = layout_single_sheet(cp, get_material("cardboard-3mm"), SHEET, kerf=0.0)
    write_cut_files(layout, tmp_path / "s.dxf", svg=False, png=False, assembly=False)
    doc = ezdxf.readfile(tmp_path / "s-1.dxf")
    (outer,) = _polylines(doc, "CUT_OUTER")
    faces = shapely.union_all([shapely.Polygon(cp.vertices_coords[f]) for f in cp.faces_list])
    assert outer[0].closed and abs(shapely.Polygon(outer[1]).area - faces.area) < 0.01
    scores = _polylines(doc, "SCORE")
    assert len(scores) == len(crease_chains(cp))
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    total = cp.edges_length[crease].sum()
    assert abs(sum(shapely.LineString(xy).length for _, xy, _ in scores) - total) < 1e-6
    for e, xy, _ in scores:
        kind = dict(str(v).split("=", 1) for _, v in e.get_xdata("FABKIT"))["kind"]
        assert e.dxf.linetype == {"M": "DASHDOT", "V": "DASHED"}[kind]
    # every crease edge is covered by a score line of its own kind, once
    lines = {k: shapely.union_all([shapely.LineString(xy) for e, xy, _ in scores
                                   if dict(str(v).split("=", 1) for _, v in e.get_xdata("FABKIT"))["kind"] == k])
             for k in "MV"}
    rows = next(csv.DictReader(open(tmp_path / "s-parts.csv")))
    for k in "MV":
        sel = cp.edges_assignment == k
        mids = cp.vertices_coords[cp.edges_vertices[sel]].mean(axis=1)
        placed = mids @ rotation(float(rows["rotation_deg"])).T + [float(rows["offset_x_mm"]), float(rows["offset_y_mm"])]
        assert all(lines[k].distance(shapely.Point(p)) < 1e-6 for p in placed)


def test_vgrooves_sit_at_plus_minus_w_from_the_crease(tmp_path):
    cp = hinge_pattern(left=40.0, right=50.0, length=60.0, assignment="M")
    phi = np.zeros(cp.num_edges)
    phi[6] = -np.radians(100.0)
    material = get_material("cardboard")
    layout = layout_single_sheet(cp, material, SHEET, fold_angles=phi, kerf=0.0)
    write_cut_files(layout, tmp_path / "v.dxf", svg=False, png=False, assembly=False)
    doc = ezdxf.readfile(tmp_path / "v-1.dxf")
    row = next(csv.DictReader(open(tmp_path / "v-parts.csv")))
    grooves = [_unplace(xy, row) for _, xy, _ in _polylines(doc, "VGROOVE")]
    assert len(grooves) == 2
    w = (material.thickness - material.hinge_thickness) * np.tan(np.radians(100.0) / 2)
    xs = sorted(float(np.mean(g[:, 0])) for g in grooves)
    np.testing.assert_allclose(xs, [-w, w], atol=1e-6)
    for g in grooves:  # straight across the sheet, not along its edge
        np.testing.assert_allclose(g[:, 0], g[0, 0], atol=1e-6)
        assert abs(np.ptp(g[:, 1]) - 60.0) < 1e-6
    with pytest.raises(InputError, match="fold angles"):
        layout_single_sheet(cp, material, SHEET)


def test_cut_command_runs_the_pipeline(tmp_path):
    from cutfiles.command import cut_command, parse_sheet
    from fabkit.io import write

    assert parse_sheet("600x400") == (600.0, 400.0) and parse_sheet(" 1200 X 800.5 mm") == (1200.0, 800.5)
    for bad in ("600", "0x400", "axb", "600x-4"):
        with pytest.raises(InputError, match="WIDTHxHEIGHT"):
            parse_sheet(bad)
    write(tmp_path / "m.fold", miura(rows=2, cols=2, a=50, b=40, angle=65))
    lines = list(cut_command(tmp_path / "m.fold", tmp_path / "p.dxf", material="plywood", percent=50,
                             sheet="600x400", previews=False))
    assert any(line.startswith("nest: 8 part(s) on 1 sheet(s)") for line in lines), lines
    doc = ezdxf.readfile(tmp_path / "p-1.dxf")
    assert len(doc.modelspace().query('LWPOLYLINE[layer=="CUT_OUTER"]')) == 8
    lines = list(cut_command(tmp_path / "m.fold", tmp_path / "s.dxf", material="cardboard-3mm", sheet="600x400",
                             previews=False))
    assert (tmp_path / "s-1.dxf").exists() and any("1 part(s)" in line for line in lines)
    with pytest.raises(InputError, match="style 'glue'"):
        list(cut_command(tmp_path / "m.fold", tmp_path / "x.dxf", style="glue"))


def test_fast_dxf_polylines_write_what_ezdxf_writes(tmp_path, monkeypatch):
    # the writer fills ezdxf's vertex arrays directly and writes cached entity heads: the file must be
    # byte for byte what ezdxf writes through add_lwpolyline (arcs, widths, awkward floats included)
    import cutfiles.writers as writers
    from cutfiles.layout import Path as CutPath, Sheet

    rng = np.random.default_rng(3)
    pts = np.vstack([rng.uniform(-1e3, 1e3, (7, 2)), [[0.1, 1e-7], [1e16, -0.0], [2.0 / 3.0, 123456.789]]])
    bulges = np.where(rng.uniform(size=len(pts)) < 0.5, 0.0, rng.uniform(-1, 1, len(pts)))
    paths = (CutPath("CUT_OUTER", pts, True, None, "", "P1"), CutPath("CUT_INNER", pts[:4], True, bulges[:4], "", "P1"),
             CutPath("SCORE", pts[3:], False, None, "M", "SHEET"), CutPath("LABEL", pts[::2], True, bulges[::2], "text"),
             CutPath("LABEL", pts[1::2], True, None, "text"), CutPath("VGROOVE", pts[:3], False, None, "V", "SHEET"))
    sheet = Sheet("1", (600.0, 400.0), paths, ("P1",), 0.5, ("title", "second line"))
    fast = writers.write_dxf(sheet, tmp_path / "fast.dxf").read_bytes()

    def stock(doc, msp, values, closed, attribs):
        return msp.add_lwpolyline(values.tolist(), format="xyseb", close=closed, dxfattribs=attribs)

    monkeypatch.setattr(writers, "_add_polyline", stock)
    assert writers.write_dxf(sheet, tmp_path / "stock.dxf").read_bytes() == fast
    widths = np.zeros((len(pts), 5))  # widths, which cut sheets never use, format as ezdxf does too
    widths[:, :2], widths[:, 2], widths[:, 3], widths[:, 4] = pts, 0.5, 0.25, bulges
    doc = writers.dxf_document(sheet)
    stock_points = doc.modelspace().add_lwpolyline(widths.tolist(), format="xyseb").lwpoints
    assert list(writers._vertex_array(widths).dxftags())[0].dxfstr() == "".join(
        t.dxfstr() for t in stock_points.dxftags())


def test_text_boxes_equal_text_box_exactly():
    from cutfiles.marks import text_box, text_boxes

    rng = np.random.default_rng(5)
    heights, centers, angles = rng.uniform(1, 9, 40), rng.uniform(-500, 500, (40, 2)), rng.uniform(-180, 180, 40)
    many = text_boxes("P123T", heights, centers, angles)
    one = text_boxes("P123T", heights, centers, 33.0)
    for k in range(40):
        assert np.array_equal(shapely.get_coordinates(many[k]),
                              shapely.get_coordinates(text_box("P123T", heights[k], centers[k], angles[k])))
        assert np.array_equal(shapely.get_coordinates(one[k]),
                              shapely.get_coordinates(text_box("P123T", heights[k], centers[k], 33.0)))


def test_hinge_layer_is_the_sheet_outline_grown_by_its_margin(plywood_job):
    # hinge_layer defaults: outline grown by 5 mm (mitred), its box drawn 10 mm from the border
    from cutfiles.layout import sheet_outline

    cp, panels, parts, layout, files, out = plywood_job
    lo, hi = np.reshape(sheet_outline(cp).buffer(5.0, join_style="mitre").bounds, (2, 2))
    hinge = layout.hinge_layer
    np.testing.assert_allclose(hinge.size, hi - lo + 2 * 10.0, atol=1e-9)
    np.testing.assert_allclose(hinge.offset, 10.0 - lo, atol=1e-9)
    (outline,) = [p for p in hinge.paths if p.layer == "HINGE_LAYER" and p.bulges is None]
    np.testing.assert_allclose(outline.points.min(axis=0), 10.0, atol=1e-9)
    np.testing.assert_allclose(outline.points.max(axis=0), np.array(hinge.size) - 10.0, atol=1e-9)


def test_sheet_outline_is_the_sheet_and_a_wrong_union_is_refused(monkeypatch):
    # a 3 x 4 Miura is a 3a x 4b parallelogram strip: the outline has the faces' total area, no holes
    from cutfiles.layout import sheet_outline

    cp = miura(3, 4, a=20, b=15, angle=60)
    outline = sheet_outline(cp)
    faces = sum(shapely.Polygon(cp.vertices_coords[f]).area for f in cp.faces_list)
    assert outline.geom_type == "Polygon" and not outline.interiors
    assert outline.area == pytest.approx(faces, rel=1e-9)  # snap rounding moves vertices by < 1e-9 mm
    # the overlay dropping a face (as GEOS's floating overlay can, silently) must not reach a cut line
    real = shapely.union_all
    monkeypatch.setattr(shapely, "union_all", lambda geoms, **kw: real(geoms[1:], **kw))
    with pytest.raises(InputError, match="faces overlap"):
        sheet_outline(cp)


def test_dxf_entities_changed_after_creation_are_written_as_changed(tmp_path):
    # the writer caches the text around each polyline's vertices: an attribute set later must show
    import ezdxf

    from cutfiles.layout import Path as CutPath, Sheet
    from cutfiles.writers import dxf_document

    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    sheet = Sheet("1", (50.0, 50.0), (CutPath("CUT_OUTER", square), CutPath("CUT_OUTER", square + 20)), (), 0.0)
    doc = dxf_document(sheet)
    first, second = [e for e in doc.modelspace() if e.dxftype() == "LWPOLYLINE"][:2]
    second.dxf.color = 3
    second.closed = False
    doc.saveas(tmp_path / "changed.dxf")
    back = [e for e in ezdxf.readfile(tmp_path / "changed.dxf").modelspace() if e.dxftype() == "LWPOLYLINE"]
    assert (back[0].dxf.color, back[0].closed) == (256, True)  # BYLAYER, as made
    assert (back[1].dxf.color, back[1].closed) == (3, False)
    np.testing.assert_array_equal(np.array(back[1].get_points("xy")), square + 20)


def test_registration_points_by_hand():
    # a 10 mm square shrunk by 2 mm is [2, 8]^2: its furthest vertices are a diagonal, 6 sqrt 2 apart;
    # two plies offset by 1 mm share [1, 10] x [0, 10], shrunk: [3, 8] x [2, 8]
    from cutfiles.marks import registration_points

    square = shapely.box(0, 0, 10, 10)
    got = registration_points([square], 2.0)
    assert {tuple(p) for p in np.round(got, 9)} in ({(2.0, 2.0), (8.0, 8.0)}, {(2.0, 8.0), (8.0, 2.0)})
    assert len(registration_points([square], 2.0, separation=8.4)) == 2
    assert len(registration_points([square], 2.0, separation=8.5)) == 0  # closer than asked: none
    shared = registration_points([square, shapely.box(1, 0, 11, 10)], 2.0)
    assert shared[:, 0].min() == pytest.approx(3.0) and shared[:, 0].max() == pytest.approx(8.0)


def test_panel_registration_two_shared_holes_then_one_then_none():
    # equilateral triangles of inradius r: holes keep 3/2 + 1 mm (radius + edge gap, no kerf) from
    # the edges, so the shrunk triangle has inradius r - 2.5 and side 2 sqrt 3 (r - 2.5); two holes
    # (at its corners) need a side of 3 + 1 mm: r >= 2.5 + 4 / (2 sqrt 3) = 3.655 mm
    from cutfiles.layout import MarkOptions, panel_registration
    from cutfiles.parts import Part

    def triangle(r, shift=0.0):
        angles = np.radians([90.0, 210.0, 330.0])
        return np.column_stack([2 * r * np.cos(angles) + shift, 2 * r * np.sin(angles)])

    options = MarkOptions(label_height=0.0)
    for r, count in ((3.8, 2), (3.5, 1), (2.4, 0)):
        plies = [Part(f"P0{k}", triangle(r, 0.01 * k), ply=ply, panel=0) for k, ply in enumerate(("top", "bottom"))]
        points = panel_registration(plies, options, kerf=0.0)
        assert len(points) == count, (r, points)
        for p in plies:  # every hole clears both plies' edges by radius + gap
            assert all(p.polygon.exterior.distance(shapely.Point(c)) >= 2.5 - 1e-9 for c in points)
        if count == 2:
            assert np.linalg.norm(points[1] - points[0]) >= 4.0 - 1e-9
        if count == 1:  # a corner of the shrunk common region, off the centre where the id goes
            assert np.hypot(*(points[0] - [0.005, 0.0])) > 1.0


def test_a_small_part_keeps_its_id_before_its_hinge_labels():
    # an equilateral triangle of inradius 4.5 mm with three hinge edges: the first label takes the
    # room the id needs, so the id goes first; the part is named, the labels left out are noted
    import cutfiles.layout as lay
    from cutfiles.parts import Part

    a = np.radians([90.0, 210.0, 330.0])
    part = Part("P123T", np.column_stack([9.0 * np.cos(a), 9.0 * np.sin(a)]),
                hinge_edges=(("P124T", "M"), ("P125T", "V"), ("P126T", "M")), ply="top", panel=0)
    options = lay.MarkOptions()
    item = lay.part_item(part, kerf=0.0, registration=np.zeros((0, 2)), options=options)
    outline, holes, hinges = part.cut_frame()
    region = shapely.Polygon(outline, holes).buffer(-options.edge_gap, join_style="mitre")
    labels, rest, _ = lay._hinge_labels(part, outline, hinges, region, options)
    assert labels and lay._id_mark(part, shapely.Polygon(outline), rest, options, 0.0) is None  # labels first: no id
    notes: list[str] = []
    paths = lay.part_marks(item, options, 0.0, notes)
    engraved = [p for p in paths if p.layer == "ENGRAVE"]
    assert engraved and not any("its id" in n for n in notes)
    assert any("no room for the hinge label" in n for n in notes)
    ids = shapely.union_all([shapely.Polygon(p.points) for p in engraved]).buffer(options.edge_gap * 0.99)
    assert not any(ids.intersects(shapely.Polygon(p.points)) for p in paths if p.layer == "LABEL")

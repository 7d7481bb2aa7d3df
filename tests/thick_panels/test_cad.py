"""fabkit inside the modeller: ThickOrigami in BuildPart, its plies, the crease sketch, the CadQuery
plugin and assembly with their exporters, and the viewer hooks."""

from __future__ import annotations

import base64
import io
import json
import struct
import subprocess
import sys
import types

import numpy as np
import pytest
from build123d import Align, Box, BuildPart, Compound, Locations, Mode

from fabkit.errors import InfeasibleThickness, InputError, InvalidPattern
from fabkit.model import CreasePattern
from fabkit.patterns import miura
from fabkit.rigid import fold
from thick_panels import build_panels
from thick_panels.brep import BOTTOM_RGB, TOP_RGB
from thick_panels.cad import CreaseSketch, ThickOrigami, crease_sketch, show
from thick_panels.motions import hinge_motion, hinge_pattern
from thick_panels.plies import placed_vertices

MIURA = ("miura", {"rows": 2, "cols": 2, "a": 30.0, "b": 25.0, "angle": 60.0})
T = 3.0


@pytest.fixture(scope="module")
def reference():
    """The plies of the 2 x 2 Miura-ori at 70 %, built the long way (fold, then build_panels)."""
    cp = miura(rows=2, cols=2, a=30.0, b=25.0, angle=60.0)
    motion = fold(cp, percent=70.0, frames=20, rigid_facets=True)
    return cp, motion, build_panels(cp, T, style="two-ply", fold_range=motion)


@pytest.fixture(scope="module")
def thick():
    return ThickOrigami(MIURA, thickness=T, percent=70.0)


def xyz(v) -> tuple[float, float, float]:
    return (v.X, v.Y, v.Z)


def extents(bb) -> np.ndarray:
    return np.array([bb.size.X, bb.size.Y, bb.size.Z])


# ------------------------------------------------------------ closed forms
@pytest.mark.parametrize("style", ["two-ply", "tapered"])
def test_single_hinge_volumes_by_closed_form(style):
    """Two 40 x 60 panels, a valley folded to 120 deg: the top plies are trimmed at the crease by
    w = d tan(rho/2) (d the depth): vertical cut at w(t) for two-ply, a bevel for tapered."""
    rho = np.radians(120.0)
    motion = hinge_motion(hinge_pattern(40.0, 40.0, 60.0, "V"), np.linspace(0.0, rho, 5))
    part = ThickOrigami(motion, thickness=T, style=style)
    k = np.tan(rho / 2)
    top = 60.0 * (40.0 * T - (T * T * k if style == "two-ply" else T * T * k / 2))
    bottom = 40.0 * 60.0 * T  # the mountain side does not close: no trim
    expected = [top, bottom, top, bottom] if style == "two-ply" else [top, top]
    np.testing.assert_allclose([s.volume for s in part.plies], expected, rtol=1e-9)
    assert part.volume == pytest.approx(sum(expected), rel=1e-9)
    assert part.percent == pytest.approx(100 * 120 / 180)


# ------------------------------------------------------------ build123d part
def test_standalone_part_is_the_plies(thick, reference):
    cp, motion, ps = reference
    assert thick.volume == pytest.approx(ps.volumes().sum(), rel=1e-9)
    plies = thick.plies
    assert len(plies) == len(ps.plies) == 8
    assert [p.label for p in plies] == [p.label for p in ps.plies]
    np.testing.assert_allclose([p.volume for p in plies], ps.volumes(), rtol=1e-9)
    for solid, ply in zip(plies, ps.plies):
        want = TOP_RGB if ply.side.value == "top" else BOTTOM_RGB
        np.testing.assert_allclose(tuple(solid.color)[:3], want, atol=1e-6)
        assert solid.is_valid
    # placed in the folded state: the box of the plies' mesh vertices moved by their panels' transforms
    points = np.concatenate(placed_vertices(ps, motion.final))
    bb = thick.bounding_box()
    np.testing.assert_allclose(xyz(bb.min), points.min(axis=0), atol=1e-6)
    np.testing.assert_allclose(xyz(bb.max), points.max(axis=0), atol=1e-6)
    assert bb.size.Z > 10 * T  # folded, not flat


def test_compound_is_a_labelled_assembly(thick, reference):
    ps = reference[2]
    comp = thick.compound()
    assert isinstance(comp, Compound) and comp.label == "thick origami"
    assert [c.label for c in comp.children] == [p.label for p in ps.plies]
    assert len(comp.solids()) == len(ps.plies)
    assert comp.volume == pytest.approx(ps.volumes().sum(), rel=1e-9)
    colours = {tuple(np.round(tuple(c.color)[:3], 4)) for c in comp.children}
    assert colours == {tuple(np.round(TOP_RGB, 4)), tuple(np.round(BOTTOM_RGB, 4))}


def test_buildpart_add_with_align(thick, reference):
    ps = reference[2]
    plate = (200.0, 200.0, 10.0)
    with BuildPart() as vault:
        Box(*plate, align=(Align.CENTER, Align.CENTER, Align.MAX))
        part = ThickOrigami(MIURA, thickness=T, percent=70.0, align=(Align.CENTER, Align.CENTER, Align.MIN))
    bb = part.bounding_box()
    np.testing.assert_allclose([bb.center().X, bb.center().Y, bb.min.Z], 0.0, atol=1e-9)
    np.testing.assert_allclose(extents(bb), extents(thick.bounding_box()), rtol=1e-12)
    # the plies stand on the plate and do not overlap it: volumes add
    assert vault.part.volume == pytest.approx(np.prod(plate) + ps.volumes().sum(), rel=1e-9)
    assert [p.label for p in part.plies] == [p.label for p in ps.plies]


def test_buildpart_subtract_rotation_and_locations(thick, reference):
    ps = reference[2]
    block = (300.0, 300.0, 300.0)
    with BuildPart() as mould:
        Box(*block)
        cut = ThickOrigami(
            MIURA, thickness=T, percent=70.0, align=Align.CENTER, rotation=(0, 0, 90), mode=Mode.SUBTRACT
        )
    assert mould.part.volume == pytest.approx(np.prod(block) - ps.volumes().sum(), rel=1e-9)
    size, turned = extents(thick.bounding_box()), extents(cut.bounding_box())
    np.testing.assert_allclose(turned, size[[1, 0, 2]], rtol=1e-9)  # a quarter turn about z swaps x and y
    np.testing.assert_allclose(xyz(cut.bounding_box().center()), 0.0, atol=1e-9)
    with BuildPart() as row:
        with Locations((0, 0, 0), (500, 0, 0)):
            two = ThickOrigami(MIURA, thickness=T, percent=70.0, align=Align.MIN)
    assert row.part.volume == pytest.approx(2 * ps.volumes().sum(), rel=1e-9)
    labels = [p.label for p in two.plies]
    assert len(labels) == 16 and labels[0] == "P000-top@0" and labels[-1] == "P003-bottom@1"
    assert two.bounding_box().size.X == pytest.approx(500 + extents(thick.bounding_box())[0], rel=1e-9)


def test_private_mode_does_not_touch_the_part(reference):
    with BuildPart() as bp:
        Box(10, 10, 10)
        ThickOrigami(MIURA, thickness=T, percent=70.0, mode=Mode.PRIVATE)
    assert bp.part.volume == pytest.approx(1000.0)


def test_with_changes_rebuilds(thick, reference):
    cp = reference[0]
    half = thick.with_changes(percent=50.0)
    assert half is not thick and thick.percent == pytest.approx(70.0) and half.percent == pytest.approx(50.0)
    motion = fold(cp, percent=50.0, frames=20, rigid_facets=True)
    expected = build_panels(cp, T, fold_range=motion).volumes().sum()
    assert half.volume == pytest.approx(expected, rel=1e-9)
    assert half.volume > thick.volume  # folded less, trimmed less
    thicker = thick.with_changes(thickness=2 * T, style="tapered")
    assert len(thicker.plies) == 4 and thicker.thickness == 2 * T
    with pytest.raises(InputError, match="no argument colour"):
        thick.with_changes(colour="red")


def test_pattern_like_forms(tmp_path, thick, reference):
    from fabkit.io import write

    cp, motion, ps = reference
    path = tmp_path / "miura 2x2.fold"
    write(path, cp)
    for form in (cp, path, str(path)):
        assert ThickOrigami(form, thickness=T, percent=70.0).volume == pytest.approx(thick.volume, rel=1e-9)
    assert ThickOrigami(motion, thickness=T).volume == pytest.approx(ps.volumes().sum(), rel=1e-9)
    state = ThickOrigami(motion.final, thickness=T)  # one state: trimmed for that state only
    assert state.volume == pytest.approx(ps.volumes().sum(), rel=1e-9)  # a monotone motion: the same
    with pytest.raises(InputError, match="already at its percent"):
        ThickOrigami(motion.final, thickness=T, percent=50.0)
    with pytest.raises(InputError, match="unknown pattern generator 'miuro'; use one of miura"):
        ThickOrigami(("miuro", {}), thickness=T)
    with pytest.raises(InputError, match="pattern 'miura'.*colums"):
        ThickOrigami(("miura", {"colums": 2}), thickness=T)
    with pytest.raises(InputError, match=r"percent must be in \(0, 100\]"):
        ThickOrigami(MIURA, thickness=T, percent=0.0)
    with pytest.raises(InputError, match="neither a generator"):
        ThickOrigami("vault", thickness=T)
    with pytest.raises(InputError, match="cannot make a pattern of a int"):
        ThickOrigami(3, thickness=T)
    with pytest.raises(InputError, match="thickness must be a positive"):
        ThickOrigami(MIURA, thickness=-1.0)


def test_folded_file_gives_its_motion(tmp_path, reference):
    from fabkit.io import write

    motion, ps = reference[1], reference[2]
    path = tmp_path / "folded.fold"
    write(path, motion)
    part = ThickOrigami(path, thickness=T)  # a folded FOLD: its motion, trimmed over all its states
    assert part.percent == pytest.approx(70.0)
    np.testing.assert_allclose([s.volume for s in part.plies], ps.volumes(), rtol=1e-9)
    half = ThickOrigami(path, thickness=T, percent=35.0)  # cut at the first state at or past 35 %
    assert 35.0 <= half.percent < 70.0 and half.volume > part.volume


def test_bent_panels_are_refused():
    """A state whose panel is 1 mm out of plane cannot be built from rigid plies (0.1 mm allowed)."""
    cp = hinge_pattern(40.0, 40.0, 60.0, "V")
    motion = hinge_motion(cp, [0.0, 0.5, 1.0])
    coords = np.array(motion.vertices_coords)
    coords[-1, 3, 2] += 1.0  # a corner of the right panel lifted: the panel bends
    bent = type(motion)(cp, coords, motion.edges_foldAngle, motion.percents)
    with pytest.raises(InvalidPattern, match=r"panel P00\d is .* mm from its best rigid placement"):
        ThickOrigami(bent, thickness=T)


def test_too_thick_is_refused_with_the_thickness_that_works():
    with pytest.raises(InfeasibleThickness, match="largest thickness that works") as err:
        ThickOrigami(MIURA, thickness=40.0, percent=90.0)
    assert 0 < err.value.max_thickness < 40.0
    ok = ThickOrigami(MIURA, thickness=1.0, percent=90.0)
    assert all(s.is_valid for s in ok.plies) and len(ok.plies) == 8


# ------------------------------------------------------------ crease sketch
def test_crease_sketch_of_a_miura(reference):
    cp = reference[0]
    sketch = crease_sketch(MIURA)
    assert isinstance(sketch, CreaseSketch)
    # closed form: rows x cols parallelograms of sides a, b and angle 60 deg
    assert sketch.face.area == pytest.approx(2 * 2 * 30.0 * 25.0 * np.sin(np.radians(60.0)), rel=1e-12)
    assert len(sketch.face.inner_wires()) == 0
    creases = cp.edges_assignment != "B"
    assert len(sketch.creases) == creases.sum() == 4  # 2 x 2: the four interior crease segments
    expected = [f"E{i:03d}-{cp.edges_assignment[i]}" for i in np.flatnonzero(creases)]
    assert [e.label for e in sketch.creases] == expected
    assert len(sketch.of("M")) == (cp.edges_assignment == "M").sum()
    assert len(sketch.of("V")) == (cp.edges_assignment == "V").sum()
    lengths = np.linalg.norm(np.diff(cp.vertices_coords[cp.edges_vertices[creases]], axis=1)[:, 0], axis=1)
    np.testing.assert_allclose([e.length for e in sketch.creases], lengths, rtol=1e-12)
    for edge, i in zip(sketch.creases, sketch.edge_ids):  # each edge lies on its crease, at z = 0
        a, b = cp.vertices_coords[cp.edges_vertices[i]]
        np.testing.assert_allclose(xyz(edge.position_at(0)), (*a, 0.0), atol=1e-9)
        np.testing.assert_allclose(xyz(edge.position_at(1)), (*b, 0.0), atol=1e-9)
    comp = sketch.compound()
    assert len(comp.children) == 5 and comp.children[0].label == "sheet"


def test_crease_sketch_keeps_holes():
    """A 30 x 30 frame around a 10 x 10 hole, cut into four trapezoids by valley creases."""
    outer = [(0, 0), (30, 0), (30, 30), (0, 30)]
    inner = [(10, 10), (20, 10), (20, 20), (10, 20)]
    v = outer + inner
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
    faces = [[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    cp = CreasePattern(v, edges, ["B"] * 8 + ["V"] * 4, None, faces)
    sketch = crease_sketch(cp)
    assert sketch.face.area == pytest.approx(900.0 - 100.0, rel=1e-12)
    assert len(sketch.face.inner_wires()) == 1
    assert sketch.face.inner_wires()[0].length == pytest.approx(40.0)
    assert [e.label for e in sketch.creases] == ["E008-V", "E009-V", "E010-V", "E011-V"]


def test_crease_sketch_refuses_separate_pieces():
    v = [(0, 0), (1, 0), (1, 1), (0, 1), (3, 0), (4, 0), (4, 1), (3, 1)]
    e = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4)]
    cp = CreasePattern(v, e, ["B"] * 8, None, [[0, 1, 2, 3], [4, 5, 6, 7]])
    with pytest.raises(InvalidPattern, match="2 separate pieces"):
        crease_sketch(cp)


# ------------------------------------------------------------ cadquery
cq = pytest.importorskip("cadquery")


@pytest.fixture(scope="module")
def plugin():
    import thick_panels.cadquery  # noqa: F401  registers Workplane.thickOrigami

    return cq.Workplane("XY").thickOrigami(MIURA, thickness=T, percent=70.0)


def test_workplane_plugin_gives_the_same_solids(plugin, thick):
    solids = plugin.vals()
    assert len(solids) == 8 and all(isinstance(s, cq.Solid) for s in solids)
    np.testing.assert_allclose([s.Volume() for s in solids], [p.volume for p in thick.plies], rtol=1e-9)
    bb, ref = plugin.val().BoundingBox(), thick.plies[0].bounding_box()
    np.testing.assert_allclose(
        [bb.xmin, bb.ymin, bb.zmin, bb.xmax], [ref.min.X, ref.min.Y, ref.min.Z, ref.max.X], atol=1e-9
    )


def test_workplane_plugin_places_on_the_plane_and_points(plugin, thick):
    moved = cq.Workplane("XY", origin=(0, 0, 50)).pushPoints([(0, 0), (300, 0)]).thickOrigami(
        MIURA, thickness=T, percent=70.0
    )
    assert len(moved.vals()) == 16
    ref = thick.bounding_box()
    bb = cq.Compound.makeCompound(moved.vals()).BoundingBox()
    expected = [ref.min.X, ref.min.Z + 50, ref.max.X + 300]
    np.testing.assert_allclose([bb.xmin, bb.zmin, bb.xmax], expected, atol=1e-9)
    # on the plate's top face, raised so that the lowest ply stands on it: volumes add
    plate_top = cq.Workplane().box(400, 400, 10, centered=(True, True, False)).faces(">Z")
    fused = plate_top.workplane(offset=-ref.min.Z)
    fused = fused.thickOrigami(MIURA, thickness=T, percent=70.0, combine=True)
    plate = 400 * 400 * 10
    assert fused.val().Volume() == pytest.approx(plate + thick.volume, rel=1e-9)


def module_level_imports(path) -> list[str]:
    """Modules imported when ``path`` is imported: top-level statements (and ``try`` blocks), not
    functions and not ``if TYPE_CHECKING:`` blocks."""
    import ast

    names = []
    stack = list(ast.parse(open(path).read()).body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names.append(node.module or "")
        elif isinstance(node, ast.Try):
            stack += node.body + [s for h in node.handlers for s in h.body]
        elif isinstance(node, ast.If) and getattr(node.test, "id", "") != "TYPE_CHECKING":
            stack += node.body + node.orelse
    return names


def test_fabkit_faces_keep_the_import_arrow():
    """fabkit.cad and fabkit.cadquery import nothing of thick_panels until used (fabkit <- thick_panels)."""
    from pathlib import Path

    import fabkit

    code = "import sys, fabkit.cad; print('thick_panels' in sys.modules, 'build123d' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    for name in ("cad.py", "cadquery.py"):
        modules = module_level_imports(Path(fabkit.__file__).parent / name)
        assert modules and not [m for m in modules if m.startswith("thick_panels")], (name, modules)
    plugin_module = Path(__file__).parents[2] / "thick_panels" / "cadquery.py"
    assert "thick_panels.cad" in module_level_imports(plugin_module)  # the real plugin: in thick_panels


def test_fabkit_cad_names_are_thick_panels_cad():
    import fabkit.cad
    import thick_panels.cad

    assert fabkit.cad.ThickOrigami is ThickOrigami and fabkit.cad.crease_sketch is crease_sketch
    assert set(fabkit.cad.__all__) <= set(thick_panels.cad.__all__) and "ThickOrigami" in dir(fabkit.cad)
    with pytest.raises(AttributeError, match="no attribute 'Vault'"):
        fabkit.cad.Vault  # noqa: B018


def test_fabkit_cadquery_plugin_stub(monkeypatch, thick):
    import importlib

    import fabkit.cadquery

    monkeypatch.delattr(cq.Workplane, "thickOrigami")
    importlib.reload(fabkit.cadquery)  # registers its stub when nothing is registered
    assert cq.Workplane.thickOrigami is fabkit.cadquery.thick_origami
    wp = cq.Workplane().thickOrigami(MIURA, thickness=T, percent=70.0)
    np.testing.assert_allclose([s.Volume() for s in wp.vals()], [p.volume for p in thick.plies], rtol=1e-9)
    assert fabkit.cadquery.thick_origami_assembly.__module__ == "thick_panels.cadquery"


def test_assembly_names_colours_and_step_round_trip(tmp_path, thick, reference):
    from thick_panels.cadquery import thick_origami_assembly

    ps = reference[2]
    assy = thick_origami_assembly(MIURA, thickness=T, percent=70.0)
    assert [c.name for c in assy.children] == [p.label for p in ps.plies]
    for child, ply in zip(assy.children, ps.plies):
        want = TOP_RGB if ply.side.value == "top" else BOTTOM_RGB
        np.testing.assert_allclose(child.color.toTuple()[:3], want, atol=1e-6)
    step = tmp_path / "vault.step"
    assy.export(str(step))
    back = cq.Assembly.importStep(str(step))
    assert [c.name for c in back.children] == [p.label for p in ps.plies]
    volumes = [s.Volume() for s in back.toCompound().Solids()]
    np.testing.assert_allclose(sorted(volumes), sorted(ps.volumes()), rtol=1e-6)
    # the plugin's Workplane through cadquery.exporters too
    wp_step = tmp_path / "plies.step"
    cq.exporters.export(cq.Workplane().thickOrigami(MIURA, thickness=T, percent=70.0), str(wp_step))
    solids = cq.importers.importStep(str(wp_step)).vals()
    assert sum(s.Volume() for s in solids) == pytest.approx(ps.volumes().sum(), rel=1e-6)


def stl_volume(path) -> float:
    """Volume of a binary STL by the divergence theorem (sum of signed tetrahedra)."""
    data = open(path, "rb").read()
    (n,) = struct.unpack_from("<I", data, 80)
    rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    tris = np.frombuffer(data, rec, count=n, offset=84)["v"].astype(np.float64)
    assert len(data) == 84 + 50 * n
    return float(np.einsum("ti,ti->t", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0)


def glb_volumes(path) -> dict[str, float]:
    """Volume of each named mesh of a binary glTF (positions and indices from its BIN chunk)."""
    data = open(path, "rb").read()
    magic, _, _ = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF"
    json_len, _ = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20 : 20 + json_len])
    bin_len, _ = struct.unpack_from("<II", data, 20 + json_len)
    blob = data[28 + json_len : 28 + json_len + bin_len]
    dtypes = {5126: "<f4", 5125: "<u4", 5123: "<u2"}
    widths = {"VEC3": 3, "SCALAR": 1}

    def accessor(i):
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        arr = np.frombuffer(blob, dtypes[acc["componentType"]], acc["count"] * widths[acc["type"]], start)
        return arr.reshape(acc["count"], widths[acc["type"]]).astype(np.float64)

    out = {}
    for mesh in doc["meshes"]:
        vol = 0.0
        for prim in mesh["primitives"]:
            assert prim.get("mode", 4) == 4  # triangles
            p = accessor(prim["attributes"]["POSITION"])
            t = p[accessor(prim["indices"]).astype(np.int64).reshape(-1, 3)]
            vol += np.einsum("ti,ti->t", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0
        out[mesh["name"]] = vol
    return out


def test_assembly_stl_and_gltf_round_trip(tmp_path, reference):
    from thick_panels.cadquery import thick_origami_assembly

    ps = reference[2]
    assy = thick_origami_assembly(MIURA, thickness=T, percent=70.0)
    assy.export(str(tmp_path / "vault.stl"))
    assert stl_volume(tmp_path / "vault.stl") == pytest.approx(ps.volumes().sum(), rel=1e-6)
    assy.export(str(tmp_path / "vault.glb"))
    meshes = glb_volumes(tmp_path / "vault.glb")
    assert sorted(meshes) == sorted(p.label for p in ps.plies)
    np.testing.assert_allclose([meshes[p.label] for p in ps.plies], ps.volumes(), rtol=1e-6)
    assy.export(str(tmp_path / "vault.gltf"))  # the text form: a .gltf beside its .bin
    doc = json.loads((tmp_path / "vault.gltf").read_text())
    assert sorted(m["name"] for m in doc["meshes"]) == sorted(p.label for p in ps.plies)


# ------------------------------------------------------------ viewers
def test_show_without_ocp_vscode_names_the_extra(monkeypatch, thick):
    monkeypatch.setitem(sys.modules, "ocp_vscode", None)  # import fails as if not installed
    with pytest.raises(ImportError, match=r"pip install 'fabkit\[viewer\]'"):
        show(thick)


def test_show_hands_labelled_assemblies_to_ocp_vscode(monkeypatch, thick):
    seen = {}
    fake = types.ModuleType("ocp_vscode")
    fake.show = lambda *objs, **kw: seen.update(objs=objs, kw=kw) or "shown"
    monkeypatch.setitem(sys.modules, "ocp_vscode", fake)
    other = Box(1, 1, 1)
    assert show(thick, crease_sketch(MIURA), other, names=["a", "b", "c"]) == "shown"
    plies, sheet, passed = seen["objs"]
    assert [c.label for c in plies.children] == [p.label for p in thick.plies]
    assert sheet.children[0].label == "sheet" and passed is other
    assert seen["kw"] == {"names": ["a", "b", "c"]}


def test_repr_html_is_a_picture(thick):
    from PIL import Image

    html = thick._repr_html_()
    assert html.startswith("<figure") and "8 plies" in html and "70% folded" in html
    src = html.split('src="data:image/png;base64,')[1].split('"')[0]
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(src))).convert("RGB"), dtype=float)
    assert image.shape[1] == 480
    # not blank: the plies' two colours cover a good part of the picture
    top = np.abs(image / 255 - np.array(TOP_RGB)).max(axis=2) < 0.35
    assert 0.05 < top.mean() < 0.95 and image.std() > 10


def test_repr_names_what_it_is(thick):
    assert repr(thick) == "ThickOrigami(4 panels, 8 plies, two-ply, t=3 mm, hinge=0 mm, 70%)"

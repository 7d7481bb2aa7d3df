"""Origamizer folded state: isometric pieces, vertex tucks closed by bends, tucks behind, panels.

Checked against first principles: side lengths of every sheet piece flat vs folded, the
surface's own vertices, the closed-form depth of the flat grid's tucks, the cube's own
half-spaces, Kawasaki at the bend vertices, the surface's dihedral angles.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from fabkit import checks
from fabkit.origamizer import shapes
from fabkit.origamizer.command import origamize
from fabkit.origamizer.crease_pattern import surface_fold_angles
from fabkit.origamizer.folded import fold_sheet, penetrations, surface_panels
from tests.fabkit.test_origamizer import MESHES, _cli


@pytest.fixture(scope="module")
def folds():
    out = {}
    for name, surface in (("grid", shapes.grid(2)), ("qbert", shapes.qbert()), ("cube_corner", shapes.cube_corner())):
        res = origamize(surface)
        out[name] = (res, fold_sheet(res.surface, res.layout, res.sheet))
    return out


def _side_errors(cp, pos):
    """Largest relative side-length change (F,) of every sheet piece, flat vs folded."""
    flat = cp.vertices_coords
    out = []
    for face in cp.faces_list:
        a, b = np.asarray(face), np.roll(face, -1)
        L = np.linalg.norm(flat[b] - flat[a], axis=1)
        out.append(float((np.abs(np.linalg.norm(pos[b] - pos[a], axis=1) - L) / L).max()))
    return np.asarray(out)


def _triangle_areas_3d(cp, pos):
    return np.array([0.5 * np.linalg.norm(np.cross(pos[f[1]] - pos[f[0]], pos[f[2]] - pos[f[0]]))
                     for f in cp.faces_list if len(f) == 3])


@pytest.mark.parametrize("name", ["grid", "qbert"])
def test_every_piece_isometric(folds, name):
    res, fs = folds[name]
    cp, pos = fs.sheet.cp, fs.state.vertices_coords
    # face copies sit on their surface faces
    for f, copy in enumerate(fs.sheet.face_copies):
        assert np.abs(pos[copy] - res.surface.vertices[list(res.surface.faces[f])]).max() < 1e-12
    # every piece (triangles and the edge tucks' quads) keeps its side lengths
    assert _side_errors(cp, pos).max() < 1e-9
    # ... and quads stay planar (a quad's sides alone would let it bend)
    for face in cp.faces_list:
        if len(face) == 4:
            p = pos[face]
            assert abs(np.linalg.det(p[1:] - p[0])) < 1e-12
    assert fs.report["piece_strain"] < 1e-9
    assert fs.report["inexact_vertex_molecules"] == {"fallback": [], "no_closure": []}
    assert fs.report["penetrating_segments"] == 0 and fs.report["tuck_points_in_front"] == 0


def test_flat_grid_tucks_hang_straight_down(folds):
    """2x2 grid: theta = 0, the edge tucks fold straight down to w/2, and the square molecule's one
    ridge node sits at 45 degrees from its corners' point, at depth r cos 45 = (w / sqrt 2) / sqrt 2 = w/2."""
    res, fs = folds["grid"]
    w = float(res.layout.w[: len(res.layout.rings.interior_edges)].max())
    pos = fs.state.vertices_coords
    tuck = fs.sheet.vertex_role != "corner"
    assert np.allclose(pos[~tuck][:, 2], 0.0)
    assert pos[tuck][:, 2].min() == pytest.approx(-w / 2, abs=1e-9)
    assert fs.report["tuck_depth"] == pytest.approx(w / 2, abs=1e-9)
    assert fs.report["bent_tuck_ends"] == 0 and fs.report["tuck_crossings"] == 0
    assert fs.sheet.cp.num_vertices == res.sheet.cp.num_vertices


def test_qbert_vertex_tuck_closes_with_bends(folds):
    """Q*bert: no ridge tree closes with the tuck ends in their proxies; bending each tuck end
    along a crease pair (corner to a point of the axis) does, and every bend vertex meets Kawasaki."""
    res, fs = folds["qbert"]
    sheet = fs.sheet
    n0 = res.sheet.cp.num_vertices
    bends = np.flatnonzero(sheet.vertex_role == "bend")
    assert fs.report["bent_tuck_ends"] == len(bends) == 6
    assert (bends >= n0).all()
    # the old sheet's vertices keep their places; the paper is the same paper
    assert np.array_equal(sheet.cp.vertices_coords[:n0], res.sheet.cp.vertices_coords)
    assert sheet.cp.faces_area.sum() == pytest.approx(res.sheet.cp.faces_area.sum(), rel=1e-12)
    kaw = checks.kawasaki(sheet.cp)
    assert not set(bends.tolist()) & {int(v) for v in kaw.failing}
    # each bend vertex: two axis pieces (V, flat) and two bend creases folding by opposite angles
    ev = sheet.cp.edges_vertices
    for b in bends:
        at = np.flatnonzero((ev == b).any(axis=1))
        tags = sorted(sheet.tags[at])
        assert tags == ["axis", "axis", "bend", "bend"]
        bend_angles = sheet.cp.edges_foldAngle[at[sheet.tags[at] == "bend"]]
        assert bend_angles.sum() == pytest.approx(0.0, abs=1e-9) and abs(bend_angles[0]) > 1e-6
    # the folded state is the crease pattern's 100% state
    assert np.allclose(fs.state.edges_foldAngle, sheet.cp.edges_foldAngle, atol=1e-9)


def test_cube_corner_tuck_ends_lean_out(folds):
    """Cube corner: sum theta = pi/2 narrows the three tucks toward the corner, theta(i, j) = pi/6 each;
    a tuck end then leaves the corner at 90 + 15 degrees from its edge, outward: every proxy (a
    rotation about the edge) keeps it outside the cube. Reported, with the molecule as not closable."""
    res, fs = folds["cube_corner"]
    pos = fs.state.vertices_coords
    corner = int(np.argmin(np.linalg.norm(res.surface.vertices - 1.0, axis=1)))
    axis_pts = np.flatnonzero((fs.sheet.vertex_role == "axis") & (fs.sheet.vertex_anchor == corner))
    assert len(axis_pts) == 3
    outside = (pos[axis_pts] > 1.0 + 1e-9).any(axis=1)  # outside the unit cube = in front of a face
    assert outside.all()
    assert fs.report["tuck_points_in_front"] >= 3
    assert fs.report["inexact_vertex_molecules"]["no_closure"] == [corner]
    assert fs.report["penetrating_segments"] == 0


def test_penetration_check_finds_a_tuck_through_a_face(folds):
    res, fs = folds["grid"]
    pos = fs.state.vertices_coords.copy()
    _, normals = surface_fold_angles(res.surface, res.surface.halfedges())
    inner = np.flatnonzero(fs.sheet.vertex_role == "vertex")
    pos[inner[0]] = res.surface.vertices[fs.sheet.vertex_anchor[inner[0]]] + [0.2, 0.3, 0.15]
    rep = penetrations(res.surface, fs.sheet, pos, normals)
    assert rep["tuck_points_in_front"] >= 1
    assert rep["penetrating_segments"] >= 1


def test_surface_panels_dihedrals(folds):
    """The panels of an origamized fold: its 6 faces, each side on a surface edge a one-face crease
    folding by the surface's dihedral there (Q*bert: +-90 degrees), the boundary sides B."""
    res, fs = folds["qbert"]
    from fabkit.model import Motion
    from fabkit.origamizer.folded import tuck_metadata

    state = tuck_metadata(fs.state, fs.report)
    motion = Motion(state.crease_pattern, state.vertices_coords[None], state.edges_foldAngle[None], np.array([100.0]))
    sub, info = surface_panels(motion)
    assert info["surface_faces"] == 6 and sub.crease_pattern.num_faces == 6
    assert info["tuck_depth"] == pytest.approx(fs.report["tuck_depth"])
    cp = sub.crease_pattern
    crease = cp.edges_assignment != "B"
    assert crease.sum() == 12  # 6 interior surface edges, seen from both faces
    assert np.allclose(np.abs(sub.edges_foldAngle[0][crease]), np.pi / 2, atol=1e-9)
    # the sign is the surface's own: valley where the surface folds toward its front
    rho, _ = surface_fold_angles(res.surface, res.surface.halfedges())
    assert sorted(np.round(sub.edges_foldAngle[0][crease], 9)) == sorted(np.round(np.repeat(rho[rho != 0], 2), 9))
    assert surface_panels(Motion(res.sheet.cp.__class__(np.zeros((3, 2)) + [[0, 0], [1, 0], [0, 1]],
                                                         np.array([[0, 1], [1, 2], [2, 0]])),
                                 np.zeros((1, 3, 3)), np.zeros((1, 3)), np.array([100.0]))) is None


def test_cli_folded_goes_on_to_panels(tmp_path, capsys):
    pytest.importorskip("build123d")
    cp_out, folded, png = tmp_path / "q.fold", tmp_path / "qf.fold", tmp_path / "q.png"
    code, out, err = _cli(["origamize", str(MESHES / "qbert.obj"), "-o", str(cp_out), "--folded", str(folded),
                           "--png", str(png)], capsys)
    assert code == 0, err
    assert "vertex tucks 1 of 1 isometric" in out and "tuck depth" in out
    assert (tmp_path / "q-folded.png").exists()
    data = json.loads(folded.read_text())
    flat = json.loads(cp_out.read_text())
    # the crease pattern written is the one that folds: the same vertices as the folded form
    assert len(flat["vertices_coords"]) == len(data["vertices_coords"])
    code, out, err = _cli(["panels", str(folded), "--thickness", "0.02", "--percent", "100",
                           "--step", str(tmp_path / "q.step"), "--style", "tapered"], capsys)
    assert code == 0, err
    assert "panels of its 6 surface faces" in out and "6 panels" in out
    assert (tmp_path / "q.step").exists()


@pytest.fixture(scope="module")
def mask_fold():
    from fabkit.origamizer import mesh

    res = origamize(mesh.read_mesh(MESHES / "mask128.obj"))
    return res, fold_sheet(res.surface, res.layout, res.sheet)


def test_mask_vertex_tucks_isometric_and_behind(mask_fold):
    """Mask (128 faces): nearly every vertex tuck folds isometrically (41 of 61 before the batched
    solve); what the report calls isometric is so piece by piece (side lengths flat vs folded), and
    what it calls inexact is exactly what is not. At the convex vertices the tuck points lie in
    every incident face's back half-space."""
    from fabkit.origamizer.crease_pattern import KIND_VERTEX

    res, fs = mask_fold
    rep = fs.report
    sheet, pos = fs.sheet, fs.state.vertices_coords
    bad = rep["inexact_vertex_molecules"]
    assert rep["vertex_molecules_folded"] == 61
    assert len(bad["no_closure"]) + len(bad["fallback"]) <= 4
    err = _side_errors(sheet.cp, pos)
    vertex_pieces = sheet.faces_kind == KIND_VERTEX
    strained = set(np.unique(sheet.faces_source[vertex_pieces & (err > 1e-9)]).tolist())
    assert strained == set(bad["no_closure"]) | set(bad["fallback"])
    # faces and edge tucks stay exact whatever the vertex tucks do
    assert err[~vertex_pieces].max() < 1e-9
    # behind: at a convex vertex the back is the intersection of the faces' back half-spaces, at a
    # concave one (every edge a valley) their union
    surface = res.surface
    x = surface.vertices
    he = surface.halfedges()
    rho, normals = surface_fold_angles(surface, he)
    convex = np.ones(surface.num_vertices, dtype=bool)
    concave = np.ones(surface.num_vertices, dtype=bool)
    for ends_ in (he.origin, he.target):
        np.logical_and.at(convex, ends_, rho[he.edge] <= 1e-12)  # mountain seen from the front
        np.logical_and.at(concave, ends_, rho[he.edge] >= -1e-12)
    faces_at = [[] for _ in range(surface.num_vertices)]
    for f, face in enumerate(surface.faces):
        for v in face:
            faces_at[v].append(f)
    checked = {"convex": 0, "concave": 0}
    tol = 1e-9 * float(np.ptp(x, axis=0).max())
    for p in np.flatnonzero(sheet.vertex_role != "corner"):
        v = int(sheet.vertex_anchor[p])
        if v in strained:
            continue
        ahead = normals[faces_at[v]] @ (pos[p] - x[v])
        if convex[v]:
            assert ahead.max() <= tol
            checked["convex"] += 1
        elif concave[v]:
            assert ahead.min() <= tol
            checked["concave"] += 1
    assert checked["convex"] >= 60 and checked["concave"] >= 8, checked
    assert rep["tuck_points_in_front"] == 0 and rep["penetrating_segments"] == 0


def test_mask_bend_vertices_meet_kawasaki(mask_fold):
    """Every bend vertex of the mask's sheet (two axis pieces, two bend creases) is flat-foldable:
    alternate angles about it sum to pi, and its two bend creases fold by opposite angles."""
    _, fs = mask_fold
    sheet = fs.sheet
    cp = sheet.cp
    bends = np.flatnonzero(sheet.vertex_role == "bend")
    assert len(bends) == fs.report["bent_tuck_ends"] > 0
    xy = cp.vertices_coords
    ev = cp.edges_vertices
    for b in bends:
        at = np.flatnonzero((ev == b).any(axis=1))
        other = np.where(ev[at, 0] == b, ev[at, 1], ev[at, 0])
        d = xy[other] - xy[b]
        ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
        sectors = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
        assert len(sectors) == 4
        assert sectors[0::2].sum() == pytest.approx(np.pi, abs=1e-9)
        bend_angles = cp.edges_foldAngle[at[sheet.tags[at] == "bend"]]
        assert bend_angles.sum() == pytest.approx(0.0, abs=1e-7)


def test_inexact_tucks_are_said_so(folds):
    """The cube corner's vertex tuck cannot close behind: the command's summary and the panels'
    note both say it is not isometric, and the folded form's metadata records where; tuck
    crossings are warned of too."""
    from fabkit.model import Motion
    from fabkit.origamizer.command import fold_summary
    from fabkit.origamizer.folded import FOLD_KEY, surface_panels_note, tuck_metadata

    res, fs = folds["cube_corner"]
    corner = fs.report["inexact_vertex_molecules"]["no_closure"]
    assert "NOT ISOMETRIC" in fold_summary(fs.report)
    state = tuck_metadata(fs.state, fs.report)
    record = state.crease_pattern.metadata[FOLD_KEY]
    assert record["isometric"] is False and record["inexact_vertex_molecules_at"] == corner
    motion = Motion(state.crease_pattern, state.vertices_coords[None], state.edges_foldAngle[None], np.array([100.0]))
    _, info = surface_panels(motion)
    note = surface_panels_note(info)
    assert "WARNING: 1 vertex tucks are not isometric" in note and "tuck penetrations" in note
    # an isometric fold carries no warning
    res_q, fs_q = folds["qbert"]
    state_q = tuck_metadata(fs_q.state, fs_q.report)
    assert state_q.crease_pattern.metadata[FOLD_KEY]["isometric"] is True
    motion_q = Motion(state_q.crease_pattern, state_q.vertices_coords[None], state_q.edges_foldAngle[None],
                      np.array([100.0]))
    note_q = surface_panels_note(surface_panels(motion_q)[1])
    assert "not isometric" not in note_q and "penetrations" not in note_q
    assert ("cross other tucks" in note_q) == (fs_q.report["tuck_crossings"] > 0)


def _brute_force_crossing_pairs(cp, kinds, pos):
    """Every (tuck segment, tuck triangle) pair with no sheet vertex in common whose segment passes
    strictly through the triangle: p0 + t (p1 - p0) = a + u (b - a) + v (c - a) solved as a 3x3
    system, 0 < t < 1, u, v > 0, u + v < 1 (1e-7 inside)."""
    from fabkit.origamizer.crease_pattern import KIND_FACE

    ef = cp.edges_faces
    seg_kind = np.where(ef >= 0, kinds[np.maximum(ef, 0)], -1)
    segs = cp.edges_vertices[(seg_kind != KIND_FACE).all(axis=1)]
    tris = [(f[0], f[k], f[k + 1]) for i, f in enumerate(cp.faces_list) if kinds[i] != KIND_FACE
            for k in range(1, len(f) - 1)]
    count = 0
    for s0, s1 in segs:
        for t in tris:
            if {s0, s1} & set(t):
                continue
            a, b, c = pos[list(t)]
            M = np.column_stack([pos[s1] - pos[s0], a - b, a - c])
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            tt, u, v = np.linalg.solve(M, a - pos[s0])
            count += bool(1e-7 < tt < 1 - 1e-7 and u > 1e-7 and v > 1e-7 and u + v < 1 - 1e-7)
    return count


def test_tuck_crossing_pairs_match_brute_force(folds):
    """The crossing check (KD-tree pre-filter, pairwise Moller-Trumbore) finds exactly the pairs a
    plain linear solve over all pairs finds, on the Q*bert fold and on one with a ridge node pushed
    through its neighbours; the kinds add up to the pairs."""
    res, fs = folds["qbert"]
    _, normals = surface_fold_angles(res.surface, res.surface.halfedges())
    cp = fs.sheet.cp
    pos = fs.state.vertices_coords
    rep = penetrations(res.surface, fs.sheet, pos, normals)
    assert sum(rep["tuck_crossing_pairs"].values()) == _brute_force_crossing_pairs(cp, fs.sheet.faces_kind, pos)
    moved = pos.copy()
    inner = np.flatnonzero(fs.sheet.vertex_role == "vertex")
    moved[inner[0]] = moved[inner[0]] + 0.4 * (moved[inner[-1]] - moved[inner[0]]) + [0.05, -0.03, 0.02]
    rep = penetrations(res.surface, fs.sheet, moved, normals)
    pairs = _brute_force_crossing_pairs(cp, fs.sheet.faces_kind, moved)
    assert pairs >= 1 and sum(rep["tuck_crossing_pairs"].values()) == pairs
    # the moved node stretches its pieces: its crossings are the inexact kind
    assert rep["tuck_crossing_pairs"]["inexact"] > 0


def test_untangle_finds_a_crossing_free_qbert_fold(folds):
    """Q*bert's default fold has a vertex-tuck page through an edge tuck; the untangling stage
    (more starts for the molecules whose exact fold behind crosses) finds one with no crossing
    at all, by the brute-force count, still isometric and behind."""
    res, _ = folds["qbert"]
    fs = fold_sheet(res.surface, res.layout, res.sheet, untangle=1)
    pos = fs.state.vertices_coords
    assert _brute_force_crossing_pairs(fs.sheet.cp, fs.sheet.faces_kind, pos) == 0
    assert fs.report["tuck_crossings"] == 0
    assert _side_errors(fs.sheet.cp, pos).max() < 1e-9
    assert fs.report["tuck_points_in_front"] == 0 and fs.report["penetrating_segments"] == 0

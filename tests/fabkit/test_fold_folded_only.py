"""FOLD files that hold only a folded form: unfolding, round trip, refusals (issue 10, item 4)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

from fabkit.errors import FileFormatError, InvalidPattern
from fabkit.io import fold
from fabkit.model import CreasePattern
from fabkit.unfold import unfold

DATA = Path(__file__).parent.parent / "data" / "fold"
SPEC = DATA / "spec"
EXAMPLES = sorted(p.name for p in SPEC.glob("*.fold"))
FOLDED_ONLY = ["box.fold", "box-with-schema.fold", "cube-folded.fold", "diagonal-folded.fold", "simple.fold", "squaretwist.fold"]


def cli(*args: str) -> int:
    """Exit status of ``fabkit ARGS`` run in-process."""
    from fabkit.cli import main

    with pytest.raises(SystemExit) as info:
        main([str(a) for a in args])
    return int(info.value.code or 0)


def pairwise(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None] - points[None], axis=-1)


# ------------------------------------------------------------ FOLD spec examples
def test_all_nine_spec_examples_are_here():
    assert len(EXAMPLES) == 9 and set(FOLDED_ONLY) <= set(EXAMPLES)


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_spec_example_reads_converts_checks_and_renders(name, tmp_path):
    cp, states = fold.read_folded(SPEC / name)
    assert (cp.faces_area > 0).all()
    assert (len(states) == 1) == (name in FOLDED_ONLY)
    for state in states:
        # the folded form is the unfolded sheet moved rigidly, face by face: corner distances kept
        for row in cp.faces_list:
            np.testing.assert_allclose(
                pairwise(state.vertices_coords[row]), pairwise(cp.vertices_coords[row]), atol=2e-5
            )
    assert cli("convert", SPEC / name, tmp_path / "out.fold") == 0
    assert cli("convert", SPEC / name, tmp_path / "out.obj") == 0
    assert cli("check", SPEC / name, "--json", "--no-dof") in (0, 1)
    if name in FOLDED_ONLY:
        assert cli("render", SPEC / name, "-o", tmp_path / "folded.png") == 0
        assert (tmp_path / "folded.png").stat().st_size > 0


def test_check_of_the_box_runs_as_a_program_without_a_traceback():
    run = subprocess.run(
        [sys.executable, "-m", "fabkit", "check", str(SPEC / "box.fold")], capture_output=True, text=True, timeout=120
    )
    assert run.returncode in (0, 1) and "Traceback" not in run.stderr


def test_render_flat_draws_the_unfolded_pattern(tmp_path):
    assert cli("render", SPEC / "cube-folded.fold", "--flat", "-o", tmp_path / "cp.svg") == 0
    assert "<svg" in (tmp_path / "cp.svg").read_text()[:500]


def test_folded_cube_unfolds_congruent_to_the_spec_crease_pattern():
    """cube-folded.fold and cube-cp.fold are one model (same indices): the unfolding is the spec's net, moved."""
    cp, (state,) = fold.read_folded(SPEC / "cube-folded.fold")
    net = fold.read_crease_pattern(SPEC / "cube-cp.fold")
    np.testing.assert_allclose(pairwise(cp.vertices_coords), pairwise(net.vertices_coords), atol=1e-12)
    np.testing.assert_allclose(np.sort(cp.faces_area), np.sort(net.faces_area), atol=1e-12)
    np.testing.assert_allclose(np.degrees(cp.edges_foldAngle), np.degrees(net.edges_foldAngle))
    # two of its faces are listed the other way round: the pattern runs them CCW, the key frame keeps them
    raw = json.loads((SPEC / "cube-folded.fold").read_text())
    written = fold.folded_dict(state)
    assert written["faces_vertices"] == raw["faces_vertices"]
    assert written["file_frames"][0]["faces_vertices"] == cp.faces_vertices.tolist()


def test_flat_folded_diagonal_unfolds_to_the_files_own_unfold_coords():
    cp, (state,) = fold.read_folded(SPEC / "diagonal-folded.fold")
    np.testing.assert_array_equal(cp.vertices_coords, cp.metadata["vertices_flatUnfoldCoords"])
    assert np.degrees(cp.edges_foldAngle[4]) == 180.0 and cp.edges_assignment[4] == "V"


def test_box_face_orders_agree_with_its_assignment_on_every_flat_fold():
    """An independent oracle: the box names its faces' normals outward, so the sheet is read mirrored;

    faceOrders (which side of g's normal f lies) must then say valley exactly where the file says V.
    """
    cp, _ = fold.read_folded(SPEC / "box.fold")
    orders = {(f, g): s for f, g, s in cp.metadata["faceOrders"]}
    reversed_ = np.array(
        [row != own for row, own in zip(json.loads((SPEC / "box.fold").read_text())["faces_vertices"], cp.faces_list)]
    )
    checked = 0
    for e in np.flatnonzero(np.isclose(np.abs(cp.edges_foldAngle), np.pi)):
        left, right = (int(x) for x in cp.edges_faces[e])
        for f, g in ((left, right), (right, left)):
            s = orders.get((f, g), 0)
            if s:
                s = -s if reversed_[g] else s  # g's normal in the sheet's orientation
                assert s == np.sign(cp.edges_foldAngle[e]) == (1 if cp.edges_assignment[e] == "V" else -1), e
                checked += 1
    assert checked >= 24


def test_square_twist_rounded_to_six_decimals_unfolds_with_its_assignment():
    cp, (state,) = fold.read_folded(SPEC / "squaretwist.fold")
    raw = json.loads((SPEC / "squaretwist.fold").read_text())
    assert cp.edges_assignment.tolist() == raw["edges_assignment"]
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    assert (np.sign(cp.edges_foldAngle[crease]) == np.where(cp.edges_assignment[crease] == "V", 1, -1)).all()
    # the sheet is the unit square (up to the file's 6-decimal rounding): one layer, a square outline
    sheet = shapely.union_all([shapely.Polygon(cp.vertices_coords[row]) for row in cp.faces_list], grid_size=1e-9)
    assert abs(cp.faces_area.sum() - 1.0) < 1e-5 and abs(sheet.area - 1.0) < 1e-5
    assert abs(shapely.minimum_rotated_rectangle(sheet).area - 1.0) < 1e-5


# ------------------------------------------------------------ hand-checked case
def diagonal_fold_at_90() -> dict:
    """Unit square folded along the diagonal 1-3 to 90 degrees (valley), folded form only."""
    h = 1 / np.sqrt(2)
    # triangle 0-1-3 stays in z = 0; vertex 2 (flat at (1, 1)) turns about the diagonal to above its midpoint
    mid = np.array([0.5, 0.5, 0.0])
    v2 = mid + h * np.array([0.0, 0.0, 1.0])
    return {
        "file_spec": 1.2,
        "frame_classes": ["foldedForm"],
        "vertices_coords": [[0, 0, 0], [1, 0, 0], v2.tolist(), [0, 1, 0]],
        "edges_vertices": [[0, 1], [1, 2], [2, 3], [3, 0], [3, 1]],
        "faces_vertices": [[0, 1, 3], [1, 2, 3]],
    }


def test_square_folded_on_its_diagonal_unfolds_to_the_unit_square():
    cp, (state,) = fold.read_folded(diagonal_fold_at_90())
    np.testing.assert_allclose(cp.vertices_coords, [[0, 0], [1, 0], [1, 1], [0, 1]], atol=1e-15)
    assert cp.edges_assignment.tolist() == ["B", "B", "B", "B", "V"]
    assert np.degrees(cp.edges_foldAngle[4]) == pytest.approx(90.0, abs=1e-12)
    assert state.percent == pytest.approx(100.0)
    # seen from below (vertex 2 under the sheet) it is a mountain
    data = diagonal_fold_at_90()
    data["vertices_coords"][2][2] *= -1
    cp, _ = fold.read_folded(data)
    assert cp.edges_assignment[4] == "M" and np.degrees(cp.edges_foldAngle[4]) == pytest.approx(-90.0, abs=1e-12)


def test_file_angles_are_used_and_checked_against_the_faces():
    data = diagonal_fold_at_90()
    data["edges_foldAngle"] = [0, 0, 0, 0, 90.2]
    cp, _ = fold.read_folded(data)
    assert np.degrees(cp.edges_foldAngle[4]) == pytest.approx(90.2)
    data["edges_foldAngle"] = [0, 0, 0, 0, 60]
    with pytest.raises(InvalidPattern, match=r"edge 4: edges_foldAngle is 60 deg but its faces meet at a fold of 90") as info:
        fold.read_folded(data)
    assert info.value.edges == (4,)
    # the only crease assigned against the geometry: the file's faces name the other side the top
    data = diagonal_fold_at_90()
    data["edges_assignment"] = ["B", "B", "B", "B", "M"]
    cp, _ = fold.read_folded(data)
    np.testing.assert_array_equal(cp.vertices_coords, [[0, 0], [-1, 0], [-1, 1], [0, 1]])
    assert np.degrees(cp.edges_foldAngle[4]) == pytest.approx(-90.0) and (cp.faces_area > 0).all()
    # one crease of many against the geometry: refused, named
    data = json.loads((SPEC / "squaretwist.fold").read_text())
    data["edges_assignment"][2] = "M"
    with pytest.raises(InvalidPattern, match=r"edge 2 is assigned M \(mountain\) but its faces fold it by \+65.4") as info:
        fold.read_folded(data)
    assert info.value.edges == (2,)


def test_join_edges_are_flat_and_a_bent_join_refuses():
    data = diagonal_fold_at_90()
    data["edges_assignment"] = ["B", "B", "B", "B", "J"]
    with pytest.raises(InvalidPattern, match="edge 4 is a join"):
        fold.read_folded(data)
    data["vertices_coords"][2] = [1, 1, 0]  # unfolded: a flat frame that reads as a crease pattern
    cp, states = fold.read_folded(data)
    assert not states and cp.edges_foldAngle[4] == 0 and cp.edges_assignment[4] == "J"
    flat = {
        "vertices_coords": [[0, 0], [1, 0], [1, 1], [0, 1]],
        "edges_vertices": [[0, 1], [1, 2], [2, 3], [3, 0], [3, 1]],
        "edges_assignment": ["B", "B", "B", "B", "J"],
        "edges_foldAngle": [0, 0, 0, 0, 45],
    }
    with pytest.raises(InvalidPattern, match=r"edges \[4\] are joins"):
        fold.read_crease_pattern(flat)


def test_flat_fold_without_a_direction_refuses_naming_the_edge():
    data = json.loads((SPEC / "diagonal-folded.fold").read_text())
    data["edges_assignment"][4] = "U"
    with pytest.raises(InvalidPattern, match="edge 4: its faces [01] and [01] are folded flat onto each other"):
        fold.read_folded(data)
    data["faceOrders"] = [[1, 0, 1]]  # face 1 on face 0's top side: a valley
    cp, _ = fold.read_folded(data)
    assert cp.edges_assignment[4] == "V" and cp.edges_foldAngle[4] == np.pi


# ------------------------------------------------------------ real identity: Miura-ori
def test_folded_miura_without_its_pattern_unfolds_back_to_it(tmp_path):
    from fabkit.patterns import miura
    from fabkit.rigid import fold as rigid_fold

    original = miura(3, 4, a=30.0, b=25.0, angle=65.0)
    motion = rigid_fold(original, percent=60)
    data = fold.folded_dict(motion.final)
    del data["file_frames"]  # only the folded key frame stays
    path = tmp_path / "miura-folded-only.fold"
    path.write_text(json.dumps(data))
    cp, (state,) = fold.read_folded(path)
    np.testing.assert_allclose(cp.edges_length, original.edges_length, rtol=1e-9)
    np.testing.assert_allclose(cp.faces_area, original.faces_area, rtol=1e-9)
    np.testing.assert_allclose(pairwise(cp.vertices_coords), pairwise(original.vertices_coords), rtol=0, atol=1e-9 * 200)
    np.testing.assert_allclose(cp.edges_foldAngle, motion.final.edges_foldAngle, atol=1e-12)
    assert cp.edges_assignment.tolist() == original.edges_assignment.tolist()
    # the geometry alone (no angles, no assignment) gives the same angles and M/V
    del data["edges_foldAngle"], data["edges_assignment"]
    cp2, _ = fold.read_folded(data)
    np.testing.assert_allclose(cp2.edges_foldAngle, motion.final.edges_foldAngle, atol=1e-9)
    assert cp2.edges_assignment.tolist() == original.edges_assignment.tolist()


# ------------------------------------------------------------ refusals
def test_closed_cube_surface_is_not_developable():
    v = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    data = {"vertices_coords": v.tolist(), "faces_vertices": faces}
    with pytest.raises(InvalidPattern, match=r"faces \d+ and \d+ put vertex \d+ at points [\d.]+ apart") as info:
        fold.read_folded(data)
    assert len(info.value.faces) == 2
    assert "corner angles sum to 270 deg, not 360" in str(info.value)
    assert len(info.value.vertices) in (1, 2)


def test_open_pyramid_with_angle_deficit_refuses_naming_its_apex():
    base = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    data = {"vertices_coords": base + [[0, 0, 1]], "faces_vertices": [[i, (i + 1) % 4, 4] for i in range(4)]}
    with pytest.raises(InvalidPattern, match="interior vertex 4's corner angles sum to 240 deg, not 360") as info:
        fold.read_folded(data)
    assert info.value.vertices[-1] == 4


def test_non_planar_face_refuses_with_its_deviation():
    data = diagonal_fold_at_90()
    data["faces_vertices"] = [[0, 1, 2, 3]]
    data["edges_vertices"] = [[0, 1], [1, 2], [2, 3], [3, 0]]
    with pytest.raises(InvalidPattern, match=r"faces \[0\] are not planar: face 0 has a corner 0.25 from its plane"):
        fold.read_folded(data)


def test_overlapping_unfolding_refuses_naming_two_faces():
    """Five triangles of apex ~89 deg around a boundary vertex, rising like a stair: 445 deg laid flat."""
    n = 5
    rim = [[np.cos(np.pi / 2 * i), np.sin(np.pi / 2 * i), 0.1 * i] for i in range(n + 1)]
    data = {"vertices_coords": [[0, 0, 0]] + rim, "faces_vertices": [[0, i + 1, i + 2] for i in range(n)]}
    with pytest.raises(InvalidPattern, match="overlaps itself: faces 0 and 4") as info:
        fold.read_folded(data)
    assert info.value.faces == (0, 4)


def test_separate_sheets_lie_side_by_side():
    a = diagonal_fold_at_90()
    coords = np.array(a["vertices_coords"])
    both = {
        "vertices_coords": np.vstack([coords, coords + [0.2, 0.1, 0.3]]).tolist(),
        "faces_vertices": a["faces_vertices"] + [[f + 4 for f in row] for row in a["faces_vertices"]],
    }
    cp, _ = fold.read_folded(both)
    polys = [shapely.Polygon(cp.vertices_coords[row]) for row in cp.faces_list]
    assert all(polys[i].intersection(polys[j]).area < 1e-12 for i in range(4) for j in range(i + 1, 4))
    assert cp.vertices_coords[4:, 0].min() > cp.vertices_coords[:4, 0].max()
    np.testing.assert_allclose(pairwise(cp.vertices_coords[4:]), pairwise(cp.vertices_coords[:4]), atol=1e-12)


def test_cut_edges_are_not_unfolded_across():
    """The folded diagonal with its diagonal a slit: the pieces join only by the cut, placed across it."""
    data = diagonal_fold_at_90()
    data["edges_assignment"] = ["B", "B", "B", "B", "C"]
    cp, (state,) = fold.read_folded(data)
    np.testing.assert_allclose(cp.vertices_coords, [[0, 0], [1, 0], [1, 1], [0, 1]], atol=1e-15)
    assert cp.edges_assignment[4] == "C" and cp.edges_foldAngle[4] == 0 and cp.boundary_edges[4]


def test_slit_sharing_vertices_is_refused_by_fold_but_converts(tmp_path):
    v = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1], [1, 1]]
    e = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 7], [7, 0], [8, 1], [8, 3], [8, 5], [8, 7], [8, 0]]
    cp = CreasePattern(np.array(v, float), np.array(e), np.array(list("BBBBBBBBVMVMC")))
    path = tmp_path / "slit.fold"
    fold.write_crease_pattern(path, cp)
    assert cli("convert", path, tmp_path / "slit.svg") == 0
    assert cli("fold", path, "--percent", "50", "-o", tmp_path / "out.fold") == 2
    assert not (tmp_path / "out.fold").exists()
    from fabkit.io import read_crease_pattern

    with pytest.raises(InvalidPattern, match=r"edges \[12\] are slits \(C\) between faces 0 and 1 whose sides share"):
        read_crease_pattern(path)


def test_key_frame_with_one_vertex_too_few_is_an_error_naming_frame_and_key(tmp_path):
    data = json.loads((DATA / "two-frames.fold").read_text())
    data["vertices_coords"] = data["vertices_coords"][:-1]
    with pytest.raises(FileFormatError, match=r"the key frame \(frame 0\) 'a single valley fold, half way': vertices_coords has 5"):
        fold.read_folded(data)
    folded = diagonal_fold_at_90()
    folded["vertices_coords"] = folded["vertices_coords"][:-1]
    folded["vertices_x:tag"] = [1, 2, 3, 4]
    with pytest.raises(FileFormatError, match=r"frame 0\): vertices_x:tag has 4 entries for its 3 vertices"):
        fold.read_folded(folded)
    folded = diagonal_fold_at_90()
    folded["edges_assignment"] = ["B"] * 4
    with pytest.raises(FileFormatError, match=r"key frame \(frame 0\): edges_assignment has 4 entries for its 5 edges"):
        fold.read_folded(folded)


# ------------------------------------------------------------ lossless round trip
def test_convert_keeps_everything_the_folded_file_had(tmp_path):
    raw = json.loads((SPEC / "box.fold").read_text())
    raw["edgeOrders"] = [[0, 1, 1]]
    raw["x:note"] = {"kept": [1, 2]}
    raw["fabkit:thing"] = "mine"
    raw["frame_title"] = "the box"
    raw["file_title"] = "box with extras"
    src = tmp_path / "box.fold"
    src.write_text(json.dumps(raw))
    assert cli("convert", src, tmp_path / "out.fold") == 0
    out = json.loads((tmp_path / "out.fold").read_text())
    for key, value in raw.items():
        if key != "file_version":
            assert out[key] == value, key
    assert out["frame_classes"] == ["foldedForm"]
    flat = out["file_frames"][0]
    assert flat["frame_classes"] == ["creasePattern"] and flat["frame_inherit"] is True
    assert len(flat["vertices_coords"][0]) == 2
    # read back: same topology and coordinates; converting again changes nothing
    a, (sa,) = fold.read_folded(src)
    b, (sb,) = fold.read_folded(tmp_path / "out.fold")
    np.testing.assert_array_equal(a.vertices_coords, b.vertices_coords)
    np.testing.assert_array_equal(a.faces_vertices, b.faces_vertices)
    np.testing.assert_array_equal(sa.vertices_coords, sb.vertices_coords)
    np.testing.assert_allclose(a.edges_foldAngle, b.edges_foldAngle)
    assert cli("convert", tmp_path / "out.fold", tmp_path / "again.fold") == 0
    assert json.loads((tmp_path / "again.fold").read_text()) == out


def test_convert_to_a_mesh_writes_the_folded_form(tmp_path):
    assert cli("convert", SPEC / "simple.fold", tmp_path / "simple.obj") == 0
    lines = (tmp_path / "simple.obj").read_text().splitlines()
    verts = np.array([[float(t) for t in line.split()[1:4]] for line in lines if line.startswith("v ")])
    np.testing.assert_allclose(verts, json.loads((SPEC / "simple.fold").read_text())["vertices_coords"])


def test_unfold_keeps_indices_and_orients_faces_counter_clockwise():
    data = json.loads((SPEC / "cube-folded.fold").read_text())
    faces = np.array(data["faces_vertices"])
    edges = np.array(data["edges_vertices"])
    u = unfold(np.array(data["vertices_coords"], float), faces, edges, np.array(data["edges_assignment"]) == "B")
    assert u.faces_reversed.tolist() == [False, True, True, False, False, False]
    np.testing.assert_array_equal(u.faces_vertices[~u.faces_reversed], faces[~u.faces_reversed])
    np.testing.assert_array_equal(u.faces_vertices[u.faces_reversed], faces[u.faces_reversed][:, ::-1])
    area = [shapely.Polygon(u.vertices_coords[row]).area for row in u.faces_vertices]
    np.testing.assert_allclose(area, 1.0)

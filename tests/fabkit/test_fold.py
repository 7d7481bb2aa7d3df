import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fabkit.errors import FileFormatError, InputError, InvalidPattern
from fabkit.io import fold
from fabkit.model import FoldedState, Motion
from tests.fabkit.builders import delaunay_sheet, valley_fold_square

DATA = Path(__file__).parent.parent / "data" / "fold"


def test_square_base_reads_and_writes_back_exactly(tmp_path):
    source = json.loads((DATA / "simple-square-base.fold").read_text())
    cp = fold.read_crease_pattern(DATA / "simple-square-base.fold")
    fold.write_crease_pattern(tmp_path / "out.fold", cp)
    back = json.loads((tmp_path / "out.fold").read_text())
    for key in ("vertices_coords", "edges_vertices", "edges_assignment", "faces_vertices", "edges_foldAngle"):
        assert back[key] == source[key], key
    # keys fabkit does not model survive
    for key in ("ostrich:color", "faceOrders", "frame_title", "frame_attributes", "file_author", "frame_unit"):
        assert back[key] == source[key], key
    assert back["file_spec"] == 1.2


def test_crease_pattern_frame_with_inheritance():
    cp = fold.read_crease_pattern(DATA / "two-frames.fold")
    assert cp.vertices_coords.shape == (6, 2)
    np.testing.assert_allclose(cp.edges_foldAngle[6], np.pi / 2)
    assert cp.edges_assignment.tolist() == ["B"] * 6 + ["V"]
    assert cp.num_faces == 2


def test_folded_key_frame_is_read_as_state():
    cp, states = fold.read_folded(DATA / "two-frames.fold")
    assert len(states) == 1
    np.testing.assert_allclose(states[0].vertices_coords[2], [1, 0, 1])
    np.testing.assert_allclose(states[0].edges_foldAngle[6], np.pi / 2)
    # the file gives no fabkit:percent: it follows from the angles (90 of a 90 deg target)
    assert states[0].percent == pytest.approx(100.0)


def test_fold_percent_is_the_furthest_crease_share_of_its_target():
    from fabkit.model import fold_percent

    targets = np.array([np.pi, -np.pi, 0.0, np.pi / 2])
    poses = np.array([[0.5, -1.0, 0.3, 0.2], [0.0, 0.0, 2.0, 0.0]])
    np.testing.assert_allclose(fold_percent(poses, targets), [100 / np.pi, 0.0])
    assert float(fold_percent(poses[0], targets)) == pytest.approx(100 / np.pi)


def test_missing_fold_angles_default_by_assignment_and_null_entries():
    data = json.loads((DATA / "simple-square-base.fold").read_text())
    del data["edges_foldAngle"]
    cp = fold.read_crease_pattern(data)
    assert np.allclose(cp.edges_foldAngle[cp.edges_assignment == "M"], -np.pi)
    data["edges_foldAngle"] = [None] * 15 + [-45]
    cp = fold.read_crease_pattern(data)
    assert np.isclose(cp.edges_foldAngle[-1], -np.pi / 4) and np.isclose(cp.edges_foldAngle[8], -np.pi)


def test_clockwise_faces_from_y_down_files_are_reoriented():
    data = json.loads((DATA / "simple-square-base.fold").read_text())
    data["faces_vertices"] = [f[::-1] for f in data["faces_vertices"]]
    cp = fold.read_crease_pattern(data)
    assert (cp.faces_area > 0).all()


def test_edges_derived_from_faces_when_absent():
    data = {"vertices_coords": [[0, 0], [1, 0], [1, 1], [0, 1]], "faces_vertices": [[0, 1, 2], [0, 2, 3]]}
    cp = fold.read_crease_pattern(data)
    assert cp.num_edges == 5
    assert sorted(cp.edges_assignment.tolist()) == ["B", "B", "B", "B", "U"]


def test_motion_round_trip_keeps_states_and_frames(tmp_path):
    cp, folded = valley_fold_square()
    half = folded.copy()
    states = [
        FoldedState(cp, np.column_stack([cp.vertices_coords, np.zeros(6)]), np.zeros(7), 0.0),
        FoldedState(cp, half, np.r_[np.zeros(6), np.pi / 2], 50.0),
    ]
    fold.write_folded(tmp_path / "m.fold", Motion.from_states(states))
    raw = json.loads((tmp_path / "m.fold").read_text())
    assert raw["frame_classes"] == ["foldedForm"]
    assert raw["file_frames"][0]["frame_classes"] == ["creasePattern"]
    assert raw["file_frames"][0]["frame_inherit"] is True
    assert len(raw["file_frames"][0]["vertices_coords"][0]) == 2
    assert raw["edges_foldAngle"][6] == 90.0 and raw["file_frames"][0]["edges_foldAngle"][6] == 180.0
    cp2, back = fold.read_folded(tmp_path / "m.fold")
    assert [s.percent for s in back] == [0.0, 50.0]
    np.testing.assert_array_equal(back[1].vertices_coords, half)
    np.testing.assert_array_equal(cp2.vertices_coords, cp.vertices_coords)
    np.testing.assert_allclose(cp2.edges_foldAngle, cp.edges_foldAngle)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(4, 40))
def test_round_trip_is_identity(seed, n):
    rng = np.random.default_rng(seed)
    points = rng.random((n, 2)) * rng.uniform(1, 1000)
    try:
        sheet = delaunay_sheet(points, rng.choice(list("MVFU"), size=4 * n))
    except Exception:
        return
    angles = np.where(np.isin(sheet.edges_assignment, ["M", "V"]), rng.uniform(-np.pi, np.pi, sheet.num_edges), 0)
    sheet = sheet.with_changes(edges_foldAngle=angles, metadata={"x:y": [1, "z"], "frame_title": "t"})
    back = fold.read_crease_pattern(json.loads(json.dumps(fold.crease_pattern_dict(sheet))))
    np.testing.assert_array_equal(back.vertices_coords, sheet.vertices_coords)
    np.testing.assert_array_equal(back.edges_vertices, sheet.edges_vertices)
    np.testing.assert_array_equal(back.edges_assignment, sheet.edges_assignment)
    np.testing.assert_array_equal(back.faces_vertices, sheet.faces_vertices)
    np.testing.assert_allclose(back.edges_foldAngle, sheet.edges_foldAngle, rtol=0, atol=1e-14)
    assert back.metadata["x:y"] == [1, "z"]


def test_bad_files_raise_one_clear_error(tmp_path):
    p = tmp_path / "broken.fold"
    p.write_text('{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1]')
    with pytest.raises(FileFormatError, match=r"broken.fold: not valid JSON at line 1"):
        fold.read_crease_pattern(p)
    with pytest.raises(InputError, match="no such file"):
        fold.read_crease_pattern(tmp_path / "missing.fold")
    data = json.loads((DATA / "simple-square-base.fold").read_text())
    data["edges_vertices"][3] = [6, 42]
    with pytest.raises(InvalidPattern, match=r"edges \[3\] refer to vertex 42") as info:
        fold.read_crease_pattern(data)
    assert info.value.edges == (3,)
    data = json.loads((DATA / "simple-square-base.fold").read_text())
    data["edges_assignment"][2] = "Q"
    with pytest.raises(InvalidPattern, match="unknown assignment 'Q'"):
        fold.read_crease_pattern(data)


def test_mixed_face_sizes_clockwise_reoriented_and_edges_derived():
    """A y-down file with a quad and a triangle, both clockwise, no edges: CCW faces, edges B/U by count."""
    data = {
        "vertices_coords": [[0, 0], [2, 0], [2, 1], [0, 1], [1, 2]],
        "faces_vertices": [[0, 3, 2, 1], [3, 4, 2]],
    }
    cp = fold.read_crease_pattern(data)
    assert cp.faces_list == [[1, 2, 3, 0], [2, 4, 3]]
    np.testing.assert_allclose(cp.faces_area, [2.0, 1.0])
    assert cp.num_edges == 6
    shared = [i for i, e in enumerate(cp.edges_vertices.tolist()) if sorted(e) == [2, 3]]
    assert cp.edges_assignment[shared].tolist() == ["U"] and (cp.edges_assignment == "B").sum() == 5


@pytest.mark.parametrize(
    "faces, message",
    [
        ([[0, 1, 2], [0, 2, 7]], "face 1 refers to a vertex beyond the 4"),
        ([[0, 1, 2], [0, -2, 3]], "face 1 refers to a negative vertex index"),
        ([[0, 1, 2], [0, 2.5, 3]], "integer vertex indices"),
        ([[0, 1, 2], [0, "2", 3]], "integer vertex indices"),
    ],
)
def test_bad_face_lists_are_named(faces, message):
    data = {"vertices_coords": [[0, 0], [1, 0], [1, 1], [0, 1]], "faces_vertices": faces}
    with pytest.raises((InvalidPattern, FileFormatError), match=message):
        fold.read_crease_pattern(data)


def test_motion_frames_are_compact_fixed_point_and_read_back_within_the_precision(tmp_path):
    # a square folded about its middle crease x = 1: every state has a closed form
    cp, _ = valley_fold_square()
    half_turns = [0.25, 0.5, 0.75]
    states = []
    for k, share in enumerate(half_turns):
        angle = share * np.pi
        angles = np.r_[np.zeros(6), angle]
        coords = np.column_stack([cp.vertices_coords, np.zeros(6)])
        right = coords[:, 0] > 1.0 + 1e-12  # the half beyond the crease x = 1 turns about it
        x = coords[right, 0] - 1.0
        coords[right, 0] = 1.0 + x * np.cos(angle)
        coords[right, 2] = x * np.sin(angle)
        states.append(FoldedState(cp, coords, angles, 100.0 * share))
    fold.write_folded(tmp_path / "m.fold", Motion.from_states(states))
    text = (tmp_path / "m.fold").read_text()
    raw = json.loads(text)
    earlier = raw["file_frames"][1]
    assert earlier["frame_inherit"] is True and earlier["frame_parent"] == 0
    assert set(earlier) == {"frame_classes", "frame_inherit", "frame_parent", "vertices_coords", "edges_foldAngle", "fabkit:percent"}
    size = float(np.ptp(cp.vertices_coords, axis=0).max())
    decimals = fold._decimals(fold.FRAME_PRECISION * size)
    assert 10.0 ** -decimals <= fold.FRAME_PRECISION * size < 10.0 ** (1 - decimals)
    assert f"{np.cos(np.pi / 4) + 1.0:.{decimals}f}" in text  # fixed point, this many digits
    assert re.search(r"-0\.0*[,\]\s]", text) is None  # no negative zeros
    cp2, back = fold.read_folded(tmp_path / "m.fold")
    assert [s.percent for s in back] == [25.0, 50.0, 75.0]
    for want, got in zip(states[:-1], back[:-1]):
        assert np.abs(got.vertices_coords - want.vertices_coords).max() <= 0.5 * 10.0 ** -decimals + 1e-15
        np.testing.assert_allclose(got.edges_foldAngle, want.edges_foldAngle, rtol=0, atol=np.radians(1e-7))
    np.testing.assert_array_equal(back[-1].vertices_coords, states[-1].vertices_coords)  # the key frame: exact
    np.testing.assert_array_equal(back[-1].edges_foldAngle, states[-1].edges_foldAngle)
    np.testing.assert_array_equal(cp2.vertices_coords, cp.vertices_coords)
    # folded_dict stays plain JSON (full precision) for callers that encode it themselves
    plain = fold.folded_dict(Motion.from_states(states))
    assert json.loads(json.dumps(plain))["file_frames"][1]["vertices_coords"] == states[0].vertices_coords.tolist()


def _percent_format(a: np.ndarray, d: int, row_sep: str) -> str:
    """The numbers of ``a`` as one ``%.{d}f`` format of ``round(a, d)`` writes them (the reference)."""
    numbers = tuple((np.round(a, d) + 0.0).ravel().tolist())
    number = f"%.{d}f"
    if a.ndim == 1:
        return ", ".join([number] * a.size) % numbers
    return row_sep.join([", ".join([number] * a.shape[1])] * a.shape[0]) % numbers


def test_fixed_digits_are_the_percent_formats():
    """The numpy-composed fixed-point text is character for character the ``%`` format's, on
    signs, zeros, tiny negatives (no ``-0.0``), ties at the last digit, and every width."""
    rng = np.random.default_rng(3)
    composed = 0
    for _ in range(1500):
        d = int(rng.integers(1, 17))
        shape = (int(rng.integers(1, 30)), int(rng.integers(1, 4))) if rng.random() < 0.7 else (int(rng.integers(1, 40)),)
        a = rng.normal(size=shape) * 10.0 ** rng.uniform(-12, 8)
        kind = rng.random()
        if kind < 0.2:
            a[rng.random(shape) < 0.4] = 0.0
        elif kind < 0.4:
            a = -1e-300 * rng.random(shape)
        elif kind < 0.6:
            a = np.round(a, d) + rng.choice([-0.5, 0.5], size=shape) * 10.0**-d
        text = fold._fixed_digits(a, d, "],\n   [")
        if text is not None:
            composed += 1
            assert text == _percent_format(a, d, "],\n   ["), (d, a.ravel()[:3])
    assert composed > 800
    assert fold._fixed_digits(np.array([1.5]), 0, "") is None  # no point to write: the format decides
    assert fold._fixed_digits(np.array([1e9]), 7, "") is None  # 16 digits: the format decides
    coords = np.array([[0.0, -1.25, 3.0], [-0.00000004, 12.5, 1e-9]])
    assert fold._dumps_fixed(fold.Fixed(coords, 7), " ") == (
        "[\n   [0.0000000, -1.2500000, 3.0000000],\n   [0.0000000, 12.5000000, 0.0000000]\n ]"
    )
    assert fold._dumps_fixed(fold.Fixed(np.array([179.99999995, -0.5]), 7), "") == "[180.0000000, -0.5000000]"

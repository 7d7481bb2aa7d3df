"""SoftFoldSession: interactive re-solves equal cold solves; a sharp fold's closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabkit.errors import InputError
from fabkit.softfold import FoldHint, FoldMap, SoftFolder, SoftFoldSession, parse_fold_map
from tests.fabkit.builders import RECT

TOL = 1e-9  # of a sheet 2 units wide


def cold(fm: FoldMap, mags, sharp) -> np.ndarray:
    """Vertex positions of a fresh folder with these parameters (direct frame solve)."""
    return SoftFolder(fm.with_folds(np.asarray(mags, float), list(sharp)), frame_solver="direct").fold().state.vertices_coords


@pytest.fixture(scope="module")
def crossing() -> FoldMap:
    """Two soft diagonals crossing (a split vertex) and a sharp straight fold: not developable."""
    folds = (
        FoldHint([[0.5, 0], [1.5, 1]], 1.2, 0.4),
        FoldHint([[0.5, 1], [1.5, 0]], 1.0, 0.4),
        FoldHint([[1.8, 0], [1.8, 1]], -0.8, 1.0),
    )
    return FoldMap(RECT, folds=folds, resolution=0.08, max_width=0.3)


@pytest.mark.parametrize("rank", [450, 30])  # the Woodbury update (rank 30: refactor when more than 10 nodes)
def test_every_change_equals_a_cold_solve(crossing, rank, monkeypatch):
    from fabkit.softfold import session as session_module

    monkeypatch.setattr(session_module, "LOW_RANK_MAX", rank)
    session = SoftFoldSession(crossing)
    mags = [f.magnitude for f in crossing.folds]
    sharp = [f.sharpness for f in crossing.folds]
    assert np.abs(session.state.vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    # one magnitude: only the pairs on that hint's support are recomputed
    state = session.set_magnitude(2, -1.1)
    mags[2] = -1.1
    assert 0 < state.changed_pairs < len(session.graph.pairs) / 2
    assert state.frame_method == ("low-rank" if rank > 30 else "direct")
    assert np.abs(state.vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    state = session.set_magnitude(2, -1.3)  # the same slider again: its columns are kept
    mags[2] = -1.3
    assert state.frame_method == ("low-rank" if rank > 30 else "direct")
    assert np.abs(state.vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    # every magnitude at once, then a sharpness, then back to a sharpness seen before
    mags = [0.7, 1.4, -0.5]
    assert np.abs(session.set_magnitudes(mags).vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    sharp[0] = 0.8
    assert np.abs(session.set_sharpness(0, 0.8).vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    sharp[0] = 0.4
    assert np.abs(session.set_sharpness(0, 0.4).vertex_positions - cold(crossing, mags, sharp)).max() < TOL
    # nothing changed: nothing recomputed, the same state
    again = session.set_magnitudes(mags)
    assert again.changed_pairs == 0
    assert np.abs(again.vertex_positions - session.state.vertex_positions).max() == 0.0
    folded = session.folded_state()
    assert np.allclose(folded.vertices_coords, again.vertex_positions)
    on_sharp = folded.crease_pattern.edges_assignment == "M"
    assert np.allclose(folded.crease_pattern.edges_foldAngle[on_sharp], -0.5)  # the target
    assert np.abs(folded.edges_foldAngle[on_sharp] + 0.5).max() < 0.05  # near it (the field is curved)


def test_sharp_fold_follows_its_slider_exactly():
    # a sharp straight fold at x = 1: two flat halves whose dihedral angle is the magnitude (closed form)
    fm = FoldMap(RECT, folds=(FoldHint([[1, 0], [1, 1]], math.radians(30), 1.0),), resolution=0.1)
    session = SoftFoldSession(fm)
    flat = session.folder.mesh.points
    for deg in (30, 75, 120, -60):
        x = session.set_magnitude(0, math.radians(deg)).vertex_positions
        assert session.state.frame_method == "tree"  # developable: the tree frames are exact
        left, right = flat[:, 0] < 1 - 1e-9, flat[:, 0] > 1 + 1e-9
        normals = []
        for half in (left, right):
            q = x[half] - x[half].mean(axis=0)
            _, s, vt = np.linalg.svd(q)
            assert s[-1] < 1e-9  # planar
            normals.append(vt[-1] * np.sign(vt[-1, 2] if abs(vt[-1, 2]) > 1e-9 else 1.0))
        # lengths kept: every edge its flat length
        edges = session.folder.mesh.edges
        assert np.allclose(np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1),
                           np.linalg.norm(flat[edges[:, 0]] - flat[edges[:, 1]], axis=1), atol=1e-9)
        between = math.degrees(math.acos(np.clip(abs(np.dot(normals[0], normals[1])), -1, 1)))
        assert between == pytest.approx(abs(deg) if abs(deg) <= 90 else 180 - abs(deg), abs=1e-6)


def test_pins_and_bad_changes():
    fm = parse_fold_map({
        "boundary": RECT.tolist(), "resolution": 0.12,
        "folds": [{"points": [[1, 0], [1, 1]], "magnitude": 90, "sharpness": 0.5}],
        "pins": [{"at": [0.5, 0.5], "to": [0.5, 0.5, 2.0]}],
    })
    session = SoftFoldSession(fm)
    state = session.set_magnitude(0, 1.0)
    assert np.abs(state.vertex_positions - cold(fm, [1.0], [0.5])).max() < TOL
    k = int(np.argmin(np.linalg.norm(session.folder.mesh.points - [0.5, 0.5], axis=1)))
    assert np.allclose(state.vertex_positions[k], [0.5, 0.5, 2.0])
    with pytest.raises(InputError, match="fold 3 does not exist"):
        session.set_magnitude(3, 1.0)
    with pytest.raises(InputError, match="outside"):
        session.set_sharpness(0, 1.5)


def test_superlu_fallback_without_qdldl(crossing, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "qdldl", None)  # import fails: SuperLU in the mesh's fixed order
    session = SoftFoldSession(crossing)
    assert session._factor.backend == "superlu"
    state = session.set_magnitude(0, 0.9)
    mags = [0.9] + [f.magnitude for f in crossing.folds[1:]]
    assert np.abs(state.vertex_positions - cold(crossing, mags, [f.sharpness for f in crossing.folds])).max() < TOL


def test_stitched_tube_follows_its_sliders():
    # a strip whose ends are stitched: the stitched vertices share one position unknown
    from fabkit.softfold import Stitch

    strip = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]])
    folds = tuple(FoldHint([[x, 0], [x, 1]], math.radians(90), 0.7) for x in (1.0, 2.0, 3.0))
    fm = FoldMap(strip, folds=folds, resolution=0.15, max_width=0.4,
                 stitches=(Stitch([[0, 0], [0, 1]], [[4, 0], [4, 1]]),))
    session = SoftFoldSession(fm)
    state = session.set_magnitude(1, math.radians(80))
    mags = [math.radians(90), math.radians(80), math.radians(90)]
    assert np.abs(state.vertex_positions - cold(fm, mags, [0.7] * 3)).max() < TOL
    pairs = session.folder.mesh.stitch_pairs
    assert np.abs(state.vertex_positions[pairs[:, 0]] - state.vertex_positions[pairs[:, 1]]).max() < 1e-9

"""Crease patterns drawn elsewhere fold rigidly to 30%, or are refused naming a vertex.

Every SVG fixture (tests/data/svg, made by make_fixtures.py) is read and folded to
30% with every crease free and facets free to bend (``rigid_facets=False``). The
outcome of each is decided by hand below, from the pattern's geometry; a folded state
is checked on its positions (every face congruent to its flat shape), its angles
(every M/V crease that moved has its assignment's sign, nothing passes 30%) and its
percent.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from fabkit.errors import NotRigidlyFoldable
from fabkit.io.fold import load_fold
from fabkit.io.svg import IgnoredElementsWarning, read_svg
from fabkit.model import CreasePattern
from fabkit.rigid import fold, isometry_errors

DATA = Path(__file__).parent.parent / "data" / "svg"
PERCENT = 30.0
MOVED = 1e-9  # radians: a crease below this has not moved

# pattern -> expected outcome, with the reason (first principles, not the solver's word)
FOLDS = {
    # Miura-ori: every vertex is a flat-foldable degree-4 vertex of the same
    # parallelogram tiling; the Miura mode is a 1-DOF rigid motion from flat.
    "miura_illustrator.svg": "folds",
    # A generic flat-foldable degree-4 vertex (60, 100, 120, 80; 3 M 1 V) has a
    # 1-DOF rigid motion from flat in its valid assignment (Huffman; Tachi).
    "degree4_vertex.svg": "folds",
    # Square base: one degree-8 vertex (4 M midlines, 2 V and 2 free F diagonal
    # halves): 8 - 3 = 5 DOF, with many motions of the right signs.
    "square_base.svg": "folds",
    # Resch triangles: all faces are triangles, so every vertex with more than 3
    # creases is a flexible spherical linkage; the tucks fold rigidly with the
    # tiles (Tachi, "Designing freeform origami tessellations", Resch pattern).
    "resch_triangles.svg": "folds",
    # Namako waterbomb (diamond quads rigid): its degree-4 crossings have four 90
    # degree sectors, so only one straight line through each folds and the
    # mixed (M + V) line stays flat. The horizontal M midlines are straight lines
    # across the sheet: folding them alone, every diagonal flat, is a rigid
    # motion of the right signs (parallel folds). Checked below.
    "waterbomb_inkscape.svg": "folds",
    # Origami Simulator's simple vertex: one degree-4 vertex of four 90 degree
    # sectors, horizontal line M M, vertical half-lines M and V. The M line folds;
    # the vertical halves must stay flat (they would need equal angles). Checked below.
    "origami_simulator/simple_vertex.svg": "folds",
    # Huffman's waterbomb: valley grid, mountain X in the 2 x 2 squares of a
    # Pythagorean tiling; the bases' triangles make degree-8 vertices with
    # 5 DOF each, and the grid lines are straight across the sheet.
    "origami_simulator/huffman_waterbomb.svg": "folds",
    # Triangulated hypar: concentric squares with facet diagonals free to bend.
    # Triangulated, it folds (Demaine, Demaine, Hart, Price, Tachi 2011); the bare
    # hypar does not (test below).
    "origami_simulator/hypar.svg": "folds",
    # Square twist drawn without facet lines: its four corners are flat-foldable
    # degree-4 vertices (90, 120, 90, 60). At each, tan(rho/2) of the square's
    # two sides differ by the same factor K != +-1 (the sectors are not
    # symmetric), in the same sense at every corner (4-fold symmetry): going
    # round the square K^4 tan(rho/2) = tan(rho/2), so rho = 0: no rigid motion.
    "origami_simulator/square_twist.svg": "refused",
    # Frog base: the square base's degree-8 centre (5 DOF) with a petal fold at
    # each corner flap; its pairs of faces that share two hinges (degree-2 vertices
    # on the half-angle lines) once crashed the placement. The square base's motion
    # folds it from flat with the flaps' creases free; checked as a valid rigid state.
    "origami_simulator/frog_base.svg": "folds",
}


def read(name: str) -> CreasePattern:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredElementsWarning)  # the square base's grey guide line
        return read_svg(DATA / name)


def assert_valid_rigid_state(cp: CreasePattern, motion) -> np.ndarray:
    """The final state is rigid, of the right signs and at 30%; returns its angles (E,)."""
    state = motion.state(len(motion) - 1)
    errors = isometry_errors(state)
    assert max(errors.values()) < 1e-9, errors
    assert motion.percents[-1] == pytest.approx(PERCENT, abs=1e-12)
    angles = state.edges_foldAngle
    creases = np.isin(cp.edges_assignment, ["M", "V"])
    moved = creases & (np.abs(angles) > MOVED)
    assert moved.any()
    np.testing.assert_array_equal(np.sign(angles[moved]), np.sign(cp.edges_foldAngle[moved]))
    # progress: no crease beyond 30% of its target, the one furthest along exactly there
    fraction = angles[creases] / cp.edges_foldAngle[creases]
    assert fraction.max() == pytest.approx(PERCENT / 100.0, abs=1e-9)
    assert fraction.min() > -1e-6
    return angles


def test_every_fixture_has_a_decided_outcome():
    # curved/ holds curved-crease patterns, read by test_svg_curves.py; their folding is not decided here
    found = {p.relative_to(DATA).as_posix() for p in DATA.rglob("*.svg") if p.parent.name != "curved"}
    assert found == set(FOLDS)


@pytest.mark.parametrize("name", sorted(FOLDS))
def test_fixture_folds_to_30_percent_or_is_refused(name):
    cp = read(name)
    if FOLDS[name] == "folds":
        assert_valid_rigid_state(cp, fold(cp, PERCENT, 2))
    else:
        with pytest.raises(NotRigidlyFoldable) as info:
            fold(cp, PERCENT)
        vertex = info.value.vertex
        assert vertex in set(cp.interior_vertices.tolist())
        assert f"vertex {vertex}" in str(info.value)


def crossing_lines(cp: CreasePattern, v: int) -> list[np.ndarray]:
    """The two straight lines (pairs of edge ids) through a degree-4 vertex of 90 degree sectors."""
    fans = cp.vertex_fans
    edges = fans.edges[fans.of(v)]
    np.testing.assert_allclose(fans.sector_angles[fans.of(v)], np.pi / 2, atol=1e-9)
    return [edges[[0, 2]], edges[[1, 3]]]


def test_namako_crossings_fold_only_their_equal_line():
    """At every 90-degree crossing the M + V line stays flat; a V + V line folds as one."""
    cp = read("waterbomb_inkscape.svg")
    angles = assert_valid_rigid_state(cp, fold(cp, PERCENT))
    degree = np.diff(cp.vertex_fans.offsets)
    crossings = [int(v) for v in cp.interior_vertices if degree[v] == 4]
    assert len(crossings) == 18  # x = 1, 3, .., 11 on the rows y = 2, 4, 6 (units of 10 mm)
    for v in crossings:
        for line in crossing_lines(cp, v):
            a = angles[line]
            if len(set(cp.edges_assignment[line])) == 2:
                np.testing.assert_allclose(a, 0.0, atol=MOVED)
            else:
                assert a[0] == pytest.approx(a[1], abs=1e-9)


def test_simple_vertex_folds_its_mountain_line_only():
    cp = read("origami_simulator/simple_vertex.svg")
    angles = assert_valid_rigid_state(cp, fold(cp, PERCENT))
    (v,) = cp.interior_vertices
    lines = crossing_lines(cp, int(v))
    (straight,) = [l for l in lines if set(cp.edges_assignment[l]) == {"M"}]
    (mixed,) = [l for l in lines if set(cp.edges_assignment[l]) == {"M", "V"}]
    np.testing.assert_allclose(angles[straight], np.radians(-54.0), rtol=0, atol=1e-12)  # 30% of -180
    np.testing.assert_allclose(angles[mixed], 0.0, atol=MOVED)


def test_bare_hypar_is_refused():
    """With its facet lines held flat the hypar is the plain pleat pattern, which has no
    folded state but the flat one (Demaine, Demaine, Hart, Price, Tachi 2011)."""
    cp = read("origami_simulator/hypar.svg")
    with pytest.raises(NotRigidlyFoldable) as info:
        fold(cp, PERCENT, rigid_facets=True)
    assert info.value.vertex in set(cp.interior_vertices.tolist())


# ----------------------------------------------------------------------- CLI
def fabkit(*args):
    return subprocess.run([sys.executable, "-m", "fabkit", *map(str, args)], capture_output=True, text=True)


def test_cli_folds_an_svg_and_refuses_the_square_twist(tmp_path):
    out = tmp_path / "hypar.fold"
    result = fabkit("fold", DATA / "origami_simulator/hypar.svg", "--percent", 30, "-o", out)
    assert result.returncode == 0, result.stderr
    cp = read("origami_simulator/hypar.svg")
    data = load_fold(out)
    assert data["frame_classes"] == ["foldedForm"] and data["fabkit:percent"] == pytest.approx(PERCENT)
    coords = np.asarray(data["vertices_coords"], dtype=float)
    assert coords.shape == (cp.num_vertices, 3) and np.ptp(coords[:, 2]) > 0.0  # folded, not flat
    angles = np.radians(data["edges_foldAngle"])
    moved = np.isin(cp.edges_assignment, ["M", "V"]) & (np.abs(angles) > MOVED)
    np.testing.assert_array_equal(np.sign(angles[moved]), np.sign(cp.edges_foldAngle[moved]))

    refused = tmp_path / "twist.fold"
    result = fabkit("fold", DATA / "origami_simulator/square_twist.svg", "--percent", 30, "-o", refused)
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert "no rigid motion" in lines[0] and "vertex" in lines[0]
    assert not refused.exists()

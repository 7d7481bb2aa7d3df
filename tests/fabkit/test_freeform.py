"""Freeform origami (issue 12): constraints and their Jacobian, steps, repair, design.

Oracles: finite differences for every Jacobian; closed forms (a right-angle corner, a
quad bent by a known angle, a sphere's distance); the rigid simulator's fold angles
and its refusal of the drawings before repair; fabkit.checks' Kawasaki on the
repaired pattern; the rigid Jacobian's nullity (6 rigid motions + 1 fold).
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from fabkit import checks, rigid
from fabkit.errors import InputError, InvalidPattern, NotRigidlyFoldable
from fabkit.freeform import (
    System,
    build_mesh,
    design,
    drag_driver,
    make_options,
    parse_drag,
    parse_surface,
    repair,
    rigidity_nullity,
    run,
)
from fabkit.freeform.constraints import corner_angles, fold_angles, triple_products
from fabkit.model import CreasePattern
from fabkit.patterns import miura


def fd_jacobian(f, x, h=1e-6):
    cols = []
    for i in range(len(x)):
        e = np.zeros(len(x))
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.column_stack(cols)


def rotated_rounded(cp, size=10.0, decimals=3, degrees=17.0):
    """The drawing scaled to ``size`` across, turned (so that every coordinate rounds), rounded."""
    xy = cp.vertices_coords
    th = np.radians(degrees)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return cp.with_changes(vertices_coords=np.round(xy @ rot.T * (size / np.ptp(xy, axis=0).max()), decimals))


def jittered(cp, share=1e-3, seed=0):
    xy = cp.vertices_coords
    size = np.ptp(xy, axis=0).max()
    rng = np.random.default_rng(seed)
    return cp.with_changes(vertices_coords=xy + rng.uniform(-1, 1, xy.shape) * share * size), share * size


# ------------------------------------------------------------- kernels
def test_corner_angle_gradient_closed_form():
    X = np.array([[0.0, 0, 0], [2.0, 0, 0], [0, 3.0, 0]])
    angle, ga, gb = corner_angles(X, np.array([0]), np.array([1]), np.array([2]))
    assert angle[0] == pytest.approx(np.pi / 2)
    # moving a toward b's side closes the angle at rate 1/|u|; b away from a opens it at 1/|w|
    assert np.allclose(ga[0], [0, -1 / 2, 0])
    assert np.allclose(gb[0], [-1 / 3, 0, 0])


def test_triple_product_is_sine_of_bend():
    """A unit square bent along its diagonal by rho: triple / (4 A A / |e|) = sin(rho)."""
    for rho in (0.0, 0.3, -1.1):
        # diagonal 0-1 along x, apexes at distance h either side, the right one bent up by rho
        h = 1 / np.sqrt(2)
        X = np.array([[0, 0, 0], [np.sqrt(2), 0, 0], [h, h, 0], [h, -h * np.cos(rho), h * np.sin(rho)]])
        cp = CreasePattern(X[:, :2] * [1, 1] + [0, 0], [[0, 1], [1, 2], [2, 0], [0, 3], [3, 1]], ["F", "B", "B", "B", "B"])
        quads = np.array([[0, 1, 2, 3]])
        det, _ = triple_products(X, quads)
        scale = 4 * 0.5 * 0.5 / np.sqrt(2)
        assert det[0] / scale == pytest.approx(np.sin(rho), abs=1e-12)
        angle, _ = fold_angles(X, quads)
        assert angle[0] == pytest.approx(rho, abs=1e-12)
        assert cp.num_faces == 2


def test_fold_angles_match_the_rigid_simulator():
    cp = miura(rows=3, cols=3)
    state = rigid.fold(cp, percent=40).final
    mesh = build_mesh(cp)
    angle, _ = fold_angles(state.vertices_coords, mesh.crease_quads)
    assert np.abs(angle - state.edges_foldAngle[mesh.crease_edges]).max() < 1e-12
    assert np.abs(angle).max() > 0.5  # folded for real


def test_fold_angle_gradient_by_finite_differences():
    cp = miura(rows=2, cols=2)
    mesh = build_mesh(cp)
    X = rigid.fold(cp, percent=50).final.vertices_coords + np.random.default_rng(3).normal(size=(cp.num_vertices, 3))
    _, g = fold_angles(X, mesh.crease_quads)
    for q in range(len(mesh.crease_quads)):
        quad = mesh.crease_quads[q : q + 1]
        f = lambda x: fold_angles(x.reshape(-1, 3), quad)[0]  # noqa: E731
        J = fd_jacobian(f, X.ravel())
        dense = np.zeros((1, X.size))
        for k, v in enumerate(quad[0]):
            dense[0, 3 * v : 3 * v + 3] = g[q, k]
        assert np.abs(J - dense).max() < 1e-7


# ------------------------------------------------------------ the system
def test_jacobian_by_finite_differences_with_every_option():
    cp = miura(rows=3, cols=3)
    mesh = build_mesh(cp)
    opts = make_options(
        cp.num_vertices,
        pins=[0],
        pin_positions=[[1.0, 2.0, 3.0]],
        planes=[(3, [0, 0, 1], 1.0)],
        glue=[[1, 2]],
        mirror=([1, 0.2, 0], 0.5, [[4, 5], [6, 6]]),
        length_edges=[0, 1],
        lengths=[10.0, 20.0],
    )
    import dataclasses

    # two fold angles held (the active bounds of fabkit.freeform.bounds)
    opts = dataclasses.replace(opts, angle_rows=np.array([0, 3]), angle_values=np.array([0.1, -0.2]))
    system = System(mesh, opts)
    x = rigid.fold(cp, percent=40).final.vertices_coords.ravel()
    x = x + np.random.default_rng(1).normal(size=x.shape) * 2
    r, J = system.evaluate(x)
    counts = system.counts()
    assert J.shape == (sum(counts.values()), x.size) == (len(r), 3 * cp.num_vertices)
    assert counts == {"developability": 4, "flat_foldability": 4, "planarity": 9, "pins": 3, "planes": 1,
                      "glue": 3, "mirror": 4, "lengths": 2, "angles": 2}
    rho, _ = fold_angles(x.reshape(-1, 3), mesh.crease_quads[[0, 3]])
    assert np.allclose(r[-2:], rho - [0.1, -0.2])
    Jfd = fd_jacobian(system.residual, x)
    assert np.abs(Jfd - J.toarray()).max() < 1e-7 * max(1.0, np.abs(Jfd).max())


def test_residuals_vanish_on_a_rigid_fold_and_measure_kawasaki_flat():
    cp = miura(rows=3, cols=4)
    system = System(build_mesh(cp))
    state = rigid.fold(cp, percent=60).final
    assert max(system.families(system.residual(state.vertices_coords)).values()) < 1e-12
    # flat and drawn off Kawasaki: |F| is the alternating sum fabkit.checks measures (radians)
    bad = rotated_rounded(cp, decimals=2)
    flat = np.column_stack([bad.vertices_coords, np.zeros(bad.num_vertices)])
    s = System(build_mesh(bad))
    fam = s.families(s.residual(flat))
    assert fam["developability"] < 1e-12 and fam["planarity"] == 0.0
    assert fam["flat_foldability"] == pytest.approx(np.radians(checks.kawasaki(bad).worst), rel=1e-9)
    assert fam["flat_foldability"] > 1e-4


def test_options_refuse_bad_vertices():
    with pytest.raises(InputError, match="vertex 99"):
        make_options(10, pins=[99])
    with pytest.raises(InputError, match="zero normal"):
        make_options(10, planes=[(1, [0, 0, 0], 0.0)])
    with pytest.raises(InputError, match="vertex 12 does not exist"):
        parse_drag("12:1,2,3", 10)
    with pytest.raises(InputError, match="V:x,y,z"):
        parse_drag("1:2,3", 10)


# ------------------------------------------------------------------ repair
@pytest.mark.parametrize("kind", ["rounded", "jittered"])
def test_repair_makes_a_drawing_fold_rigidly(kind):
    cp = miura(rows=5, cols=4)
    if kind == "rounded":
        bad = rotated_rounded(cp)
        jitter = 0.5e-3 * np.sqrt(2)  # half a unit of the last decimal, both coordinates
    else:
        bad, step = jittered(cp)
        jitter = step * np.sqrt(2)
    assert checks.kawasaki(bad).worst > 1e-3
    with pytest.raises(NotRigidlyFoldable):
        rigid.fold(bad, percent=100)  # the drawing as drawn does not fold
    fixed = repair(bad)
    assert max(fixed.residuals.values()) < 1e-12
    assert fixed.max_move < 3 * jitter
    assert fixed.max_move > 0.1 * jitter  # it did move: a test that could fail
    assert checks.kawasaki(fixed.pattern, tolerance=np.radians(1e-9)).worst < 1e-9
    assert checks.maekawa(fixed.pattern).ok
    assert np.array_equal(fixed.pattern.edges_vertices, bad.edges_vertices)
    motion = rigid.fold(fixed.pattern, percent=100, frames=3)
    assert motion.percents[-1] == pytest.approx(100.0)
    for i in range(len(motion)):
        assert np.abs(rigid.residual(fixed.pattern, motion.state(i))).max() < 1e-11
        assert max(rigid.isometry_errors(motion.state(i)).values()) < 1e-9


def test_repair_refuses_odd_vertices():
    cp = miura(rows=2, cols=2)
    a = cp.edges_assignment.copy()
    interior = cp.interior_vertices[0]
    e = np.flatnonzero((cp.edges_vertices == interior).any(axis=1) & (a != "B"))[0]
    a[e] = "F"
    with pytest.raises(InvalidPattern, match="odd number of creases"):
        repair(cp.with_changes(edges_assignment=a))


# ------------------------------------------------------------------ design
def test_sphere_cap_fit_keeps_the_constraints_and_is_one_dof():
    cp = miura(rows=4, cols=4, a=10, b=10, angle=70)
    result = design(cp, target="sphere:60", steps=8)
    assert len(result.log.residuals) == 8 and not result.log.stopped
    assert result.worst_step_residual <= 1e-10
    assert max(result.log.residuals) <= 1e-10
    energies = result.log.energies
    assert energies[-1] < 0.5 * energies[0]
    assert result.rms_distance == pytest.approx(np.sqrt(2 * energies[-1] / cp.num_vertices), rel=1e-9)
    developed, state = result.pattern, result.state
    assert checks.kawasaki(developed, tolerance=np.radians(1e-9)).worst < 1e-9
    # the designed state is a rigid state of the developed pattern, with one DOF
    assert np.abs(rigid.residual(developed, state)).max() < 1e-11
    assert rigid.dof(developed, state) == 1
    system = System(build_mesh(developed))
    assert rigidity_nullity(system, state.vertices_coords) == 7
    flat = np.column_stack([developed.vertices_coords, np.zeros(developed.num_vertices)])
    assert rigidity_nullity(system, flat) > 7  # the flat sheet flexes out of plane to first order
    rigid.fold(developed, percent=100)


def test_drag_moves_the_vertex_and_pins_hold():
    cp = miura(rows=3, cols=3, a=10, b=10, angle=70)
    base = design(cp, target=None, steps=0)
    X = base.state.vertices_coords
    mesh = build_mesh(cp)
    v, pin = 5, 10
    opts = make_options(cp.num_vertices, pins=[pin], pin_positions=[X[pin]])
    system = System(mesh, opts)
    goal = X[v] + [0.0, 0.0, 4.0]
    gaps = []
    Y, log = run(system, X, drag_driver([v], [goal]), steps=10, max_move=0.1,
                 progress=lambda k, Z: gaps.append(np.linalg.norm(Z[v] - goal)))
    assert len(gaps) == 10 and (np.diff(gaps) < 0).all()
    assert gaps[-1] < 0.5 * np.linalg.norm(X[v] - goal)
    assert np.abs(Y[pin] - X[pin]).max() < 1e-10
    assert max(log.residuals) < 1e-10


def test_surfaces():
    s = parse_surface("sphere:5", [0, 0, 0])
    p = np.array([[0.0, 0, 1], [3.0, 0, -5]])
    assert np.allclose(s.distances(p), [1.0, 2.0])
    for text in ("hypar:0.1", "hyperboloid:2,3", "cylinder:4"):
        surf = parse_surface(text, [1, 2, 3])
        q = np.random.default_rng(0).normal(size=(20, 3)) + [1, 2, 3]
        f, _ = surf.implicit(surf.foot(q))
        assert np.abs(f).max() < 1e-9
    for bad in ("torus:1", "sphere:0", "hyperboloid:1", "hypar:0", "sphere:x"):
        with pytest.raises(InputError):
            parse_surface(bad, [0, 0, 0])


# --------------------------------------------------------------------- CLI
def fabkit(*args):
    return subprocess.run([sys.executable, "-m", "fabkit", *map(str, args)], capture_output=True, text=True)


def test_cli_fix_then_fold(tmp_path):
    from fabkit.io import write

    drawing = tmp_path / "drawing.fold"
    write(drawing, rotated_rounded(miura(rows=4, cols=4)))
    out = tmp_path / "fixed.fold"
    r = fabkit("freeform", drawing, "--fix", "-o", out)
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.strip().splitlines()) == 1 and "largest move" in r.stdout
    data = json.loads(out.read_text())
    assert data["frame_classes"] == ["foldedForm"]
    assert data["file_frames"][0]["frame_classes"] == ["creasePattern"]
    r = fabkit("fold", out, "--percent", "100", "-o", tmp_path / "folded.fold")
    assert r.returncode == 0, r.stderr
    # a design: the developed pattern folds on from its designed rest state
    designed = tmp_path / "designed.fold"
    r = fabkit("freeform", drawing, "--target", "hypar:0.05", "--steps", "4", "-o", designed)
    assert r.returncode == 0, r.stderr
    assert "RMS distance to hypar:0.05" in r.stdout and "4 steps" in r.stdout
    r = fabkit("fold", designed, "--percent", "100", "-o", tmp_path / "designed_folded.fold")
    assert r.returncode == 0, r.stderr
    for args, fragment in (
        (["--target", "torus:3"], "unknown surface"),
        (["--drag", "99:1,2,3"], "vertex 99"),
        ([], "nothing to do"),
        (["--fix", "--percent", "0"], "--percent"),
    ):
        r = fabkit("freeform", drawing, *args, "-o", tmp_path / "bad.fold")
        assert r.returncode == 2 and "Traceback" not in r.stderr
        lines = [l for l in r.stderr.splitlines() if l.strip()]
        assert len(lines) == 1 and fragment in lines[0], r.stderr
        assert not (tmp_path / "bad.fold").exists()


def test_mesh_target(tmp_path):
    from fabkit.freeform.targets import closest_on_triangles, read_obj_mesh

    rng = np.random.default_rng(0)
    a, b, c, p = (rng.normal(size=(200, 3)) for _ in range(4))
    q = closest_on_triangles(p, a, b, c)
    d = np.linalg.norm(q - p, axis=1)
    sampled = np.full(200, np.inf)
    for u in np.linspace(0, 1, 41):
        for v in np.linspace(0, 1 - u, max(2, int(41 * (1 - u)))):
            sampled = np.minimum(sampled, np.linalg.norm(a + (b - a) * u + (c - a) * v - p, axis=1))
    assert (d <= sampled + 1e-12).all() and (sampled - d).max() < 0.05
    # a plane z = 2 as an OBJ: distances are |z - 2|, and a design pulls the sheet onto it
    obj = tmp_path / "plane.obj"
    obj.write_text("v -500 -500 2\nv 500 -500 2\nv 500 500 2\nv -500 500 2\nf 1 2 3 4\n")
    plane = read_obj_mesh(str(obj))
    pts = rng.normal(size=(30, 3)) * 10
    assert np.allclose(plane.distances(pts), np.abs(pts[:, 2] - 2))
    cp = miura(rows=3, cols=3, a=10, b=10, angle=70)
    result = design(cp, target=str(obj), steps=6)
    assert result.worst_step_residual <= 1e-10
    assert result.log.energies[-1] < result.log.energies[0]
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(InputError, match="line 2"):
        read_obj_mesh(str(bad))


# ------------------------------------------------- fold-angle bounds (active set)
def _unfold_past_flat(mesh, amount=1.0):
    """Drive every crease against its assignment: on and on, through flat to the other sign."""
    target = np.sign(mesh.triangulated.edges_foldAngle[mesh.crease_edges])

    def drive(X):
        _, g = fold_angles(X, mesh.crease_quads)
        d = np.zeros_like(X)
        np.add.at(d, mesh.crease_quads.ravel(), (-amount * target[:, None, None] * g).reshape(-1, 3))
        return d

    return drive, target


def test_sign_bounds_keep_mountains_and_valleys():
    """Developability alone lets a Miura sheet unfold through flat: driven 60 steps against its
    assignment, creases flip sign. With the M/V signs as active-set inequalities (margin 0.05 rad)
    no crease flips, the ones that reach the bound sit on it exactly, and every step keeps G."""
    from fabkit.freeform.bounds import sign_bounds

    cp = miura(rows=3, cols=3)
    mesh = build_mesh(cp)
    X0 = rigid.fold(cp, percent=20).final.vertices_coords
    system = System(mesh, flat_foldable=False, planar=False)
    drive, target = _unfold_past_flat(mesh)
    X, log = run(system, X0, drive, steps=60, max_move=0.3)
    rho, _ = fold_angles(X, mesh.crease_quads)
    assert (np.sign(rho) != target).sum() > 0  # without the bounds the step flips creases

    bounds = sign_bounds(mesh, margin=0.05)
    X, log = run(system, X0, drive, steps=60, max_move=0.3, bounds=bounds)
    rho, _ = fold_angles(X, mesh.crease_quads)
    assert (np.sign(rho) == target).all()
    assert (target * rho).min() >= 0.05 - 1e-10
    assert max(log.residuals) <= 1e-10 and log.held[-1] > 0
    on_bound = np.abs(np.abs(rho) - 0.05) < 1e-10
    assert on_bound.sum() >= log.held[-1]
    assert np.abs(system.residual(X.ravel())).max() <= 1e-10

    # the drive reversed (fold on): the multipliers release every held bound
    X2, log2 = run(system, X, _unfold_past_flat(mesh, -1.0)[0], steps=5, max_move=0.3, bounds=bounds)
    assert log2.held[-1] == 0
    rho2, _ = fold_angles(X2, mesh.crease_quads)
    assert (target * rho2).min() > 0.05 + 1e-6


def test_sign_bounds_refuse_a_bad_range():
    from fabkit.freeform.bounds import sign_bounds

    with pytest.raises(InputError, match="margin"):
        sign_bounds(build_mesh(miura(rows=2, cols=2)), margin=0.5, limit=0.2)


# ------------------------------------------------------------ examples
def test_resch_tucks_are_glued_and_the_top_attracted():
    """Generalized Ron Resch: the three side midpoints of each tuck triangle meet in one point
    at every step, G holds, the top surface comes nearer the sphere; the developed pattern
    keeps every triangle's shape (isometry of each face, folded vs developed)."""
    from fabkit.freeform.examples import resch_design, resch_tucks, top_surface
    from fabkit.patterns import resch

    cp = resch(rows=2, cols=2)
    tucks = resch_tucks(cp)
    assert tucks.shape == (6, 3)
    # a tuck's midpoints are the three valley ends of a centroid, size / (2 sqrt 3) away
    c = cp.vertices_coords
    for t in tucks:
        centre = c[t].mean(axis=0)
        assert np.allclose(np.linalg.norm(c[t] - centre, axis=1), 40.0 / (2 * np.sqrt(3)))
    result = resch_design(cp, target="sphere:1", steps=8)
    assert result.worst_step_residual <= 1e-10 and len(result.log.residuals) == 8
    X = result.X
    assert np.abs(X[tucks] - X[tucks[:, :1]]).max() <= 1e-10 * result.mesh.size
    e = result.log.energies
    assert e[-1] < 0.8 * e[0]
    # the top surface is every vertex but the tucks' centres (the midpoints' centroids)
    hidden = np.setdiff1d(np.arange(cp.num_vertices), top_surface(cp))
    centres = c[tucks].mean(axis=1)
    assert len(hidden) == 6
    assert np.abs(np.sort(c[hidden], axis=0) - np.sort(centres, axis=0)).max() < 1e-9
    faces = result.pattern.faces_vertices
    flat = np.column_stack([result.pattern.vertices_coords, np.zeros(cp.num_vertices)])
    for f in faces:
        f = f[f >= 0]
        d3 = np.linalg.norm(X[f][:, None] - X[f][None], axis=2)
        d2 = np.linalg.norm(flat[f][:, None] - flat[f][None], axis=2)
        assert np.abs(d3 - d2).max() < 1e-8


def test_waterbomb_attracted_keeps_every_constraint():
    from fabkit.freeform.examples import waterbomb_design
    from fabkit.patterns import waterbomb

    result = waterbomb_design(waterbomb(rows=2, cols=2), target="sphere:1", steps=8)
    assert result.worst_step_residual <= 1e-10
    assert set(result.residuals) == {"developability", "flat_foldability", "planarity"}
    assert result.log.energies[-1] < 0.5 * result.log.energies[0]
    assert checks.kawasaki(result.pattern, tolerance=1e-9).worst < 1e-7


def test_crumpled_paper_keeps_its_perimeter():
    """Random interior displacements, projected: G <= 1e-10 at every step, every boundary edge
    at its flat length, the developed sheet's perimeter that of the square; really crumpled."""
    from fabkit.freeform.examples import crumpled, grid_sheet

    cp = grid_sheet(5, size=100.0)
    assert cp.num_faces == 50 and len(cp.interior_vertices) == 16
    result = crumpled(cp, steps=12, seed=1)
    assert result.worst_step_residual <= 1e-10 and len(result.log.residuals) == 12
    assert result.residuals["developability"] <= 1e-10
    X = result.X
    ev = cp.edges_vertices[cp.boundary_edges]
    assert np.abs(np.linalg.norm(X[ev[:, 1]] - X[ev[:, 0]], axis=1) - 20.0).max() < 1e-9
    assert result.pattern.edges_length[cp.boundary_edges].sum() == pytest.approx(400.0, abs=1e-8)
    rho, _ = fold_angles(X, result.mesh.crease_quads)
    assert np.abs(rho).max() > 0.2
    # a different seed, a different crumple
    other = crumpled(cp, steps=12, seed=2)
    assert np.abs(other.X - X).max() > 1.0


def test_cli_png_and_keep_signs(tmp_path):
    from fabkit.io import write

    src = tmp_path / "m.fold"
    write(src, miura(rows=3, cols=3, a=10.0, b=10.0, angle=70.0))
    out, png = tmp_path / "s.fold", tmp_path / "s.png"
    run_ = fabkit("freeform", src, "--target", "hypar:0.01", "--steps", "3", "--keep-signs", "1", "-o", out, "--png", png)
    assert run_.returncode == 0, run_.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.exists()
    assert "fold-angle bounds held" in run_.stdout
    bad = fabkit("freeform", src, "--target", "hypar:0.01", "-o", out, "--png", tmp_path / "s.gif")
    assert bad.returncode == 2 and "--png" in bad.stderr and "Traceback" not in bad.stderr
    bad = fabkit("freeform", src, "--target", "hypar:0.01", "-o", out, "--keep-signs", "-3")
    assert bad.returncode == 2 and "--keep-signs" in bad.stderr


# ------------------------------------------------------- edge collapse
def _split_vertex(kinds_a, kinds_b, e=1e-4):
    """A degree-4 vertex split in two, a = (0, 0) and b = (e, 0), joined by a short crease:
    triangles a-b-T and b-a-Bt have area e / 2. kinds_a: (ab, aT, aL, aBt), kinds_b: (bT, bR, bBt)."""
    xy = [[0, 0], [e, 0], [0, 1], [0, -1], [-1, 0], [1, 0]]  # a b T Bt L R
    edges = [[0, 1], [0, 2], [0, 4], [0, 3], [1, 2], [1, 5], [1, 3], [2, 4], [4, 3], [3, 5], [5, 2]]
    kinds = [*kinds_a, *kinds_b, "B", "B", "B", "B"]
    return CreasePattern(np.array(xy, dtype=float), edges, kinds)


def test_edge_collapse_keeps_maekawa_or_refuses():
    from fabkit.freeform.collapse import collapse_degenerate

    cp = _split_vertex("MMMV", "MMV")
    assert checks.maekawa(cp).worst == 0
    X = np.column_stack([cp.vertices_coords, np.zeros(6)])
    out, Y, done = collapse_degenerate(cp, X, rel_area=1e-3)
    assert done == [(0, 1)]
    assert out.num_vertices == 5 and out.num_edges == 8 and out.num_faces == 4
    assert list(out.interior_vertices) == [0]
    assert sorted(out.edges_assignment[(out.edges_vertices == 0).any(axis=1)]) == ["M", "M", "M", "V"]
    assert checks.maekawa(out).worst == 0
    assert np.allclose(Y[0], [5e-5, 0, 0]) and np.allclose(out.vertices_coords[0], [5e-5, 0])
    # nothing small: nothing collapsed
    assert collapse_degenerate(out, Y, rel_area=1e-3)[2] == []
    # a mountain and a valley would become one crease
    with pytest.raises(InvalidPattern, match="mountain and a valley"):
        collapse_degenerate(_split_vertex("MMMV", "MMM"), X, rel_area=1e-3)
    # four mountains at the merged vertex: M - V = 4
    with pytest.raises(InvalidPattern, match="M - V = 4"):
        collapse_degenerate(_split_vertex("VMMM", "MMM"), X, rel_area=1e-3)


def test_design_collapses_a_squeezed_triangle_and_goes_on():
    """Dragging interior vertex 9 of a 3 x 3 Miura onto vertex 12 (across a facet diagonal)
    squeezes the triangles on that diagonal flat: the design collapses it (12 merges into 9)
    and finishes its steps on the triangulated sheet, Maekawa and Kawasaki held."""
    from fabkit.freeform.repair import exact_start

    cp = miura(rows=3, cols=3, a=10.0, b=10.0, angle=70.0)
    mesh = build_mesh(cp)
    X = exact_start(mesh, System(mesh)).reshape(-1, 3)
    result = design(cp, drags=[(9, X[12])], steps=40)
    assert result.collapsed == ((9, 12),)
    assert result.pattern.num_vertices == cp.num_vertices - 1 and result.vertex_map[12] == 9
    assert len(result.log.residuals) == 40 and not result.log.stopped
    assert result.worst_step_residual <= 1e-10 and max(result.residuals.values()) <= 1e-10
    assert checks.maekawa(result.pattern).worst == 0
    assert checks.kawasaki(result.pattern, tolerance=1e-9).worst < 1e-9
    assert len(result.pattern.interior_vertices) == 3


def test_design_keeps_a_fold_angle_range():
    """A sphere fit of a 4 x 4 Miura unfolds some creases to 0.081 rad; with
    ``keep_signs=0.1`` none goes below 0.1 rad (held at the bound), residuals kept."""
    cp = miura(rows=4, cols=4, a=10.0, b=10.0, angle=70.0)
    size = np.linalg.norm(np.ptp(cp.vertices_coords, axis=0))
    target = f"sphere:{0.5 * size}"

    def least(result):
        m = build_mesh(result.pattern)
        rho, _ = fold_angles(result.state.vertices_coords, m.crease_quads)
        return (np.sign(result.pattern.edges_foldAngle[m.crease_edges]) * rho).min()

    free = design(cp, target=target, steps=20)
    assert least(free) < 0.09
    kept = design(cp, target=target, steps=20, keep_signs=0.1)
    assert least(kept) >= 0.1 - 1e-9 and kept.log.held[-1] > 0
    assert kept.worst_step_residual <= 1e-10
    assert kept.rms_distance < 1.5 * free.rms_distance

"""Rigid origami simulation: closed forms, first principles, refusals.

Degree-4 relations are Tachi's lecture ("Rigid Origami"); face congruence and loop
closure are checked on positions built independently of the constraint solver.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from fabkit.errors import FabkitError, InputError, InvalidPattern, NotRigidlyFoldable
from fabkit.model import CreasePattern
from fabkit.patterns import miura
from fabkit.patterns.vertex import single_vertex
from fabkit.rigid import (
    closure_error,
    constraint_jacobian,
    dof,
    fold,
    folded_state,
    isometry_errors,
    linkage,
    project,
    residual,
)
from fabkit.rigid.generators import (
    crossing_lines,
    generalized_miura,
    tachi_miura_tube,
    tripod_shell,
    voss_vertex,
)

from .builders import valley_fold_square

CREASES = list("MV")


# ------------------------------------------------------------------ helpers
def degree4_relation_errors(cp: CreasePattern, angles: np.ndarray) -> dict[str, float]:
    """Worst errors of the flat-foldable degree-4 relations at every interior vertex.

    Labels each vertex as in the lecture: e0, e2 the opposite pair with equal fold
    angles, e1 the crease of the other pair that agrees with them in assignment
    (e3 is the minority), counter-clockwise; theta0 = sector(e0, e1),
    theta1 = sector(e1, e2). Then rho0 = rho2, rho1 = -rho3 and
    tan(rho0/2) = sqrt((1 + cos(theta0 - theta1)) / (1 + cos(theta0 + theta1))) tan(rho1/2).
    """
    fans = cp.vertex_fans
    worst = {"equal": 0.0, "opposite": 0.0, "tan": 0.0, "vertices": 0}
    for v in cp.interior_vertices:
        sl = fans.of(int(v))
        e = fans.edges[sl]
        assert len(e) == 4
        a = cp.edges_assignment[e]
        sectors = fans.sector_angles[sl]
        i0 = next(i for i in range(4) if a[i] == a[(i + 2) % 4] and a[(i + 1) % 4] != a[(i + 3) % 4])
        if a[(i0 + 1) % 4] != a[i0]:
            i0 = (i0 + 2) % 4  # make e1 (after e0) the non-minority crease
        r = angles[e[[(i0 + k) % 4 for k in range(4)]]]
        t0, t1 = sectors[i0], sectors[(i0 + 1) % 4]
        K = np.sqrt((1 + np.cos(t0 - t1)) / (1 + np.cos(t0 + t1)))
        worst["equal"] = max(worst["equal"], abs(r[0] - r[2]))
        worst["opposite"] = max(worst["opposite"], abs(r[1] + r[3]))
        worst["tan"] = max(worst["tan"], abs(np.tan(r[0] / 2) - K * np.tan(r[1] / 2)) / (1 + abs(np.tan(r[0] / 2))))
        worst["vertices"] += 1
    return worst


def assert_rigid(state, tol: float = 1e-9) -> None:
    err = isometry_errors(state)
    assert err["edge"] < tol and err["diagonal"] < tol, err
    assert err["planarity"] < tol, err


def assert_signs(cp: CreasePattern, angles: np.ndarray) -> None:
    crease = np.isin(cp.edges_assignment, CREASES)
    target = cp.edges_foldAngle[crease]
    got = angles[crease]
    assert np.all(np.sign(got) == np.sign(target)), "a crease folds against its assignment"


def annulus(n: int = 4, hole: int = 2, size: float = 10.0, seed: int = 1) -> CreasePattern:
    """A triangulated square frame: an n x n grid of squares without the central hole x hole.

    Interior vertices jittered (generic); each square split along a diagonal.
    """
    rng = np.random.default_rng(seed)
    lo, hi = (n - hole) // 2, (n - hole) // 2 + hole
    idx = {}
    pts = []
    for y in range(n + 1):
        for x in range(n + 1):
            if lo < x < hi and lo < y < hi:
                continue
            idx[(x, y)] = len(pts)
            pts.append([x * size, y * size])
    pts = np.array(pts, dtype=float)
    tris = []
    for y in range(n):
        for x in range(n):
            if lo <= x < hi and lo <= y < hi:
                continue
            a, b, c, d = idx[(x, y)], idx[(x + 1, y)], idx[(x + 1, y + 1)], idx[(x, y + 1)]
            tris += [[a, b, c], [a, c, d]] if (x + y) % 2 else [[a, b, d], [b, c, d]]
    sides = np.sort(np.concatenate([np.array(tris)[:, [0, 1]], np.array(tris)[:, [1, 2]], np.array(tris)[:, [2, 0]]]), axis=1)
    edges, counts = np.unique(sides, axis=0, return_counts=True)
    boundary_v = np.zeros(len(pts), dtype=bool)
    boundary_v[edges[counts == 1].ravel()] = True
    pts[~boundary_v] += rng.uniform(-0.2, 0.2, size=(int((~boundary_v).sum()), 2)) * size
    assign = np.where(counts == 1, "B", "V")
    return CreasePattern(pts, edges, assign, None, tris)


def square_twist(alpha: float = 20.0, side: float = 20.0, half: float = 50.0) -> CreasePattern:
    """A square twist: a central square turned by ``alpha`` degrees, four pleats to a square sheet.

    Every vertex is flat-foldable (sectors 90, 90 + alpha, 90, 90 - alpha) and the
    assignment is valid (big-little-big); with rigid quads it is known not to fold.
    """
    a = np.radians(alpha)
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = (turn @ (np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]]).T * side / 2)).T
    verts = [tuple(p) for p in corners]
    edges = [(k, (k + 1) % 4) for k in range(4)]
    assign = ["V"] * 4
    for k in range(4):
        t = corners[(k + 1) % 4] - corners[k]
        t /= np.linalg.norm(t)
        d = turn @ np.array([t[1], -t[0]])  # outward normal of side k, turned by alpha
        for corner, letter in ((k, "M"), ((k + 1) % 4, "V")):
            p = corners[corner]
            s = min((b - p[i]) / d[i] for i in range(2) for b in (-half, half) if abs(d[i]) > 1e-12 and (b - p[i]) / d[i] > 0)
            verts.append(tuple(p + s * d))
            edges.append((corner, len(verts) - 1))
            assign.append(letter)
    verts += [(half, half), (-half, half), (-half, -half), (half, -half)]
    V = np.array(verts)
    rim = np.arange(4, len(V))
    rim = rim[np.argsort(np.arctan2(V[rim, 1], V[rim, 0]))]
    for i in range(len(rim)):
        edges.append((int(rim[i]), int(rim[(i + 1) % len(rim)])))
        assign.append("B")
    return CreasePattern(V, edges, assign)


# ------------------------------------------------------------- positions
def test_valley_fold_positions_match_closed_form():
    cp, expected = valley_fold_square(2.0, np.radians(70))
    angles = np.where(cp.edges_assignment == "V", np.radians(70), 0.0)
    state = folded_state(cp, angles)
    # the root face keeps its place; compare up to the rigid motion that fixes the left half
    got = state.vertices_coords
    left = [0, 1, 4, 5]
    if np.allclose(got[left], expected[left]):
        np.testing.assert_allclose(got, expected, atol=1e-12)
    else:  # root is the right half: the left half moved instead; distances must agree
        d_got = np.linalg.norm(got[:, None] - got[None], axis=-1)
        d_exp = np.linalg.norm(expected[:, None] - expected[None], axis=-1)
        np.testing.assert_allclose(d_got, d_exp, atol=1e-12)
    assert residual(cp, angles).size == 0  # no interior vertex: nothing to close


def test_jacobian_matches_finite_differences_at_a_closed_state():
    cp = miura(3, 4, a=15, b=20, angle=65)
    state = fold(cp, 40).final
    lk = linkage(cp)
    x = lk.to_variables(state.edges_foldAngle)
    J = constraint_jacobian(cp, state).toarray()
    h = 1e-6
    fd = np.column_stack([(lk.residual(x + h * e) - lk.residual(x - h * e)) / (2 * h) for e in np.eye(len(x))])
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_jacobian_columns_are_folded_edge_directions():
    """Per vertex the columns equal the folded unit edge directions up to one rotation."""
    cp = miura(3, 3, a=20, b=20, angle=60)
    state = fold(cp, 60).final
    lk = linkage(cp)
    J = constraint_jacobian(cp, state).toarray()
    p = state.vertices_coords
    col = {int(e): i for i, e in enumerate(lk.variable_edges)}
    for loop, v in enumerate(lk.loop_vertices):
        fan = cp.vertex_fans.of(int(v))
        edges, others = cp.vertex_fans.edges[fan], cp.vertex_fans.neighbors[fan]
        block = J[3 * loop : 3 * loop + 3][:, [col[int(e)] for e in edges]]
        dirs = (p[others] - p[v]) / np.linalg.norm(p[others] - p[v], axis=1)[:, None]
        np.testing.assert_allclose(block.T @ block, dirs @ dirs.T, atol=1e-10)  # same Gram: a rotation apart
        assert np.linalg.det(np.linalg.lstsq(dirs, block.T, rcond=None)[0]) == pytest.approx(1.0, abs=1e-9)


# --------------------------------------------------------------- Miura-ori
@pytest.mark.parametrize("percent", [50.0, 95.0])
def test_miura_fold_is_rigid_and_keeps_the_degree4_relation(percent):
    cp = miura(6, 7, a=16, b=20, angle=62)
    motion = fold(cp, percent, frames=5)
    np.testing.assert_allclose(motion.percents, percent * np.arange(1, 6) / 5)
    crease = np.isin(cp.edges_assignment, CREASES)
    for k in range(len(motion)):
        state = motion.state(k)
        assert_rigid(state)
        assert closure_error(cp, state.edges_foldAngle) < 1e-9
        assert_signs(cp, state.edges_foldAngle)
        rel = degree4_relation_errors(cp, state.edges_foldAngle)
        assert rel["vertices"] == 5 * 6
        assert rel["equal"] < 1e-9 and rel["opposite"] < 1e-9 and rel["tan"] < 1e-9, rel
        # percent: the crease furthest along is exactly at the frame's percent
        progress = np.max(state.edges_foldAngle[crease] / cp.edges_foldAngle[crease])
        assert progress == pytest.approx(motion.percents[k] / 100, abs=1e-9)


def test_miura_closed_form_fold_angles():
    """Uniform Miura: tan(rho_zigzag/2) = tan(rho_straight/2) / cos(angle); at 50% the zigzags are at 90 deg."""
    cp = miura(4, 4, a=20, b=20, angle=60)
    a = fold(cp, 50).final.edges_foldAngle
    v = cp.edges_vertices
    zigzag = np.isin(cp.edges_assignment, CREASES) & (v[:, 1] - v[:, 0] == 5)
    straight = np.isin(cp.edges_assignment, CREASES) & ~zigzag
    np.testing.assert_allclose(np.abs(a[zigzag]), np.pi / 2, atol=1e-10)
    np.testing.assert_allclose(np.abs(np.tan(a[straight] / 2)), np.cos(np.radians(60)) * np.tan(np.pi / 4), atol=1e-10)


def test_generalized_miura_is_one_dof_with_proportional_half_angle_tangents():
    cp = generalized_miura([20, 26, 18, 30], [14, 11, 17, 12, 15], [55, 63, 71, 58, 66])
    motion = fold(cp, 90, frames=6)
    crease = np.isin(cp.edges_assignment, CREASES)
    t = np.tan(motion.edges_foldAngle[:, crease] / 2)  # (frames, creases)
    lam = t / t[0]  # lecture: tan(rho_i(t)/2) = lambda(t) tan(rho_i(t0)/2)
    np.testing.assert_allclose(lam, lam[:, :1] * np.ones_like(lam), rtol=1e-8)
    for k in range(len(motion)):
        assert_rigid(motion.state(k))
        rel = degree4_relation_errors(cp, motion.edges_foldAngle[k])
        assert rel["tan"] < 1e-9 and rel["equal"] < 1e-9 and rel["opposite"] < 1e-9
    assert dof(cp, motion.final) == 1
    flat_in, flat_out = len(cp.interior_edges), len(cp.interior_vertices)
    assert dof(cp, np.zeros(cp.num_edges)) == flat_in - 2 * flat_out  # first-order DOF of the flat sheet


def test_miura_from_flat_follows_the_miura_mode():
    """All creases free, driven only toward their targets: the motion is the Miura mode
    (every crease folds as assigned), not a single straight-line fold or another branch."""
    cp = miura(10, 10, a=20, b=20, angle=60)
    motion = fold(cp, 90, frames=9)
    for k in range(len(motion)):
        assert_signs(cp, motion.edges_foldAngle[k])
        assert degree4_relation_errors(cp, motion.edges_foldAngle[k])["tan"] < 1e-9


def test_single_driver_crease_still_folds_the_miura_mode():
    cp = miura(6, 6, a=20, b=20, angle=60)
    v = cp.edges_vertices
    zigzag = np.flatnonzero(np.isin(cp.edges_assignment, CREASES) & (v[:, 1] - v[:, 0] == 7))
    driver = int(zigzag[len(zigzag) // 2])
    motion = fold(cp, 80, frames=4, drive=[driver])
    for k in range(len(motion)):
        assert_signs(cp, motion.edges_foldAngle[k])
        assert_rigid(motion.state(k))


@settings(max_examples=6, deadline=None)
@given(
    widths=st.lists(st.floats(15, 30), min_size=2, max_size=4),
    heights=st.lists(st.floats(8, 15), min_size=2, max_size=4),
    angle=st.floats(50, 72),
    spread=st.floats(0, 12),
    percent=st.floats(5, 97),
)
def test_any_generalized_miura_folds_rigidly(widths, heights, angle, spread, percent):
    angles = angle + spread * np.linspace(-0.5, 0.5, len(widths) + 1)
    cp = generalized_miura(widths, heights, angles)
    state = fold(cp, percent).final
    assert_rigid(state)
    assert_signs(cp, state.edges_foldAngle)
    assert degree4_relation_errors(cp, state.edges_foldAngle)["tan"] < 1e-9


# ------------------------------------------------- eggbox and Voss vertex
def test_developable_eggbox_folds_one_family_at_a_time():
    """Two straight lines crossing on a flat sheet: Rot(a, alpha) b = b forces alpha = 0."""
    cp = crossing_lines(3, 3, 20, 20, 60)
    a = fold(cp, 50).final.edges_foldAngle
    fam_a, fam_b = np.abs(a[cp.edges_assignment == "M"]), np.abs(a[cp.edges_assignment == "V"])
    assert min(fam_a.max(), fam_b.max()) < 1e-9 < max(fam_a.max(), fam_b.max())


def test_voss_vertex_keeps_the_cot_relation():
    """Eggbox (discrete Voss) vertex, sectors (t0, t1, t0, t1) summing below 360 (a cone glued
    by a seam): rho0 = rho2, rho1 = rho3 and tan(rho0/2) = K cot(rho1/2) along the motion.

    Measured K = sqrt((1 + cos(t0 + t1)) / (1 + cos(t0 - t1))), the reciprocal of the
    lecture's printed factor; the limit decides: as the cone flattens (t0 + t1 -> 180)
    the symmetric state (rho0 = rho1) must flatten too, i.e. tan^2(rho/2) = K -> 0.
    """
    t0, t1 = np.radians(60), np.radians(80)
    cp = voss_vertex(60, 80)
    K = np.sqrt((1 + np.cos(t0 + t1)) / (1 + np.cos(t0 - t1)))
    motion = fold(cp, 95, frames=6)
    for k in range(len(motion)):
        r = motion.edges_foldAngle[k]
        r0, r1, r2, r3 = r[0], r[1], r[2], r[3]
        assert r[4] == r0  # the glued copy of crease 0
        assert abs(r0 - r2) < 1e-10 and abs(r1 - r3) < 1e-10
        assert np.tan(r0 / 2) == pytest.approx(K / np.tan(r1 / 2), rel=1e-10)
        assert closure_error(cp, r) < 1e-10  # the cut closes: both copies of crease 0 coincide
        assert_rigid(motion.state(k))


# ----------------------------------------------------- DOF, holes, tubes
def test_tripod_shell_has_three_degrees_of_freedom():
    cp = tripod_shell(rings=2, seed=4)
    assert cp.boundary_edges.sum() == 6  # E_out
    rng = np.random.default_rng(0)
    guess = np.where(cp.boundary_edges, 0.0, rng.uniform(-0.4, 0.4, cp.num_edges))
    state = project(cp, guess)
    assert np.abs(residual(cp, state)).max() < 1e-10
    assert_rigid(state)
    assert dof(cp, state) == 6 - 3  # DOF = E_out - 3
    n_in, v_in = len(cp.interior_edges), len(cp.interior_vertices)
    assert n_in - 3 * v_in == 3


def test_hole_adds_a_six_equation_loop():
    """Triangle mesh with one hole: DOF = E_in - 3 V_in - 6 H (lecture), not E_in - 3 V_in."""
    cp = annulus()
    assert cp.num_holes == 1
    lk = linkage(cp)
    assert len(lk.holes) == 1 and lk.num_constraints == 3 * len(cp.interior_vertices) + 6
    rng = np.random.default_rng(2)
    state = project(cp, np.where(cp.boundary_edges, 0.0, rng.uniform(-0.3, 0.3, cp.num_edges)))
    assert closure_error(cp, state.edges_foldAngle) < 1e-9  # faces placed around the hole agree
    e_in, v_in = len(cp.interior_edges), len(cp.interior_vertices)
    e_out = int(cp.boundary_edges.sum())
    assert dof(cp, state) == e_in - 3 * v_in - 6 == e_out - 3 - 3 * 1


def test_tachi_miura_tube_folds_with_its_loop_closed():
    cp = tachi_miura_tube(rows=4, width=30, height=20, angle=60)
    lk = linkage(cp)
    assert len(lk.holes) == 1  # two rims: one loop condition
    motion = fold(cp, 85, frames=5)
    for k in range(len(motion)):
        state = motion.state(k)
        assert closure_error(cp, state.edges_foldAngle) < 1e-9  # both seams stay closed
        assert_rigid(state)
        assert_signs(cp, state.edges_foldAngle)
    assert dof(cp, motion.final) == 1
    # the construction: both rims of a Miura strip stay in one plane, and the second
    # sheet is the first one's mirror image in it (vertex i of sheet 2 mirrors vertex i)
    half = cp.num_vertices // 2
    for k in range(len(motion)):
        p = motion.vertices_coords[k]
        first, second = p[:half], p[half:]
        rims = first[np.arange(half) % 3 != 1]  # zigzag lines 0 and 2 of each row
        centre = rims.mean(axis=0)
        _, s, vt = np.linalg.svd(rims - centre)
        normal = vt[-1]
        assert s[-1] < 1e-9
        mirrored = first - 2 * ((first - centre) @ normal)[:, None] * normal
        np.testing.assert_allclose(mirrored, second, atol=1e-9)
        assert np.abs((first - centre) @ normal).max() > 1.0  # the sheets have parted


def test_tube_without_its_start_state_is_refused():
    cp = tachi_miura_tube()
    with pytest.raises(InputError, match="not a closed rigid state"):
        fold(cp, 50, start=np.zeros(cp.num_edges))


# -------------------------------------------------------------- refusals
def test_vertex_breaking_big_little_big_is_refused():
    """Flat-foldable sectors (70, 50, 110, 130) but the smallest sector's creases agree."""
    cp = single_vertex([70, 50, 110, 130], "VVVM")
    with pytest.raises(NotRigidlyFoldable) as info:
        fold(cp, 50)
    assert info.value.vertex == 0
    assert info.value.percent is not None and info.value.percent < 5


def test_all_valley_vertex_is_refused():
    cp = single_vertex([80, 100, 95, 85], "VVVV")
    with pytest.raises(NotRigidlyFoldable) as info:
        fold(cp, 50)
    assert info.value.vertex == 0


def test_valid_flat_foldable_vertex_obeys_the_lecture_relation():
    cp = single_vertex([70, 50, 110, 130], "VMVV")
    a = fold(cp, 60).final.edges_foldAngle
    assert degree4_relation_errors(cp, a)["tan"] < 1e-10


def test_square_twist_with_rigid_facets_is_refused():
    cp = square_twist()
    with pytest.raises(NotRigidlyFoldable) as info:
        fold(cp, 50, rigid_facets=True)
    assert info.value.vertex in set(cp.interior_vertices.tolist())


def test_rigid_facets_keeps_facet_diagonals_flat():
    """Triangulated panels bend freely by default (more DOF); rigid_facets pins them flat."""
    cp = miura(3, 3, a=20, b=20, angle=60).triangulated()
    free, stiff = fold(cp, 60).final, fold(cp, 60, rigid_facets=True).final
    facet = cp.edges_assignment == "F"
    assert np.all(stiff.edges_foldAngle[facet] == 0.0)
    assert np.abs(free.edges_foldAngle[facet]).max() > 1e-3
    for state in (free, stiff):
        assert_rigid(state)
        assert_signs(cp, state.edges_foldAngle)
    assert linkage(cp, True).num_variables == linkage(cp).num_variables - int(facet.sum())


# ------------------------------------------------------------- arguments
def test_bad_arguments_are_refused():
    cp = miura(2, 2, a=20, b=20, angle=60)
    with pytest.raises(InputError):
        fold(cp, 0.0)
    with pytest.raises(InputError):
        fold(cp, 50, frames=0)
    boundary = int(np.flatnonzero(cp.edges_assignment == "B")[0])
    with pytest.raises(InputError, match="not creases"):
        fold(cp, 50, drive=[boundary])


def test_progress_callback_is_monotone_and_ends_at_percent():
    seen = []
    fold(miura(3, 3, a=20, b=20, angle=60), 70, frames=3, progress=seen.append)
    assert seen and np.all(np.diff(seen) >= 0) and seen[-1] == pytest.approx(70)


def test_seams_are_validated():
    cp = miura(2, 2, a=20, b=20, angle=60)
    bad = cp.with_changes(metadata={"fabkit:seams": {"edges": [[0, 0]]}})
    with pytest.raises(InvalidPattern):
        linkage(bad)


@pytest.mark.parametrize("size", [6, 12])
def test_dof_by_subspace_iteration_agrees_with_dense_svd(monkeypatch, size):
    # flat: the first-order DOF E_in - 2 V_in (10 and 22 zero modes: one block of 16, then two)
    import fabkit.rigid.analysis as analysis

    cp = miura(size, size, a=20, b=20, angle=60)
    folded = fold(cp, 40).final
    flat = np.zeros(cp.num_edges)
    dense = (dof(cp, folded), dof(cp, flat))
    monkeypatch.setattr(analysis, "SPARSE_FROM", 10)
    assert (dof(cp, folded), dof(cp, flat)) == dense == (1, len(cp.interior_edges) - 2 * len(cp.interior_vertices))
    assert dof(cp, flat, limit=8) == dense[1]  # the sparse count stops; the dense SVD answers
    monkeypatch.setattr(analysis, "DENSE_LIMIT", 10)
    with pytest.raises(FabkitError, match="more than 8 degrees of freedom"):
        dof(cp, flat, limit=8)


def test_sparse_nullity_counts_repeated_zero_singular_values():
    # by hand: a diagonal with 40 zeros is 40 times singular (three blocks of 16); columns copied
    # from a full-rank matrix add one null direction each; n - m > limit is refused at once
    from fabkit.rigid.analysis import sparse_nullity

    d = np.linspace(0.5, 2.0, 300)
    d[::7][:40] = 0.0
    assert sparse_nullity(sp.diags(d).tocsr()) == 40
    rng = np.random.default_rng(3)
    full = sp.random(400, 250, density=0.02, random_state=rng) + sp.eye(400, 250)
    copied = sp.hstack([full, full[:, :25] * 2.0]).tocsr()
    dense = np.linalg.svd(copied.toarray(), compute_uv=False)
    assert sparse_nullity(copied) == int(copied.shape[1] - (dense > 1e-8 * dense[0]).sum()) == 25
    wide = sp.random(5, 30, density=0.5, random_state=rng).tocsr()  # fewer rows than the block
    assert sparse_nullity(wide) == 25
    with pytest.raises(FabkitError, match="at least 30 degrees of freedom"):
        sparse_nullity(sp.eye(10, 40).tocsr(), limit=20)


def test_the_eggbox_cannot_leave_the_flat_sheet_and_is_told_why():
    # its vertices are two straight lines crossing (60, 120, 60, 120 deg) with M and V along each:
    # from flat a rigid vertex of two lines folds one line only, one assignment along it
    from fabkit.patterns import eggbox
    from fabkit.rigid.motion import crossing_lines_hint

    cp = eggbox(3, 3, angle=60)
    with pytest.raises(NotRigidlyFoldable, match="two straight crease lines crossing, sectors .*does not pass through"):
        fold(cp, 50)
    miura_cp = miura(3, 3, a=20, b=20, angle=60)  # one straight line, one zigzag: no hint
    assert all(crossing_lines_hint(miura_cp, int(v)) == "" for v in miura_cp.interior_vertices)
    assert all(crossing_lines_hint(cp, int(v)) for v in cp.interior_vertices)


# ------------------------------------------------------------ factorisations
def _backends():
    from fabkit.rigid import solve

    names = ["superlu"]
    for name, package in (("qdldl", "qdldl"), ("cholmod", "scikit-sparse (CHOLMOD)")):
        if solve._module(name) is not None:
            names.append(name)
        else:
            names.append(pytest.param(name, marks=pytest.mark.skip(reason=f"{package} is not installed")))
    return names


@pytest.mark.parametrize("backend", _backends())
def test_min_norm_steps_match_the_dense_pseudo_inverse_with_either_factorisation(backend, monkeypatch):
    from fabkit.rigid import solve

    monkeypatch.setattr(solve, "BACKEND", backend)
    assert solve.backend() == backend
    cp = miura(3, 4, a=20, b=20, angle=60)
    lk = linkage(cp)
    x = lk.to_variables(fold(cp, 40).final.edges_foldAngle)
    _, jac = lk.evaluate(x, True)  # rank-deficient: its null space is the motion
    J = jac.toarray()
    rng = np.random.default_rng(3)
    r = J @ rng.normal(size=J.shape[1])  # consistent right-hand side
    gs = solve.GramSolver(jac)
    want = np.linalg.pinv(J) @ r
    np.testing.assert_allclose(gs.min_norm(r), want, atol=1e-6 * np.abs(want).max())
    # one more equation delta[c] = g: the least-norm solution of the stacked system
    c, g = 5, 0.01
    stacked = np.vstack([J, np.eye(J.shape[1])[c]])
    want = np.linalg.pinv(stacked) @ np.r_[r, g]
    np.testing.assert_allclose(gs.min_norm(r, (c, g)), want, atol=1e-6 * np.abs(want).max())
    # a solver rebound to a nearby Jacobian solves iteratively, to the same answer
    _, jac2 = lk.evaluate(x + 1e-3 * rng.normal(size=len(x)), True)
    J2 = jac2.toarray()
    r2 = J2 @ rng.normal(size=J2.shape[1])
    damping = solve.ITERATIVE_DAMPING * gs.eps  # the iterative solves damp less than the factorisation
    want = np.linalg.lstsq(J2.T @ J2 + damping * np.eye(J2.shape[1]), J2.T @ r2, rcond=None)[0]
    np.testing.assert_allclose(gs.rebind(jac2).min_norm(r2), want, atol=1e-5 * np.abs(want).max())


@pytest.mark.parametrize("backend", _backends())
def test_miura_folds_to_the_closed_form_with_either_factorisation(backend, monkeypatch):
    from fabkit.rigid import solve

    monkeypatch.setattr(solve, "BACKEND", backend)
    cp = miura(5, 5, a=20, b=20, angle=60)
    motion = fold(cp, 50, frames=3)
    a = motion.final.edges_foldAngle
    v = cp.edges_vertices
    zigzag = np.isin(cp.edges_assignment, CREASES) & (v[:, 1] - v[:, 0] == 6)
    straight = np.isin(cp.edges_assignment, CREASES) & ~zigzag
    np.testing.assert_allclose(np.abs(a[zigzag]), np.pi / 2, atol=1e-10)
    np.testing.assert_allclose(np.abs(np.tan(a[straight] / 2)), np.cos(np.radians(60)), atol=1e-10)
    for k in range(len(motion)):
        assert_rigid(motion.state(k))

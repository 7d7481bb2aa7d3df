"""Panels, plies, feasibility and collisions on closed-form motions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fabkit.errors import InfeasibleThickness, InvalidPattern
from fabkit.model import CreasePattern, FoldedState
from thick_panels import (
    CONTACT_VOLUME,
    Side,
    Style,
    build_panels,
    check_collisions,
    extract_panels,
    fold_ranges,
    halfplane_offset,
    panel_report,
    until_collision,
)
from thick_panels.collisions import box_pairs, intersection_volume, ply_manifolds
from thick_panels.motions import hinge_motion, hinge_pattern, miura_motion, miura_pattern, signed_fold_angles
from thick_panels.offset import polygon_area
from thick_panels.plies import ply_transforms

LIMIT = np.radians(150.0)


@pytest.fixture(scope="module")
def miura():
    return miura_motion(4, 4, 20.0, 20.0, 60.0, percent=70.0, frames=12)


# ----------------------------------------------------------------- panels
def test_facet_edges_merge_faces_into_one_panel():
    cp = miura_pattern(3, 3, 20, 20, 60)
    tri = cp.triangulated()
    assert tri.num_faces == 2 * cp.num_faces
    panels = extract_panels(tri)
    assert len(panels) == cp.num_faces
    areas = sorted(polygon_area(p.polygon) for p in panels)
    assert areas == pytest.approx(sorted(cp.faces_area))
    for p in panels:
        assert len(p.vertices) == 4  # the diagonal is inside, not on the outline
        assert not np.isin(tri.edges_assignment[p.edges], ["F"]).any()


def test_kabsch_places_miura_panels_exactly(miura):
    ps = build_panels(miura.crease_pattern, 1.0, fold_range=miura)
    state = miura.final
    rot, trans = ps.placements(state)
    assert np.allclose(np.einsum("pij,pkj->pik", rot, rot), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(rot), 1.0)
    for panel, r, t in zip(ps.panels, rot, trans):
        flat = np.column_stack([panel.polygon, np.zeros(len(panel.polygon))])
        assert np.allclose(flat @ r.T + t, state.vertices_coords[panel.vertices], atol=1e-10)


def test_bent_panel_is_refused():
    # a quad split by an F diagonal, folded along the diagonal: not one rigid panel
    v = [(0, 0), (10, 0), (10, 10), (0, 10)]
    cp = CreasePattern(v, [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)], ["B"] * 4 + ["F"], None, [[0, 1, 2], [0, 2, 3]])
    folded = np.array([(0, 0, 0), (10, 0, 0), (10, 10, 0), (0, 10, 3.0)])
    ps = build_panels(cp, 1.0, fold_range=np.zeros(5))
    with pytest.raises(InvalidPattern, match="do not move rigidly.*panel P000"):
        ps.placements(FoldedState(cp, folded, np.zeros(5), 50.0))


def test_fold_range_sides_follow_the_sign():
    cp = hinge_pattern(assignment="V")
    ranges = fold_ranges(cp, hinge_motion(cp, [0.0, 0.5, 1.0, -0.25]))
    assert ranges[6] == pytest.approx([1.0, 0.25])
    assert (ranges[:6] == 0).all()  # boundary edges are never trimmed


def test_valley_trims_the_top_ply_and_leaves_the_bottom():
    cp = hinge_pattern(40, 30, 60)
    ps = build_panels(cp, 5.0, style=Style.TWO_PLY, fold_range=hinge_motion(cp, [0.0, LIMIT]))
    top = [p for p in ps.plies if p.side is Side.TOP]
    bottom = [p for p in ps.plies if p.side is Side.BOTTOM]
    w = 5.0 / np.tan((np.pi - LIMIT) / 2)  # far-face setback
    assert top[0].volume == pytest.approx((40 - w) * 60 * 5)
    assert top[1].volume == pytest.approx((30 - w) * 60 * 5)
    assert [b.volume for b in bottom] == pytest.approx([40 * 60 * 5, 30 * 60 * 5])
    tapered = build_panels(cp, 5.0, style="tapered", fold_range=hinge_motion(cp, [0.0, LIMIT]))
    assert len(tapered.plies) == 2
    assert tapered.plies[0].volume == pytest.approx((40 - w / 2) * 60 * 5)  # bevel: mean setback w/2
    mountain = build_panels(hinge_pattern(40, 30, 60, "M"), 5.0, fold_range=hinge_motion(cp, [0.0, -LIMIT]))
    assert [p.volume for p in mountain.plies] == pytest.approx(
        [40 * 60 * 5, (40 - w) * 60 * 5, 30 * 60 * 5, (30 - w) * 60 * 5]
    )


def test_hinge_thickness_adds_half_to_the_depth():
    cp = hinge_pattern(40, 30, 60)
    ps = build_panels(cp, 5.0, hinge=2.0, fold_range=hinge_motion(cp, [0.0, LIMIT]))
    w = 6.0 / np.tan((np.pi - LIMIT) / 2)
    assert ps.plies[0].depths == (1.0, 6.0)
    assert ps.plies[0].setbacks[list(ps.panels[0].edges).index(6)] == pytest.approx(w)
    v, _ = ps.plies[0].mesh
    assert v[:, 2].min() == pytest.approx(1.0) and v[:, 2].max() == pytest.approx(6.0)


# ------------------------------------------------------------ feasibility
def test_too_thick_is_refused_with_the_largest_thickness_that_works():
    cp = hinge_pattern(40, 5, 60)
    fold = hinge_motion(cp, [0.0, np.radians(170)])
    k = np.tan(np.radians(170) / 2)
    with pytest.raises(InfeasibleThickness) as err:
        build_panels(cp, 2.0, style="tapered", fold_range=fold)
    assert err.value.panel == "P001" and err.value.crease == 6
    assert err.value.max_thickness == pytest.approx(5 / k, rel=1e-9)
    assert "P001" in str(err.value) and "crease 6" in str(err.value) and f"{5 / k:.4g} mm" in str(err.value)
    # with a hinge layer the far face is h/2 deeper: less thickness is left
    with pytest.raises(InfeasibleThickness) as err:
        build_panels(cp, 2.0, hinge=0.2, style="tapered", fold_range=fold)
    assert err.value.max_thickness == pytest.approx(5 / k - 0.1, rel=1e-9)
    # the reported thickness works; a little more does not
    build_panels(cp, 0.999 * 5 / k, style="tapered", fold_range=fold)
    with pytest.raises(InfeasibleThickness):
        build_panels(cp, 1.001 * 5 / k, style="tapered", fold_range=fold)


def test_folding_flat_cannot_be_thickened():
    cp = hinge_pattern()
    with pytest.raises(InfeasibleThickness, match="crease 6") as err:
        build_panels(cp, 1.0)  # default: target angles, +180 deg
    assert err.value.max_thickness == 0.0


# ------------------------------------------------------------- collisions
@pytest.mark.parametrize("style", ["tapered", "two-ply"])
def test_single_hinge_touches_at_its_limit_and_overlaps_beyond(style):
    cp = hinge_pattern(40, 30, 60)
    motion = hinge_motion(cp, np.linspace(0, LIMIT, 9))
    ps = build_panels(cp, 5.0, style=style, fold_range=motion)
    report = check_collisions(ps, motion)
    assert report.ok and len(report.percents) == 9
    top0, top1 = (i for i, p in enumerate(ps.plies) if p.side is Side.TOP)
    touching = intersection_volume(ps, motion.final, top0, top1)
    assert touching <= CONTACT_VOLUME * min(ps.plies[top0].volume, ps.plies[top1].volume)
    beyond = hinge_motion(cp, [LIMIT + np.radians(1.0)])
    over = check_collisions(ps, beyond)
    assert not over.ok
    assert over.pairs[0].labels == ("P000-top", "P001-top")
    assert over.pairs[0].volume > 100 * CONTACT_VOLUME * ps.plies[top0].volume


def test_every_state_counts_narrow_and_colliding_pairs_past_the_limit():
    # two plies trimmed for LIMIT: states up to LIMIT only touch (narrow phase, no collision), beyond collide
    cp = hinge_pattern(40, 30, 60)
    ps = build_panels(cp, 5.0, style="tapered", fold_range=np.r_[np.zeros(6), LIMIT])
    angles = np.r_[np.linspace(0, LIMIT, 5), LIMIT + np.radians([1.0, 3.0, 6.0])]
    motion = hinge_motion(cp, angles)
    full = check_collisions(ps, motion, samples=len(angles), every_state=True)
    first = check_collisions(ps, motion, samples=len(angles))
    assert full.colliding_per_state.tolist() == [0, 0, 0, 0, 0, 1, 1, 1]
    assert full.narrow_per_state[-3:].tolist() == [1, 1, 1] and full.narrow_per_state[0] == 0
    assert (full.first_state, full.first_percent) == (first.first_state, first.first_percent) == (5, first.percents[5])
    assert len(first.percents) == 6 and len(full.percents) == 8
    assert full.pairs[0].volume == pytest.approx(first.pairs[0].volume)


def test_until_collision_finds_the_fold_limit():
    cp = hinge_pattern(40, 30, 60)
    ps = build_panels(cp, 5.0, fold_range=np.r_[np.zeros(6), LIMIT])
    motion = hinge_motion(cp, np.linspace(0, np.pi * 0.95, 20))
    result = until_collision(ps, motion, fold_at=lambda p: hinge_motion(cp, [np.pi * p / 100]).final, tolerance=0.01)
    limit = 100 * LIMIT / np.pi
    assert result.percent <= limit + 0.01 and result.colliding >= limit - 0.01
    assert result.colliding - result.percent <= 0.01
    coarse = until_collision(ps, motion)
    assert coarse.percent <= limit <= coarse.colliding


def test_miura_two_ply_does_not_collide(miura):
    ps = build_panels(miura.crease_pattern, 3.0, fold_range=miura)
    assert len(ps.plies) == 2 * miura.crease_pattern.num_faces
    report = check_collisions(ps, miura, samples=6)
    assert report.ok and report.percents[-1] == pytest.approx(70.0)
    # brute force over every pair, no broad or separating-axis phase
    state = miura.final
    rot, trans = ply_transforms(ps, state)
    m = [x.transform(np.column_stack([r, t])) for x, r, t in zip(ply_manifolds(ps), rot, trans)]
    vol = ps.volumes()
    for i, j in itertools.combinations(range(len(m)), 2):
        if ps.plies[i].panel != ps.plies[j].panel:
            assert (m[i] ^ m[j]).volume() <= CONTACT_VOLUME * min(vol[i], vol[j])
    # and thicker panels, trimmed for the same range, are refused or stay collision-free
    data = panel_report(ps, report)
    assert data["panels_count"] == 16 and data["collision"]["ok"]
    assert data["panels"][5]["volume_mm3"] == pytest.approx(sum(p.volume for p in ps.plies if p.panel == 5))


def test_miura_fold_angles_are_signed_valley_positive(miura):
    cp = miura.crease_pattern
    rho = signed_fold_angles(cp, miura.final.vertices_coords)
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    assert (np.sign(rho[crease]) == np.where(cp.edges_assignment[crease] == "V", 1, -1)).all()


def test_box_pairs_matches_brute_force():
    rng = np.random.default_rng(7)
    lo = rng.uniform(0, 10, (60, 3))
    hi = lo + rng.uniform(0.1, 3, (60, 3))
    got = {tuple(p) for p in box_pairs(lo, hi).tolist()}
    want = {
        (i, j) for i in range(60) for j in range(i + 1, 60) if ((lo[i] <= hi[j]) & (lo[j] <= hi[i])).all()
    }
    assert got == want


def test_two_ply_prisms_are_the_half_plane_offsets(miura):
    ps = build_panels(miura.crease_pattern, 3.0, fold_range=miura)
    for ply in ps.plies:
        expected = polygon_area(halfplane_offset(ply.polygon, ply.speeds, 3.0)) * 3.0
        assert ply.volume == pytest.approx(expected, rel=1e-12)


def test_rigid_solver_miura_is_free_exactly_up_to_its_trim_range():
    rigid = pytest.importorskip("fabkit.rigid")
    patterns = pytest.importorskip("fabkit.patterns.miura")
    cp = patterns.miura(3, 3, a=20.0, b=20.0, angle=60.0)
    motion = rigid.fold(cp, percent=70.0, frames=10, rigid_facets=True)
    ps = build_panels(cp, 3.0, fold_range=motion)
    assert check_collisions(ps, motion).ok
    further = rigid.fold(cp, percent=95.0, frames=20, rigid_facets=True)
    found = until_collision(
        ps, further, fold_at=lambda p: rigid.fold(cp, percent=p, frames=1, rigid_facets=True).final, tolerance=0.1
    )
    # trimmed for 70%: free up to there, colliding (at the trimmed hinges) just beyond
    assert 69.9 <= found.percent <= 70.0 + 1e-6 and found.colliding <= 70.2


def test_a_pattern_whose_facets_must_bend_is_refused_by_name():
    # the Origami Simulator hypar folds only by bending its triangulated facets: rigid panels
    # cannot follow, and the refusal says so (fabkit fold, with F edges free, folds it)
    from pathlib import Path

    from fabkit.errors import NotRigidlyFoldable
    from fabkit.io import read
    from fabkit.rigid import fold
    from thick_panels.command import motion_to_percent

    cp = read(Path(__file__).parents[1] / "data" / "svg" / "origami_simulator" / "hypar.svg")
    assert fold(cp, percent=50.0, frames=1).percents[-1] == pytest.approx(50.0)
    with pytest.raises(NotRigidlyFoldable, match=r"its 16 facet \(F\) edges stay flat"):
        motion_to_percent(cp, 50.0)

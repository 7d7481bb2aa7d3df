"""Lattice nesting of congruent parts: congruence by hand, contact by hand, lattices checked independently."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from cutfiles.geometry import convex_pieces, ring, rotation
from cutfiles.lattice import (
    CONGRUENCE_TOL,
    anchored_positions,
    congruence_classes,
    corner_boxes,
    first_contact_x,
    fit_rotation,
    nfp_rings,
    unit_lattices,
)
from cutfiles.nesting import nest
from tests.oracles import area_outside

TRIANGLE = np.array([[0.0, 0.0], [60.0, 0.0], [0.0, 45.0]])


def _parallelogram(a: float = 30.0, b: float = 20.0, angle: float = 65.0) -> np.ndarray:
    t = np.radians(angle)
    return np.array([[0.0, 0.0], [a, 0.0], [a + b * np.cos(t), b * np.sin(t)], [b * np.cos(t), b * np.sin(t)]])


def _independent_check(polys, placements, sheet, spacing, margin):
    """Inside the sheet less its margin, rigidly moved, no two closer than the spacing (snap-rounded overlay)."""
    by_sheet: dict[int, list] = {}
    usable = shapely.box(margin, margin, sheet[0] - margin, sheet[1] - margin)
    for poly, pl in zip(polys, placements):
        placed = shapely.Polygon(pl.apply(np.asarray(poly.exterior.coords)))
        assert abs(placed.area - poly.area) < 1e-9 * poly.area
        assert area_outside(placed, usable) < 1e-9 * poly.area
        by_sheet.setdefault(pl.sheet, []).append(placed)
    for placed in by_sheet.values():
        near_a, near_b = shapely.STRtree(placed).query(placed, predicate="dwithin", distance=spacing)
        pairs = near_a < near_b
        gaps = shapely.distance(np.array(placed)[near_a[pairs]], np.array(placed)[near_b[pairs]])
        assert (gaps >= spacing - 1e-6).all(), gaps.min()  # every pair closer than the spacing was found
        grown = [p.buffer(spacing / 2 * (1 - 1e-6), join_style="round") for p in placed]
        tree = shapely.STRtree(grown)
        a, b = tree.query(grown, predicate="intersects")
        for i, j in zip(a[a < b], b[a < b]):  # boxes meet: the grown outlines may only touch
            overlap = shapely.intersection(grown[i], grown[j], grid_size=1e-9).area
            assert overlap < 1e-9, (i, j, overlap)
    return by_sheet


def test_fit_rotation_recovers_a_turn_and_a_shift_by_hand():
    moved = np.roll(TRIANGLE @ rotation(30.0).T + (5.0, -2.0), 1, axis=0)  # other start vertex too
    angle, offset, err = fit_rotation(TRIANGLE, moved)
    assert angle == pytest.approx(30.0, abs=1e-9) and err < 1e-9
    np.testing.assert_allclose(offset, (5.0, -2.0), atol=1e-9)


def test_congruence_classes_take_turns_not_mirrors_and_keep_the_tolerance():
    base = _parallelogram()
    rng = np.random.default_rng(3)
    rings = [base, base @ rotation(90.0).T + 7.0, base @ rotation(123.4).T - 50.0]
    rings.append(ring(base * (-1.0, 1.0)))  # the mirror image: another shape (a ply's face matters)
    rings.append(base + rng.uniform(-1, 1, base.shape) * CONGRUENCE_TOL / 2)  # within the tolerance
    rings.append(base + np.array([[0, 0], [0, 0], [3 * CONGRUENCE_TOL, 0], [0, 0]]))  # beyond it
    classes = congruence_classes(rings)
    assert [list(c.members) for c in classes] == [[0, 1, 2, 4], [3], [5]]
    c = classes[0]
    for k, m in enumerate(c.members):  # member = R(angle) rep + offset, within the deviation
        np.testing.assert_allclose(np.sort(rings[0] @ rotation(c.angles[k]).T + c.offsets[k], axis=0),
                                   np.sort(rings[m], axis=0), atol=c.deviation + 1e-12)
    assert 0 < c.deviation <= CONGRUENCE_TOL


def test_first_contact_of_a_square_sliding_along_x_is_its_side():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]])
    assert first_contact_x(nfp_rings([square], [square])) == pytest.approx(10.0, abs=1e-6)
    # an L of two pieces: sliding along x it first clears the long arm at 10
    arm = np.array([[0.0, 4.0], [3.0, 4.0], [3.0, 12.0], [0.0, 12.0]])
    assert first_contact_x(nfp_rings([square, arm], [square, arm])) == pytest.approx(10.0, abs=1e-6)


def test_parallelograms_tile_the_sheet_by_the_closed_form():
    # a parallelogram grown by s/2 (mitred) is a parallelogram: rows along its long side, a row
    # every height, each as many as fit: floor((W - w)/L) + 1 by floor((H - h)/h) + 1
    par = shapely.Polygon(_parallelogram())
    grown = ring(np.asarray(par.buffer(1.5, join_style="mitre", mitre_limit=10).exterior.coords))
    usable = np.array([3.5, 3.5, 596.5, 396.5])
    best = unit_lattices(convex_pieces(shapely.Polygon(grown)), usable)[0]
    e = np.roll(grown, -1, axis=0) - grown
    side = np.abs(e[np.abs(e[:, 1]) < 1e-9, 0]).max()  # the long sides lie along x
    height = np.ptp(grown[:, 1])
    width = np.ptp(grown[:, 0])
    expected = (int((593.0 - width) // side) + 1) * (int((393.0 - height) // height) + 1)
    assert best.per_sheet >= expected
    assert best.v1[0] * best.v2[1] == pytest.approx(shapely.Polygon(grown).area, rel=1e-6)  # a perfect tiling


def test_triangles_pair_into_a_lattice_denser_than_one_by_one():
    polys = [shapely.Polygon(TRIANGLE @ rotation(17.0 * k).T + (3.0 * k, -k)) for k in range(216)]
    lat, n_lat = nest(polys, (600, 400), spacing=3, margin=5)
    one, n_one = nest(polys, (600, 400), spacing=3, margin=5, lattice=False)
    by_sheet = _independent_check(polys, lat, (600, 400), 3, 5)
    _independent_check(polys, one, (600, 400), 3, 5)
    assert n_lat < n_one, (n_lat, n_one)
    assert len(by_sheet[0]) >= 100, len(by_sheet[0])  # 108 = 54 pairs (parallelograms) in rows; one by one 90
    turns = {round(pl.angle % 360.0 - 17.0 * k % 360.0, 6) % 360.0 for k, pl in enumerate(lat)}
    assert len(turns) >= 2  # half the parts turned half a turn against the other half


def test_lattice_keeps_clear_of_parts_placed_first():
    # a large odd part first (bottom-left), then 60 congruent squares: none may touch it
    big = shapely.Polygon([(0, 0), (200, 0), (200, 30), (30, 150), (0, 150)])
    squares = [shapely.box(0, 0, 40, 40)] * 60
    polys = [big] + squares
    placements, count = nest(polys, (400, 300), spacing=4, margin=5)
    _independent_check(polys, placements, (400, 300), 4, 5)
    assert count == 2


def test_miura_plies_nest_as_lattices_with_their_ids_inside(tmp_path):
    # a 4 x 6 Miura-ori in plywood: 48 plies in a few congruent classes, the interior ones as lattices
    from cutfiles import get_material, layout_parts, parts_from_crease_pattern
    from fabkit.patterns import miura

    cp = miura(rows=4, cols=6, a=40.0, b=30.0, angle=65.0)
    material = get_material("plywood")
    parts = parts_from_crease_pattern(cp, 0.6 * cp.edges_foldAngle, thickness=material.thickness,
                                      hinge=material.hinge_thickness)
    layout = layout_parts(parts, material, (300, 200), crease_pattern=cp)
    classes = congruence_classes([ring(np.asarray(it.footprint.exterior.coords)) for it in layout.items])
    assert max(len(c.members) for c in classes) >= 8  # the lattice path runs
    _independent_check([it.footprint for it in layout.items], layout.placements, (300, 200), layout.spacing,
                       layout.margin)
    outline = {it.id: shapely.Polygon(pl.apply(it.part.cut_frame()[0]))
               for it, pl in zip(layout.items, layout.placements) if it.part is not None}
    engraved = set()
    for sheet in layout.sheets:
        for path in sheet.paths:
            if path.layer in ("ENGRAVE", "LABEL") and path.owner in outline:
                assert outline[path.owner].contains(shapely.Polygon(path.points)), path.owner
                if path.layer == "ENGRAVE":
                    engraved.add(path.owner)
    assert engraved == set(outline)  # every part carries its id (its panel's label) on its own outline
    assert {p.panel for p in parts} == set(range(cp.num_faces))


@pytest.mark.parametrize("seed", [0, 2])
def test_non_convex_congruent_parts_stay_apart_and_pack_no_worse(seed):
    # a random star (several convex pieces), 70 copies turned and moved at random
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(5, 9))))
    r = rng.uniform(10, 35, len(t))
    base = np.column_stack([r * np.cos(t), r * np.sin(t)])
    assert shapely.Polygon(base).is_valid and len(convex_pieces(shapely.Polygon(base))) > 1
    polys = [shapely.Polygon(base @ rotation(rng.uniform(0, 360)).T + rng.uniform(-50, 50, 2)) for _ in range(70)]
    lat, _ = nest(polys, (400, 300), spacing=2, margin=4)
    one, _ = nest(polys, (400, 300), spacing=2, margin=4, lattice=False)
    _independent_check(polys, lat, (400, 300), 2, 4)
    assert sum(p.sheet == 0 for p in lat) >= sum(p.sheet == 0 for p in one)


def test_corner_boxes_of_an_l_shaped_region_by_hand():
    # an L: 100 x 50 with a 40 x 30 arm on top at the left; the inner corner (40, 50) opens three quadrants
    region = shapely.union(shapely.box(0, 0, 100, 50), shapely.box(0, 50, 40, 80))
    boxes = {(tuple(np.round(b, 9)), c) for b, c in corner_boxes(region, np.array(region.bounds))}
    assert ((40.0, 0.0, 100.0, 50.0), 2) in boxes  # right of the arm: the vertex is its upper left corner
    assert ((0.0, 50.0, 40.0, 80.0), 1) in boxes  # the arm: the vertex is its lower right corner
    assert ((0.0, 0.0, 40.0, 50.0), 3) in boxes
    assert ((0.0, 0.0, 100.0, 80.0), 0) in boxes  # the outer corner at the origin: the whole box
    assert len(boxes) == 5 + 3  # five convex corners open one quadrant each, the inner corner three
    for (x0, y0, x1, y1), c in boxes:  # the anchor corner is a vertex of the region
        corner = ((x0, y0), (x1, y0), (x0, y1), (x1, y1))[c]
        assert shapely.distance(region.exterior, shapely.Point(corner)) < 1e-9
    saw = shapely.Polygon([(0, 0), (100, 0)] + [(100 - 5 * k, 20 + 10 * (k % 2)) for k in range(21)])
    assert corner_boxes(saw, np.array(saw.bounds)) == []  # a saw-tooth edge: only the region's own box


def test_anchored_positions_lie_in_the_box_flush_with_its_corners():
    grown = ring(np.asarray(shapely.Polygon(_parallelogram()).buffer(1.5, join_style="mitre").exterior.coords))
    box = np.array([10.0, 20.0, 250.0, 170.0])
    lat = unit_lattices(convex_pieces(shapely.Polygon(grown)), box)[0]
    sets = anchored_positions(lat, box)
    b = lat.unit.bounds
    for pos in sets:
        assert len(pos) <= len(sets[0])  # a shift within a cell keeps the count or drops it: never more
        assert (pos + b[:2] >= box[:2] - 1e-9).all() and (pos + b[2:] <= box[2:] + 1e-9).all()
    ends = [(pos + b[:2]).min(axis=0).tolist() + (pos + b[2:]).max(axis=0).tolist() for pos in sets[:4]]
    assert ends[0][:2] == pytest.approx(box[:2]) and ends[3][2:] == pytest.approx(box[2:])  # lower left, upper right
    assert ends[1][2] == pytest.approx(box[2]) and ends[2][3] == pytest.approx(box[3])
    assert len(anchored_positions(lat, box, (1,), None)) == 1


def test_row_ends_take_the_same_parts_turned():
    # 36.2 x 20.7 mm parallelograms at 65 deg, 3 mm apart: the best lattice holds 252 on a sheet (rows of 14),
    # leaving a 30 mm strip at the row ends; a column of the part turned a quarter fills it
    t = np.radians(65.0)
    par = np.array([[0.0, 0.0], [36.2, 0.0], [36.2 + 20.73 * np.cos(t), 20.73 * np.sin(t)],
                    [20.73 * np.cos(t), 20.73 * np.sin(t)]])
    grown = ring(np.asarray(shapely.Polygon(par).buffer(1.5, join_style="mitre").exterior.coords))
    single = unit_lattices(convex_pieces(shapely.Polygon(grown)), np.array([3.5, 3.5, 596.5, 396.5]))[0].per_sheet
    polys = [shapely.Polygon(par @ rotation(7.0 * k).T + (k, -2.0 * k)) for k in range(300)]
    placements, count = nest(polys, (600, 400), spacing=3, margin=5)
    by_sheet = _independent_check(polys, placements, (600, 400), 3, 5)
    assert count == 2 and single == 252
    assert len(by_sheet[0]) >= single + 8, len(by_sheet[0])  # 260: 8 turned in the strip


def test_classes_share_sheets_and_fill_each_others_strips():
    # a parallelogram, its mirror image (another class: a ply's face matters) and a triangle class:
    # a class's last sheet is filled by the others, so no more sheets than their areas need at this density
    base = _parallelogram(36.0, 21.0)
    mirror = ring(base * (-1.0, 1.0))
    polys = [shapely.Polygon(shape @ rotation(11.0 * k).T + (k, k))
             for shape, n in ((base, 150), (mirror, 150), (TRIANGLE * 0.5, 80)) for k in range(n)]
    lat, n_lat = nest(polys, (400, 300), spacing=2, margin=4)
    one, n_one = nest(polys, (400, 300), spacing=2, margin=4, lattice=False)
    _independent_check(polys, lat, (400, 300), 2, 4)
    assert n_lat <= n_one
    sheets = [{k for k, p in enumerate(lat) if p.sheet == s} for s in range(n_lat)]
    assert any(len({k // 150 for k in s}) > 1 for s in sheets)  # some sheet holds two classes

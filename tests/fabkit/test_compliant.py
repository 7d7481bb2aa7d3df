"""The compliant (bar-and-hinge) solver: derivatives against finite differences, closed
forms (one crease), the rigid solver as an oracle (degree-4 vertex, Miura-ori), and real
non-rigid patterns (Origami Simulator's bird and waterbomb bases)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabkit.compliant import Stiffness, fold
from fabkit.compliant.dihedral import fold_angle_gradients, fold_angle_hessians, fold_angles
from fabkit.compliant.model import Load, bar_hinge, energy, energy_parts
from fabkit.errors import InputError
from fabkit.model import CreasePattern
from fabkit.patterns import miura
from fabkit.patterns.vertex import single_vertex
from fabkit.rigid import fold as rigid_fold
from fabkit.rigid.positions import root_face

CORPUS = Path(__file__).resolve().parents[1] / "data" / "corpus" / "origami_simulator"
STIFF_FACETS = Stiffness(facet=100.0)
"""Facets 10^4 times stiffer than creases: the rigid-panel limit the rigid solver models."""


def aligned_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Largest vertex distance between point sets (V, 3) after the best rigid alignment (Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(u @ vt))
    r = u @ np.diag([1.0, 1.0, d]) @ vt
    return float(np.linalg.norm((a - ca) @ r - (b - cb), axis=1).max())


def one_crease(angle_deg: float = 180.0) -> CreasePattern:
    """A 2 x 1 rectangle split by one valley crease (edge 0) along x = 1."""
    v = [(1, 0), (1, 1), (0, 0), (2, 0), (2, 1), (0, 1)]
    e = [(0, 1), (2, 0), (0, 3), (3, 4), (4, 1), (1, 5), (5, 2)]
    return CreasePattern(v, e, list("VBBBBBB"), np.radians([angle_deg, 0, 0, 0, 0, 0, 0]))


# ------------------------------------------------------------------ derivatives
def test_fold_angle_sign_and_value_by_hand() -> None:
    # axis along x from j to k, wing i on the left (+y), l on the right, both raised: a valley
    t = np.radians(30.0)
    x = np.array([[0.5, np.cos(t), np.sin(t)], [0, 0, 0], [1, 0, 0], [0.5, -np.cos(t), np.sin(t)]])
    assert fold_angles(x, np.array([[0, 1, 2, 3]]))[0] == pytest.approx(2 * t, abs=1e-12)
    x[:, 2] *= -1
    assert fold_angles(x, np.array([[0, 1, 2, 3]]))[0] == pytest.approx(-2 * t, abs=1e-12)


def test_gradient_and_hessian_match_finite_differences() -> None:
    rng = np.random.default_rng(7)
    base = np.array([[0.5, 1, 0.3], [0, 0, 0], [1, 0, 0], [0.5, -1, 0.3]])
    xs = base[None] + rng.normal(0, 0.2, (6, 4, 3))
    x = xs.reshape(-1, 3)
    hinges = np.arange(24).reshape(6, 4)
    g, h = fold_angle_gradients(x, hinges), fold_angle_hessians(x, hinges)
    eps = 1e-6
    for t in range(12):
        d = np.zeros((6, 4, 3))
        d.reshape(6, 12)[:, t] = eps
        d = d.reshape(-1, 3)
        fd = (fold_angles(x + d, hinges) - fold_angles(x - d, hinges)) / (2 * eps)
        np.testing.assert_allclose(g[:, t], fd, atol=1e-8)
        fdh = (fold_angle_gradients(x + d, hinges) - fold_angle_gradients(x - d, hinges)) / (2 * eps)
        np.testing.assert_allclose(h[:, t, :], fdh, atol=1e-7)
    np.testing.assert_allclose(h, h.transpose(0, 2, 1), atol=1e-12)


def test_energy_gradient_and_sparse_hessian_match_finite_differences() -> None:
    cp = miura(2, 2)
    model = bar_hinge(cp, Stiffness(), root_face(cp))
    rng = np.random.default_rng(3)
    x = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)]) + rng.normal(0, 0.5, (cp.num_vertices, 3))
    ref = np.zeros(len(model.hinges))
    load = Load(model.hinge_target * 0.3)
    e, g, hess = energy_parts(model, x, load, ref)
    free = model.free_dofs
    assert e == pytest.approx(energy(model, x, load, ref), rel=1e-12)
    eps = 1e-6
    for t in rng.choice(len(free), 8, replace=False):
        d = np.zeros(3 * cp.num_vertices)
        d[free[t]] = eps
        d = d.reshape(-1, 3)
        fd = (energy(model, x + d, load, ref) - energy(model, x - d, load, ref)) / (2 * eps)
        assert g[t] == pytest.approx(fd, rel=1e-5, abs=1e-6)
        _, gp, _ = energy_parts(model, x + d, load, ref, hessian=False)
        _, gm, _ = energy_parts(model, x - d, load, ref, hessian=False)
        np.testing.assert_allclose(hess[:, t].toarray().ravel(), (gp - gm) / (2 * eps), rtol=1e-4, atol=1e-4)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("percent", [50.0, 100.0])
def test_single_crease_folds_to_its_target_exactly(percent: float) -> None:
    m = fold(one_crease(), percent)
    assert m.edges_foldAngle[-1, 0] == pytest.approx(np.pi * percent / 100, abs=1e-8)
    assert m.percents[-1] == percent
    assert m.faces_strain.max() < 1e-9
    # the two far edges, unit distance from the crease each side: 2 sin(half the dihedral) apart
    a = np.pi * percent / 100
    d = np.linalg.norm(m.vertices_coords[-1][[3, 4]] - m.vertices_coords[-1][[2, 5]], axis=1)
    np.testing.assert_allclose(d, 2 * np.sin((np.pi - a) / 2), atol=1e-7)


def test_degree_four_vertex_follows_the_rigid_kinematics() -> None:
    cp = single_vertex([60, 120, 120, 60], "MVVV")
    for percent in (30.0, 70.0):
        soft = fold(cp, percent)
        rigid = rigid_fold(cp, percent)
        assert aligned_gap(soft.vertices_coords[-1], rigid.vertices_coords[-1]) < 1e-5 * 100
        np.testing.assert_allclose(soft.edges_foldAngle[-1, :4], rigid.edges_foldAngle[-1, :4], atol=1e-4)


def test_rigid_foldable_miura_matches_the_rigid_solver() -> None:
    cp = miura(3, 3)
    size = float(np.ptp(cp.vertices_coords, axis=0).max())
    soft = fold(cp, 90.0, frames=3, stiffness=STIFF_FACETS, steps=6)
    rigid = rigid_fold(cp, 90.0, frames=3)
    np.testing.assert_allclose(soft.percents, [30, 60, 90])
    for k in range(3):
        assert aligned_gap(soft.vertices_coords[k], rigid.vertices_coords[k]) < 1e-3 * size
    assert soft.faces_strain.max() < 1e-5
    assert soft.report["flipped_creases"] == []
    # paper's default facets (100 times a crease) pass too on this sheet; on larger ones the uniform
    # crease load bends them further from the rigid motion (benchmarks/compliant.py --rigid)
    paper = fold(cp, 90.0, frames=3, steps=6)
    for k in range(3):
        assert aligned_gap(paper.vertices_coords[k], rigid.vertices_coords[k]) < 1e-3 * size


# ------------------------------------------------------------------ real patterns
@pytest.mark.parametrize("name", ["birdBase.svg", "waterbombBase.svg"])
def test_real_bases_fold_to_90_percent_without_flips(name: str) -> None:
    from fabkit.io import read_crease_pattern

    cp = read_crease_pattern(CORPUS / name)
    m = fold(cp, 90.0, steps=6)
    assert m.percents[-1] == 90.0
    assert m.report["flipped_creases"] == []
    for step in m.report["steps"]:
        assert step["flipped_creases"] == []
    # Newton with a line search: the energy never rises within a solve
    from fabkit.compliant.model import bar_hinge as _bh  # noqa: F401

    assert all(np.isfinite(m.faces_strain[-1]))
    assert m.report["max_strain"] < 0.05
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    assert (np.sign(m.edges_foldAngle[-1, crease]) == np.sign(cp.edges_foldAngle[crease])).mean() > 0.9


def _keeps_its_signs(cp: CreasePattern, m) -> None:
    """No crease ends any load step (nor the fold) more than the flip tolerance on the wrong side."""
    from fabkit.compliant.solve import FLIP_TOLERANCE

    assert m.percents[-1] == 90.0
    assert m.report["flipped_creases"] == [] and all(s["flipped_creases"] == [] for s in m.report["steps"])
    crease = np.flatnonzero(np.isin(cp.edges_assignment, ["M", "V"]))
    side = m.edges_foldAngle[-1, crease] * np.sign(cp.edges_foldAngle[crease])
    assert side.min() > -FLIP_TOLERANCE
    # the crease furthest along sits on 90% of its target (a percent as the rigid solver means it)
    assert (side / np.abs(cp.edges_foldAngle[crease])).max() == pytest.approx(0.9, abs=1e-6)
    assert np.isfinite(m.faces_strain[-1]).all() and 0 < m.report["max_strain"] < 0.05


@pytest.mark.parametrize("name", ["crane.svg", "singlesquaretwist.svg"])
def test_origami_simulator_models_fold_to_90_percent_keeping_crease_signs(name: str) -> None:
    # both flipped creases (the crane) or were refused (the twist snaps through) before
    from fabkit.io import read_crease_pattern

    cp = read_crease_pattern(CORPUS / name)
    _keeps_its_signs(cp, fold(cp, 90.0))


def test_triangulated_square_twist_snaps_through_and_is_held_at_90_percent() -> None:
    from fabkit.patterns import square_twist

    cp = square_twist().triangulated()
    # a bistable twist: under a uniform load it jumps from ~85% to flat, so 90% is a held state
    _keeps_its_signs(cp, fold(cp, 90.0))


def test_waterbomb_tessellation_folds_to_90_percent_keeping_crease_signs() -> None:
    from fabkit.patterns import waterbomb

    cp = waterbomb(3, 3)
    _keeps_its_signs(cp, fold(cp, 90.0))


def test_facets_too_stiff_to_fold_are_refused_with_the_reason() -> None:
    from fabkit.io import read_crease_pattern

    cp = read_crease_pattern(CORPUS / "flappingBird.svg")
    with pytest.raises(InputError, match=r"only to .*% of the 90% asked.*facet bending 100 times"):
        fold(cp, 90.0, steps=10)
    # with facets as soft as the creases (Origami Simulator's default ratio) it folds, signs kept
    _keeps_its_signs(cp, fold(cp, 90.0, stiffness=Stiffness(facet=0.01)))


def test_energy_decreases_within_every_newton_solve() -> None:
    from fabkit.compliant.solve import solve_steps

    cp = single_vertex([60, 120, 120, 60], "MVVV")
    model = bar_hinge(cp, Stiffness(), root_face(cp))
    _, _, records = solve_steps(model, np.array([90.0]), 5)
    for r in records:
        for solve in r.energies:
            assert np.all(np.diff(solve) <= 1e-12 * max(abs(solve[0]), 1.0))


def test_refusals() -> None:
    with pytest.raises(InputError, match="percent"):
        fold(one_crease(), 0.0)
    with pytest.raises(InputError, match="drive"):
        fold(one_crease(), 50.0, drive=[0])
    with pytest.raises(InputError, match="thickness"):
        Stiffness(thickness=-1.0)


# ------------------------------------------------------------------ outputs
def test_fold_file_carries_strain_and_render_reads_it(tmp_path: Path) -> None:
    from fabkit.io import read, write
    from fabkit.io.fold import folded_dict
    from fabkit.render import state_strain

    cp = miura(2, 2)
    m = fold(cp, 60.0, frames=2, steps=4)
    data = folded_dict(m)
    assert len(data["fabkit:faces_strain"]) == cp.num_faces
    assert data["fabkit:edges_angleError"] == pytest.approx(np.degrees(m.edges_angleError[-1]).tolist())
    assert len(data["file_frames"][1]["fabkit:faces_strain"]) == cp.num_faces  # the earlier state
    write(tmp_path / "c.fold", m)
    back = read(tmp_path / "c.fold")
    np.testing.assert_allclose(state_strain(back.final), m.faces_strain[-1])
    assert state_strain(back.state(0)) is None  # the key frame's strain is not the first state's
    # a rigid fold of the same pattern drops strain keys read from a compliant file
    assert "fabkit:faces_strain" not in folded_dict(rigid_fold(back.crease_pattern, 30.0))


def test_panels_fit_a_compliant_fold_within_tolerance_and_refuse_beyond() -> None:
    from thick_panels.command import panel_fit

    m = fold(miura(2, 2), 60.0, frames=2, steps=4)
    worst = panel_fit(m, 1.0)
    assert worst is not None and 0 < worst.max() < 1.0
    with pytest.raises(InputError, match=r"panel P\d+ is .* mm from its best rigid placement .*--panel-tol 1e-07"):
        panel_fit(m, 1e-7)
    assert panel_fit(rigid_fold(miura(2, 2), 60.0, frames=2), 1e-7) is None


def test_command_line_models_and_report(tmp_path: Path) -> None:
    import json
    import subprocess
    import sys

    from fabkit.io import write
    from fabkit.patterns import eggbox

    def fabkit(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "fabkit", *args], capture_output=True, text=True, cwd=tmp_path)

    write(tmp_path / "one.fold", one_crease())
    write(tmp_path / "egg.fold", eggbox(2, 2))
    r = fabkit("fold", "one.fold", "--model", "auto", "-p", "50", "-o", "rigid.fold")
    assert r.returncode == 0 and "rigid model" in r.stdout, r.stderr
    r = fabkit("fold", "one.fold", "--model", "compliant", "-p", "40", "--steps", "4", "-o", "c.fold", "--report", "r.json")
    assert r.returncode == 0 and "compliant model; max strain" in r.stdout, r.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["model"] == "compliant" and len(report["steps"]) == 4
    assert {"energy_N_mm", "newton_iterations", "flipped_creases", "percent"} <= set(report["steps"][0])
    assert len(report["faces_strain"]) == 2 and abs(report["creases_angleError_deg"]["0"]) < 1e-6
    # the eggbox folds neither way from flat: one line, exit 2, no output
    r = fabkit("fold", "egg.fold", "--model", "auto", "-p", "40", "--steps", "4", "-o", "egg-out.fold")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "compliant model folds this pattern only" in r.stderr
    assert not (tmp_path / "egg-out.fold").exists()
    r = fabkit("fold", "egg.fold", "--model", "bent", "-o", "x.fold")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--model" in r.stderr
    assert not (tmp_path / "x.fold").exists()


def test_square_base_at_100_percent_reaches_its_flat_folded_state() -> None:
    from fabkit.io import read_crease_pattern
    from fabkit.render import face_normals

    cp = read_crease_pattern(CORPUS / "squareBase.svg")
    m = fold(cp, 100.0, steps=5)
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    np.testing.assert_allclose(m.edges_foldAngle[-1, crease], cp.edges_foldAngle[crease], atol=1e-6)
    normals = face_normals(m.vertices_coords[-1], cp.faces_vertices)
    np.testing.assert_allclose(np.abs(normals[:, 2]), 1.0, atol=1e-6)
    assert m.report["flipped_creases"] == []


def test_waterbomb_tessellation_at_100_percent_reaches_its_flat_folded_state() -> None:
    from fabkit.patterns import waterbomb
    from fabkit.render import face_normals

    cp = waterbomb(3, 3)
    m = fold(cp, 100.0)
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    np.testing.assert_allclose(m.edges_foldAngle[-1, crease], cp.edges_foldAngle[crease], atol=1e-3)
    normals = face_normals(m.vertices_coords[-1], cp.faces_vertices)
    np.testing.assert_allclose(np.abs(normals[:, 2]), 1.0, atol=1e-6)
    assert m.faces_strain[-1].max() < 1e-6


def test_sign_and_face_guards_match_finite_differences() -> None:
    # one-sided springs: creases on the wrong side of flat, creases past a cap
    cp = miura(2, 2)
    model = bar_hinge(cp, Stiffness(), root_face(cp))
    rng = np.random.default_rng(5)
    x = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)]) + rng.normal(0, 2.0, (cp.num_vertices, 3))
    ref = np.zeros(len(model.hinges))
    plain, guarded = Load(model.hinge_target * 0.3), Load(model.hinge_target * 0.3, 1e3, 0.02)
    from fabkit.compliant.model import unwrapped_angles

    rho = unwrapped_angles(model, x, ref)
    side = rho * np.sign(model.hinge_target)
    assert (side < 0).any() and (side > 0.02 * np.abs(model.hinge_target)).any()  # both springs act here
    wrong = np.minimum(side, 0.0)
    over = np.maximum(side - 0.02 * np.abs(model.hinge_target), 0.0)
    extra = 0.5e3 * float(np.sum(model.hinge_stiffness * (wrong**2 + over**2)))
    assert energy(model, x, guarded, ref) == pytest.approx(energy(model, x, plain, ref) + extra, rel=1e-12)
    e, g, hess = energy_parts(model, x, guarded, ref)
    free = model.free_dofs
    eps = 1e-6
    for t in rng.choice(len(free), 6, replace=False):
        d = np.zeros(3 * cp.num_vertices)
        d[free[t]] = eps
        d = d.reshape(-1, 3)
        fd = (energy(model, x + d, guarded, ref) - energy(model, x - d, guarded, ref)) / (2 * eps)
        assert g[t] == pytest.approx(fd, rel=1e-5, abs=1e-6)
        _, gp, _ = energy_parts(model, x + d, guarded, ref, hessian=False)
        _, gm, _ = energy_parts(model, x - d, guarded, ref, hessian=False)
        np.testing.assert_allclose(hess[:, t].toarray().ravel(), (gp - gm) / (2 * eps), rtol=1e-4, atol=1e-3)


def test_two_sheets_fold_separately_each_held_by_its_base_face() -> None:
    a = one_crease()
    v = np.vstack([a.vertices_coords, a.vertices_coords + [0.0, 3.0]])
    e = np.vstack([a.edges_vertices, a.edges_vertices + a.num_vertices])
    cp = CreasePattern(v, e, np.r_[a.edges_assignment, a.edges_assignment], np.r_[a.edges_foldAngle, a.edges_foldAngle])
    m = fold(cp, 50.0, steps=3)
    crease = np.flatnonzero(cp.edges_assignment == "V")
    np.testing.assert_allclose(m.edges_foldAngle[-1, crease], np.pi / 2, atol=1e-8)
    assert m.report["sheets"] == 2
    # each sheet keeps one face flat where it was drawn
    z = m.vertices_coords[-1][:, 2]
    assert np.sum(np.abs(z[:6]) < 1e-12) >= 4 and np.sum(np.abs(z[6:]) < 1e-12) >= 4


# ------------------------------------------------------------------ saddles
def test_a_saddle_of_the_symmetric_path_is_left_for_a_minimum(monkeypatch) -> None:
    """Origami Simulator's hypar: Newton from the seeded start converges to a symmetric state
    whose Hessian has a negative eigenvalue (a saddle; checked densely, independently of the
    factorisation's inertia); the solver leaves it along that mode for a state of lower energy
    where every eigenvalue is positive."""
    import warnings

    from fabkit.compliant import solve as S
    from fabkit.io import read_crease_pattern

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cp = read_crease_pattern(CORPUS / "hypar.svg")
    model = bar_hinge(cp, Stiffness(), 0)
    scale = float(np.ptp(cp.vertices_coords, axis=0).max())
    load = Load(0.05 * model.hinge_target, S.SIGN_GUARD)
    x0 = S.seed(model, load.rest, scale)
    r0 = S.unwrapped_angles(model, x0, np.zeros(len(model.hinges)))

    def lowest(x, ref) -> float:
        _, _, hess = energy_parts(model, x, load, ref)
        return float(np.linalg.eigvalsh(hess.toarray())[0])

    monkeypatch.setattr(S, "MAX_SADDLE_ESCAPES", 0)
    xs, rs, _, _, converged = S._newton(model, x0, load, r0, S.Newton(), scale)
    assert converged and lowest(xs, rs) < -1e-6  # the premise: a saddle
    monkeypatch.setattr(S, "MAX_SADDLE_ESCAPES", 3)
    factor = S.Factor()
    xm, rm, _, _, converged = S._newton(model, x0, load, r0, S.Newton(), scale, factor)
    assert converged and factor.saddle_escapes >= 1
    assert lowest(xm, rm) > 0.0
    assert energy(model, xm, load, rm) < energy(model, xs, load, rs)
    # the escape is reproducible to the bit (the path of a symmetric pattern follows its kick)
    again = S._newton(model, x0, load, r0, S.Newton(), scale, S.Factor())[0]
    assert np.array_equal(again, xm)

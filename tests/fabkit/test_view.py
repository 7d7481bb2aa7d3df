"""fabkit view without a browser: the scene's arrays from first principles, the viewer's state
and exports in process, the command line's refusals, the static page's self-containment.
The browser tests are in test_view_browser.py."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fabkit.model import FoldedState, Motion
from fabkit.patterns import miura
from fabkit.view.scene import (
    STRAIN_BINS,
    bracket,
    hex_rgb,
    panel_meshes,
    sheet_layout,
    sheet_mesh,
    state_at,
    strain_at,
    strain_bins,
    strain_rgb,
    view_motion,
)

FABKIT = str(Path(sys.executable).with_name("fabkit"))


@pytest.fixture(scope="module")
def folded():
    from fabkit.rigid import fold

    cp = miura(rows=3, cols=3, a=20.0, b=20.0, angle=60.0)
    return fold(cp, percent=95.0, frames=12)


# ------------------------------------------------------------------ motion
def test_view_motion_starts_flat_sorted_and_interpolates_linearly(folded):
    shuffled = Motion(folded.crease_pattern, folded.vertices_coords[::-1], folded.edges_foldAngle[::-1],
                      folded.percents[::-1])
    vm = view_motion(shuffled, model="rigid")
    cp = folded.crease_pattern
    assert vm.percents[0] == 0.0 and (np.diff(vm.percents) > 0).all() and len(vm.percents) == len(folded) + 1
    assert np.allclose(vm.coords[0][:, :2], cp.vertices_coords) and not vm.coords[0][:, 2].any()
    # at a frame's percent, the frame itself; half-way, the mean of the two frames
    k = 5
    assert np.array_equal(state_at(vm, vm.percents[k]).vertices_coords, vm.coords[k])
    mid = 0.5 * (vm.percents[k] + vm.percents[k + 1])
    assert np.allclose(state_at(vm, mid).vertices_coords, 0.5 * (vm.coords[k] + vm.coords[k + 1]))
    # clamped to the motion
    assert np.array_equal(state_at(vm, 500.0).vertices_coords, vm.coords[-1])
    assert state_at(vm, -3.0).percent == 0.0
    assert bracket(vm.percents, 0.0) == (0, 0, 0.0)


def test_motion_upto_ends_at_that_percent_and_frames_stay_rigid(folded):
    vm = view_motion(folded)
    part = vm.motion(40.0)
    assert part.percents[-1] == 40.0 and (np.diff(part.percents) > 0).all()
    # every kept frame is one of the solver's states: edge lengths those of the flat sheet (isometry)
    cp = folded.crease_pattern
    e = np.asarray(cp.edges_vertices)
    flat = np.linalg.norm(np.diff(cp.vertices_coords[e], axis=1)[:, 0], axis=1)
    for coords in part.vertices_coords[:-1]:
        assert np.allclose(np.linalg.norm(coords[e[:, 0]] - coords[e[:, 1]], axis=1), flat, rtol=1e-9)


def test_a_single_state_becomes_flat_to_it_and_strain_interpolates():
    cp = miura(rows=1, cols=2)
    lifted = np.column_stack([cp.vertices_coords, np.linspace(0, 4, cp.num_vertices)])
    state = FoldedState(cp, lifted, np.full(cp.num_edges, 0.1), 50.0)
    strain = np.arange(cp.num_faces, dtype=float)[None] + 1.0
    vm = view_motion(state, strain=strain)
    assert list(vm.percents) == [0.0, 50.0]
    assert np.allclose(strain_at(vm, 25.0), 0.5 * strain[0])
    assert view_motion(state).strain is None


# ------------------------------------------------------------------- sheet
def test_sheet_triangles_tile_the_sheet_and_creases_keep_render_colours():
    cp = miura(rows=2, cols=3)
    mesh = sheet_mesh(cp)
    xy = cp.vertices_coords
    t = xy[mesh.triangles]
    area = 0.5 * np.abs(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]))
    assert area.sum() == pytest.approx(cp.faces_area.sum(), rel=1e-12)
    # each face's triangles add up to that face's area
    assert np.allclose(np.bincount(mesh.triangle_faces, area, cp.num_faces), cp.faces_area)
    assignment = np.asarray(cp.edges_assignment).astype(str)
    drawn = assignment[assignment != "F"]
    assert len(mesh.segments) == len(drawn)
    assert (mesh.segment_rgb[drawn == "M"] == hex_rgb("#d62728")).all()
    assert (mesh.segment_rgb[drawn == "V"] == hex_rgb("#1f5bd6")).all()


def test_layout_puts_the_pattern_beside_the_folded_state(folded):
    vm = view_motion(folded)
    layout = sheet_layout(vm)
    pattern = layout.place_pattern(vm.crease_pattern)
    states = layout.place(vm.coords.reshape(-1, 3))
    assert pattern[:, 0].max() < states[:, 0].min()  # beside, on the -x side
    assert np.ptp(pattern[:, 2]) == 0.0
    extent = np.ptp(pattern[:, :2], axis=0)
    assert np.hypot(*extent) == pytest.approx(2.0, rel=1e-6)  # the sheet is 2 scene units across


def test_strain_steps_run_blue_to_red():
    steps = strain_bins(np.array([0.0, 0.5, 0.999, 1.0]))
    assert list(steps) == [0, STRAIN_BINS // 2, STRAIN_BINS - 1, STRAIN_BINS - 1]
    blue, red = strain_rgb(0), strain_rgb(STRAIN_BINS - 1)
    assert blue[2] > blue[0] and red[0] > red[2]
    assert list(strain_bins(np.zeros(3))) == [0, 0, 0]


# ------------------------------------------------------------------ panels
def test_placed_plies_move_rigidly_and_keep_their_volume(folded):
    from thick_panels import build_panels

    vm = view_motion(folded)
    ps = build_panels(vm.crease_pattern, 2.0, fold_range=vm.motion(70.0))
    meshes = panel_meshes(ps)
    assert np.allclose(meshes.placed(FoldedState.flat(vm.crease_pattern)), meshes.vertices, atol=1e-9)
    state = state_at(vm, vm.percents[6])
    moved = meshes.placed(state)
    for q in range(len(ps.plies)):  # pairwise distances of each ply's vertices are kept
        ids = np.flatnonzero(meshes.vertex_ply == q)
        a, b = meshes.vertices[ids], moved[ids]
        da = np.linalg.norm(a[:, None] - a[None], axis=2)
        db = np.linalg.norm(b[:, None] - b[None], axis=2)
        assert np.allclose(da, db, atol=1e-9)
    # divergence theorem over the stacked closed meshes: their volume is the plies' exact volume
    t = moved[meshes.triangles]
    volume = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0
    assert volume == pytest.approx(ps.volumes().sum(), rel=1e-9)
    groups = meshes.groups(red=[0, 3])
    assert [g[0] for g in groups] == ["top", "bottom", "collision"]
    assert sum(len(g[2]) for g in groups) == len(meshes.triangles)


# ------------------------------------------------------------------ viewer
needs_viser = pytest.mark.skipif(importlib.util.find_spec("viser") is None,
                                 reason="the extra `view` (viser) is not installed")


@pytest.fixture()
def viewer(folded):
    from fabkit.view.server import Viewer, free_port

    vm = view_motion(folded, model="rigid")
    v = Viewer(vm, title="miura.fold", port=free_port(), thickness=3.0, trim=70.0)
    yield v
    v.stop()


@needs_viser
def test_viewer_pushes_states_and_highlights_the_first_collision(viewer):
    v = viewer
    before = np.array(v.sheet.vertices)
    v.set_percent(60.0)
    after = np.array(v.sheet.vertices)
    assert np.allclose(after, v.layout.place(state_at(v.vm, 60.0).vertices_coords))
    assert np.ptp(after[:, 2]) > 0.1 and np.ptp(before[:, 2]) == 0.0
    assert "60.0%" in v.gui["readout"].content
    v.set_collisions(True)  # panels trimmed for 70%: they collide just beyond
    report = v.collisions()
    assert not report.ok and 70.0 <= report.first_percent <= 75.0
    assert v.show_panels and [n.name for n, _ in v._panel_nodes] == ["/panels/top", "/panels/bottom"]
    v.set_percent(report.first_percent)
    red = {q for pair in report.pairs for q in pair.plies}
    assert set(v._panel_red) == red and v._panel_nodes[-1][0].name == "/panels/collision"
    assert "first collision at" in v.gui["message"].content
    v.set_percent(10.0)
    assert v._panel_red == ()


@needs_viser
def test_exports_read_back_as_the_state_shown(viewer, tmp_path):
    from fabkit.io import read

    v = viewer
    v.set_percent(55.0)
    fold = v.export("FOLD")
    assert fold.name == "miura-55pct.fold"
    (tmp_path / fold.name).write_bytes(fold.content)
    back = read(tmp_path / fold.name)
    assert isinstance(back, Motion)
    assert np.allclose(back.final.vertices_coords, v.state().vertices_coords, atol=1e-9)
    obj = v.export("OBJ").content.decode()
    rows = [line.split()[1:] for line in obj.splitlines() if line.startswith("v ")]
    coords = np.array(rows, dtype=float)
    assert np.allclose(coords, v.state().vertices_coords, atol=1e-9)
    assert sum(line.startswith("f ") for line in obj.splitlines()) == v.vm.crease_pattern.num_faces


@needs_viser
def test_step_export_holds_one_solid_per_ply():
    from fabkit.rigid import fold
    from fabkit.view.server import Viewer, free_port

    v = Viewer(view_motion(fold(miura(rows=1, cols=2), percent=60.0, frames=3)), port=free_port(), gui=False)
    try:
        step = v.export("STEP")
    finally:
        v.stop()
    text = step.content.decode("latin-1")
    assert text.startswith("ISO-10303-21")
    assert len(re.findall(r"MANIFOLD_SOLID_BREP", text)) == len(v.panel_meshes().panel_set.plies) == 4


# ------------------------------------------------------------ command line
def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([FABKIT, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


@needs_viser
def test_static_page_is_self_contained(tmp_path):
    _run("pattern", "miura", "--rows", "2", "--cols", "3", "-o", "m.fold", cwd=tmp_path)
    done = _run("view", "m.fold", "--percent", "60", "--export", "page.html", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "-> page.html" in done.stdout and "viser" not in done.stdout  # one line, no banner
    html = (tmp_path / "page.html").read_text()
    assert "__VISER_EMBED_DATA__" in html
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=\"http", html)
    assert not re.findall(r"https?://(?!www\.w3\.org/)[\w.-]+", html)


@pytest.fixture(scope="module")
def small_pattern(tmp_path_factory):
    from fabkit.io import write

    path = tmp_path_factory.mktemp("view") / "m.fold"
    write(path, miura(rows=1, cols=2))
    return path


@needs_viser
@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.fold"], "missing.fold"),
        (["{m}", "--export", "{dir}/page.png"], "--export"),
        (["{m}", "--model", "stiff"], "--model"),
        (["{m}", "--thickness", "0"], "--thickness"),
        (["{m}", "--trim", "120"], "--trim"),
        (["{m}", "--port", "70000"], "--port"),
    ],
)
def test_bad_input_exits_2_with_one_line(small_pattern, capsys, args, message):
    from fabkit.cli import main

    argv = ["view"] + [a.format(m=small_pattern, dir=small_pattern.parent) for a in args] + ["--no-browser"]
    with pytest.raises(SystemExit) as done:
        main(argv)
    err = capsys.readouterr().err
    assert done.value.code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not list(small_pattern.parent.glob("page*"))


@needs_viser
def test_soft_fold_panels_are_refused_naming_the_panel(tmp_path):
    from fabkit.view.server import Viewer, free_port

    cp = miura(rows=1, cols=2)
    bent = cp.vertices_coords.copy()
    z = 0.01 * (bent[:, 0] - bent[:, 0].mean()) ** 2  # every panel bends
    v = Viewer(view_motion(FoldedState(cp, np.column_stack([bent, z]), None, 100.0)), port=free_port())
    try:
        v.set_panels(True)
        assert not v.show_panels and "thick panels: panel P00" in v.gui["message"].content
    finally:
        v.stop()


def test_without_viser_the_message_names_the_extra(monkeypatch):
    from fabkit.errors import InputError
    from fabkit.view import require_viser

    monkeypatch.setitem(sys.modules, "viser", None)
    with pytest.raises(InputError, match=r"fabkit\[view\]"):
        require_viser()


def test_import_fabkit_view_stays_light():
    code = ("import sys, fabkit.view, fabkit.view.scene; "
            "print(any(m in sys.modules for m in ('viser', 'matplotlib', 'thick_panels')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip() == "False"


@needs_viser
def test_strain_colours_cover_the_sheet_and_play_reaches_the_end():
    from fabkit.view.server import Viewer, free_port

    cp = miura(rows=2, cols=2)
    lifted = np.column_stack([cp.vertices_coords, 0.05 * cp.vertices_coords[:, 0]])
    strain = np.linspace(0.0, 1e-3, cp.num_faces)[None]
    state = FoldedState(cp, lifted, np.full(cp.num_edges, 0.2), 80.0)
    v = Viewer(view_motion(state, strain=strain), port=free_port())
    try:
        v.set_percent(80.0)
        assert v.show_strain and not v.sheet.visible
        assert sum(len(n.faces) for n in v._strain_nodes) == len(v.mesh.triangles)  # every triangle, once
        colours = {tuple(int(c) for c in n.color) for n in v._strain_nodes}
        assert strain_rgb(0) in colours and strain_rgb(STRAIN_BINS - 1) in colours  # least blue, most red
        v.gui["strain"].value = False  # as the page's checkbox does
        v.show_strain = False
        v.set_percent(10.0)
        assert v.sheet.visible and not v._strain_nodes
        pushes = v.pushes
        v.play(seconds=0.2)
        assert v.percent == 80.0 and v.gui["slider"].value == 80.0 and v.pushes > pushes
    finally:
        v.stop()


def test_a_fold_file_gives_its_own_frames_cut_at_percent_with_their_strain(tmp_path, folded):
    from fabkit.compliant.motion import CompliantMotion
    from fabkit.io import write
    from fabkit.view.command import load_view_motion

    cp = folded.crease_pattern
    n = len(folded)
    strain = np.outer(np.arange(1, n + 1), np.linspace(1e-4, 2e-4, cp.num_faces))
    motion = CompliantMotion(cp, folded.vertices_coords, folded.edges_foldAngle, folded.percents, strain,
                             np.zeros((n, cp.num_edges)), {})
    write(tmp_path / "c.fold", motion)

    def no_fold(_):  # noqa: ANN001, ANN202 - a file with frames is never folded again
        raise AssertionError("folded")

    vm = load_view_motion(tmp_path / "c.fold", no_fold)
    assert vm.model == "frames of the file" and np.allclose(vm.percents[1:], folded.percents)
    assert vm.strain is not None and np.allclose(vm.strain[1:], strain, rtol=1e-9)
    cut = load_view_motion(tmp_path / "c.fold", no_fold, percent=50.0)
    assert cut.max_percent == 50.0 and np.allclose(cut.coords[-1], state_at(vm, 50.0).vertices_coords)


@needs_viser
def test_static_page_with_panels_holds_their_meshes(tmp_path, folded):
    import base64

    from fabkit.view.export import static_page

    vm = view_motion(folded)
    plain = static_page(vm, tmp_path / "plain.html", states=4)
    thick = static_page(vm, tmp_path / "thick.html", panels=True, trim=70.0, states=4)

    def scene_bytes(path: Path) -> int:
        data = re.search(r'__VISER_EMBED_DATA__="([^"]+)"', path.read_text()).group(1)
        return len(base64.b64decode(data))

    assert scene_bytes(thick) > 2 * scene_bytes(plain)  # the plies' vertices in every recorded state
    with pytest.raises(Exception, match="--export"):
        static_page(vm, tmp_path / "page.png")

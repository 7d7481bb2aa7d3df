"""The command line as a user runs it: exit codes, one-line errors, files written or not."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent.parent / "data"


def fabkit(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "fabkit", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def assert_one_line_error(result, fragment):
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [l for l in result.stderr.strip().splitlines() if l.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("name", ["miura", "eggbox", "waterbomb", "resch", "yoshimura", "square-twist"])
def test_every_pattern_works_with_defaults(name, tmp_path):
    out = tmp_path / f"{name}.fold"
    result = fabkit("pattern", name, "-o", out)
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert data["file_spec"] == 1.2 and len(data["faces_vertices"]) > 0
    assert set(data["edges_assignment"]) >= {"B"}


def test_miura_options_check_render_convert(tmp_path):
    cp = tmp_path / "m.fold"
    r = fabkit("pattern", "miura", "--rows", 3, "--cols", 4, "--a", 20, "--b", 15, "--angle", 60, "-o", cp)
    assert r.returncode == 0, r.stderr
    assert len(json.loads(cp.read_text())["faces_vertices"]) == 12
    r = fabkit("check", cp, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    report = json.loads(r.stdout)
    assert report["interior_vertices"] == 6 and report["kawasaki"]["ok"] and report["maekawa"]["ok"]
    r = fabkit("check", cp)
    assert r.returncode == 0 and "kawasaki" in r.stdout
    for suffix in (".svg", ".obj", ".stl", ".fold"):
        r = fabkit("convert", cp, tmp_path / f"c{suffix}")
        assert r.returncode == 0, r.stderr
        assert (tmp_path / f"c{suffix}").stat().st_size > 0
    r = fabkit("render", cp, "-o", tmp_path / "m.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"


def test_check_reports_violations_with_exit_1(tmp_path):
    # the eggbox is developable but not flat-foldable: Kawasaki fails at every interior vertex
    cp = tmp_path / "e.fold"
    assert fabkit("pattern", "eggbox", "--rows", 3, "--cols", 3, "--angle", 60, "-o", cp).returncode == 0
    r = fabkit("check", cp, "--json")
    assert r.returncode == 1
    report = json.loads(r.stdout)
    assert len(report["kawasaki"]["failing_vertices"]) == report["interior_vertices"] == 4
    assert report["kawasaki"]["worst"] == pytest.approx(120.0)  # |4 x 60 - 360|
    assert report["developability"]["ok"]
    # Resch's triangle pattern folds to a 3D form, not flat: Maekawa fails, Kawasaki holds
    cp = tmp_path / "r.fold"
    assert fabkit("pattern", "resch", "-o", cp).returncode == 0
    r = fabkit("check", cp, "--json")
    assert r.returncode == 1
    report = json.loads(r.stdout)
    assert report["kawasaki"]["ok"] and not report["maekawa"]["ok"]
    assert len(report["maekawa"]["failing_vertices"]) == report["interior_vertices"]


@pytest.mark.parametrize(
    "content, fragment",
    [
        ('{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,', "not valid JSON at line 1"),
        ('{"vertices_coords": [[0,0],[1,0],[1,1]], "edges_vertices": [[0,1],[1,7]], "edges_assignment": ["B","B"]}', "refer to vertex 7"),
        ('{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]], "edges_vertices": [[0,2],[1,3]], "edges_assignment": ["M","V"]}', "cross at (0.5, 0.5)"),
        ('{"vertices_coords": [[0,0],[1,0],[1,1]], "edges_vertices": [[0,1],[1,2],[2,0]], "edges_assignment": ["B","B","Z"]}', "unknown assignment 'Z'"),
    ],
)
def test_bad_fold_inputs_exit_2_with_one_line(tmp_path, content, fragment):
    src = tmp_path / "bad.fold"
    src.write_text(content)
    out = tmp_path / "out.svg"
    result = fabkit("convert", src, out)
    assert_one_line_error(result, fragment)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [src], "no partial output left behind"


def test_missing_file_and_bad_suffixes(tmp_path):
    assert_one_line_error(fabkit("check", tmp_path / "nope.fold"), "no such file")
    (tmp_path / "a.txt").write_text("x")
    assert_one_line_error(fabkit("check", tmp_path / "a.txt"), "cannot read .txt")
    cp = tmp_path / "m.fold"
    fabkit("pattern", "miura", "-o", cp)
    assert_one_line_error(fabkit("convert", cp, tmp_path / "m.dwg"), "cannot write .dwg")


def test_truncated_svg_exits_2(tmp_path):
    src = tmp_path / "cut.svg"
    src.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><line x1="0" y1="0" x2="10" y2="10" stroke="#f00"')
    assert_one_line_error(fabkit("convert", src, tmp_path / "cut.fold"), "cut.svg")
    assert not (tmp_path / "cut.fold").exists()


def test_bad_generator_parameter_exits_2(tmp_path):
    out = tmp_path / "m.fold"
    r = fabkit("pattern", "miura", "--angle", 95, "-o", out)
    assert_one_line_error(r, "angle")
    assert not out.exists()


def test_help_everywhere():
    for args in ([], ["pattern"], ["check"], ["convert"], ["render"], ["demo"], ["pattern", "miura"]):
        r = fabkit(*args, "--help")
        assert r.returncode == 0, (args, r.stderr)
        assert "Usage" in r.stdout
    assert "Example" in fabkit("check", "--help").stdout


def test_demo_writes_its_files(tmp_path):
    r = fabkit("demo", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"miura.fold", "miura.svg", "miura-cp.png", "check.json"} <= names


@pytest.mark.parametrize(
    "name", ["miura_illustrator", "waterbomb_inkscape", "square_base", "degree4_vertex"]
)
def test_real_style_svgs_check_flat_foldable(name):
    r = fabkit("check", DATA / "svg" / f"{name}.svg", "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    report = json.loads(r.stdout)
    assert report["interior_vertices"] > 0 and report["kawasaki"]["ok"] and report["maekawa"]["ok"]


def test_resch_svg_is_developable_not_flat_foldable():
    r = fabkit("check", DATA / "svg" / "resch_triangles.svg", "--json")
    assert r.returncode == 1
    report = json.loads(r.stdout)
    assert report["developability"]["ok"] and report["kawasaki"]["ok"]
    assert report["maekawa"]["failing_vertices"] and not report["maekawa"]["ok"]


def test_fold_then_check_and_render_a_miura(tmp_path):
    cp, folded = tmp_path / "m.fold", tmp_path / "f.fold"
    assert fabkit("pattern", "miura", "--rows", 3, "--cols", 3, "-o", cp).returncode == 0
    r = fabkit("fold", cp, "--percent", 60, "--frames", 4, "-o", folded)
    assert r.returncode == 0, r.stderr
    data = json.loads(folded.read_text())
    assert data["frame_classes"] == ["foldedForm"] and len(data["file_frames"]) == 4
    r = fabkit("check", folded, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    report = json.loads(r.stdout)
    assert report["isometry"]["worst"] < 1e-9 and report["planarity"]["worst"] < 1e-9
    assert report["rigid_dof"]["dof"] == 1  # the Miura-ori is a one-DOF mechanism
    assert fabkit("render", folded, "-o", tmp_path / "f.gif").returncode == 0
    assert (tmp_path / "f.gif").read_bytes()[:3] == b"GIF"
    assert_one_line_error(fabkit("fold", cp, "--percent", 150, "-o", tmp_path / "x.fold"), "--percent")
    assert not (tmp_path / "x.fold").exists()


def test_softfold_command(tmp_path):
    fold_map = tmp_path / "map.json"
    fold_map.write_text(json.dumps({
        "boundary": [[0, 0], [100, 0], [100, 60], [0, 60]],
        "folds": [{"points": [[50, 0], [50, 60]], "magnitude": 90, "sharpness": 1}],
        "max_width": 20,
    }))
    r = fabkit("softfold", fold_map, "-o", tmp_path / "s.fold", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["stats"]["vertices"] > 100
    r = fabkit("check", tmp_path / "s.fold", "--json")
    assert json.loads(r.stdout)["isometry"]["worst"] < 1e-6
    fold_map.write_text(json.dumps({"boundary": [[0, 0], [1, 0]], "folds": []}))
    assert_one_line_error(fabkit("softfold", fold_map, "-o", tmp_path / "t.fold"), "boundary")
    assert not (tmp_path / "t.fold").exists()


def test_panels_and_cut_commands(tmp_path):
    cp = tmp_path / "m.fold"
    assert fabkit("pattern", "miura", "--rows", 2, "--cols", 3, "-o", cp).returncode == 0
    step = tmp_path / "p.step"
    r = fabkit("panels", cp, "-t", 3, "-p", 60, "--step", step, "--report", tmp_path / "r.json", "--check-collisions")
    assert r.returncode == 0, r.stderr
    assert step.read_text(errors="ignore").startswith("ISO-10303-21")
    report = json.loads((tmp_path / "r.json").read_text())
    assert len(report["panels"]) == 6
    # a thickness the fold range cannot take: exit 2, one line, no STEP
    r = fabkit("panels", cp, "-t", 80, "-p", 95, "--step", tmp_path / "thick.step")
    assert_one_line_error(r, "largest thickness that works")
    assert not (tmp_path / "thick.step").exists()
    r = fabkit("cut", cp, "-p", 60, "-m", "plywood", "--sheet", "600x400", "-o", tmp_path / "cut" / "job.dxf", "--no-previews")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cut" / "job-1.dxf").exists() and (tmp_path / "cut" / "job-parts.csv").exists()
    r = fabkit("cut", cp, "-p", 60, "--sheet", "30x20", "-o", tmp_path / "small" / "job.dxf")
    assert_one_line_error(r, "does not fit the 30 x 20 mm sheet")
    assert not (tmp_path / "small").exists() or not any((tmp_path / "small").iterdir())


def test_rigid_refusal_says_what_to_try_next(tmp_path):
    """A crane has no rigid motion: the rigid fold refuses in one line naming --model auto, and
    auto folds it compliantly, saying which model it used."""
    crane = DATA / "corpus" / "origami_simulator" / "crane.svg"
    out = tmp_path / "crane.fold"
    result = fabkit("fold", crane, "--percent", "30", "-o", out)
    assert_one_line_error(result, "no rigid motion continues")
    assert "try --model auto" in result.stderr
    assert not out.exists()
    result = fabkit("fold", crane, "--percent", "30", "--model", "auto", "-o", out)
    assert result.returncode == 0, result.stderr
    assert "compliant model" in result.stdout and out.exists()

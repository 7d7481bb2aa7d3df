"""The output contract (DESIGN.md, Outputs; issue 15, items 1, 2, 5).

All outputs of one run appear together when it succeeds; a failed run leaves
every output, new or pre-existing, as it was (sha256 of every file in the
output folder before and after, no temporaries left). Output names never
collide, whatever dots or spaces the stem holds. Usage errors are one line and
exit 2.

Runs call ``fabkit.cli.main`` in-process; a few end-to-end cases run the
command. Failures are made three ways: an output's path is a directory, its
parent is a file, or the k-th output of the run fails as it is registered
(``Stage.reserve`` raising ENOSPC), for every k in turn.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fabkit.cli import main
from fabkit.errors import InputError
from fabkit.io import atomic
from fabkit.io.atomic import atomic_open, atomic_path, distinct_outputs, staged_outputs

FOLD_MAP = {
    "boundary": [[0, 0], [100, 0], [100, 60], [0, 60]],
    "folds": [{"points": [[50, 0], [50, 60]], "magnitude": 90, "sharpness": 1}],
    "max_width": 20,
}


# ------------------------------------------------------------------ helpers
def run(*argv) -> tuple[int, str, str]:
    """``fabkit ARGV`` in-process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main([str(a) for a in argv])
            code = 0
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    return code, out.getvalue(), err.getvalue()


def ok(result) -> str:
    code, out, err = result
    assert code == 0, (out, err)
    return out


def one_line_error(result, fragment: str = "", code: int = 2) -> str:
    status, out, err = result
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == code, (status, out, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("fabkit: error: "), lines[0]
    assert "Traceback" not in err
    assert fragment in lines[0], lines[0]
    return lines[0]


def snapshot(folder: Path) -> dict[str, str]:
    """Every entry under ``folder`` (hidden ones too): files by sha256, directories as ``dir``."""
    entries = {}
    for root, dirs, files in os.walk(folder):
        for d in dirs:
            entries[os.path.relpath(os.path.join(root, d), folder) + "/"] = "dir"
        for f in files:
            path = os.path.join(root, f)
            entries[os.path.relpath(path, folder)] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return entries


def seed_old_outputs(folder: Path, names) -> None:
    """Pre-existing outputs with content no writer produces."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).write_bytes(f"old {name}\n".encode())


class Fault:
    """The ``k``-th output registered in the run's stage fails (ENOSPC) as it is registered."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch, k: int) -> None:
        self.k, self.calls = k, 0
        reserve = atomic.Stage.reserve

        def failing(stage, target):
            self.calls += 1
            if self.calls == self.k + 1:
                raise OSError(errno.ENOSPC, "No space left on device", str(target))
            return reserve(stage, target)

        monkeypatch.setattr(atomic.Stage, "reserve", failing)


def fail_each_output(monkeypatch, folder: Path, argv: list, names: list[str], old: bool = True) -> None:
    """Make each of the run's ``names`` fail in turn; the folder must be exactly as before each time."""
    for k, name in enumerate(names):
        if folder.exists():
            shutil.rmtree(folder)
            folder.mkdir()
        if old:
            seed_old_outputs(folder, names)
        before = snapshot(folder) if folder.exists() else None
        with monkeypatch.context() as m:
            fault = Fault(m, k)
            line = one_line_error(run(*argv), "No space left on device")
        assert fault.calls == k + 1, f"{name}: the run registered {fault.calls} outputs, not {k + 1}"
        assert name in line, (name, line)
        assert (snapshot(folder) if folder.exists() else None) == before, name


# ----------------------------------------------------------------- inputs
@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """A 2 x 2 Miura-ori, its motion to 60% (5 frames), a soft-folding map: outside every output folder."""
    d = tmp_path_factory.mktemp("inputs")
    ok(run("pattern", "miura", "--rows", 2, "--cols", 2, "-o", d / "m.fold"))
    ok(run("fold", d / "m.fold", "--percent", 60, "--frames", 5, "-o", d / "f.fold"))
    (d / "map.json").write_text(json.dumps(FOLD_MAP))
    return {"cp": d / "m.fold", "folded": d / "f.fold", "map": d / "map.json"}


@pytest.fixture()
def quick_picture(monkeypatch):
    """``render_panels`` stand-in: a small PNG through ``atomic_path``, as the real one writes.

    The real picture of even a 2 x 2 Miura takes seconds (thick_panels.report._rasterize);
    the contract lives in fabkit.io.atomic, which both go through.
    """
    import thick_panels
    from PIL import Image

    def picture(panel_set, state, path, **kwargs):
        if not str(path).lower().endswith(".png"):
            raise InputError("panel pictures are .png", where=str(path))
        with atomic_path(path) as tmp:
            Image.new("RGB", (8, 8), "white").save(tmp, format="PNG")

    monkeypatch.setattr(thick_panels, "render_panels", picture)


_PANEL_SETS: dict = {}


@pytest.fixture()
def fast_panels(monkeypatch):
    """``build_panels`` memoised: every run here trims the same 2 x 2 motion (the outputs are the subject)."""
    import thick_panels

    build = thick_panels.build_panels

    def memo(cp, thickness, **kwargs):
        key = (cp.num_vertices, float(thickness), kwargs.get("style"), kwargs.get("hinge"))
        if key not in _PANEL_SETS:
            _PANEL_SETS[key] = build(cp, thickness, **kwargs)
        return _PANEL_SETS[key]

    monkeypatch.setattr(thick_panels, "build_panels", memo)


_LAYOUTS: dict = {}


@pytest.fixture()
def fast_layout(monkeypatch):
    """``layout_parts`` (nesting) memoised likewise: the same parts on the same stock in every run here."""
    import cutfiles.layout

    layout = cutfiles.layout.layout_parts

    def memo(parts, material, sheet=(600.0, 400.0), **kwargs):
        key = (len(parts), material.name, material.thickness, tuple(sheet), kwargs.get("kerf"))
        if key not in _LAYOUTS:
            _LAYOUTS[key] = layout(parts, material, sheet, **kwargs)
        return _LAYOUTS[key]

    monkeypatch.setattr(cutfiles.layout, "layout_parts", memo)


@pytest.fixture()
def quick_previews(monkeypatch):
    """Sheet previews and the assembly map as tiny files through ``atomic_path``, as the real ones write.

    The real ones (matplotlib, seconds per run) are run by ``cut_names`` and
    ``test_cut_failing_writers_and_directories``.
    """
    import cutfiles.preview

    def sheet_png(sheet, path, colors=None, *, dpi=150):
        with atomic_path(path) as tmp:
            tmp.write_bytes(b"png " + sheet.name.encode())
        return Path(path)

    def assembly(layout, png, pdf=None):
        for path in (png, pdf):
            with atomic_path(path) as tmp:
                tmp.write_bytes(b"assembly")
        return [Path(png), Path(pdf)]

    monkeypatch.setattr(cutfiles.preview, "render_sheet", sheet_png)
    monkeypatch.setattr(cutfiles.preview, "render_assembly_map", assembly)


# ------------------------------------------------------------ the stage
def test_a_stage_moves_everything_together_or_nothing(tmp_path):
    (tmp_path / "old.txt").write_text("old")
    with staged_outputs():
        with atomic_open(tmp_path / "old.txt") as f:
            f.write("new")
        with atomic_path(tmp_path / "sub" / "pic.png") as tmp:
            tmp.write_bytes(b"png")
        assert (tmp_path / "old.txt").read_text() == "old", "nothing moves before the stage ends"
        assert not (tmp_path / "sub" / "pic.png").exists()
        assert atomic.readable_path(tmp_path / "old.txt").read_text() == "new"
    assert (tmp_path / "old.txt").read_text() == "new"
    assert (tmp_path / "sub" / "pic.png").read_bytes() == b"png"
    assert sorted(snapshot(tmp_path)) == ["old.txt", "sub/", "sub/pic.png"]

    before = snapshot(tmp_path)
    with pytest.raises(RuntimeError):
        with staged_outputs():
            with atomic_open(tmp_path / "old.txt") as f:
                f.write("newer")
            with atomic_open(tmp_path / "made" / "deep" / "x.txt") as f:
                f.write("x")
            raise RuntimeError("the run fails after both were written")
    assert snapshot(tmp_path) == before, "the old file is kept, the made directories are gone"


def test_a_failed_move_puts_every_target_back(tmp_path, monkeypatch):
    names = ["a.txt", "b.txt", "c.txt", "d.txt"]
    seed_old_outputs(tmp_path, names[:2])  # a, b exist; c, d are new
    before = snapshot(tmp_path)
    replace, moves = os.replace, []

    def flaky(src, dst):
        if str(dst).endswith("c.txt"):
            raise OSError(errno.EIO, "Input/output error", str(dst))
        moves.append((Path(src).name, Path(dst).name))
        return replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", flaky)
    with pytest.raises(OSError):
        with staged_outputs():
            for name in names:
                with atomic_open(tmp_path / name) as f:
                    f.write("new " + name)
    into_place = [dst for src, dst in moves if ".part" in src]
    restored = [dst for src, dst in moves if ".bak" in src]
    assert into_place == ["a.txt", "b.txt"], "a and b were moved into place before c failed"
    assert restored == ["b.txt", "a.txt"], "and then put back from their backups"
    assert snapshot(tmp_path) == before


def test_two_outputs_with_one_path_are_refused(tmp_path):
    with pytest.raises(InputError, match="same file"):
        with staged_outputs():
            with atomic_open(tmp_path / "x.json") as f:
                f.write("1")
            with atomic_open(tmp_path / "sub" / ".." / "x.json") as f:
                f.write("2")
    assert snapshot(tmp_path) == {}
    with pytest.raises(InputError, match="--report and --png both name"):
        distinct_outputs({"--step": tmp_path / "p.step", "--report": tmp_path / "p.png", "--png": tmp_path / "p.png"})
    distinct_outputs({"--step": tmp_path / "p.step", "--report": None, "--png": tmp_path / "p.png"})


def test_outside_a_stage_files_are_written_one_by_one(tmp_path):
    with atomic_open(tmp_path / "a.txt") as f:
        f.write("a")
    assert (tmp_path / "a.txt").read_text() == "a"
    with pytest.raises(InputError, match="is a directory"):
        with atomic_open(tmp_path) as f:
            f.write("never")
    assert snapshot(tmp_path) == {"a.txt": hashlib.sha256(b"a").hexdigest()}


# --------------------------------------------------------------- panels
def test_panels_each_output_failing_leaves_the_folder_as_it_was(inputs, tmp_path, monkeypatch, quick_picture,
                                                                    fast_panels):
    out = tmp_path / "out"
    argv = ["panels", inputs["folded"], "-t", 3, "-p", 60, "--step", out / "p.step", "--report", out / "r.json"]
    fail_each_output(monkeypatch, out, argv, ["p.step", "r.json", "p.png"])
    # the real thing: the report's path is a directory; the STEP and PNG there before stay as they were
    seed_old_outputs(out, ["p.step", "p.png"])
    (out / "r.json").unlink()
    (out / "r.json").mkdir()
    before = snapshot(out)
    one_line_error(run(*argv), "is a directory")
    assert snapshot(out) == before
    # new outputs only: nothing appears when the picture's parent is a file
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    (fresh / "file").write_text("a file")
    before = snapshot(fresh)
    one_line_error(run("panels", inputs["folded"], "-t", 3, "-p", 60, "--step", fresh / "p.step",
                       "--png", fresh / "file" / "p.png"), "is not a directory")
    assert snapshot(fresh) == before


def test_panels_refuses_two_outputs_with_one_name_before_any_work(inputs, tmp_path):
    line = one_line_error(run("panels", inputs["folded"], "-t", 3, "-p", 60, "--step", tmp_path / "p.step",
                              "--report", tmp_path / "p.png"), "--report and --png both name")
    assert "p.png" in line
    assert snapshot(tmp_path) == {}


def test_an_output_never_replaces_the_input(inputs, tmp_path):
    drawing = tmp_path / "job-1.svg"
    ok(run("convert", inputs["cp"], drawing))
    folded = tmp_path / "f.fold"
    folded.write_bytes(inputs["folded"].read_bytes())
    before = snapshot(tmp_path)
    one_line_error(run("cut", drawing, "-m", "cardboard", "--style", "score", "-o", tmp_path / "job.dxf"),
                   "IN and -o (1.svg) both name")
    one_line_error(run("panels", folded, "-t", 3, "-p", 60, "--step", tmp_path / "p.step", "--report", folded),
                   "IN and --report both name")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("stem", ["job.v2", "my panels 3.5mm", "ünïcødé λ"])
def test_panels_awkward_step_names(inputs, tmp_path, quick_picture, fast_panels, stem):
    step = tmp_path / f"{stem}.step"
    out = ok(run("panels", inputs["folded"], "-t", 3, "-p", 60, "--step", step, "--report", tmp_path / f"{stem}.json"))
    assert sorted(snapshot(tmp_path)) == sorted([f"{stem}.step", f"{stem}.json", f"{stem}.png"]), out
    assert step.read_bytes().startswith(b"ISO-10303-21")


def test_panels_default_picture_keeps_the_whole_stem():
    from thick_panels.command import default_picture

    assert default_picture("out/job.v2.step") == Path("out/job.v2.png")
    assert default_picture("a b.3.STP") == Path("a b.3.png")
    assert default_picture(".step") == Path(".step.png")


# ------------------------------------------------------------------ cut
@pytest.fixture(scope="module")
def cut_names(inputs, tmp_path_factory) -> list[str]:
    """The files of ``cut -o job.dxf`` (mdf-3mm: sheets and a hinge layer), in the order they are written."""
    out = tmp_path_factory.mktemp("cut")
    text = ok(run("cut", inputs["folded"], "-p", 60, "-m", "mdf-3mm", "-o", out / "job.dxf"))
    names = sorted(snapshot(out))
    assert f"files: {len(names)} written" in text, text
    order = ["1.dxf", "1.svg", "1.png", "hinge.dxf", "hinge.svg", "hinge.png", "parts.csv", "assembly.png", "assembly.pdf"]
    assert names == sorted(f"job-{tag}" for tag in order), names
    return [f"job-{tag}" for tag in order]


def test_cut_each_output_failing_leaves_the_folder_as_it_was(inputs, tmp_path, monkeypatch, cut_names,
                                                                 quick_previews, fast_panels, fast_layout):
    out = tmp_path / "out"
    fail_each_output(monkeypatch, out, ["cut", inputs["folded"], "-p", 60, "-m", "mdf-3mm", "-o", out / "job.dxf"],
                     cut_names)


def test_cut_failing_writers_and_directories(inputs, tmp_path, monkeypatch, cut_names, fast_panels, fast_layout):
    """The real writers: a full disk in the bill of parts, a preview's path a directory, Ctrl-C."""
    import cutfiles.writers

    out = tmp_path / "out"
    argv = ["cut", inputs["folded"], "-p", 60, "-m", "mdf-3mm", "-o", out / "job.dxf"]
    # the bill of parts runs out of disk half-way; the sheets and hinge before it are already staged
    written = ["job-1.dxf", "job-hinge.dxf", "job-parts.csv"]
    seed_old_outputs(out, written)
    before = snapshot(out)

    def full_disk(layout, path):
        with atomic_open(path, "w") as f:
            f.write("id,ply\n")
            raise OSError(errno.ENOSPC, "No space left on device", str(path))

    with monkeypatch.context() as m:
        m.setattr(cutfiles.writers, "write_bom", full_disk)
        one_line_error(run(*argv, "--no-previews"), "job-parts.csv: No space left on device")
    assert snapshot(out) == before
    # the first sheet's PNG preview is a directory: its DXF and SVG, already staged, do not appear
    seed_old_outputs(out, cut_names)
    (out / "job-1.png").unlink()
    (out / "job-1.png").mkdir()
    before = snapshot(out)
    one_line_error(run(*argv), "is a directory")
    assert snapshot(out) == before
    # a new output folder made by the run is removed again
    with monkeypatch.context() as m:
        Fault(m, 2)
        one_line_error(run(*argv[:-1], tmp_path / "new" / "deep" / "j.dxf", "--no-previews"), "No space left")
    assert not (tmp_path / "new").exists()

    # Ctrl-C while writing: one line, exit 130, the folder as it was
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cutfiles.writers, "write_bom", interrupted)
    one_line_error(run(*argv, "--no-previews"), "interrupted", code=130)
    assert snapshot(out) == before


def test_cut_refuses_an_output_folder_as_the_stem(inputs, tmp_path):
    one_line_error(run("cut", inputs["folded"], "-p", 60, "-o", tmp_path), "is a directory")
    assert snapshot(tmp_path) == {}


@pytest.mark.parametrize(
    ("out", "stem"),
    [("job.v2.dxf", "job.v2"), ("sheet-3.5mm", "sheet-3.5mm"), ("my job 3.5 mm.DXF", "my job 3.5 mm"),
     ("ünïcødé λ.dxf", "ünïcødé λ"), ("noext", "noext")],
)
def test_cut_names_keep_the_whole_stem(inputs, tmp_path, fast_panels, fast_layout, out, stem):
    text = ok(run("cut", inputs["folded"], "-p", 60, "-m", "mdf-3mm", "-o", tmp_path / out, "--no-previews"))
    expected = sorted(f"{stem}-{tag}" for tag in ("1.dxf", "hinge.dxf", "parts.csv"))
    assert sorted(snapshot(tmp_path)) == expected, text
    assert "files: 3 written" in text, text


def test_output_paths_never_collide_whatever_the_stem():
    from types import SimpleNamespace

    from cutfiles.writers import output_paths

    sheets = tuple(SimpleNamespace(name=str(i)) for i in range(1, 12))
    layout = SimpleNamespace(sheets=sheets, hinge_layer=SimpleNamespace(name="hinge"), crease_pattern=object())
    for out in ["job.dxf", "job.v2.dxf", "sheet-3.5mm.dxf", "sheet-3.5mm", "a b.c d", ".hidden.dxf", "x.tar.gz",
                "dir.v1/job.1.dxf", "ünï.cødé.dxf", "job.svg"]:
        names = output_paths(layout, out)
        paths = list(names.values())
        assert len(set(paths)) == len(paths) == 12 * 3 + 3, out
        stem = out[:-4] if out.lower().endswith(".dxf") else out
        assert all(str(p).startswith(stem + "-") for p in paths), (out, paths)
    one_sheet = SimpleNamespace(sheets=sheets[:1], hinge_layer=None, crease_pattern=None)
    assert len(output_paths(one_sheet, "j")) == 4
    clash = SimpleNamespace(sheets=(SimpleNamespace(name="assembly"),), hinge_layer=None, crease_pattern=object())
    with pytest.raises(InputError, match="would both be j-assembly.png"):
        output_paths(clash, "j.dxf")
    twice = SimpleNamespace(sheets=(SimpleNamespace(name="1"),) * 2, hinge_layer=None, crease_pattern=None)
    with pytest.raises(InputError, match="would both be j-1.dxf"):
        output_paths(twice, "j.dxf")


# ------------------------------------------------------------- softfold
def test_softfold_each_output_failing_leaves_the_folder_as_it_was(inputs, tmp_path, monkeypatch):
    out = tmp_path / "out"
    argv = ["softfold", inputs["map"], "-o", out / "s.fold", "--report", out / "r.json"]
    fail_each_output(monkeypatch, out, argv, ["s.fold", "r.json"])
    fail_each_output(monkeypatch, out, argv, ["s.fold", "r.json"], old=False)
    (out / "r.json").mkdir()
    before = snapshot(out)
    one_line_error(run(*argv), "is a directory")
    assert snapshot(out) == before
    one_line_error(run("softfold", inputs["map"], "-o", out / "x.fold", "--report", out / "x.fold"), "same file")
    assert snapshot(out) == before


# ------------------------------------------------- fold, render, convert
@pytest.mark.parametrize(
    ("command", "output"),
    [("fold", "f.fold"), ("fold", "f.obj"), ("render", "r.png"), ("render", "r.gif"), ("render", "r.svg"),
     ("convert", "c.stl"), ("convert", "c.svg")],
)
def test_single_output_commands_fail_without_touching_it(inputs, tmp_path, monkeypatch, command, output):
    argv = {
        "fold": ["fold", inputs["cp"], "--percent", 50, "--frames", 2, "-o"],
        "render": ["render", inputs["folded"], "-o"],
        "convert": ["convert", inputs["folded"]],
    }[command]
    out = tmp_path / "out"
    fail_each_output(monkeypatch, out, argv + [out / output], [output])
    (out / output).unlink()
    (out / output).mkdir()
    before = snapshot(out)
    one_line_error(run(*argv, out / output), "is a directory")
    assert snapshot(out) == before
    (out / output).rmdir()
    ok(run(*argv, out / output))
    assert sorted(snapshot(out)) == [output]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes here")
def test_a_pipe_is_refused_not_replaced(inputs, tmp_path):
    import stat

    os.mkfifo(tmp_path / "pipe.png")
    one_line_error(run("render", inputs["cp"], "-o", tmp_path / "pipe.png"), "not a regular file")
    assert stat.S_ISFIFO(os.lstat(tmp_path / "pipe.png").st_mode)
    assert os.listdir(tmp_path) == ["pipe.png"]


def test_render_failing_mid_write_keeps_the_old_picture(inputs, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    seed_old_outputs(tmp_path, ["cp.png"])
    before = snapshot(tmp_path)

    def full_disk(self, fname, *args, **kwargs):
        fname.write(b"\x89PNG half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full_disk)
    one_line_error(run("render", inputs["cp"], "-o", tmp_path / "cp.png"), "No space left on device")
    assert snapshot(tmp_path) == before


# ----------------------------------------------------------- usage errors
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fold", "x.fold", "--percent", "abc", "-o", "y.fold"], "--percent: 'abc' is not a number"),
        (["fold", "x.fold", "--frames", "2.5", "-o", "y.fold"], "--frames: '2.5' is not an integer"),
        (["pattern", "miura", "--rows", "two", "-o", "y.fold"], "--rows: 'two' is not an integer"),
        (["pattern", "origami-crane", "-o", "y.fold"], "no such command 'origami-crane'"),
        (["fold", "x.fold"], "missing option -o / --output"),
        (["fold"], "missing argument IN"),
        (["frobnicate"], "no such command 'frobnicate'"),
        (["fold", "x.fold", "--percnt", "3", "-o", "y"], "no such option --percnt (did you mean --percent?)"),
        (["fold", "x.fold", "-o"], "requires an argument"),
        (["check", "x.fold", "extra"], "unexpected extra argument"),
    ],
)
def test_usage_errors_are_one_line(argv, message):
    line = one_line_error(run(*argv))
    assert line == f"fabkit: error: {message}" or message in line, line


def test_unknown_pattern_names_the_patterns():
    assert "miura" in one_line_error(run("pattern", "origami-crane", "-o", "y.fold"))


@pytest.mark.parametrize("argv", [[], ["--help"], ["pattern"], ["cut", "--help"]])
def test_help_still_exits_0(argv):
    code, out, err = run(*argv)
    assert code == 0 and "Usage:" in out and not err, (code, out, err)


def test_end_to_end(inputs, tmp_path):
    """The installed entry point as a user runs it: an awkward name, a usage error."""
    def fabkit(*args):
        return subprocess.run([sys.executable, "-m", "fabkit", *map(str, args)], capture_output=True, text=True)

    r = fabkit("cut", inputs["folded"], "-p", 60, "-m", "mdf-3mm", "-o", tmp_path / "c" / "sheet-3.5mm.dxf",
               "--no-previews")
    assert r.returncode == 0, r.stderr
    names = sorted(snapshot(tmp_path / "c"))
    assert names == ["sheet-3.5mm-1.dxf", "sheet-3.5mm-hinge.dxf", "sheet-3.5mm-parts.csv"], names
    assert "files: 3 written" in r.stdout, r.stdout
    r = fabkit("fold", inputs["cp"], "--percent", "abc", "-o", tmp_path / "x.fold")
    one_line_error((r.returncode, r.stdout, r.stderr), "--percent: 'abc' is not a number")

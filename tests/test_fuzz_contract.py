"""The bad-input contract under fuzzing (issue 15, items 3, 4, 6).

Every hostile input, to every command that reads it, ends in one of two ways:

- refused: exit status 2, exactly one line on stderr starting ``fabkit: error:``,
  no traceback, every output (new or pre-existing) as it was (sha256 of the
  output folder before and after, no temporary left behind);
- or accepted because it is legitimately fine: exit 0 or 1, no traceback.

Three Hypothesis strategies draw hostile FOLD JSON (wrong types, wrong lengths,
huge or non-finite numbers, deep nesting, bad frames), SVG (deep nesting,
``<use>`` chains, bad paths and transforms, huge coordinates, many elements)
and fold-map JSON. A table of hand-made hostile files covers the cases of
issue 15 by name. Those that could eat memory or time (a FIFO, /dev/zero, a
2,000,000-vertex polygon, a 2**30 use chain, 3,000 crossing lines, 10,000
GIF frames, a soft fold finer than the triangle limit) run in a child process
under ``RLIMIT_AS`` = 2 GB, and must refuse with a peak RSS under 1 GB and
under 5 s of CPU.

The default (deterministic) profile runs in well under a minute; the
``explore`` profile (``HYPOTHESIS_PROFILE=explore``) draws 500 examples per
strategy. Each run is counted by class; ``pytest -s`` prints the figures.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import json
import math
import os
import resource
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabkit import limits
from fabkit.cli import main

EXPLORE = os.environ.get("HYPOTHESIS_PROFILE", "deterministic") == "explore"
MB = 1 << 20
PEAK_RSS_BOUND = 1024 * MB
CPU_BOUND_S = 5.0
ADDRESS_SPACE = 2 << 30

RUNS: Counter = Counter()
"""Runs by class and outcome, printed at the end of the module (``pytest -s``)."""
HEAVY_FIGURES: list[tuple[str, float, float, float]] = []
"""(case, peak RSS MB, CPU s, wall s) of the child-process cases."""


def examples(n: int) -> settings:
    """``n`` examples in the deterministic profile; the profile's count (500) when exploring."""
    return settings(
        max_examples=500 if EXPLORE else n,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )


@pytest.fixture(scope="module", autouse=True)
def figures():
    yield
    total = sum(RUNS.values())
    print(f"\nfuzz contract: {total} runs")
    for key, n in sorted(RUNS.items()):
        print(f"  {key}: {n}")
    for name, rss, cpu, wall in HEAVY_FIGURES:
        print(f"  {name}: peak RSS {rss:.0f} MB, CPU {cpu:.2f} s, wall {wall:.2f} s")


# ------------------------------------------------------------------ inputs
SQUARE = {
    "file_spec": 1.2,
    "frame_classes": ["creasePattern"],
    "vertices_coords": [[0, 0], [10, 0], [10, 10], [0, 10]],
    "edges_vertices": [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]],
    "edges_assignment": ["B", "B", "B", "B", "V"],
    "edges_foldAngle": [0, 0, 0, 0, 90],
    "faces_vertices": [[0, 1, 2], [0, 2, 3]],
}
"""A 10 mm square folded along its diagonal: every command accepts it."""

FOLD_MAP = {
    "boundary": [[0, 0], [100, 0], [100, 60], [0, 60]],
    "folds": [{"points": [[50, 0], [50, 60]], "magnitude": 90, "sharpness": 1}],
    "max_width": 20,
    "resolution": 12,
}
"""A 100 x 60 mm sheet with one soft fold, coarse enough to fold in about a second."""

SQUARE_SVG_BODY = '<rect x="0" y="0" width="100" height="100" stroke="black" fill="none"/>'


def svg(body: str, size: float = 100) -> str:
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
        f'width="{size}mm" height="{size}mm" viewBox="0 0 {size} {size}">{body}</svg>'
    )


def fold_text(**changes) -> str:
    data = copy.deepcopy(SQUARE)
    data.update(changes)
    return json.dumps(data)


def map_text(**changes) -> str:
    data = copy.deepcopy(FOLD_MAP)
    data.update(changes)
    return json.dumps(data)


OUTPUTS = {
    "convert": ["out/result.svg"],
    "check": [],
    "render": ["out/result.png"],
    "fold": ["out/result.fold"],
    "panels": ["out/result.step", "out/result.png"],
    "cut": ["out/job-1.dxf", "out/job-hinge.dxf", "out/job-parts.csv"],
    "softfold": ["out/result.fold"],
}


def argv_for(command: str, source: Path, extra: tuple = ()) -> list[str]:
    """The command line of ``command`` on ``source``, writing under ``out/`` beside it."""
    out = source.parent / "out"
    base = {
        "convert": ["convert", source, out / "result.svg"],
        "check": ["check", source],
        "render": ["render", source, "-o", out / "result.png"],
        "fold": ["fold", source, "--percent", "50", "-o", out / "result.fold"],
        "panels": ["panels", source, "-t", "1", "-p", "50", "--step", out / "result.step"],
        "cut": ["cut", source, "-m", "cardboard", "-p", "50", "-o", out / "job.dxf", "--no-previews"],
        "softfold": ["softfold", source, "-o", out / "result.fold"],
    }[command]
    return [str(a) for a in [*base, *extra]]


def seed_outputs(folder: Path) -> None:
    """Pre-existing outputs of every command, with content no writer produces."""
    (folder / "out").mkdir(exist_ok=True)
    for names in OUTPUTS.values():
        for name in names:
            (folder / name).write_bytes(f"old {name}\n".encode())


def snapshot(folder: Path) -> dict[str, str]:
    """Every entry under ``folder`` (hidden ones too): files by sha256, directories as ``dir``."""
    entries = {}
    for root, dirs, files in os.walk(folder):
        for d in dirs:
            entries[os.path.relpath(os.path.join(root, d), folder) + "/"] = "dir"
        for f in files:
            path = os.path.join(root, f)
            if os.path.isfile(path) and not os.path.islink(path):
                entries[os.path.relpath(path, folder)] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            else:
                entries[os.path.relpath(path, folder)] = "special"
    return entries


# ----------------------------------------------------------------- running
def run(argv: list[str]) -> tuple[int, str, str]:
    """``fabkit ARGV`` in-process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
            code = 0
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    return code, out.getvalue(), err.getvalue()


def check_contract(result, before, after, *, refuse: bool, label: str, fragment: str = "", names: str = "") -> None:
    """Exit 2 with one ``fabkit: error:`` line and the outputs untouched; or (``refuse`` False) 0/1 too."""
    code, out, err = result
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, (label, err[-3000:])
    if refuse or code not in (0, 1):
        assert code == 2, (label, code, out[-500:], err[-2000:])
        assert len(lines) == 1, (label, err[-2000:])
        assert lines[0].startswith("fabkit: error: "), (label, lines[0])
        assert fragment in lines[0], (label, fragment, lines[0])
        assert names in lines[0], (label, "the line does not name", names, lines[0])
        assert after == before, (label, "outputs changed", sorted(set(after.items()) ^ set(before.items())))
        RUNS[f"{label}: refused"] += 1
    else:
        assert all(line.startswith("fabkit: ") for line in lines), (label, err[-2000:])
        leftovers = [k for k in after if os.path.basename(k.rstrip("/")).startswith(".")]
        assert not leftovers, (label, leftovers)
        RUNS[f"{label}: accepted ({code})"] += 1


def run_case(folder: Path, source: Path, command: str, *, refuse: bool, label: str, fragment: str = "",
             extra: tuple = (), named: bool = False) -> tuple[int, str, str]:
    """Run ``command`` on ``source`` with every output seeded, and check the contract (``named``: the
    error line names the input file)."""
    seed_outputs(folder)
    before = snapshot(folder)
    result = run(argv_for(command, source, extra))
    check_contract(result, before, snapshot(folder), refuse=refuse, label=label, fragment=fragment,
                   names=str(source) if named else "")
    return result


def run_limited(argv: list[str], *, env: dict | None = None, timeout: float = 60.0) -> dict:
    """``fabkit ARGV`` in a child process under RLIMIT_AS (2 GB): status, stderr, peak RSS, CPU and wall time."""

    def limit_memory() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    child_env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", **(env or {})}
    err_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"fabkit-fuzz-{os.getpid()}-{time.monotonic_ns()}.err"
    with open(os.devnull, "wb") as null:
        with open(err_path, "wb") as err_file:
            start = time.monotonic()
            child = subprocess.Popen(
                [sys.executable, "-m", "fabkit", *argv],
                stdout=null, stderr=err_file, stdin=subprocess.DEVNULL, preexec_fn=limit_memory, env=child_env,
            )
            while True:
                pid, status, usage = os.wait4(child.pid, os.WNOHANG)
                if pid:
                    break
                if time.monotonic() - start > timeout:
                    child.kill()
                    _, status, usage = os.wait4(child.pid, 0)
                    child.returncode = -9
                    err_path.unlink()
                    pytest.fail(f"{argv}: still running after {timeout} s")
                time.sleep(0.02)
            child.returncode = os.waitstatus_to_exitcode(status)
        wall = time.monotonic() - start
    err = err_path.read_text(errors="replace")
    err_path.unlink()
    return {
        "code": child.returncode,
        "err": err,
        "rss": usage.ru_maxrss * 1024,  # kilobytes on Linux
        "cpu": usage.ru_utime + usage.ru_stime,
        "wall": wall,
    }


# ------------------------------------------------------ hostile table: small
def _short_key_frame() -> str:
    data = copy.deepcopy(SQUARE)
    data["frame_classes"] = ["foldedForm"]
    data["vertices_coords"] = [[0, 0, 0], [10, 0, 0], [10, 10, 5]]  # one vertex too few
    data["file_frames"] = [
        {"frame_classes": ["creasePattern"], "frame_inherit": True, "vertices_coords": SQUARE["vertices_coords"]}
    ]
    return json.dumps(data)


def _frames_wrong_length() -> str:
    data = copy.deepcopy(SQUARE)
    data["file_frames"] = [{"frame_classes": ["foldedForm"], "frame_inherit": True, "edges_foldAngle": [0, 0, 90]}]
    return json.dumps(data)


FOLD_CASES = {
    # name: (file text, fragment of the one line)
    "coordinates as strings": (fold_text(vertices_coords=[["0", "0"], [10, 0], [10, 10], [0, 10]]), "(a string)"),
    "coordinate a boolean": (fold_text(vertices_coords=[[True, 0], [10, 0], [10, 10], [0, 10]]), "(a boolean)"),
    "coordinates near 1e308": (
        fold_text(vertices_coords=[[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]),
        "beyond the coordinate limit",
    ),
    "coordinate 1e400 (inf)": (fold_text().replace("[10, 0]", "[1e400, 0]", 1), "not a finite number"),
    "coordinate NaN literal": (fold_text().replace("[10, 0]", "[NaN, 0]", 1), "NaN is not a JSON number"),
    "coordinate Infinity literal": (fold_text().replace("[10, 0]", "[-Infinity, 0]", 1), "-Infinity"),
    "coordinate a null": (fold_text(vertices_coords=[[0, 0], [None, 0], [10, 10], [0, 10]]), "null"),
    "ragged coordinates": (fold_text(vertices_coords=[[0, 0], [10, 0, 0, 0], [10, 10], [0, 10]]), "one length"),
    "edge index 1e20": (fold_text(edges_vertices=[[0, 1], [1, 2], [2, 3], [3, 1e20], [0, 2]]), "is 1e+20"),
    "edge index 10**30 (an int)": (fold_text(edges_vertices=[[0, 1], [1, 2], [2, 3], [3, 10**30], [0, 2]]), "1e+30"),
    "edge index 2.5": (fold_text(edges_vertices=[[0, 1], [1, 2], [2, 3], [3, 2.5], [0, 2]]), "not an integer"),
    "edge index a string": (fold_text(edges_vertices=[[0, 1], [1, 2], [2, 3], [3, "0"], [0, 2]]), "(a string)"),
    "face index 1e20": (fold_text(faces_vertices=[[0, 1, 2], [0, 2, 1e20]]), "is 1e+20"),
    "face index a boolean": (fold_text(faces_vertices=[[0, 1, 2], [0, 2, True]]), "(a boolean)"),
    "fold angle a string": (fold_text(edges_foldAngle=[0, 0, 0, 0, "90"]), "edges_foldAngle[4]"),
    "fold angle a boolean": (fold_text(edges_foldAngle=[0, 0, 0, 0, True]), "(a boolean)"),
    "fold angle 1e400": (fold_text().replace('"edges_foldAngle": [0, 0, 0, 0, 90]', '"edges_foldAngle": [0, 0, 0, 0, 1e400]'), "not a finite"),
    "key frame one vertex short": (_short_key_frame(), "vertices_coords has 3 vertices"),
    "frame array the wrong length": (_frames_wrong_length(), "edges_foldAngle has 3 entries"),
    "file_frames not a list": (fold_text(file_frames=5), "file_frames must be a list"),
    "file_frames holding a number": (fold_text(file_frames=[5]), "file_frames[0] is not an object"),
    "frame_parent 1e20": (fold_text(file_frames=[{"frame_inherit": True, "frame_parent": 1e20}]), "frame_parent"),
    "top level a list": ("[1, 2, 3]", "JSON object"),
    "JSON nested 5,000 deep": ("[" * 5000 + "]" * 5000, "exceeds the limit of 64 (FABKIT_MAX_JSON_DEPTH raises it)"),
    "object nested 70 deep in metadata": (
        fold_text(**{"fabkit:deep": json.loads("[" * 70 + "]" * 70)}),
        "JSON nesting depth 71 exceeds the limit of 64",
    ),
    "integer of 5,000 digits": (fold_text().replace("[10, 0]", "[1" + "0" * 5000 + ", 0]", 1), "not valid JSON"),
    "not UTF-8": ('{"vertices_coords": "\xff"}'.encode("latin-1"), "not UTF-8"),
    "not JSON": ("{'vertices_coords': }", "not valid JSON at line 1"),
    "empty file": ("", "not valid JSON"),
}

SVG_CASES = {
    "huge coordinates": (svg('<rect x="0" y="0" width="1e308" height="1e308" stroke="black" fill="none"/>'), "coordinate"),
    "scale(1e300)": (svg(f'<g transform="scale(1e300)">{SQUARE_SVG_BODY}<line x1="0" y1="0" x2="100" y2="100" stroke="red"/></g>'), "coordinate"),
    "nan in a path": (svg(SQUARE_SVG_BODY + '<path d="M 0 0 L nan 5" stroke="red"/>'), "path"),
    "path of letters only": (svg(SQUARE_SVG_BODY + '<path d="M L Z" stroke="red"/>'), ""),
    "transform garbage": (svg(f'<g transform="rotate(">{SQUARE_SVG_BODY}</g>'), "transform"),
    "use of a missing id": (svg(SQUARE_SVG_BODY + '<use href="#nothing"/>'), "names no element"),
    "use of itself": (svg(SQUARE_SVG_BODY + '<g id="a"><use href="#a"/></g>'), "refers to itself"),
    "<g> nested 1,000 deep": (svg("<g>" * 1000 + SQUARE_SVG_BODY + "</g>" * 1000), "FABKIT_MAX_SVG_DEPTH"),
    "not XML": ("<svg><g></svg>", "malformed XML"),
    "root not svg": ("<html/>", "not <svg>"),
    "no strokes": (svg(""), "no usable strokes"),
}

ORIPA_CASES = {
    "coordinates near 1e308": ("1 0 0 1e308 1e308\n2 0 0 5 5\n", "coordinate limit"),
    "a nan": ("2 0 0 nan 1\n", "is not a number"),
    "a word": ("2 0 0 one 1\n", "is not a number"),
    "250,000 lines": ("2 0 0 1 1\n" * 250_000, "FABKIT_MAX_SEGMENTS"),
    "binary": (b"\x00\xff\xfe", "not text"),
}

MAP_CASES = {
    "boundary as strings": (map_text(boundary=[["0", 0], [100, 0], [100, 60], [0, 60]]), "(a string)"),
    "boundary near 1e300": (map_text(boundary=[[0, 0], [1e300, 0], [1e300, 1e300], [0, 60]]), "coordinate limit"),
    "max_width a boolean": (map_text(max_width=True), "max_width"),
    "magnitude a string": (map_text(folds=[{"points": [[50, 0], [50, 60]], "magnitude": "90"}]), "magnitude"),
    "fold point inf": (map_text().replace("[50, 60]", "[50, 1e400]"), "not a finite number"),
    "resolution over the triangle limit": (map_text(resolution=0.05), "FABKIT_MAX_TRIANGLES"),
    "resolution 1e-300 (h * h is 0)": (map_text(resolution=1e-300), "FABKIT_MAX_TRIANGLES"),
    "nested 5,000 deep": ("[" * 5000 + "]" * 5000, "FABKIT_MAX_JSON_DEPTH"),
    "a list, not an object": ("[]", "JSON object"),
    "SVG map nested 5,000 deep": (svg("<g>" * 5000 + "</g>" * 5000), "FABKIT_MAX_SVG_DEPTH"),
    "SVG map not XML": ("<svg><g></svg>", "not valid XML"),
}


def _write(folder: Path, name: str, text) -> Path:
    path = folder / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


@pytest.mark.parametrize("case", sorted(FOLD_CASES))
def test_hostile_fold_files(tmp_path, case):
    text, fragment = FOLD_CASES[case]
    source = _write(tmp_path, "in.fold", text)
    for command in ("check", "convert", "render", "fold", "panels", "cut"):
        run_case(tmp_path, source, command, refuse=True, label=f"table FOLD {command}", fragment=fragment, named=True)


@pytest.mark.parametrize("case", sorted(SVG_CASES))
def test_hostile_svg_files(tmp_path, case):
    text, fragment = SVG_CASES[case]
    source = _write(tmp_path, "in.svg", text)
    for command in ("check", "convert", "render", "fold"):
        run_case(tmp_path, source, command, refuse=True, label=f"table SVG {command}", fragment=fragment, named=True)


@pytest.mark.parametrize("case", sorted(ORIPA_CASES))
def test_hostile_oripa_files(tmp_path, case):
    text, fragment = ORIPA_CASES[case]
    source = _write(tmp_path, "in.cp", text)
    for command in ("check", "convert"):
        run_case(tmp_path, source, command, refuse=True, label=f"table ORIPA {command}", fragment=fragment, named=True)


@pytest.mark.parametrize("case", sorted(MAP_CASES))
def test_hostile_fold_maps(tmp_path, case):
    text, fragment = MAP_CASES[case]
    source = _write(tmp_path, "map.svg" if case.startswith("SVG") else "map.json", text)
    run_case(tmp_path, source, "softfold", refuse=True, label="table fold map softfold", fragment=fragment, named=True)


def test_the_controls_are_accepted(tmp_path):
    """The unmutated inputs pass every command: a refusal above is the mutation's doing."""
    source = _write(tmp_path, "in.fold", fold_text())
    for command in ("check", "convert", "fold"):
        code, out, err = run_case(tmp_path, source, command, refuse=False, label=f"control FOLD {command}")
        assert code == 0, (command, err)
    drawing = _write(tmp_path, "in.svg", svg(SQUARE_SVG_BODY + '<line x1="0" y1="0" x2="100" y2="100" stroke="red"/>'))
    assert run_case(tmp_path, drawing, "check", refuse=False, label="control SVG check")[0] == 0


@pytest.mark.parametrize(
    "kind, what",
    [("directory", "is a directory"), ("fifo", "is a named pipe, not a file"), ("socket", "is a socket, not a file"),
     ("missing", "no such file"), ("broken link", "broken symbolic link")],
)
def test_inputs_that_are_not_files_are_named_by_what_they_are(tmp_path, kind, what):
    import socket

    source = tmp_path / "in.fold"
    if kind == "directory":
        source.mkdir()
    elif kind == "fifo":
        os.mkfifo(source)
    elif kind == "socket":
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(source))
        sock.close()
    elif kind == "broken link":
        source.symlink_to(tmp_path / "nowhere.fold")
    with unblocking(source if kind == "fifo" else None):
        for command in ("check", "convert", "render", "fold"):
            run_case(tmp_path, source, command, refuse=True, label=f"table not a file {command}", fragment=what)
    if kind == "fifo":
        for name in ("map.json", "map.svg"):
            os.mkfifo(tmp_path / name)
            with unblocking(tmp_path / name):
                run_case(tmp_path, tmp_path / name, "softfold", refuse=True, label="table not a file softfold", fragment=what)


@contextlib.contextmanager
def unblocking(fifo: Path | None, after: float = 5.0):
    """A watchdog for in-process runs on a FIFO: should a reader block on it, a writer opens and closes
    it every ``after`` seconds, so the reader gets end-of-file and the test fails instead of hanging."""
    import threading

    stop = threading.Event()

    def poke() -> None:
        while not stop.wait(after):
            with contextlib.suppress(OSError):
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))

    thread = threading.Thread(target=poke, daemon=True) if fifo is not None else None
    if thread:
        thread.start()
    try:
        yield
    finally:
        stop.set()


@pytest.mark.parametrize(
    "command, option, value, fragment",
    [
        ("fold", "--frames", "99999999999999999999", "FABKIT_MAX_FRAMES"),
        ("fold", "--frames", "1000000", "exceeds the limit of 2000"),
        ("fold", "--frames", "0", "at least 1"),
        ("fold", "--frames", "2.5", "--frames"),
        ("fold", "--percent", "nan", "--percent"),
        ("fold", "--percent", "abc", "'abc' is not a number"),
        ("fold", "--tol", "inf", "--tol"),
        ("check", "--angle-tol", "nan", "--angle-tol"),
        ("check", "--rel-tol", "-1", "--rel-tol"),
        ("cut", "--kerf", "nan", "--kerf"),
        ("cut", "--kerf", "-1", "--kerf"),
        ("cut", "--thickness", "inf", "--thickness"),
        ("cut", "--percent", "nan", "--percent"),
        ("cut", "--sheet", "1e400x5", "--sheet"),
        ("panels", "--thickness", "inf", "--thickness"),
        ("panels", "--hinge", "nan", "--hinge"),
    ],
)
def test_numeric_options_out_of_range(tmp_path, command, option, value, fragment):
    source = _write(tmp_path, "in.fold", fold_text())
    run_case(tmp_path, source, command, refuse=True, label=f"table option {command}", fragment=fragment,
             extra=(option, value))


def test_materials_that_are_not_files(tmp_path):
    source = _write(tmp_path, "in.fold", fold_text())
    for materials, what in (("/dev/zero", "is a character device"), (str(tmp_path), "is a directory")):
        run_case(tmp_path, source, "cut", refuse=True, label="table option cut", fragment=what,
                 extra=("--materials", materials))


def test_pattern_options(tmp_path):
    out = tmp_path / "out" / "result.fold"
    seed_outputs(tmp_path)
    before = snapshot(tmp_path)
    for argv, fragment in (
        (["pattern", "miura", "--rows", "100000", "--cols", "100000"], "FABKIT_MAX_VERTICES"),
        (["pattern", "miura", "--a", "nan"], "--a"),
        (["pattern", "waterbomb", "--size", "inf"], "--size"),
    ):
        result = run([*argv, "-o", str(out)])
        check_contract(result, before, snapshot(tmp_path), refuse=True, label="table option pattern", fragment=fragment)


# -------------------------------------------------------- the limits, by hand
def test_each_limit_is_raised_by_its_variable(tmp_path, monkeypatch):
    """At the default a case is refused naming its variable; with the variable raised, it passes."""
    nested = _write(tmp_path, "in.fold", fold_text(**{"fabkit:deep": json.loads("[" * 70 + "]" * 70)}))
    run_case(tmp_path, nested, "check", refuse=True, label="limits", fragment="FABKIT_MAX_JSON_DEPTH")
    monkeypatch.setenv("FABKIT_MAX_JSON_DEPTH", "80")
    assert run_case(tmp_path, nested, "check", refuse=False, label="limits raised")[0] == 0

    source = _write(tmp_path, "in.fold", fold_text())
    monkeypatch.setenv("FABKIT_MAX_FILE_BYTES", "100")
    run_case(tmp_path, source, "check", refuse=True, label="limits", fragment="exceeds the limit of 100 (FABKIT_MAX_FILE_BYTES")
    monkeypatch.setenv("FABKIT_MAX_FILE_BYTES", "100000")
    assert run_case(tmp_path, source, "check", refuse=False, label="limits raised")[0] == 0

    monkeypatch.setenv("FABKIT_MAX_VERTICES", "3")
    run_case(tmp_path, source, "check", refuse=True, label="limits", fragment="vertex count 4 exceeds the limit of 3")
    monkeypatch.setenv("FABKIT_MAX_VERTICES", "nonsense")
    run_case(tmp_path, source, "check", refuse=True, label="limits", fragment="FABKIT_MAX_VERTICES: must be a positive")
    monkeypatch.delenv("FABKIT_MAX_VERTICES")

    monkeypatch.setenv("FABKIT_MAX_COORDINATE", "5")
    run_case(tmp_path, source, "check", refuse=True, label="limits", fragment="vertices_coords[1][0] is 10, beyond")
    monkeypatch.delenv("FABKIT_MAX_COORDINATE")

    drawing = _write(tmp_path, "in.svg", svg("<g>" * 20 + SQUARE_SVG_BODY + "</g>" * 20))
    monkeypatch.setenv("FABKIT_MAX_SVG_DEPTH", "10")
    run_case(tmp_path, drawing, "check", refuse=True, label="limits", fragment="SVG element depth 22 exceeds the limit of 10")
    monkeypatch.setenv("FABKIT_MAX_SVG_DEPTH", "30")
    assert run_case(tmp_path, drawing, "check", refuse=False, label="limits raised")[0] == 0

    chain = "".join(f'<g id="u{i}"><use href="#u{i - 1}"/><use href="#u{i - 1}"/></g>' for i in range(1, 6))
    uses = _write(tmp_path, "in.svg", svg(f'<defs><g id="u0">{SQUARE_SVG_BODY}</g>{chain}</defs><use href="#u5"/>'))
    monkeypatch.setenv("FABKIT_MAX_SVG_ELEMENTS", "50")
    # u0 = <g><rect/></g> is 2 elements; u_i = <g> + 2 x (<use> + u_(i-1)): s_i = 3 + 2 s_(i-1) = 5 * 2**i - 3,
    # so u5 is 157; with the top <use>, <defs> and the root: 160
    run_case(tmp_path, uses, "check", refuse=True, label="limits", fragment="SVG expanded element count 160 exceeds")
    monkeypatch.setenv("FABKIT_MAX_SVG_ELEMENTS", "160")
    assert run_case(tmp_path, uses, "check", refuse=False, label="limits raised")[0] == 0

    lines = "".join(f'<line x1="0" y1="{i}" x2="100" y2="{100 - i}" stroke="red"/>' for i in range(1, 40))
    crossing = _write(tmp_path, "in.svg", svg(SQUARE_SVG_BODY + lines))
    monkeypatch.setenv("FABKIT_MAX_CROSSINGS", "100")
    run_case(tmp_path, crossing, "check", refuse=True, label="limits", fragment="FABKIT_MAX_CROSSINGS")

    folded = _write(tmp_path, "in.fold", fold_text())
    monkeypatch.setenv("FABKIT_MAX_FRAMES", "5")
    run_case(tmp_path, folded, "fold", refuse=True, label="limits", fragment="--frames 6 exceeds the limit of 5",
             extra=("--frames", "6"))
    assert run_case(tmp_path, folded, "fold", refuse=False, label="limits raised", extra=("--frames", "5"))[0] == 0


def test_limit_messages_name_the_value_and_the_variable():
    assert limits.JSON_DEPTH.message(5000) == "JSON nesting depth 5000 exceeds the limit of 64 (FABKIT_MAX_JSON_DEPTH raises it)"
    names = [limit.env for limit in limits.ALL]
    assert len(set(names)) == len(names) and all(n.startswith("FABKIT_MAX_") for n in names)


def test_json_depth_skips_strings():
    from fabkit.io.validate import json_depth

    assert json_depth(b'{"a": "[[[[[[", "b": [[1], {"c": "\\"]]]"}]}') == 3
    assert json_depth(b"[]") == 1 and json_depth(b"1") == 0
    assert json_depth(b"[" * 1000) == 1000  # unbalanced: the parser reports it


# ------------------------------------------------- hostile table: heavy cases
@pytest.fixture(scope="module")
def heavy(tmp_path_factory) -> dict[str, Path]:
    """Files for the child-process cases, built at test time (nothing large is committed)."""
    d = tmp_path_factory.mktemp("heavy")
    files = {}
    files["good"] = _write(d, "good.fold", fold_text())
    zero = d / "zero.fold"
    zero.symlink_to("/dev/zero")
    files["devzero"] = zero
    fifo = d / "pipe.fold"
    os.mkfifo(fifo)
    files["fifo"] = fifo
    files["deep"] = _write(d, "deep.fold", "[" * 100_000 + "]" * 100_000)
    n = 2_000_000
    angles = [2 * math.pi * k / n for k in range(n)]
    # a 2,000,000-vertex polygon written with 6 decimals is 80 MB: refused by its size, on stat, so its
    # content never matters (a sparse file of that size stands for it)
    files["polygon"] = d / "polygon.fold"
    with open(files["polygon"], "wb") as sparse:
        sparse.truncate(80 * MB)
    # the same polygon in integer micrometres as one face: under the file-size limit, so the vertex count refuses it
    coords = ",".join(f"[{round(1e5 * math.cos(a))},{round(1e5 * math.sin(a))}]" for a in angles)
    face = ",".join(map(str, range(n)))
    files["compact"] = _write(d, "compact.fold", f'{{"vertices_coords":[{coords}],"faces_vertices":[[{face}]]}}')
    assert files["compact"].stat().st_size < limits.FILE_BYTES.default < files["polygon"].stat().st_size
    files["lists"] = _write(d, "lists.fold", '{"fabkit:lists": [' + ",".join(["[]"] * 5_000_000) + "]}")
    chain = ['<defs><line id="u0" x1="0" y1="0" x2="100" y2="100" stroke="red"/>']
    chain += [f'<g id="u{i}"><use href="#u{i - 1}"/><use href="#u{i - 1}" x="0.001"/></g>' for i in range(1, 31)]
    files["uses"] = _write(d, "uses.svg", svg("".join(chain) + "</defs>" + SQUARE_SVG_BODY + '<use href="#u30"/>'))
    files["nested"] = _write(d, "nested.svg", svg("<g>" * 5000 + SQUARE_SVG_BODY + "</g>" * 5000))
    import random

    rnd = random.Random(15)
    lines = "".join(
        f'<line x1="0" y1="{rnd.uniform(0, 100):.3f}" x2="100" y2="{rnd.uniform(0, 100):.3f}" stroke="red"/>'
        for _ in range(3000)
    )
    files["crossings"] = _write(d, "crossings.svg", svg(SQUARE_SVG_BODY + lines))
    frame = {"frame_classes": ["foldedForm"], "frame_inherit": True, "vertices_coords": [[0, 0, 0], [10, 0, 0], [10, 10, 1], [0, 10, 0]]}
    data = copy.deepcopy(SQUARE)
    data["file_frames"] = [frame] * 10_000
    files["gif"] = _write(d, "frames.fold", json.dumps(data))
    files["fine"] = _write(d, "fine.json", map_text(resolution=0.052))  # 4.9e6 triangles: passed the old guard
    return files


HEAVY = [
    ("/dev/zero behind a .fold link", "devzero", ["check", "{devzero}"], "is a character device"),
    ("a named pipe", "fifo", ["check", "{fifo}"], "is a named pipe"),
    ("a named pipe to convert", "fifo", ["convert", "{fifo}", "{out}/x.svg"], "is a named pipe"),
    ("--materials /dev/zero", "good", ["cut", "{good}", "--materials", "/dev/zero", "-o", "{out}/job.dxf"], "character device"),
    ("JSON 100,000 deep", "deep", ["check", "{deep}"], "FABKIT_MAX_JSON_DEPTH"),
    ("2,000,000-vertex polygon (80 MB), check", "polygon", ["check", "{polygon}"], "FABKIT_MAX_FILE_BYTES"),
    ("2,000,000-vertex polygon (45 MB), check", "compact", ["check", "{compact}"], "FABKIT_MAX_VERTICES"),
    ("2,000,000-vertex polygon (45 MB), fold", "compact", ["fold", "{compact}", "-o", "{out}/x.fold"], "FABKIT_MAX_VERTICES"),
    ("5,000,000 empty lists", "lists", ["check", "{lists}"], "FABKIT_MAX_JSON_CONTAINERS"),
    ("use chain of 2**30", "uses", ["check", "{uses}"], "FABKIT_MAX_SVG_ELEMENTS"),
    ("5,000 nested <g>", "nested", ["render", "{nested}", "-o", "{out}/x.png"], "FABKIT_MAX_SVG_DEPTH"),
    ("3,000 crossing lines", "crossings", ["check", "{crossings}"], "FABKIT_MAX_CROSSINGS"),
    ("10,000 GIF frames", "gif", ["render", "{gif}", "-o", "{out}/x.gif"], "FABKIT_MAX_FRAMES"),
    ("fold --frames 1000000", "good", ["fold", "{good}", "--frames", "1000000", "-o", "{out}/x.fold"], "FABKIT_MAX_FRAMES"),
    ("soft fold of 4.9e6 triangles", "fine", ["softfold", "{fine}", "-o", "{out}/x.fold"], "FABKIT_MAX_TRIANGLES"),
]


@pytest.mark.parametrize("name, key, argv, fragment", HEAVY, ids=[h[0] for h in HEAVY])
def test_heavy_refusals_are_quick_and_small(heavy, tmp_path, name, key, argv, fragment):
    out = tmp_path / "out"
    seed_outputs(tmp_path)
    before = snapshot(tmp_path)
    args = [a.format(out=out, **{k: str(v) for k, v in heavy.items()}) for a in argv]
    result = run_limited(args)
    lines = [line for line in result["err"].splitlines() if line.strip()]
    assert result["code"] == 2, (name, result)
    assert len(lines) == 1 and lines[0].startswith("fabkit: error: "), (name, result["err"][-2000:])
    assert fragment in lines[0], (name, lines[0])
    assert snapshot(tmp_path) == before, name
    assert result["rss"] < PEAK_RSS_BOUND, (name, f"peak RSS {result['rss'] / MB:.0f} MB")
    assert result["cpu"] < CPU_BOUND_S, (name, f"{result['cpu']:.2f} s of CPU")
    RUNS["heavy (child process): refused"] += 1
    HEAVY_FIGURES.append((name, result["rss"] / MB, result["cpu"], result["wall"]))


# ------------------------------------------------------------- strategies
HOSTILE_SCALARS = st.sampled_from(
    ["1", "x", "", True, False, None, [], {}, [1, [2]], {"a": 1}, 1e308, -1e308, 1e20, 10**30, -1, 2.5, 0,
     float("inf"), float("-inf"), float("nan"), 1e-320]
)
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, 3, 4, 10, 1e9, 1e10, -1e9]),
)
VALUES = st.one_of(HOSTILE_SCALARS, NUMBERS)
FOLD_KEYS = ["vertices_coords", "edges_vertices", "edges_assignment", "edges_foldAngle", "faces_vertices"]


def _nest(value, depth: int):
    for _ in range(depth):
        value = [value]
    return value


@st.composite
def fold_documents(draw) -> str:
    """A FOLD file: the square with one to three hostile mutations."""
    data = copy.deepcopy(SQUARE)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["entry", "whole", "length", "nest", "frames", "drop", "classes", "scale"]))
        key = draw(st.sampled_from(FOLD_KEYS))
        value = data.get(key)
        if kind == "entry" and isinstance(value, list) and value:
            i = draw(st.integers(0, len(value) - 1))
            if isinstance(value[i], list) and value[i]:
                value[i][draw(st.integers(0, len(value[i]) - 1))] = draw(VALUES)
            else:
                value[i] = draw(VALUES)
        elif kind == "whole":
            data[key] = draw(VALUES)
        elif kind == "length" and isinstance(value, list):
            if value and draw(st.booleans()):
                value.pop(draw(st.integers(0, len(value) - 1)))
            else:
                value.append(copy.deepcopy(value[-1]) if value else draw(VALUES))
        elif kind == "nest":
            data[key] = _nest(value, draw(st.integers(1, 200)))
        elif kind == "frames":
            frames = draw(st.lists(frame_objects(), min_size=0, max_size=4))
            data["file_frames"] = frames if draw(st.booleans()) else draw(st.one_of(st.just(frames), VALUES))
        elif kind == "drop":
            data.pop(key, None)
        elif kind == "classes":
            data["frame_classes"] = draw(st.sampled_from([["foldedForm"], ["creasePattern"], "foldedForm", [], [1]]))
        elif kind == "scale" and isinstance(data.get("vertices_coords"), list):
            factor = draw(st.sampled_from([1e-12, 1e8, 1e9, 1e10, 1e300, -1.0, 0.0]))
            data["vertices_coords"] = [
                [x * factor if isinstance(x, (int, float)) and not isinstance(x, bool) else x for x in row]
                if isinstance(row, list) else row
                for row in data["vertices_coords"]
            ]
    return json.dumps(data)


@st.composite
def frame_objects(draw):
    if draw(st.integers(0, 9)) == 0:
        return draw(VALUES)
    frame = {"frame_classes": draw(st.sampled_from([["foldedForm"], ["creasePattern"], []]))}
    if draw(st.booleans()):
        frame["frame_inherit"] = draw(st.sampled_from([True, False, 1, "yes"]))
    if draw(st.booleans()):
        frame["frame_parent"] = draw(st.one_of(st.integers(-2, 5), VALUES))
    n = draw(st.integers(0, 6))
    if draw(st.booleans()):
        frame["vertices_coords"] = [
            [draw(st.one_of(st.floats(-20, 20), VALUES)) for _ in range(draw(st.sampled_from([2, 3, 3, 1])))]
            for _ in range(n)
        ]
    if draw(st.booleans()):
        frame["edges_foldAngle"] = [draw(st.one_of(st.floats(-180, 180), VALUES)) for _ in range(draw(st.integers(0, 6)))]
    return frame


COORD_TEXT = st.one_of(
    st.floats(-150, 150).map(lambda x: f"{x:.3f}"),
    st.sampled_from(["1e308", "-1e308", "1e400", "nan", "inf", "", "x", "1e9", "3e9", "0", "100", "1,2", "--1"]),
)
TRANSFORMS = st.one_of(
    st.sampled_from(
        ["scale(1e300)", "scale(0)", "rotate(nan)", "matrix(0 0 0 0 0 0)", "translate(1e308)", "skewX(90)",
         "rotate(", "matrix(1 0 0 1)", "scale(-1 1)", "translate(10 10) rotate(45)", "foo(1)", ""]
    ),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)).map(lambda t: f"translate({t[0]:.3f} {t[1]:.3f})"),
)
STROKES = st.sampled_from(["red", "blue", "black", "#ff0", "magenta", "green", "none", "currentColor", "url(#x)", "rgb(300,0,0)"])


@st.composite
def svg_shapes(draw) -> str:
    stroke = draw(STROKES)
    c = [draw(COORD_TEXT) for _ in range(4)]
    kind = draw(st.sampled_from(["line", "path", "polyline", "rect", "circle", "badpath"]))
    if kind == "line":
        return f'<line x1="{c[0]}" y1="{c[1]}" x2="{c[2]}" y2="{c[3]}" stroke="{stroke}"/>'
    if kind == "path":
        return f'<path d="M {c[0]} {c[1]} L {c[2]} {c[3]}" stroke="{stroke}"/>'
    if kind == "polyline":
        return f'<polyline points="{c[0]},{c[1]} {c[2]},{c[3]} {c[0]},{c[3]}" stroke="{stroke}"/>'
    if kind == "rect":
        return f'<rect x="{c[0]}" y="{c[1]}" width="{c[2]}" height="{c[3]}" stroke="{stroke}" fill="none"/>'
    if kind == "circle":
        return f'<circle cx="{c[0]}" cy="{c[1]}" r="{c[2]}" stroke="{stroke}"/>'
    d = draw(st.sampled_from(["M", "M 0", "M 0 0 Q", "M 0 0 A 1 1 0 2 0 5 5", "Z", "M 0 0 C 1 1 2 2", "L 5 5", "M 0 0 L 1e308 1e308"]))
    return f'<path d="{d}" stroke="{stroke}"/>'


@st.composite
def svg_documents(draw) -> str:
    """An SVG drawing: a square sheet plus hostile shapes, groups, transforms, nesting and use chains."""
    body = st.recursive(
        svg_shapes(),
        lambda inner: st.lists(inner, min_size=1, max_size=4).flatmap(
            lambda kids: TRANSFORMS.map(lambda t: f'<g transform="{t}">' + "".join(kids) + "</g>")
        ),
        max_leaves=12,
    )
    parts = [SQUARE_SVG_BODY] if draw(st.booleans()) else []
    parts += draw(st.lists(body, min_size=0, max_size=5))
    extra = draw(st.sampled_from(["none", "nest", "uses", "many", "self"]))
    if extra == "nest":
        depth = draw(st.integers(1, 400))
        parts = ["<g>" * depth + "".join(parts) + "</g>" * depth]
    elif extra == "uses":
        n = draw(st.integers(1, 40))
        chain = '<defs><line id="u0" x1="0" y1="0" x2="100" y2="100" stroke="red"/>'
        chain += "".join(f'<g id="u{i}"><use href="#u{i - 1}"/><use href="#u{i - 1}" x="1"/></g>' for i in range(1, n + 1))
        parts += [chain + "</defs>", f'<use href="#u{n}"/>']
    elif extra == "many":
        n = draw(st.integers(1, 600))
        y = draw(st.floats(0, 100))
        parts += [f'<line x1="0" y1="{(y + 7.31 * i) % 100:.3f}" x2="100" y2="{(y + 3.17 * i) % 100:.3f}" stroke="blue"/>' for i in range(n)]
    elif extra == "self":
        parts += ['<g id="loop"><use href="#loop"/></g>']
    size = draw(st.sampled_from(["100", "1e308", "0", "-5", "x", "100"]))
    return svg("".join(parts)).replace('width="100mm"', f'width="{size}mm"')


@st.composite
def fold_maps(draw) -> str:
    """A fold map: the one-fold sheet with one to three hostile mutations."""
    data = copy.deepcopy(FOLD_MAP)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["boundary", "fold", "number", "key", "nest", "holes", "pins", "stitches", "drop"]))
        if kind == "boundary":
            ring = data.get("boundary")
            if isinstance(ring, list) and ring:
                i = draw(st.integers(0, len(ring) - 1))
                if isinstance(ring[i], list) and ring[i]:
                    ring[i][draw(st.integers(0, len(ring[i]) - 1))] = draw(VALUES)
                else:
                    ring[i] = draw(VALUES)
            else:
                data["boundary"] = draw(VALUES)
        elif kind == "fold":
            fold = {"points": [[draw(st.one_of(st.floats(-10, 110), VALUES)), draw(st.one_of(st.floats(-10, 70), VALUES))] for _ in range(draw(st.integers(0, 3)))],
                    "magnitude": draw(st.one_of(st.floats(-200, 200), VALUES))}
            if draw(st.booleans()):
                fold["sharpness"] = draw(st.one_of(st.floats(-1, 2), VALUES))
            data["folds"] = [fold] if draw(st.booleans()) else data.get("folds", []) + [fold]
        elif kind == "number":
            key = draw(st.sampled_from(["max_width", "resolution"]))
            data[key] = draw(st.one_of(VALUES, st.sampled_from([1e-3, 0.05, 1e9, 1e-300])))
        elif kind == "key":
            data[draw(st.sampled_from(["unit", "colour", "holes", "pins", "stitches"]))] = draw(VALUES)
        elif kind == "nest":
            key = draw(st.sampled_from(["boundary", "folds"]))
            data[key] = _nest(data.get(key), draw(st.integers(1, 200)))
        elif kind == "holes":
            data["holes"] = [[[draw(st.one_of(st.floats(-10, 110), VALUES)) for _ in range(2)] for _ in range(draw(st.integers(0, 4)))]]
        elif kind == "pins":
            data["pins"] = [{"at": [draw(st.one_of(st.floats(0, 100), VALUES)), 30], "to": [draw(VALUES), 0, 0]}]
        elif kind == "stitches":
            data["stitches"] = [{"a": [[0, 0], [0, draw(VALUES)]], "b": [[100, 0], [100, 60]]}]
        else:
            data.pop(draw(st.sampled_from(list(data) or ["boundary"])), None)
    return json.dumps(data)


# ---------------------------------------------------------- fuzz properties
@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _fuzz(folder: Path, name: str, text: str, command: str, label: str) -> None:
    for old in folder.iterdir():  # a clean folder per example: the input and the seeded outputs only
        if old.is_dir():
            for f in old.iterdir():
                f.unlink()
        else:
            old.unlink()
    source = _write(folder, name, text)
    run_case(folder, source, command, refuse=False, label=label)


@examples(60)
@given(text=fold_documents(), command=st.sampled_from(["check", "check", "convert", "fold", "render"]))
def test_fuzz_fold_files(fuzz_dir, text, command):
    _fuzz(fuzz_dir, "in.fold", text, command, f"fuzz FOLD {command}")


@examples(40)
@given(text=svg_documents(), command=st.sampled_from(["check", "check", "convert", "fold"]))
def test_fuzz_svg_files(fuzz_dir, text, command):
    _fuzz(fuzz_dir, "in.svg", text, command, f"fuzz SVG {command}")


@examples(30)
@given(text=fold_maps())
def test_fuzz_fold_maps(fuzz_dir, text):
    _fuzz(fuzz_dir, "map.json", text, "softfold", "fuzz fold map softfold")


def test_warnings_are_printed_on_success_and_dropped_on_failure(tmp_path):
    """A warning (here: an element with no stroke, ignored) is one line after a run that succeeds; a run
    that fails prints its one error line only (numpy's overflow warnings on huge numbers included)."""
    ignored = '<line x1="0" y1="0" x2="5" y2="5" stroke="none"/>'
    good = _write(tmp_path, "in.svg", svg(SQUARE_SVG_BODY + ignored))
    code, _, err = run_case(tmp_path, good, "check", refuse=False, label="warnings")
    assert code == 0 and [line for line in err.splitlines() if "ignored 1 element(s)" in line], err
    bad = _write(tmp_path, "in.svg", svg(f'<g transform="scale(1e307)">{SQUARE_SVG_BODY}</g>' + ignored))
    run_case(tmp_path, bad, "check", refuse=True, label="warnings", fragment="coordinate")

"""Every command on every file of the corpus: real crease patterns drawn elsewhere, and our own
drawn the way other tools draw them (tests/data/corpus/README.md).

What it must show (issue 10):

- the sweep: ``convert`` (to .fold), ``check --json``, ``render`` (to .png) and ``fold --percent 50``
  run on every file and end with status 0, 1 (``check`` only) or 2, never a traceback; a status 2
  leaves one ``fabkit: error:`` line on stderr (besides one-line ``fabkit: warning:`` lines) and no
  output file;
- the oracle: every file that imports has exactly the bounded faces of the planar arrangement of
  its own edges (shapely ``node`` + ``polygonize``): count, total and sorted per-face areas;
- the generated files import with the topology of the unperturbed pattern (expected.json), their
  vertices where the pattern's are, Kawasaki within what the drawing's imprecision can explain
  (0.01 deg where that is below 0.01 deg) at the flat-foldable ones;
- a property: any generated pattern perturbed by at most a third of the default drawing tolerance
  imports with the unperturbed topology.

A case that fails because a reader is not done yet fails here; STATUS.md lists them. Regenerate it
with ``.venv/bin/python tests/test_corpus.py --status`` (about a minute on 2 cores).
"""

from __future__ import annotations

import io
import json
import math
import sys
import traceback
import warnings
from collections import Counter
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent
DATA = ROOT / "data"
CORPUS = DATA / "corpus"
MANIFEST = json.loads((CORPUS / "expected.json").read_text(encoding="utf-8"))
EXPECTED = {item["file"]: item for item in MANIFEST["files"]}

READABLE = (".svg", ".fold", ".cp", ".opx")
COMMANDS = ("convert", "check", "render", "fold")


def corpus_files() -> list[Path]:
    """The corpus, and the public FOLD and ORIPA fixtures other engineers keep beside it."""
    found = sorted(p for p in CORPUS.rglob("*") if p.suffix.lower() in READABLE)
    for extra in (DATA / "oripa", DATA / "fold" / "spec"):
        if extra.is_dir():
            found += sorted(p for p in extra.rglob("*") if p.suffix.lower() in READABLE)
    return found


FILES = corpus_files()


def label(path: Path) -> str:
    return str(path.relative_to(DATA))


# =================================================================== the sweep
@dataclass(frozen=True)
class Outcome:
    """One command on one file: exit status, what it printed, and any exception that escaped."""

    status: int | None
    stdout: str
    stderr: str
    escaped: str | None  # "Type: message" and the traceback's last frame, if main() raised

    def problems(self, command: str, output: Path | None) -> list[str]:
        """Everything wrong with this outcome under the command-line contract (DESIGN.md)."""
        found = []
        if self.escaped is not None:
            return [f"traceback: {self.escaped}"]
        if "Traceback (most recent call last)" in self.stderr + self.stdout:
            found.append("traceback printed: " + last_line(self.stderr + self.stdout))
        allowed = {0, 1, 2} if command == "check" else {0, 2}
        if self.status not in allowed:
            found.append(f"exit status {self.status} (allowed {sorted(allowed)})")
        lines = [x for x in self.stderr.splitlines() if x.strip()]
        other = [x for x in lines if not x.startswith("fabkit: warning: ")]
        if self.status == 2:
            if len(other) != 1 or not other[0].startswith("fabkit: error: "):
                shown = " | ".join(other[:3]) or "(nothing)"
                found.append(f"exit 2 without exactly one 'fabkit: error:' line on stderr: {shown}")
            if output is not None and output.exists():
                found.append(f"exit 2 left {output.name} behind")
        elif self.status in (0, 1):
            if other:
                found.append(f"stderr besides warnings: {other[0]}")
            if command == "check":
                try:
                    json.loads(self.stdout)
                except ValueError:
                    found.append("check --json printed no JSON")
            elif output is not None and (not output.exists() or output.stat().st_size == 0):
                found.append(f"exit 0 without {output.name}")
        return found

    def summary(self) -> str:
        """One line: ``ok`` details or the error."""
        if self.escaped is not None:
            return f"traceback: {self.escaped}"
        if self.status == 2:
            errors = [x for x in self.stderr.splitlines() if x.startswith("fabkit: error: ")]
            return errors[0] if errors else last_line(self.stderr)
        return f"exit {self.status}"


def last_line(text: str) -> str:
    lines = [x for x in text.strip().splitlines() if x.strip()]
    return lines[-1].strip() if lines else ""


def argv(command: str, source: Path, out_dir: Path) -> tuple[list[str], Path | None]:
    """The command line of ``command`` on ``source``, and the output file it should write."""
    stem = source.stem.replace(" ", "_")
    if command == "convert":
        out = out_dir / f"{stem}.fold"
        return ["convert", str(source), str(out)], out
    if command == "check":
        return ["check", str(source), "--json"], None
    if command == "render":
        out = out_dir / f"{stem}.png"
        return ["render", str(source), "-o", str(out)], out
    out = out_dir / f"{stem}-folded.fold"
    return ["fold", str(source), "--percent", "50", "--frames", "1", "-o", str(out)], out


def run_cli(args: list[str]) -> Outcome:
    """``fabkit.cli.main(args)`` in this process, its output captured, global state restored."""
    from fabkit.cli import main

    out, err = io.StringIO(), io.StringIO()
    saved_showwarning = warnings.showwarning
    status: int | None = 0
    escaped = None
    try:
        with warnings.catch_warnings(), redirect_stdout(out), redirect_stderr(err):
            warnings.simplefilter("default")
            try:
                main(args)
            except SystemExit as exit_:
                code = exit_.code
                status = code if isinstance(code, int) else (0 if code is None else 2)
    except BaseException as exc:  # noqa: BLE001 - anything that escapes main() is a traceback
        frames = traceback.extract_tb(exc.__traceback__)
        where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
        message = str(exc).splitlines()[0] if str(exc) else ""
        escaped = f"{type(exc).__name__}: {message}{where}"
        status = None
    finally:
        warnings.showwarning = saved_showwarning
    return Outcome(status, out.getvalue(), err.getvalue(), escaped)


def sweep_one(source: Path, command: str, out_dir: Path) -> tuple[Outcome, list[str]]:
    args, output = argv(command, source, out_dir)
    outcome = run_cli(args)
    return outcome, outcome.problems(command, output)


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("source", FILES, ids=label)
def test_sweep(source: Path, command: str, tmp_path: Path) -> None:
    """The command ends by the contract: status 0/1/2, no traceback, one error line, no debris."""
    outcome, problems = sweep_one(source, command, tmp_path)
    assert not problems, f"{label(source)} {command}: " + "; ".join(problems)


def test_corpus_is_large_enough() -> None:
    public = [p for p in FILES if "generated" not in p.parts]
    generated = [p for p in FILES if "generated" in p.parts]
    assert len(FILES) >= 40 and len(public) >= 15 and len(generated) >= 15, (len(public), len(generated))
    assert {f"generated/{p.name}" for p in generated} == set(EXPECTED), "expected.json and generated/ disagree"


# =================================================================== import helpers
def import_file(path: Path, tolerance: float | None = None):
    """The crease pattern(s) of ``path`` as a list (a reader may give several sheets)."""
    from fabkit.io import read
    from fabkit.model import Motion

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if tolerance is None:
            obj = read(path)
        else:
            from fabkit.io.svg import read_svg

            obj = read_svg(path, tolerance=tolerance)
    items = obj if isinstance(obj, (list, tuple)) else [obj]
    return [x.crease_pattern if isinstance(x, Motion) else x for x in items]


def imported_or_none(path: Path):
    from fabkit.errors import FabkitError

    try:
        return import_file(path)
    except (FabkitError, ValueError):
        return None


# =================================================================== the oracle
def arrangement_faces(cp) -> list[shapely.Polygon]:
    """Bounded faces of the planar arrangement of ``cp``'s edges, by shapely alone, without the
    holes: regions inside the sheet bounded by boundary and cut edges only."""
    coords = np.asarray(cp.vertices_coords, dtype=float)[:, :2]
    lines = shapely.multilinestrings(coords[np.asarray(cp.edges_vertices)])
    with np.errstate(all="ignore"):
        noded = shapely.node(lines)
        faces = list(shapely.get_parts(shapely.polygonize(shapely.get_parts(noded))))
    faces = [f for f in faces if f.area > 0]
    rings = [shapely.Polygon(r) for f in faces for r in f.interiors]
    if not rings:
        return faces
    cut_like = np.isin(np.asarray(cp.edges_assignment), ["B", "C"])
    walls = shapely.buffer(
        shapely.union_all(shapely.linestrings(coords[np.asarray(cp.edges_vertices)[cut_like]])), 1e-9 * _extent(coords)
    )
    holes = set()
    for i, face in enumerate(faces):
        fills_a_ring = any(abs(r.area - face.area) <= 1e-9 * face.area and r.contains(face.representative_point()) for r in rings)
        if fills_a_ring and shapely.difference(face.exterior, walls).length == 0:
            holes.add(i)
    return [f for i, f in enumerate(faces) if i not in holes]


def _extent(coords: np.ndarray) -> float:
    return max(float(np.hypot(*np.ptp(coords, axis=0))), 1e-12)


def face_areas(cp) -> np.ndarray:
    return np.sort(np.abs(np.asarray(cp.faces_area, dtype=float)))


def assert_faces_are_the_arrangement(cp, where: str) -> None:
    expected = np.sort([f.area for f in arrangement_faces(cp)])
    got = face_areas(cp)
    assert len(got) == len(expected), (
        f"{where}: {len(got)} faces, the planar arrangement of its {cp.num_edges} edges has {len(expected)}"
    )
    total = float(expected.sum())
    assert math.isclose(float(got.sum()), total, rel_tol=1e-6), f"{where}: face area {got.sum():.9g}, arrangement {total:.9g}"
    worst = float(np.abs(got - expected).max()) if len(got) else 0.0
    assert worst <= 1e-6 * total, f"{where}: sorted face areas differ by up to {worst:.3g} (total {total:.6g})"


@pytest.mark.parametrize("source", FILES, ids=label)
def test_faces_are_the_planar_arrangement(source: Path) -> None:
    """Never fewer (or more) faces in silence: a file that imports has its arrangement's faces."""
    patterns = imported_or_none(source)
    if patterns is None:
        pytest.skip("refused at import (the sweep checks that the refusal is one line)")
    for k, cp in enumerate(patterns):
        assert_faces_are_the_arrangement(cp, f"{label(source)}[{k}]")


def test_oracle_counts_a_hand_checked_case() -> None:
    """The oracle itself: a unit square with both diagonals is 4 triangles of area 1/4; with a
    square hole cut in the middle (C edges), the ring around it is one face, the hole none."""
    @dataclass
    class Sheet:  # the three fields the oracle reads
        vertices_coords: np.ndarray
        edges_vertices: np.ndarray
        edges_assignment: np.ndarray

    square = Sheet(
        np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float),
        np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 4], [4, 2], [1, 4], [4, 3]]),
        np.array(["B"] * 4 + ["M", "M", "V", "V"]),
    )
    assert sorted(round(f.area, 12) for f in arrangement_faces(square)) == [0.25] * 4
    crossing = Sheet(square.vertices_coords[:4], np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]]), square.edges_assignment[:6])
    assert sorted(round(f.area, 12) for f in arrangement_faces(crossing)) == [0.25] * 4  # noded at the crossing
    coords = np.array([[0, 0], [3, 0], [3, 3], [0, 3], [1, 1], [2, 1], [2, 2], [1, 2]], float)
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4]])
    holed = arrangement_faces(Sheet(coords, edges, np.array(["B"] * 4 + ["C"] * 4)))
    assert [round(f.area, 12) for f in holed] == [8.0]
    creased = arrangement_faces(Sheet(coords, edges, np.array(["B"] * 4 + ["M"] * 4)))
    assert sorted(round(f.area, 12) for f in creased) == [1.0, 8.0]


# =================================================================== generated files
GENERATED = sorted(EXPECTED)


def counts_of(patterns) -> dict:
    letters: Counter = Counter()
    for cp in patterns:
        letters.update(str(a) for a in cp.edges_assignment)
    return {
        "vertices": sum(cp.num_vertices for cp in patterns),
        "edges": sum(cp.num_edges for cp in patterns),
        "faces": sum(cp.num_faces for cp in patterns),
        "assignments": dict(sorted(letters.items())),
    }


def brief(counts: dict) -> str:
    letters = " ".join(f"{k}{v}" for k, v in counts["assignments"].items())
    return f"V {counts['vertices']} E {counts['edges']} F {counts['faces']} ({letters})"


def expected_counts(item: dict) -> dict:
    return {k: item[k] for k in ("vertices", "edges", "faces", "assignments")}


def assert_vertices_in_place(patterns, item: dict, slack: float) -> None:
    """Every imported vertex within ``slack`` of a true vertex, and every true vertex of one."""
    from scipy.spatial import cKDTree

    got = np.concatenate([np.asarray(cp.vertices_coords, float)[:, :2] for cp in patterns])
    true = np.asarray(item["vertices_coords"], float)
    far_got = cKDTree(true).query(got)[0].max()
    far_true = cKDTree(got).query(true)[0].max()
    assert max(far_got, far_true) <= slack, (
        f"{item['file']}: vertices up to {max(far_got, far_true):.3g} mm from the pattern's (allowed {slack:.3g})"
    )


@pytest.mark.parametrize("name", GENERATED)
def test_generated_topology(name: str) -> None:
    """The unperturbed pattern's counts, vertices where they belong; beyond the tolerance a
    refusal is right too, but then the stated tolerance must import it."""
    from fabkit.errors import FabkitError

    item = EXPECTED[name]
    path = CORPUS / item["file"]
    slack = item["displacement_mm"] + item["default_tolerance_mm"]
    if item["expect"] == "import":
        patterns = import_file(path)
    else:
        try:
            patterns = import_file(path)
        except (FabkitError, ValueError):
            patterns = None
        if patterns is not None:
            got = counts_of(patterns)
            assert got == expected_counts(item), (
                f"{name}: beyond the tolerance, imported {brief(got)} instead of refusing; the pattern has {brief(expected_counts(item))}"
            )
        patterns = import_file(path, tolerance=item["tolerance_mm"])
        slack = item["displacement_mm"] + item["tolerance_mm"]
    got = counts_of(patterns)
    assert got == expected_counts(item), f"{name}: imported {brief(got)}, the pattern has {brief(expected_counts(item))}"
    assert_vertices_in_place(patterns, item, slack)


def kawasaki_excess(cp, displacement: float) -> tuple[float, int, float]:
    """Worst ratio of |sum of alternate sector angles - pi| (computed here from the coordinates)
    to what ``displacement`` can explain at that vertex, or 0.01 deg if more: (ratio, vertex,
    deviation in degrees). An edge of length L whose ends each move by d turns by at most
    asin(2d/L); each edge direction enters the alternating sum twice, and the deviation is half of
    the alternating sum, so the bound is sum_j 2 asin(2d/L_j)."""
    coords = np.asarray(cp.vertices_coords, float)[:, :2]
    edges = np.asarray(cp.edges_vertices)
    creases = np.isin(np.asarray(cp.edges_assignment), ["M", "V", "U"])
    on_boundary = np.zeros(len(coords), bool)
    on_boundary[edges[np.asarray(cp.edges_assignment) == "B"].ravel()] = True
    worst = (0.0, -1, 0.0)
    ends = np.concatenate([edges[creases], edges[creases][:, ::-1]])
    for v in np.unique(ends[:, 0]):
        if on_boundary[v]:
            continue
        others = ends[ends[:, 0] == v, 1]
        if len(others) % 2:
            continue  # Kawasaki needs an even degree; Maekawa's check reports odd ones
        d = coords[others] - coords[v]
        angles = np.sort(np.arctan2(d[:, 1], d[:, 0]))
        sectors = np.diff(np.concatenate([angles, [angles[0] + 2 * math.pi]]))
        deviation = abs(sectors[::2].sum() - math.pi)
        lengths = np.linalg.norm(d, axis=1)
        bound = max(math.radians(0.01), float((2 * np.arcsin(np.minimum(1.0, 2 * displacement / lengths))).sum()))
        ratio = deviation / bound
        if ratio > worst[0]:
            worst = (ratio, int(v), math.degrees(deviation))
    return worst


FLAT_FOLDABLE = [n for n in GENERATED if EXPECTED[n]["flat_foldable"]]


@pytest.mark.parametrize("name", FLAT_FOLDABLE)
def test_generated_kawasaki(name: str) -> None:
    """Kawasaki holds after import within what the drawing's imprecision explains (0.01 deg at
    least; the mm-scale files are held to 0.01 deg)."""
    item = EXPECTED[name]
    tolerance = item.get("tolerance_mm") if item["expect"] != "import" else None
    patterns = import_file(CORPUS / item["file"], tolerance=tolerance)
    for cp in patterns:
        ratio, vertex, deviation = kawasaki_excess(cp, item["displacement_mm"])
        assert ratio <= 1.0, f"{name}: Kawasaki off by {deviation:.4g} deg at vertex {vertex}, {ratio:.3g} x the bound"


def test_kawasaki_oracle_hand_checked() -> None:
    """The Kawasaki oracle: a flat-foldable degree-4 vertex (sectors 70, 110, 110, 70) passes,
    one with sectors 80, 100, 110, 70 is 10 deg off."""

    @dataclass
    class Star:
        vertices_coords: np.ndarray
        edges_vertices: np.ndarray
        edges_assignment: np.ndarray

    def star(degrees: list[float]) -> Star:
        angles = np.radians(np.cumsum([0.0] + degrees[:-1]))
        pts = np.vstack([[0.0, 0.0], np.column_stack([np.cos(angles), np.sin(angles)])])
        return Star(pts, np.array([[0, k] for k in range(1, 5)]), np.array(["M", "V", "M", "M"]))

    assert kawasaki_excess(star([70, 110, 110, 70]), 0.0)[0] < 1e-6
    ratio, vertex, deviation = kawasaki_excess(star([80, 100, 110, 70]), 0.0)
    assert vertex == 0 and math.isclose(deviation, 10.0, abs_tol=1e-9)


# =================================================================== the property
PARAMETERS = {
    "miura": st.fixed_dictionaries(
        {"rows": st.integers(1, 6), "cols": st.integers(1, 6), "a": st.floats(0.5, 80), "b": st.floats(0.5, 80), "angle": st.floats(45, 80)}
    ),
    "waterbomb": st.fixed_dictionaries({"rows": st.integers(1, 4), "cols": st.integers(1, 4), "size": st.floats(0.5, 80)}),
    "yoshimura": st.floats(0.5, 80).flatmap(  # base angles at most 60 deg: height <= width cos 30
        lambda width: st.fixed_dictionaries(
            {"rows": st.integers(1, 4), "cols": st.integers(2, 6), "width": st.just(width),
             "height": st.floats(0.2, 0.85).map(lambda f: f * width)}
        )
    ),
    "square-twist": st.floats(1.0, 200.0).flatmap(
        lambda size: st.fixed_dictionaries({"size": st.just(size), "twist": st.floats(10, 35), "center": st.floats(0.3, 0.5).map(lambda f: f * size)})
    ),
    "eggbox": st.fixed_dictionaries(
        {"rows": st.integers(1, 4), "cols": st.integers(1, 4), "a": st.floats(0.5, 80), "b": st.floats(0.5, 80), "angle": st.floats(50, 75)}
    ),
    "resch": st.fixed_dictionaries({"rows": st.integers(1, 3), "cols": st.integers(1, 3), "size": st.floats(0.5, 80)}),
}


def svg_text(segments: np.ndarray, letters: np.ndarray, angles: np.ndarray) -> str:
    """Origami Simulator SVG of strokes (mm, y up -> y down), coordinates at full precision."""
    low, high = segments.reshape(-1, 2).min(axis=0), segments.reshape(-1, 2).max(axis=0)
    pad = 0.05 * float((high - low).max())
    low, high = low.astype(float), high.astype(float)
    w, h = (float(x) for x in (high - low) + 2 * pad)
    colours = {"M": "#ff0000", "V": "#0000ff", "B": "#000000", "F": "#ffff00", "U": "#ff00ff", "C": "#00ff00"}
    rows = []
    for (p, q), letter, angle in zip(segments, letters, angles):
        x1, y1, x2, y2 = (float(c) for c in (p[0] - low[0] + pad, high[1] - p[1] + pad, q[0] - low[0] + pad, high[1] - q[1] + pad))
        opacity = f' stroke-opacity="{abs(float(angle)) / math.pi!r}"' if letter in "MV" else ""
        rows.append(f'<line x1="{x1!r}" y1="{y1!r}" x2="{x2!r}" y2="{y2!r}" stroke="{colours[letter]}"{opacity}/>')
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w!r}mm" height="{h!r}mm" viewBox="0 0 {w!r} {h!r}">'
        + "".join(rows)
        + "</svg>"
    )


@st.composite
def perturbed_patterns(draw):
    from fabkit.patterns import GENERATORS
    from fabkit.planar import default_tolerance

    name = draw(st.sampled_from(sorted(PARAMETERS)))
    params = draw(PARAMETERS[name])
    cp = GENERATORS[name](**params)
    segments = np.asarray(cp.vertices_coords, float)[np.asarray(cp.edges_vertices)]
    tol = default_tolerance(segments)
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    copies = draw(st.integers(1, 2))
    letters = np.tile(np.asarray(cp.edges_assignment), copies)
    angles = np.tile(np.asarray(cp.edges_foldAngle, float), copies)
    drawn = np.concatenate([segments, segments[:, ::-1]][:copies])
    radius = rng.uniform(0, tol / 3, drawn.shape[:2])
    theta = rng.uniform(0, 2 * math.pi, drawn.shape[:2])
    drawn = drawn + np.stack([radius * np.cos(theta), radius * np.sin(theta)], axis=-1)
    order = rng.permutation(len(drawn))
    return name, params, cp, drawn[order], letters[order], angles[order]


@settings(max_examples=20, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(perturbed_patterns())
def test_perturbation_within_a_third_of_the_tolerance_keeps_the_topology(case) -> None:
    from fabkit.io.svg import read_svg

    name, params, cp, drawn, letters, angles = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = read_svg(svg_text(drawn, letters, angles))
    assert counts_of([got]) == counts_of([cp]), f"{name} {params}: {brief(counts_of([got]))}, unperturbed {brief(counts_of([cp]))}"


# =================================================================== STATUS.md
def status_rows(jobs: int = 2) -> list[tuple[str, str, bool, str]]:
    """(file, command, ok, one line) for the whole sweep, run in ``jobs`` processes."""
    import multiprocessing as mp

    cases = [(str(p), c) for p in FILES for c in COMMANDS]
    with mp.get_context("fork").Pool(jobs) as pool:
        return pool.starmap(_status_case, cases, chunksize=1)


def _status_case(source: str, command: str) -> tuple[str, str, bool, str]:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        outcome, problems = sweep_one(Path(source), command, Path(tmp))
    text = "; ".join(problems) if problems else outcome.summary()
    return label(Path(source)), command, not problems, text


def _other_rows() -> list[tuple[str, str, bool, str]]:
    """Oracle and manifest checks, as (file, check, ok, line)."""
    rows = []
    for p in FILES:
        patterns = imported_or_none(p)
        if patterns is None:
            continue
        try:
            for k, cp in enumerate(patterns):
                assert_faces_are_the_arrangement(cp, label(p))
            rows.append((label(p), "faces = arrangement", True, "ok"))
        except AssertionError as err:
            rows.append((label(p), "faces = arrangement", False, str(err).splitlines()[0]))
        except Exception as err:  # noqa: BLE001
            rows.append((label(p), "faces = arrangement", False, f"{type(err).__name__}: {err}".splitlines()[0]))
    for name in GENERATED:
        for check, test in (("topology", test_generated_topology), ("kawasaki", test_generated_kawasaki)):
            if check == "kawasaki" and name not in FLAT_FOLDABLE:
                continue
            try:
                test(name)
                rows.append((f"corpus/{EXPECTED[name]['file']}", check, True, "ok"))
            except AssertionError as err:
                rows.append((f"corpus/{EXPECTED[name]['file']}", check, False, (str(err).splitlines() or ["assertion"])[0]))
            except Exception as err:  # noqa: BLE001
                rows.append((f"corpus/{EXPECTED[name]['file']}", check, False, f"{type(err).__name__}: {err}".splitlines()[0]))
    return rows


def _cause(text: str) -> str:
    """A failure line without its file-specific details, to group failures by cause."""
    import re

    cause = re.sub(r"^fabkit: error: [^:]*\.(svg|fold|cp|opx): ", "fabkit: error: <file>: ", text)
    cause = re.sub(r"corpus/\S+|generated/\S+", "<file>", cause)
    cause = re.sub(r"\(at ([\w.]+):\d+", r"(at \1", cause)
    cause = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "N", cause)
    cause = re.sub(r"N(, N)+", "N", cause)
    return cause[:160]


def write_status(path: Path = CORPUS / "STATUS.md") -> None:
    import subprocess
    import time

    start = time.time()
    sweep = status_rows()
    other = _other_rows()
    head = subprocess.run(["git", "log", "--oneline", "-1"], cwd=ROOT.parent, capture_output=True, text=True).stdout.strip()
    lines = [
        "# Corpus status",
        "",
        f"Regenerated by `.venv/bin/python tests/test_corpus.py --status` at `{head}` "
        f"({time.strftime('%Y-%m-%d %H:%M')}, {time.time() - start:.0f} s).",
        "",
        f"{len(FILES)} files x {len(COMMANDS)} commands ({', '.join(COMMANDS)}): "
        f"{sum(r[2] for r in sweep)} of {len(sweep)} cases by the contract.",
        f"Oracle and manifest checks: {sum(r[2] for r in other)} of {len(other)} hold.",
        "",
        "## Failures by cause",
        "",
    ]
    failures = [r for r in sweep + other if not r[2]]
    groups: dict[str, list[tuple[str, str, bool, str]]] = {}
    for r in failures:
        groups.setdefault(f"{r[1]}: {_cause(r[3])}", []).append(r)
    if not failures:
        lines.append("None.")
    for cause, rows in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        lines.append(f"### {cause} ({len(rows)})")
        lines.append("")
        lines += [f"- `{f}` {c}: {t}" for f, c, _, t in rows]
        lines.append("")
    refusals = [r for r in sweep if r[2] and r[3].startswith("fabkit: error:")]
    lines += [
        "## Refusals (exit 2, one line: by the contract, but the file is not worked on) by cause",
        "",
        f"{len(refusals)} of {len(sweep)} cases refused.",
        "",
    ]
    by_cause: dict[str, list[tuple[str, str, bool, str]]] = {}
    for r in refusals:
        by_cause.setdefault(_cause(r[3])[:90], []).append(r)
    for cause, rows in sorted(by_cause.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        lines.append(f"### {cause} ({len(rows)})")
        lines.append("")
        lines += [f"- `{f}` {c}: {t}" for f, c, _, t in rows]
        lines.append("")
    lines += ["## Every file", "", "| file | " + " | ".join(COMMANDS) + " | faces = arrangement | topology | kawasaki |", "|---" * (len(COMMANDS) + 4) + "|"]
    table: dict[str, dict[str, str]] = {}
    for f, c, ok, t in sweep + other:
        table.setdefault(f, {})[c] = "ok" if ok else ("refused" if t.startswith("fabkit: error:") and c in COMMANDS and "without exactly" not in t else "FAIL")
    for f in sorted(table):
        row = table[f]
        for c in COMMANDS:
            if row.get(c) == "ok":
                outcome = next(t for ff, cc, ok, t in sweep if ff == f and cc == c)
                row[c] = "refused (2)" if outcome.startswith("fabkit: error:") else ("ok" if outcome == "exit 0" else outcome)
        cells = [row.get(c, "") for c in COMMANDS] + [row.get(k, "-") for k in ("faces = arrangement", "topology", "kawasaki")]
        lines.append(f"| `{f}` | " + " | ".join(cells) + " |")
    lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {path}: {len(failures)} failing cases")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT.parent))
    if "--status" in sys.argv:
        write_status()

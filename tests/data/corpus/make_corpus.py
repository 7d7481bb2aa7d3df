"""Write the generated half of the corpus: fabkit's own patterns drawn the way other tools draw.

Run from the repository root (deterministic: fixed seeds; the files are committed)::

    .venv/bin/python tests/data/corpus/make_corpus.py

Each file under ``generated/`` is an Origami Simulator style SVG of one or more patterns from
:data:`fabkit.patterns.GENERATORS`, with one kind of imprecision (or several, in the ``*_messy``
files). ``expected.json`` records, per file, what a correct import gives: the counts of the
unperturbed pattern (vertices, edges, faces, assignments), its vertices in the document's frame
(mm, y up, origin at the bottom-left page corner, which is where :func:`fabkit.io.svg.read_svg`
puts them), ``displacement_mm`` (the largest distance of any drawn point from its true place), and
``expect``:

- ``"import"``: the perturbation is within the default drawing tolerance (below; 1e-4 of the bounding-box
  diagonal); the import must give the unperturbed topology.
- ``"import_or_refuse"``: the perturbation is beyond the default tolerance; the import must give the
  unperturbed topology or refuse in one line, never another topology. ``tolerance_mm`` is a drawing
  tolerance with which it must import.

Perturbations (``perturbations`` in the manifest): ``round3`` coordinates written with 3 decimals
in a unit where that matters (patterns 1-10 units across, so points move by up to 5e-4 units, about
0.6 of the tolerance on a 12 x 11 Miura-ori); ``jitter`` every stroke end moved independently by
a random vector of length ``jitter`` (a fraction of the bounding-box diagonal); ``double`` every
stroke drawn twice (the copy reversed); ``overlap`` a mountain running on past its end along the
valley that continues it (or past its end into the face, where no valley continues it) by 1e-4 of
the larger side (6e-5 in the ``*_messy`` files, leaving room for their jitter and rounding);
``shuffle`` strokes in random order and direction; ``split`` every line cut into
2-4 collinear pieces; ``illustrator`` ``<path d="M..L..">`` elements grouped by colour under a
``transform`` with a ``viewBox`` in px; ``multisheet`` three patterns side by side on one page.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

from fabkit.checks import kawasaki, maekawa
from fabkit.model import CreasePattern
from fabkit.planar import default_tolerance
from fabkit.patterns import GENERATORS

HERE = Path(__file__).resolve().parent
OUT = HERE / "generated"
MANIFEST = HERE / "expected.json"

COLOURS = {"M": "#FF0000", "V": "#0000FF", "B": "#000000", "F": "#FFFF00", "U": "#FF00FF", "C": "#00FF00"}
MM_PER_PX = 25.4 / 96.0
MARGIN = 0.05
"""Page margin around the drawing, as a fraction of its larger side."""


# ------------------------------------------------------------------ patterns
SMALL = {
    # name -> (generator, kwargs): 1-10 units across, where 3 decimals are a real rounding
    "miura": ("miura", dict(rows=12, cols=11, a=0.7, b=0.7, angle=70.0)),
    "eggbox": ("eggbox", dict(rows=6, cols=6, a=0.9, b=0.9, angle=60.0)),
    "waterbomb": ("waterbomb", dict(rows=4, cols=6, size=1.5)),
    "resch": ("resch", dict(rows=4, cols=4, size=1.5)),
    "yoshimura": ("yoshimura", dict(rows=4, cols=6, width=1.5, height=1.0)),
    "square_twist": ("square-twist", dict(size=8.0, twist=22.5, center=3.2)),
}
def scaled(spec: tuple[str, dict], factor: float) -> tuple[str, dict]:
    """The same pattern ``factor`` times larger (every length parameter scaled)."""
    name, kwargs = spec
    lengths = {"a", "b", "size", "width", "height", "center"}
    return name, {k: (v * factor if k in lengths else v) for k, v in kwargs.items()}


MEDIUM = {key: scaled(spec, 4.0) for key, spec in SMALL.items()}
"""20-40 units across: 3 decimals still visible, yet two independently rounded copies of a point
(up to 1.4e-3 apart) plus a 1e-4 overlap stay inside the tolerance (~3e-3)."""

MM = {
    # the same at generator scale (mm, ~100-300 across): rounding to 3 decimals is ~1e-6 relative
    "miura": ("miura", dict(rows=6, cols=8, a=40.0, b=30.0, angle=70.0)),
    "waterbomb": ("waterbomb", dict(rows=4, cols=4, size=50.0)),
    "square_twist": ("square-twist", dict(size=100.0, twist=22.5, center=40.0)),
    "yoshimura": ("yoshimura", dict(rows=4, cols=6, width=50.0, height=30.0)),
}


def pattern(spec: tuple[str, dict]) -> CreasePattern:
    name, kwargs = spec
    return GENERATORS[name](**kwargs)


# ------------------------------------------------------------------ strokes
@dataclass
class Drawing:
    """Strokes in document coordinates (mm, y up, page origin at bottom-left).

    ``segments`` (S, 2, 2) as drawn, ``true`` (S, 2, 2) where they belong, ``letters`` (S,),
    ``opacity`` (S,) fold fraction, ``page`` (width, height) mm.
    """

    segments: np.ndarray
    true: np.ndarray
    letters: np.ndarray
    opacity: np.ndarray
    page: tuple[float, float]
    perturbations: list[str] = field(default_factory=list)


def place(cps: list[CreasePattern], gap: float = 0.15) -> tuple[list[np.ndarray], tuple[float, float]]:
    """Vertices (V_i, 2) of each pattern moved onto one page side by side, and the page size."""
    lows = [cp.vertices_coords.min(axis=0) for cp in cps]
    sizes = [cp.vertices_coords.max(axis=0) - lo for cp, lo in zip(cps, lows)]
    side = max(float(s.max()) for s in sizes)
    margin = MARGIN * side
    x, placed = margin, []
    for cp, lo, size in zip(cps, lows, sizes):
        placed.append(cp.vertices_coords - lo + np.array([x, margin]))
        x += float(size[0]) + gap * side
    width = x - gap * side + margin
    height = max(float(s[1]) for s in sizes) + 2 * margin
    return placed, (width, height)


def drawing(cps: list[CreasePattern]) -> tuple[Drawing, list[np.ndarray]]:
    placed, page = place(cps)
    segs, letters, opacity = [], [], []
    for cp, coords in zip(cps, placed):
        segs.append(coords[cp.edges_vertices])
        letters.append(cp.edges_assignment.astype("<U1"))
        opacity.append(np.abs(cp.edges_foldAngle) / math.pi)
    s = np.concatenate(segs)
    return Drawing(s.copy(), s.copy(), np.concatenate(letters), np.concatenate(opacity), page), placed


def diagonal(d: Drawing) -> float:
    pts = d.true.reshape(-1, 2)
    return float(np.hypot(*np.ptp(pts, axis=0)))


def larger_side(d: Drawing) -> float:
    return float(np.ptp(d.true.reshape(-1, 2), axis=0).max())


def jitter(d: Drawing, rng: np.random.Generator, fraction: float) -> None:
    """Move every stroke end by a random vector of length ``fraction`` x diagonal."""
    n = d.segments.shape[0] * 2
    angle = rng.uniform(0, 2 * math.pi, n)
    r = fraction * diagonal(d)
    d.segments = d.segments + (r * np.column_stack([np.cos(angle), np.sin(angle)])).reshape(-1, 2, 2)
    d.perturbations.append(f"jitter {fraction:g}")


def double(d: Drawing) -> None:
    d.segments = np.concatenate([d.segments, d.segments[:, ::-1]])
    d.true = np.concatenate([d.true, d.true[:, ::-1]])
    d.letters = np.concatenate([d.letters, d.letters])
    d.opacity = np.concatenate([d.opacity, d.opacity])
    d.perturbations.append("double")


def shuffle(d: Drawing, rng: np.random.Generator) -> None:
    order = rng.permutation(len(d.segments))
    flip = rng.random(len(d.segments)) < 0.5
    d.segments, d.true = d.segments[order], d.true[order]
    d.letters, d.opacity = d.letters[order], d.opacity[order]
    d.segments[flip] = d.segments[flip][:, ::-1]
    d.true[flip] = d.true[flip][:, ::-1]
    d.perturbations.append("shuffle")


def split(d: Drawing, rng: np.random.Generator) -> None:
    """Cut every segment into 2-4 collinear pieces, each at least 15% of it."""
    segs, true, letters, opacity = [], [], [], []
    for s, t, letter, o in zip(d.segments, d.true, d.letters, d.opacity):
        pieces = int(rng.integers(2, 5))
        share = 0.15 + (1 - 0.15 * pieces) * rng.dirichlet(np.ones(pieces))  # no piece under 15%
        params = np.concatenate([[0.0], np.cumsum(share)[:-1], [1.0]])
        drawn = s[0] + params[:, None] * (s[1] - s[0])
        exact = t[0] + params[:, None] * (t[1] - t[0])
        for k in range(len(params) - 1):
            segs.append(drawn[k : k + 2])
            true.append(exact[k : k + 2])
            letters.append(letter)
            opacity.append(o)
    d.segments, d.true = np.array(segs), np.array(true)
    d.letters, d.opacity = np.array(letters), np.array(opacity)
    d.perturbations.append("split")


def overlap(d: Drawing, fraction: float = 1e-4) -> int:
    """Run every mountain on past each end by ``fraction`` x the larger side: along the valley
    that continues it where there is one (a mountain over a valley), else straight on into the
    face. Returns how many ends run over a valley."""
    amount = fraction * larger_side(d)
    ends = d.true.reshape(-1, 2)
    keys = [tuple(np.round(p, 9)) for p in ends]
    by_point: dict[tuple, list[int]] = {}
    for i, k in enumerate(keys):
        by_point.setdefault(k, []).append(i)
    over_valley = 0
    for s in np.flatnonzero(d.letters == "M"):
        for end in (0, 1):
            p, q = d.true[s, end], d.true[s, 1 - end]
            direction = (p - q) / np.linalg.norm(p - q)
            for j in by_point[keys[2 * s + end]]:
                t = j // 2
                if t == s or d.letters[t] != "V":
                    continue
                other = d.true[t, 1 - (j % 2)] - p
                unit = other / np.linalg.norm(other)
                if abs(direction[0] * unit[1] - direction[1] * unit[0]) < 1e-9 and direction @ other > 0:
                    over_valley += 1
                    break
            d.segments[s, end] = d.segments[s, end] + amount * direction
    d.perturbations.append(f"overlap {fraction:g}")
    return over_valley


def rounded(values: np.ndarray, decimals: int = 3) -> np.ndarray:
    return np.round(values, decimals)


# ------------------------------------------------------------------ writers
def _num(x: float) -> str:
    text = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def write_lines(path: Path, d: Drawing) -> None:
    """Origami Simulator style: one <line> per stroke, viewBox in mm, y down, 3 decimals."""
    w, h = d.page
    y_down = d.segments.copy()
    y_down[..., 1] = h - y_down[..., 1]
    y_down = rounded(y_down)
    lines = []
    for (p, q), letter, o in zip(y_down, d.letters, d.opacity):
        opacity = f' opacity="{o:.4g}"' if letter in "MV" and abs(o - 1.0) > 1e-12 else ""
        lines.append(
            f'<line fill="none" stroke="{COLOURS[letter]}"{opacity} stroke-miterlimit="10" '
            f'x1="{_num(p[0])}" y1="{_num(p[1])}" x2="{_num(q[0])}" y2="{_num(q[1])}"/>'
        )
    head = (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f'<!-- fabkit test corpus: {", ".join(d.perturbations)} -->\n'
        f'<svg version="1.1" xmlns="http://www.w3.org/2000/svg" width="{_num(w)}mm" height="{_num(h)}mm" '
        f'viewBox="0 0 {_num(w)} {_num(h)}" stroke-width="{_num(max(w, h) / 1000) or "0.001"}">'
    )
    path.write_text("\n".join([head, *lines, "</svg>", ""]), encoding="utf-8")
    d.segments = _read_back_lines(y_down, h)


def _read_back_lines(y_down: np.ndarray, h: float) -> np.ndarray:
    back = y_down.copy()
    back[..., 1] = h - back[..., 1]
    return back


ILLUSTRATOR_MATRIX = np.array([[0.8, 0.0, 36.0], [0.0, 0.8, -12.5], [0.0, 0.0, 1.0]])
"""The group transform of the Illustrator-style files: scale 0.8, then translate (px)."""


def write_illustrator(path: Path, d: Drawing) -> None:
    """Illustrator style: px viewBox, one <path> per colour of "M x,y L x,y" subpaths, under a
    <g transform="matrix(...)">; raw numbers with 3 decimals in the group's frame."""
    w, h = d.page
    wpx, hpx = w / MM_PER_PX, h / MM_PER_PX
    inverse = np.linalg.inv(ILLUSTRATOR_MATRIX)
    px = d.segments / MM_PER_PX
    px[..., 1] = hpx - px[..., 1]
    local = px @ inverse[:2, :2].T + inverse[:2, 2]
    local = rounded(local)
    paths = []
    for letter in ("B", "M", "V", "F", "U", "C"):
        picked = np.flatnonzero(d.letters == letter)
        if len(picked) == 0:
            continue
        for o in sorted({round(float(x), 4) for x in d.opacity[picked]}):
            subset = picked[np.abs(d.opacity[picked] - o) < 1e-9]
            parts = [f"M{_num(p[0])},{_num(p[1])}L{_num(q[0])},{_num(q[1])}" for p, q in local[subset]]
            body = "\n\t ".join(" ".join(parts[i : i + 6]) for i in range(0, len(parts), 6))
            opacity = f' opacity="{o:g}"' if letter in "MV" and abs(o - 1.0) > 1e-12 else ""
            paths.append(f'<path{opacity} fill="none" stroke="{COLOURS[letter]}" stroke-miterlimit="10" d="{body}"/>')
    m = ILLUSTRATOR_MATRIX
    head = (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        "<!-- Generator: fabkit test corpus, drawn the way Adobe Illustrator exports  -->\n"
        '<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">\n'
        '<svg version="1.1" id="Layer_1" xmlns="http://www.w3.org/2000/svg" '
        'xmlns:xlink="http://www.w3.org/1999/xlink" x="0px" y="0px"\n'
        f'\t width="{_num(wpx)}px" height="{_num(hpx)}px" viewBox="0 0 {_num(wpx)} {_num(hpx)}" '
        f'enable-background="new 0 0 {_num(wpx)} {_num(hpx)}" xml:space="preserve">\n'
        f'<g transform="matrix({m[0, 0]:g} {m[1, 0]:g} {m[0, 1]:g} {m[1, 1]:g} {m[0, 2]:g} {m[1, 2]:g})">'
    )
    path.write_text("\n".join([head, *paths, "</g>", "</svg>", ""]), encoding="utf-8")
    back = local @ ILLUSTRATOR_MATRIX[:2, :2].T + ILLUSTRATOR_MATRIX[:2, 2]
    back[..., 1] = hpx - back[..., 1]
    d.segments = back * MM_PER_PX


# ------------------------------------------------------------------ manifest
def counts(cps: list[CreasePattern]) -> dict:
    letters: Counter = Counter()
    for cp in cps:
        letters.update(str(a) for a in cp.edges_assignment)
    return {
        "vertices": sum(cp.num_vertices for cp in cps),
        "edges": sum(cp.num_edges for cp in cps),
        "faces": sum(cp.num_faces for cp in cps),
        "assignments": dict(sorted(letters.items())),
    }


def flat_foldable(cps: list[CreasePattern]) -> bool:
    """Kawasaki and Maekawa hold at every interior vertex of every unperturbed pattern."""
    return all(kawasaki(cp).ok and maekawa(cp).ok for cp in cps)


def spread(d: Drawing) -> float:
    """The distance snapping must bridge: over every true point, the longest link of the minimum
    spanning tree of its drawn copies (single-linkage clustering joins them at that distance)."""
    drawn, true = d.segments.reshape(-1, 2), d.true.reshape(-1, 2)
    _, group = np.unique(np.round(true, 7), axis=0, return_inverse=True)
    group = group.ravel()
    order = np.argsort(group, kind="stable")
    bounds = np.flatnonzero(np.diff(group[order])) + 1
    worst = 0.0
    for members in np.split(order, bounds):
        pts = drawn[members]
        if len(pts) > 1:
            dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
            tree = minimum_spanning_tree(dist).toarray()
            worst = max(worst, float(tree.max()))
    return worst


def entry(name: str, specs: list[tuple[str, dict]], cps: list[CreasePattern], placed: list[np.ndarray], d: Drawing, writer: str) -> dict:
    moved = float(np.linalg.norm(d.segments - d.true, axis=-1).max())
    apart = spread(d)
    tol = default_tolerance(d.segments)  # what the reader will use on these strokes
    item = {
        "file": f"generated/{name}",
        "writer": writer,
        "patterns": [{"generator": g, "parameters": kw} for g, kw in specs],
        "perturbations": d.perturbations,
        **counts(cps),
        "flat_foldable": flat_foldable(cps),
        "displacement_mm": moved,
        "spread_mm": apart,
        "default_tolerance_mm": tol,
        "vertices_coords": [[round(float(x), 9), round(float(y), 9)] for coords in placed for x, y in coords],
    }
    if max(moved, apart) <= tol:
        item["expect"] = "import"
    else:
        item["expect"] = "import_or_refuse"
        item["tolerance_mm"] = 1.5 * max(moved, apart)
    return item


def make(name: str, specs: list[tuple[str, dict]], steps, writer: str = "lines", seed: int = 0) -> dict:
    cps = [pattern(s) for s in specs]
    d, placed = drawing(cps)
    rng = np.random.default_rng(seed)
    for step in steps:
        step(d, rng)
    path = OUT / name
    (write_illustrator if writer == "illustrator" else write_lines)(path, d)
    d.perturbations.insert(0, "round3")
    return entry(name, specs, cps, placed, d, writer)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    for old in OUT.glob("*.svg"):
        old.unlink()
    J = lambda f: (lambda d, rng: jitter(d, rng, f))  # noqa: E731
    D = lambda d, rng: double(d)  # noqa: E731
    S = lambda d, rng: shuffle(d, rng)  # noqa: E731
    P = lambda d, rng: split(d, rng)  # noqa: E731
    O = lambda d, rng: overlap(d)  # noqa: E731
    O6 = lambda d, rng: overlap(d, 6e-5)  # noqa: E731  (leaves room for the jitter and rounding)
    files = []
    miura = [SMALL["miura"]]
    # one imprecision at a time on the small Miura-ori, so a failure names its cause
    files.append(make("miura_round3.svg", miura, []))
    files.append(make("miura_jitter_in.svg", miura, [J(1e-5)], seed=1))
    files.append(make("miura_jitter_1e-3.svg", miura, [J(1e-3)], seed=2))
    files.append(make("miura_double.svg", miura, [D], seed=3))
    files.append(make("miura_overlap.svg", [MEDIUM["miura"]], [O], seed=4))
    files.append(make("miura_shuffle.svg", miura, [S], seed=5))
    files.append(make("miura_split.svg", miura, [P], seed=6))
    files.append(make("miura_illustrator.svg", miura, [], writer="illustrator", seed=7))
    # every imprecision at once, on each generator (medium units)
    for k, key in enumerate(MEDIUM):
        files.append(make(f"{key}_messy.svg", [MEDIUM[key]], [J(5e-6), O6, P, D, S], seed=10 + k))
    # generator scale (mm): rounding far inside the tolerance, Kawasaki to 0.01 deg survives it
    for k, key in enumerate(MM):
        files.append(make(f"{key}_mm_double_shuffle.svg", [MM[key]], [D, S], seed=20 + k))
    files.append(make("square_twist_mm_illustrator.svg", [MM["square_twist"]], [S], writer="illustrator", seed=30))
    files.append(make("waterbomb_mm_split.svg", [MM["waterbomb"]], [P], seed=31))
    # several sheets on one page
    three = [SMALL["miura"], SMALL["square_twist"], SMALL["waterbomb"]]
    files.append(make("multisheet_three.svg", three, [], seed=40))
    files.append(make("multisheet_three_illustrator.svg", [MM["miura"], MM["square_twist"], MM["waterbomb"]], [S], writer="illustrator", seed=41))
    MANIFEST.write_text(json.dumps({"files": files}, indent=1) + "\n", encoding="utf-8")
    for f in files:
        print(f"{f['file']:48s} V {f['vertices']:4d} E {f['edges']:4d} F {f['faces']:4d} "
              f"moved {f['displacement_mm']:.2e} apart {f['spread_mm']:.2e} tol {f['default_tolerance_mm']:.2e} {f['expect']}")


if __name__ == "__main__":
    main()

"""Time reading an SVG with thousands of curved creases: sampling, planarization, facets.

A 400 x 400 mm sheet crossed by 50 wavy pleats, each 40 cubic segments (2,000 curves),
alternating mountain and valley. Prints the time of each stage and of read_svg.

    .venv/bin/python benchmarks/curves.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from fabkit.curves import triangulate_curved_faces
from fabkit.io.svg import read_svg, read_svg_strokes
from fabkit.planar import SnapWarning, planarize_strokes

PLEATS, SEGMENTS, SIZE = 50, 40, 400.0


def drawing() -> str:
    paths = []
    step = SIZE / SEGMENTS
    for k in range(PLEATS):
        x = SIZE * (k + 0.5) / PLEATS
        d = [f"M {x:.3f} 0"]
        for j in range(SEGMENTS):
            side = 2.5 if j % 2 == 0 else -2.5
            d.append(f"c {side:.3f} {step / 3:.3f} {side:.3f} {2 * step / 3:.3f} 0 {step:.3f}")
        paths.append(f'<path d="{" ".join(d)}" stroke="{"red" if k % 2 else "blue"}"/>')
    body = f'<rect width="{SIZE}" height="{SIZE}" stroke="black"/>' + "".join(paths)
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{SIZE}mm" height="{SIZE}mm" '
        f'viewBox="0 0 {SIZE} {SIZE}">{body}</svg>'
    )


def main() -> None:
    text = drawing()
    t = time.perf_counter()
    strokes = read_svg_strokes(text)
    sampled = time.perf_counter() - t
    t = time.perf_counter()
    graph = planarize_strokes(strokes.segments, strokes.assignments, strokes.fold_angles, tolerance=strokes.tolerance)
    planar = time.perf_counter() - t
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SnapWarning)
        t = time.perf_counter()
        cp = read_svg(text)
        total = time.perf_counter() - t
    del graph
    curved = np.zeros(cp.num_edges, dtype=bool)
    print(
        f"{PLEATS * SEGMENTS} curves -> {int(strokes.curved.sum())} chords "
        f"(tolerance {strokes.tolerance:.3g} mm, chord error {strokes.tolerance / 4:.3g} mm)"
    )
    print(f"parse + sample: {sampled:.2f} s; planarize: {planar:.2f} s; read_svg total: {total:.2f} s")
    print(f"pattern: {cp.num_vertices} vertices, {cp.num_edges} edges, {cp.num_faces} faces; {cp.metadata['fabkit:curves']}")
    plain = cp.with_changes(edges_vertices=cp.edges_vertices[cp.edges_assignment != "F"],
                            edges_assignment=cp.edges_assignment[cp.edges_assignment != "F"],
                            edges_foldAngle=cp.edges_foldAngle[cp.edges_assignment != "F"], faces_vertices=None)
    curved = np.isin(plain.edges_assignment, ["M", "V"])
    t = time.perf_counter()
    triangulate_curved_faces(plain, curved)
    print(f"triangulate_curved_faces alone: {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()

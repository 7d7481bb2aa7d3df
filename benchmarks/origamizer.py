"""Benchmark: Origamizer layout + crease pattern at 100 / 1,000 / 10,000 faces.

Models: a spherical cap (``dome``) and a face-like height field (``mask``), triangulated
height fields of 2 n^2 triangles. Prints, per model, the wall and CPU time of the layout
(theta and w, LPs included) and of the crease pattern, best of ``--repeat``, beside the
aim, the efficiency (surface area / paper area) beside the aim, and the vertex-tucking
molecules without a valid crease layout (aim 0) and the molecule vertices failing Kawasaki
(aim 0). Run:

    .venv/bin/python benchmarks/origamizer.py [--repeat 3] [--sizes 7,22,71]
"""

from __future__ import annotations

import argparse
import time

from fabkit import checks
from fabkit.origamizer import mesh, shapes
from fabkit.origamizer.crease_pattern import build_sheet
from fabkit.origamizer.layout import layout

AIM_SECONDS_PER_1000_FACES = 5.0
"""Aim: layout + crease pattern within 5 s wall per 1,000 faces (our aim, 2 shared cores)."""
AIM_EFFICIENCY = 0.3
"""Aim: surface / paper area of at least 0.3 (our aim for smooth height fields)."""


def timed(fn, repeat: int):
    best = None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        w1, c1 = time.perf_counter(), time.process_time()
        if best is None or w1 - w0 < best[0]:
            best = (w1 - w0, c1 - c0, out)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="7,22,71", help="grid cells per side n (2 n^2 triangles)")
    args = ap.parse_args()
    sizes = [int(t) for t in args.sizes.split(",")]
    print(f"{'model':<10}{'faces':>7}{'layout s (cpu)':>18}{'cp s (cpu)':>16}{'total/aim':>11}"
          f"{'efficiency':>12}{'eff/aim':>9}{'invalid molecules':>19}{'Kawasaki fails':>16}")
    for name, make in (("dome", shapes.dome), ("mask", shapes.mask)):
        for n in sizes:
            surface, _ = mesh.prepare(make(n))
            repeat = args.repeat if surface.num_faces <= 2000 else 1
            t_lay, c_lay, lay = timed(lambda: layout(surface), repeat)
            t_cp, c_cp, sheet = timed(lambda: build_sheet(surface, lay), repeat)
            aim = AIM_SECONDS_PER_1000_FACES * surface.num_faces / 1000
            eff = surface.area() / sheet.report["area_paper"]
            rep = sheet.report
            mol = set(sheet.molecule_vertices.tolist())
            kaw = len(set(checks.kawasaki(sheet.cp).failing.tolist()) & mol)
            print(f"{name:<10}{surface.num_faces:>7}{t_lay:>9.2f} ({c_lay:>5.2f}){t_cp:>9.2f} ({c_cp:>5.2f})"
                  f"{(t_lay + t_cp) / aim:>11.2f}{eff:>12.3f}{eff / AIM_EFFICIENCY:>9.2f}"
                  f"{rep['fallback_molecules']:>10} / {rep['vertex_molecules']:<6}{kaw:>8} / {len(mol):<6}", flush=True)
    print(f"aims: {AIM_SECONDS_PER_1000_FACES:g} s wall per 1,000 faces (layout + crease pattern); "
          f"efficiency >= {AIM_EFFICIENCY:g}; invalid molecules and Kawasaki fails 0; wall time best of {args.repeat} (1 above 2,000 faces)")


if __name__ == "__main__":
    main()

"""Origamizer folded state per model: isometry of the vertex tucks, penetration, tuck depth, time.

Aims: vertex-molecule strain 0 (largest relative side-length error of a vertex-tuck piece),
every molecule isometric, 0 tuck points in front, 0 segments through the surface, 0 tuck
crossings. Prints each figure beside its aim. Times are wall and process CPU, best of
``--repeat``.

    .venv/bin/python benchmarks/origamizer_fold.py [--models grid,qbert,cube_corner,mask,dome] [--repeat 1]
        [--untangle 0]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from fabkit.origamizer import mesh, shapes
from fabkit.origamizer.command import origamize
from fabkit.origamizer.folded import fold_sheet

MESHES = Path(__file__).resolve().parents[1] / "tests" / "data" / "meshes"
MODELS = {
    "grid": lambda: shapes.grid(2),
    "qbert": shapes.qbert,
    "cube_corner": shapes.cube_corner,
    "mask": lambda: mesh.read_mesh(MESHES / "mask128.obj"),
    "dome": lambda: mesh.read_mesh(MESHES / "dome392.obj"),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default="grid,qbert,cube_corner,mask")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--untangle", type=int, default=0, help="fold_sheet's untangle: more starts against tuck crossings")
    args = ap.parse_args()
    for name in args.models.split(","):
        res = origamize(MODELS[name]())
        best = None
        for _ in range(args.repeat):
            t, c = time.perf_counter(), time.process_time()
            out = fold_sheet(res.surface, res.layout, res.sheet, untangle=args.untangle)
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            best = (wall, cpu, out) if best is None or wall < best[0] else best
        wall, cpu, out = best
        r = out.report
        bad = r["inexact_vertex_molecules"]
        n = r["vertex_molecules_folded"]
        exact = n - len(bad["fallback"]) - len(bad["no_closure"])
        print(f"{name}: vertex molecules isometric {exact}/{n} (aim {n}/{n}, ratio {exact / max(n, 1):.2f}); "
              f"not: {len(bad['no_closure'])} no closure behind, {len(bad['fallback'])} fallback layouts")
        print(f"  vertex-molecule strain {r['vertex_molecule_strain']:.3g} (aim 0); edge tucks {r['edge_tuck_strain']:.1e}, "
              f"faces {r['face_copy_error']:.1e} (aim 0)")
        print(f"  penetration: tuck points in front {r['tuck_points_in_front']}, segments through the surface "
              f"{r['penetrating_segments']}, surface edges through tucks {r['surface_edges_through_tucks']}, "
              f"tuck crossings {r['tuck_crossings']} (aim 0 each); molecules with a local crossing "
              f"{len(r['molecules_in_front'])}")
        kinds = r["tuck_crossing_pairs"]
        print("  crossing (segment, piece) pairs: " + ", ".join(f"{k.replace('_', '-')} {v}" for k, v in kinds.items())
              + " (edge-edge: two edge tucks at a vertex whose bisecting proxies converge; inexact: a strained piece)")
        print(f"  tuck depth {r['tuck_depth']:.4g} (units of the mesh); bent tuck ends {r['bent_tuck_ends']}/{r['tuck_ends']}; "
              f"fold {wall:.2f} s wall, {cpu:.2f} s CPU")


if __name__ == "__main__":
    main()

"""Benchmark: compliant (bar-and-hinge) folding of Miura-ori sheets to 90% in 50 load steps.

Each size folds from the flat sheet to 90% in 50 load steps (paper stiffness) in a fresh
subprocess, so that its peak resident memory is its own. Printed per size: vertices,
wall time, Newton iterations (total and per step), time per Newton iteration, peak
RSS, the largest face strain and the creases that flipped; then the growth exponent of
time in the number of edges (least-squares fit of log t against log E) and the ratio of
our time to the issue's aims (40 x 40 under 2 s, ~5,000 vertices under 10 s).

    python benchmarks/compliant.py                 # 10, 20, 40, 70 (70 x 70 = 5,041 vertices)
    python benchmarks/compliant.py --sizes 10 40   # a subset
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

AIM = {40: 2.0, 70: 10.0}
PERCENT, STEPS = 90.0, 50


def run_one(size: int) -> dict:
    """Fold one size in this process and return its figures."""
    import resource

    import numpy as np

    from fabkit.compliant import fold
    from fabkit.patterns import miura

    cp = miura(size, size, a=20.0, b=20.0, angle=60.0)
    t0 = time.perf_counter()
    motion = fold(cp, PERCENT, 1, steps=STEPS)
    wall = time.perf_counter() - t0
    report = motion.report
    its = [s["newton_iterations"] for s in report["steps"]]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "size": size,
        "vertices": cp.num_vertices,
        "edges": cp.num_edges,
        "seconds": wall,
        "newton": int(np.sum(its)),
        "per_step": float(np.mean(its)),
        "max_per_step": int(np.max(its)),
        "per_iteration_ms": 1000.0 * wall / max(int(np.sum(its)), 1),
        "peak_mb": peak,
        "max_strain": report["max_strain"],
        "flipped": len(report["flipped_creases"]),
        "percent": float(motion.percents[-1]),
        "factorizations": report["factorizations"],
        "cg": report["cg_iterations"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[10, 20, 40, 70])
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one)))
        return
    rows = []
    print(f"compliant fold of Miura-ori n x n to {PERCENT:g}% in {STEPS} load steps (paper)")
    print(f"{'n':>4} {'V':>6} {'E':>6} {'time s':>8} {'newton':>7} {'/step':>6} {'max':>4} {'ms/it':>7} {'MB':>7} {'strain':>9} {'flip':>4} {'LU':>5} {'CG':>6}")
    for size in args.sizes:
        out = subprocess.run(
            [sys.executable, __file__, "--one", str(size)], capture_output=True, text=True, check=True
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(
            f"{r['size']:>4} {r['vertices']:>6} {r['edges']:>6} {r['seconds']:>8.2f} {r['newton']:>7} "
            f"{r['per_step']:>6.1f} {r['max_per_step']:>4} {r['per_iteration_ms']:>7.1f} {r['peak_mb']:>7.0f} "
            f"{r['max_strain']:>9.2e} {r['flipped']:>4} {r['factorizations']:>5} {r['cg']:>6}",
            flush=True,
        )
    if len(rows) >= 2:
        import numpy as np

        e = np.log([r["edges"] for r in rows])
        t = np.log([r["seconds"] for r in rows])
        slope = float(np.polyfit(e, t, 1)[0])
        print(f"growth: time ~ E^{slope:.2f} (aim: no worse than E^1.2)")
    for r in rows:
        if r["size"] in AIM:
            aim = AIM[r["size"]]
            print(f"{r['size']} x {r['size']} ({r['vertices']} vertices): {r['seconds']:.2f} s, aim {aim:g} s, ratio {r['seconds'] / aim:.2f}")


if __name__ == "__main__":
    main()

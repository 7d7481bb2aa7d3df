"""Benchmark: thick panels of a Miura-ori (two-ply) - solids + STEP, and collisions over 50 states.

Aims on the project machine (2 cores): 10,000 panels in under 30 s for solids
(the trim) + STEP (1,000 in under 10 s), under 20 s for the collision check of
50 states of 1,000 panels. Prints each figure (wall, and CPU time of this
process and its STEP workers), its ratio to the aim (< 1 is within it) and
how the times scale with the panel count; ``--read-back`` reads every STEP
with OpenCascade and compares its solid count and total volume with the plies'.

    python benchmarks/panels.py [--sizes 100 1000 10000] [--keep DIR] [--read-back] [--workers N]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

STEP_AIMS = {1000: 10.0, 10000: 30.0}
COLLISION_AIM = 20.0
COLLISIONS_UP_TO = 1000  # panels: 50 states of 10,000 take minutes
SHAPES = {100: (10, 10), 300: (15, 20), 1000: (25, 40), 3000: (50, 60), 10000: (100, 100)}


def cpu_time() -> float:
    """CPU seconds of this process and its finished children (the STEP workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run(rows: int, cols: int, directory: Path, workers: int | None, read_back: bool) -> dict[str, float]:
    from thick_panels import build_panels, check_collisions, export_step
    from thick_panels.motions import miura_motion

    t0 = time.perf_counter()
    motion = miura_motion(rows, cols, 20.0, 20.0, 60.0, percent=70.0, frames=50)
    t1, c1 = time.perf_counter(), cpu_time()
    panels = build_panels(motion.crease_pattern, 3.0, style="two-ply", fold_range=motion)
    t2 = time.perf_counter()
    path = directory / f"miura-{rows}x{cols}.step"
    export_step(panels, motion.final, path, workers=workers)
    t3, c3 = time.perf_counter(), cpu_time()
    check = ""
    if read_back:
        from thick_panels.step import read_step_solids

        count, volume, _ = read_step_solids(path)
        expected = float(sum(panels.volumes()))
        check = f"; read back: {count} solids (plies {len(panels.plies)}), volume x{volume / expected:.12f}"
    t3b = time.perf_counter()
    report = (check_collisions(panels, motion, samples=50) if rows * cols <= COLLISIONS_UP_TO else None)
    t4 = time.perf_counter()
    return {
        "panels": len(panels.panels),
        "plies": len(panels.plies),
        "motion_s": t1 - t0,
        "trim_s": t2 - t1,
        "step_s": t3 - t2,
        "solids_step_s": t3 - t1,
        "solids_step_cpu_s": c3 - c1,
        "collisions_s": t4 - t3b if report else float("nan"),
        "states": len(report.percents) if report else 0,
        "narrow": report.candidate_pairs if report else 0,
        "ok": report.ok if report else True,
        "step_mb": path.stat().st_size / 1e6,
        "check": check,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000], choices=sorted(SHAPES))
    parser.add_argument("--keep", type=Path, default=None, help="keep the STEP files in this directory")
    parser.add_argument("--read-back", action="store_true", help="read each STEP back (slow at 10,000)")
    parser.add_argument("--workers", type=int, default=None, help="STEP worker processes (1: serial)")
    args = parser.parse_args()
    import build123d  # noqa: F401  (import time is not part of the figures)
    import manifold3d  # noqa: F401

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        directory = args.keep or Path(tmp)
        directory.mkdir(parents=True, exist_ok=True)
        for n in args.sizes:
            r = run(*SHAPES[n], directory, args.workers, args.read_back)
            rows.append(r)
            collisions = (
                f"collisions {r['states']} states {r['collisions_s']:.2f} s ({r['narrow']} narrow-phase pairs, "
                f"{'collision-free' if r['ok'] else 'COLLISION'})" if r["states"] else "collisions not timed"
            )
            print(
                f"{r['panels']:5d} panels ({r['plies']} plies): trim {r['trim_s']:.2f} s, STEP {r['step_s']:.2f} s, "
                f"solids + STEP {r['solids_step_s']:.2f} s wall / {r['solids_step_cpu_s']:.2f} s CPU "
                f"({r['step_mb']:.1f} MB){r['check']}; {collisions}; closed-form motion {r['motion_s']:.2f} s",
                flush=True,
            )
            aim = STEP_AIMS.get(r["panels"])
            if aim:
                print(f"  solids + STEP at {r['panels']} panels: ratio {r['solids_step_s'] / aim:.2f} (aim {aim:g} s)")
            if r["states"] and r["panels"] == COLLISIONS_UP_TO:
                print(f"  collisions at {r['panels']} panels: ratio {r['collisions_s'] / COLLISION_AIM:.2f} "
                      f"(aim {COLLISION_AIM:g} s)")
    if len(rows) > 1:
        n = np.log([r["panels"] for r in rows])
        for key in ("solids_step_s",):
            slope = np.polyfit(n, np.log([r[key] for r in rows]), 1)[0]
            print(f"scaling of {key.removesuffix('_s')}: time ~ panels^{slope:.2f}")


if __name__ == "__main__":
    main()

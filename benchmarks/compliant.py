"""Benchmark: compliant (bar-and-hinge) folding of Miura-ori sheets to 90% in 50 load steps.

Each size folds from the flat sheet to 90% in 50 load steps (paper stiffness) in a fresh
subprocess, so that its peak resident memory is its own. Printed per size: vertices,
wall time, Newton iterations (total and per step), time per Newton iteration, peak
RSS, the largest face strain and the creases that flipped; then the growth exponent of
time in the number of edges (least-squares fit of log t against log E) and the ratio of
our time to the issue's aims (40 x 40 under 2 s, ~5,000 vertices under 10 s).

    python benchmarks/compliant.py                 # 10, 20, 40, 70 (70 x 70 = 5,041 vertices)
    python benchmarks/compliant.py --sizes 10 40   # a subset
    python benchmarks/compliant.py --repeat 3      # best of 3 per size (the machine is shared)
    python benchmarks/compliant.py --patterns      # non-rigid patterns at 90% and 100%: flips, flatness
    python benchmarks/compliant.py --rigid         # Miura-ori against the rigid solver at 30/60/90%
    python benchmarks/compliant.py --corpus        # every corpus file the rigid model refuses, at 50%
    python benchmarks/compliant.py --factor        # one Hessian factorisation per backend and size

Times are wall and process CPU seconds (the CPU time is the steadier figure on a shared machine).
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
    t0, c0 = time.perf_counter(), time.process_time()
    motion = fold(cp, PERCENT, 1, steps=STEPS)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    report = motion.report
    its = [s["newton_iterations"] for s in report["steps"]]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "size": size,
        "vertices": cp.num_vertices,
        "edges": cp.num_edges,
        "seconds": wall,
        "cpu": cpu,
        "newton": int(np.sum(its)),
        "per_step": float(np.mean(its)),
        "max_per_step": int(np.max(its)),
        "per_iteration_ms": 1000.0 * wall / max(int(np.sum(its)), 1),
        "peak_mb": peak,
        "max_strain": report["max_strain"],
        "flipped": len(report["flipped_creases"]),
        "percent": float(motion.percents[-1]),
        "factorizations": report["factorizations"],
        "chord": report["chord_steps"],
        "factorization": report["factorization"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[10, 20, 40, 70])
    parser.add_argument("--repeat", type=int, default=1, help="runs per size; the best (least CPU) is shown")
    parser.add_argument("--patterns", action="store_true", help="fold the non-rigid patterns instead")
    parser.add_argument("--rigid", action="store_true", help="compare Miura-ori sheets with the rigid solver instead")
    parser.add_argument("--corpus", action="store_true", help="fold every corpus file the rigid model refuses, at 50%%")
    parser.add_argument("--factor", action="store_true", help="time one Hessian factorisation per backend and size")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one)))
        return
    if args.patterns:
        patterns()
        return
    if args.rigid:
        against_rigid()
        return
    if args.corpus:
        corpus_sweep()
        return
    if args.factor:
        factor_times(args.sizes)
        return
    rows = []
    print(f"compliant fold of Miura-ori n x n to {PERCENT:g}% in {STEPS} load steps (paper)")
    print(f"{'n':>4} {'V':>6} {'E':>6} {'wall s':>8} {'cpu s':>7} {'newton':>7} {'/step':>6} {'max':>4} {'ms/it':>7} {'MB':>7} {'strain':>9} {'flip':>4} {'facts':>5} {'chord':>6}")
    for size in args.sizes:
        runs = []
        for _ in range(max(args.repeat, 1)):
            out = subprocess.run(
                [sys.executable, __file__, "--one", str(size)], capture_output=True, text=True, check=True
            )
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
        r = min(runs, key=lambda run: run["cpu"])
        rows.append(r)
        print(
            f"{r['size']:>4} {r['vertices']:>6} {r['edges']:>6} {r['seconds']:>8.2f} {r['cpu']:>7.2f} {r['newton']:>7} "
            f"{r['per_step']:>6.1f} {r['max_per_step']:>4} {r['per_iteration_ms']:>7.1f} {r['peak_mb']:>7.0f} "
            f"{r['max_strain']:>9.2e} {r['flipped']:>4} {r['factorizations']:>5} {r['chord']:>6}",
            flush=True,
        )
    if rows:
        print(f"factorisation: {rows[-1]['factorization']} (FABKIT_COMPLIANT_BACKEND=superlu for SciPy's LU)")
    if len(rows) >= 2:
        import numpy as np

        e = np.log([r["edges"] for r in rows])
        for key in ("seconds", "cpu"):
            slope = float(np.polyfit(e, np.log([r[key] for r in rows]), 1)[0])
            print(f"growth: {'wall' if key == 'seconds' else 'cpu'} time ~ E^{slope:.2f} (aim: no worse than E^1.2)")
    for r in rows:
        if r["size"] in AIM:
            aim = AIM[r["size"]]
            print(
                f"{r['size']} x {r['size']} ({r['vertices']} vertices): wall {r['seconds']:.2f} s, cpu {r['cpu']:.2f} s, "
                f"aim {aim:g} s, ratio {r['cpu'] / aim:.2f} (cpu)"
            )


def factor_times(sizes: list[int], repeat: int = 5) -> None:
    """One factorisation of a Miura-ori's Hessian at 30% folded, per backend: best of ``repeat``
    (CPU ms), with the solve and the Hessian's assembly for scale."""
    import numpy as np

    from fabkit import pardiso
    from fabkit.compliant import Stiffness
    from fabkit.compliant.model import Load, bar_hinge, energy_parts, unwrapped_angles
    from fabkit.compliant.solve import Factor, seed
    from fabkit.patterns import miura

    def best(fn) -> float:
        times = []
        for _ in range(repeat):
            c0 = time.process_time()
            fn()
            times.append(time.process_time() - c0)
        return 1000.0 * min(times)

    backends = ["superlu"] + (["pardiso"] if pardiso.available() else [])
    print(f"{'n':>4} {'dofs':>6} {'nnz':>8} {'hessian ms':>10} " + " ".join(f"{b + ' ms':>11} {'solve':>6}" for b in backends))
    for size in sizes:
        model = bar_hinge(miura(size, size, a=20.0, b=20.0, angle=60.0), Stiffness(), 0)
        x = seed(model, 0.3 * model.hinge_target, 1.0)
        ref = unwrapped_angles(model, x, np.zeros(len(model.hinges)))
        load = Load(0.3 * model.hinge_target, 1e5)
        _, g, hess = energy_parts(model, x, load, ref)
        row = f"{size:>4} {hess.shape[0]:>6} {hess.nnz:>8} {best(lambda: energy_parts(model, x, load, ref)):>10.1f} "
        for name in backends:
            f = Factor(name)
            f.factor(hess, 0.0)  # the analysis (ordering) once, as in a solve
            factor_ms = best(lambda: f.factor(hess, 0.0))
            lu = f.factor(hess, 0.0)
            row += f"{factor_ms:>11.1f} {best(lambda: f.solve(lu, g)):>6.1f} "
        print(row, flush=True)
    if "pardiso" not in backends:
        print("pardiso: MKL does not load here (pip install 'fabkit[pardiso]')")


def corpus_sweep(percent: float = 50.0) -> None:
    """Every corpus file that imports and that the rigid model refuses, folded compliantly to
    ``percent`` (what ``fold --model auto`` does with it): folded or refused, flips, strain, time."""
    import warnings
    from pathlib import Path

    from fabkit.compliant import fold
    from fabkit.errors import FabkitError, NotRigidlyFoldable
    from fabkit.io import read_crease_pattern
    from fabkit.rigid import fold as rigid_fold

    root = Path(__file__).resolve().parents[1] / "tests" / "data"
    files = sorted(
        p for folder in ("corpus", "oripa", "fold") for p in (root / folder).rglob("*")
        if p.suffix in (".svg", ".cp", ".opx", ".fold")
    )
    print(f"{'file':48s} {'result':8s} {'flips':>5} {'strain':>8} {'cpu s':>6}")
    counts = {"folded": 0, "refused": 0}
    for path in files:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cp = read_crease_pattern(path)
            rigid_fold(cp, percent=percent)
            continue  # the rigid model folds it: auto never reaches the compliant one
        except NotRigidlyFoldable:
            pass
        except (FabkitError, ValueError):
            continue  # refused at import or by the rigid model for another reason
        name = str(path.relative_to(root))
        c0 = time.process_time()
        try:
            m = fold(cp, percent)
            r = m.report
            counts["folded"] += 1
            print(f"{name:48s} {'folded':8s} {len(r['flipped_creases']):>5} {r['max_strain']:>8.1e} "
                  f"{time.process_time() - c0:>6.1f}", flush=True)
        except FabkitError as err:
            counts["refused"] += 1
            print(f"{name:48s} {'refused':8s} {'':>5} {'':>8} {time.process_time() - c0:>6.1f}  {str(err)[:90]}", flush=True)
    print(f"rigid refusals at {percent:g}%: {counts['folded']} fold compliantly, {counts['refused']} refused")


PATTERNS = {
    "square twist (triangulated)": lambda: _patterns().square_twist().triangulated(),
    "waterbomb 3 x 3": lambda: _patterns().waterbomb(3, 3),
    "waterbomb base (OS)": lambda: _corpus("origami_simulator/waterbombBase.svg"),
    "bird base (OS)": lambda: _corpus("origami_simulator/birdBase.svg"),
    "crane (OS)": lambda: _corpus("origami_simulator/crane.svg"),
    "single square twist (OS)": lambda: _corpus("origami_simulator/singlesquaretwist.svg"),
    "flapping bird (OS)": lambda: _corpus("origami_simulator/flappingBird.svg"),
    "hypar (OS)": lambda: _corpus("origami_simulator/hypar.svg"),
    "Miura-ori rounded to 3 decimals": lambda: _corpus("generated/miura_round3.svg"),
    "waterbomb tessellation, messy drawing": lambda: _corpus("generated/waterbomb_messy.svg"),
}
"""The issue's non-rigid patterns (OS: Origami Simulator's files in tests/data/corpus)."""


def _patterns():
    import fabkit.patterns

    return fabkit.patterns


def _corpus(name: str):
    import warnings
    from pathlib import Path

    from fabkit.io import read_crease_pattern

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_crease_pattern(Path(__file__).resolve().parents[1] / "tests" / "data" / "corpus" / name)


def patterns() -> None:
    """Each pattern at 90% and 100% (20 load steps, paper): folded or the refusal, flipped creases,
    largest strain, the least |z| of a face normal (1 when every face lies flat), CPU time."""
    import numpy as np

    from fabkit.compliant import fold
    from fabkit.errors import FabkitError
    from fabkit.render import face_normals

    print(f"{'pattern':40s} {'%':>4} {'result':8s} {'flips':>5} {'strain':>8} {'min|nz|':>7} {'cpu s':>6}")
    for name, make in PATTERNS.items():
        cp = make()
        for percent in (90.0, 100.0):
            c0 = time.process_time()
            try:
                m = fold(cp, percent)
            except FabkitError as err:
                print(f"{name:40s} {percent:4.0f} refused  {str(err)[:150]}")
                continue
            nz = float(np.abs(face_normals(m.vertices_coords[-1], cp.faces_vertices)[:, 2]).min())
            print(
                f"{name:40s} {percent:4.0f} folded   {len(m.report['flipped_creases']):>5} "
                f"{m.report['max_strain']:>8.1e} {nz:>7.3f} {time.process_time() - c0:>6.1f}",
                flush=True,
            )


def against_rigid() -> None:
    """Miura-ori n x n, compliant (paper, and facets 10 and 100 times stiffer) against the rigid
    solver at 30, 60, 90%: largest vertex gap after the best rigid alignment over the sheet size
    (aim 1e-3)."""
    import numpy as np

    from fabkit.compliant import Stiffness, fold
    from fabkit.patterns import miura
    from fabkit.rigid import fold as rigid_fold

    def gap(a, b):
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
        r = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
        return float(np.linalg.norm((a - ca) @ r - (b - cb), axis=1).max())

    print("Miura-ori against the rigid solver: gap / sheet size at 30, 60, 90% (aim 1e-3)")
    for n in (3, 6, 10):
        cp = miura(n, n)
        size = float(np.ptp(cp.vertices_coords, axis=0).max())
        rigid = rigid_fold(cp, 90.0, frames=3)
        for facet in (1.0, 10.0, 100.0):
            soft = fold(cp, 90.0, frames=3, steps=6, stiffness=Stiffness(facet=facet))
            gaps = [gap(soft.vertices_coords[k], rigid.vertices_coords[k]) / size for k in range(3)]
            worst = max(gaps)
            print(
                f"{n:>3} x {n:<3} facets {facet:>5g} N/rad (x{facet / 0.01:g} crease): "
                + " ".join(f"{g:.1e}" for g in gaps) + f"  ratio to aim {worst / 1e-3:.2f}"
            )


if __name__ == "__main__":
    main()

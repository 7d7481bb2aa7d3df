"""Benchmark: freeform origami (issue 12) -- repair of drawings, and design toward surfaces.

Part 1, repair (the acceptance of ``fabkit freeform --fix``): a 12 x 11 Miura-ori
(``fabkit.patterns.miura``) turned by 17 deg, scaled to 10 units across and rounded to 3
decimals, and the same sheet jittered by 1e-3 of its size. Printed: Kawasaki before and
after (deg, fabkit.checks), the largest vertex move as a multiple of the jitter (half a
unit of the last decimal times sqrt 2 for the rounding; the jitter's length bound for the
jitter), the time of the repair, and the worst rigid closure residual over a fold of the
repaired pattern to 100% (fabkit.rigid.fold, 5 frames); the drawings themselves refuse.

Part 2, design: a generalized Miura-ori (N x N cells, alpha = 70 deg, a = b = 10) fitted
to a sphere cap, a hypar and a hyperboloid (sizes relative to the sheet), ``--steps``
constrained steps. Printed per size and target: runtime, steps, the largest residual
max |G|, |F|, planarity over every step, RMS distance after the first step and at the end, and the largest vertex-to-surface
distance (the vertices' side of the Hausdorff distance), as shares of the sheet's size, Kawasaki
of the developed pattern, its rigid DOF at the designed state (fabkit.rigid.dof; 1
expected), the nullity of the rigid Jacobian in vertex coordinates (7 expected: six
rigid motions and the fold; dense SVD, N <= 8), and the ratio of the design's time to a
rigid fold of the developed pattern from the designed state (its rest state) on to 100%;
the closure residual printed is the worst over that fold and an unfolding back to flat
(every size).

Part 3, examples (fabkit.freeform.examples): a generalized Ron Resch pattern (rows x cols
tucks, the three midpoints of every tuck glued to one point, its top surface attracted to a
sphere of radius 1 x the sheet's size), a waterbomb tessellation attracted to a sphere
and to a cylinder, and crumpled paper (an n x n triangulated square, boundary edge lengths
held, 30 random interior displacements projected onto developability). Printed: time,
steps, the worst residual over every step, RMS distance to the target after the first
step and at the end (share of the size), the largest glue gap (Resch) or perimeter error
(crumpled) and the largest fold angle. ``--figures DIR`` writes each folded result as a PNG
(fabkit.render).

    python benchmarks/freeform.py                        # N = 4 8 16 32
    python benchmarks/freeform.py --sizes 4 8 --steps 10
    python benchmarks/freeform.py --skip-repair --sizes --figures /tmp/ff   # examples only
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def rounded_and_jittered(rows: int = 12, cols: int = 11):
    from fabkit.patterns import miura

    cp = miura(rows=rows, cols=cols)
    xy = cp.vertices_coords
    size = float(np.ptp(xy, axis=0).max())
    th = np.radians(17.0)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    rounded = cp.with_changes(vertices_coords=np.round(xy @ rot.T * (10.0 / size), 3))
    rng = np.random.default_rng(0)
    jittered = cp.with_changes(vertices_coords=xy + rng.uniform(-1, 1, xy.shape) * 1e-3 * size)
    return [("rounded 3 dec", rounded, 0.5e-3 * np.sqrt(2)), ("jitter 1e-3", jittered, 1e-3 * size * np.sqrt(2))]


def part_repair() -> None:
    from fabkit import checks, rigid
    from fabkit.errors import FabkitError
    from fabkit.freeform import repair

    print("repair, 12 x 11 Miura-ori")
    print(f"{'drawing':>14} {'kaw before':>11} {'refuses':>8} {'kaw after':>10} {'max move':>9} {'/jitter':>8} "
          f"{'t repair':>9} {'fold 100%':>10} {'closure':>9}")
    for name, cp, jitter in rounded_and_jittered():
        try:
            rigid.fold(cp, percent=100)
            refuses = "no"
        except FabkitError:
            refuses = "yes"
        t0 = time.perf_counter()
        fixed = repair(cp)
        t_rep = time.perf_counter() - t0
        t0 = time.perf_counter()
        motion = rigid.fold(fixed.pattern, percent=100, frames=5)
        t_fold = time.perf_counter() - t0
        closure = max(float(np.abs(rigid.residual(fixed.pattern, motion.state(i))).max()) for i in range(len(motion)))
        print(f"{name:>14} {checks.kawasaki(cp).worst:>11.3g} {refuses:>8} "
              f"{checks.kawasaki(fixed.pattern, tolerance=1e-12).worst:>10.2g} {fixed.max_move:>9.3g} "
              f"{fixed.max_move / jitter:>8.3f} {t_rep:>8.2f}s {t_fold:>9.2f}s {closure:>9.2g}")


def targets_for(size: float) -> dict[str, str]:
    return {
        "sphere": f"sphere:{1.5 * size:g}",
        "hypar": f"hypar:{1.0 / (3.0 * size):g}",
        "hyperboloid": f"hyperboloid:{size:g},{size:g}",
    }


def _fold_on_and_back(dev, design_seconds: float) -> tuple[float, float]:
    """Fold ``dev`` from its rest state (the design) on to 100% and back to flat: the time
    ratio to the design and the worst closure residual over both motions."""
    from fabkit import rigid

    t0 = time.perf_counter()
    motion = rigid.fold(dev, percent=100, frames=5)
    ratio = (time.perf_counter() - t0) / design_seconds
    back = rigid.fold(dev, percent=100, frames=5, target=np.zeros(dev.num_edges))
    worst = max(float(np.abs(rigid.residual(dev, m.state(i))).max()) for m in (motion, back) for i in range(len(m)))
    return ratio, worst


def part_design(sizes: list[int], steps: int, kinds: list[str]) -> None:
    from fabkit import checks, rigid
    from fabkit.errors import FabkitError
    from fabkit.freeform import System, build_mesh, design, rigidity_nullity
    from fabkit.patterns import miura

    print(f"\ndesign, generalized Miura-ori N x N, alpha 70 deg, {steps} steps")
    print(f"{'N':>3} {'target':>12} {'time':>7} {'steps':>5} {'worst res':>9} {'RMS0/size':>9} {'RMS/size':>9} {'max/size':>9} "
          f"{'kawasaki':>9} {'dof':>4} {'null':>4} {'fold/des':>8} {'fold res':>9}")
    for n in sizes:
        cp = miura(rows=n, cols=n, a=10.0, b=10.0, angle=70.0)
        size = float(np.linalg.norm(np.ptp(cp.vertices_coords, axis=0)))
        for kind, text in targets_for(size).items():
            if kind not in kinds:
                continue
            t0 = time.perf_counter()
            result = design(cp, target=text, steps=steps)
            t = time.perf_counter() - t0
            dev, state = result.pattern, result.state
            dof = rigid.dof(dev, state)
            null = rigidity_nullity(System(build_mesh(dev)), state.vertices_coords) if n <= 8 else -1
            ratio, fold_res, note = float("nan"), float("nan"), result.log.stopped
            if n <= 32:
                try:
                    ratio, fold_res = _fold_on_and_back(dev, t)
                except FabkitError as err:
                    note = f"rigid fold refused: {err}"
            rms0 = np.sqrt(2 * result.log.energies[0] / cp.num_vertices) if result.log.energies else float("nan")
            print(f"{n:>3} {kind:>12} {t:>6.2f}s {len(result.log.residuals):>5} {result.worst_step_residual:>9.2g} "
                  f"{rms0 / size:>9.3g} "
                  f"{result.rms_distance / size:>9.3g} {result.max_distance / size:>9.3g} "
                  f"{checks.kawasaki(dev, tolerance=1e-12).worst:>9.2g} {dof:>4} {null if null >= 0 else '-':>4} "
                  f"{ratio:>8.3g} {fold_res:>9.2g}" + (f"  [{note}]" if note else ""))


def part_examples(steps: int, figures: str | None) -> None:
    from pathlib import Path

    from fabkit import render
    from fabkit.freeform.constraints import fold_angles
    from fabkit.freeform.examples import crumpled, grid_sheet, resch_design, resch_tucks, waterbomb_design
    from fabkit.patterns import resch, waterbomb

    print(f"\nexamples, {steps} steps (crumpled: 30)")
    print(f"{'example':>24} {'V':>5} {'time':>7} {'steps':>5} {'worst res':>9} {'RMS0/size':>9} {'RMS/size':>9} "
          f"{'gap/perim':>9} {'max |rho|':>9}")
    cases = []
    for n in (2, 3, 4):
        cases.append((f"resch {n}x{n} sphere:1", lambda n=n: resch_design(resch(rows=n, cols=n), target="sphere:1", steps=steps), "resch", n))
    for n in (2, 4, 6):
        cases.append((f"waterbomb {n}x{n} sphere:1", lambda n=n: waterbomb_design(waterbomb(rows=n, cols=n), target="sphere:1", steps=steps), "wb", n))
        cases.append((f"waterbomb {n}x{n} cyl:0.5", lambda n=n: waterbomb_design(waterbomb(rows=n, cols=n), target="cylinder:0.5", steps=steps), "wb", n))
    for n in (5, 10, 20):
        cases.append((f"crumpled {n}x{n}", lambda n=n: crumpled(grid_sheet(n), steps=30, seed=0), "crumple", n))
    for name, make, kind, n in cases:
        t0 = time.perf_counter()
        e = make()
        t = time.perf_counter() - t0
        X, size = e.X, e.mesh.size
        if kind == "resch":
            tucks = resch_tucks(e.mesh.pattern)
            extra = float(np.abs(X[tucks] - X[tucks[:, :1]]).max())
        elif kind == "crumple":
            ev = e.mesh.pattern.edges_vertices[e.mesh.pattern.boundary_edges]
            extra = abs(float(np.linalg.norm(X[ev[:, 1]] - X[ev[:, 0]], axis=1).sum()) - float(e.mesh.pattern.edges_length[e.mesh.pattern.boundary_edges].sum()))
        else:
            extra = float("nan")
        rho, _ = fold_angles(X, e.mesh.crease_quads)
        k = max(len(e.distances), 1)
        rms0 = np.sqrt(2 * e.log.energies[0] / k) / size if e.log.energies else float("nan")
        rms = e.rms_distance / size if len(e.distances) else float("nan")
        print(f"{name:>24} {len(X):>5} {t:>6.2f}s {len(e.log.residuals):>5} {e.worst_step_residual:>9.2g} {rms0:>9.3g} "
              f"{rms:>9.3g} {extra:>9.2g} {np.degrees(np.abs(rho).max()):>8.1f}d" + (f"  [{e.log.stopped}]" if e.log.stopped else ""))
        if figures:
            Path(figures).mkdir(parents=True, exist_ok=True)
            out = Path(figures) / (name.split(" ")[0] + f"_{n}" + ("_cyl" if "cyl" in name else "") + ".png")
            render.render_folded(e.state, out, title=name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[4, 8, 16, 32])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--targets", nargs="+", default=["sphere", "hypar", "hyperboloid"])
    parser.add_argument("--skip-repair", action="store_true")
    parser.add_argument("--skip-examples", action="store_true")
    parser.add_argument("--figures", default=None, help="directory for PNGs of the examples")
    args = parser.parse_args()
    if not args.skip_repair:
        part_repair()
    if args.sizes:
        part_design(args.sizes, args.steps, args.targets)
    if not args.skip_examples:
        part_examples(args.steps, args.figures)


if __name__ == "__main__":
    main()

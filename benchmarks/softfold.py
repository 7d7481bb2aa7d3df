"""Benchmark: soft folding at the sizes of the paper's Table 1, and growth to 100,000 vertices.

Part 1 rebuilds a fold map like each row of Table 1 (Zhu, Igarashi, Mitani,
*Soft Folding*, 2013; timings on a 2.8 GHz laptop) at about the same number
of vertices, and prints our pre-processing (meshing, node graph, the
factorizations, hint supports), fold-field and global-folding times beside
the paper's, with the ratios (paper / ours: above 1 is faster). Each time is
the median of several runs. Then the time of a re-solve after a magnitude
change (fold field and global folding, warm-started frames), and the
re-solves of a :class:`~fabkit.softfold.SoftFoldSession` (a slider): one
fold's magnitude, every fold's, one fold's sharpness (best of several, wall
and process CPU time; aim: under 16 ms, one 60 Hz frame).

Part 2 grows a water-bomb sheet with soft and sharp folds from 2,000 to
100,000 vertices and fits the growth exponent of each stage (least squares
of log t against log V; 1 is linear).

    python benchmarks/softfold.py            # both parts
    python benchmarks/softfold.py --quick    # part 1 and part 2 up to 25,000 vertices
    python benchmarks/softfold.py --table    # part 1 only
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from fabkit.softfold import FoldHint, FoldMap, SoftFolder, SoftFoldSession

# figure: (#V, #F, #CV, pre-processing ms, fold field ms, global folding ms)
TABLE_1 = {
    "9 top left": (487, 908, 56, 70.0, 1.0, 74.0),
    "9 bottom right": (407, 749, 79, 61.0, 3.0, 65.0),
    "10 left": (1187, 2252, 207, 140.0, 0.2, 161.0),
    "10 right": (1187, 2252, 207, 140.0, 1.0, 163.0),
    "11 top right": (970, 1842, 171, 134.0, 0.1, 167.0),
    "11 bottom right": (970, 1842, 171, 187.0, 7.0, 274.0),
    "11 left": (1960, 3834, 672, 322.0, 0.4, 496.0),
}
AIM = 10.0
RESOLVE_AIM = 0.016  # s: one frame of a 60 Hz slider


def rect(w: float, h: float) -> np.ndarray:
    return np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)


def waterbomb(rows: int, cols: int, size: float, sharpness: float, h: float) -> FoldMap:
    """Water-bomb tessellation: diagonals mountain, midlines valley, rows offset by half a unit."""
    w, H = cols * size, rows * size
    folds = []
    for r in range(rows):
        y0, shift = r * size, (0.5 * size if r % 2 else 0.0)
        for c in range(-1, cols + 1):
            x0 = c * size + shift
            for (xa, ya), (xb, yb) in (((x0, y0), (x0 + size, y0 + size)), ((x0, y0 + size), (x0 + size, y0))):
                lo = max(0.0, min((0 - xa) / (xb - xa), (w - xa) / (xb - xa)))
                hi = min(1.0, max((0 - xa) / (xb - xa), (w - xa) / (xb - xa)))
                if hi - lo > 1e-9:
                    pa = (xa + lo * (xb - xa), ya + lo * (yb - ya))
                    pb = (xa + hi * (xb - xa), ya + hi * (yb - ya))
                    folds.append(FoldHint([pa, pb], math.radians(-60), sharpness))
        folds.append(FoldHint([[0, y0 + 0.5 * size], [w, y0 + 0.5 * size]], math.radians(80), sharpness))
    return FoldMap(rect(w, H), folds=tuple(folds), max_width=0.25 * size, resolution=h)


def table_map(name: str, h: float) -> FoldMap:
    """A fold map in the spirit of a Table 1 figure, at edge length h (mm)."""
    if name == "9 top left":  # straight folds of growing magnitude
        folds = tuple(FoldHint([[x, 0], [x, 100]], math.radians(m), 1.0) for x, m in ((50, 60), (100, -90), (150, 120)))
        return FoldMap(rect(200, 100), folds=folds, max_width=20, resolution=h)
    if name == "9 bottom right":  # soft curved folds (Huffman)
        t = np.linspace(0, 1, 40)
        folds = tuple(
            FoldHint(np.column_stack([x0 + 25 * np.sin(np.pi * t), 100 * t]), math.radians(m), 0.4)
            for x0, m in ((40, -90), (100, 90))
        )
        return FoldMap(rect(170, 100), folds=folds, max_width=20, resolution=h)
    if name in ("10 left", "10 right"):  # intersecting soft hints
        s = 0.2 if name == "10 left" else 0.6
        lines = [([0, 0], [150, 150]), ([0, 150], [150, 0]), ([75, 0], [75, 150]), ([0, 75], [150, 75])]
        folds = tuple(FoldHint([a, b], math.radians(70 if k < 2 else -50), s) for k, (a, b) in enumerate(lines))
        return FoldMap(rect(150, 150), folds=folds, max_width=25, resolution=h)
    if name == "11 top right":
        return waterbomb(3, 3, 40.0, 1.0, h)
    if name == "11 bottom right":
        return waterbomb(3, 3, 40.0, 0.6, h)
    if name == "11 left":
        return waterbomb(6, 6, 30.0, 1.0, h)
    raise KeyError(name)


def tuned(make, target: int) -> tuple[FoldMap, SoftFolder]:
    """The map at the edge length that gives about ``target`` vertices (two secant steps on V ~ 1/h^2)."""
    fm = make(None)
    h = math.sqrt(2 * fm.area / (math.sqrt(3) * target))
    for _ in range(3):
        folder = SoftFolder(make(h))
        v = folder.mesh.num_vertices
        if abs(v - target) <= 0.03 * target:
            break
        h *= math.sqrt(v / target)
    return make(h), folder


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cpu_total(fm: FoldMap, repeat: int) -> float:
    """Best process CPU seconds of a cold pre-processing + fold field + global folding (direct)."""
    from fabkit.softfold.globalfold import fold_globally

    def once() -> None:
        folder = SoftFolder(fm)
        alpha, theta = folder.node_field([f.magnitude for f in fm.folds], [f.sharpness for f in fm.folds])
        fold_globally(folder.graph, alpha, theta, frame_solver="direct")

    return best_time(lambda k: once(), repeat)[1]


def part1(repeat: int) -> None:
    print("Part 1: the sizes of Table 1 (times in ms, median wall; ratio = paper / ours; total x CPU: the paper's")
    print("total over our best process CPU time of pre + field + global, robust to the load of a shared machine)")
    head = (f"{'figure':16s} {'#V':>11s} {'#CV':>9s} | {'pre-processing':>20s} | {'fold field':>18s} | "
            f"{'global folding':>20s} | {'re-solve':>8s} {'total x':>7s} {'CPU x':>6s}")
    print(head)
    print("-" * len(head))
    worst = worst_cpu = math.inf
    for name, (pv, pf, pcv, ppre, pfield, pglob) in TABLE_1.items():
        fm, folder = tuned(lambda h, n=name: table_map(n, 1.0 if h is None else h), pv)
        pre = median_time(lambda: SoftFolder(fm), repeat)
        folder = SoftFolder(fm)
        mags = np.array([f.magnitude for f in fm.folds])
        sharp = [f.sharpness for f in fm.folds]
        folder.node_field(mags, sharp)
        field = median_time(lambda: folder.node_field(mags, sharp), repeat)
        from fabkit.softfold.globalfold import fold_globally

        alpha, theta = folder.node_field(mags, sharp)
        glob = median_time(lambda: fold_globally(folder.graph, alpha, theta, frame_solver="direct"), repeat)
        folder.fold()
        step = np.radians(5.0)
        resolve = median_time(lambda: folder.fold(magnitudes=mags + step * np.sign(mags)), repeat)
        v, cv = folder.mesh.num_vertices, len(folder.mesh.constraint_vertices)
        total = (ppre + pfield + pglob) / (1e3 * (pre + field + glob))
        by_cpu = (ppre + pfield + pglob) / (1e3 * cpu_total(fm, repeat))
        worst = min(worst, total)
        worst_cpu = min(worst_cpu, by_cpu)
        print(
            f"{name:16s} {v:5d} ({pv:4d}) {cv:4d}({pcv:3d}) | {1e3 * pre:6.1f} ({ppre:4.0f}) x{ppre / (1e3 * pre):5.1f} | "
            f"{1e3 * field:5.2f} ({pfield:3.1f}) x{pfield / (1e3 * field):5.2f} | "
            f"{1e3 * glob:6.1f} ({pglob:4.0f}) x{pglob / (1e3 * glob):5.1f} | {1e3 * resolve:8.1f} x{total:6.1f} "
            f"x{by_cpu:5.1f}"
        )
    print(f"worst total ratio (pre + field + global): x{worst:.1f} wall, x{worst_cpu:.1f} CPU (aim: x{AIM:g})")
    session_table(repeat)


def best_time(fn, repeat: int) -> tuple[float, float]:
    """Best wall and process CPU seconds of ``fn(k)`` over ``repeat`` calls (k = 0, 1, ...)."""
    best = (math.inf, math.inf)
    for k in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(k)
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best


def session_table(repeat: int) -> None:
    """Slider re-solves of a SoftFoldSession at the sizes of Table 1 (ms: wall / CPU; aim 16 ms)."""
    print()
    print("SoftFoldSession re-solves (ms, best of runs: wall / process CPU; aim: under 16 ms). First move: the")
    print("first change of a fold (its nodes' columns of the Woodbury update); one magnitude: the moves after it")
    head = (f"{'figure':16s} {'#V':>5s} | {'first move':>15s} {'one magnitude':>15s} {'every magnitude':>17s} "
            f"{'one sharpness':>15s} | {'first state':>11s}")
    print(head)
    print("-" * len(head))
    worst = worst_cpu = 0.0
    for name, (pv, *_rest) in TABLE_1.items():
        fm, folder = tuned(lambda h, n=name: table_map(n, 1.0 if h is None else h), pv)
        t0 = time.perf_counter()
        session = SoftFoldSession(folder)
        first = time.perf_counter() - t0
        mags = np.array([f.magnitude for f in fm.folds])
        sharp = np.array([f.sharpness for f in fm.folds])
        k0 = int(np.argmax(np.abs(mags)))
        grab = best_time(lambda k: session.set_magnitude(k0, mags[k0] + math.radians(0.5)), 1)  # its columns
        one = best_time(lambda k: session.set_magnitude(k0, mags[k0] + math.radians(1 + k)), 2 * repeat)
        every = best_time(lambda k: session.set_magnitudes(mags + math.radians(1 + k) * np.sign(mags)), 2 * repeat)
        session.set_magnitudes(mags)
        soft = [0.5 + 0.1 * (k % 2) for k in range(2)]
        session.set_sharpness(k0, soft[0]), session.set_sharpness(k0, soft[1])  # supports of these values: once
        sharpen = best_time(lambda k: session.set_sharpness(k0, soft[k % 2]), 2 * repeat)
        session.set_sharpness(k0, sharp[k0])
        worst = max(worst, one[0])
        worst_cpu = max(worst_cpu, one[1])
        cell = lambda t: f"{1e3 * t[0]:6.1f} / {1e3 * t[1]:5.1f}"  # noqa: E731
        print(f"{name:16s} {session.folder.mesh.num_vertices:5d} | {cell(grab):>15s} {cell(one):>15s} {cell(every):>17s} "
              f"{cell(sharpen):>15s} | {1e3 * first:11.1f}")
    print(f"slowest one-magnitude re-solve: {1e3 * worst:.1f} ms wall, {1e3 * worst_cpu:.1f} ms CPU "
          f"(aim: {1e3 * RESOLVE_AIM:g} ms; ratios x{RESOLVE_AIM / worst:.2f}, x{RESOLVE_AIM / worst_cpu:.2f})")


FRAME_METHODS = {0: "tree", 1: "cg", 2: "refined", 3: "direct", 4: "multilevel"}


def frame_column(result) -> str:
    """The frame solve of a fold: method and conjugate-gradient iterations."""
    method = FRAME_METHODS.get(result.stats["frame_method"], "?")
    its = result.stats["cg_iterations"]
    return f"{method} {its}" if method not in ("tree", "direct") else method


def part2(sizes: list[int]) -> None:
    print()
    print("Part 2: growth (water-bomb 6 x 6, soft folds s = 0.6; ms; frames: method and CG iterations)")
    head = (
        f"{'#V':>7s} {'nodes':>7s} | {'pre':>9s} {'field':>8s} {'global':>9s} {'re-solve':>9s} | "
        f"{'frames':>13s} {'re-solve':>13s}"
    )
    print(head)
    print("-" * len(head))
    rows = []
    for target in sizes:
        fm, _ = tuned(lambda h: waterbomb(6, 6, 30.0, 0.6, 1.0 if h is None else h), target) if target <= 10000 else (
            waterbomb(6, 6, 30.0, 0.6, math.sqrt(2 * 180.0 * 180.0 / (math.sqrt(3) * target))), None
        )
        t0 = time.perf_counter()
        folder = SoftFolder(fm)
        pre = time.perf_counter() - t0
        first = folder.fold()
        mags = np.array([f.magnitude for f in fm.folds])
        t0 = time.perf_counter()
        again = folder.fold(magnitudes=mags + np.radians(5.0) * np.sign(mags))
        resolve = time.perf_counter() - t0
        v = folder.mesh.num_vertices
        rows.append((v, pre, first.timings["fold_field"], first.timings["global_folding"], resolve))
        print(
            f"{v:7d} {folder.graph.num_nodes:7d} | {1e3 * pre:9.1f} {1e3 * first.timings['fold_field']:8.1f} "
            f"{1e3 * first.timings['global_folding']:9.1f} {1e3 * resolve:9.1f} | "
            f"{frame_column(first):>13s} {frame_column(again):>13s}"
        )
    if len(rows) >= 2:
        data = np.array(rows)
        logv = np.log(data[:, 0])
        names = ["pre-processing", "fold field", "global folding", "re-solve"]
        slopes = [np.polyfit(logv, np.log(data[:, k + 1]), 1)[0] for k in range(4)]
        print("growth exponents (t ~ V^k): " + ", ".join(f"{n} {s:.2f}" for n, s in zip(names, slopes)))
        large = data[:, 0] >= 9000
        if large.sum() >= 2:
            slope = np.polyfit(logv[large], np.log(data[large, 3]), 1)[0]
            print(f"global folding from 10,000 vertices: exponent {slope:.2f} (aim: 1.1 at most)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, growth up to 25,000 vertices")
    parser.add_argument("--table", action="store_true", help="part 1 (Table 1 and the session re-solves) only")
    args = parser.parse_args()
    part1(repeat=3 if args.quick else 5)
    if args.table:
        return
    part2([2000, 5000, 10000, 25000] if args.quick else [2000, 5000, 10000, 25000, 50000, 100000])


if __name__ == "__main__":
    main()

"""Benchmark: rigid folding of square Miura-ori sheets from flat, every crease free.

Each size folds from the flat sheet to 90% in 50 frames (every crease driven toward
its target, none prescribed) in a fresh subprocess, so that its peak resident memory
is its own. Printed per size: wall and CPU time, peak RSS, accepted steps, Newton
iterations per step, time per Newton iteration, the time of one sparse factorisation of
the same Gram system (the backend in use: CHOLMOD where scikit-sparse imports, else
QDLDL, else SuperLU) and their ratio, and the worst relative edge-length error of the final state.
Then the growth exponent of time in the number of creases (least-squares fit of log t
against log n) and the figures of issue 16, each beside its aim:

* the whole ``fabkit fold`` command on a 40 x 40 Miura-ori, 50 frames (subprocess:
  start-up, reading, folding, writing; bytecode cached as installed): aim < 1.0 s (2.3 s
  when the issue was written);
* in-process 40 x 40: aim < 0.5 s, below the peer's 0.78 s on its easier problem
  (osbo/rigid-origami, Numba + LSMR, every zigzag crease prescribed, one thread);
* 150 x 150: aim < 5 s (about 20 s when the issue was written);
* Newton iteration / one factorisation: aim <= 1.2 on average; the iteration's time taken two
  ways: the whole fold's CPU over its iterations (frames' positions, tangents, bookkeeping
  included), and the CPU inside the correctors only (factorisations, assembly, solves,
  residuals: what a Newton step is);
* start-up of the command line (benchmarks/cli_import.py): aim < 0.25 s.

The machine is shared: every time is the best of 3 (150 x 150: of 1; the whole command: of 5), wall and CPU.

    python benchmarks/rigid.py                 # 10, 40, 70, 150
    python benchmarks/rigid.py --sizes 10 40   # a subset
    python benchmarks/rigid.py --backend qdldl   # or cholmod, superlu
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REFERENCE = {  # seconds: (every zigzag crease prescribed, one driver crease)
    40: (0.43, 5.3),
    70: (2.5, 24.6),
}
AIM = {40: 0.5, 70: 5.0, 150: 5.0}  # in-process, seconds (issue 16: 40 x 40 < 0.5 s, 150 x 150 < 5 s)
ISSUE = {40: 1.5, 150: 20.0}  # in-process seconds when issue 16 was written
PEER_40 = 0.78  # the peer on 40 x 40, zigzags prescribed, one thread (issue 16)
COMMAND_AIM, COMMAND_ISSUE = 1.0, 2.3  # the whole `fabkit fold` command, 40 x 40, 50 frames
RATIO_AIM = 1.2  # Newton iteration / one factorisation
PERCENT, FRAMES = 90.0, 50


def run_one(size: int, backend: str, repeats: int) -> dict:
    """Fold one size in this process (best of ``repeats``) and return its figures."""
    import resource

    import numpy as np

    from fabkit.patterns import miura
    from fabkit.rigid import fold, isometry_errors, linkage, solve
    from fabkit.rigid.solve import GramSolver

    solve.BACKEND = backend
    cp = miura(size, size, a=20.0, b=20.0, angle=60.0)
    t0 = time.perf_counter()
    lk = linkage(cp)
    t_setup = time.perf_counter() - t0
    wall = cpu = np.inf
    for _ in range(repeats):
        stats: dict = {}
        t0, c0 = time.perf_counter(), time.process_time()
        motion = fold(cp, PERCENT, FRAMES, stats=stats)
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    err = isometry_errors(motion.final)
    # one factorisation of the same system, at the final state (best of 3)
    x = lk.to_variables(motion.final.edges_foldAngle)
    _, jac = lk.evaluate(x, True)
    t_fact = min(_timed(lambda: GramSolver(jac)) for _ in range(3))
    solve.BACKEND = "superlu"  # the issue's yardstick: one SuperLU factorisation
    t_superlu = min(_timed(lambda: GramSolver(jac)) for _ in range(3))
    solve.BACKEND = backend
    crease = np.isin(cp.edges_assignment, ["M", "V"])
    signs = bool(np.all(np.sign(motion.final.edges_foldAngle[crease]) == np.sign(cp.edges_foldAngle[crease])))
    iters = stats["newton_iterations"]
    return {
        "size": size,
        "creases": int(crease.sum()),
        "backend": solve.backend(),
        "setup_s": t_setup,
        "wall_s": wall,
        "cpu_s": cpu,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "steps": stats["steps"],
        "rejected": stats["rejected"],
        "newton_per_step": iters / max(stats["steps"], 1),
        "factorizations": stats["factorizations"],
        "s_per_newton": cpu / max(iters, 1),
        "s_per_newton_step": stats.get("newton_seconds", float("nan")) / max(iters, 1),
        "s_factorization": t_fact,
        "s_factorization_superlu": t_superlu,
        "edge_error": max(err["edge"], err["diagonal"]),
        "miura_mode": signs,
    }


def _timed(fn) -> float:
    """CPU seconds of ``fn()`` (the machine is shared: CPU, not wall)."""
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def whole_command(size: int, backend: str, repeats: int = 5) -> dict:
    """Best wall and CPU seconds of ``fabkit fold`` (a subprocess) on a size x size Miura-ori, 50 frames."""
    import os
    import resource
    import tempfile
    from pathlib import Path

    # bytecode cached, as an installed fabkit runs (this machine's shells set PYTHONDONTWRITEBYTECODE=1,
    # which compiles fabkit from source at every start: ~0.15 s more); one untimed run writes the caches
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["FABKIT_RIGID_BACKEND"] = backend
    with tempfile.TemporaryDirectory() as tmp:
        pattern, out = Path(tmp) / "miura.fold", Path(tmp) / "folded.fold"
        fabkit = [sys.executable, "-m", "fabkit"]
        subprocess.run(
            fabkit + ["pattern", "miura", "--rows", str(size), "--cols", str(size), "--a", "20", "--b", "20",
                      "--angle", "60", "-o", str(pattern)],
            check=True, capture_output=True,
        )
        command = fabkit + ["fold", str(pattern), "--percent", str(PERCENT), "--frames", str(FRAMES), "-o", str(out)]
        subprocess.run(command, check=True, capture_output=True, env=env)
        wall = cpu = float("inf")
        for _ in range(repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall = min(wall, time.perf_counter() - t0)
            cpu = min(cpu, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        size_mb = out.stat().st_size / 1e6
    return {"wall_s": wall, "cpu_s": cpu, "file_mb": size_mb}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 40, 70, 150])
    parser.add_argument("--backend", choices=["auto", "cholmod", "qdldl", "superlu"], default="auto")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # child process mode
    args = parser.parse_args(argv)
    if args.one is not None:
        print(json.dumps(run_one(args.one, args.backend, 3 if args.one <= 70 else 1)))
        return 0
    rows = []
    for size in args.sizes:
        out = subprocess.run(
            [sys.executable, __file__, "--one", str(size), "--backend", args.backend],
            capture_output=True, text=True, check=False,
        )
        if out.returncode != 0:
            print(f"{size}x{size}: failed\n{out.stderr}", file=sys.stderr)
            return 1
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        _print_row(rows[-1], header=len(rows) == 1)
    if len(rows) >= 2:
        import numpy as np

        n = np.log([r["creases"] for r in rows])
        t = np.log([r["cpu_s"] for r in rows])
        slope = float(np.polyfit(n, t, 1)[0])
        print(f"\nCPU time ~ creases^{slope:.2f} (least-squares fit over {len(rows)} sizes)")
    print(f"\nbackend: {rows[0]['backend']} (scikit-sparse CHOLMOD where it imports, else QDLDL, else SuperLU)")
    print("issue 16 (each: ours, aim, ratio to the aim):")
    by_size = {r["size"]: r for r in rows}
    if 40 in by_size:
        cmd = whole_command(40, args.backend)
        print(
            f"  whole `fabkit fold` 40x40, 50 frames: wall {cmd['wall_s']:.2f} s, cpu {cmd['cpu_s']:.2f} s "
            f"({cmd['file_mb']:.1f} MB) | aim < {COMMAND_AIM:g} s: ratio {cmd['wall_s'] / COMMAND_AIM:.2f} wall, "
            f"{cmd['cpu_s'] / COMMAND_AIM:.2f} cpu | issue's {COMMAND_ISSUE:g} s"
        )
    for size in (40, 150):
        if size in by_size:
            r = by_size[size]
            peer = f" | peer {PEER_40:g} s (zigzags prescribed): ratio {r['cpu_s'] / PEER_40:.2f}" if size == 40 else ""
            print(
                f"  in-process {size}x{size}: wall {r['wall_s']:.2f} s, cpu {r['cpu_s']:.2f} s | aim < {AIM[size]:g} s: "
                f"ratio {r['wall_s'] / AIM[size]:.2f} wall, {r['cpu_s'] / AIM[size]:.2f} cpu | "
                f"issue's {ISSUE[size]:g} s{peer}"
            )
    for per, what in (("s_per_newton", "whole fold CPU / iterations"),
                      ("s_per_newton_step", "CPU in the correctors / iterations")):
        for key, name in (("s_factorization", f"one {rows[0]['backend']} factorisation"),
                          ("s_factorization_superlu", "one SuperLU factorisation")):
            ratios = [r[per] / r[key] for r in rows if r["size"] >= 40]
            if ratios:
                mean = sum(ratios) / len(ratios)
                print(
                    f"  Newton iteration ({what}) / {name} (sizes >= 40, mean): {mean:.2f} | "
                    f"aim <= {RATIO_AIM:g}: {'met' if mean <= RATIO_AIM else 'missed'} "
                    f"(per size: {', '.join(f'{x:.2f}' for x in ratios)})"
                )
    cli = subprocess.run(
        [sys.executable, str(Path(__file__).with_name("cli_import.py"))], capture_output=True, text=True, check=False
    )
    for line in cli.stdout.splitlines():
        if line.startswith(("fabkit --help", "fabkit fold")):
            print("  start-up: " + line)
    print("\nreference peer (osbo/rigid-origami, Numba + LSMR, this machine):")
    for r in rows:
        if r["size"] in REFERENCE:
            pres, one = REFERENCE[r["size"]]
            print(
                f"  {r['size']}x{r['size']}: ours {r['wall_s']:.2f} s wall, {r['cpu_s']:.2f} s cpu from flat, all "
                f"creases free | peer {pres:.2f} s prescribed (ratio {r['cpu_s'] / pres:.2f}), "
                f"{one:.1f} s one driver (ratio {r['cpu_s'] / one:.2f})"
            )
    bad = [r for r in rows if r["edge_error"] > 1e-10 or not r["miura_mode"]]
    if bad:
        print(f"\nFAILED accuracy or mode on sizes {[r['size'] for r in bad]}", file=sys.stderr)
        return 1
    return 0


def _print_row(r: dict, header: bool) -> None:
    if header:
        print(
            f"{'size':>8} {'creases':>8} {'wall s':>7} {'cpu s':>7} {'peak MB':>8} {'steps':>6} {'newton/step':>11} "
            f"{'ms/newton':>10} {'ms/factor':>10} {'ratio':>6} {'factors':>8} {'edge err':>9} {'mode':>5}"
        )
    print(
        f"{r['size']:>4}x{r['size']:<3} {r['creases']:>8} {r['wall_s']:>7.2f} {r['cpu_s']:>7.2f} {r['peak_rss_mb']:>8.0f} "
        f"{r['steps']:>6} {r['newton_per_step']:>11.2f} {1e3 * r['s_per_newton']:>10.2f} "
        f"{1e3 * r['s_factorization']:>10.2f} {r['s_per_newton'] / r['s_factorization']:>6.2f} "
        f"{r['factorizations']:>8} {r['edge_error']:>9.1e} {'ok' if r['miura_mode'] else 'WRONG':>5}",
        flush=True,
    )


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: start-up of the command line, and what it imports.

Measured in fresh subprocesses (best of 5; wall and the child's CPU time):

* ``python -X importtime -m fabkit --help``: the sum of the top-level imports'
  cumulative times, and the whole process;
* ``fabkit fold`` of a 2 x 2 Miura-ori (the command's own imports, where the fold
  itself is negligible): the same figures, and the heaviest imports;
* ``python -c pass`` for reference (the interpreter alone).

The children run with bytecode caching, as an installed fabkit runs (pip compiles it):
``PYTHONDONTWRITEBYTECODE`` is dropped from their environment and a first run, not timed,
writes the caches. Where that variable is set (this machine's shells), every run compiles
fabkit's own modules from source: about 0.15 s more (printed as "uncached").

Each figure beside its aim (issue 16: under 0.25 s) and the ratio. Heavy modules that
``import fabkit.cli`` must not load (numpy, scipy, matplotlib, shapely, rich, a CAD
kernel) are listed if it does.

    python benchmarks/cli_import.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

AIM_S = 0.25
ISSUE_S = 0.4  # import time of `fabkit fold` when issue 16 was written
HEAVY = ("numpy", "scipy", "matplotlib", "shapely", "rich", "build123d", "OCP", "cadquery", "manifold3d", "ezdxf")


CACHED_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def run(args: list[str], importtime: bool = False, cached: bool = True) -> tuple[float, float, str]:
    """Wall seconds, child CPU seconds and stderr of one run of ``python args`` (with bytecode
    caching unless not ``cached``)."""
    cmd = [sys.executable] + (["-X", "importtime"] if importtime else []) + args
    env = {**(CACHED_ENV if cached else {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}), "COLUMNS": "80"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({out.returncode}):\n{out.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out.stderr


def import_table(stderr: str) -> list[tuple[str, float]]:
    """(module, cumulative seconds) of the top-level imports in ``-X importtime`` output."""
    rows = []
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|", 2)
        if not cumulative.strip().isdigit():
            continue  # the header
        if name.startswith(" ") and not name.startswith("  "):  # one space: imported by the script itself
            rows.append((name.strip(), int(cumulative) * 1e-6))
    return rows


def best_of(args: list[str], n: int = 5, cached: bool = True) -> dict:
    """Best of ``n``: import sum (with -X importtime), wall and CPU (without), heaviest imports."""
    imports, walls, cpus, table = [], [], [], []
    run(args, cached=cached)  # writes the bytecode caches
    for _ in range(n):
        _, _, err = run(args, importtime=True, cached=cached)
        rows = import_table(err)
        total = sum(t for _, t in rows)
        if not imports or total < min(imports):
            table = rows
        imports.append(total)
        wall, cpu, _ = run(args, cached=cached)
        walls.append(wall)
        cpus.append(cpu)
    return {"imports": min(imports), "wall": min(walls), "cpu": min(cpus), "table": table}


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        pattern, out = Path(tmp) / "m.fold", Path(tmp) / "out.fold"
        run(["-m", "fabkit", "pattern", "miura", "--rows", "2", "--cols", "2", "-o", str(pattern)])
        bare = best_of(["-c", "pass"])
        help_ = best_of(["-m", "fabkit", "--help"])
        fold_args = ["-m", "fabkit", "fold", str(pattern), "--percent", "50", "-o", str(out)]
        fold = best_of(fold_args)
        uncached = best_of(fold_args, cached=False)
    probe = "import sys, fabkit.cli; print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.split()
    heavy = [m for m in HEAVY if m in loaded]

    print(f"interpreter alone (python -c pass): wall {bare['wall']:.3f} s, cpu {bare['cpu']:.3f} s")
    for name, r in (("fabkit --help", help_), ("fabkit fold (2 x 2 Miura)", fold)):
        print(
            f"{name}: imports {r['imports']:.3f} s (aim < {AIM_S:g} s, ratio {r['imports'] / AIM_S:.2f}; "
            f"{'met' if r['imports'] < AIM_S else 'missed'}), process wall {r['wall']:.3f} s, cpu {r['cpu']:.3f} s"
        )
        top = sorted(r["table"], key=lambda row: -row[1])[:6]
        print("    heaviest: " + ", ".join(f"{m} {t * 1e3:.0f} ms" for m, t in top))
    print(
        f"fabkit fold uncached (PYTHONDONTWRITEBYTECODE=1: fabkit compiled from source each run): "
        f"imports {uncached['imports']:.3f} s, process wall {uncached['wall']:.3f} s, cpu {uncached['cpu']:.3f} s"
    )
    print(f"issue 16's figure for the fold command's imports: {ISSUE_S:g} s (ratio {fold['imports'] / ISSUE_S:.2f})")
    print(f"import fabkit.cli loads: {', '.join(heavy) if heavy else 'none of ' + ', '.join(HEAVY)}")
    return 1 if heavy else 0


if __name__ == "__main__":
    sys.exit(main())

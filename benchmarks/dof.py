"""Benchmark: rigid DOF (``n - rank C``) of Miura-ori states beyond the dense SVD.

For each size: the DOF at the state folded to 50% (a one-DOF mechanism, so 1)
and at the flat sheet (first-order DOF ``E_in - 2 V_in``), both counted by the
block subspace iteration (``fabkit.rigid.analysis.sparse_nullity``), beside the
closed form, with the time. Reference: the shift-invert Lanczos it replaced,
measured on this machine: 20 s for the folded 150 x 150 (14 s of it for the top
eigenvalue); the flat 150 x 150 (298 zero modes) did not finish in 10 minutes.

    python benchmarks/dof.py               # 40, 70, 150
    python benchmarks/dof.py --sizes 40
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fabkit.patterns import miura  # noqa: E402
from fabkit.rigid import dof, fold  # noqa: E402
from fabkit.rigid.analysis import SPARSE_FROM  # noqa: E402

REFERENCE_FOLDED_150 = 20.0  # s, Lanczos


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 70, 150])
    args = parser.parse_args(argv)
    wrong = []
    print(f"{'size':>8} {'columns':>8} {'state':>7} {'DOF':>5} {'closed form':>11} {'time':>8}")
    for size in args.sizes:
        cp = miura(size, size, a=20, b=20, angle=60)
        folded = fold(cp, 50).final
        e_in, v_in = len(cp.interior_edges), len(cp.interior_vertices)
        for name, state, want in (("folded", folded, 1), ("flat", np.zeros(cp.num_edges), e_in - 2 * v_in)):
            start = time.perf_counter()
            got = dof(cp, state)
            elapsed = time.perf_counter() - start
            method = "" if min(e_in, 3 * v_in) >= SPARSE_FROM else " (dense SVD)"
            print(f"{size:>4}x{size:<3} {e_in:>8} {name:>7} {got:>5} {want:>11} {elapsed:>7.2f}s{method}")
            if got != want:
                wrong.append((size, name, got, want))
            if size == 150 and name == "folded":
                print(f"{'':>8} Lanczos took {REFERENCE_FOLDED_150:.0f} s here: ratio {elapsed / REFERENCE_FOLDED_150:.3f}")
    if wrong:
        print(f"WRONG counts: {wrong}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

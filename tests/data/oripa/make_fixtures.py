"""Write the perturbed generated ORIPA fixtures of this folder (run: python make_fixtures.py).

Each is a fabkit generator's pattern written by :func:`fabkit.io.oripa.write_cp`
and then spoiled the way hand-edited or exported drawings are:

- ``miura_rounded.cp``: every coordinate rounded to 3 decimals (as exporters
  with fixed precision write them).
- ``yoshimura_twice.cp``: every line drawn twice, the copy reversed and
  placed at the end.
- ``waterbomb_shuffled.cp``: the lines in a random order (seed 10).
- ``resch_spoiled.cp``: all three at once (seed 6).

tests/fabkit/test_oripa.py reads them and compares with the generator.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from fabkit.io.oripa import write_cp  # noqa: E402
from fabkit.patterns import miura, resch, waterbomb, yoshimura  # noqa: E402


def rows(cp) -> list[list[str]]:
    tmp = HERE / ".tmp.cp"
    write_cp(tmp, cp)
    out = [line.split() for line in tmp.read_text().splitlines()]
    tmp.unlink()
    return out


def rounded(lines: list[list[str]]) -> list[list[str]]:
    return [[t] + [f"{float(v):.3f}" for v in xy] for t, *xy in lines]


def twice(lines: list[list[str]]) -> list[list[str]]:
    return lines + [[t, x1, y1, x0, y0] for t, x0, y0, x1, y1 in lines]


def shuffled(lines: list[list[str]], seed: int) -> list[list[str]]:
    order = np.random.default_rng(seed).permutation(len(lines))
    return [lines[i] for i in order]


def save(name: str, lines: list[list[str]]) -> None:
    (HERE / name).write_text("".join(" ".join(line) + "\n" for line in lines))


if __name__ == "__main__":
    save("miura_rounded.cp", rounded(rows(miura())))
    save("yoshimura_twice.cp", twice(rows(yoshimura())))
    save("waterbomb_shuffled.cp", shuffled(rows(waterbomb()), seed=10))
    save("resch_spoiled.cp", shuffled(twice(rounded(rows(resch()))), seed=6))

"""Benchmark: collision checks where the narrow phase really runs.

Two scenes, 50 states each, every state checked (``every_state=True``, so the
timing covers states past the first collision too):

- a Miura-ori whose plies are volume-trimmed for 95% folded, folded to 99%:
  past 95% the trimmed faces pass each other, the narrow phase measures the
  interpenetration;
- a waterbomb folded by the rigid solver near its limit and trimmed for that
  range: panels around each vertex close onto each other and touch.

For each it prints the time over the states (wall and process CPU, best of
3), the pairs after the broad phase (boxes), after the separating-axis test
(the narrow phase: manifold3d intersection volumes), the pairs in contact
(narrow, volume below the contact threshold) and colliding, and the states
that collide. Aim: 50 states of 1,000 panels under 20 s (as benchmarks/panels.py).

    python benchmarks/collisions.py [--rows 20 --cols 25]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

AIM_S = 20.0  # 50 states of 1,000 panels
AIM_PANELS = 1000


def best_of(fn, repeat: int = 3):
    best, out = (np.inf, np.inf), None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best, out


def broad_pairs(panels, motion, samples: int) -> int:
    """Pairs of plies of different panels whose boxes overlap, summed over the sampled states."""
    from thick_panels.collisions import CONTACT_GAP, box_pairs, sample_states
    from thick_panels.plies import ply_transforms

    points = [p.mesh[0] for p in panels.plies]
    total = 0
    for i in sample_states(motion, samples).tolist():
        rot, trans = ply_transforms(panels, motion.state(i))
        lo = np.array([(v @ r.T + t).min(axis=0) for v, r, t in zip(points, rot, trans)])
        hi = np.array([(v @ r.T + t).max(axis=0) for v, r, t in zip(points, rot, trans)])
        gap = CONTACT_GAP * max(float((hi.max(axis=0) - lo.min(axis=0)).max()), 1.0)
        pairs = box_pairs(lo - gap, hi + gap)
        total += int((panels.ply_panels[pairs[:, 0]] != panels.ply_panels[pairs[:, 1]]).sum())
    return total


def report(name: str, panels, motion, samples: int = 50) -> None:
    from thick_panels import check_collisions

    (wall, cpu), rep = best_of(lambda: check_collisions(panels, motion, samples, every_state=True))
    narrow, colliding = rep.narrow_per_state, rep.colliding_per_state
    contact = int(narrow.sum() - colliding.sum())
    hit = np.flatnonzero(colliding)
    first = f"first collision at {rep.first_percent:.1f}%" if rep.first_percent is not None else "no collision"
    scaled = wall * AIM_PANELS / len(panels.panels) * 50 / len(rep.percents)
    print(
        f"{name}: {len(panels.panels)} panels ({len(panels.plies)} plies), {len(rep.percents)} states "
        f"{rep.percents[0]:.0f}-{rep.percents[-1]:.0f}%: {wall:.2f} s wall / {cpu:.2f} s CPU\n"
        f"  pairs: {broad_pairs(panels, motion, samples)} after boxes, {int(narrow.sum())} in the narrow phase "
        f"(max {int(narrow.max())} a state), {contact} in contact, {int(colliding.sum())} colliding "
        f"in {len(hit)} states; {first}\n"
        f"  per 1,000 panels and 50 states: {scaled:.2f} s (aim {AIM_S:g} s, ratio {scaled / AIM_S:.2f})"
    )
    if rep.pairs:
        worst = max(rep.pairs, key=lambda p: p.volume)
        print(f"  deepest at the first colliding state: {worst.labels[0]} x {worst.labels[1]} {worst.volume:.3g} mm^3")


def miura(rows: int, cols: int) -> None:
    from thick_panels import build_panels
    from thick_panels.motions import miura_motion

    trimmed_for = miura_motion(rows, cols, 60.0, 60.0, 60.0, percent=95.0, frames=20)
    panels = build_panels(trimmed_for.crease_pattern, 1.0, style="two-ply", fold_range=trimmed_for)
    motion = miura_motion(rows, cols, 60.0, 60.0, 60.0, percent=99.0, frames=50)
    report(f"Miura-ori {rows} x {cols} trimmed for 95%, folded to 99%", panels, motion)


def waterbomb(n: int, percent: float) -> None:
    from fabkit.patterns import waterbomb as waterbomb_pattern
    from fabkit.rigid import fold
    from thick_panels import build_panels

    cp = waterbomb_pattern(n, n, size=60.0)
    motion = fold(cp, percent, 50)
    panels = build_panels(cp, 0.5, style="two-ply", fold_range=motion)
    report(f"waterbomb {n} x {n} folded to {percent:g}%", panels, motion)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", type=int, default=20)
    parser.add_argument("--cols", type=int, default=25)
    parser.add_argument("--waterbomb", type=int, default=6, help="waterbomb units per side")
    parser.add_argument("--percent", type=float, default=90.0, help="how far the waterbomb folds")
    args = parser.parse_args()
    import manifold3d  # noqa: F401  (import time is not part of the figures)

    miura(args.rows, args.cols)
    waterbomb(args.waterbomb, args.percent)


if __name__ == "__main__":
    main()

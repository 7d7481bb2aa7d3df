"""Benchmark: 1,000 parts nested onto 600 x 400 mm sheets and written as DXF, with previews.

Workload 1 (the headline, issue 16): the whole ``fabkit cut`` command on a 20 x 25
Miura-ori (a = 40, b = 30 mm, 65 deg) in 6 mm plywood, folded to 60% by the rigid
solver: 1,000 plies with ids, hinge labels and registration holes, nested, one DXF
per sheet, the hinge layer, the bill of parts, SVG and PNG previews and the
assembly map. Aim: under 15 s (at the issue's writing: 20 s nest and write + 27 s
previews). Wall and CPU time (this process's children), best of 3.

Workload 2: the same job in process, phase by phase (fold, panels, nest + marks,
DXF + CSV, previews), with sheet use and sheet count beside their aims: sheet use
>= 80% on the 1,000 Miura plies (61% at the issue's writing). Beside them the
bound the spacing sets: a part needs its outline grown by half the spacing (and
half the kerf) all round, so no packing uses a sheet better than part area /
grown area x usable share of the sheet, and no packing needs fewer sheets than
the grown area over the usable area; per sheet, the share of the usable area
the grown footprints cover, beside the share that the bound's fewest sheets
would need on each (the reference square counted). The same parts with 1 mm
spacing show what the lattice does where that bound allows the aim.

Workload 3: 1,000 random convex polygons (3 to 6 sides, 20 to 45 mm), nesting
only: the hard case for the nester (no two shapes alike, no lattice helps).
"""

from __future__ import annotations

import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cutfiles import get_material, layout_parts, nest, parts_from_panels, write_cut_files  # noqa: E402
from fabkit.io import write  # noqa: E402
from fabkit.patterns import miura  # noqa: E402

AIM_COMMAND = 15.0  # s, issue 16
BEFORE_COMMAND = 47.0  # s, issue 16: 20 s nest and write + 27 s previews
AIM_USE = 0.80  # issue 16: sheet use on the 1,000 Miura plies
BEFORE_USE = 0.61
AIM_NEST = 30.0  # s, random polygons
SHEET = (600.0, 400.0)
FABKIT = Path(sys.executable).with_name("fabkit")


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _cpu_self() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)  # the forked preview worker
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


def _ratio(value: float, aim: float) -> str:
    return f"ratio to aim {value / aim:.2f}"


def command_job(tmp: Path) -> None:
    source = tmp / "miura.fold"
    write(source, miura(rows=20, cols=25, a=40.0, b=30.0, angle=65.0))
    runs = []
    for k in range(3):
        c0, t0 = _cpu_children(), time.perf_counter()
        r = subprocess.run([str(FABKIT), "cut", str(source), "--percent", "60", "--material", "plywood",
                            "--sheet", "600x400", "-o", str(tmp / f"run{k}" / "job.dxf")], capture_output=True, text=True)
        runs.append((time.perf_counter() - t0, _cpu_children() - c0))
        if r.returncode:
            raise SystemExit(r.stderr)
        nest_line = next(line for line in r.stdout.splitlines() if line.startswith("nest:"))
    wall, cpu = min(runs)
    print("fabkit cut, 20 x 25 Miura-ori, 1,000 plywood plies, with previews (SVG, PNG, assembly map):")
    print(f"  {nest_line}")
    print(f"  wall {wall:.2f} s (best of 3: {', '.join(f'{w:.1f}' for w, _ in runs)}), CPU {cpu:.2f} s; "
          f"aim {AIM_COMMAND:g} s, {_ratio(wall, AIM_COMMAND)} ({'within' if wall <= AIM_COMMAND else 'OVER'}); "
          f"before {BEFORE_COMMAND:g} s, {BEFORE_COMMAND / wall:.1f}x faster")


def _usable_area(spacing: float, margin: float) -> float:
    """Area mm^2 a sheet offers footprints grown by half the spacing: inside the margin, grown by that half."""
    half = spacing / 2
    return (SHEET[0] - 2 * margin + 2 * half) * (SHEET[1] - 2 * margin + 2 * half)


def _bound(parts, spacing: float, kerf: float, margin: float) -> tuple[float, int]:
    """(best possible sheet use, fewest sheets) for parts grown by (spacing + kerf)/2, mitred, like the nester."""
    grown = sum(shapely.Polygon(p.outline).buffer((kerf + spacing) / 2, join_style="mitre", mitre_limit=10.0).area
                for p in parts)
    area = sum(p.area for p in parts)
    usable = _usable_area(spacing, margin)
    return area / grown * usable / (SHEET[0] * SHEET[1]), math.ceil(grown / usable)


def _coverage(layout) -> tuple[list[float], int, float]:
    """(per sheet, fewest sheets, cover they need): usable area covered by footprints grown by half the spacing.

    Everything on the sheets counts (the reference square too); the fewest
    sheets is the bound's, so the second figure is the average cover that
    holding everything on them would take.
    """
    half = layout.spacing / 2
    usable = _usable_area(layout.spacing, layout.margin)
    cover = np.zeros(len(layout.sheets))
    for item, pl in zip(layout.items, layout.placements):
        cover[pl.sheet] += item.footprint.buffer(half, join_style="mitre", mitre_limit=10.0).area
    least = math.ceil(cover.sum() / usable)
    return list(cover / usable), least, cover.sum() / (least * usable)


def _uses(layout) -> tuple[float, float, str]:
    use = [s.utilisation for s in layout.sheets]
    overall = sum(p.area for p in layout.parts) / (len(use) * SHEET[0] * SHEET[1])
    full = float(np.mean(use[:-1])) if len(use) > 1 else use[0]
    return overall, full, " ".join(f"{u:.1%}" for u in use)


def phases_job(tmp: Path) -> None:
    from fabkit.model import CreasePattern
    from thick_panels import build_panels
    from thick_panels.command import motion_to_percent

    cp = miura(rows=20, cols=25, a=40.0, b=30.0, angle=65.0)
    material = get_material("plywood")
    times = {}

    def timed(name, fn):
        c0, t0 = _cpu_self(), time.perf_counter()
        out = fn()
        times[name] = (time.perf_counter() - t0, _cpu_self() - c0)
        return out

    assert isinstance(cp, CreasePattern)
    motion = timed("fold", lambda: motion_to_percent(cp, 60.0))
    parts = timed("panels", lambda: parts_from_panels(build_panels(
        cp, material.thickness, style="two-ply", hinge=material.hinge_thickness, fold_range=motion)))
    layout = timed("nest + marks", lambda: layout_parts(parts, material, SHEET, crease_pattern=cp))
    timed("DXF + CSV", lambda: write_cut_files(layout, tmp / "a" / "job.dxf", svg=False, png=False, assembly=False))
    timed("all files", lambda: write_cut_files(layout, tmp / "b" / "job.dxf"))
    timed("all files, one process", lambda: write_cut_files(layout, tmp / "c" / "job.dxf", parallel=False))
    print("the same job in process, by phase (wall / CPU s):")
    print("  " + ", ".join(f"{k} {w:.2f} / {c:.2f}" for k, (w, c) in times.items()))
    pw = times["all files"][0] - times["DXF + CSV"][0]
    print(f"  previews add {pw:.2f} s wall to the writing (drawn beside the DXF in a second process; "
          f"{times['all files, one process'][0] - times['DXF + CSV'][0]:.2f} s in one); before 27 s")
    overall, full, each = _uses(layout)
    best_use, least = _bound(parts, layout.spacing, layout.kerf, layout.margin)
    print(f"  sheets {len(layout.sheets)} ({each}); sheet use {overall:.1%} overall, {full:.1%} on the full sheets; "
          f"aim {AIM_USE:.0%} ({_ratio(full, AIM_USE)}), before {BEFORE_USE:.0%}")
    print(f"  bound at {layout.spacing:g} mm spacing, {layout.kerf:g} mm kerf: sheet use <= {best_use:.1%}, "
          f">= {least} sheets; full sheets reach {full / best_use:.0%} of that bound")
    cover, least, need = _coverage(layout)
    print(f"  usable area covered by the grown footprints: {' '.join(f'{c:.1%}' for c in cover)}; "
          f"{least} sheets would need {need:.1%} on each (reference square included)")
    c0, t0 = _cpu_self(), time.perf_counter()
    tight = layout_parts(parts, material, SHEET, crease_pattern=cp, spacing=1.0)
    dt, dc = time.perf_counter() - t0, _cpu_self() - c0
    overall, full, each = _uses(tight)
    best_use, least = _bound(parts, 1.0, tight.kerf, tight.margin)
    print(f"  the same parts at 1 mm spacing: sheets {len(tight.sheets)} (bound >= {least}; {each}); sheet use "
          f"{overall:.1%} overall, {full:.1%} on the full sheets (bound {best_use:.1%}); aim {AIM_USE:.0%}, "
          f"{_ratio(full, AIM_USE)}; nest + marks {dt:.2f} / {dc:.2f} s")
    c0, t0 = time.process_time(), time.perf_counter()
    one = nest([shapely.Polygon(p.outline) for p in parts], SHEET, spacing=layout.spacing + layout.kerf,
               margin=layout.margin, lattice=False)
    dt_one, dc_one = time.perf_counter() - t0, time.process_time() - c0
    c0, t0 = time.process_time(), time.perf_counter()
    lat = nest([shapely.Polygon(p.outline) for p in parts], SHEET, spacing=layout.spacing + layout.kerf,
               margin=layout.margin)
    dt_lat, dc_lat = time.perf_counter() - t0, time.process_time() - c0
    print(f"  nesting alone (wall / CPU s): lattices {lat[1]} sheets in {dt_lat:.2f} / {dc_lat:.2f}; one by one "
          f"(bottom-left) {one[1]} sheets in {dt_one:.2f} / {dc_one:.2f}")


def random_job() -> None:
    rng = np.random.default_rng(1)
    polys = []
    for _ in range(1000):
        n = int(rng.integers(3, 7))
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        r, s = rng.uniform(20, 45), rng.uniform(0.6, 1.4)
        poly = shapely.convex_hull(shapely.multipoints(np.column_stack([s * r * np.cos(t), r * np.sin(t) / s])))
        polys.append(poly if poly.area > 50 else shapely.box(0, 0, 30, 20))
    c0, t0 = _cpu_self(), time.perf_counter()
    placements, sheets = nest(polys, SHEET, spacing=3.0, margin=5.0)
    dt, dc = time.perf_counter() - t0, _cpu_self() - c0
    per = np.zeros(sheets)
    for p, pl in zip(polys, placements):
        per[pl.sheet] += p.area / (SHEET[0] * SHEET[1])
    print(f"random convex polygons: 1000 parts -> {sheets} sheets, use " + " ".join(f"{u:.1%}" for u in per))
    print(f"  nested in {dt:.2f} s wall, {dc:.2f} s CPU; aim {AIM_NEST:g} s; {_ratio(dt, AIM_NEST)}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        command_job(Path(tmp))
        phases_job(Path(tmp))
    random_job()

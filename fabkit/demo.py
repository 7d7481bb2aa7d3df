"""The built-in demonstration: a Miura-ori through the whole pipeline into one folder."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterator

DEMO_PATTERN = {"rows": 6, "cols": 8, "a": 40.0, "b": 30.0, "angle": 70.0}
DEMO_PERCENT = 70.0
DEMO_THICKNESS = 3.0
"""Ply thickness of the demo's thick panels, mm (3 mm plywood or MDF)."""
DEMO_MATERIAL = "mdf-3mm"


def run_demo(directory: Path | str) -> Iterator[str]:
    """Generate, check, render, fold, thick panels + STEP, DXF cut sheets; yields progress lines.

    Every file goes through :mod:`fabkit.io.atomic`: inside a run's output
    stage (the command line's) they appear together when the demo succeeds;
    the later steps read the folded file from its staged name.
    """
    from fabkit.checks import check_all
    from fabkit.io import write
    from fabkit.io.atomic import atomic_open
    from fabkit.patterns import miura
    from fabkit.render import render

    out = Path(directory)
    cp = miura(**DEMO_PATTERN)
    write(out / "miura.fold", cp)
    write(out / "miura.svg", cp)
    yield f"pattern: Miura-ori {DEMO_PATTERN} -> {out / 'miura.fold'}, {out / 'miura.svg'}"
    report = check_all(cp)
    with atomic_open(out / "check.json", "w", encoding="utf-8") as handle:
        handle.write(json.dumps(report, indent=2) + "\n")
    verdict = "flat-foldable" if report["ok"] else "violations found"
    yield f"check: Kawasaki worst {report['kawasaki']['worst']:.2g} deg, Maekawa ok={report['maekawa']['ok']}: {verdict} -> {out / 'check.json'}"
    render(cp, out / "miura-cp.png")
    render(cp, out / "miura-cp-drawing.svg")
    yield f"render: {out / 'miura-cp.png'}, {out / 'miura-cp-drawing.svg'}"
    try:
        from fabkit.rigid import fold
    except ImportError:
        return
    motion = fold(cp, percent=DEMO_PERCENT, frames=24)
    write(out / "miura-folded.fold", motion)
    write(out / "miura-folded.obj", motion)
    render(motion.final, out / "miura-folded.png")
    render(motion, out / "miura-motion.gif")
    yield (
        f"fold: rigid motion to {DEMO_PERCENT:g}% in {len(motion)} frames -> {out / 'miura-folded.fold'}, "
        f"{out / 'miura-folded.png'}, {out / 'miura-motion.gif'}"
    )
    yield from _demo_panels(out)


def _demo_panels(out: Path) -> Iterator[str]:
    """Thick panels from the folded file (the fabrication layer is imported only here)."""
    try:
        from thick_panels.command import panels_command
    except ImportError:
        return
    from fabkit.io.atomic import readable_path

    for line in panels_command(
        readable_path(out / "miura-folded.fold"),
        DEMO_THICKNESS,
        percent=DEMO_PERCENT,
        step=out / "miura-panels.step",
        report=out / "miura-panels.json",
        picture=out / "miura-panels.png",
        check_collisions=True,
    ):
        yield f"panels: {line}" if not line.startswith("panels") else line
    yield from _demo_cut_sheets(out)


def _demo_cut_sheets(out: Path) -> Iterator[str]:
    """DXF cut sheets for 3 mm MDF plies on a fabric hinge layer, nested on 600 x 400 mm stock."""
    try:
        from cutfiles.command import cut_command
    except ImportError:
        return
    from fabkit.io.atomic import readable_path

    for line in cut_command(
        readable_path(out / "miura-folded.fold"),
        out / "cut" / "miura.dxf",
        material=DEMO_MATERIAL,
        thickness=DEMO_THICKNESS,
        percent=DEMO_PERCENT,
        sheet="600x400",
    ):
        yield f"cut: {line}"

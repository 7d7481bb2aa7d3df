"""The work of ``fabkit cut``: fold (or read the motion), build the parts, nest, write.

``fabkit.cli`` calls :func:`cut_command` lazily; it yields one line per step
for the command to echo. Bad input raises :class:`fabkit.errors.FabkitError`
subclasses (the command line turns them into one line and exit status 2).
"""

from __future__ import annotations

import os
import re
from typing import Iterator, Union

from fabkit.errors import InputError

PathLike = Union[str, os.PathLike]


def parse_sheet(text: str) -> tuple[float, float]:
    """``"600x400"`` (mm) -> (600.0, 400.0).

    Raises:
        InputError: anything but two positive numbers joined by ``x``.
    """
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*[xX*]\s*([0-9]*\.?[0-9]+)\s*(mm)?\s*", str(text))
    if not m or float(m.group(1)) <= 0 or float(m.group(2)) <= 0:
        raise InputError(f"sheet size {text!r} is not WIDTHxHEIGHT in mm (e.g. 600x400)", where="--sheet")
    return float(m.group(1)), float(m.group(2))


def cut_command(
    source: PathLike,
    out: PathLike,
    *,
    material: str = "plywood",
    thickness: float | None = None,
    percent: float = 100.0,
    sheet: str | tuple[float, float] = "600x400",
    kerf: float | None = None,
    style: str | None = None,
    materials_file: PathLike | None = None,
    previews: bool = True,
    panel_tol: float | None = None,
) -> Iterator[str]:
    """Run ``fabkit cut``; yields progress lines.

    ``thickness`` overrides the material's stock thickness; ``style`` its
    hinge style (``parts``, ``score``, ``vgroove``). Laminated builds fold the
    pattern to ``percent`` and trim two plies per panel for that fold range;
    V-grooves are sized for it; score lines need no folding. A folded FOLD
    from the compliant solver is accepted when every panel lies within
    ``panel_tol`` mm (default :data:`thick_panels.panels.PANEL_TOLERANCE_MM`)
    of its best rigid placement, as in ``fabkit panels``; beyond it the run is
    refused, naming the panel and its residual.
    """
    from cutfiles.layout import STYLES, layout_parts, layout_single_sheet
    from cutfiles.materials import get_material
    from cutfiles.parts import parts_from_panels
    from cutfiles.writers import output_base, output_paths, write_cut_files
    from fabkit.io.atomic import distinct_outputs
    from fabkit.io import read
    from thick_panels.command import panel_tol_mm

    tol_mm = panel_tol_mm(panel_tol)
    mat = get_material(material, materials_file, thickness=thickness)
    size = parse_sheet(sheet) if isinstance(sheet, str) else tuple(map(float, sheet))
    style = style or mat.style
    if style not in STYLES:
        raise InputError(f"style {style!r} is not one of {', '.join(STYLES)}", where="--style")
    output_base(out)  # a bad -o (a directory, no name) fails before the work
    data = read(source)
    cp = getattr(data, "crease_pattern", data)
    if style == "score":
        layout = layout_single_sheet(cp, mat, size, style="score", kerf=kerf)
    else:
        from thick_panels import build_panels, fold_ranges
        from thick_panels.command import motion_to_percent, panel_fit, surface_motion
        from thick_panels.panels import panel_tolerance

        motion, note = surface_motion(motion_to_percent(data, percent))  # origamized: surface faces only
        if note:
            yield note
        cp = motion.crease_pattern
        worst = panel_fit(motion, tol_mm)  # refuses a panel bent beyond the tolerance, naming it
        yield f"fold: {len(motion.percents)} states up to {float(motion.percents[-1]):.1f}%" + (
            "" if worst is None else f"; panels within {float(worst.max()):.3g} mm of rigid (--panel-tol {tol_mm:g})")
        with panel_tolerance(tol_mm):
            if style == "vgroove":
                reach = fold_ranges(cp, motion).max(axis=1)
                layout = layout_single_sheet(cp, mat, size, fold_angles=reach, style="vgroove", kerf=kerf)
            else:
                panels = build_panels(cp, mat.thickness, style="two-ply", hinge=mat.hinge_thickness, fold_range=motion)
                yield f"panels: {len(panels.panels)} panels, {len(panels.plies)} plies, t = {mat.thickness:g} mm"
                layout = layout_parts(parts_from_panels(panels), mat, size, kerf=kerf, crease_pattern=cp)
    use = ", ".join(f"{s.utilisation:.1%}" for s in layout.sheets)
    yield f"nest: {len(layout.parts)} part(s) on {len(layout.sheets)} sheet(s) of {size[0]:g} x {size[1]:g} mm ({use})"
    planned = output_paths(layout, out)  # refuses names that collide
    distinct_outputs({"IN": source, **{f"-o ({key})": path for key, path in planned.items()}})
    files = write_cut_files(layout, out, svg=previews, png=previews, assembly=previews)
    distinct = list(dict.fromkeys(os.path.abspath(f) for f in files))
    yield f"files: {len(distinct)} written as {output_base(out)}-*: " + ", ".join(f.name for f in files[:4]) + (
        ", ..." if len(files) > 4 else "")
    for note in layout.notes[:5]:
        yield f"note: {note}"
    if len(layout.notes) > 5:
        yield f"note: ... and {len(layout.notes) - 5} more"

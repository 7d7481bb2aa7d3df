"""The work of ``fabkit panels``: fold (or read the motion), trim, write STEP, report, check collisions.

``fabkit.cli`` calls :func:`panels_command` lazily; it yields one line per step
for the command to echo. Bad input raises :class:`fabkit.errors.FabkitError`
subclasses (the command line turns them into one line and exit status 2).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Iterator, Union

import numpy as np

from fabkit.errors import InputError, NotRigidlyFoldable
from fabkit.model import CreasePattern, Motion, fold_percent
from numpy.typing import NDArray

PathLike = Union[str, os.PathLike]


def motion_to_percent(source: CreasePattern | Motion, percent: float, frames: int = 50) -> Motion:
    """The motion up to ``percent``: folded by the rigid solver, or cut from a folded FOLD's frames.

    A folded file's states are kept up to the first one at or beyond
    ``percent`` (percents come from the frames, or from their fold angles
    against the targets where the file gives none).
    """
    if not np.isfinite(percent) or not 0 < percent <= 100:
        raise InputError(f"--percent must be in (0, 100], got {percent:g}")
    if isinstance(source, CreasePattern):
        try:
            from fabkit.rigid import fold
        except ImportError as err:  # pragma: no cover - the solver ships with fabkit
            raise InputError("folding a crease pattern needs fabkit.rigid; give a folded FOLD instead") from err
        try:
            return fold(source, percent=percent, frames=frames, rigid_facets=True)
        except NotRigidlyFoldable as err:
            facets = int((source.edges_assignment == "F").sum())
            if not facets:
                raise
            raise NotRigidlyFoldable(
                f"{err}; panels are rigid, so its {facets} facet (F) edges stay flat: this pattern folds only "
                "if its facets bend (`fabkit fold` lets them)",
                percent=err.percent,
                vertex=err.vertex,
            ) from err
    percents = np.asarray(source.percents, dtype=float)
    if not np.isfinite(percents).all():
        percents = fold_percent(np.asarray(source.edges_foldAngle), source.crease_pattern.edges_foldAngle)
    beyond = np.flatnonzero(percents >= percent - 1e-9)
    stop = int(beyond[0]) + 1 if len(beyond) else len(percents)
    return Motion(source.crease_pattern, source.vertices_coords[:stop], source.edges_foldAngle[:stop], percents[:stop])


def panels_command(
    source: PathLike,
    thickness: float,
    *,
    percent: float,
    step: PathLike,
    hinge: float = 0.0,
    style: str = "two-ply",
    report: PathLike | None = None,
    picture: PathLike | None = None,
    check_collisions: bool = False,
    until_collision: bool = False,
    samples: int = 50,
    panel_tol: float | None = None,
) -> Iterator[str]:
    """Run ``fabkit panels``; yields progress lines.

    The STEP, the report and the picture are written together at the end, in
    one output stage (:func:`fabkit.io.atomic.staged_outputs`; it joins the
    command line's): a failure anywhere leaves all three as they were. Two of
    them with the same path, or one with the input's, are refused before any work is done.
    """
    from fabkit.io import read
    from fabkit.io.atomic import distinct_outputs
    from thick_panels.panels import panel_tolerance

    distinct_outputs({"IN": source, "--step": step, "--report": report, "--png": picture})
    tol_mm = panel_tol_mm(panel_tol)
    source_obj = read(source)
    motion, note = surface_motion(motion_to_percent(source_obj, percent, frames=samples))
    if note:
        yield note
    worst = panel_fit(motion, tol_mm)
    with panel_tolerance(tol_mm):
        yield from _panels_work(
            motion, worst, thickness, step=step, hinge=hinge, style=style, report=report, picture=picture,
            check_collisions=check_collisions, until_collision=until_collision, samples=samples,
        )


def surface_motion(motion: Motion) -> tuple[Motion, str | None]:
    """The motion whose panels are built, and a line to say so: an origamized fold's surface faces
    alone (its tucks are paper; :func:`fabkit.origamizer.folded.surface_panels`) with its note,
    any other motion as it is with None."""
    if "fabkit:origamizer_faces" not in motion.crease_pattern.metadata:  # skips importing the origamizer
        return motion, None
    from fabkit.origamizer.folded import surface_panels, surface_panels_note

    surface, info = surface_panels(motion)
    return surface, surface_panels_note(info)


def panel_tol_mm(panel_tol: float | None) -> float:
    """``--panel-tol`` in mm: the default (:data:`thick_panels.panels.PANEL_TOLERANCE_MM`) for None,
    refused unless a finite number >= 0."""
    from thick_panels.panels import PANEL_TOLERANCE_MM

    tol_mm = PANEL_TOLERANCE_MM if panel_tol is None else float(panel_tol)
    if not (np.isfinite(tol_mm) and tol_mm >= 0):
        raise InputError(f"must be a non-negative number of mm, got {tol_mm:g}", where="--panel-tol")
    return tol_mm


def panel_fit(motion: Motion, tol_mm: float) -> NDArray[np.float64] | None:
    """Worst rigid-fit residual (P,) mm of every panel over the motion's states, or None when
    every state is rigid (residuals at rounding level).

    Raises:
        InvalidPattern: a panel whose residual exceeds ``tol_mm``, naming it, the residual
            and the percent (the state is not rigid enough to build: a compliant fold
            whose panels bend or stretch).
    """
    from fabkit.errors import InvalidPattern
    from thick_panels.panels import extract_panels, panel_residuals

    cp = motion.crease_pattern
    outlines = extract_panels(cp)
    if not outlines:
        return None
    worst = np.zeros(len(outlines))
    at = np.zeros(len(outlines))
    for k in range(len(motion)):
        r = panel_residuals(outlines, motion.state(k))
        more = r > worst
        worst[more], at[more] = r[more], motion.percents[k]
    size = float(np.ptp(cp.vertices_coords, axis=0).max())
    if worst.max(initial=0.0) <= 1e-9 * max(size, 1.0):
        return None
    i = int(np.argmax(worst))
    if worst[i] > tol_mm:
        over = np.flatnonzero(worst > tol_mm)
        raise InvalidPattern(
            f"panel {outlines[i].label} is {worst[i]:.3g} mm from its best rigid placement at {at[i]:.4g}% "
            f"(--panel-tol {tol_mm:g} mm; {len(over)} panel(s) over it): the folded state bends or stretches "
            "its panels; fold with stiffer facets, or allow more with --panel-tol",
            faces=outlines[i].faces,
        )
    return worst


def _panels_work(
    motion: Motion,
    worst: NDArray[np.float64] | None,
    thickness: float,
    *,
    step: PathLike,
    hinge: float,
    style: str,
    report: PathLike | None,
    picture: PathLike | None,
    check_collisions: bool,
    until_collision: bool,
    samples: int,
) -> Iterator[str]:
    """:func:`panels_command` after the motion is read and its panels' rigid fit checked."""
    from fabkit.io.atomic import atomic_open, staged_outputs
    from thick_panels import build_panels, export_step, panel_report, render_panels
    from thick_panels import check_collisions as check
    from thick_panels import until_collision as until

    panels = build_panels(motion.crease_pattern, thickness, style=style, hinge=hinge, fold_range=motion)
    if worst is not None:
        i = int(np.argmax(worst))
        yield (
            f"panel fit: worst residual {worst[i]:.3g} mm (panel {panels.panels[i].label}) from a rigid placement; "
            "panels placed by their best rigid fit"
        )
    yield (
        f"panels: {len(panels.panels)} panels, {len(panels.plies)} plies ({panels.style.value}, "
        f"t = {thickness:g} mm, hinge {hinge:g} mm), {panels.volumes().sum() / 1e3:.1f} cm^3"
    )
    collision = None
    if until_collision:
        collision = until(panels, motion, samples=samples)
        yield (
            f"collisions: free up to {collision.percent:.2f}%"
            + ("" if collision.colliding is None else f", first collision by {collision.colliding:.2f}%")
        )
    elif check_collisions:
        collision = check(panels, motion, samples)
        if collision.ok:
            yield f"collisions: none in {len(collision.percents)} states up to {collision.percents[-1]:.1f}%"
        else:
            worst = max(collision.pairs, key=lambda p: p.volume)
            yield (
                f"collisions: {len(collision.pairs)} pairs at {collision.first_percent:.1f}% "
                f"(worst {worst.labels[0]} / {worst.labels[1]}, {worst.volume:.3g} mm^3)"
            )
    with staged_outputs():  # no yield inside: the stage opens and closes in this frame
        export_step(panels, motion.final, step)
        if report is not None:
            data = panel_report(panels, collision)
            if worst is not None:
                data["panel_fit_residual_mm"] = {p.label: float(r) for p, r in zip(panels.panels, worst)}
            with atomic_open(report, "w", encoding="utf-8") as handle:
                json.dump(data, handle, indent=2)
                handle.write("\n")
        if picture is not None:
            render_panels(panels, motion.final, picture)
    yield f"step: {step} at {float(motion.percents[-1]):.1f}%"
    if report is not None:
        yield f"report: {report}"
    if picture is not None:
        yield f"picture: {picture}"
    if collision is not None and not getattr(collision, "ok", True):
        yield "collision found"


def default_picture(step: PathLike) -> Path:
    """``OUT.png`` beside ``OUT.step`` (``a.v2.step`` -> ``a.v2.png``; a name without ``.step``/``.stp`` gains ``.png``)."""
    step = Path(step)
    name = step.name
    if step.suffix.lower() in (".step", ".stp") and len(name) > len(step.suffix):
        name = name[: -len(step.suffix)]
    return step.with_name(name + ".png")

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
) -> Iterator[str]:
    """Run ``fabkit panels``; yields progress lines.

    The STEP, the report and the picture are written together at the end, in
    one output stage (:func:`fabkit.io.atomic.staged_outputs`; it joins the
    command line's): a failure anywhere leaves all three as they were. Two of
    them with the same path, or one with the input's, are refused before any work is done.
    """
    from fabkit.io import read
    from fabkit.io.atomic import atomic_open, distinct_outputs, staged_outputs
    from thick_panels import build_panels, export_step, panel_report, render_panels
    from thick_panels import check_collisions as check
    from thick_panels import until_collision as until

    distinct_outputs({"IN": source, "--step": step, "--report": report, "--png": picture})
    motion = motion_to_percent(read(source), percent, frames=samples)
    panels = build_panels(motion.crease_pattern, thickness, style=style, hinge=hinge, fold_range=motion)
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
            with atomic_open(report, "w", encoding="utf-8") as handle:
                json.dump(panel_report(panels, collision), handle, indent=2)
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

"""Files the viewer writes: the current state (FOLD, OBJ, STEP) and the static page of a motion.

The static page is viser's own embedding (:meth:`viser.infra.StateSerializer.as_html`): the
scene is recorded while the motion plays, with a pause between states, and written with the
viser client inlined into one HTML file (no server, no network); the page plays the motion and
its playback bar scrubs it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Union

import numpy as np

from fabkit.errors import InputError
from fabkit.model import FoldedState

PathLike = Union[str, os.PathLike]

KINDS = {"FOLD": ".fold", "OBJ": ".obj", "STEP": ".step"}
PAGE_STATES = 60
"""States recorded into the static page, flat to the motion's end."""
PAGE_SECONDS = 4.0
"""How long the static page takes to play the motion once."""


def state_file(
    kind: str, state: FoldedState, panel_set: Any = None, *, stem: str = "fabkit"
) -> tuple[str, bytes]:
    """``(file name, bytes)`` of ``state`` as ``kind``: FOLD (the folded state with its pattern),
    OBJ (the sheet's mesh) or STEP (the thick panels ``panel_set`` placed in the state)."""
    suffix = KINDS.get(kind.upper())
    if suffix is None:
        raise InputError(f"exports {', '.join(KINDS)}, not {kind!r}")
    name = f"{stem}-{state.percent:.0f}pct{suffix}"
    with tempfile.TemporaryDirectory(prefix="fabkit-view-") as tmp:
        path = Path(tmp) / name
        if suffix == ".step":
            if panel_set is None:
                raise InputError("STEP export needs the thick panels")
            from thick_panels import export_step

            export_step(panel_set, state, path)
        else:
            from fabkit.io import write

            write(path, state)
        return name, path.read_bytes()


def static_page(
    vm: Any, path: PathLike, *, thickness: float = 3.0, trim: float | None = None, panels: bool = False,
    states: int = PAGE_STATES, seconds: float = PAGE_SECONDS, title: str = "",
) -> Path:
    """Write a self-contained HTML page that plays the motion ``vm`` (a :class:`ViewMotion`).

    The scene is what :class:`fabkit.view.server.Viewer` shows (thick panels too with
    ``panels``), recorded at ``states`` percents from flat to the motion's end.
    """
    from fabkit.io.atomic import atomic_open
    from fabkit.view.server import Viewer, free_port

    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"writes an .html page, got {str(path)!r}", where="--export")
    viewer = Viewer(vm, title=title, port=free_port(), thickness=thickness, trim=trim, gui=False)
    try:
        if panels:
            viewer.panel_meshes()  # refuses, saying why, a motion whose panels bend
            viewer.set_panels(True)
        recording = viewer.server.get_scene_serializer()
        for percent in np.linspace(0.0, vm.max_percent, max(states, 2)):
            viewer.set_percent(float(percent))
            recording.insert_sleep(seconds / max(states - 1, 1))
        html = recording.as_html()
    finally:
        viewer.stop()
    with atomic_open(path, "w", encoding="utf-8") as handle:
        handle.write(html)
    return path

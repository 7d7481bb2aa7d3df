"""The work of ``fabkit view``: read or fold the input, then serve the viewer or write the static page.

:func:`fabkit.cli.view` calls :func:`view_command` lazily; it yields the lines
the command prints. Serving blocks until the process is interrupted.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Callable, Iterator, Union

from fabkit.errors import InputError
from fabkit.model import CreasePattern, Motion

PathLike = Union[str, os.PathLike]
Folder = Callable[[CreasePattern], tuple[Motion, str, str]]
"""Folds a crease pattern: ``(motion, model used, why)``, as :func:`fabkit.cli.fold_by_model`."""


def load_view_motion(source: PathLike, fold: Folder, *, percent: float | None = None,
                     tolerance: float | None = None):  # noqa: ANN201 - ViewMotion
    """The :class:`~fabkit.view.scene.ViewMotion` of ``source``: a FOLD file's own motion (its
    frames up to ``percent`` where given; strain where its frames carry it), or a crease pattern
    folded by ``fold``."""
    from fabkit.io import read
    from fabkit.view.scene import file_strain, view_motion

    if percent is not None and not (math.isfinite(percent) and 0.0 < percent <= 100.0):
        raise InputError(f"must be in (0, 100], got {percent:g}", where="--percent")
    obj = read(source, tolerance=tolerance)
    if isinstance(obj, CreasePattern):
        motion, used, why = fold(obj)
        return view_motion(motion, model=f"{used} model{why}")
    strain = None
    if Path(source).suffix.lower() == ".fold":
        from fabkit.io.fold import load_fold

        strain = file_strain(load_fold(source), obj)
    vm = view_motion(obj, strain=strain, model="frames of the file")
    if percent is not None and percent < vm.max_percent:
        vm = view_motion(vm.motion(percent), model=vm.model)
    return vm


def view_command(
    source: PathLike,
    fold: Folder,
    *,
    percent: float | None = None,
    thickness: float = 3.0,
    trim: float | None = None,
    panels: bool = False,
    host: str = "127.0.0.1",
    port: int = 8080,
    export: PathLike | None = None,
    browser: bool = True,
    tolerance: float | None = None,
) -> Iterator[str]:
    """Run ``fabkit view``; yields its lines (serving never returns until interrupted)."""
    if not (math.isfinite(thickness) and thickness > 0):
        raise InputError(f"must be a positive number of mm, got {thickness:g}", where="--thickness")
    if trim is not None and not (math.isfinite(trim) and 0.0 < trim <= 100.0):
        raise InputError(f"must be in (0, 100], got {trim:g}", where="--trim")
    if not 0 <= port <= 65535:
        raise InputError(f"must be in [0, 65535], got {port}", where="--port")
    if export is not None and Path(export).suffix.lower() not in (".html", ".htm"):
        raise InputError(f"writes an .html page, got {str(export)!r}", where="--export")
    from fabkit.view import require_viser

    require_viser()  # before any folding: say what to install first
    vm = load_view_motion(source, fold, percent=percent, tolerance=tolerance)
    what = (f"{source}: {vm.crease_pattern.num_faces} faces, {len(vm.percents)} frames to "
            f"{vm.max_percent:.4g}% ({vm.model})")
    if export is not None:
        from fabkit.view.export import static_page

        static_page(vm, export, thickness=thickness, trim=trim, panels=panels, title=Path(source).name)
        yield f"{what} -> {export}"
        return
    from fabkit.view.server import Viewer

    viewer = Viewer(vm, title=Path(source).name, host=host, port=port, thickness=thickness, trim=trim,
                    panels=panels)
    url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{viewer.port}/"
    yield f"{what}; serving {url} (Ctrl-C stops)"
    if browser:
        import webbrowser

        webbrowser.open(url)
    try:
        while True:
            time.sleep(3600)
    finally:
        viewer.stop()

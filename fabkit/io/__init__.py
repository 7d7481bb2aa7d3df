"""Reading and writing: FOLD 1.2, SVG (Origami Simulator convention), ORIPA, OBJ/STL.

``read`` and ``write`` choose the format by suffix; the format modules hold
the details (:mod:`fabkit.io.fold`, :mod:`fabkit.io.svg`, :mod:`fabkit.io.oripa`,
:mod:`fabkit.io.mesh`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Union

from fabkit.errors import InputError
from fabkit.model import CreasePattern, FoldedState, Motion

PathLike = Union[str, os.PathLike]

READ_SUFFIXES = (".fold", ".svg", ".cp", ".opx")
WRITE_SUFFIXES = (".fold", ".svg", ".cp", ".obj", ".stl")
DRAWING_SUFFIXES = (".svg", ".cp", ".opx")
"""Formats of loose strokes, planarized with the drawing tolerance on reading."""


def _suffix(path: PathLike, allowed: tuple[str, ...], verb: str) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        raise InputError(f"cannot {verb} {suffix or 'files without a suffix'}; use {', '.join(allowed)}", where=str(path))
    return suffix


def read(path: PathLike, *, tolerance: float | None = None) -> CreasePattern | Motion:
    """A crease pattern, or the motion of a folded FOLD (its states in order).

    A FOLD file with folded frames gives a :class:`Motion` whose last state is
    the key frame; any other input gives its :class:`CreasePattern`.
    ``tolerance`` is the drawing tolerance of SVG and ORIPA files (units of
    the file; default :func:`fabkit.planar.default_tolerance`); FOLD files
    carry their topology and do not use it.
    """
    suffix = _suffix(path, READ_SUFFIXES, "read")
    from fabkit.io.validate import check_regular_file

    check_regular_file(path)  # a directory, pipe or device is refused by what it is; the size limit
    if suffix == ".svg":
        from fabkit.io.svg import read_svg

        return read_svg(path, tolerance=tolerance)
    if suffix in (".cp", ".opx"):
        from fabkit.io.oripa import read_oripa

        return read_oripa(path, tolerance=tolerance)
    from fabkit.io.fold import read_folded

    cp, states = read_folded(path)
    from fabkit.planar import check_faces_against_graph

    check_faces_against_graph(cp, where=str(path))  # each face the edges bound, listed once
    return Motion.from_states(states) if states else cp


def read_crease_pattern(path: PathLike, *, tolerance: float | None = None, to_fold: bool = True) -> CreasePattern:
    """The flat crease pattern of a FOLD, SVG or ORIPA file.

    ``to_fold`` (default; this is what ``fabkit fold`` reads with) refuses
    slits whose sides share vertices, which no solver can open
    (:func:`fabkit.io.fold.refuse_shared_slits`); ``read`` takes them.
    """
    obj = read(path, tolerance=tolerance)
    cp = obj.crease_pattern if isinstance(obj, Motion) else obj
    if to_fold:
        from fabkit.io.fold import refuse_shared_slits

        refuse_shared_slits(cp, where=str(path))
    return cp


def write(path: PathLike, obj: CreasePattern | FoldedState | Motion) -> None:
    """Write by suffix: .fold (pattern or folded), .svg and .cp (pattern), .obj/.stl (mesh, final state)."""
    suffix = _suffix(path, WRITE_SUFFIXES, "write")
    cp = obj if isinstance(obj, CreasePattern) else obj.crease_pattern
    state = obj.final if isinstance(obj, Motion) else obj
    if suffix == ".fold":
        from fabkit.io import fold

        if isinstance(obj, CreasePattern):
            fold.write_crease_pattern(path, obj)
        else:
            fold.write_folded(path, obj)
    elif suffix == ".svg":
        from fabkit.io.svg import write_svg

        write_svg(cp, path)
    elif suffix == ".cp":
        from fabkit.io.oripa import write_cp

        write_cp(path, cp)
    else:
        from fabkit.io import mesh

        (mesh.write_obj if suffix == ".obj" else mesh.write_stl)(path, state)

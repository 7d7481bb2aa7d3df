"""Soft folding (Zhu, Igarashi, Mitani 2013): sharp and soft folds on a flat sheet to a 3D shape.

Pipeline: a :class:`FoldMap` (sheet, holes, fold hints with magnitude and
sharpness, stitches, pins) is meshed by a quality constrained Delaunay
triangulation (:mod:`~fabkit.softfold.mesh`); hints become a *fold field*,
one folding operation ``F(alpha, theta)`` per vertex (box filter for soft
hints, fold summation where they overlap: :mod:`~fabkit.softfold.field`,
:mod:`~fabkit.softfold.operations`; exact clipping of triangles to fold
regions: :mod:`~fabkit.softfold.clipping`; soft hints scaled to bend by
their magnitude: :mod:`~fabkit.softfold.calibration`); the local folds of the one-rings are
assembled by linear rotation-invariant coordinates
(:mod:`~fabkit.softfold.globalfold`); optionally relaxed by shape matching
and measured (:mod:`~fabkit.softfold.post`).

Typical use::

    from fabkit.softfold import read_fold_map, softfold, write_result
    result = softfold(read_fold_map("map.json"), post=True)
    write_result("out.fold", result)

For interactive use, :class:`SoftFolder` prepares a map once and folds it
again for new magnitudes in milliseconds; :class:`SoftFoldSession` keeps
its factorizations and pair rotations for slider-speed changes of one hint.
"""

from fabkit.softfold.foldmap import FoldHint, FoldMap, Pin, Stitch, fold_map_dict, parse_fold_map, read_fold_map
from fabkit.softfold.operations import fold_difference, fold_points, fold_sum
from fabkit.softfold.pipeline import SoftFolder, SoftFoldResult, edge_fold_angles, softfold, write_report, write_result
from fabkit.softfold.post import SurfaceMeasures
from fabkit.softfold.session import SoftFoldSession, SoftFoldState

__all__ = [
    "FoldHint",
    "FoldMap",
    "Pin",
    "SoftFoldResult",
    "SoftFoldSession",
    "SoftFoldState",
    "SoftFolder",
    "Stitch",
    "SurfaceMeasures",
    "edge_fold_angles",
    "fold_difference",
    "fold_map_dict",
    "fold_points",
    "fold_sum",
    "parse_fold_map",
    "read_fold_map",
    "softfold",
    "write_report",
    "write_result",
]

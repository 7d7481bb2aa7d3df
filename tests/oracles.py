"""Polygon overlay for test oracles, robust where GEOS's floating overlay is not.

GEOS (3.13 and 3.14 alike) can return a wrong overlay without raising when two
polygons share an edge to within rounding: the difference of a polygon lying
inside another, along one of its edges, came back as the whole polygon. Snap
rounding (``grid_size``) is fully robust, so oracles overlay on a grid far
finer than any tolerance they test.
"""

from __future__ import annotations

import numpy as np
import shapely

GRID_FRACTION = 1e-12
"""Grid step of the snap-rounded overlay, as a fraction of the largest coordinate.

(Relative to the coordinates, not the extent: a grid far below a coordinate's
rounding would overflow the snap-rounder's exact range.)"""


def _grid(*geoms: shapely.Geometry) -> float:
    shown = [g for g in geoms if not g.is_empty]
    if not shown:
        return GRID_FRACTION
    x0, y0, x1, y1 = shapely.total_bounds(shown)
    return GRID_FRACTION * max(abs(x0), abs(y0), abs(x1), abs(y1), 1.0)


def area_outside(a: shapely.Geometry, b: shapely.Geometry) -> float:
    """Area of ``a`` not covered by ``b`` (snap-rounded overlay)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # GEOS's own flags on slivers
        return float(shapely.difference(a, b, grid_size=_grid(a, b)).area)


def area_between(a: shapely.Geometry, b: shapely.Geometry) -> float:
    """Area of the symmetric difference of ``a`` and ``b`` (snap-rounded overlay)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # GEOS's own flags on slivers
        return float(shapely.symmetric_difference(a, b, grid_size=_grid(a, b)).area)

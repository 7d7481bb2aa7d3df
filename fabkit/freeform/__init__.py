"""Freeform origami (Tachi): shape a pattern while it stays developable, flat-foldable
and rigid-foldable; repair drawings that are almost, but not exactly, foldable.

* :func:`build_mesh` - the pattern split into triangles, with every constraint's index arrays.
* :class:`System` - residual and sparse Jacobian of developability ``G``, flat-foldability
  ``F``, planarity, and optional pins, planes, glue, mirror pairs, edge lengths.
* :func:`project`, :func:`step`, :func:`run` - Newton onto the constraints, one
  constrained step ``dX = -C^+ r + (I - C^+ C) dX0``, a driven run of steps.
* drivers: :func:`drag_driver`, :func:`fold_driver`, :func:`surface_driver` (sphere,
  cylinder, hypar, hyperboloid in :mod:`fabkit.freeform.targets`).
* :func:`repair` - an exactly flat- and rigid-foldable pattern nearest a drawing;
  :func:`develop` - the crease pattern of a designed folded state.
* :func:`design` - start, drive and develop in one call (what ``fabkit freeform`` runs).
* :mod:`fabkit.freeform.bounds` - fold-angle ranges and M/V signs as active-set
  inequalities (:func:`sign_bounds`, ``run(..., bounds=)``).
* :mod:`fabkit.freeform.examples` - generalized Ron Resch (glued tucks), waterbomb,
  crumpled paper.
"""

from fabkit.freeform.constraints import Options, System, make_options
from fabkit.freeform.mesh import FreeformMesh, build_mesh
from fabkit.freeform.design import Design, design, parse_drag
from fabkit.freeform.repair import Repair, align, develop, exact_start, repair, start_state
from fabkit.freeform.targets import KINDS, Surface, parse_surface, surface_driver, surface_energy
from fabkit.freeform.bounds import AngleBounds, bounded_step, sign_bounds
from fabkit.freeform.examples import Example, crumpled, grid_sheet, resch_design, waterbomb_design
from fabkit.freeform.solve import (
    NotConverged,
    StepLog,
    drag_driver,
    fold_driver,
    project,
    polish,
    rigidity_nullity,
    run,
    step,
    tangent,
)

__all__ = [
    "AngleBounds",
    "sign_bounds",
    "bounded_step",
    "Example",
    "resch_design",
    "waterbomb_design",
    "crumpled",
    "grid_sheet",
    "FreeformMesh",
    "build_mesh",
    "Options",
    "System",
    "make_options",
    "NotConverged",
    "StepLog",
    "project",
    "step",
    "run",
    "tangent",
    "drag_driver",
    "fold_driver",
    "rigidity_nullity",
    "polish",
    "Repair",
    "repair",
    "develop",
    "align",
    "start_state",
    "exact_start",
    "Design",
    "design",
    "parse_drag",
    "KINDS",
    "Surface",
    "parse_surface",
    "surface_driver",
    "surface_energy",
]

"""Compliant folding: a bar-and-hinge model (Schenk & Guest; Filipov, Liu, Tachi, Schenk &
Paulino 2017; Liu & Paulino 2017) solved statically by load stepping and Newton's method.

For patterns that are not rigidly foldable: facets may stretch and bend a little, and
the result says where (per-face strain, per-crease angle error).

* :func:`fold` - same inputs and output as :func:`fabkit.rigid.fold`, a
  :class:`CompliantMotion` (a :class:`~fabkit.model.Motion` with strain).
* :class:`Stiffness`, :func:`preset` - material parameters (paper, cardboard, plywood).
* :mod:`fabkit.compliant.dihedral` - fold angle, gradient and Hessian of a hinge.
"""

from fabkit.compliant.materials import PRESETS, Stiffness, preset
from fabkit.compliant.motion import CompliantMotion, fold, motion_report

__all__ = ["fold", "CompliantMotion", "Stiffness", "preset", "PRESETS", "motion_report"]

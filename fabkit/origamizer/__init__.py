"""Origamizer (Tachi 2010): a polyhedral disk surface -> a crease pattern with tucks hidden behind.

Layers: :mod:`~fabkit.origamizer.mesh` (read, check, cut to a disk),
:mod:`~fabkit.origamizer.layout` (tuck angles and widths by two linear steps),
:mod:`~fabkit.origamizer.crease_pattern` (faces, edge- and vertex-tucking molecules),
:mod:`~fabkit.origamizer.folded` (faces in 3D, tucks behind, penetration check).
"""

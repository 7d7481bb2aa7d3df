"""B-rep solids of plies (build123d / OpenCascade), assemblies, STEP and CadQuery.

Each ply piece is built directly as a polyhedron with planar faces that share
their edges (no sewing); a ply of several pieces (a tapered ply whose
combinatorics change within its thickness) is their fusion. Every solid is
built on its own, so that a STEP file holds one product per ply.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Union

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError
from fabkit.model import FoldedState
from thick_panels.plies import BOTTOM_COLOR, TOP_COLOR, PanelSet, Ply, Side, ply_transforms

if TYPE_CHECKING:  # pragma: no cover
    import build123d

    from thick_panels.step import StepSolid

PathLike = Union[str, os.PathLike]

CADQUERY_HINT = "pip install 'fabkit[cadquery]'"


def face_normals(vertices: NDArray[np.float64], faces: list[list[int]]) -> NDArray[np.float64]:
    """Unit outward normals (F, 3) of planar faces (vertex loops) by Newell's method."""
    k = max(len(f) for f in faces)
    idx = np.array([f + [f[-1]] * (k - len(f)) for f in faces])  # repeated last vertex adds nothing
    p = vertices[idx]
    n = np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)
    return n / np.linalg.norm(n, axis=1)[:, None]


def polyhedron_solid(vertices: NDArray[np.float64], faces: list[list[int]], *, orient: bool = False) -> Any:
    """An OCP ``TopoDS_Solid`` from a closed polyhedron.

    Faces are vertex loops counter-clockwise seen from outside; each becomes a
    planar face on its exact plane, and neighbouring faces share their edges,
    so no sewing is needed. ``orient`` re-orients the shell by classification
    (only needed when the loops' orientation is not known).
    """
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import (
        BRepBuilderAPI_MakeEdge,
        BRepBuilderAPI_MakeFace,
        BRepBuilderAPI_MakeVertex,
        BRepBuilderAPI_MakeWire,
    )
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    normals = face_normals(vertices, faces).tolist()
    points = [gp_Pnt(*p) for p in vertices.tolist()]
    occ_vertices = [BRepBuilderAPI_MakeVertex(p).Vertex() for p in points]
    edges: dict[tuple[int, int], Any] = {}
    builder = BRep_Builder()
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    for loop, n in zip(faces, normals):
        wire = BRepBuilderAPI_MakeWire()
        for a, b in zip(loop, loop[1:] + loop[:1]):
            key = (a, b) if a < b else (b, a)
            edge = edges.get(key)
            if edge is None:
                edge = edges[key] = BRepBuilderAPI_MakeEdge(occ_vertices[key[0]], occ_vertices[key[1]]).Edge()
            wire.Add(edge)
        plane = gp_Pln(points[loop[0]], gp_Dir(*n))
        builder.Add(shell, BRepBuilderAPI_MakeFace(plane, wire.Wire(), True).Face())
    solid = TopoDS_Solid()
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    if orient:
        from OCP.BRepLib import BRepLib

        BRepLib.OrientClosedSolid_s(solid)
    return solid


def ply_shape(ply: Ply) -> Any:
    """The ply as an OCP solid in the flat frame (pieces fused when there are several)."""
    pieces = [polyhedron_solid(v, f) for v, f in ply.pieces]
    if len(pieces) == 1:
        return pieces[0]
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
    from OCP.TopTools import TopTools_ListOfShape

    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(pieces[0])
    for p in pieces[1:]:
        tools.Append(p)
    fuse = BRepAlgoAPI_Fuse()
    fuse.SetArguments(args)
    fuse.SetTools(tools)
    fuse.Build()
    unify = ShapeUpgrade_UnifySameDomain(fuse.Shape(), True, True, True)
    unify.Build()
    return unify.Shape()


def _color(side: Side) -> "build123d.Color":
    from build123d import Color

    return Color(TOP_COLOR if side is Side.TOP else BOTTOM_COLOR)


def _wrap(shape: Any, label: str, side: Side) -> "build123d.Solid":
    from build123d import Compound, Solid
    from OCP.TopAbs import TopAbs_SOLID

    if shape.ShapeType() == TopAbs_SOLID:
        return Solid(shape, label=label, color=_color(side))
    solids = Compound(shape).solids()
    if len(solids) == 1:
        return Solid(solids[0].wrapped, label=label, color=_color(side))
    raise InputError(f"ply {label} did not fuse into one solid ({len(solids)} pieces)")  # pragma: no cover


def ply_solids(panel_set: PanelSet) -> list["build123d.Solid"]:
    """Every ply as a build123d Solid in the flat frame, labelled ``P012-top`` and coloured by side."""
    return [_wrap(ply_shape(p), p.label, p.side) for p in panel_set.plies]


def _location(rot: NDArray, trans: NDArray) -> "build123d.Location":
    from build123d import Location
    from OCP.gp import gp_Trsf

    trsf = gp_Trsf()
    r, t = rot, trans
    trsf.SetValues(
        float(r[0, 0]), float(r[0, 1]), float(r[0, 2]), float(t[0]),
        float(r[1, 0]), float(r[1, 1]), float(r[1, 2]), float(t[1]),
        float(r[2, 0]), float(r[2, 1]), float(r[2, 2]), float(t[2]),
    )
    return Location(trsf)


def placed_solids(panel_set: PanelSet, state: FoldedState | None = None) -> list["build123d.Solid"]:
    """Every ply placed in ``state`` (geometry moved, so each solid stands alone)."""
    rot, trans = ply_transforms(panel_set, state)
    out = []
    for i, ply in enumerate(panel_set.plies):
        # move the vertices before building: exact planes, and every solid its own product
        pieces = [(v @ rot[i].T + trans[i], f) for v, f in ply.pieces]
        if len(pieces) == 1:
            shape = polyhedron_solid(*pieces[0])
        else:
            shape = ply_shape(ply)
            from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform

            loc = _location(rot[i], trans[i])
            shape = BRepBuilderAPI_Transform(shape, loc.wrapped.Transformation(), True).Shape()
        out.append(_wrap(shape, ply.label, ply.side))
    return out


def assembly(panel_set: PanelSet, state: FoldedState | None = None, label: str = "panels") -> "build123d.Compound":
    """A build123d Compound (assembly) of every ply placed in ``state``, one child per ply."""
    from build123d import Compound

    return Compound(children=placed_solids(panel_set, state), label=label)


class _NeedsFusion(Exception):
    """A ply of several pieces: the direct STEP writer cannot take it."""


def step_solids(panel_set: PanelSet, rot: NDArray, trans: NDArray, a: int, b: int) -> list["StepSolid"]:
    """Plies ``a..b-1`` placed by ``rot`` (Q, 3, 3), ``trans`` (Q, 3) as :class:`thick_panels.step.StepSolid`.

    Vertical-sided plies whose far face is one polygon of one layer (the usual
    two-ply panel) are built together, by vertex count; the others from their
    :attr:`~thick_panels.plies.Ply.pieces`.

    Raises:
        _NeedsFusion: a ply has several pieces (its fusion needs OpenCascade).
    """
    from thick_panels.step import StepSolid

    out: list[StepSolid | None] = [None] * (b - a)
    batched = _vertical_prisms(panel_set, rot, trans, a, b)
    for i in range(a, b):
        ply = panel_set.plies[i]
        colour = 0 if ply.side is Side.TOP else 1
        if i in batched:
            v, f = batched[i]
        else:
            if len(ply.pieces) != 1:
                raise _NeedsFusion(ply.label)
            (v, f), = ply.pieces
            v = v @ rot[i].T + trans[i]
        out[i - a] = StepSolid(v, f, ply.label, colour)
    return out  # type: ignore[return-value]


def _vertical_prisms(panel_set: PanelSet, rot: NDArray, trans: NDArray, a: int, b: int) -> dict[int, tuple]:
    """Placed prisms ``{ply: (vertices (2n, 3), faces)}`` of the vertical plies ``a..b-1`` whose far face
    is one cycle of one layer and has no coincident corners: :attr:`Ply.pieces`' prism, vectorised."""
    groups: dict[tuple[int, bool], list[int]] = {}
    for i in range(a, b):
        ply = panel_set.plies[i]
        wave = ply.wavefront
        if not ply.vertical or len(wave.layers) != 1 or len(wave.layers[0].cycles) != 1 or wave.depth < ply.depths[1]:
            continue
        cycle = wave.layers[0].cycles[0]
        if len(cycle) != len(wave.lines.normals) or (cycle != np.arange(len(cycle))).any():
            continue
        near, far = ply.depths
        groups.setdefault((len(cycle), ply.side.sign * far > ply.side.sign * near), []).append(i)
    out: dict[int, tuple] = {}
    for (n, up), members in groups.items():
        plies = [panel_set.plies[i] for i in members]
        normals = np.stack([p.wavefront.lines.normals for p in plies])  # (K, n, 2)
        depth = np.array([p.depths[1] for p in plies])[:, None]
        c = np.stack([p.wavefront.lines.offsets for p in plies]) + np.stack([p.wavefront.lines.speeds for p in plies]) * depth
        n1, c1 = np.concatenate((normals[:, -1:], normals[:, :-1]), axis=1), np.concatenate((c[:, -1:], c[:, :-1]), axis=1)
        det = n1[..., 0] * normals[..., 1] - n1[..., 1] * normals[..., 0]
        x = (c1 * normals[..., 1] - c * n1[..., 1]) / det
        y = (n1[..., 0] * c - normals[..., 0] * c1) / det  # the far face (as Lines.vertices)
        sign = np.array([p.side.sign for p in plies], dtype=np.float64)
        z0 = sign * np.array([p.depths[0] for p in plies])
        z1 = sign * depth[:, 0]
        verts = np.concatenate([
            np.stack([x, y, np.broadcast_to(z0[:, None], x.shape)], axis=-1),
            np.stack([x, y, np.broadcast_to(z1[:, None], x.shape)], axis=-1),
        ], axis=1)  # (K, 2n, 3)
        scale = np.maximum(np.ptp(verts[..., :2], axis=1).max(axis=1), 1e-300)
        ring = verts[:, :n]
        step = np.concatenate((ring[:, 1:], ring[:, :1]), axis=1) - ring
        distinct = (np.einsum("kij,kij->ki", step, step) > ((1e-9 * scale) ** 2)[:, None]).all(axis=1)
        distinct &= np.abs(z1 - z0) > 0
        idx = np.asarray(members)
        placed = np.einsum("kij,kvj->kvi", rot[idx], verts) + trans[idx][:, None, :]
        lo, hi = list(range(n)), list(range(n, 2 * n))
        sides = [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
        faces = [lo[::-1], hi] + sides if up else [lo, hi[::-1]] + [s[::-1] for s in sides]
        for k in np.flatnonzero(distinct).tolist():
            out[members[k]] = (placed[k], faces)
    return out


def export_step(
    panel_set: PanelSet,
    state: FoldedState | None,
    path: PathLike,
    *,
    label: str = "panels",
    write_pcurves: bool = False,
    writer: str = "auto",
    workers: int | None = None,
) -> None:
    """Write the assembly at ``state`` to a STEP file (one product per ply, named and coloured), atomically.

    ``writer``: ``"direct"`` formats the polyhedral B-reps itself, chunks of
    plies in ``workers`` processes (:mod:`thick_panels.step`; ``workers=1``
    is the serial fallback); ``"occt"`` builds OpenCascade solids and uses
    its STEP writer (about 5 ms a ply); ``"auto"`` (default) is direct unless
    a ply has several pieces (a fusion). ``write_pcurves`` (OpenCascade only)
    adds the faces' parametric edge curves; they are optional in STEP and
    every face here is planar, so they are left out by default.
    """
    from fabkit.io.atomic import atomic_path

    target = os.fspath(path)
    if not target.lower().endswith((".step", ".stp")):
        raise InputError("STEP files end in .step or .stp", where=target)
    if writer not in ("auto", "direct", "occt"):
        raise InputError(f"STEP writer must be 'auto', 'direct' or 'occt', not {writer!r}")
    if writer != "occt":
        from functools import partial

        from thick_panels.step import write_step

        rot, trans = ply_transforms(panel_set, state)
        try:
            with atomic_path(target) as tmp:
                write_step(len(panel_set.plies), partial(step_solids, panel_set, rot, trans), tmp, name=label,
                           colours=(TOP_RGB, BOTTOM_RGB), workers=workers)
            return
        except _NeedsFusion as err:
            if writer == "direct":
                raise InputError(f"ply {err} has several pieces and needs OpenCascade's fusion: "
                                 "use writer='occt' or 'auto'") from None
    from build123d import export_step as b3d_export_step

    compound = assembly(panel_set, state, label)
    with atomic_path(target) as tmp:
        if not b3d_export_step(compound, str(tmp), write_pcurves=write_pcurves):
            raise InputError("OpenCascade could not write the STEP file", where=target)


def to_cadquery(panel_set: PanelSet, state: FoldedState | None = None, name: str = "panels") -> Any:
    """A ``cadquery.Assembly`` of every ply placed in ``state``.

    Raises:
        ImportError: cadquery is not installed (the ``[cadquery]`` extra).
    """
    try:
        import cadquery as cq
    except ImportError as err:
        raise ImportError(f"to_cadquery needs CadQuery: {CADQUERY_HINT}") from err
    result = cq.Assembly(name=name)
    for solid, ply in zip(placed_solids(panel_set, state), panel_set.plies):
        color = cq.Color(*(TOP_RGB if ply.side is Side.TOP else BOTTOM_RGB))
        result.add(cq.Solid(solid.wrapped), name=ply.label, color=color)
    return result


def _rgb(hex_color: str) -> tuple[float, float, float]:
    h = hex_color.lstrip("#")
    return tuple(int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


TOP_RGB = _rgb(TOP_COLOR)
BOTTOM_RGB = _rgb(BOTTOM_COLOR)

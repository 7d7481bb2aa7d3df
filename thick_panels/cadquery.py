"""fabkit inside CadQuery: thick origami as a ``cq.Assembly`` and as a Workplane plugin.

Importing this module registers ``cq.Workplane.thickOrigami`` (CadQuery's plugin
convention: a function attached to ``Workplane`` that returns ``self.newObject(...)``)::

    import cadquery as cq
    import thick_panels.cadquery  # noqa: F401  (or fabkit.cadquery)

    plies = cq.Workplane("XY").thickOrigami("miura", thickness=3.0, percent=60)
    cq.exporters.export(plies, "miura.step")
    thick_origami_assembly("miura", thickness=3.0).save("miura.glb")

Needs CadQuery (``pip install 'fabkit[cadquery]'``). Patterns are anything
:data:`thick_panels.cad.PatternLike` names; the solids are the same as
:class:`thick_panels.cad.ThickOrigami`'s (built by :func:`thick_panels.cad.build_thick`).
"""

from __future__ import annotations

from thick_panels.brep import BOTTOM_RGB, CADQUERY_HINT, TOP_RGB
from thick_panels.cad import PatternLike, ThickBuild, build_thick
from thick_panels.plies import Side, Style

try:
    import cadquery as cq
except ImportError as err:  # pragma: no cover - the [cadquery] extra
    raise ImportError(f"thick_panels.cadquery needs CadQuery: {CADQUERY_HINT}") from err


def ply_solids(build: ThickBuild) -> list["cq.Solid"]:
    """The plies placed in the build's state as CadQuery Solids (``panel_set.plies`` order)."""
    return [cq.Solid(s.wrapped) for s in build.solids()]


def assembly_of(build: ThickBuild, name: str = "thick origami") -> "cq.Assembly":
    """A ``cq.Assembly`` with one part per ply, named by ply (``P003-top``) and coloured by side."""
    result = cq.Assembly(name=name)
    for solid, ply in zip(ply_solids(build), build.panel_set.plies):
        rgb = TOP_RGB if ply.side is Side.TOP else BOTTOM_RGB
        result.add(solid, name=ply.label, color=cq.Color(*rgb))
    return result


def thick_origami_assembly(
    pattern: PatternLike,
    thickness: float,
    *,
    percent: float | None = None,
    style: Style | str = Style.TWO_PLY,
    hinge: float = 0.0,
    frames: int = 20,
    name: str = "thick origami",
) -> "cq.Assembly":
    """Thick origami as a ``cq.Assembly`` of named, coloured plies (arguments as :func:`build_thick`).

    Save it with CadQuery's own exporters: ``.save("x.step")``, ``"x.stl"``, ``"x.glb"``, ``"x.gltf"``.
    """
    build = build_thick(pattern, thickness, percent=percent, style=style, hinge=hinge, frames=frames)
    return assembly_of(build, name)


def thick_origami(
    self: "cq.Workplane",
    pattern: PatternLike,
    thickness: float,
    *,
    percent: float | None = None,
    style: Style | str = Style.TWO_PLY,
    hinge: float = 0.0,
    frames: int = 20,
    combine: bool | str = False,
    clean: bool = True,
) -> "cq.Workplane":
    """``Workplane.thickOrigami``: the plies of a folded pattern at each point on the stack.

    The pattern's own frame (its flat sheet in x-y, folding toward +z) is placed on the
    workplane, at each point on the stack (the workplane's origin when the stack is empty),
    like ``Workplane.box``. The result holds one Solid per ply (``panel_set.plies`` order,
    then point by point); ``combine`` True or ``"a"`` fuses them with the solid in the chain,
    ``"cut"`` or ``"s"`` cuts them from it (``clean`` then cleans the result), as for ``box``.
    Arguments as :func:`thick_panels.cad.build_thick`.
    """
    build = build_thick(pattern, thickness, percent=percent, style=style, hinge=hinge, frames=frames)
    compound = cq.Compound.makeCompound(ply_solids(build))
    placed = self.eachpoint(lambda loc: compound.moved(loc), useLocalCoordinates=True)
    solids = [s for c in placed.vals() for s in c.Solids()]
    if combine:
        return self._combineWithBase(solids, combine, clean=clean)
    return self.newObject(solids)


def register() -> None:
    """Attach :func:`thick_origami` to ``cq.Workplane`` as ``thickOrigami`` (done on import)."""
    cq.Workplane.thickOrigami = thick_origami  # type: ignore[attr-defined]


register()

__all__ = ["assembly_of", "ply_solids", "register", "thick_origami", "thick_origami_assembly"]

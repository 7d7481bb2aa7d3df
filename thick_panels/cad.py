"""fabkit inside build123d: thick origami as a part object, its plies, its crease pattern as a sketch.

::

    from build123d import BuildPart, Box, Align, Mode
    from thick_panels.cad import ThickOrigami, crease_sketch

    with BuildPart() as vault:
        Box(200, 120, 6, align=(Align.MIN, Align.MIN, Align.MAX))
        ThickOrigami(("miura", {"rows": 3, "cols": 4}), thickness=3.0, percent=60,
                     align=(Align.MIN, Align.MIN, Align.MIN))

:class:`ThickOrigami` is a build123d ``BasePartObject``: inside ``with BuildPart():`` it
is combined with the part by ``mode`` after ``align`` and ``rotation`` (and the
builder's ``Locations``), exactly like ``Box``; outside a builder it is a plain
``Part``. Its :attr:`~ThickOrigami.plies` are the same solids, each labelled with
its ply (``P003-top``) and coloured by side; :meth:`~ThickOrigami.compound` is
them as a ``Compound`` assembly (for STEP or a viewer). Objects are values: a
changed parameter is a new object (:meth:`~ThickOrigami.with_changes`).

:func:`crease_sketch` is the flat sheet as a ``Face`` (outline with holes) and its
creases as labelled ``Edge`` s, for users who cut or engrave it themselves.

The import arrow is ``cutfiles -> thick_panels -> fabkit``: this module lives in
thick_panels; ``fabkit.cad`` re-exports it lazily.
"""

from __future__ import annotations

import base64
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

import numpy as np
from build123d import Align, BasePartObject, Color, Compound, Edge, Face, Mode, Part, Solid, Wire

from fabkit.errors import InputError
from fabkit.model import CreasePattern, FoldedState, Motion
from thick_panels.plies import BOTTOM_COLOR, TOP_COLOR, PanelSet, Side, Style, build_panels

PatternLike = Union[CreasePattern, Motion, FoldedState, str, os.PathLike, tuple[str, Mapping[str, Any]]]
"""What a pattern argument may be: a :class:`CreasePattern` (folded by the rigid solver), a
:class:`Motion` or :class:`FoldedState` (used as they are), a generator name (``"miura"``), a
generator name with its options (``("miura", {"rows": 2, "cols": 2})``), or the path of a
FOLD / SVG / ORIPA file (``fabkit.io.read``: a folded FOLD gives its motion)."""

DEFAULT_PERCENT = 70.0
"""Percent folded when a crease pattern is given without one (flat-foldable patterns cannot
be thick at 100 %)."""

HOLE_AREA_FRACTION = 1e-9
"""Gaps between faces with less than this share of the sheet's area are rounding, not holes."""

VIEWER_HINT = "pip install 'fabkit[viewer]'"
"""How to install OCP CAD Viewer (``ocp_vscode``) for :func:`show`."""


# ------------------------------------------------------------------ patterns
def resolve_pattern(pattern: PatternLike) -> CreasePattern | Motion | FoldedState:
    """The crease pattern, motion or folded state a :data:`PatternLike` names.

    Raises:
        InputError: an unknown generator name (listing the known ones), options the
            generator does not take, a file that cannot be read, or another type.
    """
    if isinstance(pattern, (CreasePattern, Motion, FoldedState)):
        return pattern
    from fabkit.patterns import GENERATORS

    if isinstance(pattern, tuple):
        if len(pattern) != 2 or not isinstance(pattern[0], str) or not isinstance(pattern[1], Mapping):
            raise InputError("a generated pattern is (name, {option: value}), e.g. ('miura', {'rows': 2})")
        return _generate(GENERATORS, pattern[0], dict(pattern[1]))
    if isinstance(pattern, str) and pattern in GENERATORS:
        return _generate(GENERATORS, pattern, {})
    if isinstance(pattern, (str, os.PathLike)):
        path = os.fspath(pattern)
        if not Path(path).suffix:
            raise InputError(
                f"{path!r} is neither a generator ({', '.join(GENERATORS)}) nor a file with a suffix",
                where=path,
            )
        from fabkit.io import read

        return read(path)
    raise InputError(
        f"cannot make a pattern of a {type(pattern).__name__}: give a CreasePattern, Motion, FoldedState, "
        "a generator name (optionally with options), or a file path"
    )


def _generate(generators: Mapping[str, Any], name: str, options: dict[str, Any]) -> CreasePattern:
    if name not in generators:
        raise InputError(f"unknown pattern generator {name!r}; use one of {', '.join(generators)}")
    try:
        return generators[name](**options)
    except TypeError as err:  # an option the generator does not take
        raise InputError(f"pattern {name!r}: {err}") from None


def crease_pattern_of(pattern: PatternLike) -> CreasePattern:
    """The flat crease pattern of anything :func:`resolve_pattern` takes."""
    obj = resolve_pattern(pattern)
    return obj if isinstance(obj, CreasePattern) else obj.crease_pattern


# ------------------------------------------------------------ the thick form
@dataclass(frozen=True, eq=False)
class ThickBuild:
    """Thick panels of a pattern and the state they are placed in.

    Attributes:
        panel_set: the volume-trimmed plies (flat frame, mm).
        state: the folded state they are placed in.
        motion: the motion they are trimmed for (None when a single state was given).
        percent: the state's percent (nan when unknown).
    """

    panel_set: PanelSet
    state: FoldedState
    motion: Motion | None
    percent: float

    def solids(self) -> list[Solid]:
        """Every ply placed in :attr:`state`, labelled and coloured (build123d Solids)."""
        from thick_panels.brep import placed_solids
        from thick_panels.panels import PANEL_TOLERANCE_MM, panel_tolerance

        with panel_tolerance(PANEL_TOLERANCE_MM):  # the check was made in build_thick
            return placed_solids(self.panel_set, self.state)


def build_thick(
    pattern: PatternLike,
    thickness: float,
    *,
    percent: float | None = None,
    style: Style | str = Style.TWO_PLY,
    hinge: float = 0.0,
    frames: int = 20,
) -> ThickBuild:
    """Fold ``pattern`` to ``percent`` and trim thick panels for the motion up to there.

    A crease pattern is folded by the rigid solver (``frames`` states, default percent
    :data:`DEFAULT_PERCENT`); a motion is cut at ``percent`` (default: all of it); a folded
    state is used as it is (no ``percent``). Panels of a motion from a file must be rigid
    within :data:`thick_panels.panels.PANEL_TOLERANCE_MM`.

    Raises:
        InputError: a bad percent, thickness, hinge, style or pattern.
        InfeasibleThickness: plies too thin to trim (naming the panel and the thickness that works).
        NotRigidlyFoldable: the rigid solver cannot fold the pattern.
    """
    from thick_panels.command import motion_to_percent, panel_fit
    from thick_panels.panels import PANEL_TOLERANCE_MM, panel_tolerance

    if percent is not None and not (np.isfinite(percent) and 0 < percent <= 100):
        raise InputError(f"percent must be in (0, 100], got {percent:g}")
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 1:
        raise InputError(f"frames must be a positive integer, got {frames!r}")
    source = resolve_pattern(pattern)
    if isinstance(source, FoldedState):
        if percent is not None:
            raise InputError(
                "a folded state is already at its percent; give a crease pattern or a motion to choose one"
            )
        motion, state, fold_range = None, source, source
    else:
        if isinstance(source, CreasePattern):
            motion = motion_to_percent(source, DEFAULT_PERCENT if percent is None else percent, frames=frames)
        else:
            motion = source if percent is None else motion_to_percent(source, percent)
        state, fold_range = motion.final, motion
    with panel_tolerance(PANEL_TOLERANCE_MM):
        if motion is not None:
            panel_fit(motion, PANEL_TOLERANCE_MM)  # refuses panels that bend (compliant folds)
        cp = state.crease_pattern
        panel_set = build_panels(cp, thickness, style=style, hinge=hinge, fold_range=fold_range)
        panel_set.placements(state)  # refuses a state whose panels do not move rigidly
    percent_reached = float("nan") if state.percent is None else float(state.percent)
    return ThickBuild(panel_set, state, motion, percent_reached)


def _color(side: Side) -> Color:
    return Color(TOP_COLOR if side is Side.TOP else BOTTOM_COLOR)


class ThickOrigami(BasePartObject):
    """Part Object: thick origami, volume-trimmed plies of a folded pattern.

    Args:
        pattern (PatternLike): crease pattern, motion, folded state, generator name
            (optionally ``(name, options)``) or file path; see :data:`PatternLike`.
        thickness (float): ply thickness, mm.
        percent (float, optional): how far to fold, (0, 100]; see :func:`build_thick`.
        style (str, optional): ``"two-ply"`` (default) or ``"tapered"``.
        hinge (float, optional): hinge-layer thickness, mm. Defaults to 0.
        frames (int, optional): states of the rigid fold the plies are trimmed over. Defaults to 20.
        label (str, optional): the part's label. Defaults to ``"thick origami"``.
        rotation (RotationLike, optional): angles to rotate about axes. Defaults to (0, 0, 0)
        align (Align | tuple[Align, Align, Align] | None, optional): align MIN, CENTER,
            or MAX of the folded form's bounding box. Defaults to None (the pattern's own frame).
        mode (Mode, optional): combination mode. Defaults to Mode.ADD

    Attributes:
        build (ThickBuild): the panels and the state they are placed in.
        panel_set (PanelSet): the plies (their exact volumes: ``panel_set.volumes()``).
    """

    def __init__(
        self,
        pattern: PatternLike,
        thickness: float,
        *,
        percent: float | None = None,
        style: Style | str = Style.TWO_PLY,
        hinge: float = 0.0,
        frames: int = 20,
        label: str = "thick origami",
        rotation: Any = (0, 0, 0),
        align: Align | tuple[Align, Align, Align] | None = None,
        mode: Mode = Mode.ADD,
    ):
        build = build_thick(pattern, thickness, percent=percent, style=style, hinge=hinge, frames=frames)
        part = Part(Compound(build.solids()).wrapped, label=label)
        self.build = build
        self._arguments = dict(
            pattern=pattern, thickness=thickness, percent=percent, style=style, hinge=hinge, frames=frames,
            label=label, rotation=rotation, align=align, mode=mode,
        )
        super().__init__(part, rotation=rotation, align=align, mode=mode)

    # ------------------------------------------------------------ values
    @property
    def panel_set(self) -> PanelSet:
        return self.build.panel_set

    @property
    def thickness(self) -> float:
        return self.build.panel_set.thickness

    @property
    def percent(self) -> float:
        """Percent of the state the plies are placed in (nan when the state did not say)."""
        return self.build.percent

    def with_changes(self, **changes: Any) -> "ThickOrigami":
        """A new ThickOrigami with some arguments changed (``t.with_changes(percent=50)``).

        Inside a builder the new object is combined with it like any new object
        (pass ``mode=Mode.PRIVATE`` to only build it).
        """
        unknown = set(changes) - set(self._arguments)
        if unknown:
            raise InputError(
                f"ThickOrigami has no argument {', '.join(sorted(unknown))}; use {', '.join(self._arguments)}"
            )
        return ThickOrigami(**{**self._arguments, **changes})

    @property
    def plies(self) -> tuple[Solid, ...]:
        """The part's solids, one per ply in ``panel_set.plies`` order, labelled (``P003-top``) and
        coloured by side, placed as the part is (align, rotation, the builder's locations).

        Placed at several locations, the copies come in turn, labelled ``P003-top@1`` ....
        """
        solids = self.solids()
        plies = self.panel_set.plies
        if len(solids) % len(plies):  # pragma: no cover - the part is built from the plies
            raise InputError(f"the part holds {len(solids)} solids for {len(plies)} plies")
        copies = len(solids) // len(plies)
        out = []
        for k, solid in enumerate(solids):
            ply = plies[k % len(plies)]
            suffix = f"@{k // len(plies)}" if copies > 1 else ""
            out.append(Solid(solid.wrapped, label=ply.label + suffix, color=_color(ply.side)))
        return tuple(out)

    def compound(self) -> Compound:
        """The plies as a build123d assembly: a Compound with one labelled, coloured child per ply."""
        return Compound(children=list(self.plies), label=self.label)

    # ------------------------------------------------------------ display
    def _repr_html_(self) -> str:
        """A static picture for Jupyter: the plies in their folded state (PNG), with a caption."""
        return thick_origami_html(self.build, self.label)

    def __repr__(self) -> str:
        ps = self.panel_set
        folded = "percent not known" if np.isnan(self.percent) else f"{self.percent:.4g}%"
        return (
            f"ThickOrigami({len(ps.panels)} panels, {len(ps.plies)} plies, {ps.style.value}, "
            f"t={ps.thickness:g} mm, hinge={ps.hinge:g} mm, {folded})"
        )


def thick_origami_html(build: ThickBuild, label: str = "thick origami", width: int = 480) -> str:
    """A small self-contained HTML figure: a PNG of the plies (embedded) and a caption."""
    from html import escape

    from thick_panels.report import render_panels

    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "plies.png"
        render_panels(build.panel_set, build.state, png, width=width, supersample=1)
        data = base64.b64encode(png.read_bytes()).decode("ascii")
    ps = build.panel_set
    folded = "percent not known" if np.isnan(build.percent) else f"{build.percent:.4g}% folded"
    caption = (
        f"{escape(label)}: {len(ps.panels)} panels, {len(ps.plies)} plies ({ps.style.value}), "
        f"t = {ps.thickness:g} mm, hinge {ps.hinge:g} mm, {folded}, "
        f"{ps.volumes().sum() / 1e3:.4g} cm&sup3;"
    )
    return (
        f'<figure style="margin:0"><img alt="{escape(label)}" width="{width}" '
        f'src="data:image/png;base64,{data}"/><figcaption>{caption}</figcaption></figure>'
    )


# ------------------------------------------------------------ crease sketch
@dataclass(frozen=True, eq=False)
class CreaseSketch:
    """The flat sheet of a crease pattern for cutting or engraving (plane z = 0, pattern units).

    Attributes:
        face: the sheet: its outline, with holes (a build123d Face).
        creases: one Edge per non-boundary edge of the pattern, labelled ``E012-M`` (index and
            assignment) and coloured as ``fabkit render`` draws it.
        edge_ids: (C,) the pattern's edge index of each crease.
        assignments: (C,) their FOLD assignments.
    """

    face: Face
    creases: tuple[Edge, ...]
    edge_ids: np.ndarray
    assignments: np.ndarray

    def of(self, assignment: str) -> tuple[Edge, ...]:
        """The creases with one assignment (``"M"``, ``"V"`` ...)."""
        return tuple(e for e, a in zip(self.creases, self.assignments.tolist()) if a == assignment)

    def compound(self, label: str = "crease pattern") -> Compound:
        """Face and creases as one labelled Compound (for a viewer or an export)."""
        return Compound(children=[self.face, *self.creases], label=label)


def crease_sketch(pattern: PatternLike) -> CreaseSketch:
    """The sheet of ``pattern`` as a Face (the union of its faces) and its creases as Edges.

    Raises:
        InvalidPattern: a sheet that is not one connected piece (several outlines).
    """
    import shapely
    from shapely.geometry import Polygon

    from fabkit.errors import InvalidPattern
    from fabkit.render import EDGE_STYLES

    cp = crease_pattern_of(pattern)
    xy = cp.vertices_coords
    polys = [Polygon(xy[f[f >= 0]]) for f in cp.faces_vertices]
    sheet = shapely.union_all(polys)
    if sheet.geom_type != "Polygon":
        pieces = len(getattr(sheet, "geoms", ()))
        raise InvalidPattern(f"the sheet is {pieces} separate pieces; a crease sketch is one face")
    outer = _wire(np.asarray(sheet.exterior.coords))
    # a hole is a hole of the faces, not a sliver that rounding left between them
    real = [r for r in sheet.interiors if Polygon(r).area > HOLE_AREA_FRACTION * sheet.area]
    holes = [_wire(np.asarray(r.coords)) for r in real]
    face = Face(outer, holes)
    face.label = "sheet"
    keep = np.flatnonzero(cp.edges_assignment != "B")
    ev = cp.edges_vertices[keep]
    creases = []
    for e, (a, b), kind in zip(keep.tolist(), ev.tolist(), cp.edges_assignment[keep].tolist()):
        edge = Edge.make_line((*xy[a], 0.0), (*xy[b], 0.0))
        edge.label = f"E{e:03d}-{kind}"
        style = EDGE_STYLES.get(kind)
        if style is not None:
            edge.color = Color(style.color)
        creases.append(edge)
    return CreaseSketch(face, tuple(creases), keep, cp.edges_assignment[keep].copy())


def _wire(ring: np.ndarray) -> Wire:
    """A closed polyline wire of a shapely ring (first point repeated at the end)."""
    pts = [(float(x), float(y), 0.0) for x, y in ring[:-1]]
    return Wire.make_polygon(pts, close=True)


# ------------------------------------------------------------------ viewer
def viewable(obj: Any) -> Any:
    """What a viewer should be given for ``obj``: an assembly for fabkit objects, else ``obj``."""
    if isinstance(obj, ThickOrigami):
        return obj.compound()
    if isinstance(obj, CreaseSketch):
        return obj.compound()
    if isinstance(obj, ThickBuild):
        return Compound(children=obj.solids(), label="thick origami")
    if isinstance(obj, PanelSet):
        from thick_panels.brep import assembly

        return assembly(obj)
    return obj


def show(*objs: Any, **kwargs: Any) -> Any:
    """Show objects in OCP CAD Viewer (``ocp_vscode.show``), fabkit objects as labelled assemblies.

    Other objects (build123d or cadquery shapes) pass through; ``kwargs`` go to ``ocp_vscode.show``.

    Raises:
        ImportError: ocp_vscode is not installed (the ``[viewer]`` extra).
    """
    try:
        import ocp_vscode
    except ImportError as err:
        raise ImportError(f"show() needs OCP CAD Viewer (ocp_vscode): {VIEWER_HINT}") from err
    return ocp_vscode.show(*(viewable(o) for o in objs), **kwargs)


__all__ = [
    "DEFAULT_PERCENT",
    "CreaseSketch",
    "PatternLike",
    "ThickBuild",
    "ThickOrigami",
    "build_thick",
    "crease_pattern_of",
    "crease_sketch",
    "resolve_pattern",
    "show",
    "viewable",
]

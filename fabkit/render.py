"""Pictures: crease patterns (SVG, PNG), folded states (PNG, SVG), motions (GIF).

Crease-pattern line styles (colours are :data:`EDGE_STYLES`, hex sRGB):

=====  ===========  =========  ==========================================
 FOLD  kind         colour     stroke
=====  ===========  =========  ==========================================
 M     mountain     #d62728    chain line (long dash, dot), alpha by angle
 V     valley       #1f5bd6    dashed, alpha by angle
 B     boundary     #1a1a1a    solid, thicker
 F     flat/facet   #b8b8b8    solid, thin
 U     unassigned   #d81b9c    solid
 C     cut          #1e9e3a    solid
 J     join         #e68a00    dotted
=====  ===========  =========  ==========================================

Mountain and valley strokes are as opaque as their target angle is large
(Origami Simulator convention): ``alpha = 0.35 + 0.65 |angle| / pi``. Dash
patterns are fitted to each edge so that it starts and ends on a dash; where
creases are too short on the page for dashes, they are drawn solid and the
legend says so by showing them solid too.

Folded states are drawn by orthographic projection and the painter's
algorithm (faces sorted by mean depth), Lambert-shaded from a light just
above-left of the viewer; the front of the sheet (its ``+z`` side in the flat
pattern) is :data:`FRONT_COLOR`, the back :data:`BACK_COLOR`.

matplotlib and Pillow are imported inside the functions, so ``import
fabkit.render`` stays light. Figures are ``matplotlib.figure.Figure`` objects
on an explicit Agg canvas (no pyplot, no backend switch), drawn inside
``matplotlib.rc_context`` from the default style: the caller's rcParams are
restored afterwards and the caller's style does not leak in. Every file is
written to a temporary name in its directory and renamed into place.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Callable, Iterator, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError, InvalidPattern, index_list
from fabkit.model import CreasePattern, FoldedState, Motion, face_corners

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

PathLike = Union[str, os.PathLike]
View = tuple[float, float]

# ------------------------------------------------------------------ styling
ALPHA_MIN = 0.35
"""Opacity of a mountain or valley crease with target angle 0."""

DEFAULT_VIEW: View = (35.0, -60.0)
"""(elevation, azimuth) in degrees, matplotlib's convention."""

FRONT_COLOR = "#f2dcae"
"""Warm paper: the side of the sheet that faces +z in the flat pattern."""
BACK_COLOR = "#86a9cf"
"""Steel blue: the other side."""

SHADOW: tuple[float, float, float] = (0.45, 0.42, 0.48)
"""Share of each RGB channel left on a face turned edge-on to the light (slightly cool shadows)."""


@dataclass(frozen=True)
class EdgeStyle:
    """How one FOLD assignment is drawn in a crease pattern.

    ``dashes`` is the repeating on/off pattern in multiples of the dash unit
    (empty: solid); a fitted edge ends with one more ``dashes[0]``.
    ``width`` multiplies the crease line width; ``zorder`` stacks the kinds.
    """

    label: str
    color: str
    dashes: tuple[float, ...]
    width: float
    alpha_by_angle: bool
    zorder: float


EDGE_STYLES: dict[str, EdgeStyle] = {
    "M": EdgeStyle("Mountain", "#d62728", (4.0, 1.4, 0.7, 1.4), 1.0, True, 4),
    "V": EdgeStyle("Valley", "#1f5bd6", (3.0, 2.0), 1.0, True, 3),
    "B": EdgeStyle("Boundary", "#1a1a1a", (), 1.9, False, 6),
    "F": EdgeStyle("Flat", "#b8b8b8", (), 0.55, False, 1),
    "U": EdgeStyle("Unassigned", "#d81b9c", (), 1.0, False, 2),
    "C": EdgeStyle("Cut", "#1e9e3a", (), 1.2, False, 5),
    "J": EdgeStyle("Join", "#e68a00", (0.8, 1.6), 1.0, False, 2),
}
LEGEND_ORDER = "MVBFUCJ"

FOLDED_EDGE_COLORS = {
    "M": EDGE_STYLES["M"].color,
    "V": EDGE_STYLES["V"].color,
    "B": "#3b3226",
    "U": EDGE_STYLES["U"].color,
    "C": EDGE_STYLES["C"].color,
    "J": EDGE_STYLES["J"].color,
}
"""Edge colours on folded states; F (facet) edges are not drawn there."""

_RC = {
    "svg.fonttype": "none",  # text stays text: searchable, selectable
    "svg.hashsalt": "fabkit",  # reproducible SVG ids
    "lines.scale_dashes": False,  # dash patterns in points
    "font.family": "DejaVu Sans",
    "font.size": 8.0,
    "path.simplify": False,
}

CP_SUFFIXES = (".png", ".svg")
FOLDED_SUFFIXES = (".png", ".svg")
MOTION_SUFFIXES = (".gif",)
INDEX_LIMIT = 600
"""Most vertices a crease pattern may have for ``show_indices``."""


def crease_alpha(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stroke opacity (E,) of creases with target fold angles (E,) radians."""
    ratio = np.clip(np.abs(np.asarray(angles, dtype=np.float64)) / np.pi, 0.0, 1.0)
    return ALPHA_MIN + (1.0 - ALPHA_MIN) * ratio


def scale_bar_length(extent: float) -> float:
    """A round scale-bar length: the largest 1, 2 or 5 x 10^k not above ``extent / 4``.

    ``extent`` is the sheet's width in its own unit (> 0).
    """
    if not np.isfinite(extent) or extent <= 0:
        raise InputError(f"scale bar needs a positive sheet extent, got {extent!r}")
    target = extent / 4.0
    exponent = np.floor(np.log10(target))
    for mantissa in (5.0, 2.0, 1.0):
        length = mantissa * 10.0**exponent
        if length <= target * (1 + 1e-12):
            return float(length)
    return float(10.0 ** (exponent - 1) * 5.0)  # pragma: no cover - log10 rounding only


def _format_length(length: float, unit: str) -> str:
    text = f"{length:g}"
    return text if unit in ("", "unit") else f"{text} {unit}"


def fitted_dash_scale(lengths: NDArray[np.float64], dashes: Sequence[float]) -> tuple[NDArray, NDArray]:
    """Fit a dash pattern to segments so each starts and ends on a dash.

    Args:
        lengths: (S,) segment lengths in points.
        dashes: on/off pattern (points) of one period, starting with a dash.

    Returns:
        ``(periods, scale)``, each (S,): whole periods per segment (>= 1) and
        the factor that stretches the pattern to ``periods * period + dashes[0]``.
    """
    period = float(sum(dashes))
    first = float(dashes[0])
    periods = np.maximum(1, np.rint((lengths - first) / period)).astype(np.int64)
    return periods, lengths / (periods * period + first)


# ------------------------------------------------------------ projections
def view_basis(view: View | None) -> tuple[NDArray, NDArray, NDArray]:
    """Orthonormal screen frame of a view: ``(right, up, toward)``, each (3,).

    ``view`` is ``(elevation, azimuth)`` in degrees (matplotlib's convention):
    ``toward`` points from the scene to the eye; ``right x up = toward``.
    """
    elev, azim = _check_view(view)
    e, a = np.radians(elev), np.radians(azim)
    toward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.cross(toward, right)
    return right, up, toward


def levelled_view_basis(points: NDArray[np.float64], view: View | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """The default view's frame in a world levelled to the sheet's best-fit plane.

    A solver keeps one face fixed, so a folded sheet may sit tilted in its own
    coordinates; this frame looks at it as if its best-fit plane (smallest
    principal axis of ``points`` (N, 3), turned to the +z side) were level.
    An explicit ``view`` is used as it is, in the sheet's coordinates.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    basis = view_basis(view)
    if view is not None:
        return basis  # an explicit view is in the sheet's own coordinates
    centred = points - points.mean(axis=0)
    if len(points) < 3 or not np.isfinite(centred).all():
        return basis
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    if normal[2] < 0:
        normal = -normal
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(normal, z)
    sin, cos = float(np.linalg.norm(axis)), float(normal @ z)
    if sin < 1e-12:
        return basis
    k = axis / sin
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rotation = np.eye(3) + sin * skew + (1 - cos) * skew @ skew  # takes normal to +z
    return tuple(rotation.T @ b for b in basis)  # type: ignore[return-value]


def _check_view(view: View | None) -> View:
    if view is None:
        return DEFAULT_VIEW
    try:
        elev, azim = (float(v) for v in view)
    except (TypeError, ValueError):
        raise InputError(f"view must be (elevation, azimuth) in degrees, got {view!r}") from None
    if not (np.isfinite(elev) and np.isfinite(azim)) or abs(elev) > 90:
        raise InputError(f"view elevation must be in [-90, 90] degrees and finite, got ({elev:g}, {azim:g})")
    return elev, azim


def project(points: NDArray[np.float64], basis: tuple[NDArray, NDArray, NDArray]) -> tuple[NDArray, NDArray]:
    """Orthographic projection of points (..., 3): screen xy (..., 2) and depth (...).

    Depth grows towards the eye.
    """
    right, up, toward = basis
    points = np.asarray(points, dtype=np.float64)
    return np.stack([points @ right, points @ up], axis=-1), points @ toward


def face_normals(coords: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Unit normals (F, 3) of padded faces (F, K) over points (V, 3), by Newell's method.

    The normal follows the faces' vertex order (counter-clockwise in the flat
    sheet gives +z there); non-planar polygons get their best-fit normal.
    """
    coords = np.asarray(coords, dtype=np.float64)
    valid = faces >= 0
    sizes = valid.sum(axis=1)
    safe = np.where(valid, faces, 0)
    centroid = (coords[safe] * valid[..., None]).sum(axis=1) / sizes[:, None]
    face_ids, a, b = face_corners(faces)
    pa, pb = coords[a] - centroid[face_ids], coords[b] - centroid[face_ids]
    cross = np.cross(pa, pb)
    normal = np.stack([np.bincount(face_ids, cross[:, k], minlength=len(faces)) for k in range(3)], axis=1)
    norm = np.linalg.norm(normal, axis=1)
    bad = np.flatnonzero(norm <= 1e-300)
    if len(bad):
        raise InvalidPattern(f"faces {index_list(bad)} have zero area in the folded state", faces=bad)
    return normal / norm[:, None]


def light_direction(basis: tuple[NDArray, NDArray, NDArray]) -> NDArray[np.float64]:
    """Unit direction (3,) towards the key light: in front, above and left of the eye."""
    right, up, toward = basis
    light = 0.6 * toward + 0.5 * up - 0.6 * right
    return light / np.linalg.norm(light)


def shade_faces(normals: NDArray[np.float64], basis: tuple[NDArray, NDArray, NDArray]) -> NDArray[np.float64]:
    """Two-sided Lambert colours (F, 3) in [0, 1] of faces with unit normals (F, 3).

    A face whose normal points towards the eye shows :data:`FRONT_COLOR`,
    otherwise :data:`BACK_COLOR`; the colour ``c`` becomes
    ``c * (SHADOW + (1 - SHADOW) |n . l|)`` for the light direction ``l``.
    """
    from matplotlib.colors import to_rgb

    toward = basis[2]
    front = (normals @ toward) >= 0.0
    lambert = np.abs(normals @ light_direction(basis))[:, None]
    base = np.where(front[:, None], np.array(to_rgb(FRONT_COLOR)), np.array(to_rgb(BACK_COLOR)))
    shadow = np.asarray(SHADOW)
    return np.clip(base * (shadow + (1.0 - shadow) * lambert), 0.0, 1.0)


# --------------------------------------------------------------- writing
def _check_suffix(path: PathLike, allowed: tuple[str, ...], what: str) -> tuple[Path, str]:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in allowed:
        raise InputError(
            f"{what} renders to {' or '.join(allowed)}, not {suffix or 'a name without a suffix'}",
            where=str(path),
        )
    return path, suffix


def _write_atomically(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """Run ``write`` on a temporary file beside ``path``, then move it into place.

    :func:`fabkit.io.atomic.atomic_open`: missing parent directories are made,
    the file gets the umask's permissions, and inside a run's output stage it
    appears with the run's other outputs (or not at all).
    """
    from fabkit.io.atomic import atomic_open

    with atomic_open(path, "wb") as handle:
        write(handle)
    return path


@contextlib.contextmanager
def _style() -> Iterator[None]:
    """matplotlib's default style plus fabkit's settings, restored on exit."""
    import matplotlib
    import matplotlib.style

    with matplotlib.rc_context():
        matplotlib.style.use("default")
        matplotlib.rcParams.update(_RC)
        yield


def _new_figure(width: float, height: float, dpi: float) -> "Figure":
    """A pyplot-free figure on an Agg canvas (SVG output switches canvas inside savefig)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: "Figure", path: Path, suffix: str, dpi: float) -> Path:
    fmt = suffix[1:]
    metadata = {"Date": None} if fmt == "svg" else {"Software": "fabkit"}

    def write(handle: BinaryIO) -> None:
        fig.savefig(handle, format=fmt, dpi=dpi, facecolor="white", metadata=metadata)

    return _write_atomically(path, write)


def _check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else InputError."""
    what = "a non-negative" if allow_zero else "a positive"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {what} number, got {value!r}") from None
    if not np.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        raise InputError(f"{name} must be {what} number, got {number:g}")
    return number


# --------------------------------------------------------- crease patterns
PAD_IN = 0.16
TITLE_IN = 0.38
GAP_IN = 0.12


def render_crease_pattern(
    cp: CreasePattern,
    path: PathLike,
    *,
    show_legend: bool = True,
    show_scale: bool = True,
    show_indices: bool = False,
    title: str | None = None,
    dpi: float = 200.0,
    width: float = 7.0,
) -> Path:
    """Draw a crease pattern to ``path`` (.svg or .png by suffix).

    Args:
        cp: the pattern; edges styled by assignment (see :data:`EDGE_STYLES`).
        path: output file; written atomically.
        show_legend: a legend of the kinds present, with their edge counts.
        show_scale: a scale bar of a round length in ``cp.frame_unit``.
        show_indices: vertex, edge and face indices (up to :data:`INDEX_LIMIT` vertices).
        title: text above the pattern.
        dpi: raster resolution (PNG); an SVG is resolution independent.
        width: figure width, inches.

    Returns:
        The path written.

    Raises:
        InputError: an unsupported suffix, a missing directory, a pattern
            without edges, or too many vertices for ``show_indices``.
    """
    if not isinstance(cp, CreasePattern):
        raise InputError(f"render_crease_pattern needs a CreasePattern, got {type(cp).__name__}")
    path, suffix = _check_suffix(path, CP_SUFFIXES, "a crease pattern")
    dpi, width = _check_positive("dpi", dpi), _check_positive("width", width)
    if cp.num_edges == 0:
        raise InputError("the crease pattern has no edges to draw")
    if show_indices and cp.num_vertices > INDEX_LIMIT:
        raise InputError(
            f"show_indices labels every vertex, edge and face and is limited to {INDEX_LIMIT} vertices; "
            f"this pattern has {cp.num_vertices}"
        )
    with _style():
        fig = _crease_pattern_figure(cp, dpi, width, show_legend, show_scale, show_indices, title)
        return _save(fig, path, suffix, dpi)


@dataclass(frozen=True)
class _Layout:
    """Figure geometry, inches: sheet box origin and size, figure size, units per inch."""

    fig_width: float
    fig_height: float
    box: tuple[float, float, float, float]  # left, bottom, width, height
    inch_per_unit: float


def _figure_fraction(layout: _Layout) -> tuple[float, float, float, float]:
    """The sheet box as (left, bottom, width, height) fractions of the figure."""
    left, bottom, box_w, box_h = layout.box
    return (left / layout.fig_width, bottom / layout.fig_height, box_w / layout.fig_width,
            box_h / layout.fig_height)


def _sheet_layout(extent: NDArray, width: float, footer: float, title: bool) -> _Layout:
    wx, wy = float(extent[0]), float(extent[1])
    box_w = width - 2 * PAD_IN
    box_h = box_w * wy / wx
    max_h = 1.35 * width
    if box_h > max_h:  # a tall sheet: shrink to fit and centre
        box_h = max_h
        box_w = box_h * wx / wy
    top = TITLE_IN if title else 0.0
    bottom = PAD_IN + (footer + GAP_IN if footer > 0 else 0.0)
    height = bottom + box_h + top + PAD_IN
    left = (width - box_w) / 2
    return _Layout(width, height, (left, bottom, box_w, box_h), box_w / wx)


def _crease_pattern_figure(
    cp: CreasePattern,
    dpi: float,
    width: float,
    show_legend: bool,
    show_scale: bool,
    show_indices: bool,
    title: str | None,
) -> "Figure":
    coords = cp.vertices_coords
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    extent = hi - lo
    if (extent <= 0).any():
        raise InputError(f"the crease pattern has zero extent ({extent[0]:g} x {extent[1]:g})")

    fig = _new_figure(width, width, dpi)
    # the page scale does not depend on the footer: fix it, measure the footer, then lay out
    layout = _sheet_layout(extent, width, 0.0, bool(title))
    pt_per_unit = 72.0 * layout.inch_per_unit
    styles = _edge_stroke_groups(cp, pt_per_unit)
    footer_h = 0.0
    legend = None
    if show_legend:
        bar = _scale_bar_units(extent, layout) * layout.inch_per_unit + 0.35 if show_scale else 0.0
        legend = _legend(fig, styles, width, bar)
        footer_h = legend[1]
    if show_scale:
        footer_h = max(footer_h, 0.36)
    layout = _sheet_layout(extent, width, footer_h, bool(title))  # same scale: the footer only adds height
    fig.set_size_inches(layout.fig_width, layout.fig_height)
    ax = fig.add_axes(_figure_fraction(layout))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_axis_off()
    for artist in _edge_artists(cp, styles):
        ax.add_artist(artist)
    if show_indices:
        _draw_indices(ax, cp, 72.0 * layout.inch_per_unit)
    if legend is not None:
        legend[0].set_bbox_to_anchor((layout.fig_width - PAD_IN, PAD_IN), transform=fig.dpi_scale_trans)
    if show_scale:
        _scale_bar(fig, cp, layout)
    if title:
        fig.text(
            0.5,
            1 - (PAD_IN + 0.04) / layout.fig_height,
            title,
            ha="center",
            va="top",
            fontsize=11,
            color="#1a1a1a",
        )
    return fig


@dataclass(frozen=True)
class _KindStroke:
    """How the edges of one assignment are drawn at this scale."""

    kind: str
    edges: NDArray[np.int64]  # (n,) edge ids
    linewidth: float  # points
    dash_unit: float  # points per dash unit; 0 when drawn solid
    pt_per_unit: float  # page scale: points per sheet unit

    @property
    def style(self) -> EdgeStyle:
        return EDGE_STYLES[self.kind]

    @property
    def dashed(self) -> bool:
        return self.dash_unit > 0


def _crease_linewidth(cp: CreasePattern, pt_per_unit: float) -> float:
    """Crease line width (points) from the median edge length on the page."""
    lengths = cp.edges_length[~cp.boundary_edges]
    if len(lengths) == 0:
        lengths = cp.edges_length
    median = float(np.median(lengths)) * pt_per_unit
    return float(np.clip(median / 22.0, 0.22, 1.1))


def _edge_stroke_groups(cp: CreasePattern, pt_per_unit: float) -> list[_KindStroke]:
    """One stroke per assignment present, ordered for the legend."""
    crease_lw = _crease_linewidth(cp, pt_per_unit)
    out = []
    for kind in LEGEND_ORDER:
        edges = np.flatnonzero(cp.edges_assignment == kind)
        if len(edges) == 0:
            continue
        style = EDGE_STYLES[kind]
        lw = crease_lw * style.width
        if kind == "B":
            lw = max(lw, 0.7)
        unit = 0.0
        if style.dashes:
            unit = max(1.0, 1.7 * lw)
            period = sum(style.dashes) * unit
            median = float(np.median(cp.edges_length[edges])) * pt_per_unit
            if median < period + style.dashes[0] * unit:
                unit = 0.0  # too short on the page for a legible dash pattern
        out.append(_KindStroke(kind, edges, lw, unit, pt_per_unit))
    return out


def _edge_artists(cp: CreasePattern, strokes: list[_KindStroke]) -> list[Any]:
    """One compound-path PathPatch per (kind, opacity, fitted dash scale).

    Every edge is its own subpath (move-to, line-to); dash patterns restart
    at each subpath in Agg and SVG alike, so each edge starts on a dash.
    Opacities are rounded to 1/100 and dash scales to 2 % steps; compound
    paths keep the SVG small and fast to write for 10^5 edges.
    """
    from matplotlib.colors import to_rgba
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    coords = cp.vertices_coords
    artists = []
    for stroke in strokes:
        style = stroke.style
        segments = coords[cp.edges_vertices[stroke.edges]]  # (n, 2, 2)
        n = len(segments)
        alpha = crease_alpha(cp.edges_foldAngle[stroke.edges]) if style.alpha_by_angle else np.ones(n)
        alpha_bin = np.rint(alpha * 100.0).astype(np.int64)
        if stroke.dashed:
            pattern = np.asarray(style.dashes) * stroke.dash_unit
            _, scale = fitted_dash_scale(cp.edges_length[stroke.edges] * stroke.pt_per_unit, pattern)
            # bin 0: an edge far shorter on the page than one dash period is drawn solid
            dash_bin = np.rint(scale * 50.0).astype(np.int64)
        else:
            dash_bin = np.zeros(n, dtype=np.int64)
        keys, group = np.unique(np.column_stack([alpha_bin, dash_bin]), axis=0, return_inverse=True)
        group = group.ravel()
        for g, (a_bin, d_bin) in enumerate(keys):
            members = segments[group == g]
            path = MplPath(
                members.reshape(-1, 2),
                np.tile(np.array([MplPath.MOVETO, MplPath.LINETO], dtype=MplPath.code_type), len(members)),
            )
            linestyle: Any = "solid"
            if stroke.dashed and d_bin > 0:
                linestyle = (0.0, tuple(float(x) for x in pattern * (d_bin / 50.0)))
            artists.append(
                PathPatch(
                    path,
                    facecolor="none",
                    edgecolor=to_rgba(style.color, a_bin / 100.0),
                    linewidth=stroke.linewidth,
                    linestyle=linestyle,
                    capstyle="butt" if stroke.dashed and d_bin > 0 else "round",  # round: solid outlines close at corners
                    joinstyle="round",
                    zorder=style.zorder,
                    clip_on=False,
                )
            )
    return artists


def _legend(fig: "Figure", strokes: list[_KindStroke], width: float, reserved: float) -> tuple[Any, float]:
    """The legend (kinds present, with counts) and its height, inches.

    Uses as many columns as fit in ``width`` beside ``reserved`` inches
    (the scale bar) at the left.
    """
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for stroke in strokes:
        style = stroke.style
        lw = max(1.2, min(stroke.linewidth, 1.8)) if stroke.kind != "B" else 1.8
        if stroke.dashed:
            unit = max(1.0, 1.7 * lw)
            ls: Any = (0.0, tuple(float(x) * unit for x in style.dashes))
        else:
            ls = "solid"
        handles.append(Line2D([], [], color=style.color, lw=lw, linestyle=ls, dash_capstyle="butt"))
        labels.append(f"{style.label} ({len(stroke.edges):,})")
    renderer = fig.canvas.get_renderer()
    available = width - 2 * PAD_IN - reserved
    for ncol in range(len(handles), 0, -1):
        # matplotlib fills legend columns first; reorder so rows read in LEGEND_ORDER
        order = sorted(range(len(handles)), key=lambda k: (k % ncol, k // ncol))
        legend = fig.legend(
            [handles[k] for k in order],
            [labels[k] for k in order],
            loc="lower right",
            bbox_to_anchor=(width - PAD_IN, PAD_IN),
            bbox_transform=fig.dpi_scale_trans,
            ncol=ncol,
            frameon=False,
            fontsize=8,
            handlelength=3.6,
            handletextpad=0.6,
            columnspacing=1.4,
            borderaxespad=0.0,
            borderpad=0.0,
        )
        extent = _extent_inches(fig, legend, renderer)
        if extent[0] <= available or ncol == 1:
            return legend, extent[1]
        legend.remove()
    raise AssertionError("unreachable")  # pragma: no cover


def _extent_inches(fig: "Figure", artist: Any, renderer: Any) -> tuple[float, float]:
    box = artist.get_window_extent(renderer)
    return box.width / fig.dpi, box.height / fig.dpi


def _scale_bar_units(extent: NDArray, layout: _Layout) -> float:
    """Scale-bar length in sheet units: from the sheet's larger side, at most 30 % of the page width."""
    page = (layout.fig_width - 2 * PAD_IN) / layout.inch_per_unit
    return scale_bar_length(min(float(extent.max()), 1.2 * page))


def _scale_bar(fig: "Figure", cp: CreasePattern, layout: _Layout) -> None:
    """A bar of a round length at the bottom left, in figure inches."""
    from matplotlib.lines import Line2D

    length = _scale_bar_units(np.ptp(cp.vertices_coords, axis=0), layout)
    bar = length * layout.inch_per_unit
    x0, y0 = PAD_IN + 0.02, PAD_IN + 0.07
    tick = 0.05
    trans = fig.dpi_scale_trans
    kw = dict(color="#1a1a1a", lw=1.0, transform=trans, solid_capstyle="butt")
    fig.add_artist(Line2D([x0, x0 + bar], [y0, y0], **kw))
    fig.add_artist(Line2D([x0, x0], [y0 - tick, y0 + tick], **kw))
    fig.add_artist(Line2D([x0 + bar, x0 + bar], [y0 - tick, y0 + tick], **kw))
    fig.text(
        x0 + bar / 2,
        y0 + tick + 0.03,
        _format_length(length, cp.frame_unit),
        transform=trans,
        ha="center",
        va="bottom",
        fontsize=8,
        color="#1a1a1a",
    )


def _draw_indices(ax: Any, cp: CreasePattern, pt_per_unit: float) -> None:
    """Vertex (boxed), edge (kind colour on white) and face (grey italic) indices.

    Labels sit on opaque boxes rather than path-effect halos, so an SVG keeps
    them as searchable text.
    """
    median = float(np.median(cp.edges_length)) * pt_per_unit
    size = float(np.clip(median * 0.16, 4.0, 8.0))
    vertex_box = dict(boxstyle="round,pad=0.18", facecolor="white", edgecolor="#444444", linewidth=0.4)
    edge_box = dict(boxstyle="square,pad=0.08", facecolor="white", edgecolor="none", alpha=0.85)
    coords = cp.vertices_coords
    for v, (x, y) in enumerate(coords):
        ax.text(x, y, str(v), fontsize=size, ha="center", va="center", color="black", zorder=9,
                bbox=vertex_box)
    mid = coords[cp.edges_vertices].mean(axis=1)
    for e, ((x, y), kind) in enumerate(zip(mid, cp.edges_assignment)):
        color = "#808080" if kind == "F" else EDGE_STYLES[kind].color
        ax.text(x, y, str(e), fontsize=size * 0.85, ha="center", va="center", color=color, zorder=8,
                bbox=edge_box)
    valid = cp.faces_vertices >= 0
    safe = np.where(valid, cp.faces_vertices, 0)
    centroid = (coords[safe] * valid[..., None]).sum(axis=1) / valid.sum(axis=1)[:, None]
    for f, (x, y) in enumerate(centroid):
        ax.text(x, y, str(f), fontsize=size * 0.85, ha="center", va="center", color="#8a8a8a",
                style="italic", zorder=7)


# ------------------------------------------------------------ folded states
CREASE_FADE_PT = (4.0, 12.0)
"""Median edge length on the page (points) below which folded-state creases start to fade, and vanish."""
FOLDED_MARGIN = 0.04
"""Blank border around a folded state, as a share of its projected size."""


@dataclass(frozen=True)
class _FoldedScene:
    """What a sheet needs for drawing in any pose.

    ``faces`` (F, K) has each face's padding filled with its last vertex, so
    padded polygons stay closed (``faces_padded`` keeps the -1s, ``valid``
    marks real corners). The D drawn edges (all but F, creases only while
    large enough on the page) have vertices (D, 2), faces (D, 2; -1 where
    none), RGBA colours (D, 4) and widths (D,) in points; ``seam_width`` is the
    stroke, in points, that closes antialiasing seams between faces.
    """

    faces_padded: NDArray[np.int64]
    faces: NDArray[np.int64]
    valid: NDArray[np.bool_]
    edges_vertices: NDArray[np.int64]
    edges_faces: NDArray[np.int64]
    edges_rgba: NDArray[np.float64]
    edges_width: NDArray[np.float64]
    seam_width: float


def _folded_scene(cp: CreasePattern, pt_per_unit: float, dpi: float) -> _FoldedScene:
    from matplotlib.colors import to_rgba

    faces_padded = cp.faces_vertices
    valid = faces_padded >= 0
    last = faces_padded[np.arange(cp.num_faces), cp.faces_sizes - 1]
    faces = np.where(valid, faces_padded, last[:, None])
    on_page = float(np.median(cp.edges_length)) * pt_per_unit
    crease = float(np.clip(on_page / 30.0, 0.2, 0.8))
    # creases fade out where faces get too small on the page to show them apart
    fade = float(np.clip((on_page - CREASE_FADE_PT[0]) / (CREASE_FADE_PT[1] - CREASE_FADE_PT[0]), 0.0, 1.0))
    outline = np.isin(cp.edges_assignment, ["B", "C"])
    drawn = np.flatnonzero(outline | ((cp.edges_assignment != "F") & (fade > 0)))
    kinds = cp.edges_assignment[drawn]
    letters, which = np.unique(kinds, return_inverse=True)
    rgba = np.array([to_rgba(FOLDED_EDGE_COLORS[k]) for k in letters]).reshape(-1, 4)[which.ravel()]
    is_outline = outline[drawn]
    rgba[~is_outline, 3] *= fade
    width = np.where(is_outline, max(1.6 * crease, 0.5), crease)
    return _FoldedScene(
        faces_padded,
        faces,
        valid,
        cp.edges_vertices[drawn],
        cp.edges_faces[drawn],
        rgba,
        width,
        0.6 * 72.0 / dpi,
    )


def _folded_collection(
    scene: _FoldedScene, coords: NDArray, basis: tuple[NDArray, NDArray, NDArray],
    base_rgb: NDArray | None = None,
) -> "PolyCollection":
    """Faces and edges of one pose as a single PolyCollection in painter's order.

    Faces are sorted far to near by mean depth; each edge is drawn right
    after the nearer of its faces, so nearer faces still cover it.
    """
    from matplotlib.collections import PolyCollection

    xy, depth = project(coords, basis)
    colors = shade_faces(face_normals(coords, scene.faces_padded), basis)
    if base_rgb is not None:  # e.g. strain colours, lit by the same light
        normals = face_normals(coords, scene.faces_padded)
        lambert = np.abs(normals @ light_direction(basis))[:, None]
        shadow = np.asarray(SHADOW)
        colors = np.clip(base_rgb * (shadow + (1.0 - shadow) * lambert), 0.0, 1.0)
    n_faces, k = scene.faces.shape
    face_depth = (depth[scene.faces] * scene.valid).sum(axis=1) / scene.valid.sum(axis=1)
    order = np.argsort(face_depth, kind="stable")
    rank = np.empty(n_faces, dtype=np.int64)
    rank[order] = np.arange(n_faces)
    ef = scene.edges_faces
    edge_rank = np.where(ef >= 0, rank[np.maximum(ef, 0)], -1).max(axis=1, initial=-1)
    items = np.argsort(np.concatenate([2 * rank, 2 * edge_rank + 1]), kind="stable")

    segments = xy[scene.edges_vertices]  # (D, 2, 2)
    segments = np.concatenate([segments, np.repeat(segments[:, 1:], k - 2, axis=1)], axis=1)
    verts = np.concatenate([xy[scene.faces], segments])[items]
    face_rgba = np.column_stack([colors, np.ones(n_faces)])
    facecolors = np.concatenate([face_rgba, np.zeros((len(segments), 4))])[items]
    edgecolors = np.concatenate([face_rgba, scene.edges_rgba])[items]
    widths = np.concatenate([np.full(n_faces, scene.seam_width), scene.edges_width])[items]
    return PolyCollection(
        verts,
        closed=True,
        facecolors=facecolors,
        edgecolors=edgecolors,
        linewidths=widths,
        joinstyle="round",
        capstyle="round",
        antialiaseds=True,
        clip_on=False,
    )


def _framing(points: NDArray, basis: tuple[NDArray, NDArray, NDArray]) -> tuple[NDArray, NDArray]:
    """Centre (2,) and padded extent (2,) of the projection of points (..., 3)."""
    xy, _ = project(points, basis)
    xy = xy.reshape(-1, 2)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    extent = hi - lo
    size = float(extent.max())
    if not np.isfinite(size) or size <= 0:
        raise InputError("the folded state projects to a single point")
    extent = np.maximum(extent, 0.05 * size) + 2 * FOLDED_MARGIN * size
    return (lo + hi) / 2, extent


def _percent_label(percent: float | None) -> str | None:
    if percent is None or not np.isfinite(percent):
        return None
    return f"{percent:.0f}% folded"


FOOTER_IN = 0.26


def _folded_figure(
    cp: CreasePattern,
    centre: NDArray,
    extent: NDArray,
    dpi: float,
    width: float,
    title: str | None,
    footer: bool,
) -> tuple["Figure", Any, _FoldedScene, Any]:
    """Figure, axes, scene and footer text for a fixed framing."""
    layout = _sheet_layout(extent, width, FOOTER_IN if footer else 0.0, bool(title))
    fig = _new_figure(layout.fig_width, layout.fig_height, dpi)
    ax = fig.add_axes(_figure_fraction(layout))
    ax.set_xlim(centre[0] - extent[0] / 2, centre[0] + extent[0] / 2)
    ax.set_ylim(centre[1] - extent[1] / 2, centre[1] + extent[1] / 2)
    ax.set_aspect("equal")
    ax.set_axis_off()
    if title:
        fig.text(0.5, 1 - (PAD_IN + 0.04) / layout.fig_height, title, ha="center", va="top", fontsize=11,
                 color="#1a1a1a")
    label = None
    if footer:
        label = fig.text(
            1 - PAD_IN / layout.fig_width, PAD_IN / layout.fig_height, "", ha="right", va="bottom",
            fontsize=8, color="#555555",
        )
    scene = _folded_scene(cp, 72.0 * layout.inch_per_unit, dpi)
    return fig, ax, scene, label


def render_folded(
    state: FoldedState,
    path: PathLike,
    *,
    view: View | None = None,
    title: str | None = None,
    dpi: float = 150.0,
    width: float = 6.4,
    show_percent: bool = True,
    strain: NDArray | None = None,
) -> Path:
    """Draw a folded state, shaded, to ``path`` (.png, or .svg for a vector figure).

    Faces are coloured by strain, with a colour bar, when ``strain`` (F,) is given or
    the state carries it (:func:`state_strain`: a compliant fold's key frame).

    Args:
        state: the pose; its faces are those of ``state.crease_pattern``.
        path: output file; written atomically.
        view: ``(elevation, azimuth)`` degrees, default :data:`DEFAULT_VIEW`;
            the picture is fitted to the sheet with equal aspect.
        title: text above the picture.
        dpi: raster resolution.
        width: figure width, inches.
        show_percent: print ``state.percent`` (when known) at the bottom right.

    Returns:
        The path written.
    """
    if not isinstance(state, FoldedState):
        raise InputError(f"render_folded needs a FoldedState, got {type(state).__name__}")
    path, suffix = _check_suffix(path, FOLDED_SUFFIXES, "a folded state")
    dpi, width = _check_positive("dpi", dpi), _check_positive("width", width)
    basis = levelled_view_basis(state.vertices_coords, view)
    centre, extent = _framing(state.vertices_coords, basis)
    label_text = _percent_label(state.percent) if show_percent else None
    with _style():
        fig, ax, scene, label = _folded_figure(
            state.crease_pattern, centre, extent, dpi, width, title, label_text is not None
        )
        strain = state_strain(state) if strain is None else np.asarray(strain, dtype=np.float64)
        base_rgb = None
        if strain is not None:
            if strain.shape != (state.crease_pattern.num_faces,):
                raise InputError(f"strain has {strain.size} values for {state.crease_pattern.num_faces} faces")
            base_rgb = _strain_colour_bar(fig, strain)
        ax.add_collection(_folded_collection(scene, state.vertices_coords, basis, base_rgb))
        if label is not None:
            label.set_text(label_text)
        return _save(fig, path, suffix, dpi)


STRAIN_COLORMAP = "coolwarm"
"""Blue (no strain) to red (the largest), as Origami Simulator shows strain."""


def state_strain(state: FoldedState) -> NDArray[np.float64] | None:
    """Per-face strain (F,) of a state that carries it, else None.

    A :class:`fabkit.compliant.CompliantMotion`'s states do not carry it; a compliant
    fold read back from FOLD keeps its key frame's ``fabkit:faces_strain`` in the
    pattern's metadata, which belongs to the state of the key frame's percent.
    """
    meta = state.crease_pattern.metadata
    values = meta.get("fabkit:faces_strain")
    if not isinstance(values, (list, np.ndarray)):
        return None
    strain = np.asarray(values, dtype=np.float64)
    if strain.shape != (state.crease_pattern.num_faces,) or not np.isfinite(strain).all():
        return None
    percent = meta.get("fabkit:percent")
    if percent is not None and state.percent is not None and abs(float(percent) - state.percent) > 1e-9:
        return None
    return strain


def _strain_colour_bar(fig: "Figure", strain: NDArray[np.float64]) -> NDArray[np.float64]:
    """Face colours (F, 3) for ``strain`` and a horizontal colour bar at the bottom left."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    top = float(strain.max(initial=0.0))
    norm = Normalize(0.0, top if top > 0 else 1.0)
    cmap = matplotlib.colormaps[STRAIN_COLORMAP]
    from matplotlib.ticker import FormatStrFormatter

    cax = fig.add_axes((0.04, 0.06, 0.3, 0.02))
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax, orientation="horizontal")
    cax.set_title(f"strain (mean |bar strain| of a face), max {top:.3g}", fontsize=7, loc="left")
    bar.set_ticks([0.0, norm.vmax / 2, norm.vmax])
    bar.ax.xaxis.set_major_formatter(FormatStrFormatter("%.2g"))
    bar.ax.tick_params(labelsize=6)
    return np.asarray(cmap(norm(strain)))[:, :3]


def render_motion_gif(
    motion: Motion,
    path: PathLike,
    *,
    fps: float = 12.0,
    view: View | None = None,
    ping_pong: bool = False,
    hold: float = 0.6,
    title: str | None = None,
    dpi: float = 100.0,
    width: float = 6.4,
    show_percent: bool = True,
) -> Path:
    """Animate a motion as a looping GIF with one camera framing all its states.

    Args:
        motion: the states, in order.
        path: output ``.gif``; written atomically.
        fps: frames per second.
        view: ``(elevation, azimuth)`` degrees, default :data:`DEFAULT_VIEW`.
        ping_pong: play forwards then backwards (``2N - 2`` frames).
        hold: extra seconds on the end frames (the first and last state).
        title: text above every frame.
        dpi, width: frame resolution and width in inches (width x dpi pixels).
        show_percent: print each state's percent at the bottom right.

    Returns:
        The path written.
    """
    from PIL import Image

    if not isinstance(motion, Motion):
        raise InputError(f"render_motion_gif needs a Motion, got {type(motion).__name__}")
    path, _ = _check_suffix(path, MOTION_SUFFIXES, "a motion")
    fps, dpi = _check_positive("fps", fps), _check_positive("dpi", dpi)
    width = _check_positive("width", width)
    hold = _check_positive("hold", hold, allow_zero=True)
    if len(motion) == 0:
        raise InputError("the motion has no states")
    basis = levelled_view_basis(motion.vertices_coords[-1], view)
    centre, extent = _framing(motion.vertices_coords, basis)
    labels = [_percent_label(float(p)) for p in motion.percents] if show_percent else [None] * len(motion)
    footer = any(label is not None for label in labels)
    frames = []
    with _style():
        fig, ax, scene, label = _folded_figure(
            motion.crease_pattern, centre, extent, dpi, width, title, footer
        )
        for i in range(len(motion)):
            collection = ax.add_collection(_folded_collection(scene, motion.vertices_coords[i], basis))
            if label is not None:
                label.set_text(labels[i] or "")
            fig.canvas.draw()
            rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
            collection.remove()
            frame = Image.fromarray(rgb)
            frames.append(frame.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
    order = list(range(len(frames)))
    if ping_pong and len(frames) > 2:
        order += order[-2:0:-1]
    step = 1000.0 / fps
    durations = [step] * len(order)
    durations[len(frames) - 1] += 1000.0 * hold
    if ping_pong and len(frames) > 2:
        durations[0] += 1000.0 * hold
    durations = [max(20, int(round(d / 10.0)) * 10) for d in durations]  # GIF ticks are 10 ms
    sequence = [frames[i] for i in order]

    def write(handle: BinaryIO) -> None:
        sequence[0].save(
            handle, format="GIF", save_all=True, append_images=sequence[1:], duration=durations, loop=0,
            disposal=1, optimize=False,
        )

    return _write_atomically(path, write)


# --------------------------------------------------------------- dispatch
def render(obj: CreasePattern | FoldedState | Motion, path: PathLike, **kwargs: Any) -> Path:
    """Draw a crease pattern (.png, .svg), folded state (.png, .svg) or motion (.gif).

    Keyword arguments go to :func:`render_crease_pattern`,
    :func:`render_folded` or :func:`render_motion_gif`.

    Raises:
        InputError: an object or suffix that does not go with the other.
    """
    kinds: list[tuple[type, str, tuple[str, ...], Callable[..., Path], str]] = [
        (CreasePattern, "a crease pattern", CP_SUFFIXES, render_crease_pattern, "; .gif needs a motion"),
        (FoldedState, "a folded state", FOLDED_SUFFIXES, render_folded, "; .gif needs a motion"),
        (Motion, "a motion", MOTION_SUFFIXES, render_motion_gif,
         "; render motion.final or motion.state(i) for a still picture"),
    ]
    suffix = Path(path).suffix.lower()
    for cls, what, suffixes, function, hint in kinds:
        if isinstance(obj, cls):
            if suffix not in suffixes:
                shown = suffix or "a name without a suffix"
                hint = hint if suffix == ".gif" or cls is Motion else ""
                allowed = " or ".join(suffixes)
                raise InputError(f"{what} renders to {allowed}, not {shown}{hint}", where=str(path))
            return function(obj, path, **kwargs)
    raise InputError(f"cannot render a {type(obj).__name__}; give a CreasePattern, FoldedState or Motion")

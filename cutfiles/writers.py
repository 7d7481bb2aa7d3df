"""Writers: DXF (ezdxf, R2010, mm), SVG, CSV bill of parts, and the whole output set.

Output layout: one DXF per sheet. ``write_cut_files(layout, "out/job.dxf")``
writes ``job-1.dxf``, ``job-2.dxf`` ... (one per stock sheet), ``job-hinge.dxf``
(the hinge layer, laminated builds), the same names in ``.svg`` and ``.png``
(previews), ``job-parts.csv`` (bill of parts) and ``job-assembly.png`` /
``.pdf`` (assembly map); ``job.v2.dxf`` gives ``job.v2-1.dxf`` ... (only a
``.dxf`` suffix is taken off). Every file is written to a temporary name and
the set is moved into place together (fabkit.io.atomic), so none is ever
half-written and a failed run leaves every file as it was.

DXF: R2010, ``$INSUNITS = 4`` (mm), ``$MEASUREMENT = 1``; one layer per
operation with configurable ACI colours; every path a LWPOLYLINE (closed for
outlines; circles as two half-circle bulges); the part id on each outline in
XDATA ``FABKIT``; crease lines with linetype DASHDOT (mountain) or DASHED
(valley), as in the crease-pattern picture (the origami convention); the
border and title block on SHEET, which is not plotted. The
files are byte-for-byte reproducible (no dates, fixed handles' metadata).
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import os
from pathlib import Path as FilePath
from typing import Iterator, Mapping, Union
from xml.sax.saxutils import escape

import numpy as np

from cutfiles.layout import LAYERS, CutLayout, Path, Sheet
from fabkit.io.atomic import atomic_open, atomic_path

PathLike = Union[str, os.PathLike]

DEFAULT_COLORS: dict[str, int] = {
    "CUT_INNER": 1,  # red
    "CUT_OUTER": 7,  # black / white
    "SCORE": 6,  # magenta
    "VGROOVE": 4,  # cyan
    "ENGRAVE": 5,  # blue
    "LABEL": 3,  # green
    "HINGE_LAYER": 30,  # orange
    "SHEET": 8,  # grey, not plotted
}
"""AutoCAD colour index of each layer."""

LINETYPES = {"M": "DASHDOT", "V": "DASHED"}
_SVG_DASHES = {"M": ' stroke-dasharray="3 1 0.5 1"', "V": ' stroke-dasharray="3 1.5"'}  # mm, as LINETYPES
_PREVIEW_RGB = {1: "#d00000", 2: "#b08800", 3: "#007a1f", 4: "#00838f", 5: "#1f3fbf", 6: "#b000b0", 7: "#000000",
                8: "#8c8c8c", 30: "#e07000"}


def layer_colors(colors: Mapping[str, int] | None = None) -> dict[str, int]:
    """Default layer colours with overrides; unknown layer names are an error."""
    from fabkit.errors import InputError

    out = dict(DEFAULT_COLORS)
    for name, aci in (colors or {}).items():
        if name not in out:
            raise InputError(f"unknown layer {name!r}; layers: {', '.join(LAYERS)}", where="colors")
        if not isinstance(aci, int) or not 1 <= aci <= 255:
            raise InputError(f"layer {name}: colour must be an AutoCAD colour index 1..255, got {aci!r}", where="colors")
        out[name] = aci
    return out


def preview_rgb(aci: int) -> str:
    """A colour for an ACI on white paper (ACI 7 is black; bright ones darkened)."""
    if aci in _PREVIEW_RGB:
        return _PREVIEW_RGB[aci]
    from ezdxf import colors

    r, g, b = colors.aci2rgb(aci)
    return f"#{int(r * 0.8):02x}{int(g * 0.8):02x}{int(b * 0.8):02x}"


@contextlib.contextmanager
def _fixed_dxf_metadata() -> Iterator[None]:
    import ezdxf

    old = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = old


TITLE_HEIGHT = 5.0  # mm, DXF title text


def dxf_document(sheet: Sheet, colors: Mapping[str, int] | None = None):
    """An ezdxf document of one sheet (R2010, mm)."""
    import ezdxf
    from ezdxf import units

    aci = layer_colors(colors)
    with _fixed_dxf_metadata():  # no creation date in the file
        doc = ezdxf.new("R2010", setup=True)
    doc.units = units.MM
    doc.header["$INSUNITS"] = 4
    doc.header["$MEASUREMENT"] = 1
    doc.appids.add("FABKIT")
    for name in LAYERS:
        layer = doc.layers.add(name, color=aci[name])
        if name == "SHEET":
            layer.dxf.plot = 0
    msp = doc.modelspace()
    for path in sheet.paths:
        attribs = {"layer": path.layer}
        if path.layer in ("SCORE", "VGROOVE") and path.kind in LINETYPES:
            attribs["linetype"] = LINETYPES[path.kind]
        entity = _add_polyline(doc, msp, _xyseb(path), path.closed, attribs)
        if path.owner and path.kind != "text":
            entity.set_xdata("FABKIT", [(1000, f"owner={path.owner}"), (1000, f"kind={path.kind}")])
    w, h = sheet.size
    msp.add_lwpolyline([(0, 0), (w, 0), (w, h), (0, h)], close=True, dxfattribs={"layer": "SHEET"})
    for i, line in enumerate(sheet.title):
        msp.add_text(line, height=TITLE_HEIGHT, dxfattribs={"layer": "SHEET"}).set_placement(
            (0, -(i + 1) * TITLE_HEIGHT * 1.6)
        )
    return doc


class _VertexBlock:
    """A pre-formatted run of DXF tags, written as is by ezdxf's tag writer."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def dxfstr(self) -> str:
        return self.text


@functools.lru_cache(maxsize=1)
def _fast_points_class() -> type:
    """ezdxf's LWPOLYLINE vertex array (N, 5), exporting all its vertex tags as one string.

    ezdxf exports each vertex as a chain of tag objects, the bulk of the
    writing time for glyph outlines; this class writes the same text in one
    pass (see :func:`_vertex_text`) and is ezdxf's own class otherwise.
    """
    from ezdxf.entities.lwpolyline import LWPolylinePoints

    class FastPoints(LWPolylinePoints):
        __slots__ = ()

        def dxftags(self):
            yield _VertexBlock(_vertex_text(self.values))

    return FastPoints


def _vertex_array(values: np.ndarray):
    """An LWPOLYLINE vertex array holding ``values`` (N, 5): x, y, start width, end width, bulge."""
    points = _fast_points_class()()
    points.values = values
    return points


def _vertex_text(values: np.ndarray) -> str:
    """DXF text of LWPOLYLINE vertices (N, 5) ``x y start_width end_width bulge`` as ezdxf writes them.

    ``%3d\\n%s\\n`` per group code, floats by ``repr``; widths (40, 41) only
    when either is non-zero, the bulge (42) only when non-zero.
    """
    if not values[:, 2:].any():  # the common case, formatted in one call: no widths, no bulges
        return (" 10\n%r\n 20\n%r\n" * len(values)) % tuple(values[:, :2].ravel().tolist())
    out = []
    for x, y, sw, ew, b in values.tolist():
        out.append(" 10\n%r\n 20\n%r\n" % (x, y))
        if sw or ew:
            out.append(" 40\n%r\n 41\n%r\n" % (sw, ew))
        if b:
            out.append(" 42\n%r\n" % b)
    return "".join(out)


_VERTICES = "\0vertices\0"  # stands for the vertex block in a cached entity head and tail


@functools.lru_cache(maxsize=1)
def _fast_polyline_class() -> type:
    """ezdxf's LWPOLYLINE, exporting its entity-specific tags from a cache.

    The tags of the AcDbEntity and AcDbPolyline subclasses depend on the
    entity's DXF attributes (handle and owner aside, which ezdxf writes
    before them) and its vertex count only: for each such key ezdxf writes
    them once (into a buffer, the vertices replaced by a marker) and that
    text is reused around the vertices of every polyline with the same key.
    """
    from ezdxf.entities.lwpolyline import LWPolyline
    from ezdxf.lldxf.tagwriter import TagWriter

    points_class = _fast_points_class()

    class Marker(points_class):
        __slots__ = ()

        def dxftags(self):
            yield _VertexBlock(_VERTICES)

    class FastLWPolyline(LWPolyline):
        heads: dict[tuple, tuple[str, str]] = {}

        def export_entity(self, tagwriter) -> None:
            if type(tagwriter) is not TagWriter or self.proxy_graphic:  # e.g. binary DXF: ezdxf's own path
                super().export_entity(tagwriter)
                return
            attribs = self.dxf.all_existing_dxf_attribs()
            key = (tuple((k, v) for k, v in attribs.items() if k not in ("handle", "owner")),
                   len(self.lwpoints), tagwriter.dxfversion, tagwriter.write_handles)
            parts = self.heads.get(key)
            if parts is None:
                buf = io.StringIO()
                points, self.lwpoints = self.lwpoints, Marker()
                self.lwpoints.values = points.values
                try:
                    super().export_entity(TagWriter(buf, tagwriter.dxfversion, tagwriter.write_handles))
                finally:
                    self.lwpoints = points
                head, tail = buf.getvalue().split(_VERTICES)
                parts = self.heads[key] = (head, tail)
            tagwriter.write_str(parts[0] + _vertex_text(self.lwpoints.values) + parts[1])

    return FastLWPolyline


def _add_polyline(doc, msp, values: np.ndarray, closed: bool, attribs: dict):
    """Add an LWPOLYLINE with vertices ``values`` (N, 5) (x, y, start width, end width, bulge) to ``msp``."""
    from ezdxf.entities import factory

    flags = {"flags": 1 if closed else 0}  # LWPOLYLINE_CLOSED, as ``entity.closed = closed`` sets it
    entity = _fast_polyline_class().new(handle=None, owner=None, dxfattribs={**attribs, **flags}, doc=None)
    factory.bind(entity, doc)
    msp.add_entity(entity)
    entity.lwpoints = _vertex_array(values)
    return entity


def _xyseb(path: Path) -> np.ndarray:
    """A path's vertices as ezdxf's LWPOLYLINE array (N, 5): x, y, start width 0, end width 0, bulge."""
    out = np.zeros((len(path.points), 5))
    out[:, :2] = path.points
    if path.bulges is not None:
        out[:, 4] = path.bulges
    return out


def write_dxf(sheet: Sheet, path: PathLike, colors: Mapping[str, int] | None = None) -> FilePath:
    """One sheet as DXF, written atomically."""
    doc = dxf_document(sheet, colors)
    _register_classes_in_order(doc)
    with _fixed_dxf_metadata(), atomic_path(path) as tmp:
        doc.saveas(tmp)
    return FilePath(path)


def _register_classes_in_order(doc) -> None:
    """Register the CLASSES section's entries in a fixed order before saving.

    ezdxf adds a class for each entity type in use from a ``set`` (order
    depends on ``PYTHONHASHSEED``); added here sorted first, saving adds none,
    so the same sheet is the same bytes in every process.
    """
    from ezdxf.sections.classes import REQ_R2004, REQUIRED_CLASSES

    for name in REQUIRED_CLASSES.get(doc.dxfversion, REQ_R2004):
        doc.classes.add_class(name)
    for dxftype in sorted(doc.entitydb.dxf_types_in_use()):
        doc.classes.add_class(dxftype)


def svg_text(sheet: Sheet, colors: Mapping[str, int] | None = None, stroke: float = 0.1) -> str:
    """One sheet as SVG in mm (y up, as in the DXF), a group per layer (SHEET hidden)."""
    aci = layer_colors(colors)
    w, h = sheet.size
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        f'width="{w:g}mm" height="{h:g}mm" viewBox="0 0 {w:g} {h:g}">',
        f"<title>{escape(sheet.title[0] if sheet.title else 'fabkit sheet')}</title>",
        f'<g transform="matrix(1 0 0 -1 0 {h:g})">',
    ]
    for layer in LAYERS:
        paths = [p for p in sheet.paths if p.layer == layer]
        if layer == "SHEET":
            out.append(f'<g id="SHEET" inkscape:groupmode="layer" inkscape:label="SHEET" style="display:none" '
                       f'fill="none" stroke="{preview_rgb(aci[layer])}" stroke-width="{stroke:g}">')
            out.append(f'<rect x="0" y="0" width="{w:g}" height="{h:g}"/></g>')
            continue
        if not paths:
            continue
        out.append(f'<g id="{layer}" inkscape:groupmode="layer" inkscape:label="{layer}" fill="none" '
                   f'stroke="{preview_rgb(aci[layer])}" stroke-width="{stroke:g}">')
        for p in paths:
            out.append(f'<path d="{_svg_d(p)}"{_SVG_DASHES.get(p.kind, "")}/>')
        out.append("</g>")
    out += ["</g>", "</svg>", ""]
    return "\n".join(out)


def _svg_d(p: Path) -> str:
    pts = p.points
    n = len(pts)
    if p.bulges is None or not np.any(p.bulges):  # straight segments, formatted in one call
        return "M" + " L".join(["%.4f,%.4f"] * n) % tuple(pts.ravel().tolist()) + (" Z" if p.closed else "")
    parts = [f"M{pts[0, 0]:.4f},{pts[0, 1]:.4f}"]
    for i in range(n if p.closed else n - 1):
        b = pts[(i + 1) % n]
        bulge = 0.0 if p.bulges is None else float(p.bulges[i])
        if bulge:
            theta = 4 * np.arctan(bulge)
            r = np.linalg.norm(b - pts[i]) / (2 * abs(np.sin(theta / 2)))
            large = 1 if abs(theta) > np.pi else 0
            sweep = 1 if bulge > 0 else 0
            parts.append(f"A{r:.4f},{r:.4f} 0 {large} {sweep} {b[0]:.4f},{b[1]:.4f}")
        elif i < n - 1 or not p.closed:
            parts.append(f"L{b[0]:.4f},{b[1]:.4f}")
    if p.closed:
        parts.append("Z")
    return " ".join(parts)


def write_svg(sheet: Sheet, path: PathLike, colors: Mapping[str, int] | None = None) -> FilePath:
    """One sheet as SVG, written atomically."""
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(svg_text(sheet, colors))
    return FilePath(path)


BOM_COLUMNS = (
    "id", "ply", "panel", "area_mm2", "width_mm", "height_mm", "sheet", "x_mm", "y_mm", "rotation_deg",
    "mirrored", "offset_x_mm", "offset_y_mm",
)


def bom_rows(layout: CutLayout) -> list[dict[str, str]]:
    """Bill of parts: one row per part.

    ``width``/``height``/``x``/``y`` are the box of the nominal outline on its
    sheet; a part's cut-frame point ``p`` lands at ``R(rotation) p + offset``
    (the cut frame is the flat-sheet frame mirrored in x when ``mirrored``).
    """
    rows = []
    for item, pl in zip(layout.items, layout.placements):
        if item.part is None:
            continue
        outline = pl.apply(item.part.cut_frame()[0])
        lo, hi = outline.min(axis=0), outline.max(axis=0)
        rows.append({
            "id": item.id,
            "ply": item.part.ply,
            "panel": str(item.part.panel),
            "area_mm2": f"{item.area:.3f}",
            "width_mm": f"{hi[0] - lo[0]:.2f}",
            "height_mm": f"{hi[1] - lo[1]:.2f}",
            "sheet": layout.sheets[pl.sheet].name,
            "x_mm": f"{lo[0]:.3f}",
            "y_mm": f"{lo[1]:.3f}",
            "rotation_deg": f"{pl.angle:.6f}",
            "mirrored": "yes" if item.part.mirror else "no",
            "offset_x_mm": f"{pl.offset[0]:.6f}",
            "offset_y_mm": f"{pl.offset[1]:.6f}",
        })
    return rows


def write_bom(layout: CutLayout, path: PathLike) -> FilePath:
    """The bill of parts as CSV, written atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=BOM_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(bom_rows(layout))
    with atomic_open(path, "w", encoding="utf-8", newline="") as f:
        f.write(buf.getvalue())
    return FilePath(path)


def output_base(out: PathLike) -> FilePath:
    """The stem every output of ``-o out`` starts with: ``out`` less a ``.dxf`` suffix, any other dots kept.

    ``out/job.v2.dxf`` -> ``out/job.v2``; ``sheet-3.5mm`` -> ``sheet-3.5mm`` (``Path.with_suffix``
    would cut at the last dot and make every output the same ``sheet-3.dxf``).

    Raises:
        InputError: ``out`` is an existing directory, or has no name left once ``.dxf`` is taken off.
    """
    from fabkit.errors import InputError

    out = FilePath(out)
    if out.is_dir():
        raise InputError("is a directory; give the job's file name, e.g. out/job.dxf", where=str(out))
    name = out.name[: -len(".dxf")] if out.name.lower().endswith(".dxf") else out.name
    if not name.strip(" ."):
        raise InputError("needs a file name before .dxf, e.g. job.dxf", where=str(out))
    return out.with_name(name)


def output_paths(layout: CutLayout, out: PathLike) -> dict[str, FilePath]:
    """The files :func:`write_cut_files` writes for ``out`` (``job.v2.dxf`` -> ``job.v2-1.dxf`` ...), by key.

    Keys are ``"<sheet>.<ext>"`` (``"1.dxf"``, ``"hinge.png"``), ``"parts.csv"``
    and ``"assembly.png"``/``"assembly.pdf"``; names are ``<stem>-<tag>.<ext>``
    whatever dots or spaces the stem holds.

    Raises:
        InputError: see :func:`output_base`; or two outputs would share a name
            (e.g. a sheet named ``parts``).
    """
    from fabkit.errors import InputError

    base = output_base(out)
    name = lambda tag, ext: base.with_name(f"{base.name}-{tag}.{ext}")  # noqa: E731
    planned: list[tuple[str, FilePath]] = []
    for sheet in layout.sheets + ((layout.hinge_layer,) if layout.hinge_layer else ()):
        planned += [(f"{sheet.name}.{ext}", name(sheet.name, ext)) for ext in ("dxf", "svg", "png")]
    planned.append(("parts.csv", name("parts", "csv")))
    if layout.crease_pattern is not None:
        planned += [("assembly.png", name("assembly", "png")), ("assembly.pdf", name("assembly", "pdf"))]
    seen: dict[str, str] = {}
    for key, path in planned:
        folded = os.path.normcase(str(path)).casefold()  # case-insensitive file systems too
        if folded in seen:
            raise InputError(f"outputs {seen[folded]} and {key} would both be {path.name}", where=str(out))
        seen[folded] = key
    names = dict(planned)
    return names


def write_cut_files(
    layout: CutLayout,
    out: PathLike,
    *,
    colors: Mapping[str, int] | None = None,
    svg: bool = True,
    png: bool = True,
    csv_file: bool = True,
    assembly: bool = True,
    dpi: int = 150,
    parallel: bool | None = None,
) -> list[FilePath]:
    """Write every file of a layout (see the module doc); return the paths written, each once.

    The files are written in one output stage (:func:`fabkit.io.atomic.staged_outputs`,
    joining the caller's if there is one): all of them appear, or, if any
    fails, none does and every file already there is left as it was. With
    ``parallel`` (default: for layouts of :data:`PARALLEL_PATHS` paths or more;
    ``fork`` available and more than one CPU), the PNG previews and the
    assembly map are drawn in a forked process while this one writes the DXF,
    SVG and CSV files; the pictures are the same bytes either way.
    """
    from cutfiles import preview
    from fabkit.io.atomic import staged_outputs

    names = output_paths(layout, out)
    sheets = layout.sheets + ((layout.hinge_layer,) if layout.hinge_layer else ())
    want_map = assembly and layout.crease_pattern is not None
    tasks = [("png", k) for k in range(len(sheets)) if png]
    if want_map:  # the worker draws the map second: the first sheet's picture is wanted first
        tasks.insert(min(1, len(tasks)), ("map", 0))
    if parallel is None:
        parallel = sum(len(sheet.paths) for sheet in sheets) >= PARALLEL_PATHS
    written = []
    with staged_outputs(), _preview_worker(layout, colors, dpi, tasks if parallel else []) as pictures:
        for k, sheet in enumerate(sheets):
            written.append(write_dxf(sheet, names[f"{sheet.name}.dxf"], colors))
            if svg:
                written.append(write_svg(sheet, names[f"{sheet.name}.svg"], colors))
            if png and ("png", k) in pictures:
                written.append(preview.write_bytes(names[f"{sheet.name}.png"], pictures[("png", k)].result()))
            elif png:
                written.append(preview.render_sheet(sheet, names[f"{sheet.name}.png"], colors, dpi=dpi))
        if csv_file:
            written.append(write_bom(layout, names["parts.csv"]))
        if want_map and ("map", 0) in pictures:
            png_bytes, pdf_bytes = pictures[("map", 0)].result()
            written += [preview.write_bytes(names["assembly.png"], png_bytes),
                        preview.write_bytes(names["assembly.pdf"], pdf_bytes)]
        elif want_map:
            written += preview.render_assembly_map(layout, names["assembly.png"], names["assembly.pdf"])
    return written


PARALLEL_PATHS = 5000
"""Layouts with this many paths draw their pictures in a second process (a 1,000-part job has 45,000)."""

def _draw(task: tuple[str, int]):
    """In the worker: the PNG bytes of one sheet, or the assembly map's (PNG, PDF) bytes."""
    from cutfiles import parallel
    from cutfiles.preview import assembly_map, sheet_png

    layout, colors, dpi = parallel.state()
    kind, k = task
    if kind == "png":
        sheets = layout.sheets + ((layout.hinge_layer,) if layout.hinge_layer else ())
        return sheet_png(sheets[k], colors, dpi=dpi)
    return assembly_map(layout)


@contextlib.contextmanager
def _preview_worker(layout: CutLayout, colors, dpi: int, tasks: list) -> Iterator[dict]:
    """Futures of ``tasks`` drawn by one forked process, by task; {} when there is nothing to gain or no fork."""
    from cutfiles import parallel

    with parallel.worker((layout, colors, dpi), enabled=bool(tasks)) as submit:
        yield {task: submit(_draw, task) for task in tasks} if submit else {}

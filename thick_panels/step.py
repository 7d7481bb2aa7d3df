"""STEP (AP214) of polyhedral plies written directly, in parallel: thousands of plies in seconds.

OpenCascade's STEP writer spends about 5 ms a ply (2,000 plies: 4 s transfer
and 3 s writing on the project machine), in one process, however the solids
were built. A ply here is a closed polyhedron with planar faces, so its
B-rep entities (points, vertices, lines, edges, planes, faces, shell, solid)
follow from its vertex loops directly. Chunks of plies are formatted by
worker processes, each into its own file with its own range of entity
numbers (a stride of :data:`CHUNK_STRIDE` per chunk: STEP numbers need not be
contiguous), building its plies' polyhedra itself; the main process writes
the header, the chunks and the presentation into one file once.

The file has the structure OpenCascade writes for an assembly: a root
product ``label`` with one child product per ply (named by the ply's label,
at the identity placement, its solid already in place), an
``ADVANCED_BREP_SHAPE_REPRESENTATION`` per ply holding one
``MANIFOLD_SOLID_BREP``, and one colour per side (``STYLED_ITEM``). Plies of
several pieces (a tapered ply whose combinatorics change within its
thickness) need a boolean fusion: :func:`thick_panels.brep.export_step`
then uses OpenCascade.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

WORKER_MIN_PLIES = 400
"""Below this many plies a file is formatted in this process (starting workers costs more)."""
CHUNK_PLIES = 2000
PRESENTATION_ITEMS = 1000
"""Styled items per presentation representation (keeps every line short)."""

Loops = Sequence[Sequence[int]]


@dataclass(frozen=True)
class StepSolid:
    """One ply for STEP: a closed polyhedron (vertices (V, 3) mm, faces as vertex loops
    counter-clockwise seen from outside), its product name and its colour index."""

    vertices: NDArray[np.float64]
    faces: Loops
    name: str
    colour: int


def _real(x: float) -> str:
    """A STEP REAL (always with a decimal point)."""
    s = repr(float(x))
    if "e" in s or "E" in s:
        mantissa, exponent = s.lower().split("e")
        if "." not in mantissa:
            mantissa += "."
        return f"{mantissa}E{int(exponent)}"
    return s if "." in s else s + "."


def _name(text: str) -> str:
    return text.replace("\\", "\\\\").replace("'", "''")


def _edges_of(faces: Loops) -> tuple[NDArray[np.int64], dict[tuple[int, int], int]]:
    """Undirected edges (E, 2) (low, high) of the loops and their index."""
    index: dict[tuple[int, int], int] = {}
    for loop in faces:
        for a, b in zip(loop, list(loop[1:]) + [loop[0]]):
            key = (a, b) if a < b else (b, a)
            if key not in index:
                index[key] = len(index)
    return np.array(list(index), dtype=np.int64).reshape(-1, 2), index


def entity_count(solid: StepSolid) -> int:
    """Entities written for ``solid`` (its B-rep, product and placement)."""
    uses = sum(len(f) for f in solid.faces)  # a closed polyhedron uses every edge twice
    return 2 * len(solid.vertices) + 2 * uses + uses + 7 * len(solid.faces) + 2 + PRODUCT_ENTITIES


PRODUCT_ENTITIES = 11  # (after the solid) product, formation, definition, shape, representation, its definition,
# usage, placement shape, relationship, context-dependent representation, styled item


class _Template:
    """The STEP text of every ply of one topology (the same loops), as one ``%`` format.

    Placeholders are, in order of appearance, entity numbers (``%d``, the
    ply's first number plus :attr:`offsets`) and coordinate triples (``%s``,
    column :attr:`triple` of the ply's triples: vertices, then edge
    directions, face normals, face reference directions).
    """

    def __init__(self, faces: Loops, n_vertices: int) -> None:
        loops = [list(map(int, f)) for f in faces]
        edges, index = _edges_of(loops)
        self.loops, self.edges = loops, edges
        parts: list[str] = []
        args: list[tuple[str, int]] = []  # ("id", offset) or ("xyz", triple)

        def line(k: int, text: str, *refs: tuple[str, int]) -> None:
            parts.append("#%d=" + text)
            args.append(("id", k))
            args.extend(refs)

        n = 0
        point = [2 * i for i in range(n_vertices)]
        for i in range(n_vertices):
            line(n, "CARTESIAN_POINT('',%s);", ("xyz", i))
            line(n + 1, "VERTEX_POINT('',#%d);", ("id", n))
            n += 2
        edge_id = []
        for k, (a, b) in enumerate(edges.tolist()):
            line(n, "DIRECTION('',%s);", ("xyz", n_vertices + k))
            line(n + 1, "VECTOR('',#%d,1.);", ("id", n))
            line(n + 2, "LINE('',#%d,#%d);", ("id", point[a]), ("id", n + 1))
            line(n + 3, "EDGE_CURVE('',#%d,#%d,#%d,.T.);", ("id", point[a] + 1), ("id", point[b] + 1), ("id", n + 2))
            edge_id.append(n + 3)
            n += 4
        n_e, n_f = len(edges), len(loops)
        faces_id = []
        for j, loop in enumerate(loops):
            first = n
            for a, b in zip(loop, loop[1:] + loop[:1]):
                key = (a, b) if a < b else (b, a)
                line(n, "ORIENTED_EDGE('',*,*,#%d," + (".T.);" if a < b else ".F.);"), ("id", edge_id[index[key]]))
                n += 1
            line(n, "EDGE_LOOP('',(" + ",".join(["#%d"] * (n - first)) + "));", *[("id", k) for k in range(first, n)])
            line(n + 1, "FACE_BOUND('',#%d,.T.);", ("id", n))
            line(n + 2, "DIRECTION('',%s);", ("xyz", n_vertices + n_e + j))
            line(n + 3, "DIRECTION('',%s);", ("xyz", n_vertices + n_e + n_f + j))
            line(n + 4, "AXIS2_PLACEMENT_3D('',#%d,#%d,#%d);", ("id", point[loop[0]]), ("id", n + 2), ("id", n + 3))
            line(n + 5, "PLANE('',#%d);", ("id", n + 4))
            line(n + 6, "ADVANCED_FACE('',(#%d),#%d,.T.);", ("id", n + 1), ("id", n + 5))
            faces_id.append(n + 6)
            n += 7
        line(n, "CLOSED_SHELL('',(" + ",".join(["#%d"] * n_f) + "));", *[("id", k) for k in faces_id])
        self.shell = n
        self.brep = n + 1
        self.count = n + 2 + PRODUCT_ENTITIES
        self.body = "\n".join(parts) + "\n"
        kinds = np.array([k == "id" for k, _ in args])
        values = np.array([v for _, v in args], dtype=np.int64)
        self.n_args = len(args)
        self.id_columns = np.flatnonzero(kinds)
        self.offsets = values[kinds]
        self.xyz_columns = np.flatnonzero(~kinds)
        self.triple = values[~kinds]

    def triples(self, vertices: NDArray[np.float64]) -> NDArray[np.float64]:
        """(K, T, 3) the triples of K plies (vertices (K, V, 3)): vertices, edge directions, normals, references."""
        v = vertices
        d = v[:, self.edges[:, 1]] - v[:, self.edges[:, 0]]
        d /= np.linalg.norm(d, axis=2, keepdims=True)
        normals, refs = [], []
        for loop in self.loops:
            p = v[:, loop]
            nrm = np.cross(p, np.roll(p, -1, axis=1)).sum(axis=1)  # Newell
            nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            r = p[:, 1] - p[:, 0]
            r -= np.einsum("ij,ij->i", r, nrm)[:, None] * nrm
            r /= np.linalg.norm(r, axis=1, keepdims=True)
            normals.append(nrm)
            refs.append(r)
        return np.concatenate([v, d, np.stack(normals, axis=1), np.stack(refs, axis=1)], axis=1)


def _triple_texts(values: NDArray[np.float64]) -> list[str]:
    """``(x,y,z)`` texts of rows (n, 3), every number a STEP REAL with a point: the shortest
    round trip (``repr``) where that has no exponent, else 17 digits in ``%E`` form."""
    flat = np.asarray(values, dtype=np.float64).ravel()
    texts = list(map(repr, flat.tolist()))
    size = np.abs(flat)
    for k in np.flatnonzero(((size < 1e-4) & (size != 0)) | (size >= 1e16)).tolist():  # repr's exponent form
        texts[k] = "%.16E" % flat[k]
    triples = iter(texts)
    return ["(%s,%s,%s)" % t for t in zip(triples, triples, triples)]


def _product_text(name: str, n: int, brep: int, style: int, c: dict) -> str:
    return (
        f"#{n}=MANIFOLD_SOLID_BREP('{name}',#{n - 1});\n"
        f"#{n + 1}=PRODUCT('{name}','{name}','',(#{c['product_context']}));\n"
        f"#{n + 2}=PRODUCT_DEFINITION_FORMATION('','',#{n + 1});\n"
        f"#{n + 3}=PRODUCT_DEFINITION('design','',#{n + 2},#{c['definition_context']});\n"
        f"#{n + 4}=PRODUCT_DEFINITION_SHAPE('','',#{n + 3});\n"
        f"#{n + 5}=ADVANCED_BREP_SHAPE_REPRESENTATION('',(#{c['axis']},#{n}),#{c['context']});\n"
        f"#{n + 6}=SHAPE_DEFINITION_REPRESENTATION(#{n + 4},#{n + 5});\n"
        f"#{n + 7}=NEXT_ASSEMBLY_USAGE_OCCURRENCE('{n}','{name}','',#{c['root_definition']},#{n + 3},$);\n"
        f"#{n + 8}=PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',#{n + 7});\n"
        f"#{n + 9}=(REPRESENTATION_RELATIONSHIP('','',#{n + 5},#{c['root_representation']})"
        f"REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#{c['identity']})SHAPE_REPRESENTATION_RELATIONSHIP());\n"
        f"#{n + 10}=CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(#{n + 9},#{n + 8});\n"
        f"#{n + 11}=STYLED_ITEM('color',(#{style}),#{n});\n"
    )


def _write_chunk(solids: Sequence[StepSolid], start: int, ctx: dict, path: str) -> list[int]:
    """Format plies from entity ``start`` into ``path``, grouped by topology and vectorised;
    returns their styled items' numbers."""
    counts = np.array([entity_count(s) for s in solids], dtype=np.int64)
    first = start + np.r_[0, np.cumsum(counts)[:-1]]
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(solids):
        groups.setdefault((len(s.vertices), tuple(tuple(f) for f in s.faces)), []).append(i)
    texts: list[str] = [""] * len(solids)
    for (n_vertices, faces), members in groups.items():
        template = _Template(faces, n_vertices)
        v = np.stack([np.asarray(solids[i].vertices, dtype=np.float64) for i in members])
        triples = template.triples(v)  # (K, T, 3)
        words = np.array(_triple_texts(triples.reshape(-1, 3)), dtype=object).reshape(len(members), -1)
        args = np.empty((len(members), template.n_args), dtype=object)
        ids = first[members][:, None] + template.offsets[None, :]
        args[:, template.id_columns] = ids
        args[:, template.xyz_columns] = words[:, template.triple]
        body = template.body
        for row, i in zip(args.tolist(), members):
            s = solids[i]
            n = int(first[i]) + template.brep
            texts[i] = body % tuple(row) + _product_text(
                _name(s.name), n, n, ctx["styles"][s.colour], ctx
            )
    with open(path, "w", encoding="ascii", newline="\n") as handle:
        handle.write("".join(texts))
    return (first + counts - 1).tolist()


def _head(name: str, colours: Sequence[tuple[float, float, float]]) -> tuple[list[str], dict[str, int], int]:
    """Header and shared entities (contexts, units, identity placement, root product, colour styles)."""
    name = _name(name)
    lines = [
        "ISO-10303-21;",
        "HEADER;",
        "FILE_DESCRIPTION(('fabkit thick panels'),'2;1');",
        f"FILE_NAME('{name}','',(''),(''),'fabkit thick_panels.step','fabkit','');",
        "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));",
        "ENDSEC;",
        "DATA;",
        "#1=APPLICATION_CONTEXT('core data for automotive mechanical design processes');",
        "#2=APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#1);",
        "#3=PRODUCT_CONTEXT('',#1,'mechanical');",
        "#4=PRODUCT_DEFINITION_CONTEXT('part definition',#1,'design');",
        "#5=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.));",
        "#6=(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.));",
        "#7=(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT());",
        "#8=UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#5,'distance_accuracy_value','confusion accuracy');",
        "#9=(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#8))"
        "GLOBAL_UNIT_ASSIGNED_CONTEXT((#5,#6,#7))REPRESENTATION_CONTEXT('Context #1','3D Context with UNIT and UNCERTAINTY'));",
        "#10=CARTESIAN_POINT('',(0.,0.,0.));",
        "#11=DIRECTION('',(0.,0.,1.));",
        "#12=DIRECTION('',(1.,0.,0.));",
        "#13=AXIS2_PLACEMENT_3D('',#10,#11,#12);",
        "#14=ITEM_DEFINED_TRANSFORMATION('','',#13,#13);",
        f"#15=PRODUCT('{name}','{name}','',(#3));",
        "#16=PRODUCT_DEFINITION_FORMATION('','',#15);",
        "#17=PRODUCT_DEFINITION('design','',#16,#4);",
        "#18=PRODUCT_DEFINITION_SHAPE('','',#17);",
        "#19=SHAPE_REPRESENTATION('',(#13),#9);",
        "#20=SHAPE_DEFINITION_REPRESENTATION(#18,#19);",
        "#21=DRAUGHTING_PRE_DEFINED_CURVE_FONT('continuous');",
    ]
    n = 22
    styles = []
    for r, g, b in colours:
        lines += [
            f"#{n}=COLOUR_RGB('',{_real(r)},{_real(g)},{_real(b)});",
            f"#{n + 1}=FILL_AREA_STYLE_COLOUR('',#{n});",
            f"#{n + 2}=FILL_AREA_STYLE('',(#{n + 1}));",
            f"#{n + 3}=SURFACE_STYLE_FILL_AREA(#{n + 2});",
            f"#{n + 4}=SURFACE_SIDE_STYLE('',(#{n + 3}));",
            f"#{n + 5}=SURFACE_STYLE_USAGE(.BOTH.,#{n + 4});",
            f"#{n + 6}=CURVE_STYLE('',#21,POSITIVE_LENGTH_MEASURE(0.1),#{n});",
            f"#{n + 7}=PRESENTATION_STYLE_ASSIGNMENT((#{n + 5},#{n + 6}));",
        ]
        styles.append(n + 7)
        n += 8
    ctx = {
        "product_context": 3, "definition_context": 4, "context": 9, "axis": 13, "identity": 14,
        "root_definition": 17, "root_representation": 19,
    }
    ctx["styles"] = styles  # type: ignore[assignment]
    return lines, ctx, n


CHUNK_STRIDE = 1 << 24
"""Entity numbers reserved per chunk (numbers need not be contiguous): a worker numbers its
chunk from ``base + k * CHUNK_STRIDE`` without knowing the other chunks' sizes."""

_MAKER: Callable[[int, int], Sequence[StepSolid]] | None = None


def _set_maker(maker: Callable[[int, int], Sequence[StepSolid]]) -> None:
    global _MAKER
    _MAKER = maker


def _chunk_job(a: int, b: int, start: int, ctx: dict, path: str) -> list[int]:
    assert _MAKER is not None
    return _write_chunk(_MAKER(a, b), start, ctx, path)


def write_step(
    count: int,
    make_solids: Callable[[int, int], Sequence[StepSolid]],
    path: str | os.PathLike,
    *,
    name: str = "panels",
    colours: Sequence[tuple[float, float, float]] = ((0.8, 0.8, 0.8),),
    workers: int | None = None,
) -> None:
    """Write ``count`` solids as one STEP assembly to ``path`` (not atomically: callers stage it).

    Args:
        make_solids: ``make_solids(a, b)`` gives solids ``a..b-1``; called in
            the worker that formats them (so building them is parallel too).
        workers: processes formatting chunks of :data:`CHUNK_PLIES`; ``None``
            picks ``min(cpu count, chunks)`` from :data:`WORKER_MIN_PLIES`
            solids, ``1`` formats here (the serial fallback).
    """
    head, ctx, base = _head(name, colours)
    bounds = list(range(0, count, CHUNK_PLIES)) + [count]
    chunks = [(bounds[k], bounds[k + 1]) for k in range(len(bounds) - 1)]
    if workers is None:
        workers = min(os.cpu_count() or 1, len(chunks)) if count >= WORKER_MIN_PLIES else 1
    with tempfile.TemporaryDirectory(prefix="fabkit-step-", dir=os.path.dirname(os.path.abspath(path))) as tmp:
        parts = [os.path.join(tmp, f"{k:05d}.part") for k in range(len(chunks))]
        jobs = [(a, b, base + k * CHUNK_STRIDE, ctx, p) for k, ((a, b), p) in enumerate(zip(chunks, parts))]
        if workers > 1 and len(jobs) > 1:
            import multiprocessing as mp

            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            with ProcessPoolExecutor(
                min(workers, len(jobs)), mp_context=mp.get_context(method), initializer=_set_maker,
                initargs=(make_solids,),
            ) as pool:
                styled_parts = list(pool.map(_chunk_job, *zip(*jobs)))
        else:
            styled_parts = [_write_chunk(make_solids(a, b), start, ctx, p) for a, b, start, ctx, p in jobs]
        styled = [s for part in styled_parts for s in part]
        end = max(styled, default=base) + 1
        with open(path, "w", encoding="ascii", newline="\n") as out:
            out.write("\n".join(head) + "\n")
            for p in parts:
                with open(p, encoding="ascii") as handle:
                    shutil.copyfileobj(handle, out, 1 << 22)
            for k in range(0, len(styled), PRESENTATION_ITEMS):
                items = ",".join(f"#{i}" for i in styled[k : k + PRESENTATION_ITEMS])
                out.write(f"#{end}=MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION('',({items}),"
                          f"#{ctx['context']});\n")
                end += 1
            out.write(f"#{end}=PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#15));\n")
            out.write("ENDSEC;\nEND-ISO-10303-21;\n")


def read_step_solids(path: str | os.PathLike) -> tuple[int, float, list[str]]:
    """Read a STEP back with OpenCascade: solid count, total volume (mm^3) and child labels."""
    from build123d import import_step

    shape = import_step(str(Path(path)))
    solids = shape.solids()
    return len(solids), float(sum(s.volume for s in solids)), [c.label for c in shape.children]

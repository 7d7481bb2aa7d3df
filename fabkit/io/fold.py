"""FOLD 1.2 files: read and write crease patterns, folded states and motions.

FOLD stores angles in degrees (valley positive); fabkit uses radians. Frames:
the top level is frame 0 (the key frame); ``file_frames`` holds frames 1..N,
each optionally ``frame_inherit: true`` from ``frame_parent`` (default 0).

A crease pattern is read from the frame classed ``creasePattern`` if there is
one, else from the key frame when it is flat. Keys fabkit does not model are
kept in ``CreasePattern.metadata`` and written back unchanged.

A folded FOLD (as written by :func:`write_folded`) holds the folded form as
its key frame, the flat sheet as a ``creasePattern`` frame that inherits from
it, and any further states of the motion as ``foldedForm`` frames.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence, Union

import numpy as np

from fabkit import limits
from fabkit.errors import FileFormatError, InvalidPattern, index_list
from fabkit.io import validate
from fabkit.io.atomic import atomic_open
from fabkit.io.jsonfile import read_json
from fabkit.model import (
    CreasePattern,
    FoldedState,
    Motion,
    default_fold_angles,
    face_corners,
    fold_percent,
    polygon_signed_areas,
)

PathLike = Union[str, os.PathLike]

FOLD_SPEC = 1.2
CREATOR = "fabkit"

MODELED_KEYS = frozenset(
    {"vertices_coords", "edges_vertices", "edges_assignment", "edges_foldAngle", "faces_vertices", "frame_unit"}
)
"""Frame keys that CreasePattern holds itself; everything else is metadata."""

TOPOLOGY_PREFIXES = ("vertices_", "edges_", "faces_")
FRAME_ONLY_KEYS = frozenset({"frame_inherit", "frame_parent", "frame_classes", "frame_title", "frame_description"})


# ------------------------------------------------------------------ loading
def load_fold(source: PathLike | Mapping[str, Any]) -> dict[str, Any]:
    """The raw FOLD object from a path or a mapping, with JSON errors as FileFormatError."""
    if isinstance(source, Mapping):
        return dict(source)
    path = Path(source)
    data = read_json(path)
    if not isinstance(data, dict):
        raise FileFormatError("a FOLD file holds a JSON object at its top level", where=str(path))
    check_frame_limits(data, where=str(path))
    return data


def check_frame_limits(data: Mapping[str, Any], where: str | None = None) -> None:
    """``file_frames`` a list, its frames within :data:`fabkit.limits.FRAMES`, frames x vertices within
    :data:`fabkit.limits.FRAME_COORDINATES`: checked before any frame is read."""
    frames = data.get("file_frames")
    if frames is None:
        return
    if not isinstance(frames, list):
        raise FileFormatError(f"file_frames must be a list of frames, got {type(frames).__name__}", where=where)
    limits.FRAMES.check(1 + len(frames), where=where, what="frames (file_frames + 1)")
    vertices = max(
        [len(f["vertices_coords"]) for f in [data, *frames] if isinstance(f, dict) and isinstance(f.get("vertices_coords"), list)]
        or [0]
    )
    limits.FRAME_COORDINATES.check((1 + len(frames)) * vertices, where=where, what="frames x vertices")


def frame_count(data: Mapping[str, Any]) -> int:
    """Number of frames: the key frame plus ``file_frames``."""
    frames = data.get("file_frames") or []
    return 1 + len(frames)


def resolve_frame(data: Mapping[str, Any], index: int = 0) -> dict[str, Any]:
    """Frame ``index`` with ``frame_inherit`` applied (0 is the key frame).

    File-level keys (``file_*``) are not part of any frame and are left out.
    """
    frames = data.get("file_frames") or []
    if not isinstance(frames, list):
        raise FileFormatError("file_frames must be a list of frames")
    if index == 0:
        return {k: v for k, v in data.items() if not k.startswith("file_")}
    if not 1 <= index <= len(frames):
        raise FileFormatError(f"frame {index} does not exist (the file has {1 + len(frames)} frames)")
    frame = frames[index - 1]
    if not isinstance(frame, dict):
        raise FileFormatError(f"file_frames[{index - 1}] is not an object")
    if not frame.get("frame_inherit"):
        return dict(frame)
    parent = frame.get("frame_parent", 0)
    if not isinstance(parent, int) or not 0 <= parent < index:
        raise FileFormatError(f"frame {index} has frame_parent {parent!r}; it must be an earlier frame")
    merged = {k: v for k, v in resolve_frame(data, parent).items() if k not in FRAME_ONLY_KEYS}
    merged.update(frame)
    return merged


def frames_classes(data: Mapping[str, Any]) -> list[list[str]]:
    """``frame_classes`` of every frame, key frame first."""
    frames = [data] + list(data.get("file_frames") or [])
    return [list(f.get("frame_classes") or []) if isinstance(f, dict) else [] for f in frames]


def _array(frame: Mapping[str, Any], key: str, dtype, where: str, width: int | None = None) -> np.ndarray | None:
    """A numeric array of the frame, strictly validated (:mod:`fabkit.io.validate`), or None if absent.

    Real JSON numbers only (no strings, booleans or nulls), finite; coordinates
    within the coordinate limit, index arrays whole numbers that can be indices;
    the vertex and edge counts within :data:`fabkit.limits.VERTICES` / ``EDGES``.
    """
    value = frame.get(key)
    if value is None:
        return None
    indices = key == "edges_vertices"
    if isinstance(value, (list, tuple)):
        count_limit = limits.EDGES if indices else limits.VERTICES
        count_limit.check(len(value), where=where, what=f"{key}: {'edge' if indices else 'vertex'} count")
    widths = None if width is None else (width, width + 1)
    arr = validate.number_rows(value, key, where=where, widths=widths, bound=math.inf if indices else None)
    if indices and arr.size:
        validate.check_indices(arr, key, len(frame.get("vertices_coords") or ()), "vertices", where=where, in_range=False)
    return arr


def _faces(frame: Mapping[str, Any], where: str) -> np.ndarray | None:
    """faces_vertices as a padded (F, K) int array (-1 fill), or None if absent."""
    faces = frame.get("faces_vertices")
    if faces is None:
        return None
    if not isinstance(faces, list) or not all(isinstance(f, list) for f in faces):
        raise FileFormatError("faces_vertices must be a list of vertex lists", where=where)
    if not faces:
        return np.zeros((0, 3), dtype=np.int64)
    limits.VERTICES.check(len(faces), where=where, what="faces_vertices: face count")
    validate.check_number_lists(faces, "faces_vertices", where=where, holds="integer vertex indices")  # "2" and true are not indices
    sizes = np.array([len(f) for f in faces])
    try:
        flat = np.array(faces) if (sizes == sizes[0]).all() else np.concatenate(faces)
        if flat.dtype.kind not in "iuf":
            raise TypeError
        if flat.ndim == 2:
            values = flat.astype(np.float64)
        else:
            values = np.full((len(faces), int(sizes.max())), np.nan)
            values[np.arange(values.shape[1])[None, :] < sizes[:, None]] = flat
    except (TypeError, ValueError):
        raise FileFormatError("faces_vertices must hold integer vertex indices", where=where) from None
    present = ~np.isnan(values)
    if (present & (values != np.round(values))).any():
        raise FileFormatError("faces_vertices must hold integer vertex indices", where=where)
    n = len(frame.get("vertices_coords") or ())
    validate.check_indices(values, "faces_vertices", n, "vertices", where=where, padded=True, in_range=False)
    negative = (present & (values < 0)).any(axis=1)
    if negative.any():
        bad = int(np.flatnonzero(negative)[0])
        raise InvalidPattern(f"face {bad} refers to a negative vertex index", faces=(bad,), where=where)
    return np.where(present, values, -1).astype(np.int64)


def _edges_from_faces(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges and B/U assignments of padded faces (F, K) that come without edges."""
    _, a, b = face_corners(faces)
    keys, counts = np.unique(np.column_stack([np.minimum(a, b), np.maximum(a, b)]), axis=0, return_counts=True)
    return keys.astype(np.int64).reshape(-1, 2), np.where(counts == 1, "B", "U").astype("<U1")


def _fold_angles_degrees(frame: Mapping[str, Any], assignment: np.ndarray, where: str) -> np.ndarray:
    """edges_foldAngle (E,) radians; null entries and a missing key default by assignment."""
    default = default_fold_angles(assignment)
    raw = frame.get("edges_foldAngle")
    if raw is None:
        return default
    if not isinstance(raw, list) or len(raw) != len(assignment):
        raise FileFormatError(
            f"edges_foldAngle has {len(raw) if isinstance(raw, list) else '?'} entries for {len(assignment)} edges",
            where=where,
        )
    deg = _angles_degrees(raw, where)
    out = np.radians(deg)
    return np.where(np.isnan(out), default, out)


def _angles_degrees(raw: list, where: str) -> np.ndarray:
    """edges_foldAngle entries (E,) degrees as given, NaN for nulls; strings, booleans, non-finite refused."""
    try:
        return validate.numbers(raw, "edges_foldAngle", where=where, bound=math.inf, allow_null=True)
    except FileFormatError as err:
        raise FileFormatError(f"{str(err).removeprefix(f'{where}: ')} (degrees)", where=where) from None


def _orient_ccw(coords: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Padded faces (F, K) with clockwise ones reversed (files drawn y-down list them clockwise)."""
    sizes = (faces >= 0).sum(axis=1)
    flip = polygon_signed_areas(coords[:, :2], faces) < 0
    cols = np.arange(faces.shape[1])[None, :]
    source = np.where(flip[:, None] & (cols < sizes[:, None]), sizes[:, None] - 1 - cols, cols)
    return np.take_along_axis(faces, source, axis=1)


def crease_pattern_from_frame(frame: Mapping[str, Any], *, where: str = "FOLD") -> CreasePattern:
    """A CreasePattern from one resolved FOLD frame with flat coordinates."""
    coords = _array(frame, "vertices_coords", np.float64, where, width=2)
    if coords is None or coords.size == 0:
        raise FileFormatError("the frame has no vertices_coords", where=where)
    edges = _array(frame, "edges_vertices", np.float64, where, width=2)
    faces = _faces(frame, where)
    assignment = frame.get("edges_assignment")
    if edges is None:
        if faces is None:
            raise FileFormatError("the frame has neither edges_vertices nor faces_vertices", where=where)
        edges, default_assign = _edges_from_faces(faces)
        assignment = default_assign if assignment is None else assignment
    if assignment is None:
        assignment = np.full(len(edges), "U")
    if not isinstance(assignment, (list, np.ndarray)) or len(assignment) != len(edges):
        raise FileFormatError(f"edges_assignment must have one entry per edge ({len(edges)})", where=where)
    if not all(isinstance(a, str) and len(a) == 1 for a in assignment):
        bad = next(i for i, a in enumerate(assignment) if not (isinstance(a, str) and len(a) == 1))
        raise FileFormatError(f"edges_assignment[{bad}] is {assignment[bad]!r}, not one letter", where=where)
    assignment = np.asarray(assignment, dtype="<U1")
    angles = _fold_angles_degrees(frame, np.char.upper(assignment), where)
    joins = np.flatnonzero((np.char.upper(assignment) == "J") & (angles != 0))
    if len(joins):
        raise InvalidPattern(
            f"edges {index_list(joins)} are joins (J: their faces are one face) but have edges_foldAngle "
            f"{np.degrees(angles[joins[0]]):g} deg; a join does not fold",
            edges=joins,
            where=where,
        )
    if faces is not None:
        n = len(coords)
        wrong = (faces >= n).any(axis=1)
        if wrong.any():
            bad = int(np.flatnonzero(wrong)[0])
            raise InvalidPattern(
                f"face {bad} refers to a vertex beyond the {n} there are", faces=(bad,), where=where
            )
        faces = _orient_ccw(coords, faces)
    metadata = {k: v for k, v in frame.items() if k not in MODELED_KEYS and k not in ("frame_inherit", "frame_parent")}
    try:
        return CreasePattern(
            coords,
            edges,
            assignment,
            angles,
            faces,
            frame_unit=str(frame.get("frame_unit") or "mm"),
            metadata=metadata,
        )
    except InvalidPattern as err:
        raise type(err)(
            str(err), vertices=err.vertices, edges=err.edges, faces=err.faces, where=where
        ) from None


def crease_pattern_index(data: Mapping[str, Any]) -> int:
    """Index of the frame that holds the flat crease pattern.

    Raises FileFormatError when there is none (every frame folded); such files
    are read by unfolding (:func:`read_folded`).
    """
    index = _pattern_index(data)
    if index is None:
        raise FileFormatError("no flat crease pattern in the file (no frame classed creasePattern, no flat frame)")
    return index


def _is_flat(coords: np.ndarray) -> bool:
    return coords.ndim == 2 and len(coords) > 0 and (coords.shape[1] == 2 or bool(np.allclose(coords[:, 2:], 0)))


def _pattern_index(data: Mapping[str, Any]) -> int | None:
    """The crease pattern's frame: classed ``creasePattern``, else the first flat frame; None if all are folded.

    A flat frame classed ``foldedForm`` is a crease pattern only if it reads
    as one: a flat-folded form (faces on each other, vertices at one point,
    faces listed both ways round) is folded.
    """
    classes = frames_classes(data)
    for i, c in enumerate(classes):
        if "creasePattern" in c:
            return i
    for i in range(len(classes)):
        frame = resolve_frame(data, i)
        coords = _array(frame, "vertices_coords", np.float64, None)
        coords = np.zeros((0, 2)) if coords is None else coords
        if not _is_flat(coords):
            continue
        if "foldedForm" in classes[i] and not _reads_as_pattern(frame):
            continue
        return i
    return None


def _reads_as_pattern(frame: Mapping[str, Any]) -> bool:
    """True if a flat frame is a valid crease pattern with its faces all listed one way round."""
    try:
        coords = _array(frame, "vertices_coords", np.float64, "FOLD", width=2)
        faces = _faces(frame, "FOLD")
        if faces is not None and len(faces) and coords is not None and (faces < len(coords)).all():
            area = polygon_signed_areas(coords[:, :2], faces)
            if (area > 0).any() and (area < 0).any():
                return False
        crease_pattern_from_frame(frame)
    except (InvalidPattern, FileFormatError):
        return False
    return True


def _frame_name(data: Mapping[str, Any], index: int) -> str:
    frames = [data] + list(data.get("file_frames") or [])
    title = frames[index].get("frame_title") if isinstance(frames[index], dict) else None
    name = "the key frame (frame 0)" if index == 0 else f"frame {index} (file_frames[{index - 1}])"
    return f"{name}{f' {title!r}' if title else ''}"


def validate_frames(data: Mapping[str, Any], where: str = "FOLD") -> None:
    """Every frame's ``vertices_*``, ``edges_*``, ``faces_*`` arrays have one entry per vertex, edge, face.

    Counts come from the (resolved) frame's ``vertices_coords``,
    ``edges_vertices`` and ``faces_vertices``. Raises FileFormatError naming
    the frame and the key.
    """
    for i in range(frame_count(data)):
        frame = resolve_frame(data, i)
        counts = {}
        for prefix, key, noun in (
            ("vertices_", "vertices_coords", "vertices"),
            ("edges_", "edges_vertices", "edges"),
            ("faces_", "faces_vertices", "faces"),
        ):
            if isinstance(frame.get(key), list):
                counts[prefix] = (len(frame[key]), key, noun)
        for k, value in frame.items():
            prefix = next((p for p in counts if k.startswith(p)), None)
            if prefix is None or not isinstance(value, list):
                continue
            n, defining, noun = counts[prefix]
            if len(value) != n:
                raise FileFormatError(
                    f"{_frame_name(data, i)}: {k} has {len(value)} entries for its {n} {noun} (from {defining})",
                    where=where,
                )


def read_crease_pattern(source: PathLike | Mapping[str, Any]) -> CreasePattern:
    """The flat crease pattern of a FOLD file (path or mapping).

    File-level keys are kept in the pattern's metadata so that
    ``write_crease_pattern`` writes them back. A file whose frames are all
    folded gives the crease pattern its folded form unfolds to
    (:func:`read_folded`).
    """
    where = str(source) if not isinstance(source, Mapping) else "FOLD"
    data = load_fold(source)
    try:
        validate_frames(data, where)
        index = _pattern_index(data)
        if index is None:
            return _read_folded_only(data, where)[0]
        frame = resolve_frame(data, index)
    except FileFormatError as err:
        raise FileFormatError(str(err).removeprefix(f"{where}: "), where=where) from None
    return _pattern_from(data, index, frame, where)


def _pattern_from(data: Mapping[str, Any], index: int, frame: dict[str, Any], where: str) -> CreasePattern:
    if index == 0:
        frame.update({k: v for k, v in data.items() if k.startswith("file_")})
        if not frame.get("file_frames"):
            frame.pop("file_frames", None)
    else:
        frame.update({k: v for k, v in data.items() if k.startswith("file_") and k != "file_frames"})
        stash = {k: data[k] for k in ("frame_title", "frame_description", "frame_classes") if k in data}
        key_faces = data.get("faces_vertices")
        if isinstance(key_faces, list) and frame.get("faces_vertices") is not key_faces:
            stash["faces_vertices"] = key_faces  # dropped by folded_dict unless they still fit
        if stash and "foldedForm" in (data.get("frame_classes") or []):
            frame[FOLDED_FRAME_KEY] = stash
    return crease_pattern_from_frame(frame, where=where)


def read_folded(source: PathLike | Mapping[str, Any]) -> tuple[CreasePattern, list[FoldedState]]:
    """The crease pattern and every folded state (``foldedForm`` frames, or 3D coordinates).

    States come in frame order; the key frame, if folded, comes last when the
    file was written by fabkit (its ``fabkit:percent`` is the largest), so
    states are sorted by ``fabkit:percent`` where every state has one.

    A file without a crease pattern (every frame folded, as from other tools)
    is unfolded (:func:`fabkit.unfold.unfold`): the crease pattern is the
    sheet the folded key frame lays flat to, with the key frame's fold angles
    as its targets, and the key frame is the last state.

    Raises:
        FileFormatError: a frame whose arrays disagree with its vertex, edge
            or face count, or a folded frame whose vertex count is not the
            crease pattern's (naming the frame and the key).
        InvalidPattern: a folded form that does not unfold (see
            :func:`fabkit.unfold.unfold`) or whose fold angles and
            assignments contradict its geometry (naming the edge).
    """
    where = str(source) if not isinstance(source, Mapping) else "FOLD"
    data = load_fold(source)
    try:
        validate_frames(data, where)
        cp_index = _pattern_index(data)
        if cp_index is None:
            return _read_folded_only(data, where)
        cp = _pattern_from(data, cp_index, resolve_frame(data, cp_index), where)
        states = _states(data, cp, cp_index, where)
    except FileFormatError as err:
        raise FileFormatError(str(err).removeprefix(f"{where}: "), where=where) from None
    return cp, states


def _states(data: Mapping[str, Any], cp: CreasePattern, cp_index: int, where: str) -> list[FoldedState]:
    """Folded states of every frame but the crease pattern's: classed foldedForm, or 3D and not flat."""
    states: list[FoldedState] = []
    for i, classes in enumerate(frames_classes(data)):
        if i == cp_index:
            continue
        frame = resolve_frame(data, i)
        raw_coords = frame.get("vertices_coords")
        if not isinstance(raw_coords, list) or not raw_coords:
            continue
        coords = _array(frame, "vertices_coords", np.float64, where)
        if coords.ndim != 2 or coords.shape[1] not in (2, 3):
            raise FileFormatError(f"{_frame_name(data, i)}: vertices_coords must be [x, y, z] rows", where=where)
        if "foldedForm" not in classes and _is_flat(coords):
            continue  # another flat frame (a second pattern, a graph): not a state
        if coords.shape[0] != cp.num_vertices:
            raise FileFormatError(
                f"{_frame_name(data, i)}: vertices_coords has {coords.shape[0]} vertices, "
                f"the crease pattern ({_frame_name(data, cp_index)}) {cp.num_vertices}",
                where=where,
            )
        raw = frame.get("edges_foldAngle")
        if isinstance(raw, list) and len(raw) != cp.num_edges:
            raise FileFormatError(
                f"{_frame_name(data, i)}: edges_foldAngle has {len(raw)} entries, "
                f"the crease pattern {cp.num_edges} edges",
                where=where,
            )
        angles = np.radians(np.nan_to_num(_angles_degrees(raw, where), nan=0.0)) if isinstance(raw, list) else None
        percent = frame.get("fabkit:percent")
        if percent is None and angles is not None:
            percent = fold_percent(angles, cp.edges_foldAngle)  # files from elsewhere carry no percent
        states.append(FoldedState(cp, coords, angles, None if percent is None else float(percent)))
    if states and all(s.percent is not None for s in states):
        states.sort(key=lambda s: s.percent)
    return states


# --------------------------------------------------------- folded form only
FOLDED_FRAME_KEY = "fabkit:foldedFrame"
"""Metadata (never written under this name): keys of the folded key frame that the pattern's
frame does not share, written back by :func:`folded_dict`: its ``faces_vertices`` where they run
the other way round from the pattern's counter-clockwise faces (``faceOrders`` refer to them),
and its ``frame_title``, ``frame_description``, ``frame_classes``."""

ANGLE_TOLERANCE_DEG = 0.5
"""How far (degrees) a file's edges_foldAngle, or its M/V sign, may disagree with the geometry of its faces."""


def _read_folded_only(data: Mapping[str, Any], where: str) -> tuple[CreasePattern, list[FoldedState]]:
    """Crease pattern and states of a file whose frames are all folded: unfold the key frame."""
    n = frame_count(data)
    key = next(
        (i for i in range(n) if isinstance(resolve_frame(data, i).get("faces_vertices"), list)),
        None,
    )
    if key is None:
        raise FileFormatError(
            "no flat crease pattern in the file, and no folded frame with faces_vertices to unfold", where=where
        )
    frame = resolve_frame(data, key)
    extra = {k: v for k, v in data.items() if k.startswith("file_") and k != "file_frames"}
    cp, state = crease_pattern_from_folded_frame(frame, file_keys=extra, where=where)
    states = [state]
    for i in range(n):
        if i == key:
            continue
        other = resolve_frame(data, i)
        if not isinstance(other.get("vertices_coords"), list):
            continue
        coords = _array(other, "vertices_coords", np.float64, where)
        if coords.ndim != 2 or coords.shape[0] != cp.num_vertices:
            raise FileFormatError(
                f"{_frame_name(data, i)}: vertices_coords has {coords.shape[0]} vertices, "
                f"the unfolded {_frame_name(data, key)} {cp.num_vertices}",
                where=where,
            )
        from fabkit.unfold import dihedral_angles

        raw = other.get("edges_foldAngle")
        if isinstance(raw, list) and len(raw) == cp.num_edges:
            angles = np.radians(np.nan_to_num(_angles_degrees(raw, where), nan=0.0))
        else:
            angles, _ = dihedral_angles(coords, cp.faces_vertices, cp.edges_vertices, cp.edges_faces)
            angles = np.where(cp.boundary_edges, 0.0, angles)
        states.append(FoldedState(cp, coords, angles, float(fold_percent(angles, cp.edges_foldAngle))))
    states.sort(key=lambda s: s.percent)
    return cp, states


def crease_pattern_from_folded_frame(
    frame: Mapping[str, Any],
    *,
    file_keys: Mapping[str, Any] | None = None,
    rel_tol: float | None = None,
    where: str = "FOLD",
) -> tuple[CreasePattern, FoldedState]:
    """The crease pattern a folded frame unfolds to, and the frame as its folded state.

    The pattern keeps the frame's vertex, edge and face indices (faces listed
    clockwise relative to the rest are reversed, ``faceOrders`` follow them).
    Its target ``edges_foldAngle`` are the folded angles: the file's where it
    gives them (checked against the faces within
    :data:`ANGLE_TOLERANCE_DEG`), else the dihedral angles of the faces.
    Assignments are the file's; ``U`` or none become ``B`` (one face), ``F``
    (flat within the unfolding's angle tolerance), ``V`` or ``M`` (sign of the
    angle). ``J`` edges must be flat and get angle 0; ``C`` edges are slits.
    Faces lying on each other (+-180 deg) take their sign from the file's
    angle, assignment, or ``faceOrders``; with none of these the edge is refused.
    """
    from fabkit.unfold import DEFAULT_REL_TOL, mirror, unfold

    coords = _array(frame, "vertices_coords", np.float64, where)
    if coords is None or coords.ndim != 2 or coords.shape[1] not in (2, 3) or not len(coords):
        raise FileFormatError("the folded frame's vertices_coords must be [x, y, z] rows", where=where)
    if coords.shape[1] == 2:
        coords = np.column_stack([coords, np.zeros(len(coords))])
    if not np.isfinite(coords).all():
        bad = np.flatnonzero(~np.isfinite(coords).all(axis=1))
        raise InvalidPattern(f"folded vertices {bad.tolist()[:8]} are not finite", vertices=bad, where=where)
    faces = _faces(frame, where)
    if faces is None or not len(faces):
        raise FileFormatError("a folded form without faces_vertices cannot be unfolded", where=where)
    if (faces >= len(coords)).any():
        bad = int(np.flatnonzero((faces >= len(coords)).any(axis=1))[0])
        raise InvalidPattern(f"face {bad} refers to a vertex beyond the {len(coords)} there are", faces=(bad,), where=where)
    edges, assignment = _edges_and_assignment(frame, faces, where)
    given = assignment is not None
    assign = np.char.upper(assignment) if given else np.full(len(edges), "U")
    file_deg = _optional_degrees(frame, len(edges), where)
    u = unfold(coords, faces, edges, np.isin(assign, ["B", "C"]), rel_tol=rel_tol or DEFAULT_REL_TOL, where=where)
    if _names_other_side(u, assign, file_deg):
        u = mirror(u)
    orders = _face_orders(frame.get("faceOrders"), u.faces_reversed, where)
    angles, target, assign = _folded_angles(u, edges, assign, file_deg, orders, where)

    metadata = {k: v for k, v in frame.items() if k not in MODELED_KEYS and k not in ("frame_inherit", "frame_parent")}
    if u.faces_reversed.any():
        # the folded frame keeps its faces as listed (faceOrders refer to their normals); the pattern's run CCW
        metadata[FOLDED_FRAME_KEY] = {"faces_vertices": frame["faces_vertices"]}
    metadata.update(file_keys or {})
    try:
        cp = CreasePattern(
            u.vertices_coords,
            edges,
            assign,
            target,
            u.faces_vertices,
            frame_unit=str(frame.get("frame_unit") or "mm"),
            metadata=metadata,
        )
    except InvalidPattern as err:
        raise type(err)(
            f"the unfolded sheet is not a valid crease pattern: {err}",
            vertices=err.vertices, edges=err.edges, faces=err.faces, where=where,
        ) from None
    percent = float(fold_percent(angles, target))
    return cp, FoldedState(cp, coords, angles, percent)


def _edges_and_assignment(frame: Mapping[str, Any], faces: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray | None]:
    """edges_vertices (E, 2) int and the file's assignments (E,) or None; edges from faces when absent."""
    edges = _array(frame, "edges_vertices", np.float64, where, width=2)
    assignment = frame.get("edges_assignment")
    if edges is None:
        edges, derived = _edges_from_faces(faces)
        assignment = derived if assignment is None else assignment
    if edges.size and (edges != np.round(edges)).any():
        raise FileFormatError("edges_vertices must hold integer vertex indices", where=where)
    edges = edges.astype(np.int64).reshape(-1, 2)
    if assignment is None:
        return edges, None
    if not isinstance(assignment, (list, np.ndarray)) or len(assignment) != len(edges):
        raise FileFormatError(f"edges_assignment must have one entry per edge ({len(edges)})", where=where)
    if not all(isinstance(a, str) and len(a) == 1 for a in assignment):
        bad = next(i for i, a in enumerate(assignment) if not (isinstance(a, str) and len(a) == 1))
        raise FileFormatError(f"edges_assignment[{bad}] is {assignment[bad]!r}, not one letter", where=where)
    return edges, np.asarray(assignment, dtype="<U1")


def _optional_degrees(frame: Mapping[str, Any], n_edges: int, where: str) -> np.ndarray:
    """edges_foldAngle (E,) degrees, NaN where the file gives none."""
    raw = frame.get("edges_foldAngle")
    if raw is None:
        return np.full(n_edges, np.nan)
    if not isinstance(raw, list) or len(raw) != n_edges:
        raise FileFormatError(f"edges_foldAngle must have one entry per edge ({n_edges})", where=where)
    return _angles_degrees(raw, where)


def _names_other_side(u, assign: np.ndarray, file_deg: np.ndarray) -> bool:
    """True if the file's M/V signs (and angles) disagree with every fold: its faces name the other side the top."""
    tol = np.radians(ANGLE_TOLERANCE_DEG)
    folded = ~u.flat_folded & (np.abs(u.fold_angles) > tol)
    sign = np.where(assign == "V", 1.0, np.where(assign == "M", -1.0, 0.0))
    sign = np.where(np.isfinite(file_deg) & (np.abs(file_deg) > ANGLE_TOLERANCE_DEG), np.sign(file_deg), sign)
    use = folded & (sign != 0)
    agree = int((np.sign(u.fold_angles[use]) == sign[use]).sum())
    return agree == 0 and int(use.sum()) > 0


def _face_orders(raw: Any, reversed_faces: np.ndarray, where: str) -> list | None:
    """faceOrders with the sign flipped where the face ``g`` of ``[f, g, s]`` was reversed (its normal turned)."""
    if raw is None:
        return None
    if not isinstance(raw, list) or not all(isinstance(t, list) and len(t) == 3 for t in raw):
        raise FileFormatError("faceOrders must be a list of [f, g, s] triples", where=where)
    if not reversed_faces.any():
        return raw
    out = []
    for f, g, s in raw:
        flip = isinstance(g, int) and 0 <= g < len(reversed_faces) and reversed_faces[g] and isinstance(s, (int, float))
        out.append([f, g, -s if flip else s])
    return out


def _folded_angles(u, edges: np.ndarray, assign: np.ndarray, file_deg: np.ndarray, orders: list | None, where: str):
    """State angles (E,), target angles (E,) radians and final assignments (E,) of an unfolded form."""
    tol_deg = ANGLE_TOLERANCE_DEG
    geom = u.fold_angles.copy()
    two = (u.edges_faces >= 0).all(axis=1)
    assign = assign.copy()
    assign[~two & np.isin(assign, ["U"])] = "B"
    # faces on each other: the sign comes from the file
    for e in np.flatnonzero(u.flat_folded):
        sign = 0.0
        if np.isfinite(file_deg[e]) and abs(file_deg[e]) > tol_deg:
            sign = float(np.sign(file_deg[e]))
        elif assign[e] in ("M", "V"):
            sign = 1.0 if assign[e] == "V" else -1.0
        else:
            sign = _order_sign(orders, int(u.edges_faces[e, 0]), int(u.edges_faces[e, 1]))
        if sign == 0.0 or assign[e] in ("F", "J"):
            faces_e = f"its faces {int(u.edges_faces[e, 0])} and {int(u.edges_faces[e, 1])} are folded flat onto each other"
            raise InvalidPattern(
                f"edge {e} is assigned {assign[e]} (flat) but {faces_e}"
                if assign[e] in ("F", "J")
                else f"edge {e}: {faces_e} and the file does not say which way "
                "(no M/V assignment, edges_foldAngle or faceOrders)",
                edges=(e,),
                where=where,
            )
        geom[e] = sign * np.pi
    geom_deg = np.degrees(geom)
    bent = np.abs(geom_deg) > tol_deg
    wrong = np.flatnonzero(bent & (assign == "J"))
    if len(wrong):
        e = int(wrong[0])
        raise InvalidPattern(
            f"edge {e} is a join (J: its faces are one face) but its faces meet at a fold of {geom_deg[e]:.4g} deg",
            edges=(e,),
            where=where,
        )
    for letter, sign, name in (("M", -1, "mountain"), ("V", 1, "valley")):
        wrong = np.flatnonzero((assign == letter) & bent & (np.sign(geom_deg) != sign))
        if len(wrong):
            e = int(wrong[0])
            raise InvalidPattern(
                f"edge {e} is assigned {letter} ({name}) but its faces fold it by {geom_deg[e]:+.4g} deg "
                f"(valley positive; {len(wrong)} such edge{'s' if len(wrong) > 1 else ''})",
                edges=wrong,
                where=where,
            )
    given = np.isfinite(file_deg) & two & ~np.isin(assign, ["B", "C"])
    diff = np.abs((file_deg - geom_deg + 180.0) % 360.0 - 180.0)
    wrong = np.flatnonzero(given & (diff > tol_deg))
    if len(wrong):
        e = int(wrong[np.argmax(diff[wrong])])
        raise InvalidPattern(
            f"edge {e}: edges_foldAngle is {file_deg[e]:g} deg but its faces meet at a fold of {geom_deg[e]:.4g} deg "
            f"(tolerance {tol_deg:g} deg; {len(wrong)} such edge{'s' if len(wrong) > 1 else ''})",
            edges=wrong,
            where=where,
        )
    angles = np.where(given, np.radians(np.clip(file_deg, -180.0, 180.0)), geom)
    angles = np.where(np.isin(assign, ["B", "C", "J"]) | ~two, 0.0, angles)
    undecided = assign == "U"
    flat = np.abs(angles) <= u.angle_tolerance
    assign[undecided & flat] = "F"
    assign[undecided & ~flat & (angles > 0)] = "V"
    assign[undecided & ~flat & (angles < 0)] = "M"
    target = np.where(assign == "F", 0.0, angles)
    return angles, target, assign


def _order_sign(orders: list | None, left: int, right: int) -> float:
    """+1 (valley) if faceOrders put one face of a flat fold on the other's top side, -1 below, 0 unknown."""
    for f, g, s in orders or ():
        if {f, g} == {left, right} and s in (1, -1):
            return float(s)
    return 0.0


# ------------------------------------------------------------------ writing
FRAME_PRECISION = 1e-9
"""Rounding of the states a motion writes besides its key frame: coordinates to a power of ten
at most this share of the sheet's size (1e-9 of a 1 m sheet: a micrometre's thousandth),
fold angles to at most this share of 180 degrees (1e-7 deg). Far below any drawing's, cutter's or
printer's precision (a state read back is rigid to 1e-9 of the sheet, where the solver's own
closure is 1e-12), it lets these numbers be written as fixed-point decimals by one ``%``
format: about 3x faster than the shortest exact repr, and 30% shorter on a 40 x 40 Miura-ori.
The key frame (the folded form) and the flat sheet are written exactly: readers build the
crease pattern and the final state from them."""


class Fixed:
    """A float array (k,) or (k, d) to write as fixed-point decimals (``decimals`` digits)."""

    __slots__ = ("array", "decimals")

    def __init__(self, array: Any, decimals: int) -> None:
        self.array = np.asarray(array, dtype=np.float64)
        self.decimals = int(decimals)


def _decimals(quantum: float) -> int:
    """Digits after the point so that one unit of the last digit is at most ``quantum``."""
    return int(min(max(math.ceil(-math.log10(quantum)), 0), 17)) if quantum > 0 else 17


def _dumps_fixed(value: Fixed, inner: str) -> str:
    """JSON text of a :class:`Fixed`: rows one per line (as :func:`dumps` lays out arrays), every
    number as ``"%.{decimals}f" % round(x, decimals)`` writes it (no ``-0.000``): composed as
    characters in numpy (:func:`_fixed_digits`) where the digits fit, else by one ``%`` format."""
    a = value.array
    if not np.isfinite(a).all():
        return json.dumps(a.tolist(), allow_nan=False)  # raises, as for any other value
    if not a.size:
        return json.dumps(a.tolist())
    two_d = a.ndim == 2
    text = _fixed_digits(a, value.decimals, "],\n" + inner + "  [" if two_d else "")
    if text is not None:
        return "[\n" + inner + "  [" + text + "]\n" + inner + "]" if two_d else "[" + text + "]"
    numbers = tuple((np.round(a, value.decimals) + 0.0).ravel().tolist())  # -0.0 + 0.0 == +0.0
    number = f"%.{value.decimals}f"
    if not two_d:
        return "[" + ", ".join([number] * a.size) % numbers + "]"
    row = "[" + ", ".join([number] * a.shape[1]) + "]"
    body = (",\n" + inner + "  ").join([row] * a.shape[0]) % numbers
    return "[\n" + inner + "  " + body + "\n" + inner + "]"


_POW10 = 10 ** np.arange(19, dtype=np.int64)


def _fixed_digits(a: np.ndarray, decimals: int, row_sep: str) -> str | None:
    """The numbers of a finite array ``a`` (k,) or (k, c) exactly as ``"%.{decimals}f"`` writes
    ``round(x, decimals)``, a row's joined by ``", "``, rows by ``row_sep`` (2.5x faster than the
    format); None where that is not certain (no decimals, or 15 digits or more).

    The digits are those of the integer ``n = rint(x 10^d)`` (``np.round`` divides it by ``10^d``
    and, below ``2^52``, printing that double to ``d`` places gives ``n`` back): one row of
    characters per position, composed by whole-array integer arithmetic.
    """
    d = decimals
    n = np.rint(a.ravel() * 10.0**d)
    if d < 1 or not np.abs(n).max(initial=0.0) < 1e15:
        return None
    integer, fraction = np.divmod(np.abs(n).astype(np.int64), _POW10[d])
    digits = np.searchsorted(_POW10[1:16], integer, side="right") + 1  # before the point
    width = int(digits.max(initial=1))
    rows = width + d + 4  # sign, integer digits, point, fraction, two separator bytes
    chars = np.zeros((rows, len(n)), dtype=np.uint8)  # 0: no character
    for j in range(width + 1 + d, width + 1, -1):  # the fraction, last digit first
        chars[j] = fraction % 10 + 48
        fraction //= 10
    chars[width + 1] = 46  # "."
    for j in range(width, 0, -1):
        chars[j] = np.where(digits > width - j, integer % 10 + 48, 0)
        integer //= 10
    negative = np.flatnonzero(n < 0)  # rint gives -0.0 for tiny negatives: no sign, as + 0.0 above
    chars[width - digits[negative], negative] = 45  # "-"
    cols = a.shape[1] if a.ndim == 2 else a.size
    chars[rows - 2], chars[rows - 1] = 44, 32  # ", "
    chars[rows - 2, cols - 1 :: cols], chars[rows - 1, cols - 1 :: cols] = 59, 0  # ";" ends a row
    chars[rows - 2 :, -1] = 0
    by_number = chars.T
    return by_number[by_number != 0].tobytes().decode("ascii").replace(";", row_sep)


class _Rows(list):
    """Rows of numbers from a numeric array (a plain list to everyone else): :func:`dumps`
    lays them out one per line without checking every element's type."""


def _clean(value: Any) -> Any:
    """JSON-ready: numpy to lists (in C, no per-element Python), -0.0 to 0.0."""
    if isinstance(value, Fixed):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            value = value + 0.0  # -0.0 + 0.0 == +0.0
        if value.ndim == 2 and value.dtype.kind in "fiu":
            return _Rows(value.tolist())
        return value.tolist()
    if isinstance(value, (list, tuple)):
        if value and all(type(v) is int for v in value[:64]) and all(type(v) is int for v in value):
            return list(value)
        return [_clean(v) for v in value]
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return _clean(np.asarray(value)) if value.dtype.kind == "f" else value.item()
    if isinstance(value, float) and value == 0.0:
        return 0.0
    return value


def _degrees(angles: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(angles, dtype=float))


def crease_pattern_frame(cp: CreasePattern) -> dict[str, Any]:
    """The FOLD fields of a crease pattern (one frame, no file_* keys)."""
    frame = {k: v for k, v in cp.metadata.items() if not k.startswith("file_") and k != FOLDED_FRAME_KEY}
    frame.update(
        {
            "frame_unit": cp.frame_unit,
            "vertices_coords": cp.vertices_coords,
            "edges_vertices": cp.edges_vertices,
            "edges_assignment": cp.edges_assignment,
            "edges_foldAngle": _degrees(cp.edges_foldAngle),
            "faces_vertices": cp.faces_vertices if (cp.faces_vertices >= 0).all() else cp.faces_list,
        }
    )
    return frame


def _file_header(cp: CreasePattern, classes: Sequence[str]) -> dict[str, Any]:
    header = {k: v for k, v in cp.metadata.items() if k.startswith("file_") and k != "file_frames"}
    header["file_spec"] = FOLD_SPEC
    header.setdefault("file_creator", CREATOR)
    header.setdefault("file_classes", list(classes))
    return header


def crease_pattern_dict(cp: CreasePattern) -> dict[str, Any]:
    """A whole FOLD object for a crease pattern."""
    data = _file_header(cp, ["singleModel"])
    frame = crease_pattern_frame(cp)
    frame.setdefault("frame_classes", ["creasePattern"])
    data.update(frame)
    if "file_frames" in cp.metadata:
        data["file_frames"] = cp.metadata["file_frames"]
    return _clean(data)


def folded_dict(motion: Motion | FoldedState) -> dict[str, Any]:
    """A whole FOLD object for a folded state or a motion (design's folded layout).

    Key frame: the last state (``foldedForm``, 3D coordinates, current fold
    angles). ``file_frames[0]``: the flat sheet (``creasePattern``, inherits,
    2D coordinates, target angles). ``file_frames[1:]``: the earlier states,
    each inheriting everything from the key frame but its own
    ``vertices_coords``, ``edges_foldAngle`` and ``fabkit:percent``.
    """
    return _folded_data(motion, compact=False)


def _folded_data(motion: Motion | FoldedState, compact: bool) -> dict[str, Any]:
    """:func:`folded_dict`; with ``compact`` the earlier states' numbers are :class:`Fixed`
    (written at :data:`FRAME_PRECISION`), the key frame and the flat sheet stay exact."""
    if isinstance(motion, FoldedState):
        motion = Motion.from_states([motion])
    cp = motion.crease_pattern
    final = motion.state(len(motion) - 1)
    data = _file_header(cp, ["singleModel", "animation"] if len(motion) > 1 else ["singleModel"])
    key = crease_pattern_frame(cp)
    stash = _folded_frame(cp)
    key.update({k: v for k, v in stash.items() if k in FRAME_ONLY_KEYS})
    classes = key.pop("frame_classes", None)
    # the classes of a folded frame read from a file (folded-only files) stay; a pattern's become foldedForm
    key["frame_classes"] = list(classes) if isinstance(classes, list) and "foldedForm" in classes else ["foldedForm"]
    if "faces_vertices" in stash:
        key["faces_vertices"] = stash["faces_vertices"]
    key["vertices_coords"] = final.vertices_coords
    key["edges_foldAngle"] = _degrees(final.edges_foldAngle)
    if final.percent is not None and math.isfinite(final.percent):
        key["fabkit:percent"] = float(final.percent)
    key.update(_strain_keys(motion, len(motion) - 1, key))
    data.update(key)
    flat = {
        "frame_classes": ["creasePattern"],
        "frame_inherit": True,
        "frame_parent": 0,
        "vertices_coords": cp.vertices_coords,
        "edges_foldAngle": _degrees(cp.edges_foldAngle),
    }
    if "faces_vertices" in stash:
        flat["faces_vertices"] = cp.faces_vertices if (cp.faces_vertices >= 0).all() else cp.faces_list
    flat.pop("fabkit:percent", None)
    frames = [flat]
    coords_decimals = _decimals(FRAME_PRECISION * max(float(np.ptp(cp.vertices_coords, axis=0).max(initial=0.0)), 1e-300))
    angle_decimals = _decimals(FRAME_PRECISION * 180.0)
    for i in range(len(motion) - 1):
        s = motion.state(i)
        coords, angles = s.vertices_coords, _degrees(s.edges_foldAngle)
        if compact:
            coords, angles = Fixed(coords, coords_decimals), Fixed(angles, angle_decimals)
        frame = {
            "frame_classes": ["foldedForm"],
            "frame_inherit": True,
            "frame_parent": 0,
            "vertices_coords": coords,
            "edges_foldAngle": angles,
        }
        if s.percent is not None and math.isfinite(s.percent):
            frame["fabkit:percent"] = float(s.percent)
        frame.update(_strain_keys(motion, i))
        frames.append(frame)
    data["file_frames"] = frames
    return _clean(data)


STRAIN_KEY = "fabkit:faces_strain"
ANGLE_ERROR_KEY = "fabkit:edges_angleError"
"""Per-state keys of a compliant fold (:class:`fabkit.compliant.CompliantMotion`): mean absolute
bar strain of each face, and each edge's fold angle minus the state's percent of its target (degrees)."""


def _strain_keys(motion: Motion, i: int, key: dict[str, Any] | None = None) -> dict[str, Any]:
    """The strain keys of state ``i`` of a motion that carries them; else none, and
    stale ones (read into the pattern's metadata) dropped from the key frame ``key``."""
    strain = getattr(motion, "faces_strain", None)
    error = getattr(motion, "edges_angleError", None)
    if strain is None or error is None:
        if key is not None:
            key.pop(STRAIN_KEY, None)
            key.pop(ANGLE_ERROR_KEY, None)
        return {}
    return {STRAIN_KEY: np.asarray(strain[i]), ANGLE_ERROR_KEY: _degrees(error[i])}


def _folded_frame(cp: CreasePattern) -> dict[str, Any]:
    """The folded key frame's own keys (:data:`FOLDED_FRAME_KEY`); its face lists only if they still fit.

    Each face list must hold the same vertices as the pattern's face of its
    index (a pattern re-indexed since, e.g. triangulated, drops them).
    """
    stash = cp.metadata.get(FOLDED_FRAME_KEY)
    if not isinstance(stash, Mapping):
        return {}
    out = dict(stash)
    faces = out.get("faces_vertices")
    if faces is not None:
        fits = isinstance(faces, list) and len(faces) == cp.num_faces and all(
            isinstance(row, list) and sorted(row) == sorted(own) for row, own in zip(faces, cp.faces_list)
        )
        if not fits or faces == cp.faces_list:
            out.pop("faces_vertices")
    return out


def dumps(data: Mapping[str, Any]) -> str:
    """FOLD JSON text: one key per line, arrays of rows one row per line, numbers compact.

    Every value is encoded by the standard library's C encoder (an indented
    ``json.dumps`` runs in Python, ~50x slower on a 100,000-vertex mesh).
    """
    return _dumps_object(data, "") + "\n"


def _dumps_object(data: Mapping[str, Any], pad: str) -> str:
    inner = pad + " "
    items = []
    for key, value in data.items():
        if isinstance(value, Fixed):
            text = _dumps_fixed(value, inner)
        elif isinstance(value, Mapping):
            text = _dumps_object(value, inner)
        elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            text = "[\n" + ",\n".join(inner + "  " + _dumps_object(v, inner + "  ").lstrip() for v in value)
            text += "\n" + inner + "]"
        elif isinstance(value, list) and value and isinstance(value[0], list) and (
            isinstance(value, _Rows) or _numeric_rows(value)
        ):
            rows = json.dumps(value, allow_nan=False)[1:-1].replace("], [", "],\n" + inner + "  [")
            text = "[\n" + inner + "  " + rows + "\n" + inner + "]"
        else:
            text = json.dumps(value, allow_nan=False)
        items.append(f"{inner}{json.dumps(key)}: {text}")
    return "{\n" + ",\n".join(items) + "\n" + pad + "}"


def _numeric_rows(rows: list) -> bool:
    """True if ``rows`` is a list of lists of numbers (no strings that could hold ``"], ["``)."""
    return all(isinstance(r, list) and all(isinstance(x, (int, float)) for x in r) for r in rows)


def write_fold(path: PathLike, data: Mapping[str, Any]) -> None:
    """Write a FOLD object all at once (temporary name, then rename)."""
    text = dumps(data)
    with atomic_open(path, "w", encoding="utf-8") as handle:
        handle.write(text)


def write_crease_pattern(path: PathLike, cp: CreasePattern) -> None:
    """Write a crease pattern as a FOLD file."""
    write_fold(path, crease_pattern_dict(cp))


def write_folded(path: PathLike, motion: Motion | FoldedState) -> None:
    """Write a folded state or a motion as a folded FOLD file."""
    write_fold(path, _folded_data(motion, compact=True))


# ------------------------------------------------------------------ slits
def refuse_shared_slits(cp: CreasePattern, *, where: str | None = None) -> None:
    """Refuse a pattern to fold whose slits (``C`` edges with paper on both sides) share their vertices.

    FOLD draws a slit as one edge between two faces, its two sides on the
    same vertices; a solver that moves vertices cannot open it (the rigid
    solver treats the slit as boundary and then places the shared vertices
    from one side only: the other side's faces come out distorted). Split
    the slit's vertices (a ``B`` edge on each side) to fold it.
    """
    two = (cp.edges_faces >= 0).all(axis=1)
    slits = np.flatnonzero((cp.edges_assignment == "C") & two)
    if len(slits):
        e = int(slits[0])
        raise InvalidPattern(
            f"edges {index_list(slits)} are slits (C) between faces {int(cp.edges_faces[e, 0])} and "
            f"{int(cp.edges_faces[e, 1])} whose sides share vertices {cp.edges_vertices[e].tolist()}: folding cannot "
            "open them; give each side its own vertices (two B edges) to fold the pattern",
            edges=slits,
            where=where,
        )

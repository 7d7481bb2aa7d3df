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

from fabkit.errors import FileFormatError, InvalidPattern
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
    return data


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
    value = frame.get(key)
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=dtype)
    except (ValueError, TypeError):
        raise FileFormatError(f"{key} must be a list of numbers", where=where) from None
    if width is not None and arr.size and (arr.ndim != 2 or arr.shape[1] not in (width, width + 1)):
        raise FileFormatError(f"{key} must be a list of [{'x, y' if width == 2 else 'u, v'}] entries", where=where)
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
    try:
        deg = np.array([np.nan if a is None else float(a) for a in raw])
    except (TypeError, ValueError):
        raise FileFormatError("edges_foldAngle must hold numbers (degrees)", where=where) from None
    out = np.radians(deg)
    return np.where(np.isnan(out), default, out)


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
    """Index of the frame that holds the flat crease pattern."""
    classes = frames_classes(data)
    for i, c in enumerate(classes):
        if "creasePattern" in c:
            return i
    for i in range(len(classes)):
        frame = resolve_frame(data, i)
        coords = np.asarray(frame.get("vertices_coords") or [], dtype=float)
        if coords.ndim == 2 and (coords.shape[1] == 2 or np.allclose(coords[:, 2:], 0)):
            return i
    raise FileFormatError("no flat crease pattern in the file (no frame classed creasePattern, no flat frame)")


def read_crease_pattern(source: PathLike | Mapping[str, Any]) -> CreasePattern:
    """The flat crease pattern of a FOLD file (path or mapping).

    File-level keys are kept in the pattern's metadata so that
    ``write_crease_pattern`` writes them back.
    """
    where = str(source) if not isinstance(source, Mapping) else "FOLD"
    data = load_fold(source)
    try:
        index = crease_pattern_index(data)
        frame = resolve_frame(data, index)
    except FileFormatError as err:
        raise FileFormatError(str(err), where=where) from None
    if index == 0:
        frame.update({k: v for k, v in data.items() if k.startswith("file_")})
        if not frame.get("file_frames"):
            frame.pop("file_frames", None)
    else:
        frame.update({k: v for k, v in data.items() if k.startswith("file_") and k != "file_frames"})
    return crease_pattern_from_frame(frame, where=where)


def read_folded(source: PathLike | Mapping[str, Any]) -> tuple[CreasePattern, list[FoldedState]]:
    """The crease pattern and every folded state (``foldedForm`` frames with 3D coordinates).

    States come in frame order; the key frame, if folded, comes last when the
    file was written by fabkit (its ``fabkit:percent`` is the largest), so
    states are sorted by ``fabkit:percent`` where every state has one.
    """
    where = str(source) if not isinstance(source, Mapping) else "FOLD"
    data = load_fold(source)
    cp = read_crease_pattern(data)
    cp_index = crease_pattern_index(data)
    states: list[FoldedState] = []
    for i, classes in enumerate(frames_classes(data)):
        if i == cp_index:
            continue
        frame = resolve_frame(data, i)
        coords = np.asarray(frame.get("vertices_coords") or [], dtype=float)
        if coords.shape != (cp.num_vertices, 3) and not ("foldedForm" in classes and coords.shape[0] == cp.num_vertices):
            continue
        if coords.shape[0] != cp.num_vertices:
            raise FileFormatError(
                f"frame {i} has {coords.shape[0]} vertices, the crease pattern {cp.num_vertices}", where=where
            )
        raw = frame.get("edges_foldAngle")
        angles = (
            np.radians(np.array([0.0 if a is None else float(a) for a in raw]))
            if isinstance(raw, list) and len(raw) == cp.num_edges
            else None
        )
        percent = frame.get("fabkit:percent")
        if percent is None and angles is not None:
            percent = fold_percent(angles, cp.edges_foldAngle)  # files from elsewhere carry no percent
        states.append(FoldedState(cp, coords, angles, None if percent is None else float(percent)))
    if states and all(s.percent is not None for s in states):
        states.sort(key=lambda s: s.percent)
    return cp, states


# ------------------------------------------------------------------ writing
def _clean(value: Any) -> Any:
    """JSON-ready: numpy to lists (in C, no per-element Python), -0.0 to 0.0."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            value = value + 0.0  # -0.0 + 0.0 == +0.0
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
    frame = {k: v for k, v in cp.metadata.items() if not k.startswith("file_")}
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
    2D coordinates, target angles). ``file_frames[1:]``: the earlier states.
    """
    if isinstance(motion, FoldedState):
        motion = Motion.from_states([motion])
    cp = motion.crease_pattern
    final = motion.state(len(motion) - 1)
    data = _file_header(cp, ["singleModel", "animation"] if len(motion) > 1 else ["singleModel"])
    key = {k: v for k, v in crease_pattern_frame(cp).items() if k != "frame_classes"}
    key["frame_classes"] = ["foldedForm"]
    key["vertices_coords"] = final.vertices_coords
    key["edges_foldAngle"] = _degrees(final.edges_foldAngle)
    if final.percent is not None and math.isfinite(final.percent):
        key["fabkit:percent"] = float(final.percent)
    data.update(key)
    flat = {
        "frame_classes": ["creasePattern"],
        "frame_inherit": True,
        "frame_parent": 0,
        "vertices_coords": cp.vertices_coords,
        "edges_foldAngle": _degrees(cp.edges_foldAngle),
    }
    flat.pop("fabkit:percent", None)
    frames = [flat]
    for i in range(len(motion) - 1):
        s = motion.state(i)
        frame = {
            "frame_classes": ["foldedForm"],
            "frame_inherit": True,
            "frame_parent": 0,
            "vertices_coords": s.vertices_coords,
            "edges_foldAngle": _degrees(s.edges_foldAngle),
        }
        if s.percent is not None and math.isfinite(s.percent):
            frame["fabkit:percent"] = float(s.percent)
        frames.append(frame)
    data["file_frames"] = frames
    return _clean(data)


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
        if isinstance(value, Mapping):
            text = _dumps_object(value, inner)
        elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            text = "[\n" + ",\n".join(inner + "  " + _dumps_object(v, inner + "  ").lstrip() for v in value)
            text += "\n" + inner + "]"
        elif isinstance(value, list) and value and isinstance(value[0], list) and _numeric_rows(value):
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
    write_fold(path, folded_dict(motion))

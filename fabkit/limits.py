"""Input limits: how much work one input may ask for, checked before the work starts.

Each limit has a default sized so that an input at the limit still runs in
well under 1 GB of memory on the workloads fabkit is built for, and an
environment variable that raises (or lowers) it::

    FABKIT_MAX_JSON_DEPTH=200 fabkit check deep.fold

A refusal names the limit, the value found and how to raise it, in one line:
``JSON nesting depth 5000 exceeds the limit of 64 (FABKIT_MAX_JSON_DEPTH raises it)``.
Values are read from the environment each time a limit is checked, so a test
(or a long-lived process) can change them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from fabkit.errors import InputError


@dataclass(frozen=True)
class Limit:
    """One named limit.

    Attributes:
        what: what is counted, as it reads in a message (``"JSON nesting depth"``).
        env: the environment variable that overrides ``default``.
        default: the value when ``env`` is unset.
        option: a command-line option that sets it too, if any (named in the message).
    """

    what: str
    env: str
    default: float
    option: str | None = None

    @property
    def value(self) -> float:
        """The limit in force: ``env`` if set (a positive number), else ``default``."""
        text = os.environ.get(self.env)
        if text is None or not text.strip():
            return self.default
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (value > 0):  # nan too
            raise InputError(f"must be a positive number, got {text!r}", where=self.env)
        return value

    @property
    def how_to_raise(self) -> str:
        """``FABKIT_MAX_X raises it`` or ``--opt or FABKIT_MAX_X raises it``."""
        return f"{self.option + ' or ' if self.option else ''}{self.env} raises it"

    def check(self, found: float, *, where: str | None = None, what: str | None = None) -> None:
        """Raise :class:`InputError` if ``found`` exceeds the limit.

        ``what`` replaces the limit's own description in the message (say
        ``"vertices_coords: 2000000 vertices"`` reads better than the bare count).
        """
        limit = self.value
        if found > limit:
            raise InputError(self.message(found, what=what, limit=limit), where=where)

    def message(self, found: float, *, what: str | None = None, limit: float | None = None) -> str:
        limit = self.value if limit is None else limit
        return f"{what or self.what} {_fmt(found)} exceeds the limit of {_fmt(limit)} ({self.how_to_raise})"


def _fmt(value: float) -> str:
    if isinstance(value, int) or (isinstance(value, float) and value.is_integer() and abs(value) < 1e15):
        return str(int(value))
    return f"{value:.4g}"


MB = 1 << 20

FILE_BYTES = Limit("file size (bytes)", "FABKIT_MAX_FILE_BYTES", 64 * MB)
"""Any input file (FOLD, SVG, ORIPA, fold map, materials): stat first, then read at most this + 1 bytes.

64 MB holds a 250,000-vertex soft-folded FOLD file; parsing that much JSON takes a few
seconds and a few hundred MB (measured: 80 MB of coordinates, 4.8 s of CPU in ``json.loads``).
"""

JSON_DEPTH = Limit("JSON nesting depth", "FABKIT_MAX_JSON_DEPTH", 64)
"""Arrays and objects inside each other (FOLD needs 4; faceOrders, metadata a few more)."""

JSON_CONTAINERS = Limit("JSON arrays and objects", "FABKIT_MAX_JSON_CONTAINERS", 5_000_000)
"""Arrays and objects in one JSON file, counted before parsing: each costs Python 60-100 bytes
(a vertex row is one; 5 million is about 0.5 GB once parsed)."""

SVG_DEPTH = Limit("SVG element depth", "FABKIT_MAX_SVG_DEPTH", 128)
"""Nested groups, ``<svg>`` and ``<use>`` references, counted along one path from the root."""

SVG_ELEMENTS = Limit("SVG expanded element count", "FABKIT_MAX_SVG_ELEMENTS", 200_000)
"""Elements visited with every ``<use>`` expanded (a doubling chain of uses expands exponentially)."""

SEGMENTS = Limit("stroke segments", "FABKIT_MAX_SEGMENTS", 200_000)
"""Straight segments of a drawing (SVG, ORIPA) before planarization."""

CROSSING_CANDIDATES = Limit("candidate crossing pairs", "FABKIT_MAX_CROSSINGS", 2_000_000)
"""Pairs of drawing segments whose boxes overlap (an upper bound of the crossings), before splitting them."""

VERTICES = Limit("vertex count", "FABKIT_MAX_VERTICES", 500_000)
"""Vertices of a pattern read from any file."""

EDGES = Limit("edge count", "FABKIT_MAX_EDGES", 1_500_000)
"""Edges of a pattern read from any file."""

FOLD_VERTICES = Limit("vertex count for folding", "FABKIT_MAX_FOLD_VERTICES", 200_000)
"""Vertices of a pattern given to the rigid solver (``fabkit fold``, ``panels``, ``cut``)."""

FRAMES = Limit("frame count", "FABKIT_MAX_FRAMES", 2_000)
"""Frames of a motion: ``fold --frames``, FOLD ``file_frames``, GIF frames of ``render``."""

FRAME_COORDINATES = Limit("frames x vertices", "FABKIT_MAX_FRAME_COORDINATES", 20_000_000)
"""Vertex positions of a whole motion (frames times vertices; 20 million is ~0.5 GB of coordinates)."""

TRIANGLES = Limit("soft-fold triangles", "FABKIT_MAX_TRIANGLES", 500_000)
"""Triangles of a soft-folding mesh, estimated from the sheet's area and the resolution.

Measured: 39,518 triangles peak at 209 MB (about 1.5 kB a triangle over the 150 MB of the
imports), so 500,000 triangles is about 0.9 GB."""

COORDINATE = Limit("coordinate magnitude", "FABKIT_MAX_COORDINATE", 1e9)
"""Largest |coordinate| of any input, in the file's units (mm): beyond it spatial trees overflow."""

ALL: tuple[Limit, ...] = (
    FILE_BYTES,
    JSON_DEPTH,
    JSON_CONTAINERS,
    SVG_DEPTH,
    SVG_ELEMENTS,
    SEGMENTS,
    CROSSING_CANDIDATES,
    VERTICES,
    EDGES,
    FOLD_VERTICES,
    FRAMES,
    FRAME_COORDINATES,
    TRIANGLES,
    COORDINATE,
)

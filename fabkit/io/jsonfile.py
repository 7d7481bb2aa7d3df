"""Reading JSON files with errors that say where: missing file, bad encoding, bad syntax, limits.

Only regular files are read, with a size cap (:func:`fabkit.io.validate.read_regular_bytes`);
the nesting depth and the number of arrays and objects are measured before parsing
(:data:`fabkit.limits.JSON_DEPTH`, :data:`fabkit.limits.JSON_CONTAINERS`), so deep nesting is
refused in one line instead of a RecursionError, and a file of millions of tiny lists before
it takes gigabytes; ``NaN`` and ``Infinity``
(which Python's parser would accept) are refused as not JSON.
"""

from __future__ import annotations

import gc
import json
import os
from pathlib import Path
from typing import Any, Union

from fabkit import limits
from fabkit.errors import FileFormatError
from fabkit.io.validate import json_shape, read_regular_bytes

PathLike = Union[str, os.PathLike]


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_json(path: PathLike) -> Any:
    """The parsed JSON value of a file.

    Raises:
        InputError: the file is missing, not a regular file, too large or unreadable.
        FileFormatError: the text is not UTF-8 JSON (line and column named), nests
            deeper than :data:`fabkit.limits.JSON_DEPTH`, or holds NaN/Infinity.
    """
    name = str(Path(path))
    data = read_regular_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise FileFormatError(f"not UTF-8 text (byte {err.start}: {err.reason})", where=name) from None
    return parse_json(text, where=name, raw=data)


def parse_json(text: str, *, where: str | None = None, raw: bytes | None = None) -> Any:
    """Parse JSON text with the depth limit and without NaN/Infinity (see :func:`read_json`)."""
    depth, containers = json_shape(raw if raw is not None else text.encode("utf-8", "surrogatepass"))
    limits.JSON_DEPTH.check(depth, where=where)
    limits.JSON_CONTAINERS.check(containers, where=where)
    collecting = gc.isenabled()
    gc.disable()  # millions of new lists, none cyclic: the collector's passes cost a fifth of the parse
    try:
        return json.loads(text, parse_constant=_no_constants)
    except json.JSONDecodeError as err:
        raise FileFormatError(
            f"not valid JSON at line {err.lineno}, column {err.colno}: {err.msg}", where=where
        ) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise FileFormatError(
            limits.JSON_DEPTH.message(depth, what="JSON nesting depth"), where=where
        ) from None
    except ValueError as err:  # NaN/Infinity, an integer of more than 4300 digits
        raise FileFormatError(f"not valid JSON: {err}", where=where) from None
    finally:
        if collecting:
            gc.enable()

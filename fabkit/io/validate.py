"""Checks shared by every reader (FOLD, SVG, ORIPA, fold-map JSON): files, numbers, indices.

- Files: only regular files are read (a directory, a named pipe, a device, a
  socket is refused by what it is), stat first, then at most
  :data:`fabkit.limits.FILE_BYTES` + 1 bytes.
- Numbers: real JSON numbers (not strings, not booleans, not null), finite,
  within +-:data:`fabkit.limits.COORDINATE` (1e9 in the file's units).
- Indices: integers in range; an index of 1e20 is named as 1e+20.

Each check raises :class:`~fabkit.errors.FileFormatError` (or
:class:`~fabkit.errors.InputError` for files) naming the key, the entry and
the value, with ``where=`` the file.
"""

from __future__ import annotations

import errno
import math
from numbers import Real
import os
import re
import stat
from itertools import chain
from typing import Any, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from fabkit import limits
from fabkit.errors import FileFormatError, InputError

PathLike = Union[str, os.PathLike]

_KINDS = (
    (stat.S_ISDIR, "is a directory"),
    (stat.S_ISFIFO, "is a named pipe, not a file"),
    (stat.S_ISCHR, "is a character device, not a file"),
    (stat.S_ISBLK, "is a block device, not a file"),
    (stat.S_ISSOCK, "is a socket, not a file"),
)


# ------------------------------------------------------------------- files
def kind_problem(mode: int) -> str | None:
    """What is wrong with a file of ``st_mode`` ``mode`` for reading, or None for a regular file."""
    for test, problem in _KINDS:
        if test(mode):
            return problem
    return None if stat.S_ISREG(mode) else "is not a regular file"


def check_regular_file(path: PathLike) -> os.stat_result:
    """The stat of ``path`` (symlinks followed) if it is a regular file within the size limit.

    Raises:
        InputError: no such file, not a regular file (named by what it is), too
            large (naming :data:`fabkit.limits.FILE_BYTES`), or not readable.
    """
    name = os.fspath(path)
    try:
        info = os.stat(name)
    except FileNotFoundError:
        if os.path.islink(name):
            raise InputError("is a broken symbolic link", where=name) from None
        raise InputError("no such file", where=name) from None
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", where=name) from None
    problem = kind_problem(info.st_mode)
    if problem:
        raise InputError(problem, where=name)
    limits.FILE_BYTES.check(info.st_size, where=name, what="file size (bytes)")
    return info


def read_regular_bytes(path: PathLike) -> bytes:
    """The bytes of a regular file, read with a cap (the size limit + 1 bytes).

    The file is opened without blocking and checked again on its descriptor,
    so a file swapped for a pipe between the checks cannot hang the read.
    """
    name = os.fspath(path)
    check_regular_file(name)
    cap = int(limits.FILE_BYTES.value)
    try:
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError("no such file", where=name) from None
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}", where=name) from None
    try:
        problem = kind_problem(os.fstat(fd).st_mode)
        if problem:
            raise InputError(problem, where=name)
        with os.fdopen(fd, "rb", closefd=True) as handle:
            fd = -1
            data = handle.read(cap + 1)
    except OSError as err:
        if err.errno == errno.EISDIR:
            raise InputError("is a directory", where=name) from None
        raise InputError(f"cannot read: {err.strerror or err}", where=name) from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > cap:
        raise InputError(limits.FILE_BYTES.message(len(data)), where=name)
    return data


# -------------------------------------------------------------------- JSON
_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_shape(data: bytes) -> tuple[int, int]:
    """(deepest nesting, number of arrays and objects) of JSON text, strings skipped, without parsing it.

    Linear time, memory about the size of the text; brackets that do not
    balance are left for the parser to report.
    """
    brackets = _STRING.sub(b'""', data).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0, 0
    codes = np.frombuffer(brackets, dtype=np.uint8)
    opens = (codes == ord("[")) | (codes == ord("{"))
    steps = np.where(opens, 1, -1).astype(np.int32)
    return int(np.cumsum(steps).max()), int(opens.sum())


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in JSON text (see :func:`json_shape`)."""
    return json_shape(data)[0]


# ----------------------------------------------------------------- numbers
def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, str):
        return f"{value[:20]!r} (a string)"
    if value is None:
        return "null"
    if isinstance(value, (list, dict)):
        return "a list" if isinstance(value, list) else "an object"
    return repr(value)


def _number_text(value: float) -> str:
    return f"{value:g}" if isinstance(value, float) else (str(value) if abs(value) < 10**15 else f"{float(value):g}")


def _first_bad_entry(rows: Sequence[Any], key: str, allow_null: bool = False) -> str | None:
    """``key[i][j] is "1.5" (a string), not a number`` for the first entry that is not a number, or None.

    The slow path behind :func:`number_rows`' type check: numpy scalars and
    other real numbers (from mappings built in Python) pass; booleans do not.
    """
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple, np.ndarray)):
            return f"{key}[{i}] is {_kind(row)}, not a list of numbers"
        for j, x in enumerate(row):
            if x is None and allow_null:
                continue
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, Real):
                return f"{key}[{i}][{j}] is {_kind(x)}, not a number"
    return None


def check_number_lists(value: Any, key: str, *, where: str | None = None, holds: str = "numbers") -> None:
    """A JSON list of lists (rows of any lengths) holding only numbers: no strings, booleans, nulls.

    For ragged arrays (``faces_vertices``) that :func:`number_rows` cannot take.
    """
    if not isinstance(value, list):
        raise FileFormatError(f"{key} must be a list of lists of numbers, got {_kind(value)}", where=where)
    if set(map(type, value)) <= {list} and set(map(type, chain.from_iterable(value))) <= {int, float}:
        return
    problem = _first_bad_entry(value, key)
    if problem:
        raise FileFormatError(f"{problem} ({key} must hold {holds})", where=where)


def number_rows(
    value: Any,
    key: str,
    *,
    where: str | None = None,
    widths: Sequence[int] | None = None,
    bound: float | None = None,
    allow_null: bool = False,
) -> NDArray[np.float64]:
    """A JSON list of number rows as a float array, strictly checked.

    Args:
        value: the parsed JSON value (a list of lists).
        key: its name in messages (``"vertices_coords"``).
        widths: the row lengths allowed (e.g. ``(2, 3)``); rows must all have
            one length. None: any one length.
        bound: largest |value| allowed (default :data:`fabkit.limits.COORDINATE`).
        allow_null: nulls become NaN (``edges_foldAngle`` entries) instead of refused.

    Returns:
        (N, W) float64; (0, 0) for an empty list.

    Raises:
        FileFormatError: not a list of lists, an entry that is not a JSON
            number (a string, a boolean, null), rows of different lengths, a
            non-finite entry or one beyond the bound (naming ``key[i][j]``).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and value.ndim == 2:
        arr = value.astype(np.float64)  # a mapping built in Python, not parsed JSON
        if widths is not None and arr.size and arr.shape[1] not in widths:
            raise FileFormatError(
                f"{key} rows have {arr.shape[1]} entries; they must have {' or '.join(map(str, widths))}", where=where
            )
        check_finite(arr, key, where=where, bound=bound)
        return arr
    if isinstance(value, tuple):
        value = list(value)
    if not isinstance(value, list):
        raise FileFormatError(f"{key} must be a list of lists of numbers, got {_kind(value)}", where=where)
    if not value:
        return np.zeros((0, 0))
    allowed = {int, float, type(None)} if allow_null else {int, float}
    if not set(map(type, value)) <= {list} or not set(map(type, chain.from_iterable(value))) <= allowed:
        problem = _first_bad_entry(value, key, allow_null)  # the fast check failed: find out why
        if problem:
            raise FileFormatError(problem, where=where)
        value = [list(v) for v in value]
    sizes = set(map(len, value))
    if len(sizes) != 1:
        lengths = [len(r) for r in value]
        i = next(i for i, n in enumerate(lengths) if n != lengths[0])
        raise FileFormatError(
            f"{key}[{i}] has {lengths[i]} entries, {key}[0] {lengths[0]}; rows must have one length", where=where
        )
    width = sizes.pop()
    if widths is not None and width not in widths:
        raise FileFormatError(
            f"{key} rows have {width} entries; they must have {' or '.join(map(str, widths))}", where=where
        )
    try:
        arr = np.array(value, dtype=np.float64) if not allow_null else _with_nulls(value)
    except OverflowError:
        arr = _with_nulls(value) if allow_null else np.array(
            [[_to_float(x) for x in row] for row in value], dtype=np.float64
        )
    check_finite(arr, key, where=where, bound=bound)
    return arr


def _to_float(x: Any) -> float:
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def _with_nulls(rows: list) -> NDArray[np.float64]:
    return np.array([[math.nan if x is None else _to_float(x) for x in row] for row in rows], dtype=np.float64)


def numbers(
    value: Any, key: str, *, where: str | None = None, bound: float | None = None, allow_null: bool = False
) -> NDArray[np.float64]:
    """A flat JSON list of numbers (N,) float64, checked as :func:`number_rows` checks rows."""
    if not isinstance(value, list):
        raise FileFormatError(f"{key} must be a list of numbers, got {_kind(value)}", where=where)
    if not value:
        return np.zeros(0)
    try:
        return number_rows([value], key, where=where, bound=bound, allow_null=allow_null)[0]
    except FileFormatError as err:  # checked as one row: name the entry key[j], not key[0][j]
        text = str(err).removeprefix(f"{where}: ") if where else str(err)
        raise FileFormatError(text.replace(f"{key}[0][", f"{key}[", 1), where=where) from None


def check_finite(arr: NDArray, key: str, *, where: str | None = None, bound: float | None = None) -> None:
    """Every non-NaN entry of ``arr`` finite and within +-``bound`` (default the coordinate limit).

    NaN entries are refused too unless the caller put them there for nulls:
    callers that allow nulls pass arrays whose NaNs stand for them, so NaN is
    skipped here; a JSON ``NaN`` literal never gets this far (:func:`fabkit.io.jsonfile.read_json`
    refuses it).
    """
    limit = limits.COORDINATE.value if bound is None else bound
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~np.isnan(arr) & ~(np.isfinite(arr) & (np.abs(arr) <= limit))
    if bad.any():
        where_bad = np.argwhere(bad)[0]
        index = "".join(f"[{int(i)}]" for i in where_bad)
        found = float(arr[tuple(where_bad)])
        text = f"{key}{index} is {found:g}"
        if not math.isfinite(found):
            raise FileFormatError(f"{text}, not a finite number", where=where)
        if bound is None:
            raise FileFormatError(
                f"{text}, beyond the coordinate limit of +-{limit:g} ({limits.COORDINATE.how_to_raise})", where=where
            )
        raise FileFormatError(f"{text}, outside [-{limit:g}, {limit:g}]", where=where)


def real_number(
    value: Any,
    key: str,
    *,
    where: str | None = None,
    lo: float | None = None,
    hi: float | None = None,
    positive: bool = False,
) -> float:
    """One JSON number (not a string, boolean or null), finite, optionally in [lo, hi] or positive."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FileFormatError(f"{key} is {_kind(value)}, not a number", where=where)
    x = _to_float(value)
    if not math.isfinite(x):
        raise FileFormatError(f"{key} is {x:g}, not a finite number", where=where)
    if positive and not x > 0:
        raise FileFormatError(f"{key} must be positive, got {x:g}", where=where)
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise FileFormatError(f"{key} is {x:g}, outside [{lo:g}, {hi:g}]", where=where)
    return x


# ----------------------------------------------------------------- indices
def check_indices(
    values: NDArray[np.float64],
    key: str,
    count: int,
    noun: str,
    *,
    where: str | None = None,
    padded: bool = False,
    in_range: bool = True,
) -> NDArray[np.int64]:
    """Float index entries as int64: integers in ``[0, count)``.

    Args:
        values: (N, K) or (N,) floats as read (NaN where ``padded`` rows end).
        key: the array's name (``"edges_vertices"``).
        count: how many ``noun`` there are (the range is ``0 .. count - 1``).
        padded: NaN entries are padding (ragged rows), returned as -1.
        in_range: False leaves ``[0, count)`` to the caller (whose message names
            the element) and refuses only what cannot be an index at all: a
            non-integer, or a magnitude of 2**31 or more (1e20 would wrap to
            garbage in int64).

    Raises:
        FileFormatError: an entry that is not an integer (``key[i][j] is 2.5``),
            or out of range (``key[i][j] is 1e+20, not one of the 4 vertices (0..3)``).
    """
    present = ~np.isnan(values) if padded else np.ones(values.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        whole = values == np.round(values)
        inside = (values >= 0) & (values < count) if in_range else np.abs(values) < 2.0**31
    for mask, problem in ((present & ~whole, "not an integer"), (present & ~inside, None)):
        if mask.any():
            at = np.argwhere(mask)[0]
            index = "".join(f"[{int(i)}]" for i in at)
            found = float(values[tuple(at)])
            shown = f"{found:g}" if not found.is_integer() or abs(found) >= 1e15 else str(int(found))
            if problem is None:
                span = f"0..{count - 1}" if count else "none"
                problem = f"not one of the {count} {noun} ({span})"
            raise FileFormatError(f"{key}{index} is {shown}, {problem}", where=where)
    return np.where(present, values, -1).astype(np.int64)

"""Write files all at once: to a temporary name beside the target, then rename.

Two levels:

- Outside a stage, :func:`atomic_open` and :func:`atomic_path` write one file
  to a temporary name beside its target and rename it into place when the
  ``with`` block succeeds (removed on failure): no file is ever half-written.
- Inside :func:`staged_outputs` (the command line runs every command in one),
  they write to temporary names and register them; when the stage ends
  without an exception every registered file is moved into place together
  (pre-existing targets are first kept under backup names, so a failure
  during the moves puts them back); on any exception every temporary is
  removed, every target is as it was and the directories the stage made are
  removed again. Two outputs of one stage with the same path are an error.

The stage is held in a :mod:`contextvars` variable, so writers need not know
about it; worker threads started inside a stage do not see it (they write
file by file).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterator, Mapping, Optional, Union

from fabkit.errors import InputError

PathLike = Union[str, os.PathLike]

_NAME_KEEP = 80
"""Characters of the target's name kept in a temporary name (file names are limited to 255 bytes)."""


def _umask_mode() -> int:
    """The permission bits a plain ``open(path, "w")`` would give (0o666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _key(path: Path) -> str:
    """The identity of a target path: absolute, symlinks of existing parts resolved, case-normalised."""
    return os.path.normcase(os.path.realpath(os.path.abspath(path)))


def _make_directories(directory: Path) -> list[Path]:
    """Make ``directory`` and its missing parents; return the ones made here, outermost first.

    Raises:
        InputError: a directory cannot be made (names the directory and the reason).
    """
    missing = []
    probe = directory
    while not probe.exists() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"cannot make the output directory: {probe} is not a directory", where=str(directory))
    made = []
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue
        except OSError as err:
            raise InputError(f"cannot make the output directory: {err.strerror or err}", where=str(d)) from None
        made.append(d)
    return made


def _temporary(target: Path, kind: str) -> tuple[int, Path]:
    """A new empty file beside ``target`` (fd open for writing, path), hidden, keeping the suffix.

    ``.job-1.dxf.k2j3.part.dxf``: libraries that choose a format by suffix
    still see ``.dxf``.
    """
    name = target.name[:_NAME_KEEP]
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=f".{kind}{target.suffix[:16]}", dir=target.parent)
    except OSError as err:
        raise InputError(f"cannot write here: {err.strerror or err}", where=str(target)) from None
    return fd, Path(tmp)


def _name_the_target(err: OSError, tmp: Path, target: Path) -> None:
    """An error about the temporary file names the file the user asked for."""
    if err.filename is not None and os.fspath(err.filename) == os.fspath(tmp):
        err.filename = os.fspath(target)


def _check_target(target: Path) -> None:
    """Refuse a target that is a directory, a device, a pipe or a socket, before anything is written to it.

    (Renaming a file over ``/dev/stdout`` or a named pipe would replace it, not write to it.)
    """
    if target.is_dir():
        raise InputError("is a directory; give a file name", where=str(target))
    if os.path.exists(target) and not target.is_file():
        raise InputError("is not a regular file (a device, pipe or socket); give a file name", where=str(target))


def _unlink(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


@dataclass
class _Staged:
    """One output of a stage: its target and the temporary file that holds it."""

    target: Path
    tmp: Path


@dataclass
class Stage:
    """The outputs of one run: temporaries waiting to be moved into place together."""

    files: dict[str, _Staged] = field(default_factory=dict)
    made_directories: list[Path] = field(default_factory=list)

    def reserve(self, target: Path) -> tuple[int, Path]:
        """Register ``target``; a new temporary beside it (fd, path).

        Raises:
            InputError: another output of this stage has the same path, or it is a directory.
        """
        key = _key(target)
        if key in self.files:
            raise InputError(
                "two outputs of this run name the same file; give them different names", where=str(target)
            )
        _check_target(target)
        self.made_directories += _make_directories(target.parent)
        fd, tmp = _temporary(target, "part")
        self.files[key] = _Staged(target, tmp)
        return fd, tmp

    def release(self, target: Path) -> None:
        """Forget ``target`` and remove its temporary (its writer failed)."""
        staged = self.files.pop(_key(target), None)
        if staged is not None:
            _unlink(staged.tmp)

    def staged(self, target: PathLike) -> Optional[Path]:
        """The temporary holding ``target``, or None."""
        staged = self.files.get(_key(Path(target)))
        return None if staged is None else staged.tmp

    def commit(self) -> list[Path]:
        """Move every temporary into place; on any failure put every target back as it was.

        Pre-existing targets are first kept under a backup name (a hard link,
        or a copy where the file system has none), so that a failed move
        restores them. Returns the targets, in the order they were staged.
        """
        entries = list(self.files.values())
        backups: dict[int, Path] = {}
        moved: list[int] = []
        mode = _umask_mode()
        try:
            for i, e in enumerate(entries):
                if os.path.lexists(e.target):
                    backups[i] = _backup(e.target)
            for i, e in enumerate(entries):
                os.chmod(e.tmp, mode)
                os.replace(e.tmp, e.target)
                moved.append(i)
        except BaseException:
            for i in reversed(moved):
                with contextlib.suppress(OSError):
                    if i in backups:
                        os.replace(backups.pop(i), entries[i].target)
                    else:
                        os.unlink(entries[i].target)
            for b in backups.values():
                _unlink(b)
            self.abort()
            raise
        for b in backups.values():
            with contextlib.suppress(OSError):
                os.unlink(b)
        self.files.clear()
        return [e.target for e in entries]

    def abort(self) -> None:
        """Remove every temporary and the directories this stage made (where empty)."""
        for e in self.files.values():
            _unlink(e.tmp)
        self.files.clear()
        for d in reversed(self.made_directories):
            with contextlib.suppress(OSError):
                d.rmdir()
        self.made_directories.clear()


def _backup(target: Path) -> Path:
    """A hidden backup of ``target`` beside it: a hard link (the file is not copied), else a copy."""
    fd, backup = _temporary(target, "bak")
    os.close(fd)
    os.unlink(backup)
    try:
        os.link(target, backup, follow_symlinks=False)
    except OSError:
        shutil.copy2(target, backup, follow_symlinks=False)
    return backup


_STAGE: contextvars.ContextVar[Optional[Stage]] = contextvars.ContextVar("fabkit_output_stage", default=None)


@contextlib.contextmanager
def staged_outputs() -> Iterator[Stage]:
    """All files written by :func:`atomic_open` / :func:`atomic_path` in the block appear together, or none.

    Inside an active stage this joins it (the outermost stage decides).
    """
    outer = _STAGE.get()
    if outer is not None:
        yield outer
        return
    stage = Stage()
    token = _STAGE.set(stage)
    try:
        try:
            yield stage
        except BaseException:
            stage.abort()
            raise
        stage.commit()
    finally:
        _STAGE.reset(token)


def current_stage() -> Optional[Stage]:
    """The active stage, or None."""
    return _STAGE.get()


def readable_path(path: PathLike) -> Path:
    """Where a file written earlier in this run can be read now: its temporary while staged, else ``path``."""
    stage = _STAGE.get()
    staged = None if stage is None else stage.staged(path)
    return Path(path) if staged is None else staged


def distinct_outputs(outputs: Mapping[str, Optional[PathLike]]) -> None:
    """Refuse two outputs with the same path, before anything is written.

    ``outputs`` maps a label (an option name, ``"--report"``) to a path or None.

    Raises:
        InputError: ``--report and --step both name x.step``.
    """
    seen: dict[str, str] = {}
    for label, path in outputs.items():
        if path is None:
            continue
        key = _key(Path(path))
        if key in seen:
            raise InputError(f"{seen[key]} and {label} both name {path}; give them different names")
        seen[key] = label


@contextlib.contextmanager
def atomic_open(path: PathLike, mode: str = "w", **kwargs) -> Iterator[IO]:
    """Open a temporary file beside ``path``; it becomes ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched,
    so a failed write never leaves a half-written file behind. Inside
    :func:`staged_outputs` the file is moved into place when the stage ends.
    """
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as handle:
        yield handle


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` for writers that want a file name.

    The writer writes to the yielded path; it becomes ``path`` on success
    (at once, or when the enclosing stage ends) and is removed on failure.
    The suffix is kept (``.png`` stays ``.png``) so that libraries choosing
    a format by suffix still work.
    """
    target = Path(path)
    stage = _STAGE.get()
    if stage is not None:
        fd, tmp = stage.reserve(target)
        os.close(fd)
        try:
            yield tmp
        except BaseException as err:
            stage.release(target)
            if isinstance(err, OSError):
                _name_the_target(err, tmp, target)
            raise
        return
    _check_target(target)
    _make_directories(target.parent)
    fd, tmp = _temporary(target, "part")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, target)
    except BaseException as err:
        _unlink(tmp)
        if isinstance(err, OSError):
            _name_the_target(err, tmp, target)
        raise

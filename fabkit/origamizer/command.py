"""Body of ``fabkit origamize`` (registered in fabkit.cli)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator, Optional

from fabkit.errors import InputError


def run(mesh: Path, output: Path, *, folded: Optional[Path] = None, svg: Optional[Path] = None,
        png: Optional[Path] = None, cut: Optional[str] = None, margin: float = 0.05) -> Iterator[str]:
    """Run Origamizer on ``mesh``; yields the summary lines."""
    raise InputError("origamize is not finished yet")
    yield ""  # pragma: no cover

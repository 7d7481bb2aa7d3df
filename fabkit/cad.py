"""The build123d face of fabkit: :class:`ThickOrigami`, :func:`crease_sketch`, :func:`show`.

A thin, lazy re-export of :mod:`thick_panels.cad`. The import arrow is
``cutfiles -> thick_panels -> fabkit``: the fabrication solids live in
thick_panels, so this module imports nothing from it until a name is used
(``from fabkit.cad import ThickOrigami`` loads thick_panels.cad and build123d then).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from thick_panels.cad import (  # noqa: F401
        CreaseSketch,
        PatternLike,
        ThickBuild,
        ThickOrigami,
        build_thick,
        crease_sketch,
        resolve_pattern,
        show,
        viewable,
    )

__all__ = [
    "CreaseSketch",
    "PatternLike",
    "ThickBuild",
    "ThickOrigami",
    "build_thick",
    "crease_sketch",
    "resolve_pattern",
    "show",
    "viewable",
]


def __getattr__(name: str) -> Any:
    """Names of :mod:`thick_panels.cad`, imported on first use (PEP 562)."""
    if name not in __all__:
        raise AttributeError(f"module 'fabkit.cad' has no attribute {name!r}")
    import thick_panels.cad

    return getattr(thick_panels.cad, name)


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)

"""The CadQuery face of fabkit: importing it registers ``cadquery.Workplane.thickOrigami``.

::

    import cadquery as cq
    import fabkit.cadquery  # noqa: F401

    plies = cq.Workplane("XY").thickOrigami(("miura", {"rows": 2, "cols": 2}), thickness=3.0)

The import arrow is ``cutfiles -> thick_panels -> fabkit``: the work is in
:mod:`thick_panels.cadquery`, which this module reaches only when the plugin is
called or a name is used (:func:`thick_origami_assembly`). Needs CadQuery
(``pip install 'fabkit[cadquery]'``).
"""

from __future__ import annotations

from typing import Any

try:
    import cadquery as _cq
except ImportError as err:  # pragma: no cover - the [cadquery] extra
    raise ImportError("fabkit.cadquery needs CadQuery: pip install 'fabkit[cadquery]'") from err

__all__ = ["thick_origami", "thick_origami_assembly"]


def thick_origami(self: "_cq.Workplane", *args: Any, **kwargs: Any) -> "_cq.Workplane":
    """``Workplane.thickOrigami(pattern, thickness, percent=..., ...)``.

    See :func:`thick_panels.cadquery.thick_origami`.
    """
    from thick_panels.cadquery import thick_origami as _thick_origami

    return _thick_origami(self, *args, **kwargs)


def __getattr__(name: str) -> Any:
    """:func:`thick_panels.cadquery.thick_origami_assembly` and friends, imported on first use."""
    if name == "thick_origami_assembly":
        import thick_panels.cadquery

        return thick_panels.cadquery.thick_origami_assembly
    raise AttributeError(f"module 'fabkit.cadquery' has no attribute {name!r}")


if not hasattr(_cq.Workplane, "thickOrigami"):  # thick_panels.cadquery registers the same function
    _cq.Workplane.thickOrigami = thick_origami  # type: ignore[attr-defined]

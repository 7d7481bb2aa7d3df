"""fabkit: computational origami for fabrication.

Crease patterns (FOLD 1.2, Origami Simulator SVG) in; folded states, thick
panels, STEP and DXF cut sheets out. The model lives in :mod:`fabkit.model`,
formats in :mod:`fabkit.io`, generators in :mod:`fabkit.patterns`, checks in
:mod:`fabkit.checks`, pictures in :mod:`fabkit.render`.

The names below are loaded on first use (``import fabkit`` loads no numpy: the
command line starts without it until a command needs it).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "Assignment": "fabkit.model",
    "CreasePattern": "fabkit.model",
    "FoldedState": "fabkit.model",
    "Motion": "fabkit.model",
    "FabkitError": "fabkit.errors",
    "InfeasibleThickness": "fabkit.errors",
    "InputError": "fabkit.errors",
    "InvalidPattern": "fabkit.errors",
    "NotRigidlyFoldable": "fabkit.errors",
}

__all__ = [
    "Assignment",
    "CreasePattern",
    "FabkitError",
    "FoldedState",
    "InfeasibleThickness",
    "InputError",
    "InvalidPattern",
    "Motion",
    "NotRigidlyFoldable",
    "__version__",
]

if TYPE_CHECKING:  # pragma: no cover
    from fabkit.errors import FabkitError, InfeasibleThickness, InputError, InvalidPattern, NotRigidlyFoldable
    from fabkit.model import Assignment, CreasePattern, FoldedState, Motion


def __getattr__(name: str) -> Any:
    """The exported names (and submodules, as ``fabkit.model``) on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

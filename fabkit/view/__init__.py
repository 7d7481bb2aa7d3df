"""``fabkit view``: a live web viewer of a motion with a fold slider, and a static page of it.

Built on viser (the optional extra ``view``: ``pip install 'fabkit[view]'``), which serves its
own client: no network is needed. :mod:`fabkit.view.scene` holds the arrays (no viewer library),
:mod:`fabkit.view.server` the live viewer, :mod:`fabkit.view.export` the files it writes and
:mod:`fabkit.view.command` the command line's work. viser is imported only when a viewer starts.
"""

from __future__ import annotations

from types import ModuleType

from fabkit.errors import InputError

EXTRA_HINT = "pip install 'fabkit[view]'"


def require_viser() -> ModuleType:
    """The ``viser`` module, or an InputError naming the extra that brings it."""
    try:
        import viser
    except ImportError as err:
        raise InputError(
            f"fabkit view needs viser, which is not installed ({err.name}): {EXTRA_HINT}"
        ) from None
    return viser


__all__ = ["EXTRA_HINT", "require_viser"]

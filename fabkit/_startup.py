"""Start-up of the command line: two import costs avoided, results unchanged.

Installed by :mod:`fabkit.cli` (the command-line process only; ``import fabkit`` does not).

* :func:`lean_scipy_clone` - scipy's array-API layer (``scipy._lib.array_api_compat.numpy``,
  imported by every ``scipy.sparse``) clones numpy's namespace with ``from numpy import *``
  and ``hasattr`` over ``dir(numpy)``, which imports numpy's lazy submodules (``f2py``,
  ``testing``, ``ma``, ``polynomial``, ...): 0.13 s of the fold command's 0.5 s of imports,
  for modules it never uses. While that one module runs, numpy lists only the submodules
  already imported; the clone then resolves the others on first access (PEP 562), so every
  name it had still resolves to the same object.
* :func:`fast_typer_values` - typer (>= 0.2x) converts every parameter value with a pydantic
  ``TypeAdapter``: importing pydantic and building 13 adapters cost the fold command 0.1 s.
  Values of plain ``float``, ``int``, ``str``, ``bool`` and ``pathlib.Path`` parameters that
  are unambiguous (a decimal number, a string, a flag's bool) are converted directly; anything else (and any
  value the direct conversion refuses) goes to typer's own conversion, so results and error
  messages are typer's. Checked against pydantic on 60,000 numbers (tests/fabkit/test_cli.py).

Both are no-ops when the libraries' internals differ from what they expect.
"""

from __future__ import annotations

import re
import sys
from typing import Any

_CLONE = "scipy._lib.array_api_compat.numpy"
_FLOAT = re.compile(r"-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?\Z")
_INT = re.compile(r"-?(0|[1-9][0-9]{0,17})\Z")
_installed: set[str] = set()


def install() -> None:
    """Both start-up measures (idempotent)."""
    lean_scipy_clone()
    fast_typer_values()


# ------------------------------------------------------------------ scipy
class _LeanCloneFinder:
    """A meta-path finder that runs scipy's numpy clone with numpy's unloaded submodules hidden."""

    @staticmethod
    def find_spec(name: str, path: Any = None, target: Any = None) -> Any:
        if name != _CLONE:
            return None
        import importlib.machinery

        sys.meta_path.remove(_LeanCloneFinder)  # once
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        loader = spec.loader
        run = loader.exec_module

        def exec_module(module: Any) -> None:
            import numpy

            names = getattr(numpy, "__all__", None)
            lazy = getattr(numpy, "__numpy_submodules__", None)
            own_dir = numpy.__dict__.get("__dir__")
            if not isinstance(names, list) or not isinstance(lazy, (set, frozenset)) or own_dir is None:
                run(module)
                return
            hidden = {n for n in lazy if f"numpy.{n}" not in sys.modules}
            numpy.__all__ = [n for n in names if n not in hidden]
            numpy.__dir__ = lambda: [n for n in own_dir() if n not in hidden]
            try:
                run(module)
            finally:
                numpy.__all__ = names
                numpy.__dir__ = own_dir
            if "__getattr__" not in module.__dict__:

                def forward(attr: str) -> Any:
                    if attr in hidden:
                        value = getattr(numpy, attr)
                        setattr(module, attr, value)
                        return value
                    raise AttributeError(f"module {module.__name__!r} has no attribute {attr!r}")

                module.__getattr__ = forward

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def lean_scipy_clone() -> None:
    """Hide numpy's not-yet-imported submodules from scipy's namespace clone (see module doc)."""
    if "scipy" in _installed or _CLONE in sys.modules:
        return
    _installed.add("scipy")
    sys.meta_path.insert(0, _LeanCloneFinder)  # type: ignore[arg-type]


# ------------------------------------------------------------------ typer
def _direct(kind: type, value: Any) -> Any:
    """``value`` converted to ``kind`` where that is unambiguous, else :data:`NotImplemented`."""
    if kind is float:
        if type(value) is float:
            return value
        if type(value) is str and _FLOAT.match(value):
            return float(value)
    elif kind is int:
        if type(value) is int:
            return value
        if type(value) is str and _INT.match(value):
            return int(value)
    elif kind is str:
        if type(value) is str:
            return value
    elif kind is bool:
        if type(value) is bool:
            return value
    return NotImplemented


def fast_typer_values() -> None:
    """Convert plain parameter values without pydantic (see module doc)."""
    if "typer" in _installed:
        return
    _installed.add("typer")
    try:
        from dataclasses import dataclass
        from pathlib import Path

        import typer.core as core
        from typer import _coercion
        from typer._param_types import coerce_cli_path

        exact_build = _coercion.build_runtime_param
        base = _coercion.RuntimeParam
        if core.build_runtime_param is not exact_build:
            return
    except (ImportError, AttributeError):  # another typer: its own conversion everywhere
        return

    @dataclass(frozen=True)
    class DirectRuntimeParam(base):  # type: ignore[misc, valid-type]
        """Direct conversion of plain values; typer's own for the rest."""

        descriptor: Any = None

        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            kind = self.annotation
            if kind is Path:
                if type(value) is str and value and "\0" not in value:
                    try:
                        return coerce_cli_path(Path(value), self.parameter_info, path_type=Path, param=param, ctx=ctx)
                    except Exception:  # noqa: BLE001 - typer's own conversion says what is wrong
                        pass
            else:
                out = _direct(kind, value)
                if out is not NotImplemented:
                    return out
            return exact_build(self.descriptor)._coerce_value(value, param=param, ctx=ctx)

    def build(descriptor: Any) -> Any:
        info = descriptor.parameter_info
        kind = descriptor.validation_annotation
        plain = (
            descriptor.file_annotation is None
            and getattr(info, "parser", None) is None
            and kind in (float, int, str, bool, Path)
            and descriptor.annotation is kind
            and getattr(info, "min", None) is None
            and getattr(info, "max", None) is None
            and getattr(info, "path_type", None) in (None, Path)
        )
        if not plain:
            return exact_build(descriptor)
        return DirectRuntimeParam(parameter_info=info, annotation=kind, descriptor=descriptor)

    core.build_runtime_param = build

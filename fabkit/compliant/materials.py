"""Stiffness parameters of the bar-and-hinge model, with physical presets.

Units are N and mm (crease patterns are read as millimetres):

* ``youngs_modulus`` E (N/mm^2) and ``thickness`` t (mm) give the bars: a bar of
  flat length L0 whose adjacent triangles have area a (a third of each) has axial
  stiffness ``E t a / L0^2`` (N/mm), the membrane energy ``E t a eps^2 / 2`` of a
  uniform strain eps over its share of the sheet.
* ``crease`` (N mm / rad per mm of crease) and ``facet`` (same units, for panel
  bending about a facet diagonal or an ``F`` edge) are rotational stiffnesses per
  unit length (Liu & Paulino 2017): a hinge of length L0 has ``K = k L0``.

Presets: ``paper`` (E 4 GPa, 0.1 mm, creases 0.01 N, facets 1 N), ``cardboard`` and ``plywood`` with the
thickness of ``cutfiles/materials.toml`` when that file is there (read here with
tomllib; fabkit does not import cutfiles) and moduli of the boards. Facets are a hundred
times (paper) or far more (boards: plate bending ``E t^3 / 12 (1 - nu^2)`` over a
10 mm strip) stiffer than creases, so the folding goes into the creases.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from fabkit.errors import InputError

MATERIALS_FILE = Path(__file__).resolve().parents[2] / "cutfiles" / "materials.toml"
"""The cut-sheet presets (thicknesses), read when present."""

POISSON = 0.3
BENDING_STRIP = 10.0
"""mm: width over which a board's panel bending is spread (plate stiffness / strip)."""


@dataclass(frozen=True)
class Stiffness:
    """Material parameters of the bar-and-hinge model (N, mm).

    Attributes:
        name: preset name, for reports.
        youngs_modulus: E, N/mm^2.
        thickness: t, mm.
        crease: rotational stiffness of creases per unit length, N mm/rad/mm.
        facet: rotational stiffness of panel bending per unit length, N mm/rad/mm.
    """

    name: str = "paper"
    youngs_modulus: float = 4000.0
    thickness: float = 0.1
    crease: float = 0.01
    facet: float = 1.0

    def __post_init__(self) -> None:
        for key in ("youngs_modulus", "thickness", "crease", "facet"):
            value = getattr(self, key)
            if not (value > 0 and value < float("inf")):
                raise InputError(f"{key} must be a positive number, got {value!r}", where="stiffness")

    @property
    def membrane(self) -> float:
        """E t, N/mm."""
        return self.youngs_modulus * self.thickness

    def with_(self, **changes: float) -> "Stiffness":
        """A copy with some parameters changed (None values ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


# E in N/mm^2 and crease stiffness per length of the boards' hinges (fabric, score)
_BOARDS = {"cardboard": (1000.0, 1.0, 10.0), "plywood": (9000.0, 5.0, 6.0)}


def _toml_thickness(name: str, path: Path = MATERIALS_FILE) -> float | None:
    try:
        with open(path, "rb") as handle:
            table = tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError):
        return None
    value = table.get(name, {}).get("thickness")
    return float(value) if isinstance(value, (int, float)) else None


def preset(name: str) -> Stiffness:
    """The preset called ``name``: ``paper``, ``cardboard`` or ``plywood``.

    Raises:
        InputError: for another name, listing the presets.
    """
    if name == "paper":
        return Stiffness()
    if name not in _BOARDS:
        raise InputError(f"unknown material {name!r}; presets: paper, {', '.join(_BOARDS)}", where="--material")
    modulus, crease, default_t = _BOARDS[name]
    t = _toml_thickness(name) or default_t
    plate = modulus * t**3 / (12.0 * (1.0 - POISSON**2))
    return Stiffness(name, modulus, t, crease, max(10.0 * crease, plate / BENDING_STRIP))


PRESETS = ("paper", *_BOARDS)

"""``fold``: the compliant counterpart of :func:`fabkit.rigid.fold`, same inputs, a Motion out.

Several sheets fold separately (:mod:`fabkit.rigid.sheets`), each held by its base
face, as the rigid solver does. The result is a :class:`CompliantMotion`: a
:class:`~fabkit.model.Motion` that also carries per-face strain, per-edge angle error
and a report (energy and Newton iterations per load step, creases that flipped).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from fabkit.compliant.materials import Stiffness
from fabkit.compliant.model import CREASE, BarHinge, bar_hinge, face_strains
from fabkit.compliant.solve import Newton, StepRecord, solve_steps
from fabkit.errors import FabkitError, InputError
from fabkit.threads import single_threaded_blas
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern, Motion, readonly

DEFAULT_STEPS = 20
"""Load steps from flat to the requested percent (frame percents are added)."""

SHARED_TOLERANCE = 1e-6
"""Largest gap, relative to the sheet size, between two sheets' places for a vertex they share."""


@dataclass(frozen=True, eq=False)
class CompliantMotion(Motion):
    """A motion from the compliant solver.

    Attributes (besides :class:`~fabkit.model.Motion`'s):
        faces_strain: (N, F) mean absolute bar strain of each face, per state.
        edges_angleError: (N, E) radians, fold angle minus the state's percent of its
            target (how far each crease lags or leads a uniform fold; for ``F`` edges
            their fold angle; 0 on the boundary).
        report: JSON-ready dict: ``model``, ``material``, ``steps`` (percent, energy,
            Newton iterations, flipped creases per load step), ``flipped_creases``,
            ``max_strain``, ``max_angle_error_deg``.
    """

    faces_strain: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    edges_angleError: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    report: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        n, cp = len(self.percents), self.crease_pattern
        strain = np.zeros((n, cp.num_faces)) if self.faces_strain is None else np.asarray(self.faces_strain, float)
        error = np.zeros((n, cp.num_edges)) if self.edges_angleError is None else np.asarray(self.edges_angleError, float)
        if strain.shape != (n, cp.num_faces) or error.shape != (n, cp.num_edges):
            raise InputError(f"compliant motion arrays disagree: strain {strain.shape}, angle error {error.shape}")
        object.__setattr__(self, "faces_strain", readonly(strain))
        object.__setattr__(self, "edges_angleError", readonly(error))


def fold(
    cp: CreasePattern,
    percent: float = 100.0,
    frames: int = 1,
    *,
    drive: Sequence[int] | None = None,
    rigid_facets: bool = False,
    progress: Callable[[float], None] | None = None,
    stiffness: Stiffness | None = None,
    steps: int = DEFAULT_STEPS,
    newton: Newton | None = None,
) -> CompliantMotion:
    """Fold ``cp`` with the bar-and-hinge model, statically, to ``percent``.

    Args:
        cp: the crease pattern; creases (M/V/U) fold toward ``edges_foldAngle``.
        percent: (0, 100]: the crease furthest along reaches ``percent``% of its target.
        frames: states returned at ``percent * k / frames``, k = 1..frames.
        drive: not supported by this model (every crease is loaded); refused if given.
        rigid_facets: ``F``/``J`` edges bend with the (stiff) facet stiffness instead
            of the crease stiffness.
        progress: called with the percent reached after each load step.
        stiffness: material parameters (default paper, :mod:`fabkit.compliant.materials`).
        steps: load steps from flat to ``percent`` (frame percents are added).
        newton: Newton settings.

    Returns:
        A :class:`CompliantMotion` of ``frames`` states.

    Raises:
        InputError: bad arguments, nothing to fold.
    """
    if not 0.0 < percent <= 100.0:
        raise InputError(f"percent must be in (0, 100], got {percent:g}")
    if frames < 1:
        raise InputError(f"frames must be at least 1, got {frames}")
    if steps < 1:
        raise InputError(f"steps must be at least 1, got {steps}")
    if drive is not None:
        raise InputError("--drive is for the rigid model; the compliant model loads every crease")
    stiffness = stiffness or Stiffness()
    from fabkit.rigid.positions import root_face
    from fabkit.rigid.sheets import base_face, shared_vertices, split_sheets

    marks = percent * np.arange(1, frames + 1) / frames
    sheets = split_sheets(cp)
    n = len(marks)
    coords = np.repeat(np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])[None], n, axis=0)
    angles = np.zeros((n, cp.num_edges))
    errors = np.zeros((n, cp.num_edges))
    strain = np.zeros((n, cp.num_faces))
    shared = shared_vertices(cp, sheets) if len(sheets) > 1 else np.zeros(cp.num_vertices, bool)
    placed = np.zeros(cp.num_vertices, dtype=bool)
    all_steps: list[dict[str, Any]] = []
    counters: dict[str, Any] = {}
    folded = 0
    for number, sheet in enumerate(sheets):
        sub = sheet.crease_pattern
        face = base_face(sheet, shared) if len(sheets) > 1 else root_face(sub)
        try:
            model = bar_hinge(sub, stiffness, face, rigid_facets)
            if not ((model.hinge_kind == CREASE) & (np.abs(model.hinge_target) > 1e-12)).any():
                continue
            done = folded

            def report(p: float, done: int = done) -> None:
                if progress is not None:
                    progress((done * percent + p) / max(len(sheets), 1))

            with single_threaded_blas():  # short BLAS calls: a second thread only spins
                xs, rhos, records = solve_steps(model, marks, steps, report, newton, counters)
        except FabkitError as err:
            if len(sheets) == 1:
                raise
            raise type(err)(f"{sheet.name}: {err}") from err
        folded += 1
        sub_coords = np.stack(xs)
        again = sheet.vertices[placed[sheet.vertices]]
        if len(again):
            local = np.searchsorted(sheet.vertices, again)
            gap = np.linalg.norm(sub_coords[:, local] - coords[:, again], axis=2).max()
            size = max(float(np.ptp(cp.vertices_coords, axis=0).max()), 1e-300)
            if gap > SHARED_TOLERANCE * size:
                raise InputError(
                    f"{sheet.name} folds a vertex it shares with another sheet {gap:.3g} away from it; "
                    "draw the pieces apart or fold them one by one"
                )
        coords[:, sheet.vertices] = sub_coords
        placed[sheet.vertices] = True
        e_sub, err_sub = _edge_angles(model, np.stack(rhos), marks)
        own = ~cp.boundary_edges[sheet.edges]
        angles[:, sheet.edges[own]] = e_sub[:, own]
        errors[:, sheet.edges[own]] = err_sub[:, own]
        strain[:, sheet.faces] = np.stack([face_strains(model, x) for x in xs])
        all_steps += [_record_dict(r, sheet.number if len(sheets) > 1 else None, sheet.edges) for r in records]
    if folded == 0:
        raise InputError("no crease has a target different from its start angle: nothing to fold")
    flipped = sorted({e for s in all_steps for e in s["flipped_creases"]})
    report_dict = {
        "model": "compliant",
        "material": {
            "name": stiffness.name,
            "youngs_modulus_N_per_mm2": stiffness.youngs_modulus,
            "thickness_mm": stiffness.thickness,
            "crease_N_mm_per_rad_per_mm": stiffness.crease,
            "facet_N_mm_per_rad_per_mm": stiffness.facet,
        },
        "percent": float(marks[-1]),
        "sheets": len(sheets),
        "steps": all_steps,
        "newton_iterations": int(sum(s["newton_iterations"] for s in all_steps)),
        "factorizations": int(counters.get("factorizations", 0)),
        "chord_steps": int(counters.get("chord_steps", 0)),
        "saddle_escapes": int(counters.get("saddle_escapes", 0)),
        "factorization": counters.get("factorization", "superlu"),
        "flipped_creases": flipped,
        "max_strain": float(strain.max(initial=0.0)),
        "max_angle_error_deg": float(np.degrees(np.abs(errors).max(initial=0.0))),
    }
    return CompliantMotion(cp, coords, angles, marks, strain, errors, report_dict)


def _edge_angles(model: BarHinge, rhos: NDArray, marks: NDArray) -> tuple[NDArray, NDArray]:
    """Fold angles and angle errors (N, E_sheet) of the sheet's own edges from hinge angles (N, H)."""
    cp = model.crease_pattern
    n = len(marks)
    angles = np.zeros((n, cp.num_edges))
    errors = np.zeros((n, cp.num_edges))
    own = model.hinge_edges < cp.num_edges
    e = model.hinge_edges[own]
    angles[:, e] = rhos[:, own]
    rest = model.hinge_target[own][None, :] * (marks[:, None] / 100.0)
    errors[:, e] = rhos[:, own] - rest
    return angles, errors


def _record_dict(record: StepRecord, sheet: int | None, edges: NDArray) -> dict[str, Any]:
    out: dict[str, Any] = {
        "percent": record.percent,
        "energy_N_mm": record.energy,
        "newton_iterations": record.newton_iterations,
        "flipped_creases": [int(edges[e]) for e in record.flipped if e < len(edges)],
    }
    if sheet is not None:
        out["sheet"] = sheet
    return out


def motion_report(motion: Motion) -> dict[str, Any]:
    """The ``--report`` JSON of a motion: the solver's report plus per-face strain and
    per-crease angle error (degrees) of the final state."""
    if isinstance(motion, CompliantMotion):
        out = dict(motion.report)
        out["faces_strain"] = motion.faces_strain[-1].tolist()
        cp = motion.crease_pattern
        creases = np.flatnonzero(np.isin(cp.edges_assignment, list(CREASE_ASSIGNMENTS)))
        out["creases_angleError_deg"] = {
            int(e): float(np.degrees(motion.edges_angleError[-1, e])) for e in creases
        }
        return out
    return {"model": "rigid", "percent": float(motion.percents[-1]), "frames": len(motion)}

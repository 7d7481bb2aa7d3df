"""Rigid folding motion by projection (Tachi 2009).

From a closed state the motion follows ``rho_dot = (I - C^+ C) rho_dot_0``, the drive
``rho_dot_0`` pointing every driven crease toward its target, then corrects onto the
constraint manifold by minimum-norm Newton steps ``rho <- rho - C^+ r`` until the
residual is below ``tol`` (1e-12). Steps are adaptive (max-norm of the fold-angle
change): halved when the corrector fails, moves the state by more than half a step,
makes no progress or breaks a fold-angle limit, and grown after easy steps. Frames
land exactly on their percent: the crease furthest along is pinned at its value by
one more equation in the corrector.

The flat sheet is a singular point (first-order DOF ``E_in - 2 V_in``): the first
step goes along every crease's assignment, whatever ``drive`` says, and the
corrector settles onto the branch; with a Miura-ori that is the Miura mode.

Fold-angle limits: a crease stays between its start angle and its target
(``SIGN_TOLERANCE``); the crease furthest along never passes its target because
percent <= 100; free hinges (``F``, seams without targets) stay within +-pi.
When the motion is blocked because creases at their start angles would have to turn
the wrong way (out of the flat sheet, a waterbomb tessellation can only fold its
straight lines; its crossings' mixed lines must stay flat), those limits become
active: the creases are held at their start angles by one more equation each, and the
motion goes on (an active set that only grows; held creases are not released).

``percent`` of a state: the crease furthest along has travelled that percentage of
the way from its start angle (0 in the flat sheet) to its target.
"""

from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.sparse as sp

from fabkit.errors import FabkitError, InputError, NotRigidlyFoldable, index_list
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern, Motion
from fabkit.rigid.linkage import START_KEY, Linkage, linkage, source_id, source_ids
from fabkit.rigid.positions import face_transforms, motion_positions, vertex_positions
from fabkit.rigid.solve import GramSolver, newton

REUSE_RATE = 0.05
"""Refactorise after a step whose corrector contracted by less than this per iteration."""

SIGN_TOLERANCE = 1e-6
"""Radians a crease may stray to the wrong side of its start angle (then it is blocked)."""

MAX_REPINS = 8
"""Times a corrector may re-pin the crease furthest along when another overtakes it."""

HOLD_RANGE = 1e-3
"""Radians from its start angle within which a crease that would pass that limit is held there."""

SETTLE_ITERATIONS = 300
"""Gauss-Newton iterations allowed to settle a blocked step onto a closed state (linear
convergence at a singular state), to find the creases that must be held."""

SETTLE_TOLERANCE = 1e-10
"""Residual at which a settled state is close enough to read the signs of its creases."""


def start_angles(cp: CreasePattern) -> NDArray[np.float64]:
    """The rest state (E,) radians motions start from: ``fabkit:start_foldAngle`` or flat."""
    spec = cp.metadata.get(START_KEY)
    if spec is None:
        return np.zeros(cp.num_edges)
    angles = np.radians(np.asarray(spec, dtype=np.float64))
    if angles.shape != (cp.num_edges,):
        raise InputError(f"has {angles.size} angles for {cp.num_edges} edges", where=START_KEY)
    return angles


def _crease_variables(
    cp: CreasePattern, lk: Linkage, start: NDArray, target: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Start (n,), target (n,, nan: none), span (n,) of the variables, and the creases to fold:
    creases and seams whose target differs from their start angle."""
    start_v = lk.to_variables(start)
    seam = lk.variable_partners >= 0
    tgt = np.where(seam, lk.seam_targets, lk.to_variables(target))
    is_crease = np.isin(cp.edges_assignment[lk.variable_edges], list(CREASE_ASSIGNMENTS)) | seam
    span = np.where(np.isfinite(tgt), tgt - start_v, 0.0)
    return start_v, tgt, span, np.flatnonzero(is_crease & (np.abs(span) > 1e-12))


class _Problem:
    """Everything a motion needs, in variable space (n,)."""

    def __init__(
        self,
        cp: CreasePattern,
        lk: Linkage,
        start: NDArray,
        target: NDArray,
        drive: Sequence[int] | None,
        tol: float,
    ) -> None:
        self.cp, self.lk, self.tol = cp, lk, tol
        n = lk.num_variables
        seam = lk.variable_partners >= 0
        self.start, tgt, span, self.creases = _crease_variables(cp, lk, start, target)
        if len(self.creases) == 0:
            raise InputError("no crease has a target different from its start angle: nothing to fold")
        self.target = np.where(np.isfinite(tgt), tgt, self.start)
        self.span = span
        if drive is None:
            driven = self.creases
        else:
            var_of_edge = np.full(cp.num_edges, -1, dtype=np.int64)
            var_of_edge[lk.variable_edges] = np.arange(n)
            var_of_edge[lk.variable_partners[seam]] = np.flatnonzero(seam)
            edges = np.asarray(list(drive), dtype=np.int64)
            bad = edges[(edges < 0) | (edges >= cp.num_edges)]
            if len(bad):
                raise InputError(f"drive edges {index_list(bad)} are not edges (there are {cp.num_edges})")
            driven = var_of_edge[edges]
            bad = edges[(driven < 0) | ~np.isin(driven, self.creases)]
            if len(bad):
                raise InputError(
                    f"drive edges {index_list(source_ids(cp, 'edges', bad))} are not creases with a target "
                    "(M/V/U with a fold angle)"
                )
        self.driven = np.zeros(n, dtype=bool)
        self.driven[driven] = True
        self.free = np.setdiff1d(np.arange(n), self.creases)
        self.held = np.zeros(0, dtype=np.int64)  # creases held at their start angle (active limits)

    def progress(self, x: NDArray) -> tuple[float, int]:
        """Percent of the motion at ``x`` and the crease furthest along (a variable)."""
        f = (x[self.creases] - self.start[self.creases]) / self.span[self.creases]
        i = int(np.argmax(f))
        return 100.0 * float(f[i]), int(self.creases[i])

    def drive(self, x: NDArray, everything: bool = False) -> NDArray[np.float64]:
        """The drive (n,): driven creases toward their targets (all creases if ``everything``)."""
        mask = np.zeros_like(self.driven)
        mask[self.creases] = True
        return np.where(mask if everything else self.driven, self.target - x, 0.0)

    def violation(self, x: NDArray) -> int | None:
        """A variable outside its limits (crease behind its start, hinge beyond pi), or None."""
        c = self.creases
        behind = (x[c] - self.start[c]) * np.sign(self.span[c]) < -SIGN_TOLERANCE
        if behind.any():
            return int(c[np.argmax(behind)])
        beyond = np.abs(x[self.free]) > np.pi + SIGN_TOLERANCE
        if beyond.any():
            return int(self.free[np.argmax(beyond)])
        return None

    def evaluate(self, x: NDArray, jacobian: bool):
        """Closure residual and Jacobian, with one row ``x[c] - start[c]`` per held crease."""
        r, jac = self.lk.evaluate(x, jacobian)
        held = self.held
        if len(held) == 0:
            return r, jac
        r = np.concatenate([r, x[held] - self.start[held]])
        if jac is not None:
            rows = sp.csr_matrix(
                (np.ones(len(held)), (np.arange(len(held)), held)), shape=(len(held), jac.shape[1])
            )
            jac = sp.vstack([jac, rows], format="csr")
        return r, jac

    def hold(self, variables: NDArray) -> None:
        """Make the start-angle limits of creases ``variables`` active: they stay at their start angles."""
        self.held = np.union1d(self.held, variables).astype(np.int64)


def fold(
    cp: CreasePattern,
    percent: float = 100.0,
    frames: int = 1,
    *,
    drive: Sequence[int] | None = None,
    rigid_facets: bool = False,
    progress: Callable[[float], None] | None = None,
    start: ArrayLike | None = None,
    target: ArrayLike | None = None,
    tol: float = 1e-12,
    max_step: float = 0.2,
    stats: dict | None = None,
) -> Motion:
    """Fold ``cp`` rigidly from its start state toward its target angles.

    Args:
        cp: the crease pattern; targets are ``edges_foldAngle`` (creases M/V/U), and
            for seams the seam targets.
        percent: how far (0, 100]: the crease furthest along reaches ``percent``% of
            the way from its start angle to its target.
        frames: states returned, at percents ``percent * k / frames``, k = 1..frames
            (the last exactly at ``percent``).
        drive: creases (edge ids) to drive toward their targets; default all creases
            with targets. Every other hinge moves freely as the constraints allow.
        rigid_facets: keep ``F``/``J`` edges flat (they fold freely otherwise).
        progress: called with the percent reached after each step.
        start: (E,) radians, a closed state to start from; default
            ``fabkit:start_foldAngle`` or the flat sheet.
        target: (E,) radians, overrides ``edges_foldAngle``.
        tol: max-norm of the closure residual (radians; translations / sheet size).
        max_step: largest change of any fold angle in one step, radians.
        stats: if given, filled with counters: ``steps`` (accepted), ``rejected``,
            ``newton_iterations``, ``factorizations``, and ``newton_seconds`` (CPU time in
            the correctors: factorisations, assembly, solves, residuals).

    Returns:
        A :class:`Motion` of ``frames`` states.

    Raises:
        NotRigidlyFoldable: when no rigid motion continues: with the percent reached
            and the interior vertex whose constraint takes most of the drive.
        InputError: for bad arguments or a start state that is not closed.
    """
    if not 0.0 < percent <= 100.0:
        raise InputError(f"percent must be in (0, 100], got {percent:g}")
    if frames < 1:
        raise InputError(f"frames must be at least 1, got {frames}")
    s = start_angles(cp) if start is None else _edge_array(cp, start, "start")
    t = cp.edges_foldAngle if target is None else _edge_array(cp, target, "target")
    from fabkit.rigid.sheets import sheet_labels, split_sheets

    if sheet_labels(cp)[1] > 1:  # one sheet folds as it is (no crease pattern of its own to build)
        sheets = split_sheets(cp)
        return _fold_sheets(
            cp, sheets, percent, frames, drive, rigid_facets, progress, s, t, tol, max_step, stats
        )
    return _fold_sheet(cp, percent, frames, drive, rigid_facets, progress, s, t, tol, max_step, stats)


def _fold_sheet(
    cp: CreasePattern,
    percent: float,
    frames: int,
    drive: Sequence[int] | None,
    rigid_facets: bool,
    progress: Callable[[float], None] | None,
    s: NDArray,
    t: NDArray,
    tol: float,
    max_step: float,
    stats: dict | None,
) -> Motion:
    """:func:`fold` of one connected sheet, start ``s`` and target ``t`` (E,) radians."""
    lk = linkage(cp, rigid_facets)
    prob = _Problem(cp, lk, s, t, drive, tol)
    x = _closed_start(prob)
    marks = percent * np.arange(1, frames + 1) / frames
    counters = {"steps": 0, "rejected": 0, "newton_iterations": 0}
    factorizations = GramSolver.factorizations
    states = list(_trace(prob, x, marks, max_step, progress, counters))
    if stats is not None:
        stats.update(counters, factorizations=GramSolver.factorizations - factorizations)
    angles = np.stack([lk.to_edges(v) for v in states])
    coords = motion_positions(cp, angles, rigid_facets=rigid_facets)
    return Motion(cp, coords, angles, marks)


def _fold_sheets(
    cp: CreasePattern,
    sheets: tuple,
    percent: float,
    frames: int,
    drive: Sequence[int] | None,
    rigid_facets: bool,
    progress: Callable[[float], None] | None,
    s: NDArray,
    t: NDArray,
    tol: float,
    max_step: float,
    stats: dict | None,
) -> Motion:
    """:func:`fold` of a pattern of several sheets (:mod:`fabkit.rigid.sheets`): each on its own.

    Every sheet folds to ``percent`` at the same frame percents, each kept in place
    by its base face; a sheet with nothing to fold (no creases, or none driven)
    stays in its start state. A sheet that cannot fold refuses the whole run, its
    error naming the sheet; so does a vertex two sheets fold to different places.
    """
    from fabkit.rigid.sheets import SHARED_TOLERANCE, base_face, shared_vertices

    drive_edges = None
    if drive is not None:
        drive_edges = np.asarray(list(drive), dtype=np.int64)
        bad = drive_edges[(drive_edges < 0) | (drive_edges >= cp.num_edges)]
        if len(bad):
            raise InputError(f"drive edges {index_list(bad)} are not edges (there are {cp.num_edges})")
        loose = np.setdiff1d(drive_edges, np.concatenate([sh.edges for sh in sheets]))
        if len(loose):
            raise InputError(f"drive edges {index_list(loose)} are not creases with a target (on no face)")
    marks = percent * np.arange(1, frames + 1) / frames
    jobs = []  # (sheet, local drive or None, folds)
    for sheet in sheets:
        sub = sheet.crease_pattern
        local_drive = None
        if drive_edges is not None:
            local_drive = np.searchsorted(sheet.edges, drive_edges[np.isin(drive_edges, sheet.edges)])
        folds = True
        try:
            lk = linkage(sub, rigid_facets)
            if len(_crease_variables(sub, lk, s[sheet.edges], t[sheet.edges])[3]) == 0:
                folds = False
            elif local_drive is not None and not len(local_drive):
                folds = False
        except FabkitError as err:
            raise _in_sheet(err, sheet) from err
        jobs.append((sheet, local_drive, folds))
    folding = [j for j in jobs if j[2]]
    if not folding:
        if drive_edges is not None:
            raise InputError(f"drive edges {index_list(drive_edges)} are not creases with a target (M/V/U with a fold angle)")
        raise InputError("no crease has a target different from its start angle: nothing to fold")

    shared = shared_vertices(cp, sheets)
    coords = np.repeat(np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])[None], frames, axis=0)
    angles = np.repeat(s[None], frames, axis=0)
    placed = np.full(cp.num_vertices, -1, dtype=np.int64)  # sheet number that placed each vertex
    totals: dict[str, int] = {}
    done = 0
    for sheet, local_drive, folds in jobs:
        sub = sheet.crease_pattern
        s_sub, t_sub = s[sheet.edges], t[sheet.edges]
        try:
            if folds:
                base = done * percent

                def report(p: float, base: float = base) -> None:
                    if progress is not None:
                        progress((base + p) / len(folding))

                sub_stats: dict = {}
                motion = _fold_sheet(
                    sub, percent, frames, local_drive, rigid_facets, report, s_sub, t_sub, tol, max_step, sub_stats
                )
                for k, v in sub_stats.items():
                    totals[k] = totals.get(k, 0) + v
                done += 1
                sub_angles = np.asarray(motion.edges_foldAngle)
                sub_coords = np.asarray(motion.vertices_coords)
            else:
                sub_angles = np.repeat(s_sub[None], frames, axis=0)
                sub_coords = np.repeat(_positions(sub, s_sub, rigid_facets)[None], frames, axis=0)
            sub_coords = _keep_in_place(sub, sub_coords, sub_angles, base_face(sheet, shared), rigid_facets)
        except FabkitError as err:
            raise _in_sheet(err, sheet) from err
        # a vertex where sheets touch must come out at one place
        again = sheet.vertices[placed[sheet.vertices] >= 0]
        if len(again):
            local = np.searchsorted(sheet.vertices, again)
            gap = np.linalg.norm(sub_coords[:, local] - coords[:, again], axis=2).max(axis=0)
            scale = max(float(np.ptp(cp.vertices_coords, axis=0).max()), 1e-300)
            if gap.max() > SHARED_TOLERANCE * scale:
                k = int(np.argmax(gap))
                v = int(again[k])
                other = next(o for o in sheets if o.number == placed[v])
                x, y = cp.vertices_coords[v]
                raise InputError(
                    f"{other.name} and {sheet.name} share vertex {v} at ({x:.6g}, {y:.6g}) but fold it "
                    f"{gap[k]:.3g} apart: one folded state cannot put it in two places; draw the pieces "
                    "apart or fold them one by one"
                )
        coords[:, sheet.vertices] = sub_coords
        own = ~cp.boundary_edges[sheet.edges]  # a cut between two sheets keeps the start angle
        angles[:, sheet.edges[own]] = sub_angles[:, own]
        placed[sheet.vertices] = sheet.number
    if stats is not None:
        stats.update(totals, sheets=len(sheets), folded_sheets=len(folding))
    return Motion(cp, coords, angles, marks)


def _keep_in_place(
    cp: CreasePattern, coords: NDArray, angles: NDArray, face: int, rigid_facets: bool
) -> NDArray[np.float64]:
    """Positions (N, V, 3) moved rigidly, frame by frame, so that ``face`` keeps its flat place."""
    from fabkit.rigid.positions import root_face

    if face == root_face(cp):
        return coords
    out = np.empty_like(coords)
    for k in range(len(coords)):
        R, t = face_transforms(cp, angles[k], rigid_facets=rigid_facets)
        out[k] = (coords[k] - t[face]) @ R[face]  # R^T (x - t), row-wise
    return out


def _in_sheet(err: FabkitError, sheet) -> FabkitError:
    """The same error, its message led by the sheet's name."""
    import copy

    new = copy.copy(err)
    new.args = (f"{sheet.name}: {err}",)
    return new


def _edge_array(cp: CreasePattern, values: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (cp.num_edges,):
        raise InputError(f"{name} angles have shape {a.shape}, expected ({cp.num_edges},)")
    if not np.isfinite(a).all():
        raise InputError(f"{name} angles must be finite")
    return a


def _positions(cp: CreasePattern, angles: NDArray, rigid_facets: bool) -> NDArray[np.float64]:
    R, t = face_transforms(cp, angles, rigid_facets=rigid_facets)
    return vertex_positions(cp, R, t)


def _closed_start(prob: _Problem) -> NDArray[np.float64]:
    """The start state, polished onto the constraints; refused when far from closed."""
    lk = prob.lk
    x = prob.start.copy()
    r = lk.residual(x)
    err = float(np.abs(r).max(initial=0.0))
    if err <= prob.tol:
        return x
    if err > 1e-6:
        row = int(np.argmax(np.abs(r)))
        v = lk.row_vertex(row)
        where = f"vertex {source_id(lk.crease_pattern, 'vertices', v)}" if v is not None else "a hole loop"
        raise InputError(
            f"the start state is not a closed rigid state: residual {err:.3g} at {where} "
            "(a tube or eggbox needs its flat-folded start state, fabkit:start_foldAngle)"
        )
    x, _, err, _ = newton(prob.evaluate, x, None, tol=prob.tol)
    if not np.isfinite(err):
        raise InputError("the start state could not be polished onto the constraints")
    return x


def crossing_lines_hint(cp: CreasePattern, vertex: int) -> str:
    """Why a flat vertex of two straight crease lines cannot fold as assigned, or "".

    From the flat sheet such a rigid vertex folds along one line only, with one
    fold angle along it; where the assignment changes along both lines (the
    eggbox), no motion toward the targets leaves the flat sheet.
    """
    fans = cp.vertex_fans
    part = fans.of(vertex)
    sectors, edges = fans.sector_angles[part], fans.edges[part]
    if len(edges) != 4 or max(abs(sectors[0] + sectors[1] - np.pi), abs(sectors[1] + sectors[2] - np.pi)) > 1e-9:
        return ""
    kinds = cp.edges_assignment[edges]
    if kinds[0] == kinds[2] or kinds[1] == kinds[3]:
        return ""
    angles = ", ".join(f"{np.degrees(a):.4g}" for a in sectors)
    return (
        f" (vertex {source_id(cp, 'vertices', vertex)} is two straight crease lines crossing, sectors {angles} deg: "
        "from the flat sheet "
        f"a rigid vertex folds along one line only, with one assignment along it, and here both lines change "
        f"assignment ({kinds[0]} {kinds[2]}, {kinds[1]} {kinds[3]}); this pattern's motion does not pass "
        "through the flat sheet)"
    )


def _blocking_vertex(prob: _Problem, solver: GramSolver, x: NDArray, crease: int | None) -> int | None:
    """The interior vertex whose constraint resists the drive most (optionally at a crease)."""
    lk = prob.lk
    if lk.num_loops == 0:
        return None
    lam = solver.multipliers(prob.drive(x))
    load = np.linalg.norm(lam[: 3 * lk.num_loops].reshape(-1, 3), axis=1)
    if crease is not None:
        ends = prob.cp.edges_vertices[lk.variable_edges[crease]]
        at = np.isin(lk.loop_vertices, ends)
        if at.any():
            load = np.where(at, load, -1.0)
    return int(lk.loop_vertices[int(np.argmax(load))])


def _tangent(prob: _Problem, solver: GramSolver, v0: NDArray) -> tuple[NDArray, GramSolver]:
    """The drive projected on the null space of the factorised Jacobian.

    That Jacobian is the last step's predicted point, within the predictor error
    (~1e-5) of the current state: close enough for a predictor direction.
    """
    return solver.project_factored(v0), solver


def _to_hold(prob: _Problem, x: NDArray, var: int | None, direction: NDArray, h: float) -> NDArray[np.int64]:
    """Creases (variables) to hold at their start angles when the motion from ``x`` is blocked.

    ``var`` when it is a crease within ``HOLD_RANGE`` of its start angle that a step
    would push past it. Otherwise (the corrector failed: at a singular state such as
    the flat sheet Newton converges only linearly, or onto a state with wrong signs)
    settle Gauss-Newton from ``x + h direction`` onto a closed state (residual
    ``SETTLE_TOLERANCE``, at most ``SETTLE_ITERATIONS``) and return the creases at
    their start angles in ``x`` that it puts behind them. Empty when there is
    nothing new to hold.
    """
    c = np.setdiff1d(prob.creases, prob.held)
    at_start = c[np.abs(x[c] - prob.start[c]) <= HOLD_RANGE]
    if var is not None and np.isin(var, at_start):
        return np.array([var], dtype=np.int64)
    y = x + h * direction
    for _ in range(SETTLE_ITERATIONS):
        r, jac = prob.evaluate(y, True)
        if float(np.abs(r).max(initial=0.0)) <= max(prob.tol, SETTLE_TOLERANCE):
            break
        y = y - GramSolver(jac).min_norm(r)
    else:
        return np.zeros(0, dtype=np.int64)
    behind = (y[at_start] - prob.start[at_start]) * np.sign(prob.span[at_start]) < -SIGN_TOLERANCE
    return at_start[behind]


def _extrapolate(points: list[tuple[float, NDArray]], p: float) -> NDArray[np.float64]:
    """Lagrange extrapolation of states (percent, x) to percent ``p``."""
    ps = [q for q, _ in points]
    out = np.zeros_like(points[0][1])
    for j, (pj, xj) in enumerate(points):
        w = 1.0
        for k, pk in enumerate(ps):
            if k != j:
                w *= (p - pk) / (pj - pk)
        out += w * xj
    return out


def _trace(
    prob: _Problem, x: NDArray, marks: NDArray, max_step: float, progress: Callable | None, counters: dict
):
    """Yield the variable values at each percent in ``marks``.

    Each step moves by ``h`` (max-norm, radians) along the projected drive, or onto
    the next mark when that is within reach; from the third step on the predictor
    is the quadratic through the last three states (in percent), with the tangent
    as fallback. The corrector is Gauss-Newton with the Jacobian factorised at the
    predictor, the crease furthest along pinned at its predicted angle
    (natural-parameter continuation, so every frame lands on its percent exactly).
    A step is rejected, and ``h`` halved, when the corrector fails, moves the state
    by more than half the step (twice from the singular start), loses progress or
    breaks a limit; below ``h_min`` the motion is blocked.
    """
    lk, tol = prob.lk, prob.tol
    h_min = 1e-4  # below this, second-order residuals drop under tol: no test of motion
    h_start = min(max_step, 0.05)
    _, jac = prob.evaluate(x, True)
    solver = GramSolver(jac)
    h = h_start
    p, _ = prob.progress(x)
    first = True
    history: list[tuple[float, NDArray]] = [(p, x)]  # accepted (percent, state), newest last
    i = 0
    while i < len(marks):
        mark = marks[i]
        # out of the (singular) start state, go along every crease's assignment and let
        # the corrector settle; from then on only the chosen drivers push
        v0 = prob.drive(x, everything=first)
        tangent, solver = _tangent(prob, solver, v0)
        size = float(np.abs(tangent).max(initial=0.0))
        if size <= 1e-9 * max(float(np.abs(v0).max(initial=0.0)), 1e-300):
            if not solver.exact:
                solver = GramSolver(solver.J)
                continue
            vertex = _blocking_vertex(prob, solver, x, None)
            hint = crossing_lines_hint(prob.cp, vertex) if vertex is not None and p <= 1e-9 else ""
            vertex = None if vertex is None else source_id(prob.cp, "vertices", vertex)
            raise NotRigidlyFoldable(
                f"no rigid motion toward the targets from {max(p, 0.0) + 0.0:.4g}%: "
                f"the constraint at {'a hole loop (no interior vertex)' if vertex is None else f'vertex {vertex}'} "
                f"absorbs the whole drive{hint}",
                percent=p,
                vertex=vertex,
            )
        direction = tangent / size
        rate = 100.0 * float(np.max(direction[prob.creases] / prob.span[prob.creases]))
        reason, bad_var = "", None
        extrapolate = len(history) >= 3
        while True:
            to_mark = (mark - p) / rate if rate > 0 else np.inf
            landing = to_mark <= 1.5 * h
            step = to_mark if landing else h
            x_pred = x + step * direction
            p_pred, c = prob.progress(x_pred)
            if landing or p_pred >= mark:
                landing = True
                if p_pred > p and abs(p_pred - mark) > 1e-12:
                    step *= (mark - p) / (p_pred - p)
                    x_pred = x + step * direction
                    p_pred, c = prob.progress(x_pred)
                p_pred = mark
            if extrapolate:
                # quadratic through the last three states, in percent: O(dp^3) predictor
                x_ex = _extrapolate(history[-3:], p_pred)
                q, c_ex = prob.progress(x_ex)
                if abs(q - p_pred) < 0.5 * abs(p_pred - p):
                    x_pred, c = x_ex, c_ex
            extra = (c, prob.start[c] + p_pred / 100.0 * prob.span[c])
            clock = time.process_time()
            xn, iters, err, new_solver = newton(prob.evaluate, x_pred, None, tol=tol, extra=extra)
            counters["newton_iterations"] += iters
            ok = np.isfinite(err)
            if ok:
                pn, cn = prob.progress(xn)
                for _ in range(MAX_REPINS):
                    if not (ok and pn > p_pred + 1e-7):
                        break
                    # another crease overtook the pinned one: pin that one instead
                    extra = (cn, prob.start[cn] + p_pred / 100.0 * prob.span[cn])
                    xn, iters, err, new_solver = newton(prob.evaluate, xn, new_solver, tol=tol, extra=extra)
                    counters["newton_iterations"] += iters
                    ok = np.isfinite(err)
                    pn, cn = prob.progress(xn)
            counters["newton_seconds"] = counters.get("newton_seconds", 0.0) + time.process_time() - clock
            if ok:
                solver = new_solver
            if not ok:
                reason = "the corrector finds no closed state near the predicted one"
            else:
                moved = float(np.abs(xn - x_pred).max())
                bad_var = prob.violation(xn)
                if bad_var is not None:
                    ok = False
                    e = source_id(prob.cp, "edges", int(lk.variable_edges[bad_var]))
                    reason = f"edge {e} would pass its fold-angle limit ({np.degrees(xn[bad_var]):.3g} deg)"
                elif moved > (2.0 if first else 0.5) * step:
                    ok = False
                    reason = "the corrector moves the state further than the step (another branch or none)"
                elif pn <= p:
                    ok = False
                    reason = "the motion makes no progress toward the targets"
                elif landing and pn > p_pred + 1e-7:
                    ok = False
                    reason = f"creases keep overtaking the one pinned at {p_pred:.4g}%"
            if ok:
                break
            counters["rejected"] += 1
            if extrapolate:
                extrapolate = False  # retry the same step from the tangent
                continue
            h = 0.5 * min(h, step)
            hold = _to_hold(prob, x, bad_var, direction, h_start) if h < h_min else None
            if hold is not None and len(hold):
                # creases that cannot move the right way from their start angles: make their
                # limits active, hold them there, and try again with full steps
                prob.hold(hold)
                x, _, err, held_solver = newton(prob.evaluate, x, None, tol=tol)
                if np.isfinite(err):
                    solver, h = held_solver, h_start
                    p, _ = prob.progress(x)
                    history = [(p, x)]
                    break
            if h < h_min:
                _, jac = lk.evaluate(x, True)
                vertex = _blocking_vertex(prob, GramSolver(jac), x, bad_var)
                vertex = None if vertex is None else source_id(prob.cp, "vertices", vertex)
                where = f"vertex {vertex}" if vertex is not None else "a hole loop (no interior vertex)"
                raise NotRigidlyFoldable(
                    f"no rigid motion continues at {max(p, 0.0) + 0.0:.4g}%: {reason}; "
                    f"the constraint at {where} blocks it",
                    percent=max(p, 0.0),
                    vertex=vertex,
                )
        if not ok:  # a crease was just held: recompute the tangent
            counters["holds"] = counters.get("holds", 0) + 1
            continue
        x, p = xn, pn
        history = history[-2:] + [(p, x)]
        counters["steps"] += 1
        first = False
        if iters <= 3:
            h = min(max(h, step) * 1.5, max_step)
        if progress is not None:
            progress(min(p, marks[-1]))
        if landing:
            yield x.copy()
            i += 1

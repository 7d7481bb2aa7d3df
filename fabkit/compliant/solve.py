"""Static load stepping of the bar-and-hinge model: Newton with line search.

The load goes from the flat sheet to ``percent`` in ``steps`` increments (frame
percents are among them). At load lam every crease springs toward lam times its
target and facets toward flat. ``percent`` means what it means for the rigid solver,
the crease furthest along has reached p% of its target: at a frame the load is found
by a safeguarded secant iteration on lam (the goal kept bracketed, each evaluation a
Newton solve from the last state short of the goal) until the crease furthest along
sits at p% (1e-10); between frames one solve at the load predicted from the last two
steps does, to a looser decrement. A frame whose search fails is retried from the
last step in two halves. Where the fold snaps through past a frame's percent (a
bistable square twist jumps from ~85% to flat under a uniform load), the creases are
held at the percent by a one-sided cap (``Load.cap``) under a load past the snap;
when that fails too, the refusal names the jump. A percent the model cannot reach
(the load capped at 125%) is refused, not written under a lesser state's name. The
start of each step is extrapolated linearly (in percent) from the last two
states, unless that turns a hinge more than a quarter turn.

Each step is solved by Newton's method on the total energy: the sparse Hessian over
the free coordinates, shifted by mu I when it is not positive definite enough for a
descent direction (mu grows tenfold until it is), factorised by MKL PARDISO's
symmetric indefinite LDL^T (:mod:`fabkit.pardiso`) or, without MKL, SciPy's sparse
LU (``splu``, symmetric mode) (:func:`backend`), and a backtracking (Armijo) line
search that also keeps every hinge within a quarter turn per iteration and short of
passing +-pi (through its other face), so the energy decreases at every iteration;
it stops after a full step whose Newton decrement is at rounding level. Creases keep
their signs: a one-sided spring ``SIGN_GUARD`` times a crease's own resists crossing
flat (``Load.guard``); creases that end a step more than ``FLIP_TOLERANCE`` on the
wrong side of flat are recorded (``StepRecord.flipped``). The flat start is a
bifurcation: the first step starts from the flat sheet lifted by the crease signs
(valleys up, mountains down: the least-squares out-of-plane field whose linearised
fold angles are those of the first load), as the rigid solver starts along every
crease's assignment.

Measured (benchmarks/compliant.py): a sparse Cholesky (CHOLMOD, scikit-sparse) is no
faster per factorisation than SuperLU here (40 x 40 Miura-ori, n = 5,031: 40-48 ms
each, about 120 Mflop with AMD or METIS orderings), and a predicted start's Hessian is
often indefinite (compressed bars' geometric stiffness), so Cholesky needs a second
factorisation there. PARDISO's LDL^T takes indefinite matrices as they are and
factorises this one in 13-20 ms on one thread.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from fabkit.compliant.model import CREASE, BarHinge, Load, energy, energy_parts, unwrapped_angles
from fabkit.compliant.dihedral import fold_angle_gradients
from fabkit.errors import InputError

PERCENT_TOLERANCE = 1e-10
"""How close (a fraction of its target) the crease furthest along must land on a frame's percent."""

SEARCH_RESOLUTION = 1e-6
"""Where the load search's bracket closes to rounding with the goal missed by at most this much
(a fraction of the targets), the goal is met (a snap-through misses it by far more)."""

STEP_PERCENT_TOLERANCE = 1.0
"""The same between frames: there a load step's exact percent does not matter, one solve at
the predicted load does."""

MAX_LOAD = 1.25
"""Largest load fraction (rest angles stay within +-pi)."""

MAX_LOAD_UPDATES = 30

NEAR_GOAL = 5e-3
"""A frame's load search starts its next trial from the last one's state when that converged
this close (a fraction of the targets) to the goal; otherwise from the largest load's state
that fell short (a fold that snaps through must be approached from below)."""

HOLD_UPDATES = 8
"""Corrections of the cap where a fold snaps past a frame's percent (see ``_load_for_percent``)."""

MAX_REFINEMENTS = 8
"""Times a frame whose load search fails is retried from the last step in two halves."""

HOLD_LOAD = 1.1
"""Where a fold snaps past a frame's percent, the held state is found under this times the load
that snaps."""

CHORD_RATE = 0.25
"""Chord (modified Newton) steps reuse the last factorisation while each Newton decrement is
below this fraction of the last one (and the full step is accepted); otherwise the Hessian
at the current state is assembled and factorised afresh."""

CHORD_STRICTER = 1e-6
"""A chord step ends a frame's solve at this fraction of ``DECREMENT_TOLERANCE``: its decrement
(of a kept, older Hessian) converges linearly and only estimates the true one, and the percent
a solve reaches must be exact to ``PERCENT_TOLERANCE`` for the load search to converge (chord
steps cost one gradient and one solve each)."""

SPLU_OPTIONS = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
"""SuperLU in symmetric mode (minimum degree on A^T + A, diagonal pivots): half the fill of COLAMD here."""

DECREMENT_TOLERANCE = 1e-10
"""Newton stops after a full step whose decrement -g.d/2 is below this times the load's
reference energy (sum K rest^2 / 2): the error left is of the order of its square."""

STEP_DECREMENT_TOLERANCE = 1e-6
"""The same between frames, where a load step only carries the path to the next one (a
chord step's decrement counts there as it is)."""

LIMIT_SLACK = 1e-4
"""Radians: the line search accepts no step that takes a crease further than this (or than it
already is) onto the wrong side of flat, or a hinge beyond +-pi: creases keep their signs."""

SADDLE_DECREMENT = 1e-4
"""A Newton step whose Hessian is indefinite and whose decrement is below this fraction of the
load's reference energy is near a stationary point that is not a minimum: a saddle."""

SADDLE_KICK = 1e-3
"""The move off a saddle along its negative curvature, as a fraction of the sheet size."""

MAX_SADDLE_ESCAPES = 3
"""Escapes from saddles per solve."""

DENSE_EIGEN_DOFS = 1500
"""Free dofs up to which a saddle's most negative mode comes from a dense eigensolver
(reproducible to the bit; about 0.2 s at the limit), above it from shift-invert Lanczos."""

PREDICTOR_JUMP = 2.0
"""A load step solved from an extrapolated start that lands this many steps (or 5% of the
targets) past its goal is solved again from the last state."""

PREDICTOR_TURN = 0.25 * np.pi
"""Radians: an extrapolated start that turns a hinge further than this from the last state (or
through its other face) is not used; the step starts from the last state."""

SIGN_GUARD = 1e5
"""Default ``Newton.guard``: a crease on the wrong side of flat is held back by a spring this
many times stiffer than its own (a one-sided quadratic penalty, :class:`~fabkit.compliant.model.Load`)."""

TURN_SLACK = 0.1
"""Radians: the line search takes no step that turns a hinge this far past +-pi (the guard's
spring holds hinges at +-pi; this stops a solve that would spin one through)."""

FLIP_TOLERANCE = 1e-3
"""Radians a crease may sit on the wrong side of flat before it counts as flipped."""


@dataclass
class StepRecord:
    """What one load step did."""

    percent: float
    energy: float
    newton_iterations: int
    energies: list[list[float]] = field(default_factory=list)
    flipped: list[int] = field(default_factory=list)
    load: float = 0.0


@dataclass
class Newton:
    """Newton settings: ``max_iterations`` per solve, step tolerance relative to the sheet size,
``keep_signs`` (see there)."""

    max_iterations: int = 100
    step_tolerance: float = 1e-11
    gradient_tolerance: float = 1e-12
    guard: float = SIGN_GUARD
    """Stiffness (times a crease's) of the one-sided spring against a crease crossing flat."""
    keep_signs: bool = False
    """Line search refuses steps that flip a crease or pass +-pi (a hard limit). Off by
    default: it stalls the square twist and the waterbomb tessellation below 90%; the
    guard's one-sided springs keep the signs there instead (no crease flipped)."""


BACKEND_VARIABLE = "FABKIT_COMPLIANT_BACKEND"
"""Environment variable naming the factorisation: ``pardiso`` (MKL PARDISO, :mod:`fabkit.pardiso`,
the default where the ``mkl`` wheel is installed) or ``superlu`` (SciPy's SuperLU, always there)."""


def backend() -> str:
    """The factorisation the compliant solver uses: ``"pardiso"`` or ``"superlu"``."""
    from fabkit import pardiso

    asked = os.environ.get(BACKEND_VARIABLE, "").strip().lower()
    if asked not in ("", "pardiso", "superlu"):
        raise InputError(f"{BACKEND_VARIABLE}={asked!r}: use pardiso or superlu")
    if asked == "superlu" or not pardiso.available():
        if asked == "pardiso":
            raise InputError(f"{BACKEND_VARIABLE}=pardiso but MKL does not load: pip install 'fabkit[pardiso]'")
        return "superlu"
    return "pardiso"


class Factor:
    """The last factorisation of a (shifted) Hessian, reused across Newton iterations and load
    steps (chord steps); ``factorizations`` and ``chord_steps`` count the work.

    Two backends (:func:`backend`). PARDISO (``L D L^T`` with Bunch-Kaufman pivots, METIS
    ordering) analyses the model's fixed pattern once and refactorises numerically: about
    2.5 times faster than SuperLU on a 40 x 40 Miura-ori's Hessian (n = 5,031). SuperLU:
    its minimum degree ordering on A^T + A of the first Hessian is kept as a symmetric
    permutation ``perm`` (n,); later Hessians (same pattern) are permuted by a
    precomputed gather of their data array and factorised with the natural ordering.

    A factorisation is a handle (:meth:`factor`); a PARDISO handle goes stale when the
    next factorisation starts (:meth:`usable`).
    """

    def __init__(self, name: str | None = None) -> None:
        self.backend = name or backend()
        self.lu: object | None = None
        self.factorizations = 0
        self.chord_steps = 0
        self.perm: NDArray[np.int64] | None = None
        self.gather: NDArray[np.int64] | None = None
        self.indices: NDArray | None = None
        self.indptr: NDArray | None = None
        self.diagonal: NDArray[np.int64] | None = None
        self.nnz = -1
        self._pardiso = None
        self._generation = 0
        self.negatives = 0
        """Negative eigenvalues of the last matrix factorised (its inertia)."""
        self.saddle_escapes = 0

    def _setup(self, H: sp.csc_matrix) -> None:
        """The ordering of H's pattern and the gather that permutes a same-pattern matrix's data."""
        n = H.shape[0]
        self.nnz = H.nnz
        if self.backend == "pardiso":
            from fabkit import pardiso

            indptr, indices, self.gather = pardiso.upper_gather(H)
            self._pardiso = pardiso.SymmetricFactor(indptr, indices)
            self.diagonal = indptr[:-1].astype(np.int64)  # the first upper entry of each row
            return
        probe = sp.csc_matrix((np.ones(H.nnz), H.indices, H.indptr), shape=H.shape)
        probe = probe + sp.identity(n, format="csc") * (n + 1.0)  # nonsingular, same pattern plus diagonal
        perm_c = spla.splu(probe.tocsc(), **SPLU_OPTIONS).perm_c
        self.perm = np.argsort(perm_c)
        # a matrix whose data are 1 + the index of each entry of H's data (and 0 on a missing diagonal)
        tagged = sp.csc_matrix((np.arange(1, H.nnz + 1, dtype=np.float64), H.indices, H.indptr), shape=H.shape)
        tagged = tagged + sp.csc_matrix(sp.identity(n) * 0.0)
        tagged = tagged.tocsc()[self.perm][:, self.perm].tocsc()
        tagged.sort_indices()
        self.indices, self.indptr = tagged.indices.copy(), tagged.indptr.copy()
        self.gather = np.rint(tagged.data).astype(np.int64) - 1  # -1: an entry not in H (none when H has its diagonal)
        rows = tagged.indices
        cols = np.repeat(np.arange(n), np.diff(tagged.indptr))
        diag = np.full(n, -1, dtype=np.int64)
        on = rows == cols
        diag[cols[on]] = np.flatnonzero(on)
        self.diagonal = diag

    def factor(self, H: sp.csc_matrix, shift: float) -> object:
        """A factorisation of H + shift I (raises RuntimeError when singular)."""
        if self.gather is None or H.nnz != self.nnz or not H.has_sorted_indices:
            self._setup(H)
        if self.backend == "pardiso":
            from fabkit.pardiso import PardisoError

            data = H.data[self.gather]
            if shift:
                data[self.diagonal] += shift
            self._generation += 1
            try:
                self._pardiso.factor(data)
            except PardisoError as exc:
                raise RuntimeError(str(exc)) from exc
            self.factorizations += 1
            self.negatives = self._pardiso.inertia[1]
            return self._generation
        data = np.where(self.gather >= 0, H.data[np.maximum(self.gather, 0)], 0.0)
        if shift:
            if (self.diagonal < 0).any():
                raise RuntimeError("the Hessian pattern has no diagonal entry to shift")
            data[self.diagonal] += shift
        A = sp.csc_matrix((data, self.indices, self.indptr), shape=H.shape)
        lu = spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        self.factorizations += 1
        # diagonal pivots, no row exchanges: U's diagonal is D of L D L^T, its signs the inertia
        self.negatives = int(np.count_nonzero(lu.U.diagonal() < 0))
        return lu

    def usable(self, lu: object | None) -> bool:
        """Whether ``lu`` can still solve (a PARDISO handle is overwritten by the next factorisation)."""
        return lu is not None and (self.backend != "pardiso" or lu == self._generation)

    def solve(self, lu: object, b: NDArray) -> NDArray:
        """(H + shift I)^-1 b with the factorisation ``lu``."""
        if self.backend == "pardiso":
            if not self.usable(lu):
                raise RuntimeError("a stale PARDISO factorisation")
            return self._pardiso.solve(b)
        out = np.empty_like(b)
        out[self.perm] = lu.solve(b[self.perm])
        return out


def _direction(H: sp.csc_matrix, g: NDArray, factor: Factor, mu: float) -> tuple[NDArray | None, float]:
    """A descent direction -(H + shift I)^-1 g from a fresh LU (kept in ``factor``), and the shift.

    The shift grows tenfold from ``mu`` (or 1e-10 of the mean diagonal) until the
    direction descends (H not positive definite enough).
    """
    n = len(g)
    base = float(np.abs(H.diagonal()).mean()) if n else 1.0
    shift = mu
    for _ in range(12):
        try:
            lu = factor.factor(H, shift)
            cand = -factor.solve(lu, g)
        except RuntimeError:
            cand = None
        if cand is not None and np.isfinite(cand).all() and float(g @ cand) < 0:
            factor.lu = lu
            return cand, shift
        shift = max(10 * shift, 1e-10 * base)
    return None, shift


def _newton(
    model: BarHinge, x: NDArray, load: Load, reference: NDArray, settings: Newton, scale: float,
    factor: Factor | None = None, chord_first: bool = False, tolerance: float = DECREMENT_TOLERANCE,
    escapes: int = 0,
) -> tuple[NDArray, NDArray, int, list[float], bool]:
    """Minimise the energy from x (V, 3). Returns x, unwrapped angles, iterations, energies, converged.

    Each iteration first tries a chord step: the direction from the kept factorisation
    (of a Hessian at an earlier state, possibly of the last load step), which costs one
    triangular solve and no Hessian. It is used while it converges fast (full step
    accepted, decrement below ``CHORD_RATE`` of the last); otherwise the Hessian at x is
    assembled and factorised (a Newton step). Every step passes the same line search.
    ``chord_first``: try the kept factor at x too (x is an equilibrium of a nearby load,
    the kept factor its Hessian's); from a predicted state it fails (the membrane strain
    of the extrapolation changes the Hessian's soft modes), so it is not tried there.
    A converged state whose last Hessian was indefinite is a saddle: it is left along its
    negative curvature (:func:`_escape_saddle`, at most ``MAX_SADDLE_ESCAPES`` times; ``escapes``
    counts those already made).
    """
    free = model.free_dofs
    factor = factor or Factor()
    energies: list[float] = []
    e, g, H = energy_parts(model, x, load, reference, hessian=False)
    energies.append(e)
    force_unit = float(model.hinge_stiffness.max(initial=1.0)) / max(scale, 1e-300)
    converged = False
    mu = 0.0
    e_ref = 0.5 * float(np.sum(model.hinge_stiffness * load.rest**2)) + 1e-300
    last_decrement = np.inf
    chord_ok = chord_first
    it = 0
    indefinite = False
    while it < settings.max_iterations:
        it += 1
        allowed = max(_limits(model, reference), LIMIT_SLACK) if settings.keep_signs else np.inf
        turn = np.maximum(np.abs(reference), np.pi + TURN_SLACK)  # no hinge spins on through its other face
        chord = False
        d = None
        if chord_ok and factor.usable(factor.lu):
            cand = -factor.solve(factor.lu, g)
            dec = -0.5 * float(g @ cand)
            if np.isfinite(cand).all() and dec > 0 and dec <= CHORD_RATE * last_decrement:
                d, chord = cand, True
        if d is None:
            if H is None:
                e, g, H = energy_parts(model, x, load, reference)
            d, shift = _direction(H, g, factor, mu)
            mu = 0.0 if shift == mu else shift * 0.1
            if d is None:
                break
            # an indefinite Hessian this close to an equilibrium: a saddle (see _escape_saddles)
            indefinite = factor.negatives > 0 and -0.5 * float(g @ d) <= SADDLE_DECREMENT * e_ref
        # line search (Armijo), with at most a quarter turn of any hinge per iteration
        slope = float(g @ d)
        alpha = 1.0
        dx = np.zeros(3 * model.num_vertices)
        accepted = False
        for _ in range(40 if not chord else 1):
            dx[free] = alpha * d
            y = x + dx.reshape(-1, 3)
            rho = unwrapped_angles(model, y, reference)
            if (
                np.abs(rho - reference).max(initial=0.0) <= 0.5 * np.pi
                and bool(np.all(np.abs(rho) <= turn))
                and _limits(model, rho) <= allowed
            ):
                ey = energy(model, y, load, reference, rho)
                if ey <= e + 1e-4 * alpha * slope:
                    accepted = True
                    break
            alpha *= 0.5
        if chord and not accepted:
            # the kept factor no longer describes the energy here: a Newton step instead
            chord_ok = False
            it -= 1
            continue
        if not accepted:
            # no decrease left to find: the energy is flat to rounding here
            converged = np.abs(d).max(initial=0.0) <= 1e-6 * scale
            break
        factor.chord_steps += chord
        last_decrement = -0.5 * slope if alpha == 1.0 else np.inf
        chord_ok = True
        x = y
        reference = rho
        strict = CHORD_STRICTER if chord and tolerance < STEP_DECREMENT_TOLERANCE else 1.0
        if alpha == 1.0 and -0.5 * slope <= tolerance * e_ref * strict:
            # Newton decrement at rounding level: this full step was the last useful one
            energies.append(ey)
            converged = True
            break
        e, g, H = energy_parts(model, x, load, reference, hessian=False)
        drop = energies[-1] - e
        energies.append(e)
        if drop <= 1e-14 * max(abs(e), 1e-300):
            converged = True
            break
        step = alpha * float(np.abs(d).max(initial=0.0))
        if step <= settings.step_tolerance * scale or float(np.abs(g).max(initial=0.0)) <= settings.gradient_tolerance * force_unit:
            converged = True
            break
    rho = unwrapped_angles(model, x, reference)
    if converged and indefinite and escapes < MAX_SADDLE_ESCAPES:
        return _escape_saddle(model, x, rho, load, settings, scale, factor, tolerance, it, energies, escapes)
    return x, rho, it, energies, converged


def _escape_saddle(
    model: BarHinge, x: NDArray, rho: NDArray, load: Load, settings: Newton, scale: float, factor: Factor,
    tolerance: float, iterations: int, energies: list[float], escapes: int,
) -> tuple[NDArray, NDArray, int, list[float], bool]:
    """Leave a saddle of the energy that Newton converged to, along its negative curvature.

    A symmetric pattern (a hypar) can follow a symmetric path that is only a saddle: Newton
    finds stationary points, and a symmetric state's gradient has no part in the symmetry-
    breaking mode. Where the Hessian at the converged state has negative eigenvalues (its
    inertia, from the factorisation), the state moves ``SADDLE_KICK`` of the sheet size along
    the most negative eigenvector (the sign of lower energy) and is minimised again.
    """
    free = model.free_dofs
    _, g, H = energy_parts(model, x, load, rho)
    try:
        lu = factor.factor(H, 0.0)
    except RuntimeError:
        return x, rho, iterations, energies, True
    factor.lu = lu
    if factor.negatives == 0:
        return x, rho, iterations, energies, True
    if H.shape[0] <= DENSE_EIGEN_DOFS:
        # dense: bit-reproducible (ARPACK's result varies in its last digits from run to run,
        # and a symmetric pattern's path follows the kick's)
        import scipy.linalg

        values, vectors = scipy.linalg.eigh(H.toarray(), subset_by_index=[0, 0])
    else:
        op = spla.LinearOperator(H.shape, matvec=lambda b: factor.solve(lu, np.asarray(b, dtype=float).ravel()))
        v0 = np.random.default_rng(0).standard_normal(H.shape[0])  # not a constant: a symmetric mode is orthogonal to it
        try:
            # shift-invert about 0: 'SA' takes the most negative 1 / lambda, a negative eigenvalue's
            values, vectors = spla.eigsh(H, k=1, sigma=0.0, which="SA", OPinv=op, tol=1e-6, maxiter=300, v0=v0)
        except (spla.ArpackNoConvergence, ValueError, RuntimeError):
            return x, rho, iterations, energies, True
    if not (values < 0).any():
        return x, rho, iterations, energies, True
    v = vectors[:, int(np.argmin(values))]
    dx = np.zeros(3 * model.num_vertices)
    dx[free] = SADDLE_KICK * scale * v / np.abs(v).max()
    trials = [x + sign * dx.reshape(-1, 3) for sign in (1.0, -1.0)]
    angles = [unwrapped_angles(model, y, rho) for y in trials]
    pick = int(np.argmin([energy(model, y, load, r, r) for y, r in zip(trials, angles)]))
    factor.saddle_escapes += 1
    y, r, it, es, converged = _newton(
        model, trials[pick], load, angles[pick], settings, scale, factor, False, tolerance, escapes + 1
    )
    return y, r, iterations + it, energies + es, converged


def _limits(model: BarHinge, rho: NDArray) -> float:
    """How far (radians) hinges stray beyond their limits: creases onto the wrong side of
    flat (against their target's sign), any hinge beyond +-pi (through the other face)."""
    t = model.hinge_target
    wrong = np.where(t != 0, np.maximum(-rho * np.sign(t), 0.0), 0.0)
    over = np.maximum(np.abs(rho) - np.pi, 0.0)
    return float(max(wrong.max(initial=0.0), over.max(initial=0.0)))


def seed(model: BarHinge, rest: NDArray, scale: float) -> NDArray[np.float64]:
    """The flat sheet lifted by the crease signs (V, 3): z by least squares on the linearised angles.

    Finds z (free vertices) with ``d rho / d z . z = rest`` in the least-squares sense
    (every hinge weighted by its stiffness; facets toward 0), by a sparse LU of
    ``G^T W G + eps I``; valleys rise, mountains sink.
    """
    x = np.column_stack([model.crease_pattern.vertices_coords, np.zeros(model.num_vertices)])
    g = fold_angle_gradients(x, model.hinges).reshape(-1, 4, 3)[:, :, 2]  # d rho / d z (H, 4)
    zmap = np.full(model.num_vertices, -1, dtype=np.int64)
    free_v = np.flatnonzero(~model.fixed)
    zmap[free_v] = np.arange(len(free_v))
    cols = zmap[model.hinges]
    keep = cols >= 0
    rows = np.broadcast_to(np.arange(len(model.hinges))[:, None], cols.shape)
    G = sp.csr_matrix((g[keep], (rows[keep], cols[keep])), shape=(len(model.hinges), len(free_v)))
    w = model.hinge_stiffness
    A = (G.T @ sp.diags(w) @ G).tocsc()
    A = A + sp.identity(A.shape[0], format="csc") * (1e-9 * float(np.abs(A.diagonal()).mean() or 1.0))
    z = spla.splu(A, permc_spec="COLAMD").solve(G.T @ (w * rest))
    x[free_v, 2] = z
    return x


def solve_steps(
    model: BarHinge,
    marks: NDArray,
    steps: int,
    progress: Callable[[float], None] | None = None,
    settings: Newton | None = None,
    stats: dict | None = None,
) -> tuple[list[NDArray], list[NDArray], list[StepRecord]]:
    """Load-step the model to the percents of ``marks`` (ascending, last = the end).

    Returns positions (V, 3) and hinge angles (H,) at each mark, and a record of
    every load step.
    """
    settings = settings or Newton()
    factor = Factor()
    cp = model.crease_pattern
    scale = float(np.ptp(cp.vertices_coords, axis=0).max())
    target = model.hinge_target
    creases = np.flatnonzero((model.hinge_kind == CREASE) & (np.abs(target) > 1e-12))
    end = float(marks[-1])
    loads = np.union1d(np.linspace(0.0, end, steps + 1)[1:], marks)
    x = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
    reference = np.zeros(len(model.hinges))
    ratio = 1.0  # load fraction / percent reached, from the last step
    # (fraction reached, x) of the last two steps, from the flat sheet (near flat, the fold is nearly
    # linear in percent: the seeded state's successor starts on the line through both)
    history: list[tuple[float, NDArray]] = [(0.0, x.copy())]
    loads_seen: list[tuple[float, float]] = []  # (fraction reached, load) of the last two steps
    out_x, out_rho, records = [], [], []
    first = True
    pending = [float(q) for q in loads]
    refinements = 0
    while pending:
        p = pending.pop(0)
        goal = p / 100.0
        before = (x, reference)
        lam0 = _predicted_load(loads_seen, goal, ratio)
        if first:
            x = seed(model, target * goal, scale)
            reference = unwrapped_angles(model, x, np.zeros(len(model.hinges)))
        else:
            x, reference = _predicted_start(model, history, goal, x, reference)
        predicted = not first and x is not before[0]
        exact = bool(np.any(np.isclose(p, marks, rtol=0, atol=1e-12)))
        tolerance = PERCENT_TOLERANCE if exact else STEP_PERCENT_TOLERANCE
        x, reference, lam, reached, iterations, energies, passed = _load_for_percent(
            model, x, reference, goal, lam0, creases, settings, scale, tolerance, factor,
        )
        last = records[-1].percent if records else 0.0
        if predicted and reached - goal > max(PREDICTOR_JUMP * (goal - last / 100), 0.05):
            # from the extrapolated start the fold jumped far past the goal (over a barrier the path
            # had not reached: a bistable twist): this step again from the last state
            x, reference, lam, reached, it, more, passed = _load_for_percent(
                model, *before, goal, lam0, creases, settings, scale, tolerance, factor,
            )
            iterations, energies = iterations + it, energies + more
        retry = refinements < MAX_REFINEMENTS and p - last > 0.5 and lam < MAX_LOAD and not first
        if exact and abs(reached - goal) > 1e-6 and retry:
            # the path turns too sharply for this step: go back and take it in two halves
            refinements += 1
            x, reference = before
            pending[:0] = [0.5 * (last + p), p]
            continue
        if exact and abs(reached - goal) > 1e-6 and lam < MAX_LOAD and passed is not None and reached < goal:
            raise InputError(
                f"the compliant model cannot stop at {p:.4g}%: under a load of {100 * lam:.4g}% of the targets "
                f"the fold snaps through, the crease furthest along jumps from {100 * reached:.4g}% to "
                f"{100 * passed:.4g}% (a bistable pattern); ask for a percent outside that jump"
            )
        if exact and abs(reached - goal) > 1e-6 and lam < MAX_LOAD:
            raise InputError(
                f"the compliant model's load search stopped at {100 * reached:.6g}% of the {p:.4g}% asked "
                f"(load {100 * lam:.4g}% of the targets): the crease furthest along does not follow the load "
                "smoothly here; try more --steps or the rigid model"
            )
        if exact and abs(reached - goal) > 1e-6:
            raise InputError(
                f"the compliant model folds this pattern only to {100 * reached:.4g}% of the {p:.4g}% asked, "
                f"with every crease loaded to {100 * lam:.4g}% of its target: its facets would have to bend "
                f"or stretch more than the creases can make them (facet bending {_facet_ratio(model):.3g} times "
                "as stiff as a crease; crossing straight lines, an eggbox, cannot fold from flat at all); try "
                "softer facets (--facet-stiffness, Stiffness(facet=...)), the rigid model or a folded start"
            )
        ratio = lam / max(reached, 1e-300)
        loads_seen = loads_seen[-1:] + [(reached, lam)]
        history = history[-1:] + [(reached, x.copy())]
        wrong = creases[reference[creases] * np.sign(target[creases]) < -FLIP_TOLERANCE]
        records.append(
            StepRecord(float(100 * reached), energies[-1][-1], iterations, energies,
                       model.hinge_edges[wrong].tolist(), float(lam))
        )
        first = False
        if progress is not None:
            progress(float(p))
        if exact:
            out_x.append(x.copy())
            out_rho.append(reference.copy())
    if stats is not None:
        stats["factorizations"] = stats.get("factorizations", 0) + factor.factorizations
        stats["factorization"] = factor.backend
        stats["chord_steps"] = stats.get("chord_steps", 0) + factor.chord_steps
        stats["saddle_escapes"] = stats.get("saddle_escapes", 0) + factor.saddle_escapes
    return out_x, out_rho, records


def _facet_ratio(model: BarHinge) -> float:
    """Facet (diagonal) bending stiffness over crease stiffness, per unit length (median of each)."""
    length = model.bar_length[model.hinge_edges]
    per = model.hinge_stiffness / length
    crease, facet = per[model.hinge_kind == CREASE], per[model.hinge_kind != CREASE]
    return float(np.median(facet) / np.median(crease)) if len(crease) and len(facet) else 1.0


def _predicted_load(seen: list[tuple[float, float]], goal: float, ratio: float) -> float:
    """The load expected to bring the crease furthest along to ``goal``: linear through the
    last two steps' (reached, load), else proportional."""
    if len(seen) == 2 and abs(seen[1][0] - seen[0][0]) > 1e-12:
        (r0, l0), (r1, l1) = seen
        lam = l1 + (goal - r1) * (l1 - l0) / (r1 - r0)
        if lam > 0:
            return lam
    return ratio * goal


def _predicted_start(
    model: BarHinge, history: list[tuple[float, NDArray]], goal: float, x: NDArray, reference: NDArray,
) -> tuple[NDArray, NDArray]:
    """The start of the next load step: the path extrapolated linearly (in percent) through the
    last two states, else the last state.

    Linear, not through three states: the intermediate steps are solved loosely
    (``STEP_DECREMENT_TOLERANCE``) at uneven percents, and a quadratic's weights (about 3)
    amplify their noise into membrane strain. Its starts were nearer in energy but had
    hundreds of negative Hessian eigenvalues (compressed bars): 70 x 70 Miura, 197
    factorisations to 90% where the line takes 115 (40 x 40: 102 and 104). An extrapolation
    that turns a hinge more than ``PREDICTOR_TURN`` from the last state (or through its other
    face) is not used: the path bends too sharply there.
    """
    if len(history) < 2 or abs(history[1][0] - history[0][0]) <= 1e-9:
        return x, reference
    guess = _extrapolate(history, goal)
    turned = unwrapped_angles(model, guess, reference)
    if np.all(np.abs(turned - reference) <= PREDICTOR_TURN) and np.all(
        np.abs(turned) <= np.maximum(np.abs(reference), np.pi)
    ):
        return guess, turned
    return x, reference


def _extrapolate(points: list[tuple[float, NDArray]], p: float) -> NDArray[np.float64]:
    """Two states (fraction, x) extrapolated linearly to fraction ``p``."""
    (p0, x0), (p1, x1) = points
    return x1 + (p - p1) / (p1 - p0) * (x1 - x0)


def _load_for_percent(
    model: BarHinge, x: NDArray, reference: NDArray, goal: float, lam: float,
    creases: NDArray, settings: Newton, scale: float, tolerance: float = PERCENT_TOLERANCE, factor: Factor | None = None,
) -> tuple[NDArray, NDArray, float, float, int, list[list[float]], float | None]:
    """The equilibrium whose crease furthest along sits at ``goal`` (a fraction of its target).

    Secant iteration on the load fraction ``lam`` (every crease springs toward ``lam``
    times its target), from the guess ``lam``; each evaluation is a Newton solve warm
    started from the last. Returns x, angles, the load, the fraction reached,
    Newton iterations, the energies of each solve, and where the fold went at the
    smallest load found to pass the goal when the goal is not met (None when none passed
    it: a jump over the goal, a snap-through, between the two loads). The load is capped at
    ``MAX_LOAD``; a goal beyond reach stops there, with the fraction it reached.

    The search keeps the goal bracketed between a load that falls short and one that
    passes it (bisecting when the secant leaves the bracket); every trial starts from
    the state of the largest load that fell short, and only converged solves move the
    bracket, so a snap-through past the goal is found as a bracket that closes.
    """
    target = model.hinge_target
    iterations, energies = 0, []
    history: list[tuple[float, float]] = []
    low, high = 0.0, np.inf  # loads known to fall short of the goal / to pass it
    passed = None
    below = start = (x, reference)  # a trial starts from the state of the largest load that fell short
    for update in range(MAX_LOAD_UPDATES):
        lam = float(np.clip(lam, 1e-6, MAX_LOAD))
        rest = np.clip(target * lam, -np.pi, np.pi)
        x, reference, it, es, converged = _newton(
            model, start[0], Load(rest, settings.guard), start[1], settings, scale, factor, update > 0,
            STEP_DECREMENT_TOLERANCE if tolerance >= 1.0 else DECREMENT_TOLERANCE,
        )
        iterations += it
        energies.append(es)
        reached = float((reference[creases] / target[creases]).max())
        miss = goal - reached
        if abs(miss) <= tolerance or (lam >= MAX_LOAD and miss > 0) or tolerance >= 1.0:
            break
        if not converged:
            start = (x, reference)  # go on at the same load from where the solve stopped
            continue
        history.append((lam, reached))
        if miss > 0 and lam > low:
            low, below = lam, (x, reference)
        elif miss < 0 and lam < high:
            high, passed, above = lam, reached, (x, reference)
        if len(history) >= 2 and history[-1][0] != history[-2][0]:
            (l0, r0), (l1, r1) = history[-2], history[-1]
            slope = (r1 - r0) / (l1 - l0)
        else:
            slope = 1.0
        if not slope > 1e-3:
            slope = 1.0
        step = lam + miss / slope
        if not low < step < high:
            # the secant leaves the bracket (a path that turns back in load): bisect it
            step = 0.5 * (low + high) if np.isfinite(high) else max(2.0 * lam, lam + 0.1)
        if np.isfinite(high) and high - low <= 1e-6 * high:
            break  # the crease furthest along jumps over the goal between these loads
        # the next trial starts from the state of the largest load that fell short, or from this
        # one where it converged close to the goal (no jump: the secant's next load is a small change)
        lam, start = step, ((x, reference) if abs(miss) <= NEAR_GOAL else below)
    if abs(goal - reached) <= max(tolerance, SEARCH_RESOLUTION) or not np.isfinite(high) or tolerance >= 1.0:
        return x, reference, lam, reached, iterations, energies, None
    # a snap-through past the goal: hold the creases at the goal (a cap) under the load that
    # snaps, the cap's rest corrected until the crease furthest along sits on the goal
    held = min(HOLD_LOAD * high, MAX_LOAD)
    cap, rest = goal, np.clip(target * held, -np.pi, np.pi)
    x, reference = below
    tried: list[tuple[float, float]] = []  # (cap, reached): the cap's correction is a secant
    for _ in range(HOLD_UPDATES):
        x, reference, it, es, converged = _newton(
            model, x, Load(rest, settings.guard, cap), reference, settings, scale, factor, False,
        )
        iterations += it
        energies.append(es)
        reached = float((reference[creases] / target[creases]).max())
        if abs(goal - reached) <= tolerance and converged:
            return x, reference, held, reached, iterations, energies, None
        if converged:
            tried.append((cap, reached))
            slope = 1.0
            if len(tried) >= 2 and tried[-1][0] != tried[-2][0]:
                slope = (tried[-1][1] - tried[-2][1]) / (tried[-1][0] - tried[-2][0])
            cap -= (reached - goal) / (slope if 0.05 < slope < 20.0 else 1.0)
    if converged and abs(goal - reached) <= 1e-6:
        return x, reference, held, reached, iterations, energies, None
    x, reference = below  # report the state before the jump (or the one after, when nearer)
    reached = float((reference[creases] / target[creases]).max())
    if abs(passed - goal) < abs(reached - goal):
        (x, reference), reached, low = above, passed, high
    return x, reference, low, reached, iterations, energies, passed

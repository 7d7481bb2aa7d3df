"""Collision checks of thick panels over a folding motion (manifold3d).

For every sampled state each ply is placed by its panel's rigid transform and
tested against the others in three phases:

1. broad: axis-aligned bounding boxes, sort-and-sweep along x (vectorised);
2. separating axes: for two convex plies (the usual case) an exact, vectorised
   test over the face normals of both and the cross products of their edge
   directions; a pair with an axis on which the two overlap by at most
   :data:`CONTACT_GAP` (relative to the scene) does not interpenetrate;
3. narrow: the volume of the intersection of the two Manifold meshes (built
   from the plies' own vertices, no B-rep tessellation).

Contact is not collision: adjacent panels touch along their shared hinge, and
volume-trimmed panels touch on the bisecting plane at the end of their fold
range. A pair *collides* when its intersection volume exceeds
:data:`CONTACT_VOLUME` times the smaller of the two ply volumes. Plies of one
panel are never tested against each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError
from fabkit.model import FoldedState, Motion
from thick_panels.plies import PanelSet, ply_transforms

CONTACT_VOLUME = 1e-6
"""Intersection volume, relative to the smaller ply's volume, below which two plies only touch."""
CONTACT_GAP = 1e-9
"""Overlap along a separating axis, relative to the scene's size, that counts as touching."""
SAT_BATCH = 4096
"""Pairs per vectorised separating-axis batch (bounds memory)."""


@dataclass(frozen=True)
class CollidingPair:
    """Two plies that interpenetrate: indices into ``PanelSet.plies``, labels, volume (mm^3)."""

    plies: tuple[int, int]
    labels: tuple[str, str]
    volume: float

    def to_dict(self) -> dict[str, Any]:
        return {"plies": list(self.labels), "penetration_volume_mm3": self.volume}


@dataclass(frozen=True)
class CollisionReport:
    """Result of a collision check over sampled states.

    Attributes:
        percents: (S,) percents of the states checked, in order.
        first_percent: percent of the first colliding state, or None.
        first_state: its index in the motion, or None.
        pairs: the colliding pairs at that state.
        candidate_pairs: pairs that reached the narrow phase, over all states.
        threshold: :data:`CONTACT_VOLUME` used.
        narrow_per_state, colliding_per_state: (S,) pairs tested in the narrow
            phase and pairs found colliding at each state checked (the rest of
            the narrow pairs only touch).
    """

    percents: NDArray[np.float64]
    first_percent: float | None
    first_state: int | None
    pairs: tuple[CollidingPair, ...] = ()
    candidate_pairs: int = 0
    threshold: float = CONTACT_VOLUME
    last_free_percent: float | None = None
    narrow_per_state: NDArray[np.int64] | None = None
    colliding_per_state: NDArray[np.int64] | None = None

    @property
    def ok(self) -> bool:
        """True when no sampled state collides."""
        return self.first_state is None

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "states_checked": len(self.percents),
            "percent_range": [float(self.percents[0]), float(self.percents[-1])] if len(self.percents) else [],
            "first_collision_percent": self.first_percent,
            "first_collision_state": self.first_state,
            "last_free_percent": self.last_free_percent,
            "pairs": [p.to_dict() for p in self.pairs],
            "narrow_phase_pairs": self.candidate_pairs,
            "contact_volume_fraction": self.threshold,
        }


# ------------------------------------------------------------ ply geometry
@dataclass(frozen=True, eq=False)
class _Convex:
    """Padded local geometry of convex plies for separating-axis tests."""

    points: NDArray[np.float64]  # (Q, V, 3)
    normals: NDArray[np.float64]  # (Q, F, 3)
    directions: NDArray[np.float64]  # (Q, D, 3)
    convex: NDArray[np.bool_]  # (Q,)


def _unique_directions(vectors: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.float64]:
    """Unit directions (D, 3) of vectors (n, 3), up to sign, duplicates removed."""
    n = np.linalg.norm(vectors, axis=1)
    v = vectors[n > 0] / n[n > 0, None]
    # canonical sign: first non-negligible component positive
    first = np.argmax(np.abs(v) > 1e-6, axis=1)
    v = v * np.sign(v[np.arange(len(v)), first])[:, None]
    out: list[NDArray] = []
    for d in v:
        if not any(np.linalg.norm(d - o) < tol for o in out):
            out.append(d)
    return np.asarray(out)


def _pad(arrays: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Stack ragged (n_i, 3) arrays into (Q, max n, 3), padding with each array's first row."""
    k = max(len(a) for a in arrays)
    out = np.empty((len(arrays), k, 3))
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
        out[i, len(a) :] = a[0]
    return out


def _convex_geometry(panel_set: PanelSet) -> _Convex:
    points, normals, directions, convex = [], [], [], []
    for ply in panel_set.plies:
        v, tris = ply.mesh
        points.append(v)
        is_convex = ply.convex
        convex.append(is_convex)
        face_n, dirs = [], []
        for pv, faces in ply.pieces:
            for f in faces:
                loop = pv[f]
                nrm = np.cross(loop, np.roll(loop, -1, axis=0)).sum(axis=0)
                face_n.append(nrm / np.linalg.norm(nrm))
                dirs.append(np.roll(loop, -1, axis=0) - loop)
        normals.append(_unique_directions(np.asarray(face_n)))
        directions.append(_unique_directions(np.vstack(dirs)))
    return _Convex(_pad(points), _pad(normals), _pad(directions), np.asarray(convex))


def _manifold(vertices: NDArray[np.float64], faces: list[list[int]]) -> Any:
    import manifold3d as m3

    tris = np.asarray([(f[0], f[i], f[i + 1]) for f in faces for i in range(1, len(f) - 1)], dtype=np.uint32)
    return m3.Manifold(m3.Mesh64(vert_properties=np.ascontiguousarray(vertices, dtype=np.float64), tri_verts=tris))


def ply_manifolds(panel_set: PanelSet) -> list[Any]:
    """Every ply as a ``manifold3d.Manifold`` in the flat frame (pieces united)."""
    import manifold3d as m3

    out = []
    for ply in panel_set.plies:
        pieces = [_manifold(v, f) for v, f in ply.pieces]
        out.append(pieces[0] if len(pieces) == 1 else m3.Manifold.batch_boolean(pieces, m3.OpType.Add))
    return out


# ----------------------------------------------------------------- phases
def box_pairs(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.int64]:
    """Pairs (P, 2), i < j, of overlapping boxes ``[lo_i, hi_i]`` (Q, 3), by sort-and-sweep on x."""
    order = np.argsort(lo[:, 0], kind="stable")
    slo, shi = lo[order], hi[order]
    # for each box (in x order) the later boxes whose x-start lies within its x-range
    end = np.searchsorted(slo[:, 0], shi[:, 0], side="right")
    start = np.arange(len(order)) + 1
    count = np.maximum(end - start, 0)
    a = np.repeat(np.arange(len(order)), count)
    offsets = np.cumsum(count) - count
    b = np.arange(count.sum()) - np.repeat(offsets, count) + np.repeat(start, count)
    overlap = ((slo[a, 1:] <= shi[b, 1:]) & (slo[b, 1:] <= shi[a, 1:])).all(axis=1)
    pairs = np.column_stack([order[a[overlap]], order[b[overlap]]])
    return np.sort(pairs, axis=1)


def separated(points_a: NDArray, normals_a: NDArray, dirs_a: NDArray,
              points_b: NDArray, normals_b: NDArray, dirs_b: NDArray, gap: float) -> NDArray[np.bool_]:
    """Separating-axis test (P,) for batches of placed convex polyhedra.

    Args:
        points_*: (P, V, 3) vertices; normals_*: (P, F, 3) face normals;
        dirs_*: (P, D, 3) edge directions, all in world coordinates.
        gap: largest overlap along an axis that still counts as touching, mm.

    Returns:
        True where some candidate axis shows the two do not interpenetrate.
    """
    faces = np.concatenate([normals_a, normals_b], axis=1)  # (P, F, 3): most pairs part on a face normal
    out = _separated_on(points_a, points_b, faces, gap)
    rest = np.flatnonzero(~out)
    if len(rest):
        da, db = dirs_a[rest], dirs_b[rest]
        cross = np.cross(da[:, :, None, :], db[:, None, :, :]).reshape(len(rest), -1, 3)
        norm = np.linalg.norm(cross, axis=2)
        usable = norm > 1e-9
        cross = np.where(usable[..., None], cross / np.where(usable, norm, 1.0)[..., None], 0.0)
        out[rest] = _separated_on(points_a[rest], points_b[rest], cross, gap, usable)
    return out


def _separated_on(points_a: NDArray, points_b: NDArray, axes: NDArray, gap: float,
                  valid: NDArray | None = None) -> NDArray[np.bool_]:
    """Whether some axis (P, A, 3) (``valid`` (P, A), default all) separates each pair to within ``gap``."""
    pa = np.einsum("pvk,pak->pav", points_a, axes)
    pb = np.einsum("pvk,pak->pav", points_b, axes)
    overlap = np.minimum(pa.max(axis=2), pb.max(axis=2)) - np.maximum(pa.min(axis=2), pb.min(axis=2))
    apart = overlap <= gap
    return (apart if valid is None else apart & valid).any(axis=1)


class _Scene:
    """Cached per-ply geometry of a panel set, for checking many states."""

    def __init__(self, panel_set: PanelSet) -> None:
        self.panel_set = panel_set
        self.geometry = _convex_geometry(panel_set)
        self.volumes = panel_set.volumes()
        self.panel_of = panel_set.ply_panels
        self.labels = [p.label for p in panel_set.plies]
        self._manifolds: list[Any] | None = None
        self.candidates = 0

    @property
    def manifolds(self) -> list[Any]:
        if self._manifolds is None:
            self._manifolds = ply_manifolds(self.panel_set)
        return self._manifolds

    def collisions(self, state: FoldedState, threshold: float) -> list[CollidingPair]:
        """Colliding pairs of plies in one state."""
        rot, trans = ply_transforms(self.panel_set, state)
        g = self.geometry
        pts = np.einsum("qij,qvj->qvi", rot, g.points) + trans[:, None]
        lo, hi = pts.min(axis=1), pts.max(axis=1)
        scale = float((hi.max(axis=0) - lo.min(axis=0)).max())
        gap = CONTACT_GAP * max(scale, 1.0)
        pairs = box_pairs(lo - gap, hi + gap)
        pairs = pairs[self.panel_of[pairs[:, 0]] != self.panel_of[pairs[:, 1]]]
        both_convex = g.convex[pairs].all(axis=1)
        keep = ~both_convex
        conv = np.flatnonzero(both_convex)
        nrm = np.einsum("qij,qfj->qfi", rot, g.normals)
        drs = np.einsum("qij,qdj->qdi", rot, g.directions)
        for s in range(0, len(conv), SAT_BATCH):
            idx = conv[s : s + SAT_BATCH]
            a, b = pairs[idx, 0], pairs[idx, 1]
            keep[idx] = ~separated(pts[a], nrm[a], drs[a], pts[b], nrm[b], drs[b], gap)
        narrow = pairs[keep]
        self.candidates += len(narrow)
        out = []
        if len(narrow):
            out = self._narrow(narrow, rot, trans, threshold)
        return out

    def _narrow(self, pairs: NDArray[np.int64], rot: NDArray, trans: NDArray, threshold: float) -> list[CollidingPair]:
        placed: dict[int, Any] = {}

        def at(i: int) -> Any:
            if i not in placed:
                m = np.column_stack([rot[i], trans[i]])
                placed[i] = self.manifolds[i].transform(m)
            return placed[i]

        out = []
        for i, j in pairs.tolist():
            volume = (at(i) ^ at(j)).volume()
            if volume > threshold * min(self.volumes[i], self.volumes[j]):
                out.append(CollidingPair((i, j), (self.labels[i], self.labels[j]), float(volume)))
        return out


def sample_states(motion: Motion, samples: int) -> NDArray[np.int64]:
    """Indices of about ``samples`` states spread over the motion, always with the last one."""
    if samples < 1:
        raise InputError(f"samples must be >= 1, got {samples}")
    n = len(motion)
    if n == 0:
        raise InputError("the motion has no states")
    idx = np.unique(np.rint(np.linspace(0, n - 1, min(samples, n))).astype(np.int64))
    return np.union1d(idx, [n - 1])


def _percent(motion: Motion, i: int) -> float:
    p = float(motion.percents[i])
    return p if np.isfinite(p) else float(i)


def check_collisions(
    panel_set: PanelSet,
    motion: Motion | FoldedState,
    samples: int = 50,
    *,
    threshold: float = CONTACT_VOLUME,
    progress: Callable[[int, int], None] | None = None,
    every_state: bool = False,
) -> CollisionReport:
    """Check the plies for interpenetration over a motion (or one state).

    Args:
        panel_set: the thick panels.
        motion: the motion (its states up to the requested percent) or a state.
        samples: states checked, spread evenly over the motion (the last
            one always included).
        threshold: contact volume fraction (see :data:`CONTACT_VOLUME`).
        progress: called with (states done, states total).
        every_state: go on past the first colliding state (the report's
            ``pairs`` are still those of the first), e.g. to time them all.

    Returns:
        The report; checking stops at the first colliding state unless ``every_state``.
    """
    if isinstance(motion, FoldedState):
        motion = Motion.from_states([motion])
    scene = _Scene(panel_set)
    idx = sample_states(motion, samples)
    checked: list[float] = []
    narrow: list[int] = []
    colliding: list[int] = []
    last_free = None
    first: tuple[float, int, tuple[CollidingPair, ...]] | None = None
    for n, i in enumerate(idx):
        checked.append(_percent(motion, int(i)))
        before = scene.candidates
        hits = scene.collisions(motion.state(int(i)), threshold)
        narrow.append(scene.candidates - before)
        colliding.append(len(hits))
        if progress is not None:
            progress(n + 1, len(idx))
        if hits and first is None:
            first = (checked[-1], int(i), tuple(hits))
            if not every_state:
                break
        if first is None:
            last_free = checked[-1]
    per_state = (np.array(narrow, dtype=np.int64), np.array(colliding, dtype=np.int64))
    if first is None:
        return CollisionReport(np.array(checked), None, None, (), scene.candidates, threshold, last_free, *per_state)
    return CollisionReport(np.array(checked), first[0], first[1], first[2], scene.candidates, threshold, last_free,
                           *per_state)


@dataclass(frozen=True)
class UntilCollision:
    """The largest collision-free percent found and how it was bracketed.

    ``percent`` is the largest percent known free; ``colliding`` the smallest
    known to collide (None if the whole motion is free); ``report`` is the
    collision report at ``colliding`` (or of the whole check).
    """

    percent: float
    colliding: float | None
    report: CollisionReport

    def to_dict(self) -> dict[str, Any]:
        return {"collision_free_up_to_percent": self.percent, "first_colliding_percent": self.colliding,
                "collision": self.report.to_dict()}


def until_collision(
    panel_set: PanelSet,
    motion: Motion,
    *,
    fold_at: Callable[[float], FoldedState] | None = None,
    samples: int = 50,
    tolerance: float = 0.05,
    threshold: float = CONTACT_VOLUME,
) -> UntilCollision:
    """The largest collision-free percent of a motion.

    The sampled states are checked in order; once one collides the percent is
    bracketed between it and the previous free state, and, with ``fold_at``
    (percent -> FoldedState, e.g. the rigid solver), narrowed by bisection to
    ``tolerance`` percent. Without ``fold_at`` the bracket is refined over all
    the motion's states between the two samples.
    """
    scene = _Scene(panel_set)
    idx = sample_states(motion, samples)
    lo_i, hi_i, hits, checked = -1, None, [], []
    for i in idx.tolist():
        checked.append(_percent(motion, i))
        found = scene.collisions(motion.state(i), threshold)
        if found:
            hi_i, hits = i, found
            break
        lo_i = i
    if hi_i is None:
        report = CollisionReport(np.array(checked), None, None, (), scene.candidates, threshold, checked[-1])
        return UntilCollision(checked[-1], None, report)
    first_state = hi_i
    while hi_i - lo_i > 1:  # refine over the motion's own states inside the bracket
        mid = (lo_i + hi_i) // 2
        found = scene.collisions(motion.state(mid), threshold)
        if found:
            hi_i, hits = mid, found
        else:
            lo_i = mid
    lo = _percent(motion, lo_i) if lo_i >= 0 else 0.0
    hi = _percent(motion, hi_i)
    if fold_at is not None:
        while hi - lo > tolerance:
            mid = 0.5 * (lo + hi)
            found = scene.collisions(fold_at(mid), threshold)
            if found:
                hi, hits = mid, found
            else:
                lo = mid
    report = CollisionReport(np.array(checked), hi, first_state, tuple(hits), scene.candidates, threshold, lo)
    return UntilCollision(lo, hi, report)


def intersection_volume(panel_set: PanelSet, state: FoldedState, a: int, b: int) -> float:
    """Volume (mm^3) of the intersection of plies ``a`` and ``b`` placed in ``state``."""
    rot, trans = ply_transforms(panel_set, state)
    m = ply_manifolds(panel_set)
    pa = m[a].transform(np.column_stack([rot[a], trans[a]]))
    pb = m[b].transform(np.column_stack([rot[b], trans[b]]))
    return float((pa ^ pb).volume())

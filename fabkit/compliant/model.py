"""The bar-and-hinge model of one sheet: bars, hinges, energy, gradient, sparse Hessian.

Bars on every edge of the triangulated sheet (facet diagonals included), hinges on
every interior edge of it: creases (``M V U``) spring toward their target times the
load fraction, everything else (facet diagonals, ``F``/``J`` edges) toward flat.
The Hessian is assembled from index arrays into a fixed CSC pattern: the scatter of
the element blocks into the pattern is computed once (:class:`BarHinge`), each
Newton iteration only sums the block values on or above the diagonal into it
(``np.bincount``) and mirrors them. Element arrays are component-major, elements last
(``(3, B)``, ``(12, 12, H)``), as in :mod:`fabkit.compliant.dihedral`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fabkit.compliant.dihedral import fold_angles, gradients, hessians, hinge_parts
from fabkit.compliant.materials import Stiffness
from fabkit.errors import InvalidPattern
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern

CREASE, FACET = 0, 1

THROUGH = np.pi + 1e-4
"""Radians: the guard's spring holds a hinge from turning further than this (a face a
little through its neighbour, so that a crease whose target is +-pi reaches it freely)."""


@dataclass(frozen=True, eq=False)
class BarHinge:
    """Bar-and-hinge discretisation of a single sheet.

    Attributes:
        crease_pattern: the sheet (original indices); ``triangulated`` its triangulation.
        bars: (B, 2) vertex pairs = edges of the triangulation; bar b < E is edge b.
        bar_length: (B,) flat lengths L0.
        bar_stiffness: (B,) axial stiffness E t a / L0^2, N/mm.
        hinges: (H, 4) vertices (i, j, k, l) of each hinge (axis j -> k).
        hinge_edges: (H,) triangulation edge of each hinge.
        hinge_kind: (H,) CREASE or FACET.
        hinge_target: (H,) target angle at full load, radians (0 for facets).
        hinge_stiffness: (H,) K = k L0, N mm/rad.
        face_of_triangle: (T,) original face of each triangle.
        fixed: (V,) bool, vertices held at their flat place (the base face).
    """

    crease_pattern: CreasePattern
    triangulated: CreasePattern
    bars: NDArray[np.int64]
    bar_length: NDArray[np.float64]
    bar_stiffness: NDArray[np.float64]
    hinges: NDArray[np.int64]
    hinge_edges: NDArray[np.int64]
    hinge_kind: NDArray[np.int64]
    hinge_target: NDArray[np.float64]
    hinge_stiffness: NDArray[np.float64]
    face_of_triangle: NDArray[np.int64]
    fixed: NDArray[np.bool_]

    @property
    def num_vertices(self) -> int:
        return self.crease_pattern.num_vertices

    @cached_property
    def free_dofs(self) -> NDArray[np.int64]:
        """Indices (n,) of the free coordinates in the flattened (3V,) vector."""
        return np.flatnonzero(np.repeat(~self.fixed, 3))

    @cached_property
    def _pattern(self) -> tuple[sp.csc_matrix, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """The free-dof CSC pattern (n, n) and how element blocks are summed into it.

        Returns the pattern, ``bar_take`` and ``hinge_take`` (the entries of the raveled
        component-major bar (6, 6, B) and hinge (12, 12, H) blocks on or above the
        diagonal, between free dofs), ``inverse`` (the upper pattern entry each taken
        entry adds to) and ``mirror`` (the upper entry of every entry of the full pattern).
        """
        dof_map = np.full(3 * self.num_vertices, -1, dtype=np.int64)
        dof_map[self.free_dofs] = np.arange(len(self.free_dofs))
        n = len(self.free_dofs)
        takes, keys = [], []
        for nodes in (self.bars, self.hinges):
            d = dof_map[block_dofs(nodes)]  # (m, count)
            r, c = d[:, None, :], d[None, :, :]
            keep = ((r >= 0) & (c >= 0) & (r <= c)).reshape(-1)
            take = np.flatnonzero(keep)
            rr = np.broadcast_to(r, (d.shape[0],) + d.shape).reshape(-1)[take]
            cc = np.broadcast_to(c, (d.shape[0],) + d.shape).reshape(-1)[take]
            takes.append(take)
            keys.append(cc * n + rr)  # an upper entry (row <= column), column-major
        key = np.concatenate(keys)
        upper, inverse = np.unique(key, return_inverse=True)
        ur, uc = upper % n, upper // n
        lower = ur != uc
        rows = np.concatenate([ur, uc[lower]])
        cols = np.concatenate([uc, ur[lower]])
        source = np.concatenate([np.arange(len(upper)), np.flatnonzero(lower)])
        order = np.lexsort((rows, cols))  # CSC order: by column, then row
        counts = np.bincount(cols, minlength=n)
        pattern = sp.csc_matrix(
            (np.zeros(len(rows)), rows[order], np.r_[0, np.cumsum(counts)]), shape=(n, n)
        )
        return pattern, takes[0], takes[1], inverse, source[order]

    @cached_property
    def _gradient_dofs(self) -> NDArray[np.int64]:
        """Flattened dofs of the component-major bar (6, B) and hinge (12, H) gradient entries, raveled."""
        return np.concatenate([block_dofs(self.bars).reshape(-1), block_dofs(self.hinges).reshape(-1)])

    def gradient_vector(self, bar_forces: NDArray, hinge_forces: NDArray) -> NDArray[np.float64]:
        """The (3V,) gradient from element gradients, component-major (6, B) and (12, H)."""
        values = np.concatenate([bar_forces.reshape(-1), hinge_forces.reshape(-1)])
        return np.bincount(self._gradient_dofs, weights=values, minlength=3 * self.num_vertices)

    def hessian_matrix(self, bar_blocks: NDArray, hinge_blocks: NDArray) -> sp.csc_matrix:
        """The free-dof Hessian (n, n) CSC from component-major element blocks (6, 6, B) and (12, 12, H)."""
        pattern, bar_take, hinge_take, inverse, mirror = self._pattern
        values = np.concatenate([bar_blocks.reshape(-1)[bar_take], hinge_blocks.reshape(-1)[hinge_take]])
        upper = np.bincount(inverse, weights=values, minlength=len(mirror))
        out = pattern.copy()
        out.data = upper[mirror]
        return out


def block_dofs(nodes: NDArray) -> NDArray[np.int64]:
    """Flattened dofs (3 k, m) of the k nodes of each of m elements (m, k), component-major."""
    return (3 * nodes.T[:, None, :] + np.arange(3)[None, :, None]).reshape(-1, len(nodes))


def bar_hinge(cp: CreasePattern, stiffness: Stiffness, fixed_face: int, rigid_facets: bool = False) -> BarHinge:
    """The bar-and-hinge model of one connected sheet ``cp``.

    ``fixed_face``'s vertices keep their flat place (removing the rigid-body
    motions). Original ``F``/``J`` edges bend with the facet stiffness when
    ``rigid_facets``, else with the crease stiffness toward flat.
    """
    tri = cp.triangulated()
    bars = tri.edges_vertices
    length = tri.edges_length
    area = tri.faces_area
    share = np.zeros(tri.num_edges)
    np.add.at(share, tri.faces_edges.reshape(-1), np.repeat(area / 3.0, 3))
    bar_k = stiffness.membrane * share / length**2
    ef = tri.edges_faces
    interior = (ef >= 0).all(axis=1) & ~np.isin(tri.edges_assignment, ["B", "C"])
    e_ids = np.flatnonzero(interior)
    j, k = bars[e_ids, 0], bars[e_ids, 1]
    tv = tri.faces_vertices
    i = _third_vertex(tv[ef[e_ids, 0]], j, k)
    l = _third_vertex(tv[ef[e_ids, 1]], j, k)
    hinges = np.column_stack([i, j, k, l])
    assign = tri.edges_assignment[e_ids]
    kind = np.where(np.isin(assign, list(CREASE_ASSIGNMENTS)), CREASE, FACET)
    target = np.where(kind == CREASE, tri.edges_foldAngle[e_ids], 0.0)
    original_flat = (kind == FACET) & (e_ids < cp.num_edges)
    per_length = np.where(kind == CREASE, stiffness.crease, stiffness.facet)
    if not rigid_facets:
        per_length = np.where(original_flat, stiffness.crease, per_length)
    sizes = cp.faces_sizes
    face_of_triangle = np.repeat(np.arange(cp.num_faces), sizes - 2)
    if len(face_of_triangle) != tri.num_faces:
        raise InvalidPattern("the triangulation does not split every face into size - 2 triangles")
    fixed = np.zeros(cp.num_vertices, dtype=bool)
    fv = cp.faces_vertices[fixed_face]
    fixed[fv[fv >= 0]] = True
    return BarHinge(
        cp, tri, bars, length, bar_k, hinges, e_ids, kind, target, per_length * length[e_ids],
        face_of_triangle, fixed,
    )


def _third_vertex(tris: NDArray, a: NDArray, b: NDArray) -> NDArray[np.int64]:
    """The vertex of each triangle (H, 3) that is neither a nor b."""
    other = (tris != a[:, None]) & (tris != b[:, None])
    return tris[np.arange(len(tris)), np.argmax(other, axis=1)]


# --------------------------------------------------------------- energy
@dataclass(frozen=True)
class Load:
    """The hinge springs' rest angles (H,) radians: target x load fraction (0 for facets);
    ``guard``: stiffness, in multiples of a hinge's own, of one-sided springs that
    resist a crease with a target crossing flat to the wrong side and any hinge passing
    +-pi (0: none); ``cap``: a
    fraction of the targets that no crease may pass, held by a one-sided spring of the
    same stiffness (None: no cap; the leading creases held where a fold snaps through)."""

    rest: NDArray[np.float64]
    guard: float = 0.0
    cap: float | None = None


def _hinge_terms(model: BarHinge, rho: NDArray, load: Load) -> tuple[float, NDArray, NDArray]:
    """Hinge energy (N mm), moments dE/drho (H,) and stiffnesses d2E/drho2 (H,) at angles rho.

    Each hinge: ``K (rho - rest)^2 / 2``; a crease with a target also
    ``guard K min(0, sign(target) rho)^2 / 2`` (zero on its own side of flat), every hinge
    ``guard K max(0, |rho| - THROUGH)^2 / 2`` (a face through its neighbour) and, with
    a cap, ``guard K max(0, sign(target) rho - cap |target|)^2 / 2``.
    """
    kh = model.hinge_stiffness
    moment = kh * (rho - load.rest)
    e = 0.5 * float(np.sum(kh * (rho - load.rest) ** 2))
    stiff = kh
    if load.guard:
        s = np.sign(model.hinge_target)
        wrong = np.minimum(s * rho, 0.0)  # 0 for facets (s = 0) and creases on their side
        kg = load.guard * kh
        e += 0.5 * float(np.sum(kg * wrong**2))
        moment = moment + kg * wrong * s
        stiff = kh + kg * (wrong < 0)
        through = np.maximum(np.abs(rho) - THROUGH, 0.0)  # any hinge turned on through its other face
        e += 0.5 * float(np.sum(kg * through**2))
        moment = moment + kg * through * np.sign(rho)
        stiff = stiff + kg * (through > 0)
        if load.cap is not None:
            over = np.maximum(s * rho - load.cap * np.abs(model.hinge_target), 0.0)  # 0 for facets
            e += 0.5 * float(np.sum(kg * over**2))
            moment = moment + kg * over * s
            stiff = stiff + kg * (over > 0)
    return e, moment, stiff


def unwrapped_angles(model: BarHinge, x: NDArray, reference: NDArray, parts: tuple | None = None) -> NDArray[np.float64]:
    """Hinge angles (H,) at x (V, 3), unwrapped to within pi of ``reference`` (H,); ``parts``:
    the hinges' :func:`~fabkit.compliant.dihedral.hinge_parts` at x, if known."""
    raw = fold_angles(x, model.hinges, parts)
    return reference + np.angle(np.exp(1j * (raw - reference)))


def _bar_vectors(model: BarHinge, x: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every bar's vector (3, B), first node to second, and its length (B,) at x (V, 3)."""
    ends = np.take(np.ascontiguousarray(x.T), model.bars.T, axis=1)  # (3, 2, B)
    d = ends[:, 1] - ends[:, 0]
    return d, np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)


def energy(model: BarHinge, x: NDArray, load: Load, reference: NDArray, rho: NDArray | None = None) -> float:
    """Total elastic energy (N mm) at positions x (V, 3); ``rho``: its unwrapped hinge angles, if known."""
    stretch = _bar_vectors(model, x)[1] - model.bar_length
    if rho is None:
        rho = unwrapped_angles(model, x, reference)
    return 0.5 * float(np.sum(model.bar_stiffness * stretch**2)) + _hinge_terms(model, rho, load)[0]


def energy_parts(
    model: BarHinge, x: NDArray, load: Load, reference: NDArray, hessian: bool = True
) -> tuple[float, NDArray[np.float64], sp.csc_matrix | None]:
    """Energy, gradient over the free dofs (n,), and the free-dof Hessian (n, n) CSC."""
    d, length = _bar_vectors(model, x)  # (3, B), (B,)
    u = d / length
    stretch = length - model.bar_length
    kb = model.bar_stiffness
    parts = hinge_parts(x, model.hinges)  # shared by the angles and both derivatives
    rho = unwrapped_angles(model, x, reference, parts)
    e_hinge, moment, kh = _hinge_terms(model, rho, load)
    e = 0.5 * float(np.sum(kb * stretch**2)) + e_hinge
    f = (kb * stretch) * u  # (3, B): force on the bar's second node
    g_rho = gradients(x, model.hinges, parts)  # (12, H)
    grad = model.gradient_vector(np.concatenate([-f, f]), moment * g_rho)
    g_free = grad[model.free_dofs]
    if not hessian:
        return e, g_free, None
    uu = u[:, None, :] * u[None, :, :]
    ratio = stretch / length
    block = kb * ((1.0 - ratio) * uu + ratio * np.eye(3)[:, :, None])  # (3, 3, B)
    bar_blocks = np.concatenate([np.concatenate([block, -block], axis=1), np.concatenate([-block, block], axis=1)])
    hinge_blocks = kh * (g_rho[:, None, :] * g_rho[None, :, :]) + moment * hessians(x, model.hinges, parts)
    return e, g_free, model.hessian_matrix(bar_blocks, hinge_blocks)


def bar_strains(model: BarHinge, x: NDArray) -> NDArray[np.float64]:
    """Engineering strain (B,) of every bar, (L - L0) / L0."""
    d = x[model.bars[:, 1]] - x[model.bars[:, 0]]
    return np.linalg.norm(d, axis=1) / model.bar_length - 1.0


def face_strains(model: BarHinge, x: NDArray) -> NDArray[np.float64]:
    """Mean absolute bar strain (F,) over each original face's triangles' sides."""
    eps = np.abs(bar_strains(model, x))
    tri_edges = model.triangulated.faces_edges  # (T, 3)
    per_tri = eps[tri_edges].mean(axis=1)
    cp = model.crease_pattern
    total = np.bincount(model.face_of_triangle, weights=per_tri, minlength=cp.num_faces)
    count = np.bincount(model.face_of_triangle, minlength=cp.num_faces)
    return total / np.maximum(count, 1)

"""Fold angle of a hinge of two triangles, with its closed-form gradient and Hessian.

A hinge is four vertices ``(i, j, k, l)``: the axis runs from ``j`` to ``k``, ``i`` is
the wing vertex of the triangle on the axis's left (in the flat sheet), ``l`` the wing
of the one on its right. With ``r_ij = x_i - x_j``, ``e = x_k - x_j``,
``r_kl = x_k - x_l`` and the normals ``m = r_ij x e``, ``n = e x r_kl``, the gradient is
(Schenk & Guest 2011; Liu & Paulino 2017, eq. 14-15)::

    d rho / d x_i = -|e| m / |m|^2            d rho / d x_l = |e| n / |n|^2
    d rho / d x_j = (A - 1) g_i - B g_l        d rho / d x_k = (B - 1) g_l - A g_i
    A = r_ij.e / |e|^2,  B = r_kl.e / |e|^2

(signs for ``rho``: the fold angle, 0 flat, valley positive: both wings rise toward
+z when the hinge's left face runs counter-clockwise). The Hessian is the exact
derivative of these expressions (products of cross-product matrices), assembled per
hinge as a (12, 12) block; it is symmetric up to rounding and symmetrised.

Internally every per-hinge quantity is stored component-major, hinges last
(``(3, H)`` vectors, ``(3, 3, H)`` matrices, ``(12, 12, H)`` blocks), so that each
arithmetic step runs over contiguous runs of H numbers; the public functions return
the hinge-first views.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _dot(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Column-wise dot products (H,) of (3, H) arrays."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Column-wise cross products (3, H) of (3, H) arrays."""
    return np.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])


def _outer(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Column-wise outer products (3, 3, H) of (3, H) arrays."""
    return u[:, None, :] * v[None, :, :]


def _cross_matrix(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """[v]_x (3, 3, H) of (3, H): [v]_x w = v x w."""
    zero = np.zeros_like(v[0])
    return np.stack([
        np.stack([zero, -v[2], v[1]]),
        np.stack([v[2], zero, -v[0]]),
        np.stack([-v[1], v[0], zero]),
    ])


def hinge_parts(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> tuple[NDArray[np.float64], ...]:
    """r_ij, e, r_kl, m, n (3, H) each: what the angles and both derivatives are built from
    (computed once per state and passed as ``parts`` where several are wanted)."""
    # one gather (3, 4, H); np.take on contiguous rows is several times faster than fancy indexing
    xi, xj, xk, xl = np.moveaxis(np.take(np.ascontiguousarray(x.T), hinges.T, axis=1), 1, 0)
    r_ij, e, r_kl = xi - xj, xk - xj, xk - xl
    return r_ij, e, r_kl, _cross(r_ij, e), _cross(e, r_kl)


def fold_angles(x: NDArray[np.float64], hinges: NDArray[np.int64], parts: tuple | None = None) -> NDArray[np.float64]:
    """Fold angles (H,) radians in (-pi, pi] of hinges (H, 4) at positions x (V, 3)."""
    r_ij, e, r_kl, m, n = parts or hinge_parts(x, hinges)
    with np.errstate(invalid="ignore", divide="ignore"):  # an axis of zero length (a trial step): nan
        sin = _dot(_cross(m, n), e) / np.sqrt(_dot(e, e))
    return np.arctan2(sin, -_dot(m, n))


def gradients(x: NDArray[np.float64], hinges: NDArray[np.int64], parts: tuple | None = None) -> NDArray[np.float64]:
    """d rho / d (x_i, x_j, x_k, x_l), component-major: (12, H)."""
    r_ij, e, r_kl, m, n = parts or hinge_parts(x, hinges)
    ee = _dot(e, e)
    le = np.sqrt(ee)
    g_i = -(le / _dot(m, m)) * m
    g_l = (le / _dot(n, n)) * n
    a = _dot(r_ij, e) / ee
    b = _dot(r_kl, e) / ee
    return np.concatenate([g_i, (a - 1) * g_i - b * g_l, (b - 1) * g_l - a * g_i, g_l])


def fold_angle_gradients(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> NDArray[np.float64]:
    """d rho / d (x_i, x_j, x_k, x_l): (H, 12)."""
    return gradients(x, hinges).T


def hessians(x: NDArray[np.float64], hinges: NDArray[np.int64], parts: tuple | None = None) -> NDArray[np.float64]:
    """d^2 rho / d(x_i, x_j, x_k, x_l)^2, component-major: (12, 12, H), symmetric.

    Derivatives are taken with respect to the three relative vectors ``r_ij, e, r_kl``
    and mapped to the four vertices by the chain rule. With the reflections
    ``P_m = I - 2 m m^T / |m|^2`` the products needed are ``P_m [v]_x = [v]_x - 2 m (m x v)^T / |m|^2``
    (since ``m^T [v]_x = (m x v)^T``), so no 3 x 3 matrix product is formed.
    """
    r_ij, e, r_kl, m, n = parts or hinge_parts(x, hinges)
    h = len(hinges)
    ee = _dot(e, e)
    le = np.sqrt(ee)
    e_hat = e / le
    mm, nn = _dot(m, m), _dot(n, n)
    s_m, s_n = le / mm, le / nn
    g_i, g_l = -s_m * m, s_n * n
    a, b = _dot(r_ij, e) / ee, _dot(r_kl, e) / ee
    ce, cij, ckl = _cross_matrix(e), _cross_matrix(r_ij), _cross_matrix(r_kl)
    two_m, two_n = (2.0 / mm) * m, (2.0 / nn) * n
    pm_ce = ce - _outer(two_m, _cross(m, e))
    pm_cij = cij - _outer(two_m, _cross(m, r_ij))
    pn_ckl = ckl - _outer(two_n, _cross(n, r_kl))
    pn_ce = ce - _outer(two_n, _cross(n, e))
    zero = np.zeros((3, 3, h))
    # derivatives of g_i, g_l with respect to r_ij (r), e (e), r_kl (k), and of A, B
    d_i = {"r": s_m * pm_ce, "e": -(_outer(m, e_hat) / mm + s_m * pm_cij), "k": zero}
    d_l = {"r": zero, "e": _outer(n, e_hat) / nn - s_n * pn_ckl, "k": s_n * pn_ce}
    inv = 1.0 / ee
    da = {"r": e * inv, "e": (r_ij - 2.0 * a * e) * inv}
    db = {"e": (r_kl - 2.0 * b * e) * inv, "k": e * inv}
    rows = {"i": d_i, "l": d_l, "j": {}, "k": {}}  # rows[block][wrt]: d g_block / d wrt (3, 3, H)
    for w in "rek":
        gi_da = _outer(g_i, da[w]) if w in da else zero
        gl_db = _outer(g_l, db[w]) if w in db else zero
        di, dl = d_i[w], d_l[w]
        rows["j"][w] = gi_da + (a - 1.0) * di - gl_db - b * dl
        rows["k"][w] = gl_db + (b - 1.0) * dl - gi_da - a * di
    # chain rule: r_ij = x_i - x_j, e = x_k - x_j, r_kl = x_k - x_l; upper blocks, then their mirror
    out = np.empty((12, 12, h))
    for p, block in enumerate("ijkl"):
        d = rows[block]
        cols = (d["r"], -d["r"] - d["e"], d["e"] + d["k"], -d["k"])
        sp_ = slice(3 * p, 3 * p + 3)
        diag = cols[p]
        out[sp_, sp_] = 0.5 * (diag + diag.transpose(1, 0, 2))
        for q in range(p + 1, 4):
            sq = slice(3 * q, 3 * q + 3)
            out[sp_, sq] = cols[q]
            out[sq, sp_] = cols[q].transpose(1, 0, 2)
    return out


def fold_angle_hessians(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> NDArray[np.float64]:
    """d^2 rho / d(x_i, x_j, x_k, x_l)^2: (H, 12, 12), symmetric."""
    return np.moveaxis(hessians(x, hinges), -1, 0)

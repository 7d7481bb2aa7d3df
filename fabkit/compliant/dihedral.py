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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _cross_matrix(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """[v]_x (H, 3, 3): [v]_x w = v x w."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise cross products (H, 3) (np.cross costs more in overhead on small arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _parts(x: NDArray[np.float64], hinges: NDArray[np.int64]):
    xi, xj, xk, xl = (x[hinges[:, c]] for c in range(4))
    r_ij, e, r_kl = xi - xj, xk - xj, xk - xl
    m, n = _cross(r_ij, e), _cross(e, r_kl)
    return r_ij, e, r_kl, m, n


def fold_angles(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> NDArray[np.float64]:
    """Fold angles (H,) radians in (-pi, pi] of hinges (H, 4) at positions x (V, 3)."""
    r_ij, e, r_kl, m, n = _parts(x, hinges)
    with np.errstate(invalid="ignore", divide="ignore"):  # an axis of zero length (a trial step): nan
        e_hat = e / np.linalg.norm(e, axis=1)[:, None]
    sin = np.einsum("ij,ij->i", _cross(m, n), e_hat)
    return np.arctan2(sin, -np.einsum("ij,ij->i", m, n))


def fold_angle_gradients(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> NDArray[np.float64]:
    """d rho / d (x_i, x_j, x_k, x_l): (H, 12)."""
    r_ij, e, r_kl, m, n = _parts(x, hinges)
    ee = np.einsum("ij,ij->i", e, e)
    le = np.sqrt(ee)
    g_i = -(le / np.einsum("ij,ij->i", m, m))[:, None] * m
    g_l = (le / np.einsum("ij,ij->i", n, n))[:, None] * n
    a = (np.einsum("ij,ij->i", r_ij, e) / ee)[:, None]
    b = (np.einsum("ij,ij->i", r_kl, e) / ee)[:, None]
    return np.hstack([g_i, (a - 1) * g_i - b * g_l, (b - 1) * g_l - a * g_i, g_l])


def fold_angle_hessians(x: NDArray[np.float64], hinges: NDArray[np.int64]) -> NDArray[np.float64]:
    """d^2 rho / d(x_i, x_j, x_k, x_l)^2: (H, 12, 12), symmetric.

    Derivatives are taken with respect to the three relative vectors
    ``r_ij, e, r_kl`` and mapped to the four vertices by the chain rule.
    """
    r_ij, e, r_kl, m, n = _parts(x, hinges)
    h = len(hinges)
    eye = np.broadcast_to(np.eye(3), (h, 3, 3))
    ee = np.einsum("ij,ij->i", e, e)
    le = np.sqrt(ee)
    e_hat = e / le[:, None]
    mm = np.einsum("ij,ij->i", m, m)
    nn = np.einsum("ij,ij->i", n, n)
    g_i = -(le / mm)[:, None] * m
    g_l = (le / nn)[:, None] * n
    a = np.einsum("ij,ij->i", r_ij, e) / ee
    b = np.einsum("ij,ij->i", r_kl, e) / ee
    # projectors (I - 2 m m^T / |m|^2)
    pm = eye - 2.0 * np.einsum("hi,hj->hij", m, m) / mm[:, None, None]
    pn = eye - 2.0 * np.einsum("hi,hj->hij", n, n) / nn[:, None, None]
    # dm = -[e]x dr_ij + [r_ij]x de ;  dn = -[r_kl]x de + [e]x dr_kl
    ce, cij, ckl = _cross_matrix(e), _cross_matrix(r_ij), _cross_matrix(r_kl)
    # g_i = -|e| m / |m|^2 : derivative wrt (r_ij, e, r_kl) -> (H, 3, 3) each
    s_m = (le / mm)[:, None, None]
    dgi_dr = -s_m * (pm @ -ce)
    dgi_de = -(np.einsum("hi,hj->hij", m, e_hat) / mm[:, None, None] + s_m * (pm @ cij))
    dgi_dk = np.zeros((h, 3, 3))
    s_n = (le / nn)[:, None, None]
    dgl_dr = np.zeros((h, 3, 3))
    dgl_de = np.einsum("hi,hj->hij", n, e_hat) / nn[:, None, None] + s_n * (pn @ -ckl)
    dgl_dk = s_n * (pn @ ce)
    # A = r_ij.e/|e|^2, B = r_kl.e/|e|^2
    da_dr = e / ee[:, None]
    da_de = r_ij / ee[:, None] - 2.0 * a[:, None] * e / ee[:, None]
    da_dk = np.zeros((h, 3))
    db_dr = np.zeros((h, 3))
    db_de = r_kl / ee[:, None] - 2.0 * b[:, None] * e / ee[:, None]
    db_dk = e / ee[:, None]
    outer = lambda u, v: np.einsum("hi,hj->hij", u, v)  # noqa: E731
    A, B = a[:, None, None], b[:, None, None]
    d = {}  # d[(block, wrt)] (H, 3, 3), blocks i j k l, wrt r (r_ij), e, k (r_kl)
    for wrt, dgi, dgl, da, db in (
        ("r", dgi_dr, dgl_dr, da_dr, db_dr),
        ("e", dgi_de, dgl_de, da_de, db_de),
        ("k", dgi_dk, dgl_dk, da_dk, db_dk),
    ):
        d["i", wrt] = dgi
        d["l", wrt] = dgl
        d["j", wrt] = outer(g_i, da) + (A - 1) * dgi - outer(g_l, db) - B * dgl
        d["k", wrt] = outer(g_l, db) + (B - 1) * dgl - outer(g_i, da) - A * dgi
    # chain rule: r_ij = x_i - x_j, e = x_k - x_j, r_kl = x_k - x_l
    chain = {"i": {"r": 1.0}, "j": {"r": -1.0, "e": -1.0}, "k": {"e": 1.0, "k": 1.0}, "l": {"k": -1.0}}
    out = np.zeros((h, 12, 12))
    for p, block in enumerate("ijkl"):
        for q, node in enumerate("ijkl"):
            acc = np.zeros((h, 3, 3))
            for wrt, sign in chain[node].items():
                acc += sign * d[block, wrt]
            out[:, 3 * p : 3 * p + 3, 3 * q : 3 * q + 3] = acc
    return 0.5 * (out + out.transpose(0, 2, 1))

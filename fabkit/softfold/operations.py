"""Folding operations, the fold difference (Eq. 1) and fold summation (Eq. 2).

A folding operation ``F(alpha, theta)`` at a point ``c`` of the flat sheet
folds the plane along the line through ``c`` with direction ``alpha`` (radians,
two-symmetric, taken in ``[0, pi)``): both half-planes are lifted by
``theta`` (radians, ``[-pi/2, pi/2]``) about that line, so the dihedral fold
angle is ``2 theta``; ``theta > 0`` is a valley (the sheet rises towards +z on
both sides), ``theta < 0`` a mountain. In the frame of the fold line (``u``
along it, ``w`` across it)::

    F(c + u t + w n) = c + u t + w cos(theta) n + |w| sin(theta) e_z

(Appendix A of Zhu, Igarashi, Mitani, *Soft Folding*, 2013).

The fold difference ``d`` is the L2 distance of the two folded unit disks
divided by its constant factor: ``int_{-pi}^{pi} |s - s'|^2 dbeta = 4 d``
for the folded unit circle ``s(beta)``. With ``D = (alpha - alpha') mod pi``::

    d = pi - pi (sin^2 D (cos t + cos t')/2 + cos^2 D (1 + cos t cos t')/2)
           - sin t sin t' (sin D + (pi/2 - D) cos D)

It is pi-periodic in ``D``, symmetric under ``D -> pi - D`` and twice
continuously differentiable, so the summation below can treat ``alpha`` as an
unconstrained real. Fold summation is the weighted Frechet mean under ``d``.
The paper finds it by a trust-region Newton method run from ``n x n`` starts
(``n`` the number of folds summed; :func:`fold_sum_multistart`, kept as the
reference). :func:`fold_sum` uses that the summed difference is, for fixed
``alpha``, ``P - Q cos theta - R sin theta``: ``theta`` is eliminated in
closed form and the minimum is that of a smooth pi-periodic function of
``alpha`` alone (:func:`minimize_profile`), both vectorised over every
problem at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

HALF_PI = 0.5 * np.pi

# ----------------------------------------------------------------- folding


def fold_points(
    points: ArrayLike, centers: ArrayLike, alpha: ArrayLike, theta: ArrayLike
) -> NDArray[np.float64]:
    """Apply folding operations: ``F_{alpha,theta}`` about ``centers`` to ``points``.

    Args:
        points: (..., 2) flat positions.
        centers: (..., 2) fold centres (broadcast against ``points``).
        alpha: (...) fold directions, radians.
        theta: (...) fold half-angles, radians, valley positive.

    Returns:
        (..., 3) folded positions; the centre maps to ``(cx, cy, 0)``.
    """
    points = np.asarray(points, dtype=np.float64)
    centers = np.asarray(centers, dtype=np.float64)
    alpha = np.asarray(alpha, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    ca, sa = np.cos(alpha), np.sin(alpha)
    dx = points[..., 0] - centers[..., 0]
    dy = points[..., 1] - centers[..., 1]
    u = dx * ca + dy * sa
    w = -dx * sa + dy * ca
    wc = w * np.cos(theta)
    out = np.empty(np.broadcast_shapes(dx.shape, ca.shape, theta.shape) + (3,))
    out[..., 0] = centers[..., 0] + u * ca - wc * sa
    out[..., 1] = centers[..., 1] + u * sa + wc * ca
    out[..., 2] = np.abs(w) * np.sin(theta)
    return out


# -------------------------------------------------------------- difference


def _difference_terms(
    D: NDArray, theta: NDArray, theta_bar: NDArray, derivatives: bool
) -> tuple[NDArray, ...]:
    """``d`` and, if asked, its derivatives in ``D`` and ``theta``.

    ``D`` in ``[0, pi)``. Returns ``(d,)`` or ``(d, d_D, d_t, d_DD, d_Dt, d_tt)``.
    """
    sD, cD = np.sin(D), np.cos(D)
    st, ct = np.sin(theta), np.cos(theta)
    sb, cb = np.sin(theta_bar), np.cos(theta_bar)
    s2, c2 = sD * sD, cD * cD
    lever = HALF_PI - D
    h = sD + lever * cD
    d = np.pi - np.pi * (s2 * (ct + cb) + c2 * (1.0 + ct * cb)) * 0.5 - st * sb * h
    if not derivatives:
        return (d,)
    one_ct, one_cb = 1.0 - ct, 1.0 - cb
    sin2D = 2.0 * sD * cD
    d_D = HALF_PI * sin2D * one_ct * one_cb + st * sb * lever * sD
    mix = s2 + c2 * cb
    d_t = HALF_PI * st * mix - ct * sb * h
    d_DD = np.pi * (c2 - s2) * one_ct * one_cb - st * sb * (sD - lever * cD)
    d_Dt = HALF_PI * sin2D * st * one_cb + ct * sb * lever * sD
    d_tt = HALF_PI * ct * mix + st * sb * h
    return d, d_D, d_t, d_DD, d_Dt, d_tt


def direction_difference(alpha: ArrayLike, alpha_bar: ArrayLike) -> NDArray[np.float64]:
    """``(alpha - alpha_bar) mod pi`` in ``[0, pi)``: the angle between two fold lines."""
    return np.mod(np.asarray(alpha, dtype=np.float64) - np.asarray(alpha_bar, dtype=np.float64), np.pi)


def fold_difference(
    alpha: ArrayLike, theta: ArrayLike, alpha_bar: ArrayLike, theta_bar: ArrayLike
) -> NDArray[np.float64]:
    """Fold difference ``d(F_{alpha,theta}, F_{alpha_bar,theta_bar})`` (Eq. 1), broadcast, radians in."""
    D = direction_difference(alpha, alpha_bar)
    return _difference_terms(
        D, np.asarray(theta, dtype=np.float64), np.asarray(theta_bar, dtype=np.float64), False
    )[0]


def fold_difference_quadrature(
    alpha: float, theta: float, alpha_bar: float, theta_bar: float, samples: int = 4096
) -> float:
    """``(1/4) int_{-pi}^{pi} |s - s_bar|^2 dbeta`` by the midpoint rule (Appendix A), for checking."""
    beta = -np.pi + (np.arange(samples) + 0.5) * (2 * np.pi / samples)
    circle = np.column_stack([np.cos(beta), np.sin(beta)])
    s = fold_points(circle, np.zeros(2), alpha, theta)
    s_bar = fold_points(circle, np.zeros(2), alpha_bar, theta_bar)
    return float(np.sum((s - s_bar) ** 2) * (2 * np.pi / samples) / 4.0)


# --------------------------------------------------------------- summation

SUM_TOLERANCE = 1e-10
"""Gradient norm at which a fold summation has converged."""
SUM_MAX_ITERATIONS = 200
SECULAR_ITERATIONS = 12


def _objective(
    x: NDArray, alphas: NDArray, thetas: NDArray, weights: NDArray, derivatives: bool
) -> tuple[NDArray, ...]:
    """Summed fold difference over contributions, in the variables ``(alpha, u)``.

    ``x`` (B, 2) with ``theta = (pi/2) sin u``; ``alphas``, ``thetas``,
    ``weights`` (B, K). Returns ``f`` (B,) and, if asked, gradient (B, 2) and
    Hessian (B, 2, 2).
    """
    alpha, u = x[:, 0:1], x[:, 1:2]
    theta = HALF_PI * np.sin(u)
    D = np.mod(alpha - alphas, np.pi)
    terms = _difference_terms(D, theta, thetas, derivatives)
    f = np.sum(weights * terms[0], axis=1)
    if not derivatives:
        return (f,)
    _, d_D, d_t, d_DD, d_Dt, d_tt = (np.sum(weights * t, axis=1) for t in terms)
    dtheta = HALF_PI * np.cos(u[:, 0])
    ddtheta = -HALF_PI * np.sin(u[:, 0])
    grad = np.column_stack([d_D, d_t * dtheta])
    hess = np.empty((len(x), 2, 2))
    hess[:, 0, 0] = d_DD
    hess[:, 0, 1] = hess[:, 1, 0] = d_Dt * dtheta
    hess[:, 1, 1] = d_tt * dtheta**2 + d_t * ddtheta
    return f, grad, hess


def trust_region_step(grad: NDArray, hess: NDArray, radius: NDArray) -> NDArray[np.float64]:
    """Exact solutions of 2D trust-region subproblems, vectorised.

    Minimise ``g.p + p.H.p / 2`` over ``|p| <= radius`` for each of B
    problems: ``grad`` (B, 2), symmetric ``hess`` (B, 2, 2), ``radius`` (B,).
    Closed-form eigen-decomposition of H, then the multiplier of the
    boundary solution by Newton's method on the secular equation; the hard case
    (gradient orthogonal to a negative-curvature direction) is completed
    along that direction.
    """
    a, b, c = hess[:, 0, 0], hess[:, 0, 1], hess[:, 1, 1]
    mean = 0.5 * (a + c)
    spread = np.hypot(0.5 * (a - c), b)
    lam = np.column_stack([mean - spread, mean + spread])  # ascending
    phi = 0.5 * np.arctan2(2 * b, a - c)  # angle of the eigenvector of the larger eigenvalue
    q_hi = np.column_stack([np.cos(phi), np.sin(phi)])
    q_lo = np.column_stack([-np.sin(phi), np.cos(phi)])
    gam = np.column_stack([np.einsum("ij,ij->i", q_lo, grad), np.einsum("ij,ij->i", q_hi, grad)])

    def norm_at(mu: NDArray) -> NDArray:
        return np.hypot(gam[:, 0] / (lam[:, 0] + mu), gam[:, 1] / (lam[:, 1] + mu))

    scale = np.maximum(np.abs(lam).max(axis=1), 1e-300)
    newton_ok = lam[:, 0] > 1e-14 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        newton_norm = np.where(newton_ok, norm_at(np.zeros(len(grad))), np.inf)
    interior = newton_ok & (newton_norm <= radius)
    lo = np.maximum(0.0, -lam[:, 0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        hard = ~interior & (norm_at(lo + 1e-12 * scale) < radius)
        # Newton on the secular equation 1/|p(mu)| = 1/radius from the left (More & Sorensen):
        # the function is concave and increasing, so the iterates rise monotonically to the root
        mu = lo + 1e-12 * scale
        for _ in range(SECULAR_ITERATIONS):
            shifted = lam + mu[:, None]
            norm = np.hypot(gam[:, 0] / shifted[:, 0], gam[:, 1] / shifted[:, 1])
            slope = np.sum(gam**2 / shifted**3, axis=1) / norm**3
            mu = np.maximum(mu - (1.0 / norm - 1.0 / radius) / slope, mu)
        mu = np.where(interior, 0.0, np.where(hard, lo, mu))
        coef = -gam / (lam + mu[:, None])
    coef = np.where(np.isfinite(coef), coef, 0.0)
    step = coef[:, :1] * q_lo + coef[:, 1:] * q_hi
    if hard.any():
        extra = np.sqrt(np.maximum(radius**2 - np.sum(step**2, axis=1), 0.0))
        step = step + np.where(hard, extra, 0.0)[:, None] * q_lo
    length = np.hypot(step[:, 0], step[:, 1])
    too_long = length > radius
    step[too_long] *= (radius[too_long] / length[too_long])[:, None]
    return step


def _grid_starts(n: int) -> NDArray[np.float64]:
    """``n x n`` starting points (alpha, u) uniform in ``[0, pi) x (-pi/2, pi/2)``."""
    alpha = np.arange(n) * (np.pi / n)
    theta = -HALF_PI + (np.arange(n) + 0.5) * (np.pi / n)
    A, T = np.meshgrid(alpha, theta, indexing="ij")
    return np.column_stack([A.ravel(), np.arcsin(T.ravel() / HALF_PI)])


def minimize_summed_difference(
    alphas: NDArray, thetas: NDArray, weights: NDArray, starts: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """Trust-region Newton from ``starts`` (B, 2) for problems given as (B, K) arrays.

    Returns ``alpha`` (B,) in ``[0, pi)``, ``theta`` (B,) and the objective (B,).
    """
    x = np.array(starts, dtype=np.float64)
    radius = np.full(len(x), 0.5)
    f, g, H = _objective(x, alphas, thetas, weights, True)
    active = np.ones(len(x), dtype=bool)
    for _ in range(SUM_MAX_ITERATIONS):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        step = trust_region_step(g[idx], H[idx], radius[idx])
        predicted = -(np.einsum("ij,ij->i", g[idx], step) + 0.5 * np.einsum("ij,ijk,ik->i", step, H[idx], step))
        trial = x[idx] + step
        f_trial = _objective(trial, alphas[idx], thetas[idx], weights[idx], False)[0]
        actual = f[idx] - f_trial
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(predicted > 0, actual / predicted, -1.0)
        accept = (ratio > 1e-4) & (actual >= 0)
        length = np.hypot(step[:, 0], step[:, 1])
        r = radius[idx]
        r = np.where(ratio < 0.25, 0.25 * length, np.where((ratio > 0.75) & (length > 0.99 * r), 2 * r, r))
        radius[idx] = np.clip(r, 1e-14, np.pi)
        acc = idx[accept]
        if len(acc):
            x[acc] = trial[accept]
            f[acc], g[acc], H[acc] = _objective(x[acc], alphas[acc], thetas[acc], weights[acc], True)
        converged = (np.hypot(g[idx, 0], g[idx, 1]) < SUM_TOLERANCE) | (radius[idx] <= 1e-13)
        # stop where a step no longer changes the value (flat objective, e.g. all theta_i = 0)
        converged |= accept & (np.abs(actual) <= 1e-15 * np.maximum(1.0, np.abs(f[idx])))
        active[idx[converged]] = False
    theta = HALF_PI * np.sin(x[:, 1])
    return np.mod(x[:, 0], np.pi), theta, f


# ------------------------------------------------- profile (theta eliminated)

PROFILE_TOLERANCE = 1e-13
"""Bracket width (radians of ``alpha``) at which the profile minimisation stops."""
PROFILE_ITERATIONS = 80
NEWTON_STEP_TOLERANCE = 1e-11
"""Length (radians) of a Newton step on the profile after which it has converged."""


def _profile_terms(
    alpha: NDArray, alphas: NDArray, thetas: NDArray, weights: NDArray, derivatives: int
) -> tuple[NDArray, ...]:
    """The theta-free coefficients of the summed difference, ``f = P - Q cos t - R sin t``.

    ``alpha`` (B, G) candidate directions for K contributions per problem,
    given contribution-first as (K, B, 1) arrays (the sums then run over
    contiguous blocks). Returns ``(P, Q, R)`` and, for ``derivatives`` 1 or
    2, their first (and second) ``alpha`` derivatives, each (B, G); ``P' =
    Q'`` and ``P'' = Q''`` so only ``Q`` derivatives are returned: ``(P, Q,
    R[, Q', R'[, Q'', R'']])``.
    """
    x = alpha[None] - alphas  # (K, B, G)
    D = x - np.floor(x * (1.0 / np.pi)) * np.pi  # x mod pi; D = pi at a rounding edge is harmless (pi-periodic, C2)
    sD, cD = np.sin(D), np.cos(D)
    return _profile_sums(sD, cD, D, thetas, weights, derivatives)


def _profile_sums(
    sD: NDArray, cD: NDArray, D: NDArray, thetas: NDArray, weights: NDArray, derivatives: int
) -> tuple[NDArray, ...]:
    """:func:`_profile_terms` from ``sin D``, ``cos D`` and ``D`` (K, B, G)."""
    s2, c2 = sD * sD, cD * cD
    sb, cb = np.sin(thetas), np.cos(thetas)
    lever = HALF_PI - D
    ws = weights * sb
    P = np.sum(weights * (np.pi - HALF_PI * (s2 * cb + c2)), axis=0)
    Q = HALF_PI * np.sum(weights * (s2 + c2 * cb), axis=0)
    R = np.sum(ws * (sD + lever * cD), axis=0)
    if derivatives == 0:
        return P, Q, R
    w1 = weights * (1.0 - cb)
    dQ = HALF_PI * np.sum(w1 * (2.0 * sD * cD), axis=0)
    dR = -np.sum(ws * (lever * sD), axis=0)
    if derivatives == 1:
        return P, Q, R, dQ, dR
    ddQ = np.pi * np.sum(w1 * (c2 - s2), axis=0)
    ddR = np.sum(ws * (sD - lever * cD), axis=0)
    return P, Q, R, dQ, dR, ddQ, ddR


def _profile_on_grid(grid: NDArray, alphas: NDArray, thetas: NDArray, weights: NDArray) -> tuple[NDArray, ...]:
    """``(P, Q, R)`` (B, G) at the directions ``grid`` (G,), shared by all problems.

    As :func:`_profile_terms`, with the sines and cosines of ``grid - alpha_i``
    by the subtraction formulas (no trigonometry on the (K, B, G) array) and
    the sign flips of the reduction mod pi by the parity of its quotient.
    """
    x = grid[None, None, :] - alphas  # (K, B, G)
    k = np.floor(x * (1.0 / np.pi))
    D = x - k * np.pi
    sign = 1.0 - 2.0 * (k.astype(np.int64) & 1)  # (-1)^k: sin and cos of x - k pi
    sg, cg = np.sin(grid), np.cos(grid)
    sa, ca = np.sin(alphas), np.cos(alphas)
    sD = sign * (sg * ca - cg * sa)
    cD = sign * (cg * ca + sg * sa)
    return _profile_sums(sD, cD, D, thetas, weights, 0)


def _profile(P: NDArray, Q: NDArray, R: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Minimum over ``t`` in ``[-pi/2, pi/2]`` of ``P - Q cos t - R sin t``: ``(g, S, Q+)``.

    ``Q+ = max(Q, 0)``: for ``Q < 0`` (only when some ``|theta_i| > pi/2``) the
    minimiser is the end ``t = sign(R) pi/2``, which ``atan2(R, Q+)`` also gives.
    """
    Qp = np.maximum(Q, 0.0)
    S = np.hypot(Qp, R)
    return P - S, S, Qp


def profile_newton_step(
    x: NDArray, lo: NDArray, hi: NDArray, Q: NDArray, R: NDArray, dQ: NDArray, dR: NDArray, ddQ: NDArray, ddR: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray[np.bool_]]:
    """One Newton step on ``g'`` of fold-summation profiles (C,), safeguarded by bisection.

    ``g = P - sqrt(Q+^2 + R^2)`` (``Q+ = max(Q, 0)``; ``P' = Q'``) at ``x``
    inside the bracket ``[lo, hi]`` of a minimum, with the first and second
    derivatives of ``Q`` and ``R``. Returns the new point, the narrowed
    bracket and which problems have converged (bracket below
    :data:`PROFILE_TOLERANCE`, or a Newton step below
    :data:`NEWTON_STEP_TOLERANCE`, which leaves an error of its square).
    """
    Qp = np.maximum(Q, 0.0)
    S = np.hypot(Qp, R)
    dQp, ddQp = np.where(Q > 0, dQ, 0.0), np.where(Q > 0, ddQ, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = (Qp * dQp + R * dR) / S
        d1 = np.where(S > 0, dQ - cross, dQ)
        d2 = np.where(S > 0, ddQ - (dQp**2 + Qp * ddQp + dR**2 + R * ddR) / S + cross**2 / S, ddQ)
        newton = x - d1 / d2
    low = np.where(d1 > 0, lo, x)
    high = np.where(d1 < 0, hi, x)
    ok = (d2 > 0) & (newton >= low) & (newton <= high)
    step = np.where(ok, newton, 0.5 * (low + high))
    done = (high - low <= PROFILE_TOLERANCE) | (ok & (np.abs(step - x) <= NEWTON_STEP_TOLERANCE))
    return step, low, high, done


def minimize_profile(
    alphas: NDArray, thetas: NDArray, weights: NDArray, samples: int
) -> tuple[NDArray, NDArray, NDArray]:
    """Global minimum of the summed difference of (M, K) problems through its profile in ``alpha``.

    For fixed ``alpha`` the summed difference is ``P - Q cos theta - R sin
    theta`` with ``Q >= 0`` (for ``|theta_i| <= pi/2``), minimal at ``theta =
    atan2(R, Q)`` with value ``g(alpha) = P - sqrt(Q^2 + R^2)``. So the 2D
    problem is the 1D, pi-periodic minimisation of ``g``: sampled at
    ``samples`` directions, refined from every sampled local minimum by
    Newton's method safeguarded by bisection on ``g'`` inside the two
    neighbouring cells, the lowest refined value kept. The local minima of
    ``g`` are exactly those of the 2D objective, so this finds the minimum of
    the ``n x n``-start trust-region search (:func:`minimize_summed_difference`)
    whenever the sampling resolves the minima of ``g``.

    Returns ``alpha`` (M,) in ``[0, pi)``, ``theta`` (M,) and the objective (M,).
    """
    m = len(alphas)
    step = np.pi / samples
    grid = np.arange(samples) * step
    first_k = lambda v: np.ascontiguousarray(v.T)[:, :, None]  # noqa: E731  (M, K) -> (K, M, 1)
    g = _profile(*_profile_on_grid(grid, first_k(alphas), first_k(thetas), first_k(weights)))[0]  # (M, G)
    prev, nxt = np.roll(g, 1, axis=1), np.roll(g, -1, axis=1)
    cand = (g <= prev) & (g < nxt)
    cand[np.arange(m), np.argmin(g, axis=1)] = True  # a flat g (all theta_i = 0) has no strict minimum
    prob, j = np.nonzero(cand)
    A, T, W = first_k(alphas[prob]), first_k(thetas[prob]), first_k(weights[prob])
    lo, hi = grid[j] - step, grid[j] + step
    x = grid[j].copy()
    active = np.ones(len(x), dtype=bool)
    for _ in range(PROFILE_ITERATIONS):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        terms = _profile_terms(x[idx, None], A[:, idx], T[:, idx], W[:, idx], 2)
        P, Q, R, dQ, dR, ddQ, ddR = (t[:, 0] for t in terms)
        x[idx], lo[idx], hi[idx], done = profile_newton_step(x[idx], lo[idx], hi[idx], Q, R, dQ, dR, ddQ, ddR)
        active[idx[done]] = False
    P, Q, R = (t[:, 0] for t in _profile_terms(x[:, None], A, T, W, 0))
    value, _, Qp = _profile(P, Q, R)
    order = np.lexsort((value, prob))
    first = order[np.r_[True, prob[order][1:] != prob[order][:-1]]]
    return np.mod(x[first], np.pi), np.arctan2(R[first], Qp[first]), value[first]


def fold_sum(
    alphas: ArrayLike, thetas: ArrayLike, weights: ArrayLike | None = None, *, samples: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fold summation (Eq. 2): the folding operations closest to weighted sums of folds.

    Args:
        alphas: (M, K) or (K,) fold directions of the K operations summed per
            problem, radians.
        thetas: same shape, half-angles, radians in ``[-pi/2, pi/2]``.
        weights: same shape, non-negative (default equal); a zero weight
            pads a problem with fewer operations.
        samples: ``n`` of the paper's ``n x n`` starting grid; default K. The
            minimisation (:func:`minimize_profile`) samples ``max(16 n, 32)``
            directions.

    Returns:
        ``alpha`` (M,) in ``[0, pi)`` and ``theta`` (M,) (scalars for 1D input).
        Where the summed difference does not depend on ``alpha`` (every
        ``theta_i = 0``) ``alpha`` is whatever the search stopped at.
    """
    alphas, thetas, weights, single = _fold_sum_inputs(alphas, thetas, weights)
    _, k = alphas.shape
    n = max(1, k if samples is None else int(samples))
    alpha, theta, _ = minimize_profile(alphas, thetas, weights, max(16 * n, 32))
    return (alpha[0], theta[0]) if single else (alpha, theta)


def _fold_sum_inputs(
    alphas: ArrayLike, thetas: ArrayLike, weights: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], bool]:
    """Fold-summation arguments as (M, K) arrays, and whether the input was one problem (K,)."""
    alphas = np.asarray(alphas, dtype=np.float64)
    thetas = np.asarray(thetas, dtype=np.float64)
    single = alphas.ndim == 1
    alphas, thetas = np.atleast_2d(alphas), np.atleast_2d(thetas)
    weights = np.ones_like(alphas) if weights is None else np.atleast_2d(np.asarray(weights, dtype=np.float64))
    if alphas.shape != thetas.shape or alphas.shape != weights.shape:
        raise ValueError(f"fold_sum: shapes differ: {alphas.shape}, {thetas.shape}, {weights.shape}")
    return alphas, thetas, weights, single


def fold_sum_multistart(
    alphas: ArrayLike, thetas: ArrayLike, weights: ArrayLike | None = None, *, samples: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fold summation by the paper's method: trust-region Newton from ``n x n`` starts (reference).

    Same arguments and result as :func:`fold_sum`; ``n`` defaults to K.
    """
    alphas, thetas, weights, single = _fold_sum_inputs(alphas, thetas, weights)
    m, k = alphas.shape
    n = max(1, k if samples is None else int(samples))
    starts = _grid_starts(n)
    s = len(starts)
    rep = lambda a: np.repeat(a, s, axis=0)  # noqa: E731
    alpha, theta, f = minimize_summed_difference(rep(alphas), rep(thetas), rep(weights), np.tile(starts, (m, 1)))
    best = np.argmin(f.reshape(m, s), axis=1) + np.arange(m) * s
    alpha, theta = alpha[best], theta[best]
    return (alpha[0], theta[0]) if single else (alpha, theta)

"""Curves of drawings as chains of straight chords, and facets for the faces they bound.

Drawings hold curved creases and curved paper edges (SVG ``C S Q T A`` path
commands, ``<circle>``, ``<ellipse>``, rounded ``<rect>`` corners). fabkit's
crease patterns are straight-line graphs, so a curve becomes a chain of chords
that stays within a tolerance of it, and every face beside such a chain is
split into triangles by flat ``F`` edges so that it can bend where the curved
crease makes the paper curve.

Sampling. Two families of curves, both given *in millimetres* (after the
drawing's transforms; both are closed under affine maps, so a transform maps
control points, or an ellipse's centre and conjugate semi-axes, and the curve
sampled is exactly the drawn one):

- :class:`Beziers`: quadratic and cubic Bezier curves by their control points.
- :class:`EllipseArcs`: ``c + u cos(theta) + v sin(theta)`` for ``theta`` from
  ``start`` to ``start + sweep``: circles, ellipses and elliptical arcs under
  any affine map (``u`` and ``v`` conjugate semi-axes, not necessarily
  perpendicular after a skew). :func:`svg_arc_to_centre` converts SVG's
  endpoint parameterisation (SVG 1.1, implementation notes F.6.5 and F.6.6:
  radii scaled up when too small, large-arc and sweep flags).

The chords of a curve are placed by equidistribution of the asymptotic chord
error -- a piece of parameter length ``dt`` deviates from its chord by about
``kappa_n dt^2 / 8``, ``kappa_n = |B' x B''| / |B'|`` -- so that each chord's
error is about ``tol``; the count is then within a few per cent of the least
possible. Each chord is then *certified* exactly: along a chord the curve's
normal and tangential coordinates are polynomials of degree 3 (cubics), 2
(quadratics) or a sinusoid (ellipses), whose extrema are roots in closed
form, so the largest distance of the curve from the chord is computed, not
estimated. A chord that deviates by more than ``tol``, or where the curve runs
back past the chord's ends, is halved until it passes (or until its arc length,
bounded by the curve's speed, is at most ``2 tol``, which bounds its error by
``tol`` whatever its shape -- so the subdivision ends at cusps too). Everything
is vectorised over all curves and pieces at once.

Facets. :func:`triangulate_curved_faces` splits every face of a crease pattern
that has a curved edge among its sides by a constrained Delaunay triangulation
(the ``triangle`` library on the faces' sides as a PSLG, no Steiner points),
one call for all such faces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError, InvalidPattern, index_list
from fabkit.model import INDEXED_KEYS, CreasePattern

MAX_CHORDS = 5_000_000
"""Refuse to sample curves into more chords than this (a tolerance far too fine)."""

_GRID = 65  # parameter samples per curve for the chord-density integral
_MAX_ROUNDS = 80  # halvings: each round halves the failing pieces; length bound ends it
_OVERSHOOT = 1e-9  # relative: the curve may not project past a chord's ends by more
_AIM = 0.95  # the placement aims at this fraction of tol, so that few chords fail and need halving


# ==================================================================== families
@dataclass(frozen=True)
class Beziers:
    """Bezier curves of one degree.

    Attributes:
        control: (N, K, 2) float control points, mm; K = 3 (quadratic) or 4
            (cubic), also 2 (a line).
    """

    control: NDArray[np.float64]

    def __post_init__(self) -> None:
        c = np.asarray(self.control, dtype=np.float64)
        if c.ndim != 3 or c.shape[1] not in (2, 3, 4) or c.shape[2] != 2:
            raise InputError(f"Bezier control points must be (N, K, 2) with K = 2, 3 or 4, got {c.shape}")
        object.__setattr__(self, "control", c)
        object.__setattr__(self, "_power", _power_basis(c))
        object.__setattr__(self, "_legs", np.diff(c, axis=1).transpose(1, 2, 0).copy())  # (K-1, 2, N)

    def __len__(self) -> int:
        return len(self.control)

    @property
    def degree(self) -> int:
        return self.control.shape[1] - 1

    def points(self, curve: NDArray[np.int64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points (n, 2) of curves ``curve`` (n,) at parameters ``t`` (n,) in [0, 1]
        (Horner on the power basis about the first control point)."""
        power = self._power  # type: ignore[attr-defined]  # (K, 2, N): highest power first
        t = np.asarray(t, dtype=np.float64)
        out = np.empty((len(curve), 2))
        for axis in range(2):
            coef = power[:, axis]
            acc = coef[0][curve]
            for row in coef[1:]:
                acc = acc * t + row[curve]
            out[:, axis] = acc
        return out

    def start_points(self) -> NDArray[np.float64]:
        return self.control[:, 0]

    def end_points(self) -> NDArray[np.float64]:
        return self.control[:, -1]

    def normal_curvature(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``|B' x B''| / |B'|`` (N, G) of every curve at parameters ``t`` (G,)."""
        k = self.degree
        if k < 2:
            return np.zeros((len(self), len(t)))
        d1 = k * np.diff(self.control, axis=1)
        d2 = (k - 1) * np.diff(d1, axis=1)
        tt = np.broadcast_to(t, (len(self), len(t)))
        b1 = _bernstein_grid(d1, tt)
        b2 = _bernstein_grid(d2, tt)
        cross = np.abs(b1[..., 0] * b2[..., 1] - b1[..., 1] * b2[..., 0])
        speed = np.hypot(b1[..., 0], b1[..., 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            out = cross / speed
        return np.where(np.isfinite(out), out, 0.0)

    def speed_bound(self) -> NDArray[np.float64]:
        """An upper bound (N,) of ``|B'(t)|``: k x the longest control-polygon leg."""
        legs = np.hypot(*np.moveaxis(np.diff(self.control, axis=1), -1, 0))
        return self.degree * legs.max(axis=1)

    def extrema(
        self, curve: NDArray[np.int64], t0: NDArray, t1: NDArray, direction: NDArray
    ) -> NDArray[np.float64]:
        """Parameters (n, 2) strictly inside (t0, t1) where ``direction . B(t)``
        (direction (n, 2)) is stationary; NaN where there is none."""
        k = self.degree
        out = np.full((len(curve), 2), np.nan)
        if k < 2:
            return out
        legs = self._legs  # type: ignore[attr-defined]  # B' in Bernstein form, up to the factor k
        c = np.stack([leg[0][curve] * direction[:, 0] + leg[1][curve] * direction[:, 1] for leg in legs], axis=1)
        if k == 2:
            with np.errstate(divide="ignore", invalid="ignore"):
                out[:, 0] = c[:, 0] / (c[:, 0] - c[:, 1])
        else:
            a = c[:, 0] - 2 * c[:, 1] + c[:, 2]
            b = 2 * (c[:, 1] - c[:, 0])
            out[:] = _quadratic_roots(a, b, c[:, 0], np.abs(c).sum(axis=1))
        inside = (out > t0[:, None]) & (out < t1[:, None])
        return np.where(inside, out, np.nan)


@dataclass(frozen=True)
class EllipseArcs:
    """Arcs ``c + u cos(theta) + v sin(theta)``, ``theta`` from ``start`` to ``start + sweep``.

    Attributes:
        centre: (N, 2) float, mm.
        u, v: (N, 2) float conjugate semi-axes, mm (``u`` at theta 0, ``v`` at 90 degrees).
        start: (N,) radians.
        sweep: (N,) radians, signed; ``+-2 pi`` for a whole ellipse.
        start_point, end_point: optional (N, 2) exact end points (an SVG arc's
            own), used instead of the computed ones, which differ by rounding.
    """

    centre: NDArray[np.float64]
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    start: NDArray[np.float64]
    sweep: NDArray[np.float64]
    start_point: NDArray[np.float64] | None = None
    end_point: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("centre", "u", "v", "start_point", "end_point"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, dtype=np.float64).reshape(-1, 2))
        for name in ("start", "sweep"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64).reshape(-1))

    def __len__(self) -> int:
        return len(self.centre)

    def _at(self, curve: NDArray[np.int64], theta: NDArray) -> NDArray[np.float64]:
        th = theta[..., None]
        return self.centre[curve] + self.u[curve] * np.cos(th) + self.v[curve] * np.sin(th)

    def points(self, curve: NDArray[np.int64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._at(curve, self.start[curve] + t * self.sweep[curve])

    def start_points(self) -> NDArray[np.float64]:
        if self.start_point is not None:
            return self.start_point
        return self._at(np.arange(len(self)), self.start)

    def end_points(self) -> NDArray[np.float64]:
        if self.end_point is not None:
            return self.end_point
        whole = np.abs(self.sweep) >= 2 * np.pi * (1 - 1e-15)
        end = self._at(np.arange(len(self)), self.start + self.sweep)
        return np.where(whole[:, None], self.start_points(), end)  # a whole ellipse closes exactly

    def normal_curvature(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``|B' x B''| / |B'|`` (N, G) in the parameter t in [0, 1]:
        ``sweep^2 |u x v| / |-u sin + v cos|``."""
        theta = self.start[:, None] + t[None, :] * self.sweep[:, None]
        s, c = np.sin(theta)[..., None], np.cos(theta)[..., None]
        tangent = np.hypot(*np.moveaxis(-self.u[:, None] * s + self.v[:, None] * c, -1, 0))
        area = np.abs(self.u[:, 0] * self.v[:, 1] - self.u[:, 1] * self.v[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            out = (self.sweep**2 * area)[:, None] / tangent
        return np.where(np.isfinite(out), out, 0.0)

    def speed_bound(self) -> NDArray[np.float64]:
        """``|sweep| sqrt(|u|^2 + |v|^2)`` (N,) bounds ``|dB/dt|``."""
        return np.abs(self.sweep) * np.sqrt((self.u**2).sum(axis=1) + (self.v**2).sum(axis=1))

    def extrema(
        self, curve: NDArray[np.int64], t0: NDArray, t1: NDArray, direction: NDArray
    ) -> NDArray[np.float64]:
        """Parameters (n, 3) inside (t0, t1) where ``direction . B`` is stationary:
        ``theta* + k pi`` with ``theta* = atan2(w . v, w . u)``; NaN elsewhere."""
        wu = np.einsum("nd,nd->n", direction, self.u[curve])
        wv = np.einsum("nd,nd->n", direction, self.v[curve])
        star = np.arctan2(wv, wu)
        start, sweep = self.start[curve], self.sweep[curve]
        a, b = start + t0 * sweep, start + t1 * sweep
        low, high = np.minimum(a, b), np.maximum(a, b)
        k0 = np.ceil((low - star) / np.pi)
        theta = star[:, None] + (k0[:, None] + np.arange(3)[None, :]) * np.pi
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (theta - start[:, None]) / sweep[:, None]
        inside = (theta > low[:, None]) & (theta < high[:, None]) & (t > t0[:, None]) & (t < t1[:, None])
        return np.where(inside, t, np.nan)


class _Family(Protocol):
    def __len__(self) -> int: ...
    def points(self, curve: NDArray[np.int64], t: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def start_points(self) -> NDArray[np.float64]: ...
    def end_points(self) -> NDArray[np.float64]: ...
    def normal_curvature(self, t: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def speed_bound(self) -> NDArray[np.float64]: ...
    def extrema(self, curve: NDArray[np.int64], t0: NDArray, t1: NDArray, direction: NDArray) -> NDArray: ...


# ================================================================== chains
@dataclass(frozen=True)
class Chains:
    """Polylines of sampled curves: curve ``i`` is ``points[offsets[i]:offsets[i+1]]``.

    Attributes:
        points: (P, 2) float, mm; each chain starts and ends exactly at its
            curve's end points.
        offsets: (N + 1,) int.
    """

    points: NDArray[np.float64]
    offsets: NDArray[np.int64]

    @property
    def counts(self) -> NDArray[np.int64]:
        """Chords of each curve (N,)."""
        return np.diff(self.offsets) - 1

    def chain(self, i: int) -> NDArray[np.float64]:
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    def segments(self) -> NDArray[np.float64]:
        """All chords (C, 2, 2), curve by curve, in order along each."""
        inner = np.ones(len(self.points), dtype=bool)
        inner[self.offsets[1:] - 1] = False  # the last point of a chain starts no chord
        starts = np.flatnonzero(inner)
        return np.stack([self.points[starts], self.points[starts + 1]], axis=1)

    def chord_curve(self) -> NDArray[np.int64]:
        """The curve (C,) of every chord of :meth:`segments`."""
        return np.repeat(np.arange(len(self.offsets) - 1), self.counts)


def sample_beziers(control: ArrayLike, tol: float) -> Chains:
    """Chords of Bezier curves (N, K, 2) (K = 3 quadratic, 4 cubic) within ``tol``.

    Every point of each curve is within ``tol`` of its chain and every chord
    point within ``tol`` of the curve; see the module docstring.
    """
    return _sample(Beziers(np.asarray(control, dtype=np.float64)), tol)


def sample_arcs(arcs: EllipseArcs, tol: float) -> Chains:
    """Chords of elliptical arcs within ``tol`` (see :func:`sample_beziers`)."""
    return _sample(arcs, tol)


def _sample(family: _Family, tol: float) -> Chains:
    tol = float(tol)
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"curve sampling tolerance must be a positive number, got {tol!r}")
    n = len(family)
    if n == 0:
        return Chains(np.zeros((0, 2)), np.zeros(1, dtype=np.int64))
    curve, t0, t1 = _initial_pieces(family, tol)
    speed = family.speed_bound()
    # first round: the end of a piece is the start of the next one
    starts = family.points(curve, t0)
    last = np.r_[curve[1:] != curve[:-1], True]
    stops = np.r_[starts[1:], starts[:1]]
    stops[last] = family.points(curve[last], t1[last])
    done = _certified(family, curve, t0, t1, tol, speed, (starts, stops))
    for _ in range(_MAX_ROUNDS):
        bad = ~done
        if not bad.any():
            break
        curve, t0, t1 = _halve(curve, t0, t1, bad)
        if len(curve) > MAX_CHORDS:
            raise InputError(
                f"curves need more than {MAX_CHORDS:,} chords at tolerance {tol:g} mm; pass a larger tolerance"
            )
        done = np.repeat(done, np.where(bad, 2, 1))  # the new halves are not certified yet
        todo = np.flatnonzero(~done)
        done[todo] = _certified(family, curve[todo], t0[todo], t1[todo], tol, speed)
    counts = np.bincount(curve, minlength=n)
    offsets = np.concatenate([[0], np.cumsum(counts + 1)]).astype(np.int64)
    points = np.empty((offsets[-1], 2))
    slot = np.arange(len(curve)) + curve  # piece p of curve i starts at point p + i
    points[slot] = family.points(curve, t0)
    points[offsets[:-1]] = family.start_points()
    points[offsets[1:] - 1] = family.end_points()
    return Chains(points, offsets)


def _initial_pieces(family: _Family, tol: float) -> tuple[NDArray[np.int64], NDArray, NDArray]:
    """Pieces (curve, t0, t1) with about ``tol`` of asymptotic chord error each."""
    n = len(family)
    grid = np.linspace(0.0, 1.0, _GRID)
    density = np.sqrt(family.normal_curvature(grid) / (8.0 * _AIM * tol))  # chords per unit parameter
    cumulative = np.concatenate(
        [np.zeros((n, 1)), np.cumsum(0.5 * (density[:, 1:] + density[:, :-1]) * np.diff(grid), axis=1)], axis=1
    )
    total = cumulative[:, -1]
    pieces = np.maximum(1, np.ceil(total * (1 + 1e-9))).astype(np.int64)
    if pieces.sum() > MAX_CHORDS:
        worst = int(np.argmax(pieces))
        raise InputError(
            f"curves need about {int(pieces.sum()):,} chords at tolerance {tol:g} mm "
            f"(curve {worst} alone {int(pieces[worst]):,}); the limit is {MAX_CHORDS:,}: "
            "pass a larger tolerance"
        )
    curve = np.repeat(np.arange(n), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    k = np.arange(len(curve)) - first[curve]  # piece index within its curve
    # invert the cumulative density of each curve at k / pieces of its total
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(total[:, None] > 0, cumulative / total[:, None], grid[None, :])
    keys = (np.arange(n)[:, None] * 2.0 + share).ravel()  # monotone over all curves
    target = curve * 2.0 + k / pieces[curve]
    at = np.clip(np.searchsorted(keys, target, side="right") - 1, 0, keys.size - 2)
    lo, hi = keys[at], keys[at + 1]
    g = np.tile(grid, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(hi > lo, (target - lo) / (hi - lo), 0.0)
    t0 = np.clip(g[at] + np.clip(frac, 0.0, 1.0) * (g[at + 1] - g[at]), 0.0, 1.0)
    t0[k == 0] = 0.0
    t0 = np.where(at % _GRID == _GRID - 1, 1.0, t0)
    last = np.r_[curve[1:] != curve[:-1], True]
    t1 = np.where(last, 1.0, np.r_[t0[1:], 1.0])
    return curve, t0, t1


def _halve(curve: NDArray, t0: NDArray, t1: NDArray, bad: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Split the pieces ``bad`` at their parameter midpoints, keeping the order."""
    repeat = np.where(bad, 2, 1)
    new_curve = np.repeat(curve, repeat)
    lo, hi = np.repeat(t0, repeat), np.repeat(t1, repeat)
    mid = 0.5 * (t0 + t1)
    position = np.cumsum(repeat) - repeat  # first new slot of each old piece
    split = position[bad]
    hi[split] = mid[bad]
    lo[split + 1] = mid[bad]
    return new_curve, lo, hi


def _certified(
    family: _Family,
    curve: NDArray,
    t0: NDArray,
    t1: NDArray,
    tol: float,
    speed: NDArray,
    ends: tuple[NDArray, NDArray] | None = None,
) -> NDArray[np.bool_]:
    """Whether every piece's curve stays within ``tol`` of its chord (P,).

    Exact: the largest normal deviation is at a stationary point of the
    normal coordinate; a curve that projects past either end of the chord
    (checked at the stationary points of the tangential coordinate, which
    smooth pieces do not have) fails. A piece whose arc length (speed bound x
    parameter length) is at most ``2 tol`` passes whatever its shape.
    """
    n = len(curve)
    if ends is None:
        both = family.points(np.concatenate([curve, curve]), np.concatenate([t0, t1]))
        ends = both[:n], both[n:]
    a, d = ends[0], ends[1] - ends[0]
    length = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        along = np.where(length[:, None] > 0, d / length[:, None], 0.0)
    normal = np.column_stack([-along[:, 1], along[:, 0]])
    err = np.zeros(n)
    for t in family.extrema(curve, t0, t1, normal).T:
        at = np.flatnonzero(np.isfinite(t))
        q = family.points(curve[at], t[at]) - a[at]
        np.maximum.at(err, at, np.abs(q[:, 0] * normal[at, 0] + q[:, 1] * normal[at, 1]))
    over = np.zeros(n, dtype=bool)
    slack = _OVERSHOOT * np.maximum(length, tol)
    for t in family.extrema(curve, t0, t1, along).T:
        at = np.flatnonzero(np.isfinite(t))
        q = family.points(curve[at], t[at]) - a[at]
        g = q[:, 0] * along[at, 0] + q[:, 1] * along[at, 1]
        over[at] |= (g < -slack[at]) | (g > length[at] + slack[at])
    ok = (length > 0) & (err <= tol) & ~over
    return ok | (speed[curve] * (t1 - t0) <= 2.0 * tol)


# ============================================================ Bernstein
def _power_basis(control: NDArray[np.float64]) -> NDArray[np.float64]:
    """Power-basis coefficients (K, 2, N) of Bezier curves (N, K, 2) about
    their first control point, highest power first: ``sum_j coef[K-1-j] t^j``."""
    k = control.shape[1] - 1
    rows = [control[:, 0]]
    diff = control - control[:, :1]
    binom = [1.0] * (k + 1)
    for j in range(1, k + 1):  # j-th forward difference, times C(k, j)
        diff = np.diff(diff, axis=1) if j > 1 else np.diff(control, axis=1)
        binom = [b * (k - j + 1) / j for b in binom[:1]]
        rows.append(binom[0] * diff[:, 0])
    return np.stack(rows[::-1]).transpose(0, 2, 1).copy()


def _bernstein_grid(control: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (N, G, 2) of curves ``control`` (N, K, 2) at parameters ``t`` (N, G)."""
    pts = np.broadcast_to(control[:, None], (control.shape[0], t.shape[1], *control.shape[1:])).copy()
    tt = t[:, :, None, None]
    for level in range(control.shape[1] - 1, 0, -1):
        pts = pts[:, :, :level] + tt * (pts[:, :, 1 : level + 1] - pts[:, :, :level])
    return pts[:, :, 0]


def _quadratic_roots(a: NDArray, b: NDArray, c: NDArray, scale: NDArray) -> NDArray[np.float64]:
    """Real roots (n, 2) of ``a t^2 + b t + c``, NaN where none; linear where ``a``
    is negligible against ``scale``."""
    out = np.full((len(a), 2), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        linear = np.abs(a) <= 1e-12 * scale
        out[:, 0] = np.where(linear, -c / b, np.nan)
        disc = b * b - 4 * a * c
        real = ~linear & (disc >= 0)
        root = np.sqrt(np.where(real, disc, 0.0))
        q = -0.5 * (b + np.where(b >= 0, root, -root))
        r1, r2 = q / a, c / q
        out[:, 0] = np.where(real, r1, out[:, 0])
        out[:, 1] = np.where(real, r2, np.nan)
    return out


# ============================================================ SVG arcs
def svg_arc_to_centre(
    p0: ArrayLike,
    p1: ArrayLike,
    rx: ArrayLike,
    ry: ArrayLike,
    rotation_deg: ArrayLike,
    large_arc: ArrayLike,
    sweep_flag: ArrayLike,
) -> EllipseArcs:
    """SVG endpoint arcs to centre form (SVG 1.1 implementation notes F.6.5, F.6.6).

    Args:
        p0, p1: (N, 2) start and end points (distinct), in the arc's own units.
        rx, ry: (N,) radii (nonzero; signs are dropped); scaled up together
            when no ellipse of these radii joins the points.
        rotation_deg: (N,) x-axis rotation, degrees.
        large_arc, sweep_flag: (N,) 0/1 flags; sweep 1 is the direction of
            increasing angle (clockwise on a y-down screen).

    Returns:
        The arcs, ``start_point``/``end_point`` set to ``p0``/``p1``.
    """
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    rx = np.abs(np.asarray(rx, dtype=np.float64).reshape(-1))
    ry = np.abs(np.asarray(ry, dtype=np.float64).reshape(-1))
    phi = np.radians(np.asarray(rotation_deg, dtype=np.float64).reshape(-1))
    fa = np.asarray(large_arc).reshape(-1).astype(bool)
    fs = np.asarray(sweep_flag).reshape(-1).astype(bool)
    cos, sin = np.cos(phi), np.sin(phi)
    hx, hy = 0.5 * (p0[:, 0] - p1[:, 0]), 0.5 * (p0[:, 1] - p1[:, 1])
    x1 = cos * hx + sin * hy  # step 1: the half chord in the ellipse's axes
    y1 = -sin * hx + cos * hy
    lam = (x1 / rx) ** 2 + (y1 / ry) ** 2  # F.6.6: scale the radii up when too small
    grow = np.sqrt(np.maximum(lam, 1.0))
    rx, ry = rx * grow, ry * grow
    num = (rx * ry) ** 2 - (rx * y1) ** 2 - (ry * x1) ** 2
    den = (rx * y1) ** 2 + (ry * x1) ** 2
    coef = np.sqrt(np.maximum(num, 0.0) / den)
    coef = np.where(fa != fs, coef, -coef)
    cx1, cy1 = coef * rx * y1 / ry, -coef * ry * x1 / rx  # step 2
    cx = cos * cx1 - sin * cy1 + 0.5 * (p0[:, 0] + p1[:, 0])  # step 3
    cy = sin * cx1 + cos * cy1 + 0.5 * (p0[:, 1] + p1[:, 1])
    ux, uy = (x1 - cx1) / rx, (y1 - cy1) / ry  # step 4
    vx, vy = (-x1 - cx1) / rx, (-y1 - cy1) / ry
    start = np.arctan2(uy, ux)
    delta = np.arctan2(ux * vy - uy * vx, ux * vx + uy * vy)
    delta = np.where(~fs & (delta > 0), delta - 2 * np.pi, delta)
    delta = np.where(fs & (delta < 0), delta + 2 * np.pi, delta)
    u = np.column_stack([rx * cos, rx * sin])
    v = np.column_stack([-ry * sin, ry * cos])
    return EllipseArcs(np.column_stack([cx, cy]), u, v, start, delta, p0, p1)


def transform_arcs(arcs: EllipseArcs, matrix: ArrayLike) -> EllipseArcs:
    """The arcs under affine maps: ``matrix`` (3, 3) for all or (N, 3, 3), one each."""
    m = np.asarray(matrix, dtype=np.float64)
    m = np.broadcast_to(m, (len(arcs), 3, 3)) if m.ndim == 2 else m
    lin, shift = m[:, :2, :2], m[:, :2, 2]
    move = lambda p: None if p is None else np.einsum("nij,nj->ni", lin, p) + shift  # noqa: E731
    return EllipseArcs(
        move(arcs.centre),
        np.einsum("nij,nj->ni", lin, arcs.u),
        np.einsum("nij,nj->ni", lin, arcs.v),
        arcs.start,
        arcs.sweep,
        move(arcs.start_point),
        move(arcs.end_point),
    )


def arc_polygons(arcs: EllipseArcs) -> NDArray[np.float64]:
    """Control polygons (M, 2, 2) of arcs, for the drawing's extent and its
    shortest strokes: each arc's polyline from its start through its points of
    extreme x and y (those inside the sweep) to its end, legs of length zero
    dropped. A whole circle of radius r gives four legs of r sqrt 2."""
    n = len(arcs)
    if n == 0:
        return np.zeros((0, 2, 2))
    curve = np.arange(n)
    zeros, ones = np.zeros(n), np.ones(n)
    ts = [np.zeros((n, 1)), np.ones((n, 1))]
    for axis in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        ts.append(arcs.extrema(curve, zeros, ones, np.broadcast_to(axis, (n, 2))))
    t = np.sort(np.concatenate(ts, axis=1), axis=1)  # NaN last
    valid = np.isfinite(t)
    rows = np.repeat(curve, t.shape[1])
    pts = arcs.points(rows, np.where(valid, t, 0.0).ravel()).reshape(n, t.shape[1], 2)
    pts[:, 0] = arcs.start_points()
    last = valid.sum(axis=1) - 1
    pts[curve, last] = arcs.end_points()
    legs = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)[valid[:, 1:]]
    return legs[np.any(legs[:, 0] != legs[:, 1], axis=1)]


# ====================================================== facets of curved faces
def triangulate_curved_faces(cp: CreasePattern, curved_edges: ArrayLike) -> CreasePattern:
    """Split every face with a curved edge among its sides into triangles.

    Args:
        cp: the pattern.
        curved_edges: (E,) bool, the edges of ``cp`` that are chords of a curve.

    Returns:
        The pattern with those faces replaced by a constrained Delaunay
        triangulation of their sides (no new vertices; new edges ``F``,
        fold angle 0, appended after the existing ones, whose indices are
        kept). Other faces are kept as they are (first, in their order; the
        triangles follow). A face with islands inside (other components
        drawn within it, touching nothing) is triangulated around them.
        ``metadata["fabkit:curves"]`` = ``{"curved_creases": M/V/U edges from
        curves, "curved_boundary": B/C edges from curves, "facet_edges_added":
        n}``; other metadata as :meth:`CreasePattern.triangulated` keeps it.

    Raises:
        InputError: ``curved_edges`` of the wrong shape.
        InvalidPattern: faces the triangulation cannot follow (never for a
            valid pattern; names the faces).
    """
    mask = np.asarray(curved_edges, dtype=bool).reshape(-1)
    if mask.shape != (cp.num_edges,):
        raise InputError(f"curved_edges has {mask.size} entries for {cp.num_edges} edges")
    letters = cp.edges_assignment[mask]
    summary = {
        "curved_creases": int(np.isin(letters, ["M", "V", "U"]).sum()),
        "curved_boundary": int(np.isin(letters, ["B", "C"]).sum()),
        "facet_edges_added": 0,
    }
    sides = cp.faces_edges
    curved_face = np.where(sides >= 0, mask[np.maximum(sides, 0)], False).any(axis=1)
    chosen = curved_face & (cp.faces_sizes > 3)
    metadata = {
        k: v
        for k, v in cp.metadata.items()
        if not k.startswith(("faces_", "edges_", "vertices_")) and k not in INDEXED_KEYS
    }
    metadata["fabkit:curves"] = summary
    if not chosen.any():
        return cp.with_changes(metadata=metadata)
    triangles = _face_triangles(cp, chosen)
    n_v = cp.num_vertices
    existing = np.sort(cp.edges_vertices, axis=1)
    existing_keys = existing[:, 0] * n_v + existing[:, 1]
    tri_sides = np.sort(np.stack([triangles, np.roll(triangles, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    keys = np.unique(tri_sides[:, 0] * n_v + tri_sides[:, 1])
    new_keys = keys[~np.isin(keys, existing_keys)]
    diagonals = np.column_stack([new_keys // n_v, new_keys % n_v]).astype(np.int64)
    summary["facet_edges_added"] = len(diagonals)
    kept = cp.faces_vertices[~chosen]
    width = max(kept.shape[1] if len(kept) else 3, 3)
    padded = np.full((len(triangles), width), -1, dtype=np.int64)
    padded[:, :3] = triangles
    if len(kept) and kept.shape[1] < width:
        kept = np.pad(kept, ((0, 0), (0, width - kept.shape[1])), constant_values=-1)
    faces = np.vstack([kept, padded]) if len(kept) else padded
    return CreasePattern(
        cp.vertices_coords,
        np.vstack([cp.edges_vertices, diagonals]),
        np.concatenate([cp.edges_assignment, np.full(len(diagonals), "F")]),
        np.concatenate([cp.edges_foldAngle, np.zeros(len(diagonals))]),
        faces,
        frame_unit=cp.frame_unit,
        metadata=metadata,
    )


def _face_triangles(cp: CreasePattern, chosen: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Counter-clockwise triangles (T, 3) covering the faces ``chosen`` (F,).

    One constrained Delaunay triangulation of all of cp's edges (a PSLG, so
    islands and dangling edges inside a face are respected), whose triangles
    are told apart by flood fill across the sides that are not edges; a region
    belongs to the face on its side of the edges it touches.
    """
    import triangle

    used, local = np.unique(cp.edges_vertices, return_inverse=True)
    local = local.reshape(-1, 2)
    coords = cp.vertices_coords[used]
    origin = coords.min(axis=0)
    result = triangle.triangulate({"vertices": coords - origin, "segments": local}, "pQ")
    faces = np.flatnonzero(chosen)
    if len(result["vertices"]) != len(used):
        raise InvalidPattern(
            f"faces {index_list(faces)} cannot be triangulated without new vertices "
            "(edges cross or a vertex lies on an edge)",
            faces=faces,
        )
    tri = used[np.asarray(result["triangles"], dtype=np.int64).reshape(-1, 3)]
    p = cp.vertices_coords
    area2 = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    tri = np.where((area2 < 0)[:, None], tri[:, [0, 2, 1]], tri)
    region = _regions(tri, cp)
    low, high = _region_faces(tri, region, cp)
    wanted = chosen[np.maximum(high, 0)] & (high >= 0) | chosen[np.maximum(low, 0)] & (low >= 0)
    clash = np.flatnonzero(wanted & (low != high))
    if len(clash):
        r = int(clash[0])
        raise InvalidPattern(
            f"faces {int(low[r])} and {int(high[r])} are not separated by edges "
            "(the triangulation of curved faces joins them)",
            faces=(int(low[r]), int(high[r])),
        )
    return tri[wanted[region]]


def _regions(tri: NDArray[np.int64], cp: CreasePattern) -> NDArray[np.int64]:
    """Connected components (T,) of triangles across sides that are not edges of cp."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_t, n_v = len(tri), cp.num_vertices
    a, b = tri, np.roll(tri, -1, axis=1)
    key = (np.minimum(a, b) * n_v + np.maximum(a, b)).ravel()
    existing = np.sort(cp.edges_vertices, axis=1)
    constrained = np.isin(key, existing[:, 0] * n_v + existing[:, 1])
    owner = np.repeat(np.arange(n_t), 3)
    order = np.argsort(key, kind="stable")
    k, o, c = key[order], owner[order], constrained[order]
    pair = (k[1:] == k[:-1]) & ~c[1:]
    graph = coo_matrix((np.ones(pair.sum()), (o[:-1][pair], o[1:][pair])), shape=(n_t, n_t))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _region_faces(
    tri: NDArray[np.int64], region: NDArray[np.int64], cp: CreasePattern
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The least and greatest face of cp (R,) that each region touches from
    its side of cp's edges (the two agree for a face); -1 for none."""
    n_v = cp.num_vertices
    a, b = tri.ravel(), np.roll(tri, -1, axis=1).ravel()
    owner = np.repeat(region, 3)
    ev = cp.edges_vertices
    side_key = a * n_v + b
    faces = np.full(len(side_key), -1, dtype=np.int64)
    for column, keys in ((0, ev[:, 0] * n_v + ev[:, 1]), (1, ev[:, 1] * n_v + ev[:, 0])):
        # a triangle (counter-clockwise) running an edge forward lies on its left
        order = np.argsort(keys)
        at = np.clip(np.searchsorted(keys, side_key, sorter=order), 0, len(order) - 1)
        hit = keys[order[at]] == side_key
        faces[hit] = cp.edges_faces[order[at[hit]], column]
    n_r = int(region.max()) + 1 if len(region) else 0
    known = faces >= 0
    high = np.full(n_r, -1, dtype=np.int64)
    np.maximum.at(high, owner[known], faces[known])
    low = np.full(n_r, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(low, owner[known], faces[known])
    low[high < 0] = -1
    return low, high

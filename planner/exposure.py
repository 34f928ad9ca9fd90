"""Closed-form radar exposure of straight edges (thesis eq. 3.9 and the formula below it; SPEC 4.2).

For an edge w0 -> w1 of length L and a radar h, the exposure is the integral over the
edge's *arc length* of 1 / ||h - p||^4::

    I(h, w0, w1) = L * int_0^1 ds / ||h - (w0 + s (w1 - w0))||^4
                 = 1 / (2 b^2 L^3) [ (1-a)/((1-a)^2+b^2) + atan((1-a)/b)/b
                                     + a/(a^2+b^2) + atan(a/b)/b ]

with a, b the thesis's along-track / cross-track coordinates of the radar in units of L.
The thesis's threat cost is (rho / v) * I, so a path's threat is (rho / v) * T_P with
T_P = sum over edges and radars of power_h * I.

Numerics (deviation from the printed form, same value): in arc-length coordinates the
radar's foot on the edge's line is the origin, the edge spans [x0, x1] and r = b L is the
cross-track distance; the antiderivative of (x^2 + r^2)^-2 is
F(x) = x / (2 r^2 (x^2 + r^2)) + atan(x / r) / (2 r^3).

* foot inside the edge (x0 < 0 < x1): I = F(x1) + F(-x0), a sum of positive terms;
  r = 0 there means the radar is on the edge -> +inf (a forbidden edge);
* foot outside the edge (both ends on one side, 0 <= n = |near end| < f = |far end|):
  the printed form subtracts two O(1/r^3) numbers whose difference is O(1/n^3) -
  catastrophic cancellation as b -> 0 (radar nearly collinear with the edge).  We use the
  tail Q(x) = int_x^inf (t^2 + r^2)^-2 dt = (atan(t) - t/(1+t^2)) / (2 r^3), t = r / x,
  evaluated for t < 0.25 by its series (1/x^3) sum_k (-1)^k (k+1)/(2k+3) t^(2k), and
  I = Q(n) - Q(f) when n > r, I = F(f) - F(n) otherwise (no cancellation in either).

Never NaN: a radar on an edge (including an endpoint) gives +inf.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_exposure", "edge_exposure_matrix", "segment_integral"]

_SERIES_T = 0.25  # use the tail series below this t = r / x
_SERIES_K = 14  # 0.25^28 ~ 1.4e-17: full double precision
_SERIES_COEF = np.array([(-1) ** k * (k + 1) / (2 * k + 3) for k in range(_SERIES_K)])


def _antiderivative(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """F(x) = int_0^x (t^2 + r^2)^-2 dt for x >= 0, r > 0 (no cancellation: positive terms)."""
    r2 = r * r
    return x / (2.0 * r2 * (x * x + r2)) + np.arctan2(x, r) / (2.0 * r2 * r)


def _tail(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Q(x) = int_x^inf (t^2 + r^2)^-2 dt for x > 0, r >= 0 (series for r << x)."""
    t = r / x
    out = np.empty_like(t)
    small = t < _SERIES_T
    ts, xs = t[small], x[small]
    t2 = ts * ts
    acc = np.full_like(t2, _SERIES_COEF[-1])
    for c in _SERIES_COEF[-2::-1]:  # Horner
        acc = acc * t2 + c
    out[small] = acc / (xs * xs * xs)
    big = ~small
    tb, rb = t[big], r[big]
    out[big] = (np.arctan(tb) - tb / (1.0 + tb * tb)) / (2.0 * rb * rb * rb)
    return out


def segment_integral(x0: np.ndarray, x1: np.ndarray, r: np.ndarray) -> np.ndarray:
    """int_{x0}^{x1} dx / (x^2 + r^2)^2 for x0 <= x1, r >= 0, broadcast; +inf if the origin
    (the radar's foot at r = 0) lies in [x0, x1]."""
    x0, x1, r = np.broadcast_arrays(np.asarray(x0, float), np.asarray(x1, float), np.asarray(r, float))
    shape = x0.shape
    x0, x1, r = x0.ravel(), x1.ravel(), r.ravel()
    out = np.empty(x0.shape)
    inside = (x0 < 0.0) & (x1 > 0.0)
    # same side: mirror to 0 <= near < far
    pos = x0 >= 0.0
    near = np.where(pos, x0, -x1)
    far = np.where(pos, x1, -x0)
    # inside: F(x1) + F(-x0); r = 0 there means the radar is on the edge
    m = inside & (r > 0.0)
    out[m] = _antiderivative(x1[m], r[m]) + _antiderivative(-x0[m], r[m])
    out[inside & (r == 0.0)] = np.inf
    # outside, near end farther than r: difference of tails; else difference of F
    outside = ~inside
    m = outside & (near > r)
    out[m] = _tail(near[m], r[m]) - _tail(far[m], r[m])
    m = outside & (near <= r) & (r > 0.0)
    out[m] = _antiderivative(far[m], r[m]) - _antiderivative(near[m], r[m])
    out[outside & (near <= r) & (r == 0.0)] = np.inf  # radar at an endpoint
    return np.maximum(out, 0.0).reshape(shape)


def edge_exposure_matrix(p0_km: np.ndarray, p1_km: np.ndarray, radars_km: np.ndarray) -> np.ndarray:
    """Exposure I[e, h] = arc-length integral of 1/||h - p||^4 over edge e (formula below 3.9).

    p0_km, p1_km: (E, 2) edge endpoints; radars_km: (R, 2).  Returns (E, R), km^-3.
    A zero-length edge has zero exposure unless a radar sits on it (then +inf).
    """
    p0 = np.asarray(p0_km, dtype=float)
    p1 = np.asarray(p1_km, dtype=float)
    h = np.asarray(radars_km, dtype=float)
    if p0.ndim != 2 or p0.shape[1] != 2 or p1.shape != p0.shape:
        raise ValueError(f"expected p0_km and p1_km of shape (E, 2), got {p0.shape} and {p1.shape}")
    if h.ndim != 2 or h.shape[1] != 2:
        raise ValueError(f"expected radars_km of shape (R, 2), got {h.shape}")
    if not (np.isfinite(p0).all() and np.isfinite(p1).all() and np.isfinite(h).all()):
        raise ValueError("edge endpoints and radar positions must be finite")
    u = p1 - p0  # (E, 2)
    length = np.hypot(u[:, 0], u[:, 1])  # (E,)
    safe = np.where(length > 0.0, length, 1.0)
    e_hat = u / safe[:, None]
    d = h[None, :, :] - p0[:, None, :]  # (E, R, 2)
    along = d[..., 0] * e_hat[:, None, 0] + d[..., 1] * e_hat[:, None, 1]  # foot position from p0
    cross = np.abs(d[..., 0] * e_hat[:, None, 1] - d[..., 1] * e_hat[:, None, 0])
    out = segment_integral(-along, length[:, None] - along, cross)
    zero = length == 0.0
    if zero.any():
        at = np.hypot(d[zero, :, 0], d[zero, :, 1]) == 0.0
        out[zero] = np.where(at, np.inf, 0.0)
    return out


def edge_exposure(p0_km, p1_km, radars_km, power=None, *, chunk: int = 4096) -> np.ndarray:
    """Per-edge exposure T_e = sum_h power_h * I[e, h], shape (E,), computed in edge chunks
    so that (E x R) temporaries stay small for large radar fields."""
    p0 = np.asarray(p0_km, dtype=float)
    p1 = np.asarray(p1_km, dtype=float)
    h = np.asarray(radars_km, dtype=float)
    w = np.ones(len(h)) if power is None else np.asarray(power, dtype=float)
    if w.shape != (len(h),):
        raise ValueError(f"expected power of shape ({len(h)},), got {w.shape}")
    if p0.ndim != 2 or p0.shape[1] != 2:
        raise ValueError(f"expected p0_km of shape (E, 2), got {p0.shape}")
    out = np.empty(len(p0))
    step = max(1, chunk * 64 // max(len(h), 1))
    for i in range(0, len(p0), step):
        m = edge_exposure_matrix(p0[i:i + step], p1[i:i + step], h)
        with np.errstate(invalid="ignore"):
            out[i:i + step] = np.where(np.isinf(m).any(axis=1), np.inf, m @ w)
    return out

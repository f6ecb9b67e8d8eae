"""Eq. (3) of the paper written out again for the tests, independently of
controller/ssgfpt.py: g, h and h⁻¹ as the paper defines them, F as their
composition, x* by plain bisection and fixed points counted by a sign scan.

It shares no code with the controller, so a wrong constant there (a sigmoid's
stretch, the shift (Kc + Jc)/2) makes the two disagree.
"""

from __future__ import annotations

import math


def stretch(Kc: float, Jc: float) -> float:
    """s = 1 + (Kc + Jc)/2 of eq. (3b)."""
    return 1.0 + (Kc + Jc) / 2.0


def g(x: float, Kc: float) -> float:
    """Eq. (3a)."""
    return math.tanh(x) - Kc


def h(x: float, Kc: float, Dc: float, Jc: float) -> float:
    """Eq. (3b)."""
    s = stretch(Kc, Jc)
    return s * math.tanh((x - Dc) / s) - (Kc + Jc) / 2.0


def h_inverse(y: float, Kc: float, Dc: float, Jc: float) -> float:
    """Solve h(x) = y for x: tanh((x - Dc)/s) = (y + (Kc + Jc)/2)/s."""
    s = stretch(Kc, Jc)
    return Dc + s * math.atanh((y + (Kc + Jc) / 2.0) / s)


def F(x: float, Kc: float, Dc: float, Jc: float) -> float:
    """Eq. (3d): x_{n+1} = h⁻¹(g(x_n))."""
    return h_inverse(g(x, Kc), Kc, Dc, Jc)


def F_bounds(Kc: float, Dc: float, Jc: float) -> tuple[float, float]:
    """F maps R into (h⁻¹(-1 - Kc), h⁻¹(1 - Kc)): the images of g's range ends."""
    return h_inverse(-1.0 - Kc, Kc, Dc, Jc), h_inverse(1.0 - Kc, Kc, Dc, Jc)


def bisect_fixed_point(Kc: float, Dc: float, Jc: float) -> float:
    """x* with F(x*) = x*, by bisection of F(x) - x over F's bounds (positive at the
    lower end, negative at the upper), down to adjacent floats."""
    lo, hi = F_bounds(Kc, Dc, Jc)
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return mid
        if F(mid, Kc, Dc, Jc) - mid > 0.0:
            lo = mid
        else:
            hi = mid


def count_fixed_points(Kc: float, Dc: float, Jc: float, samples: int = 20_000) -> int:
    """Sign changes of F(x) - x on a uniform grid strictly inside F's bounds (every
    fixed point lies there); a grid this fine separates roots further apart than
    (hi - lo)/samples."""
    lo, hi = F_bounds(Kc, Dc, Jc)
    signs = []
    for i in range(1, samples):
        x = lo + (hi - lo) * i / samples
        residual = F(x, Kc, Dc, Jc) - x
        if residual != 0.0:
            signs.append(residual > 0.0)
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)

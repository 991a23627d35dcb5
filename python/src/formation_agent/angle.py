"""Angle helpers of the conventions of docs/model.md, computed as `plant::angle` computes them.

Every function here does the floating-point operations of its Rust twin in the same order, with
the same C library (`math.sin`, `math.fmod` and the others call the system libm, as Rust's `f64`
methods do), so that the results are bit for bit Rust's.
"""

import math

PI = math.pi
TAU = 2.0 * math.pi
_RADS_PER_DEG = math.pi / 180.0


def wrap(a: float) -> float:
    """The angle `a` (rad) mapped into `(-pi, pi]`, as `plant::wrap`.

    Rust's `a.rem_euclid(TAU)` is `fmod` plus `TAU` when negative; Python's `%` differs on the
    sign of a zero result, so `math.fmod` is used.
    """
    w = math.fmod(a, TAU)
    if w < 0.0:
        w = w + TAU
    if w > PI:
        return w - TAU
    return w


def sgn(x: float) -> float:
    """Sign with `sgn(0) = 0` (docs/model.md, Conventions); NaN gives 0, as in Rust."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


def to_radians(deg: float) -> float:
    """Degrees to radians, as Rust's `f64::to_radians` (one multiplication by `pi / 180`)."""
    return deg * _RADS_PER_DEG

"""The radial-basis-function network of eqs. (13)-(14) (docs/model.md §5), as `agents::rbf`."""

import math
from dataclasses import dataclass

INPUT_DIM = 4
"""Dimension of the network input `x = [e_c1; e_c2; v_c'; w_c']`."""


@dataclass(frozen=True)
class RbfSettings:
    """Shape of the RBF network (scenario `[rbf]`); the defaults are docs/model.md §5's."""

    units: int = 7
    """Number of Gaussian units."""
    centre_min: float = -5.0
    """`s` of the first centre `c_1 = s (1, 1, 1, 1)`."""
    centre_max: float = 5.0
    """`s` of the last centre; the others are evenly spaced between."""
    width: float = 8.0
    """Width `b` of every unit."""


def dot(w: list[float], h: list[float]) -> float:
    """`W . H`, the output of one network, eq. (14).

    Added left to right from -0.0, as Rust's `Iterator::sum` of `f64` does; not Python's `sum`
    (it starts from the integer 0 and, from Python 3.12 on, compensates the rounding).
    """
    acc = -0.0
    for a, b in zip(w, h, strict=True):
        acc += a * b
    return acc


class RbfLayer:
    """The Gaussian layer `H_k(x) = exp(-|x - c_k|^2 / (2 b^2))`, eq. (13), centres
    `c_k = s_k (1, 1, 1, 1)`."""

    def __init__(self, s: RbfSettings) -> None:
        n = s.units
        if n < 1:
            raise ValueError(f"rbf.units: must be >= 1 (got {n})")
        if n == 1:
            self.centres = [0.5 * (s.centre_min + s.centre_max)]
        else:
            self.centres = [
                s.centre_min + float(k) * (s.centre_max - s.centre_min) / float(n - 1)
                for k in range(n)
            ]
        self.two_b_squared = 2.0 * s.width * s.width

    def __len__(self) -> int:
        return len(self.centres)

    def activate(self, x: list[float]) -> list[float]:
        """`H(x)`, one value per unit."""
        out = []
        for c in self.centres:
            dist2 = -0.0
            for xi in x:
                dist2 += (xi - c) * (xi - c)
            out.append(math.exp(-dist2 / self.two_b_squared))
        return out

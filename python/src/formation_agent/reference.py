"""The virtual reference robot of docs/model.md §2, owned by a leader's controller, as
`agents::reference`."""

import math
from dataclasses import dataclass
from typing import Optional

from .angle import to_radians


@dataclass(frozen=True)
class Piece:
    """One piece of a piecewise-constant signal: `value` while `t < until` (or `t <= until` when
    `inclusive`), up to the next piece."""

    value: float
    until: Optional[float] = None
    inclusive: bool = False


Schedule = tuple[Piece, ...]


def value_at(schedule: Schedule, t: float) -> float:
    """The value of `schedule` at `t`, with the inequalities as the pieces state them."""
    for p in schedule:
        if p.until is None:
            return p.value
        if t < p.until or (p.inclusive and t == p.until):
            return p.value
    return schedule[-1].value if schedule else 0.0


@dataclass(frozen=True)
class ReferencePose:
    """`q_r = (x_r, y_r, theta_r)`, in m and rad."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class ReferenceSpec:
    """How the reference moves (scenario `[reference]`).

    `mode = "turn-rate"`: `theta_r` integrates `w_r = turn_rate(t)`, the position follows the
    exact arc (the s-curve). `mode = "heading"`: `theta_r(t) = heading_deg(t)` (in degrees),
    `w_r = 0`, the position advances by `h v_r(t_k) e(theta_r(t_k))` (the right angle).
    """

    mode: str
    speed: Schedule
    turn_rate: Schedule = ()
    heading_deg: Schedule = ()

    def velocity(self, t: float) -> tuple[float, float]:
        """`(v_r(t), w_r(t))`, in m/s and rad/s."""
        if self.mode == "turn-rate":
            return value_at(self.speed, t), value_at(self.turn_rate, t)
        return value_at(self.speed, t), 0.0

    def start(self) -> ReferencePose:
        """The pose at `t = 0`: the origin, heading 0 (or the schedule's heading at 0)."""
        theta = 0.0 if self.mode == "turn-rate" else to_radians(value_at(self.heading_deg, 0.0))
        return ReferencePose(0.0, 0.0, theta)

    def advance(self, q: ReferencePose, t_k: float, t_next: float, h: float) -> ReferencePose:
        """The pose at `t_next = t_{k+1}` from the one at `t_k`, with `v_r(t_k)` and `w_r(t_k)`
        held."""
        v, w = self.velocity(t_k)
        if self.mode == "turn-rate":
            theta = q.theta + w * h
            if w == 0.0:
                return ReferencePose(
                    q.x + v * h * math.cos(q.theta), q.y + v * h * math.sin(q.theta), theta
                )
            # Exact arc of radius v / w.
            return ReferencePose(
                q.x + v / w * (math.sin(theta) - math.sin(q.theta)),
                q.y - v / w * (math.cos(theta) - math.cos(q.theta)),
                theta,
            )
        return ReferencePose(
            q.x + h * v * math.cos(q.theta),
            q.y + h * v * math.sin(q.theta),
            to_radians(value_at(self.heading_deg, t_next)),
        )

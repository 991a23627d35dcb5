"""What a controller sees and answers each tick, and the base class of every Python law.

The shapes are those of the Rust `agents::Controller` trait: an observation in (own pose and
velocities, and for a follower what it knows of its leader), voltages and diagnostics out.
"""

import math
from dataclasses import dataclass
from typing import Any, Optional, Union


@dataclass(frozen=True)
class Own:
    """What a robot measures of itself at tick `k`, exactly: axle-midpoint pose, body
    velocities."""

    x: float
    """`x`, in m."""
    y: float
    """`y`, in m."""
    theta: float
    """Heading `theta` (unwrapped), in rad."""
    v: float
    """Linear velocity `v`, in m/s."""
    w: float
    """Angular velocity `w`, in rad/s."""


@dataclass(frozen=True)
class LeaderObservation:
    """What a follower knows of its leader at tick `k`: its own sensing of it, and what the
    leader shared over the link (Assumptions 2-3)."""

    separation: float
    """Separation `l_ij` (leader axle midpoint to follower front point), in m."""
    bearing: float
    """Bearing `psi_ij` of the follower in the leader's frame, in rad, in `(-pi, pi]`."""
    v: float
    """The leader's measured linear velocity `v_i`, in m/s."""
    w: float
    """The leader's measured angular velocity `w_i`, in rad/s."""
    theta: float
    """The leader's measured heading `theta_i` (unwrapped), in rad."""
    leader: int = 0
    """The leader's robot id."""


@dataclass(frozen=True)
class Observation:
    """Everything a controller receives at tick `k`."""

    tick: int
    """Tick `k`."""
    t: float
    """`t_k = k h`, in s."""
    robot: int
    """This robot's id."""
    own: Own
    """The robot's own measurement."""
    leader: Optional[LeaderObservation] = None
    """For a follower, what it knows of its leader; None for a robot without one."""


@dataclass(frozen=True)
class Output:
    """A controller's answer at tick `k`: `u_k = [u_r; u_l]` in V and diagnostics for the logs
    (`e` goes to trajectory.csv; `w1_norm`, `w2_norm`, `rho_hat` to adaptation.csv). A
    diagnostic left `None` is not produced by the law: its cells stay empty in the logs."""

    u_r: float
    """Right motor voltage, in V."""
    u_l: float
    """Left motor voltage, in V."""
    e: Optional[tuple[float, float, float]] = None
    """The law's errors `e1, e2, e3` (m, m, rad)."""
    vc: Optional[tuple[float, float]] = None
    """The velocity command `V_c = [v_c; w_c]`, in m/s and rad/s."""
    w1_norm: Optional[float] = None
    """`|W1_hat|_2` after this tick (an adaptive law reports all three estimates or none)."""
    w2_norm: Optional[float] = None
    """`|W2_hat|_2` after this tick."""
    rho_hat: Optional[float] = None
    """`rho_hat` after this tick."""


StepResult = Union[Output, tuple[float, float]]
"""What `Controller.step` may return: an `Output`, or just `(u_r, u_l)`."""


class ControllerError(Exception):
    """A controller that cannot act at a tick (say, a follower law stepped without a leader)."""


class Controller:
    """A robot's control law, written in Python.

    The runtime calls `step` once per tick, in tick order: it computes `u_k` from the
    observation of tick `k`, then advances the law's own state to `k + 1` (docs/model.md §7,
    steps 2 and 3). An exception raised by `step` ends the agent with exit code 1 and a message
    naming the robot and the tick.
    """

    law = "python"
    """The law's name, for messages."""

    def step(self, obs: Observation) -> StepResult:
        """`u_k` (and optionally diagnostics) for the observation of tick `k`."""
        raise NotImplementedError(f"{type(self).__name__}.step")


class OutputError(TypeError):
    """A `step` result that cannot be sent: not an `Output` or tuple, or a field that is not a
    number. `problem` says what is wrong (`is not a number`), `detail` which field and value
    (`u_r = 'x' (TypeError: must be real number, not str)`)."""

    def __init__(self, problem: str, detail: str) -> None:
        super().__init__(f"{problem}: {detail}")
        self.problem = problem
        self.detail = detail


def _number(name: str, value: Any) -> float:
    try:
        math.isfinite(value)  # a real number (int, float, numpy's), never a string
        return float(value)
    except (TypeError, ValueError) as e:
        raise OutputError(
            "is not a number", f"{name} = {value!r} ({type(e).__name__}: {e})"
        ) from None


def _numbers(name: str, value: Any, n: int) -> Optional[tuple[float, ...]]:
    if value is None:
        return None
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    if len(items) != n:
        raise OutputError(f"is not {n} numbers", f"{name} = {value!r}")
    return tuple(_number(f"{name}[{i}]", x) for i, x in enumerate(items))


def as_output(result: StepResult) -> Output:
    """A `step` result as an `Output` of plain floats; refuses anything else with an
    `OutputError` naming the field and its value."""
    if isinstance(result, tuple) and len(result) == 2:
        return Output(_number("u_r", result[0]), _number("u_l", result[1]))
    if not isinstance(result, Output):
        raise OutputError(
            "is not an Output or a (u_r, u_l) tuple",
            f"Controller.step returned {type(result).__name__} {result!r}",
        )
    e = _numbers("e", result.e, 3)
    vc = _numbers("vc", result.vc, 2)
    optional = {}
    for name in ("w1_norm", "w2_norm", "rho_hat"):
        value = getattr(result, name)
        optional[name] = None if value is None else _number(name, value)
    out = Output(
        _number("u_r", result.u_r),
        _number("u_l", result.u_l),
        e=e,  # type: ignore[arg-type]
        vc=vc,  # type: ignore[arg-type]
        **optional,
    )
    return result if out == result else out


__all__ = [
    "Controller",
    "ControllerError",
    "LeaderObservation",
    "Observation",
    "Output",
    "OutputError",
    "Own",
    "StepResult",
    "as_output",
]

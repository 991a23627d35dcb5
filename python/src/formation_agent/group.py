"""Vectorised group controllers: one Python object steers every robot of an agent process
(`--robot ID` once per robot), seeing the group's measurements as numpy arrays that view the
frame sample's shared memory, and answering the group's voltages as one `(n, 2)` array.

The arrays' dtypes are derived from the generated ctypes mirrors of `bus` (`MEASUREMENT_DTYPE` is
`numpy.dtype(bus.RobotMeasurement)`: the same field names, offsets and size, which
tests/test_group.py checks against `bus.LAYOUT`), so the layout has one home, bus-types.

A `GroupController` may be a plain per-robot loop or numpy over the group; the runtime gives it
a `GroupFrame` per tick and sends a command for every active robot from its `GroupOutput`.
"""

import ctypes
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import bus
from .link import ReferenceSample

MEASUREMENT_DTYPE = np.dtype(bus.RobotMeasurement)
"""One robot's entry of the measurement frame (`bus.RobotMeasurement`) as a numpy structured
dtype: fields `active`, `has_leader`, `leader`, `next_leader`, `owner_pid`, `x_m`, `y_m`,
`theta_rad`, `v_mps`, `w_radps`, `separation_m`, `bearing_rad` (docs/protocol.md)."""

COMMAND_DTYPE = np.dtype(bus.Command)
"""One robot's `bus.Command` as a numpy structured dtype, for a group's commands written
straight into the loaned sample."""


def view(address: int, count: int, dtype: np.dtype = MEASUREMENT_DTYPE, writeable: bool = False):
    """The `count` elements of `dtype` at `address` as a numpy array over that memory, without
    copying. Read-only unless `writeable`: a subscriber's samples are mapped read-only, and a
    write through a writeable view of one would crash the process."""
    raw = (ctypes.c_char * (count * dtype.itemsize)).from_address(address)
    arr = np.frombuffer(raw, dtype=dtype, count=count)
    arr.flags.writeable = writeable
    return arr


def slice_view(entries: Any, dtype: np.dtype = MEASUREMENT_DTYPE) -> np.ndarray:
    """An `iceoryx2.Slice` of a received sample as a read-only numpy array over its memory."""
    return view(entries.as_ptr(), entries.len(), dtype)


def rows(frame: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """The entries of robots `ids` of a frame view: a view (no copy) when the ids are
    consecutive and increasing, else a copy gathered by index."""
    n = len(ids)
    if n and ids[0] >= 0 and np.array_equal(ids, np.arange(ids[0], ids[0] + n)):
        return frame[ids[0] : ids[0] + n]
    return frame[ids]


@dataclass(frozen=True)
class GroupFrame:
    """What a group controller sees at tick `k`: for each robot `i` of the group (in the order
    of the `--robot` flags) its entry of the frame and, for a follower, what its leader shared
    over the (simulated) link. Arrays are indexed by `i`; a robot not active in the tick (not yet
    admitted, or left) has `active[i] == False` and gets no command."""

    tick: int
    """Tick `k`."""
    t: float
    """`t_k = k h`, in s."""
    robots: np.ndarray
    """The robots' ids, `(n,)` int."""
    active: np.ndarray
    """Whether robot `i` is in the tick, `(n,)` bool."""
    frame: np.ndarray
    """The whole frame, every robot of the run indexed by id, a read-only view of the sample's
    memory (`MEASUREMENT_DTYPE`): valid only during `step`."""
    own: np.ndarray
    """The group's entries, `(n,)` of `MEASUREMENT_DTYPE` (`own["x_m"]`, `own["separation_m"]`,
    ...): a view of the frame when the ids are consecutive, else a copy."""
    has_leader: np.ndarray
    """Whether robot `i` follows a leader this tick, `(n,)` bool."""
    leader: np.ndarray
    """Its leader's id (`bus.NO_ROBOT` without), `(n,)` int."""
    leader_v: np.ndarray
    """The leader's shared linear velocity `v_i`, m/s, `(n,)` (NaN without a leader)."""
    leader_w: np.ndarray
    """The leader's shared angular velocity `w_i`, rad/s, `(n,)` (NaN without a leader)."""
    leader_theta: np.ndarray
    """The leader's shared heading `theta_i`, rad, `(n,)` (NaN without a leader)."""


@dataclass(frozen=True)
class GroupOutput:
    """A group controller's answer: `u[i] = (u_r, u_l)` in V for robot `i`, and optional
    diagnostics for the logs (None: not produced, empty cells), as `Output` per robot."""

    u: Any
    """`(n, 2)` voltages, in V."""
    e: Any = None
    """`(n, 3)` errors `e1, e2, e3` (m, m, rad)."""
    vc: Any = None
    """`(n, 2)` velocity commands `V_c`, in m/s and rad/s."""
    w1_norm: Any = None
    """`(n,)` `|W1_hat|_2` (an adaptive law reports all three estimates or none)."""
    w2_norm: Any = None
    """`(n,)` `|W2_hat|_2`."""
    rho_hat: Any = None
    """`(n,)` `rho_hat`."""


GroupResult = Union[GroupOutput, Any]
"""What `GroupController.step` may return: a `GroupOutput`, or just the `(n, 2)` voltages."""


class GroupController:
    """The controller of every robot of a group, written in Python (numpy or not).

    The runtime calls `step` once per tick, in tick order, with the group's `GroupFrame`; it
    computes `u_k` of every active robot, then advances its state to `k + 1`. An exception raised
    by `step` ends the agent with exit code 1 and a message naming the tick.
    """

    law = "python-group"
    """The law's name, for messages."""

    def step(self, frame: GroupFrame) -> GroupResult:
        """The voltages of tick `k` (and optionally diagnostics), one row per robot."""
        raise NotImplementedError(f"{type(self).__name__}.step")

    def reference_samples(self, tick: int) -> Optional[Sequence[Optional[ReferenceSample]]]:
        """For a law that owns the root's reference: each robot's own sample of tick `tick` to
        share (None: relay the newest heard). By default every robot relays."""
        return None


def as_group_output(result: GroupResult, n: int) -> GroupOutput:
    """A `step` result as a `GroupOutput` of float arrays of the right shapes; a `ValueError`
    names the field and the shape found otherwise."""
    if not isinstance(result, GroupOutput):
        result = GroupOutput(u=result)

    def shaped(name: str, value: Any, shape: tuple[int, ...]) -> Optional[np.ndarray]:
        if value is None:
            return None
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name} is not numbers ({type(e).__name__}: {e})") from None
        if arr.shape != shape:
            raise ValueError(f"{name} has shape {arr.shape}, not {shape}")
        return arr

    out = GroupOutput(
        u=shaped("u", result.u, (n, 2)),
        e=shaped("e", result.e, (n, 3)),
        vc=shaped("vc", result.vc, (n, 2)),
        w1_norm=shaped("w1_norm", result.w1_norm, (n,)),
        w2_norm=shaped("w2_norm", result.w2_norm, (n,)),
        rho_hat=shaped("rho_hat", result.rho_hat, (n,)),
    )
    if out.u is None:
        raise ValueError("u is None: the voltages are needed")
    return out


__all__ = [
    "COMMAND_DTYPE",
    "MEASUREMENT_DTYPE",
    "GroupController",
    "GroupFrame",
    "GroupOutput",
    "as_group_output",
    "rows",
    "slice_view",
    "view",
]

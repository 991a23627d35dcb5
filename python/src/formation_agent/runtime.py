"""One robot's agent over iceoryx2, as the Rust `agent_runtime` (agents/runtime/src/ports.rs)
runs it, with a Python `Controller`: docs/protocol.md is the contract.

Before its first hello the agent creates every port: the frame subscriber, its leader's share
subscriber, its command and share publishers, and in block mode its listeners and notifiers
(every service has `history_size` 0, so the hello promises the plant that the agent will see
the next frame). Then, per frame of tick `k`:

1. a frame with `FRAME_STOP` ends the agent (exit 0); a frame whose slot is inactive is skipped
   before admission, and ends the agent after it (the robot left);
2. it follows the plant's view of its leader (subscribing one tick ahead to `next_leader`);
3. it publishes its own `Share` of tick `k` first, then, for a follower, waits for its leader's
   share of tick `k` and passes it through the simulated link (scenario `[link]`);
4. it steps the controller and publishes the `Command` of tick `k` (notifying in block mode).

Hellos repeat every 50 ms until the robot is active in a frame. SIGINT and SIGTERM end the agent
with exit 0; a plant that goes away ends it with exit 1; so does a controller that raises.
"""

import ctypes
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import iceoryx2 as iox2

from . import bus
from .controller import (
    Controller,
    LeaderObservation,
    Observation,
    OutputError,
    Own,
    as_output,
)
from .link import LinkReceiver, LinkSettings, ReferenceSample, Share
from .wait import Waiter, WaitMode

HELLO_EVERY = 0.050
"""Seconds between two hellos of an agent not yet in a frame."""
DEAD_NODE_SWEEP = 1.0
"""Seconds between two sweeps of the measurement service's dead nodes, while idle."""


class Stopped(Exception):
    """The run ended normally for this agent: the stop frame, its removal, a signal."""


class Refused(Exception):
    """Another process answers for one of this process's robots (its hello came first; the
    frame's `owner_pid` names it): this one is a stray, sent no share and no command, and exits
    with `bus.AgentExit.REFUSED`, as the Rust agent does."""


class AgentFailed(Exception):
    """The agent cannot go on (exit 1); the message says why, naming the tick if there is one."""


@dataclass(frozen=True)
class Slot:
    """This robot's slot of one frame, copied out of the sample."""

    tick: int
    t: float
    flags: int
    active: bool
    owner_pid: int
    has_leader: bool
    leader: int
    next_leader: int
    own: Own
    separation: float
    bearing: float


def _open_pubsub(node: Any, name: str, payload: Any, header: Optional[type] = None) -> Any:
    """Opens pub-sub service `name` of `payload` (a type, or `iox2.Slice[type]`) with user
    header `header`, if any, requiring the schema attribute."""
    verifier = iox2.AttributeVerifier.new().require(
        iox2.AttributeKey.new(bus.SCHEMA_KEY), iox2.AttributeValue.new(bus.SCHEMA_VALUE)
    )
    try:
        builder = node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(payload)
        if header is not None:
            builder = builder.user_header(header)
        return builder.open_with_attributes(verifier)
    except iox2.PublishSubscribeOpenError as e:
        reason = e.args[0] if e.args else repr(e)
        if "DoesNotExist" in str(reason):
            raise AgentFailed(
                f"service `{name}` does not exist: "
                "is an orchestrator running this simulation (`--sim`)?"
            ) from None
        if any(r in str(reason) for r in ("IncompatibleTypes", "IncompatibleAttributes")):
            raise AgentFailed(
                f"service `{name}` speaks another bus schema than this package "
                f"(v{bus.SCHEMA_VERSION}): "
                "install the formation-agent package of the same checkout as the binaries"
            ) from None
        raise AgentFailed(f"cannot open service `{name}`: {reason}") from None


def _open_event(node: Any, name: str) -> Any:
    try:
        return node.service_builder(iox2.ServiceName.new(name)).event().open()
    except iox2.EventOpenError as e:
        reason = e.args[0] if e.args else repr(e)
        if "DoesNotExist" in str(reason):
            raise AgentFailed(
                f"event service `{name}` does not exist: "
                "is an orchestrator running this simulation (`--sim`)?"
            ) from None
        raise AgentFailed(f"cannot open event service `{name}`: {reason}") from None


class LeaderPort:
    """The subscription to one leader's share."""

    def __init__(self, node: Any, names: bus.ServiceNames, leader: int, wait: WaitMode) -> None:
        self.id = leader
        self.service = _open_pubsub(node, names.share(leader), bus.Share)
        self.event = _open_event(node, names.share(leader))
        self.rx = self.service.subscriber_builder().create()
        self.listener = self.event.listener_builder().create() if wait.notifies() else None
        self.waiter = Waiter(wait, self.listener)
        self.warned = False
        self.last: Optional[tuple[int, Share]] = None
        """The newest share taken (tick, share), for the other followers of this process."""

    def close(self) -> None:
        for port in (self.rx, self.listener):
            if port is not None:
                port.delete()
        self.rx = self.listener = None
        self.service = self.event = None


class Ports:
    """Every port of one agent process: the frames and commands of all of its robots (one
    command sample a tick for the group), and each robot's share and its leader's. Robots of the
    process that follow the same leader elsewhere read its share through one port."""

    def __init__(
        self,
        names: bus.ServiceNames,
        robots: Sequence[tuple[int, Optional[int]]],
        wait: WaitMode,
    ) -> None:
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.names = names
        self.ids = [r for r, _ in robots]
        self.index = {r: i for i, r in enumerate(self.ids)}
        """Each robot's place in the group, by id: a leader among them is read in the process."""
        self.robot = self.ids[0]
        self.wait = wait
        node_name = names.agent_node(self.robot)
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(node_name))
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # iceoryx2 raises its own exception types
            raise AgentFailed(f"cannot create the iceoryx2 node `{node_name}`: {e!r}") from None
        node = self.node
        self.measurements = _open_pubsub(
            node, names.measurements(), iox2.Slice[bus.RobotMeasurement], bus.FrameHeader
        )
        self.measurements_event = _open_event(node, names.measurements())
        self.commands = _open_pubsub(node, names.commands(), iox2.Slice[bus.Command])
        self.commands_event = _open_event(node, names.commands())
        notifies = wait.notifies()
        self.frame_rx = self.measurements.subscriber_builder().create()
        self.frame_listener = (
            self.measurements_event.listener_builder().create() if notifies else None
        )
        self.frame_wait = Waiter(wait, self.frame_listener)
        self.command_tx = (
            self.commands.publisher_builder().initial_max_slice_len(len(self.ids)).create()
        )
        self.command_wake = self.commands_event.notifier_builder().create()
        self.shares: list[Any] = []
        self.share_tx: list[Any] = []
        self.share_wake: list[Any] = []
        for r in self.ids:
            service = _open_pubsub(node, names.share(r), bus.Share)
            event = _open_event(node, names.share(r))
            self.shares.append((service, event))
            self.share_tx.append(service.publisher_builder().create())
            self.share_wake.append(event.notifier_builder().create())
        self._leader_ports: dict[int, LeaderPort] = {}
        self.leader_rx: list[Optional[LeaderPort]] = [
            self._port(leader) if leader is not None and leader not in self.index else None
            for _, leader in robots
        ]
        self.next_leader_rx: list[Optional[LeaderPort]] = [None] * len(self.ids)
        self._last_sweep = time.monotonic()

    def _port(self, leader: int) -> LeaderPort:
        """The port to `leader`'s share: the process's, if a robot holds it, else a new one."""
        port = self._leader_ports.get(leader)
        if port is None:
            port = LeaderPort(self.node, self.names, leader, self.wait)
            self._leader_ports[leader] = port
        return port

    def _release(self, port: LeaderPort) -> None:
        """Closes `port` once no robot of the process reads it any more."""
        if any(p is port for p in (*self.leader_rx, *self.next_leader_rx)):
            return
        port.close()
        self._leader_ports.pop(port.id, None)

    def close(self) -> None:
        """Deletes every port, so that the plant sees this agent's publishers go at once."""
        for lp in self._leader_ports.values():
            lp.close()
        self._leader_ports.clear()
        self.leader_rx = [None] * len(self.ids)
        self.next_leader_rx = [None] * len(self.ids)
        for port in (
            self.frame_rx,
            self.frame_listener,
            self.command_tx,
            self.command_wake,
            *self.share_tx,
            *self.share_wake,
        ):
            if port is not None:
                port.delete()
        self.frame_rx = self.frame_listener = self.command_tx = None
        self.command_wake = None
        self.share_tx, self.share_wake, self.shares = [], [], []
        self.measurements = self.measurements_event = self.commands = None
        self.commands_event = None
        self.node = None

    def track_leader(self, i: int, slot: Slot) -> None:
        """Follows the plant's view of robot `i`'s leader: subscribes one tick ahead to a leader
        it will have from the next tick on, and switches when that tick comes. A leader run by
        this process needs no subscription: its share is handed over here."""

        def elsewhere(id: int) -> Optional[int]:
            return id if id != bus.NO_ROBOT and id not in self.index else None

        now, nxt = elsewhere(slot.leader), elsewhere(slot.next_leader)
        current = self.leader_rx[i]
        if now != (current.id if current is not None else None):
            pending = self.next_leader_rx[i]
            self.next_leader_rx[i] = None
            if now is not None and pending is not None and pending.id == now:
                self.leader_rx[i] = pending
            else:
                self.leader_rx[i] = self._port(now) if now is not None else None
                if pending is not None:
                    self._release(pending)
            if current is not None:
                self._release(current)
        pending = self.next_leader_rx[i]
        if nxt != now and nxt != (pending.id if pending is not None else None):
            self.next_leader_rx[i] = self._port(nxt) if nxt is not None else None
            if pending is not None:
                self._release(pending)

    def send_commands(self, commands: Sequence[bus.Command]) -> None:
        """Sends `commands` as this process's commands sample of the tick (a slice, one per
        robot that answers it)."""
        n = len(commands)
        sample = self.command_tx.loan_slice_uninit(n)
        packed = (bus.Command * n)(*commands)
        ctypes.memmove(sample.payload().as_ptr(), packed, ctypes.sizeof(packed))
        sample.assume_init().send()
        if self.wait.notifies():
            self.command_wake.notify()

    def loan_commands(self, n: int) -> Any:
        """A commands sample of `n` entries to write in place; `send_loaned` sends it."""
        return self.command_tx.loan_slice_uninit(n)

    def send_loaned(self, sample: Any) -> None:
        """Sends a sample of `loan_commands`, once written (and, in block mode, wakes the
        plant)."""
        sample.assume_init().send()
        if self.wait.notifies():
            self.command_wake.notify()

    def send_share(self, i: int, s: bus.Share) -> None:
        """Publishes robot `i`'s share `s` (and, in block mode, wakes its followers)."""
        self.share_tx[i].send_copy(s)
        if self.wait.notifies():
            self.share_wake[i].notify()

    def plant_gone(self, seen: list[bool]) -> bool:
        """Whether the measurement service had a publisher and has none left; `seen` holds
        whether one was ever seen.

        A plant killed by a signal leaves its publisher registered until someone removes its
        dead node (the Rust agent waits for the orchestrator to); this agent also sweeps the
        service's dead nodes itself, at most every `DEAD_NODE_SWEEP`, so that it notices.
        """
        publishers = self.measurements.dynamic_config.number_of_publishers
        seen[0] = seen[0] or publishers > 0
        if seen[0] and publishers > 0 and time.monotonic() - self._last_sweep >= DEAD_NODE_SWEEP:
            self._last_sweep = time.monotonic()
            try:
                self.measurements.try_cleanup_dead_nodes()
            except Exception:  # a sweep that fails changes nothing; the next one retries
                pass
            publishers = self.measurements.dynamic_config.number_of_publishers
        return seen[0] and publishers == 0

    def next_frame(self, admitted: list[bool], stop: "StopFlag") -> "Frame":
        """The next frame: its tick, time, flags and each robot's slot, with the sample kept
        (for a view of its memory) until `Frame.release`. Says hello every `HELLO_EVERY` for
        each robot not yet admitted."""
        pid = os.getpid()
        hellos = [
            bus.Command(robot=r, kind=bus.CommandKind.HELLO, pid=pid, schema=bus.SCHEMA_VERSION)
            for r, a in zip(self.ids, admitted)
            if not a
        ]
        last_hello = [None]
        plant_seen = [False]

        def poll() -> Optional[Frame]:
            if hellos and (
                last_hello[0] is None or time.monotonic() - last_hello[0] >= HELLO_EVERY
            ):
                self.send_commands(hellos)
                last_hello[0] = time.monotonic()
            sample = self.frame_rx.receive()
            if sample is None:
                return None
            try:
                f = sample.user_header().contents
                entries = sample.payload()
                if f.flags & bus.FRAME_STOP:
                    return Frame(f.tick, f.t_s, f.flags, [], None, None)
                slots = []
                for robot in self.ids:
                    if robot >= entries.len():
                        raise AgentFailed(
                            f"robot id {robot} is above this simulation's limit: it holds robot "
                            f"ids 0 to {entries.len() - 1} (spawn --max-robots)"
                        )
                    r = entries[robot]
                    slots.append(
                        Slot(
                            tick=f.tick,
                            t=f.t_s,
                            flags=f.flags,
                            active=r.active != 0,
                            owner_pid=r.owner_pid,
                            has_leader=r.has_leader != 0,
                            leader=r.leader,
                            next_leader=r.next_leader,
                            own=Own(r.x_m, r.y_m, r.theta_rad, r.v_mps, r.w_radps),
                            separation=r.separation_m,
                            bearing=r.bearing_rad,
                        )
                    )
                frame = Frame(f.tick, f.t_s, f.flags, slots, sample, entries)
                sample = None  # the frame holds it now
                return frame
            finally:
                if sample is not None:
                    sample.delete()

        def idle() -> None:
            if stop.set:
                raise Stopped()
            # A plant that went away (or was killed and cleaned up) ends this agent too.
            if self.plant_gone(plant_seen):
                raise AgentFailed("the plant is gone")

        return self.frame_wait.wait(poll, idle)

    def leader_share(self, i: int, k: int, stop: "StopFlag") -> Share:
        """Robot `i`'s leader's share of tick `k`: older ones are dropped, others' ignored; one
        another follower of this process took already is handed over."""
        lp = self.leader_rx[i]
        if lp is None:
            raise AgentFailed(f"tick {k}: no leader to follow")
        if lp.last is not None and lp.last[0] == k:
            return lp.last[1]
        robot = self.ids[i]
        plant_seen = [True]

        def poll() -> Optional[Share]:
            while True:
                sample = lp.rx.receive()
                if sample is None:
                    return None
                try:
                    p = sample.payload().contents
                    if p.robot != lp.id:
                        if not lp.warned:
                            lp.warned = True
                            print(
                                f"robot {robot}: ignored a share on robot {lp.id}'s link "
                                f"that says it is robot {p.robot}'s",
                                file=sys.stderr,
                            )
                        continue
                    if p.tick == k:
                        share = Share(p.v_mps, p.w_radps, p.theta_rad, _reference_of(p))
                        lp.last = (k, share)
                        return share
                finally:
                    sample.delete()

        def idle() -> None:
            if stop.set:
                raise Stopped()
            # While the leader is silent the plant may have stopped the run.
            sample = self.frame_rx.receive()
            if sample is not None:
                try:
                    if sample.user_header().contents.flags & bus.FRAME_STOP:
                        raise Stopped()
                finally:
                    sample.delete()
            if self.plant_gone(plant_seen):
                raise AgentFailed("the plant is gone")

        return lp.waiter.wait(poll, idle)


@dataclass
class Frame:
    """One tick's frame as an agent process takes it: the header, each of its robots' slots
    (empty in a stop frame) and the sample, held until `release` (a group controller views its
    memory)."""

    tick: int
    t: float
    flags: int
    slots: list[Slot]
    sample: Any
    entries: Any
    """The sample's `iceoryx2.Slice` of every robot's entry."""

    def release(self) -> None:
        """Gives the sample back to iceoryx2 (no view of it may be used after)."""
        if self.sample is not None:
            self.sample.delete()
            self.sample = self.entries = None


def _reference_of(p: Any) -> Optional[ReferenceSample]:
    """The reference sample a wire `Share` carries, if any."""
    if not p.has_reference:
        return None
    return ReferenceSample(p.ref_tick, p.x_r_m, p.y_r_m, p.theta_r_rad, p.v_r_mps, p.w_r_radps)


def _share_message(
    k: int, robot: int, v: float, w: float, theta: float, ref: Optional[ReferenceSample]
) -> bus.Share:
    """The wire `Share` of tick `k`: own `v, w, theta` and the reference sample relayed."""
    s = bus.Share(tick=k, robot=robot, v_mps=v, w_radps=w, theta_rad=theta)
    if ref is not None:
        s.has_reference = 1
        s.ref_tick = ref.tick
        s.x_r_m, s.y_r_m, s.theta_r_rad = ref.x, ref.y, ref.theta
        s.v_r_mps, s.w_r_radps = ref.v, ref.w
    return s


class StopFlag:
    """Set by SIGINT or SIGTERM; waits see it at their next idle check."""

    def __init__(self) -> None:
        self.set = False

    def install(self) -> None:
        def handler(signum: int, _frame: Any) -> None:
            self.set = True

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)


def _raised(controller: Controller, k: int, e: Exception) -> str:
    """Prints the traceback of an exception `controller.step` raised at tick `k` (the
    controller's own frames, not the runtime's) and returns the one-line message naming the
    controller, the tick and the innermost frame."""
    tb = e.__traceback__.tb_next if e.__traceback__ is not None else None
    sys.stderr.write("".join(traceback.format_exception(type(e), e, tb)))
    frames = traceback.extract_tb(tb) if tb is not None else []
    where = ""
    if frames:
        f = frames[-1]
        where = f" (in {f.name}, {os.path.basename(f.filename)}:{f.lineno})"
    return (
        f"the controller ({type(controller).__name__}) raised at tick {k}: "
        f"{type(e).__name__}: {e}{where}"
    )


def run(
    sim: str,
    robot: int,
    controller: Controller,
    leader: Optional[int],
    wait: WaitMode,
    link: Optional[LinkSettings] = None,
    stop: Optional[StopFlag] = None,
) -> None:
    """Runs `controller` as robot `robot` of simulation `sim` until the run ends for it.

    `leader` is the robot's leader at its start: its share is subscribed to before the hello,
    so that the share of the robot's first tick cannot be missed. Returns normally on the stop
    frame, the robot's removal or a signal; raises `AgentFailed` otherwise.
    """
    run_group(sim, [(robot, leader)], [controller], wait, link, stop)


def _command(
    k: int,
    robot: int,
    pid: int,
    u: tuple[float, float],
    e: Optional[Sequence[float]],
    vc: Optional[Sequence[float]],
    adaptation: Optional[tuple[float, float, float]],
    heard_tick: int,
) -> bus.Command:
    """The wire `Command` of robot `robot` at tick `k`."""
    w1, w2, rho = adaptation if adaptation is not None else (0.0, 0.0, 0.0)
    return bus.Command(
        tick=k,
        robot=robot,
        kind=bus.CommandKind.VOLTAGES,
        pid=pid,
        schema=bus.SCHEMA_VERSION,
        u_r_v=u[0],
        u_l_v=u[1],
        e=(ctypes.c_double * 3)(*(e if e is not None else (0.0, 0.0, 0.0))),
        vc=(ctypes.c_double * 2)(*(vc if vc is not None else (0.0, 0.0))),
        w1_norm=w1,
        w2_norm=w2,
        rho_hat=rho,
        heard_tick=heard_tick,
        diagnostics=(bus.HAS_E if e is not None else 0)
        | (bus.HAS_VC if vc is not None else 0)
        | (bus.HAS_ADAPTATION if adaptation is not None else 0),
    )


def run_group(
    sim: str,
    robots: Sequence[tuple[int, Optional[int]]],
    controllers: Any,
    wait: WaitMode,
    link: Optional[LinkSettings] = None,
    stop: Optional[StopFlag] = None,
) -> None:
    """Runs the robots `robots` (each `(id, leader at its start)`) of simulation `sim` in this
    process until the plant stops the run or every one of them has left it, as the Rust
    runtime runs a group (agents/runtime/src/ports.rs, `run_on_bus`).

    `controllers` is one `Controller` per robot (a list, in the order of `robots`) or one
    `group.GroupController` for them all. The process takes one frame a tick, publishes every
    robot's share before it reads any leader's (a follower in this process is handed the very
    share that was published), steps the controllers and answers with one sample holding every
    robot's command. Returns normally on the stop frame, the robots' removal or a signal; raises
    `AgentFailed` otherwise, naming the robot when the process runs several.
    """
    ids = [r for r, _ in robots]
    if not ids:
        raise AgentFailed("an agent process without a robot")
    for r in ids:
        if not 0 <= r < bus.MAX_ROBOTS:
            raise AgentFailed(f"robot id {r} is above the bus limit of {bus.MAX_ROBOTS} robots")
    n = len(ids)
    per_robot = isinstance(controllers, list)
    if per_robot and len(controllers) != n:
        raise AgentFailed(f"{len(controllers)} controllers for {n} robots")
    who = (lambda i: "") if n == 1 else (lambda i: f"robot {ids[i]}: ")
    if stop is None:
        stop = StopFlag()
        stop.install()
    names = bus.ServiceNames(sim)
    ports = Ports(names, robots, wait)
    receivers = [LinkReceiver(link or LinkSettings(), r) for r in ids]
    # The newest sample of the root's reference each robot heard, which it relays (issue 16).
    relay: list[Optional[ReferenceSample]] = [None] * n
    pid = os.getpid()
    admitted = [False] * n
    active = [False] * n
    k: Optional[int] = None
    vectorised = None if per_robot else _Vectorised(controllers, ids)
    try:
        while True:
            # Waits see a signal only when they idle 20 ms; a running lockstep never does.
            if stop.set:
                return
            frame = ports.next_frame(admitted, stop)
            try:
                k = frame.tick
                if frame.flags & bus.FRAME_STOP:
                    return
                for i, slot in enumerate(frame.slots):
                    if not slot.active:
                        if active[i]:
                            print(
                                f"robot {ids[i]}: left the simulation before tick {k}",
                                file=sys.stderr,
                            )
                            active[i] = False
                        continue
                    # A frame names who answers for each robot; a process that is not the one
                    # is a stray (a second agent of the robot started by hand) and must not act
                    # on its behalf.
                    if slot.owner_pid not in (0, pid):
                        raise Refused(
                            f"simulation `{names.sim}` already has an agent for robot {ids[i]}: "
                            f"pid {slot.owner_pid} answers for it (its hello came first); this one "
                            "sent nothing and exits"
                        )
                    admitted[i] = active[i] = True
                    ports.track_leader(i, slot)
                # Every robot that was in the run has left it: this process is done.
                if all(admitted) and not any(active):
                    return
                if not any(active):
                    continue
                # 1. Every robot's share first: the followers, here and elsewhere, need it for
                # this same tick. A law that owns the reference shares its own sample, any other
                # relays the newest it heard by the previous tick (one hop per tick).
                if per_robot:
                    own_samples = []
                    for i, c in enumerate(controllers):
                        sample_of = getattr(c, "reference_sample", None)
                        own_samples.append(
                            sample_of(k) if active[i] and callable(sample_of) else None
                        )
                else:
                    own_samples = list(controllers.reference_samples(k) or [None] * n)
                shares: list[Optional[bus.Share]] = [None] * n
                for i, slot in enumerate(frame.slots):
                    if not active[i]:
                        continue
                    own = slot.own
                    ref = own_samples[i] if own_samples[i] is not None else relay[i]
                    shares[i] = _share_message(k, ids[i], own.v, own.w, own.theta, ref)
                    ports.send_share(i, shares[i])
                # 2. Each follower's leader's share, through the simulated link.
                leaders: list[Optional[LeaderObservation]] = [None] * n
                heard_ticks = [bus.NO_TICK] * n
                for i, slot in enumerate(frame.slots):
                    if not (active[i] and slot.has_leader and slot.leader != bus.NO_ROBOT):
                        continue
                    j = ports.index.get(slot.leader)
                    if j is None:
                        try:
                            sent = ports.leader_share(i, k, stop)
                        except AgentFailed as e:
                            raise AgentFailed(f"{who(i)}{e}") from None
                    elif shares[j] is None:
                        raise AgentFailed(
                            f"robot {ids[i]}: tick {k}: its leader {slot.leader} is not in the tick"
                        )
                    else:
                        wire = shares[j]
                        sent = Share(wire.v_mps, wire.w_radps, wire.theta_rad, _reference_of(wire))
                    share, heard = receivers[i].receive(k, slot.leader, sent, slot.own.theta)
                    if share.reference is not None and (
                        relay[i] is None or relay[i].tick < share.reference.tick
                    ):
                        relay[i] = share.reference
                    leaders[i] = LeaderObservation(
                        separation=slot.separation,
                        bearing=slot.bearing,
                        v=share.v,
                        w=share.w,
                        theta=share.theta,
                        leader=slot.leader,
                    )
                    heard_ticks[i] = bus.NO_TICK if heard is None else heard
                # 3. The commands, one sample.
                if per_robot:
                    commands = []
                    for i, slot in enumerate(frame.slots):
                        if not active[i]:
                            continue
                        c = controllers[i]
                        obs = Observation(
                            tick=k, t=slot.t, robot=ids[i], own=slot.own, leader=leaders[i]
                        )
                        try:
                            result = c.step(obs)
                        except Exception as e:
                            raise AgentFailed(who(i) + _raised(c, k, e)) from None
                        try:
                            out = as_output(result)
                        except OutputError as e:
                            raise AgentFailed(
                                f"{who(i)}the controller's ({type(c).__name__}) output at tick "
                                f"{k} {e.problem}: {e.detail}"
                            ) from None
                        adaptive = None not in (out.w1_norm, out.w2_norm, out.rho_hat)
                        adaptation = (out.w1_norm, out.w2_norm, out.rho_hat) if adaptive else None
                        commands.append(
                            _command(
                                k,
                                ids[i],
                                pid,
                                (out.u_r, out.u_l),
                                out.e,
                                out.vc,
                                adaptation,
                                heard_ticks[i],
                            )
                        )
                    ports.send_commands(commands)
                else:
                    vectorised.step(frame, active, leaders, heard_ticks, pid, ports)
            finally:
                frame.release()
    except Stopped:
        return
    except (AgentFailed, Refused):
        raise
    except Exception as e:  # an iceoryx2 call that failed mid-run: the runtime's, not the law's
        when = "before its first frame" if k is None else f"at tick {k}"
        raise AgentFailed(
            f"the agent's runtime failed {when}, on the bus: {type(e).__name__}: {e}"
        ) from e
    finally:
        ports.close()


class _Vectorised:
    """The runtime's side of a `group.GroupController`: the `GroupFrame` of each tick (numpy
    views of the frame sample), and the commands from its `GroupOutput`."""

    def __init__(self, controller: Any, ids: list[int]) -> None:
        from . import group  # numpy, only for a vectorised controller

        self.group = group
        self.np = group.np
        self.controller = controller
        self.ids = self.np.asarray(ids, dtype=self.np.int64)

    def step(
        self,
        frame: Frame,
        active: list[bool],
        leaders: list[Optional[LeaderObservation]],
        heard_ticks: list[int],
        pid: int,
        ports: Ports,
    ) -> None:
        """Steps the group controller on the tick's `GroupFrame` and sends the commands of the
        active robots, written in place into the loaned sample through a numpy view."""
        np, group, k = self.np, self.group, frame.tick
        whole = group.slice_view(frame.entries)
        nan = float("nan")
        gf = group.GroupFrame(
            tick=k,
            t=frame.t,
            robots=self.ids,
            active=np.asarray(active, dtype=bool),
            frame=whole,
            own=group.rows(whole, self.ids),
            has_leader=np.asarray([lo is not None for lo in leaders], dtype=bool),
            leader=np.asarray(
                [lo.leader if lo is not None else bus.NO_ROBOT for lo in leaders], dtype=np.int64
            ),
            leader_v=np.asarray([lo.v if lo is not None else nan for lo in leaders]),
            leader_w=np.asarray([lo.w if lo is not None else nan for lo in leaders]),
            leader_theta=np.asarray([lo.theta if lo is not None else nan for lo in leaders]),
        )
        c = self.controller
        try:
            result = c.step(gf)
        except Exception as e:
            raise AgentFailed(_raised(c, k, e)) from None
        try:
            out = group.as_group_output(result, len(self.ids))
        except ValueError as e:
            raise AgentFailed(
                f"the group controller's ({type(c).__name__}) output at tick {k}: {e}"
            ) from None
        adaptive = out.w1_norm is not None and out.w2_norm is not None and out.rho_hat is not None
        on = np.flatnonzero(np.asarray(active, dtype=bool))
        sample = ports.loan_commands(len(on))
        rows = group.view(sample.payload().as_ptr(), len(on), group.COMMAND_DTYPE, writeable=True)
        rows.view(np.uint8)[:] = 0  # padding and absent diagnostics included
        rows["tick"] = k
        rows["robot"] = self.ids[on]
        rows["kind"] = int(bus.CommandKind.VOLTAGES)
        rows["pid"] = pid
        rows["schema"] = bus.SCHEMA_VERSION
        rows["u_r_v"] = out.u[on, 0]
        rows["u_l_v"] = out.u[on, 1]
        diagnostics = 0
        if out.e is not None:
            rows["e"] = out.e[on]
            diagnostics |= bus.HAS_E
        if out.vc is not None:
            rows["vc"] = out.vc[on]
            diagnostics |= bus.HAS_VC
        if adaptive:
            rows["w1_norm"] = out.w1_norm[on]
            rows["w2_norm"] = out.w2_norm[on]
            rows["rho_hat"] = out.rho_hat[on]
            diagnostics |= bus.HAS_ADAPTATION
        rows["heard_tick"] = np.asarray(heard_ticks, dtype=np.uint64)[on]
        rows["diagnostics"] = diagnostics
        ports.send_loaned(sample)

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
from typing import Any, Optional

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


class AgentFailed(Exception):
    """The agent cannot go on (exit 1); the message says why, naming the tick if there is one."""


@dataclass(frozen=True)
class Slot:
    """This robot's slot of one frame, copied out of the sample."""

    tick: int
    t: float
    flags: int
    active: bool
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

    def close(self) -> None:
        for port in (self.rx, self.listener):
            if port is not None:
                port.delete()
        self.rx = self.listener = None
        self.service = self.event = None


class Ports:
    """Every port of one agent."""

    def __init__(
        self, names: bus.ServiceNames, robot: int, leader: Optional[int], wait: WaitMode
    ) -> None:
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.names = names
        self.robot = robot
        self.wait = wait
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(names.agent_node(robot)))
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # iceoryx2 raises its own exception types
            raise AgentFailed(
                f"cannot create the iceoryx2 node `{names.agent_node(robot)}`: {e!r}"
            ) from None
        node = self.node
        self.measurements = _open_pubsub(
            node, names.measurements(), iox2.Slice[bus.RobotMeasurement], bus.FrameHeader
        )
        self.measurements_event = _open_event(node, names.measurements())
        self.commands = _open_pubsub(node, names.commands(), iox2.Slice[bus.Command])
        self.commands_event = _open_event(node, names.commands())
        self.share = _open_pubsub(node, names.share(robot), bus.Share)
        self.share_event = _open_event(node, names.share(robot))
        notifies = wait.notifies()
        self.frame_rx = self.measurements.subscriber_builder().create()
        self.frame_listener = (
            self.measurements_event.listener_builder().create() if notifies else None
        )
        self.frame_wait = Waiter(wait, self.frame_listener)
        self.command_tx = self.commands.publisher_builder().initial_max_slice_len(1).create()
        self.command_wake = self.commands_event.notifier_builder().create()
        self.share_tx = self.share.publisher_builder().create()
        self.share_wake = self.share_event.notifier_builder().create()
        self.leader_rx: Optional[LeaderPort] = (
            LeaderPort(node, names, leader, wait) if leader is not None else None
        )
        self.next_leader_rx: Optional[LeaderPort] = None
        self._last_sweep = time.monotonic()

    def close(self) -> None:
        """Deletes every port, so that the plant sees this agent's publishers go at once."""
        for lp in (self.leader_rx, self.next_leader_rx):
            if lp is not None:
                lp.close()
        self.leader_rx = self.next_leader_rx = None
        for port in (
            self.frame_rx,
            self.frame_listener,
            self.command_tx,
            self.command_wake,
            self.share_tx,
            self.share_wake,
        ):
            if port is not None:
                port.delete()
        self.frame_rx = self.frame_listener = self.command_tx = None
        self.command_wake = self.share_tx = self.share_wake = None
        self.measurements = self.measurements_event = self.commands = None
        self.commands_event = self.share = self.share_event = None
        self.node = None

    def track_leader(self, slot: Slot) -> None:
        """Follows the plant's view of this robot's leader: subscribes one tick ahead to a leader
        it will have from the next tick on, and switches when that tick comes."""
        now = slot.leader if slot.leader != bus.NO_ROBOT else None
        nxt = slot.next_leader if slot.next_leader != bus.NO_ROBOT else None
        current = self.leader_rx.id if self.leader_rx is not None else None
        if now != current:
            old, pending = self.leader_rx, self.next_leader_rx
            self.next_leader_rx = None
            if now is not None and pending is not None and pending.id == now:
                self.leader_rx = pending
            else:
                if pending is not None:
                    pending.close()
                self.leader_rx = (
                    LeaderPort(self.node, self.names, now, self.wait) if now is not None else None
                )
            if old is not None:
                old.close()
        pending_id = self.next_leader_rx.id if self.next_leader_rx is not None else None
        if nxt != now and nxt != pending_id:
            if self.next_leader_rx is not None:
                self.next_leader_rx.close()
            self.next_leader_rx = (
                LeaderPort(self.node, self.names, nxt, self.wait) if nxt is not None else None
            )

    def send_command(self, c: bus.Command) -> None:
        """Sends `c` as this agent's commands sample of the tick (a slice of one)."""
        sample = self.command_tx.loan_slice_uninit(1)
        ctypes.memmove(sample.payload().as_ptr(), ctypes.byref(c), ctypes.sizeof(c))
        sample.assume_init().send()
        if self.wait.notifies():
            self.command_wake.notify()

    def send_share(self, s: bus.Share) -> None:
        self.share_tx.send_copy(s)
        if self.wait.notifies():
            self.share_wake.notify()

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

    def next_frame(self, admitted: bool, stop: "StopFlag") -> Slot:
        """The next frame's tick, time, flags and this robot's slot; says hello every
        `HELLO_EVERY` until admitted."""
        robot = self.robot
        hello = bus.Command(
            robot=robot, kind=bus.CommandKind.HELLO, pid=os.getpid(), schema=bus.SCHEMA_VERSION
        )
        last_hello = [None]
        plant_seen = [False]

        def poll() -> Optional[Slot]:
            if not admitted and (
                last_hello[0] is None or time.monotonic() - last_hello[0] >= HELLO_EVERY
            ):
                self.send_command(hello)
                last_hello[0] = time.monotonic()
            sample = self.frame_rx.receive()
            if sample is None:
                return None
            try:
                f = sample.user_header().contents
                entries = sample.payload()
                if f.flags & bus.FRAME_STOP:
                    r = bus.RobotMeasurement()
                elif robot < entries.len():
                    r = entries[robot]
                else:
                    raise AgentFailed(
                        f"robot id {robot} is above this simulation's limit: it holds robot ids "
                        f"0 to {entries.len() - 1} (spawn --max-robots)"
                    )
                return Slot(
                    tick=f.tick,
                    t=f.t_s,
                    flags=f.flags,
                    active=r.active != 0,
                    has_leader=r.has_leader != 0,
                    leader=r.leader,
                    next_leader=r.next_leader,
                    own=Own(r.x_m, r.y_m, r.theta_rad, r.v_mps, r.w_radps),
                    separation=r.separation_m,
                    bearing=r.bearing_rad,
                )
            finally:
                sample.delete()

        def idle() -> None:
            if stop.set:
                raise Stopped()
            # A plant that went away (or was killed and cleaned up) ends this agent too.
            if self.plant_gone(plant_seen):
                raise AgentFailed("the plant is gone")

        return self.frame_wait.wait(poll, idle)

    def leader_share(self, k: int, stop: "StopFlag") -> Share:
        """The leader's share of tick `k`: older ones are dropped, others' ignored."""
        lp = self.leader_rx
        if lp is None:
            raise AgentFailed(f"tick {k}: no leader to follow")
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
                                f"robot {self.robot}: ignored a share on robot {lp.id}'s link "
                                f"that says it is robot {p.robot}'s",
                                file=sys.stderr,
                            )
                        continue
                    if p.tick == k:
                        return Share(p.v_mps, p.w_radps, p.theta_rad, _reference_of(p))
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


def _reference_of(p: Any) -> Optional[ReferenceSample]:
    """The reference sample a wire `Share` carries, if any."""
    if not p.has_reference:
        return None
    return ReferenceSample(
        p.ref_tick, p.x_r_m, p.y_r_m, p.theta_r_rad, p.v_r_mps, p.w_r_radps
    )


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
    if not 0 <= robot < bus.MAX_ROBOTS:
        raise AgentFailed(f"robot id {robot} is above the bus limit of {bus.MAX_ROBOTS} robots")
    if stop is None:
        stop = StopFlag()
        stop.install()
    names = bus.ServiceNames(sim)
    ports = Ports(names, robot, leader, wait)
    receiver = LinkReceiver(link or LinkSettings(), robot)
    # The newest sample of the root's reference heard, which the robot relays (issue 16).
    relay: Optional[ReferenceSample] = None
    pid = os.getpid()
    admitted = False
    k: Optional[int] = None
    try:
        while True:
            # Waits see a signal only when they idle 20 ms; a running lockstep never does.
            if stop.set:
                return
            slot = ports.next_frame(admitted, stop)
            k = slot.tick
            if slot.flags & bus.FRAME_STOP:
                return
            if not slot.active:
                if admitted:
                    print(f"robot {robot}: left the simulation before tick {k}", file=sys.stderr)
                    return
                continue
            admitted = True
            ports.track_leader(slot)
            own = slot.own
            # Share own v, w, theta and the reference sample first: the followers need it for
            # this same tick. A law that owns the reference shares its own sample, any other
            # relays the newest it heard by the previous tick (one hop per tick).
            own_sample = getattr(controller, "reference_sample", None)
            ref = own_sample(k) if callable(own_sample) else relay
            ports.send_share(_share_message(k, robot, own.v, own.w, own.theta, ref))
            leader_obs = None
            heard_tick = bus.NO_TICK
            if slot.has_leader and slot.leader != bus.NO_ROBOT:
                sent = ports.leader_share(k, stop)
                share, heard = receiver.receive(k, slot.leader, sent, own.theta)
                if share.reference is not None and (
                    relay is None or relay.tick < share.reference.tick
                ):
                    relay = share.reference
                leader_obs = LeaderObservation(
                    separation=slot.separation,
                    bearing=slot.bearing,
                    v=share.v,
                    w=share.w,
                    theta=share.theta,
                    leader=slot.leader,
                )
                heard_tick = bus.NO_TICK if heard is None else heard
            obs = Observation(tick=k, t=slot.t, robot=robot, own=own, leader=leader_obs)
            try:
                result = controller.step(obs)
            except Exception as e:
                raise AgentFailed(_raised(controller, k, e)) from None
            try:
                out = as_output(result)
            except OutputError as e:
                raise AgentFailed(
                    f"the controller's ({type(controller).__name__}) output at tick {k} "
                    f"{e.problem}: {e.detail}"
                ) from None
            adaptive = None not in (out.w1_norm, out.w2_norm, out.rho_hat)
            ports.send_command(
                bus.Command(
                    tick=k,
                    robot=robot,
                    kind=bus.CommandKind.VOLTAGES,
                    pid=pid,
                    schema=bus.SCHEMA_VERSION,
                    u_r_v=out.u_r,
                    u_l_v=out.u_l,
                    e=(ctypes.c_double * 3)(*(out.e or (0.0, 0.0, 0.0))),
                    vc=(ctypes.c_double * 2)(*(out.vc or (0.0, 0.0))),
                    w1_norm=out.w1_norm if adaptive else 0.0,
                    w2_norm=out.w2_norm if adaptive else 0.0,
                    rho_hat=out.rho_hat if adaptive else 0.0,
                    heard_tick=heard_tick,
                    diagnostics=(bus.HAS_E if out.e is not None else 0)
                    | (bus.HAS_VC if out.vc is not None else 0)
                    | (bus.HAS_ADAPTATION if adaptive else 0),
                )
            )
    except Stopped:
        return
    except AgentFailed:
        raise
    except Exception as e:  # an iceoryx2 call that failed mid-run: the runtime's, not the law's
        when = "before its first frame" if k is None else f"at tick {k}"
        raise AgentFailed(
            f"the agent's runtime failed {when}, on the bus: {type(e).__name__}: {e}"
        ) from e
    finally:
        ports.close()

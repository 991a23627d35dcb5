"""Every message of the formation co-simulation's bus (iceoryx2 0.10.0), bus schema v7, as
ctypes structures for agents written in Python. docs/protocol.md says how they are used.

Generated from the Rust crate bus-types (src/layout.rs and the doc comments of src/) by
    UPDATE_PROTOCOL=1 cargo test -p bus-types --test protocol_files
Do not edit: edit those and regenerate.

iceoryx2 checks only a payload's type name, size and alignment when a service is opened;
`LAYOUT` holds every field offset as Rust computes it, and the package's tests check each
structure below against it.
"""

import ctypes
import enum

# ---- Constants ----

SCHEMA_VERSION = 7
"""Version of the message layouts; bump it with any change to a bus payload."""
SCHEMA_KEY = "formation.schema"
"""Attribute key holding `SCHEMA_VERSION`."""
MAX_ROBOTS = 10000
"""Most robots any simulation can hold: robot ids run from 0 to `MAX_ROBOTS - 1`. How many one
simulation holds is set when it starts (`Capacity`), and sizes its measurement frame and its
services.
"""
DEFAULT_ROBOTS = 64
"""Robots a simulation holds unless it says otherwise (`spawn --max-robots`), at the least: room for
a run of a few robots to take joiners.
"""
SYSTEM_NODES = 8
"""Nodes of a simulation beside its agents, tools and viewers: the plant, the orchestrator, a bridge
or host daemon, and monitors.
"""
MAX_TOOLS = 32
"""Most tools (`add-follower`, `remove`) one simulation serves at once: the publishers of `requests`
and the subscribers of `replies`. A tool holds its two ports from its request to its reply (a few
ms, or until the change it asked for is made at a tick boundary); one more finds the services full
and says so.
"""
MAX_VIEWERS = 4
"""Viewers (`orchestrator view --sim`) the measurement service has room for beyond every process a
run needs: a viewer opens only that service, with one subscriber, so up to this many never take a
robot's or a tool's place (its `max_nodes` and `max_subscribers` count them on top of the run's
agents, the plant, the orchestrator and monitors).
"""
NO_ROBOT = 4294967295
""""No robot" in a robot-id field."""
NO_TICK = 18446744073709551615
""""No tick" in a tick field."""
FRAME_STOP = 1
"""Flag of `FrameHeader::flags`: the run is over; agents exit."""
HAS_E = 1
"""Flag of `Command::diagnostics`: `e` holds the law's errors."""
HAS_VC = 2
"""Flag of `Command::diagnostics`: `vc` holds the velocity command."""
HAS_ADAPTATION = 4
"""Flag of `Command::diagnostics`: `w1_norm`, `w2_norm`, `rho_hat` hold adaptive estimates."""
REPLY_TEXT = 240
"""Longest `Reply` message, in bytes."""
REQUEST_COMMAND = 1024
"""Longest agent command of a `Request`, in bytes."""
REQUEST_HOST = 32
"""Longest host name of a `Request`, in bytes."""
SIM_FLAG = "--sim"
"""The flag naming the simulation (the bus namespace shared with the orchestrator and plant)."""
SCENARIO_FLAG = "--scenario"
"""The flag naming the resolved scenario file (the run's `OUT/scenario.toml`) or a built-in."""
ROBOT_FLAG = "--robot"
"""The flag with the agent's robot id; repeated, once per robot, for a process that runs a group of
robots (`spawn --robots-per-agent`).
"""
WAIT_FLAG = "--wait"
"""The flag with the run's wait mode (`WaitMode`'s text)."""
LEADER_FLAG = "--leader"
"""The flag with a joining robot's leader id."""
SEPARATION_FLAG = "--separation"
"""The flag with a joining robot's desired separation `l_d`, in m."""
BEARING_DEG_FLAG = "--bearing-deg"
"""The flag with a joining robot's desired bearing `psi_d`, in degrees."""
SCHEMA_VALUE = "7"
"""The value of the attribute `SCHEMA_KEY` on every pub-sub service: `SCHEMA_VERSION` in decimal."""

# ---- Codes ----


class CommandKind(enum.IntEnum):
    """Kind of a `Command` sample (field `kind`); a `u32` on the bus."""

    VOLTAGES = 0
    """The voltages of tick `tick`: the agent's answer to that tick's frame."""

    HELLO = 1
    """"I am ready": the agent's ports exist. Repeated every 50 ms until the robot is active in a
    frame; only `robot`, `pid` and `schema` are read.
    """


class ControlKind(enum.IntEnum):
    """Kind of a `PlantControl` message (field `kind`); a `u32` on the bus."""

    RUN_UNTIL = 0
    """Run every tick up to and including `tick` (`u64::MAX`: no limit); used for pacing."""

    STOP = 1
    """Stop: at the next tick boundary, or at once while the plant waits for commands (the tick in
    progress is then not logged); flush the log, tell the agents, exit.
    """

    ADD_ROBOT = 2
    """A follower will join: admit `robot` at the first tick boundary after its hello (from process
    `pid`, unless 0), with `leader`, `separation_m`, `bearing_rad`, `friction` and, if `has_pose`,
    the pose.
    """

    REMOVE_ROBOT = 3
    """`robot` leaves (after the current tick, or, while its join is pending, at once); with
    `reassign` = 1 its followers then follow its own leader at the same separation and bearing.
    """


class EventKind(enum.IntEnum):
    """Kind of a `PlantEvent` (field `kind`); a `u32` on the bus."""

    JOINED = 0
    """`robot` is in the simulation from tick `tick` on, following `leader`."""

    LEFT = 1
    """`robot` left; its last logged tick is `tick - 1`."""

    JOIN_DROPPED = 2
    """`robot`'s pending join was cancelled before it was admitted."""

    RELINKED = 3
    """`robot` now follows `leader` (a reassignment), from tick `tick` on."""


class RequestKind(enum.IntEnum):
    """Kind of a `Request` (field `kind`); a `u32` on the bus."""

    ADD_FOLLOWER = 0
    """Start one more follower (`orchestrator add-follower`)."""

    REMOVE = 1
    """Remove a robot (`orchestrator remove`)."""


class Phase(enum.IntEnum):
    """Phase of a `PlantStatus` (field `phase`); a `u32` on the bus."""

    STARTING = 0
    """Waiting for every agent's hello."""

    RUNNING = 1
    """Ticking."""

    FINISHED = 2
    """Every tick done, log flushed."""

    STOPPED = 3
    """Stopped on request before the end, log flushed."""

    TIMED_OUT = 4
    """A robot sent no command within the tick timeout; `robot` names it, log flushed."""

    FAILED = 5
    """The plant failed otherwise (see its stderr, and `fault_quantity` for a numerical fault), log
    flushed as far as possible.
    """


class ReplyStatus(enum.IntEnum):
    """Status of a `Reply` (field `status`); a `u32` on the bus."""

    DONE = 0
    """Done: the robot joined or left at tick `tick`."""

    REFUSED = 1
    """Refused: a bad request (unknown leader or robot, bad numbers, no id left); nothing changed.
    """

    FAILED = 2
    """Tried and failed (the agent did not start or was not admitted, the run ended)."""


class PlantExit(enum.IntEnum):
    """Exit code of the `plant` process; a process exit status (`u8`)."""

    FINISHED = 0
    """Every tick done, log flushed."""

    FAILED = 1
    """A failure (see stderr): a bus or IO error, no hello within the startup timeout."""

    USAGE = 2
    """The command line was refused (clap's usage error); the plant did not start."""

    STOPPED = 3
    """Stopped on request (orchestrator, SIGINT or SIGTERM), log flushed."""

    TIMED_OUT = 4
    """A robot sent no command within the tick timeout, log flushed."""

    NUMERICAL_FAULT = 5
    """A robot's state or command went non-finite or out of its sanity bounds, log flushed."""


class AgentExit(enum.IntEnum):
    """Exit code of an `agent` process; a process exit status (`u8`)."""

    OK = 0
    """The run ended normally: the plant's stop frame, the robot's removal, SIGINT or SIGTERM."""

    FAILED = 1
    """A failure (see stderr): a bus error, the plant gone, a controller error."""

    BAD_INPUT = 2
    """Bad input: the scenario cannot be loaded, the robot id is not in it (and no `--leader`), or
    the command line was refused.
    """

    REFUSED = 3
    """Refused: another process answers for this robot in the running simulation (its hello came
    first; the frame's `owner_pid` names it), so this one is a stray and sent nothing.
    """


class BridgeExit(enum.IntEnum):
    """Exit code of a `formation-host bridge` process (crate `formation-hosts`), the orchestrator's
    link to the robots it runs on another host: the orchestrator turns each into a message naming
    the host and its robots; a process exit status (`u8`).
    """

    OK = 0
    """The run ended (the plant's stop frame relayed, or SIGTERM from the orchestrator) and the host
    stopped its agents.
    """

    FAILED = 1
    """A failure (see stderr): a bus or zenoh error."""

    BAD_INPUT = 2
    """Bad input: the command line, the scenario or the zenoh configuration was refused."""

    HOST_LOST = 3
    """The host's `formation-host serve` daemon went away mid-run (its zenoh liveliness token was
    withdrawn: the daemon died, or the connection to it was lost).
    """

    REFUSED = 4
    """The host refused the simulation: another bus schema or layout, or a simulation of that name
    already runs there.
    """

    HOST_NOT_FOUND = 5
    """No daemon of that host name answered within the startup timeout."""


class OrchestratorExit(enum.IntEnum):
    """Exit code of the `orchestrator`; a process exit status (`u8`)."""

    OK = 0
    """The run finished and every output was written."""

    RUN_FAILED = 1
    """The run failed: a child process died or stopped answering, or an output could not be written.
    """

    BAD_INPUT = 2
    """Bad input: a malformed or invalid scenario, or bad command-line flags."""

    SIM_NAME_IN_USE = 3
    """Another orchestrator is already running a simulation of the same `--sim` name."""

    INTERRUPTED = 130
    """Stopped by Ctrl-C (SIGINT) or SIGTERM; the partial log was kept."""


# ---- Service and node names ----


class ServiceNames:
    """The names of one simulation's services and nodes, from its `--sim` name."""

    def __init__(self, sim: str) -> None:
        self.sim = sim

    def measurements(self) -> str:
        """Plant to agents: the measurement frame (`FrameHeader` and a slice of `RobotMeasurement`,
        pub-sub) and its wake-up (event).
        """
        return "formation/{sim}/measurements".format(sim=self.sim)

    def commands(self) -> str:
        """Agents to plant: `Command` (pub-sub) and its wake-up (event)."""
        return "formation/{sim}/commands".format(sim=self.sim)

    def share(self, id: int) -> str:
        """Robot `id` to its followers: `Share` (pub-sub) and its wake-up (event)."""
        return "formation/{sim}/robot/{id}/share".format(sim=self.sim, id=id)

    def control(self) -> str:
        """Orchestrator to plant: `PlantControl` (pub-sub) and its wake-up (event)."""
        return "formation/{sim}/control".format(sim=self.sim)

    def status(self) -> str:
        """Plant to orchestrator: `PlantStatus` (pub-sub)."""
        return "formation/{sim}/status".format(sim=self.sim)

    def events(self) -> str:
        """Plant to orchestrator: `PlantEvent` (pub-sub)."""
        return "formation/{sim}/events".format(sim=self.sim)

    def requests(self) -> str:
        """Tools to orchestrator: `Request` (pub-sub)."""
        return "formation/{sim}/requests".format(sim=self.sim)

    def replies(self) -> str:
        """Orchestrator to tools: `Reply` (pub-sub)."""
        return "formation/{sim}/replies".format(sim=self.sim)

    def group_joins(self) -> str:
        """Orchestrator to the agent processes of groups: `GroupJoin` (pub-sub), a joiner to host
        (`add-follower --into-group`).
        """
        return "formation/{sim}/group-joins".format(sim=self.sim)

    def orchestrator_node(self) -> str:
        """Node name of the orchestrator."""
        return "formation/{sim}/orchestrator".format(sim=self.sim)

    def plant_node(self) -> str:
        """Node name of the plant."""
        return "formation/{sim}/plant".format(sim=self.sim)

    def agent_node(self, id: int) -> str:
        """Node name of robot `id`'s agent."""
        return "formation/{sim}/robot/{id}".format(sim=self.sim, id=id)

    def tool_node(self, pid: int) -> str:
        """Node name of a tool process (`add-follower`, `remove`)."""
        return "formation/{sim}/tool/{pid}".format(sim=self.sim, pid=pid)

    def view_node(self, pid: int) -> str:
        """Node name of a viewer (`orchestrator view --sim`), a read-only subscriber of the
        measurements.
        """
        return "formation/{sim}/view/{pid}".format(sim=self.sim, pid=pid)

    def bridge_node(self, host: int) -> str:
        """Node name of the bridge (`formation-host bridge`) that relays the robots of host `host`.
        """
        return "formation/{sim}/bridge/{host}".format(sim=self.sim, host=host)

    def host_node(self) -> str:
        """Node name of the host daemon (`formation-host serve`) in the simulation it runs on its
        own host (there the simulation is named `Self::on_host`).
        """
        return "formation/{sim}/host".format(sim=self.sim)


SERVICES = (
    # (ServiceNames method, name pattern, payload type name, a slice of it, user header type name or
    # None, has an event service of the same name)
    ("measurements", "formation/{sim}/measurements", "formation::RobotMeasurement", True, "formation::FrameHeader", True),
    ("commands", "formation/{sim}/commands", "formation::Command", True, None, True),
    ("share", "formation/{sim}/robot/{id}/share", "formation::Share", False, None, True),
    ("control", "formation/{sim}/control", "formation::PlantControl", False, None, True),
    ("status", "formation/{sim}/status", "formation::PlantStatus", False, None, False),
    ("events", "formation/{sim}/events", "formation::PlantEvent", False, None, False),
    ("requests", "formation/{sim}/requests", "formation::Request", False, None, False),
    ("replies", "formation/{sim}/replies", "formation::Reply", False, None, False),
    ("group_joins", "formation/{sim}/group-joins", "formation::GroupJoin", False, None, False),
)
"""Every service of a simulation, as the orchestrator creates them: pub-sub services with the
attribute `SCHEMA_KEY` = `SCHEMA_VALUE`; the frame and the commands are slices
(`iceoryx2.Slice[...]`), the frame with the user header `FrameHeader`.
"""

# ---- Payloads ----


class RobotMeasurement(ctypes.Structure):
    """What the plant measures of one robot at tick `k` (docs/model.md §1, Sensors). iceoryx2 type
    name `formation::RobotMeasurement`, 80 bytes, alignment 8.
    """

    _fields_ = [
        # 1 if the robot is in the simulation at this tick, 0 for an empty entry (all of whose
        # fields are 0).
        ("active", ctypes.c_uint32),
        # 1 if `separation_m` and `bearing_rad` hold the sensing of a leader, else 0.
        ("has_leader", ctypes.c_uint32),
        # The leader sensed at this tick (`NO_ROBOT` for none).
        ("leader", ctypes.c_uint32),
        # The leader from the next tick on: differs from `leader` one tick before a reassignment, so
        # that the follower can subscribe to its new leader's share in time.
        ("next_leader", ctypes.c_uint32),
        # Process id of the agent whose commands count for this robot: the one whose hello the plant
        # heard first. An agent of another pid that finds its robot's entry active with this pid is
        # a stray and exits (`AgentExit::Refused`).
        ("owner_pid", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
        # Axle midpoint `x`, in m.
        ("x_m", ctypes.c_double),
        # Axle midpoint `y`, in m.
        ("y_m", ctypes.c_double),
        # Heading `theta` (unwrapped), in rad.
        ("theta_rad", ctypes.c_double),
        # Linear velocity `v`, in m/s.
        ("v_mps", ctypes.c_double),
        # Angular velocity `w`, in rad/s.
        ("w_radps", ctypes.c_double),
        # Separation `l_ij` to the leader, in m.
        ("separation_m", ctypes.c_double),
        # Bearing `psi_ij` in the leader's frame, in rad.
        ("bearing_rad", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::RobotMeasurement"


class FrameHeader(ctypes.Structure):
    """The header of one tick's measurement frame, published by the plant as the sample's user
    header; the payload is a slice of `RobotMeasurement`s in which entry `i` is robot id `i`, as
    long as the run's `Capacity::robots` (ids 0 to that less one). iceoryx2 type name
    `formation::FrameHeader`, 24 bytes, alignment 8.
    """

    _fields_ = [
        # Tick `k`.
        ("tick", ctypes.c_uint64),
        # `t_k = k h`, in s.
        ("t_s", ctypes.c_double),
        # `FRAME_STOP` or 0.
        ("flags", ctypes.c_uint32),
        # Number of active robots.
        ("active_robots", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::FrameHeader"


class Share(ctypes.Structure):
    """What a robot shares with its followers at tick `k` over the wireless link (Assumptions 2-3):
    its own measured `v, w, theta`, and the newest sample of the formation root's reference it has
    (the root's own; a follower relays the one it heard last: one hop per tick). The paper's law
    ignores the sample; the trail law keeps its slot along it. iceoryx2 type name
    `formation::Share`, 96 bytes, alignment 8.
    """

    _fields_ = [
        # Tick `k`.
        ("tick", ctypes.c_uint64),
        # The sharing robot's id.
        ("robot", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
        # Measured `v`, in m/s.
        ("v_mps", ctypes.c_double),
        # Measured `w`, in rad/s.
        ("w_radps", ctypes.c_double),
        # Measured `theta` (unwrapped), in rad.
        ("theta_rad", ctypes.c_double),
        # 1 if the `*_r` fields hold a sample of the root's reference, else 0 (and they are 0).
        ("has_reference", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad2", ctypes.c_uint32),
        # The tick `k'` of the reference sample (at most `tick`).
        ("ref_tick", ctypes.c_uint64),
        # `x_r(t_k')`, in m.
        ("x_r_m", ctypes.c_double),
        # `y_r(t_k')`, in m.
        ("y_r_m", ctypes.c_double),
        # `theta_r(t_k')` (unwrapped), in rad.
        ("theta_r_rad", ctypes.c_double),
        # `v_r(t_k')`, in m/s.
        ("v_r_mps", ctypes.c_double),
        # `w_r(t_k')`, in rad/s.
        ("w_r_radps", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::Share"


class Command(ctypes.Structure):
    """One robot's answer to a tick, an entry of its agent's commands sample: the voltages `u_k` and
    the controller's diagnostics. iceoryx2 type name `formation::Command`, 120 bytes, alignment 8.
    """

    _fields_ = [
        # Tick `k` this answers (unused for a hello).
        ("tick", ctypes.c_uint64),
        # The robot's id.
        ("robot", ctypes.c_uint32),
        # A `CommandKind`.
        ("kind", ctypes.c_uint32),
        # Process id of the agent.
        ("pid", ctypes.c_uint32),
        # `SCHEMA_VERSION` of the agent.
        ("schema", ctypes.c_uint32),
        # `u_r`, right motor voltage, in V.
        ("u_r_v", ctypes.c_double),
        # `u_l`, left motor voltage, in V.
        ("u_l_v", ctypes.c_double),
        # The controller's errors `e1, e2, e3` (m, m, rad).
        ("e", ctypes.c_double * 3),
        # `V_c = [v_c; w_c]`, in m/s and rad/s.
        ("vc", ctypes.c_double * 2),
        # `|W1_hat|_2`.
        ("w1_norm", ctypes.c_double),
        # `|W2_hat|_2`.
        ("w2_norm", ctypes.c_double),
        # `rho_hat`.
        ("rho_hat", ctypes.c_double),
        # For a follower, the tick its leader sent the share it used at tick `tick` (older than
        # `tick` over a delayed or lossy link); `NO_TICK` when it has heard none yet, or for a robot
        # without a leader.
        ("heard_tick", ctypes.c_uint64),
        # Which diagnostics the law reports: `HAS_E`, `HAS_VC`, `HAS_ADAPTATION` or'd; the fields of
        # the others are 0 and logged as empty cells.
        ("diagnostics", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::Command"


class PlantControl(ctypes.Structure):
    """Orchestrator to plant. iceoryx2 type name `formation::PlantControl`, 104 bytes, alignment 8.
    """

    _fields_ = [
        # A `ControlKind`.
        ("kind", ctypes.c_uint32),
        # The robot of ADD_ROBOT / REMOVE_ROBOT.
        ("robot", ctypes.c_uint32),
        # Tick argument of RUN_UNTIL.
        ("tick", ctypes.c_uint64),
        # ADD_ROBOT: the leader.
        ("leader", ctypes.c_uint32),
        # ADD_ROBOT: 1 if `pose` is given, else the plant starts the body 1 m behind its slot.
        ("has_pose", ctypes.c_uint32),
        # ADD_ROBOT: desired separation `l_d`, in m.
        ("separation_m", ctypes.c_double),
        # ADD_ROBOT: desired bearing `psi_d`, in rad.
        ("bearing_rad", ctypes.c_double),
        # ADD_ROBOT: initial `x, y` (m) and `theta` (rad) when `has_pose`.
        ("pose", ctypes.c_double * 3),
        # ADD_ROBOT: friction `mu1..mu4`.
        ("friction", ctypes.c_double * 4),
        # REMOVE_ROBOT: 1 to hand the robot's followers to its leader.
        ("reassign", ctypes.c_uint32),
        # ADD_ROBOT: the process id of the agent started for the robot: only its hello admits the
        # robot (0: the first hello heard).
        ("pid", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::PlantControl"


class PlantEvent(ctypes.Structure):
    """Plant to orchestrator: a change of membership, at a tick boundary. iceoryx2 type name
    `formation::PlantEvent`, 24 bytes, alignment 8.
    """

    _fields_ = [
        # An `EventKind`.
        ("kind", ctypes.c_uint32),
        # The robot.
        ("robot", ctypes.c_uint32),
        # The tick boundary.
        ("tick", ctypes.c_uint64),
        # JOINED: its leader; RELINKED: the new leader; else `NO_ROBOT`.
        ("leader", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::PlantEvent"


class Request(ctypes.Structure):
    """A tool (`orchestrator add-follower`, `orchestrator remove`) to the running orchestrator.
    iceoryx2 type name `formation::Request`, 1136 bytes, alignment 8.
    """

    _fields_ = [
        # Matches the reply to the request.
        ("nonce", ctypes.c_uint64),
        # A `RequestKind`.
        ("kind", ctypes.c_uint32),
        # REMOVE: the robot.
        ("robot", ctypes.c_uint32),
        # ADD_FOLLOWER: the leader.
        ("leader", ctypes.c_uint32),
        # ADD_FOLLOWER: 1 if `pose` is given.
        ("has_pose", ctypes.c_uint32),
        # ADD_FOLLOWER: desired separation, in m.
        ("separation_m", ctypes.c_double),
        # ADD_FOLLOWER: desired bearing, in **degrees**.
        ("bearing_deg", ctypes.c_double),
        # ADD_FOLLOWER: initial `x, y` (m) and `theta` (**degrees**).
        ("pose", ctypes.c_double * 3),
        # REMOVE: 1 to hand the robot's followers to its leader.
        ("reassign", ctypes.c_uint32),
        # ADD_FOLLOWER: length of `command`, 0 for the built-in agent.
        ("command_len", ctypes.c_uint32),
        # ADD_FOLLOWER: a robot of the running group whose process is to host the joiner
        # (`--into-group`), `NO_ROBOT` for a process of its own.
        ("into_group", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
        # ADD_FOLLOWER: the joiner's own agent process, its program and arguments each ended by a
        # NUL byte, UTF-8.
        ("command", ctypes.c_uint8 * REQUEST_COMMAND),
        # ADD_FOLLOWER: the host whose daemon runs the joiner's agent (robots on other hosts:
        # docs/hosts.md), UTF-8, NUL-padded; all zeros for the orchestrator's own host.
        ("host", ctypes.c_uint8 * REQUEST_HOST),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::Request"


class Reply(ctypes.Structure):
    """The orchestrator's answer to a `Request`. iceoryx2 type name `formation::Reply`, 272 bytes,
    alignment 8.
    """

    _fields_ = [
        # The request's nonce.
        ("nonce", ctypes.c_uint64),
        # The tick at which it took effect.
        ("tick", ctypes.c_uint64),
        # A `ReplyStatus`.
        ("status", ctypes.c_uint32),
        # The robot concerned (the new id for ADD_FOLLOWER).
        ("robot", ctypes.c_uint32),
        # Length of `text`.
        ("text_len", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
        # A message for the user, UTF-8.
        ("text", ctypes.c_uint8 * REPLY_TEXT),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::Reply"


class PlantStatus(ctypes.Structure):
    """Plant to orchestrator: where the run is. iceoryx2 type name `formation::PlantStatus`, 40
    bytes, alignment 8.
    """

    _fields_ = [
        # The tick being worked on (measurements published, commands awaited or done).
        ("tick", ctypes.c_uint64),
        # A `Phase`.
        ("phase", ctypes.c_uint32),
        # For `Phase::TimedOut`, the first robot that did not answer.
        ("robot", ctypes.c_uint32),
        # Active robots.
        ("active_robots", ctypes.c_uint32),
        # For a numerical fault (`Phase::Failed` at tick `tick`, robot `robot`): the quantity's code
        # (`plant::Quantity::code`, 1 to 8); 0 for none.
        ("fault_quantity", ctypes.c_uint32),
        # The faulty value.
        ("fault_value", ctypes.c_double),
        # The bound it broke; NaN for a non-finite value.
        ("fault_bound", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::PlantStatus"


class GroupJoin(ctypes.Structure):
    """Orchestrator to a group's agent process (`add-follower --into-group`): host robot `robot`, a
    joiner, in this process beside the robots it runs. The process builds its controller from the
    scenario and this slot (as a joiner's own process does from `--leader --separation
    --bearing-deg`), opens its share and its leader's at the next tick boundary of its own and says
    hello for it; the plant admits it as it admits any joiner, on a hello of process `pid`. iceoryx2
    type name `formation::GroupJoin`, 32 bytes, alignment 8.
    """

    _fields_ = [
        # The group's process id: every other process ignores the message.
        ("pid", ctypes.c_uint32),
        # The joiner's robot id.
        ("robot", ctypes.c_uint32),
        # The joiner's leader.
        ("leader", ctypes.c_uint32),
        # Explicit padding, 0.
        ("_pad", ctypes.c_uint32),
        # Desired separation `l_d`, in m.
        ("separation_m", ctypes.c_double),
        # Desired bearing `psi_d`, in **degrees** (as `--bearing-deg`).
        ("bearing_deg", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as Rust's `#[type_name]`."""
        return "formation::GroupJoin"


# ---- The layout as Rust computes it ----

LAYOUT = {
    "RobotMeasurement": ("formation::RobotMeasurement", 80, 8, (
        ("active", 0, 4),
        ("has_leader", 4, 4),
        ("leader", 8, 4),
        ("next_leader", 12, 4),
        ("owner_pid", 16, 4),
        ("_pad", 20, 4),
        ("x_m", 24, 8),
        ("y_m", 32, 8),
        ("theta_rad", 40, 8),
        ("v_mps", 48, 8),
        ("w_radps", 56, 8),
        ("separation_m", 64, 8),
        ("bearing_rad", 72, 8),
    )),
    "FrameHeader": ("formation::FrameHeader", 24, 8, (
        ("tick", 0, 8),
        ("t_s", 8, 8),
        ("flags", 16, 4),
        ("active_robots", 20, 4),
    )),
    "Share": ("formation::Share", 96, 8, (
        ("tick", 0, 8),
        ("robot", 8, 4),
        ("_pad", 12, 4),
        ("v_mps", 16, 8),
        ("w_radps", 24, 8),
        ("theta_rad", 32, 8),
        ("has_reference", 40, 4),
        ("_pad2", 44, 4),
        ("ref_tick", 48, 8),
        ("x_r_m", 56, 8),
        ("y_r_m", 64, 8),
        ("theta_r_rad", 72, 8),
        ("v_r_mps", 80, 8),
        ("w_r_radps", 88, 8),
    )),
    "Command": ("formation::Command", 120, 8, (
        ("tick", 0, 8),
        ("robot", 8, 4),
        ("kind", 12, 4),
        ("pid", 16, 4),
        ("schema", 20, 4),
        ("u_r_v", 24, 8),
        ("u_l_v", 32, 8),
        ("e", 40, 24),
        ("vc", 64, 16),
        ("w1_norm", 80, 8),
        ("w2_norm", 88, 8),
        ("rho_hat", 96, 8),
        ("heard_tick", 104, 8),
        ("diagnostics", 112, 4),
        ("_pad", 116, 4),
    )),
    "PlantControl": ("formation::PlantControl", 104, 8, (
        ("kind", 0, 4),
        ("robot", 4, 4),
        ("tick", 8, 8),
        ("leader", 16, 4),
        ("has_pose", 20, 4),
        ("separation_m", 24, 8),
        ("bearing_rad", 32, 8),
        ("pose", 40, 24),
        ("friction", 64, 32),
        ("reassign", 96, 4),
        ("pid", 100, 4),
    )),
    "PlantEvent": ("formation::PlantEvent", 24, 8, (
        ("kind", 0, 4),
        ("robot", 4, 4),
        ("tick", 8, 8),
        ("leader", 16, 4),
        ("_pad", 20, 4),
    )),
    "Request": ("formation::Request", 1136, 8, (
        ("nonce", 0, 8),
        ("kind", 8, 4),
        ("robot", 12, 4),
        ("leader", 16, 4),
        ("has_pose", 20, 4),
        ("separation_m", 24, 8),
        ("bearing_deg", 32, 8),
        ("pose", 40, 24),
        ("reassign", 64, 4),
        ("command_len", 68, 4),
        ("into_group", 72, 4),
        ("_pad", 76, 4),
        ("command", 80, 1024),
        ("host", 1104, 32),
    )),
    "Reply": ("formation::Reply", 272, 8, (
        ("nonce", 0, 8),
        ("tick", 8, 8),
        ("status", 16, 4),
        ("robot", 20, 4),
        ("text_len", 24, 4),
        ("_pad", 28, 4),
        ("text", 32, 240),
    )),
    "PlantStatus": ("formation::PlantStatus", 40, 8, (
        ("tick", 0, 8),
        ("phase", 8, 4),
        ("robot", 12, 4),
        ("active_robots", 16, 4),
        ("fault_quantity", 20, 4),
        ("fault_value", 24, 8),
        ("fault_bound", 32, 8),
    )),
    "GroupJoin": ("formation::GroupJoin", 32, 8, (
        ("pid", 0, 4),
        ("robot", 4, 4),
        ("leader", 8, 4),
        ("_pad", 12, 4),
        ("separation_m", 16, 8),
        ("bearing_deg", 24, 8),
    )),
}
"""Per payload: `(type name, size_of, align_of, ((field, offset_of!, size), ...))`, in bytes, from
the Rust types; the structures above must have exactly these.
"""

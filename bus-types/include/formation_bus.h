/* formation_bus.h: every message of the formation co-simulation's bus (iceoryx2 0.10.0),
 * bus schema v7, for agents and tools written in C. docs/protocol.md says how they are used.
 *
 * Generated from the Rust crate bus-types (src/layout.rs and the doc comments of src/) by
 *   UPDATE_PROTOCOL=1 cargo test -p bus-types --test protocol_files
 * Do not edit: edit those and regenerate. */
#pragma once

#include <stddef.h>
#include <stdint.h>

/* ---- Constants ---- */

/* Version of the message layouts; bump it with any change to a bus payload. */
#define FORMATION_SCHEMA_VERSION UINT32_C(7)
/* Attribute key holding `SCHEMA_VERSION`. */
#define FORMATION_SCHEMA_KEY "formation.schema"
/* Most robots any simulation can hold: robot ids run from 0 to `MAX_ROBOTS - 1`. How many one
 * simulation holds is set when it starts (`Capacity`), and sizes its measurement frame and its
 * services.
 */
#define FORMATION_MAX_ROBOTS 10000
/* Robots a simulation holds unless it says otherwise (`spawn --max-robots`), at the least: room for
 * a run of a few robots to take joiners.
 */
#define FORMATION_DEFAULT_ROBOTS UINT32_C(64)
/* Nodes of a simulation beside its agents, tools and viewers: the plant, the orchestrator, a bridge
 * or host daemon, and monitors.
 */
#define FORMATION_SYSTEM_NODES 8
/* Most tools (`add-follower`, `remove`) one simulation serves at once: the publishers of `requests`
 * and the subscribers of `replies`. A tool holds its two ports from its request to its reply (a few
 * ms, or until the change it asked for is made at a tick boundary); one more finds the services
 * full and says so.
 */
#define FORMATION_MAX_TOOLS 32
/* Viewers (`orchestrator view --sim`) the measurement service has room for beyond every process a
 * run needs: a viewer opens only that service, with one subscriber, so up to this many never take a
 * robot's or a tool's place (its `max_nodes` and `max_subscribers` count them on top of the run's
 * agents, the plant, the orchestrator and monitors).
 */
#define FORMATION_MAX_VIEWERS 4
/* "No robot" in a robot-id field. */
#define FORMATION_NO_ROBOT UINT32_C(4294967295)
/* "No tick" in a tick field. */
#define FORMATION_NO_TICK UINT64_C(18446744073709551615)
/* Flag of `FrameHeader::flags`: the run is over; agents exit. */
#define FORMATION_FRAME_STOP UINT32_C(1)
/* Flag of `Command::diagnostics`: `e` holds the law's errors. */
#define FORMATION_HAS_E UINT32_C(1)
/* Flag of `Command::diagnostics`: `vc` holds the velocity command. */
#define FORMATION_HAS_VC UINT32_C(2)
/* Flag of `Command::diagnostics`: `w1_norm`, `w2_norm`, `rho_hat` hold adaptive estimates. */
#define FORMATION_HAS_ADAPTATION UINT32_C(4)
/* Longest `Reply` message, in bytes. */
#define FORMATION_REPLY_TEXT 240
/* Longest agent command of a `Request`, in bytes. */
#define FORMATION_REQUEST_COMMAND 1024
/* Longest host name of a `Request`, in bytes. */
#define FORMATION_REQUEST_HOST 32
/* The flag naming the simulation (the bus namespace shared with the orchestrator and plant). */
#define FORMATION_SIM_FLAG "--sim"
/* The flag naming the resolved scenario file (the run's `OUT/scenario.toml`) or a built-in. */
#define FORMATION_SCENARIO_FLAG "--scenario"
/* The flag with the agent's robot id; repeated, once per robot, for a process that runs a group of
 * robots (`spawn --robots-per-agent`).
 */
#define FORMATION_ROBOT_FLAG "--robot"
/* The flag with the run's wait mode (`WaitMode`'s text). */
#define FORMATION_WAIT_FLAG "--wait"
/* The flag with a joining robot's leader id. */
#define FORMATION_LEADER_FLAG "--leader"
/* The flag with a joining robot's desired separation `l_d`, in m. */
#define FORMATION_SEPARATION_FLAG "--separation"
/* The flag with a joining robot's desired bearing `psi_d`, in degrees. */
#define FORMATION_BEARING_DEG_FLAG "--bearing-deg"
/* The value of the attribute `SCHEMA_KEY` on every pub-sub service: `SCHEMA_VERSION` in decimal. */
#define FORMATION_SCHEMA_VALUE "7"

/* ---- Service and node names: printf formats, %s the simulation name, %u a robot id
 * (or a pid) ---- */

/* Plant to agents: the measurement frame (`FrameHeader` and a slice of `RobotMeasurement`, pub-sub)
 * and its wake-up (event).
 */
#define FORMATION_SERVICE_MEASUREMENTS "formation/%s/measurements"
/* Agents to plant: `Command` (pub-sub) and its wake-up (event). */
#define FORMATION_SERVICE_COMMANDS "formation/%s/commands"
/* Robot `id` to its followers: `Share` (pub-sub) and its wake-up (event). */
#define FORMATION_SERVICE_SHARE "formation/%s/robot/%u/share"
/* Orchestrator to plant: `PlantControl` (pub-sub) and its wake-up (event). */
#define FORMATION_SERVICE_CONTROL "formation/%s/control"
/* Plant to orchestrator: `PlantStatus` (pub-sub). */
#define FORMATION_SERVICE_STATUS "formation/%s/status"
/* Plant to orchestrator: `PlantEvent` (pub-sub). */
#define FORMATION_SERVICE_EVENTS "formation/%s/events"
/* Tools to orchestrator: `Request` (pub-sub). */
#define FORMATION_SERVICE_REQUESTS "formation/%s/requests"
/* Orchestrator to tools: `Reply` (pub-sub). */
#define FORMATION_SERVICE_REPLIES "formation/%s/replies"
/* Orchestrator to the agent processes of groups: `GroupJoin` (pub-sub), a joiner to host
 * (`add-follower --into-group`).
 */
#define FORMATION_SERVICE_GROUP_JOINS "formation/%s/group-joins"
/* Node name of the orchestrator. */
#define FORMATION_NODE_ORCHESTRATOR "formation/%s/orchestrator"
/* Node name of the plant. */
#define FORMATION_NODE_PLANT "formation/%s/plant"
/* Node name of robot `id`'s agent. */
#define FORMATION_NODE_AGENT "formation/%s/robot/%u"
/* Node name of a tool process (`add-follower`, `remove`). */
#define FORMATION_NODE_TOOL "formation/%s/tool/%u"
/* Node name of a viewer (`orchestrator view --sim`), a read-only subscriber of the measurements. */
#define FORMATION_NODE_VIEW "formation/%s/view/%u"
/* Node name of the bridge (`formation-host bridge`) that relays the robots of host `host`. */
#define FORMATION_NODE_BRIDGE "formation/%s/bridge/{host}"
/* Node name of the host daemon (`formation-host serve`) in the simulation it runs on its own host
 * (there the simulation is named `Self::on_host`).
 */
#define FORMATION_NODE_HOST "formation/%s/host"

/* ---- Codes ---- */

/* CommandKind: Kind of a `Command` sample (field `kind`). */
/* The voltages of tick `tick`: the agent's answer to that tick's frame. */
#define FORMATION_COMMAND_KIND_VOLTAGES UINT32_C(0)
/* "I am ready": the agent's ports exist. Repeated every 50 ms until the robot is active in a frame;
 * only `robot`, `pid` and `schema` are read.
 */
#define FORMATION_COMMAND_KIND_HELLO UINT32_C(1)

/* ControlKind: Kind of a `PlantControl` message (field `kind`). */
/* Run every tick up to and including `tick` (`u64::MAX`: no limit); used for pacing. */
#define FORMATION_CONTROL_KIND_RUN_UNTIL UINT32_C(0)
/* Stop: at the next tick boundary, or at once while the plant waits for commands (the tick in
 * progress is then not logged); flush the log, tell the agents, exit.
 */
#define FORMATION_CONTROL_KIND_STOP UINT32_C(1)
/* A follower will join: admit `robot` at the first tick boundary after its hello (from process
 * `pid`, unless 0), with `leader`, `separation_m`, `bearing_rad`, `friction` and, if `has_pose`,
 * the pose.
 */
#define FORMATION_CONTROL_KIND_ADD_ROBOT UINT32_C(2)
/* `robot` leaves (after the current tick, or, while its join is pending, at once); with `reassign`
 * = 1 its followers then follow its own leader at the same separation and bearing.
 */
#define FORMATION_CONTROL_KIND_REMOVE_ROBOT UINT32_C(3)

/* EventKind: Kind of a `PlantEvent` (field `kind`). */
/* `robot` is in the simulation from tick `tick` on, following `leader`. */
#define FORMATION_EVENT_KIND_JOINED UINT32_C(0)
/* `robot` left; its last logged tick is `tick - 1`. */
#define FORMATION_EVENT_KIND_LEFT UINT32_C(1)
/* `robot`'s pending join was cancelled before it was admitted. */
#define FORMATION_EVENT_KIND_JOIN_DROPPED UINT32_C(2)
/* `robot` now follows `leader` (a reassignment), from tick `tick` on. */
#define FORMATION_EVENT_KIND_RELINKED UINT32_C(3)

/* RequestKind: Kind of a `Request` (field `kind`). */
/* Start one more follower (`orchestrator add-follower`). */
#define FORMATION_REQUEST_KIND_ADD_FOLLOWER UINT32_C(0)
/* Remove a robot (`orchestrator remove`). */
#define FORMATION_REQUEST_KIND_REMOVE UINT32_C(1)

/* Phase: Phase of a `PlantStatus` (field `phase`). */
/* Waiting for every agent's hello. */
#define FORMATION_PHASE_STARTING UINT32_C(0)
/* Ticking. */
#define FORMATION_PHASE_RUNNING UINT32_C(1)
/* Every tick done, log flushed. */
#define FORMATION_PHASE_FINISHED UINT32_C(2)
/* Stopped on request before the end, log flushed. */
#define FORMATION_PHASE_STOPPED UINT32_C(3)
/* A robot sent no command within the tick timeout; `robot` names it, log flushed. */
#define FORMATION_PHASE_TIMED_OUT UINT32_C(4)
/* The plant failed otherwise (see its stderr, and `fault_quantity` for a numerical fault), log
 * flushed as far as possible.
 */
#define FORMATION_PHASE_FAILED UINT32_C(5)

/* ReplyStatus: Status of a `Reply` (field `status`). */
/* Done: the robot joined or left at tick `tick`. */
#define FORMATION_REPLY_STATUS_DONE UINT32_C(0)
/* Refused: a bad request (unknown leader or robot, bad numbers, no id left); nothing changed. */
#define FORMATION_REPLY_STATUS_REFUSED UINT32_C(1)
/* Tried and failed (the agent did not start or was not admitted, the run ended). */
#define FORMATION_REPLY_STATUS_FAILED UINT32_C(2)

/* PlantExit: Exit code of the `plant` process. */
/* Every tick done, log flushed. */
#define FORMATION_PLANT_EXIT_FINISHED 0
/* A failure (see stderr): a bus or IO error, no hello within the startup timeout. */
#define FORMATION_PLANT_EXIT_FAILED 1
/* The command line was refused (clap's usage error); the plant did not start. */
#define FORMATION_PLANT_EXIT_USAGE 2
/* Stopped on request (orchestrator, SIGINT or SIGTERM), log flushed. */
#define FORMATION_PLANT_EXIT_STOPPED 3
/* A robot sent no command within the tick timeout, log flushed. */
#define FORMATION_PLANT_EXIT_TIMED_OUT 4
/* A robot's state or command went non-finite or out of its sanity bounds, log flushed. */
#define FORMATION_PLANT_EXIT_NUMERICAL_FAULT 5

/* AgentExit: Exit code of an `agent` process. */
/* The run ended normally: the plant's stop frame, the robot's removal, SIGINT or SIGTERM. */
#define FORMATION_AGENT_EXIT_OK 0
/* A failure (see stderr): a bus error, the plant gone, a controller error. */
#define FORMATION_AGENT_EXIT_FAILED 1
/* Bad input: the scenario cannot be loaded, the robot id is not in it (and no `--leader`), or the
 * command line was refused.
 */
#define FORMATION_AGENT_EXIT_BAD_INPUT 2
/* Refused: another process answers for this robot in the running simulation (its hello came first;
 * the frame's `owner_pid` names it), so this one is a stray and sent nothing.
 */
#define FORMATION_AGENT_EXIT_REFUSED 3

/* BridgeExit: Exit code of a `formation-host bridge` process (crate `formation-hosts`), the
 * orchestrator's link to the robots it runs on another host: the orchestrator turns each into a
 * message naming the host and its robots.
 */
/* The run ended (the plant's stop frame relayed, or SIGTERM from the orchestrator) and the host
 * stopped its agents.
 */
#define FORMATION_BRIDGE_EXIT_OK 0
/* A failure (see stderr): a bus or zenoh error. */
#define FORMATION_BRIDGE_EXIT_FAILED 1
/* Bad input: the command line, the scenario or the zenoh configuration was refused. */
#define FORMATION_BRIDGE_EXIT_BAD_INPUT 2
/* The host's `formation-host serve` daemon went away mid-run (its zenoh liveliness token was
 * withdrawn: the daemon died, or the connection to it was lost).
 */
#define FORMATION_BRIDGE_EXIT_HOST_LOST 3
/* The host refused the simulation: another bus schema or layout, or a simulation of that name
 * already runs there.
 */
#define FORMATION_BRIDGE_EXIT_REFUSED 4
/* No daemon of that host name answered within the startup timeout. */
#define FORMATION_BRIDGE_EXIT_HOST_NOT_FOUND 5

/* OrchestratorExit: Exit code of the `orchestrator`. */
/* The run finished and every output was written. */
#define FORMATION_ORCHESTRATOR_EXIT_OK 0
/* The run failed: a child process died or stopped answering, or an output could not be written. */
#define FORMATION_ORCHESTRATOR_EXIT_RUN_FAILED 1
/* Bad input: a malformed or invalid scenario, or bad command-line flags. */
#define FORMATION_ORCHESTRATOR_EXIT_BAD_INPUT 2
/* Another orchestrator is already running a simulation of the same `--sim` name. */
#define FORMATION_ORCHESTRATOR_EXIT_SIM_NAME_IN_USE 3
/* Stopped by Ctrl-C (SIGINT) or SIGTERM; the partial log was kept. */
#define FORMATION_ORCHESTRATOR_EXIT_INTERRUPTED 130

/* ---- Payloads ---- */

/* What the plant measures of one robot at tick `k` (docs/model.md §1, Sensors). iceoryx2 type name
 * "formation::RobotMeasurement", 80 bytes, alignment 8.
 */
#define FORMATION_ROBOT_MEASUREMENT_TYPE_NAME "formation::RobotMeasurement"
typedef struct FormationRobotMeasurement {
    /* 1 if the robot is in the simulation at this tick, 0 for an empty entry (all of whose fields
     * are 0).
     */
    uint32_t active;
    /* 1 if `separation_m` and `bearing_rad` hold the sensing of a leader, else 0. */
    uint32_t has_leader;
    /* The leader sensed at this tick (`NO_ROBOT` for none). */
    uint32_t leader;
    /* The leader from the next tick on: differs from `leader` one tick before a reassignment, so
     * that the follower can subscribe to its new leader's share in time.
     */
    uint32_t next_leader;
    /* Process id of the agent whose commands count for this robot: the one whose hello the plant
     * heard first. An agent of another pid that finds its robot's entry active with this pid is a
     * stray and exits (`AgentExit::Refused`).
     */
    uint32_t owner_pid;
    /* Explicit padding, 0. */
    uint32_t _pad;
    /* Axle midpoint `x`, in m. */
    double x_m;
    /* Axle midpoint `y`, in m. */
    double y_m;
    /* Heading `theta` (unwrapped), in rad. */
    double theta_rad;
    /* Linear velocity `v`, in m/s. */
    double v_mps;
    /* Angular velocity `w`, in rad/s. */
    double w_radps;
    /* Separation `l_ij` to the leader, in m. */
    double separation_m;
    /* Bearing `psi_ij` in the leader's frame, in rad. */
    double bearing_rad;
} FormationRobotMeasurement;
_Static_assert(sizeof(FormationRobotMeasurement) == 80, "FormationRobotMeasurement: size");
_Static_assert(_Alignof(FormationRobotMeasurement) == 8, "FormationRobotMeasurement: alignment");
_Static_assert(offsetof(FormationRobotMeasurement, active) == 0, "FormationRobotMeasurement.active: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->active) == 4, "FormationRobotMeasurement.active: size");
_Static_assert(offsetof(FormationRobotMeasurement, has_leader) == 4, "FormationRobotMeasurement.has_leader: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->has_leader) == 4, "FormationRobotMeasurement.has_leader: size");
_Static_assert(offsetof(FormationRobotMeasurement, leader) == 8, "FormationRobotMeasurement.leader: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->leader) == 4, "FormationRobotMeasurement.leader: size");
_Static_assert(offsetof(FormationRobotMeasurement, next_leader) == 12, "FormationRobotMeasurement.next_leader: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->next_leader) == 4, "FormationRobotMeasurement.next_leader: size");
_Static_assert(offsetof(FormationRobotMeasurement, owner_pid) == 16, "FormationRobotMeasurement.owner_pid: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->owner_pid) == 4, "FormationRobotMeasurement.owner_pid: size");
_Static_assert(offsetof(FormationRobotMeasurement, _pad) == 20, "FormationRobotMeasurement._pad: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->_pad) == 4, "FormationRobotMeasurement._pad: size");
_Static_assert(offsetof(FormationRobotMeasurement, x_m) == 24, "FormationRobotMeasurement.x_m: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->x_m) == 8, "FormationRobotMeasurement.x_m: size");
_Static_assert(offsetof(FormationRobotMeasurement, y_m) == 32, "FormationRobotMeasurement.y_m: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->y_m) == 8, "FormationRobotMeasurement.y_m: size");
_Static_assert(offsetof(FormationRobotMeasurement, theta_rad) == 40, "FormationRobotMeasurement.theta_rad: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->theta_rad) == 8, "FormationRobotMeasurement.theta_rad: size");
_Static_assert(offsetof(FormationRobotMeasurement, v_mps) == 48, "FormationRobotMeasurement.v_mps: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->v_mps) == 8, "FormationRobotMeasurement.v_mps: size");
_Static_assert(offsetof(FormationRobotMeasurement, w_radps) == 56, "FormationRobotMeasurement.w_radps: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->w_radps) == 8, "FormationRobotMeasurement.w_radps: size");
_Static_assert(offsetof(FormationRobotMeasurement, separation_m) == 64, "FormationRobotMeasurement.separation_m: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->separation_m) == 8, "FormationRobotMeasurement.separation_m: size");
_Static_assert(offsetof(FormationRobotMeasurement, bearing_rad) == 72, "FormationRobotMeasurement.bearing_rad: offset");
_Static_assert(sizeof(((FormationRobotMeasurement *)0)->bearing_rad) == 8, "FormationRobotMeasurement.bearing_rad: size");

/* The header of one tick's measurement frame, published by the plant as the sample's user header;
 * the payload is a slice of `RobotMeasurement`s in which entry `i` is robot id `i`, as long as the
 * run's `Capacity::robots` (ids 0 to that less one). iceoryx2 type name "formation::FrameHeader",
 * 24 bytes, alignment 8.
 */
#define FORMATION_FRAME_HEADER_TYPE_NAME "formation::FrameHeader"
typedef struct FormationFrameHeader {
    /* Tick `k`. */
    uint64_t tick;
    /* `t_k = k h`, in s. */
    double t_s;
    /* `FRAME_STOP` or 0. */
    uint32_t flags;
    /* Number of active robots. */
    uint32_t active_robots;
} FormationFrameHeader;
_Static_assert(sizeof(FormationFrameHeader) == 24, "FormationFrameHeader: size");
_Static_assert(_Alignof(FormationFrameHeader) == 8, "FormationFrameHeader: alignment");
_Static_assert(offsetof(FormationFrameHeader, tick) == 0, "FormationFrameHeader.tick: offset");
_Static_assert(sizeof(((FormationFrameHeader *)0)->tick) == 8, "FormationFrameHeader.tick: size");
_Static_assert(offsetof(FormationFrameHeader, t_s) == 8, "FormationFrameHeader.t_s: offset");
_Static_assert(sizeof(((FormationFrameHeader *)0)->t_s) == 8, "FormationFrameHeader.t_s: size");
_Static_assert(offsetof(FormationFrameHeader, flags) == 16, "FormationFrameHeader.flags: offset");
_Static_assert(sizeof(((FormationFrameHeader *)0)->flags) == 4, "FormationFrameHeader.flags: size");
_Static_assert(offsetof(FormationFrameHeader, active_robots) == 20, "FormationFrameHeader.active_robots: offset");
_Static_assert(sizeof(((FormationFrameHeader *)0)->active_robots) == 4, "FormationFrameHeader.active_robots: size");

/* What a robot shares with its followers at tick `k` over the wireless link (Assumptions 2-3): its
 * own measured `v, w, theta`, and the newest sample of the formation root's reference it has (the
 * root's own; a follower relays the one it heard last: one hop per tick). The paper's law ignores
 * the sample; the trail law keeps its slot along it. iceoryx2 type name "formation::Share", 96
 * bytes, alignment 8.
 */
#define FORMATION_SHARE_TYPE_NAME "formation::Share"
typedef struct FormationShare {
    /* Tick `k`. */
    uint64_t tick;
    /* The sharing robot's id. */
    uint32_t robot;
    /* Explicit padding, 0. */
    uint32_t _pad;
    /* Measured `v`, in m/s. */
    double v_mps;
    /* Measured `w`, in rad/s. */
    double w_radps;
    /* Measured `theta` (unwrapped), in rad. */
    double theta_rad;
    /* 1 if the `*_r` fields hold a sample of the root's reference, else 0 (and they are 0). */
    uint32_t has_reference;
    /* Explicit padding, 0. */
    uint32_t _pad2;
    /* The tick `k'` of the reference sample (at most `tick`). */
    uint64_t ref_tick;
    /* `x_r(t_k')`, in m. */
    double x_r_m;
    /* `y_r(t_k')`, in m. */
    double y_r_m;
    /* `theta_r(t_k')` (unwrapped), in rad. */
    double theta_r_rad;
    /* `v_r(t_k')`, in m/s. */
    double v_r_mps;
    /* `w_r(t_k')`, in rad/s. */
    double w_r_radps;
} FormationShare;
_Static_assert(sizeof(FormationShare) == 96, "FormationShare: size");
_Static_assert(_Alignof(FormationShare) == 8, "FormationShare: alignment");
_Static_assert(offsetof(FormationShare, tick) == 0, "FormationShare.tick: offset");
_Static_assert(sizeof(((FormationShare *)0)->tick) == 8, "FormationShare.tick: size");
_Static_assert(offsetof(FormationShare, robot) == 8, "FormationShare.robot: offset");
_Static_assert(sizeof(((FormationShare *)0)->robot) == 4, "FormationShare.robot: size");
_Static_assert(offsetof(FormationShare, _pad) == 12, "FormationShare._pad: offset");
_Static_assert(sizeof(((FormationShare *)0)->_pad) == 4, "FormationShare._pad: size");
_Static_assert(offsetof(FormationShare, v_mps) == 16, "FormationShare.v_mps: offset");
_Static_assert(sizeof(((FormationShare *)0)->v_mps) == 8, "FormationShare.v_mps: size");
_Static_assert(offsetof(FormationShare, w_radps) == 24, "FormationShare.w_radps: offset");
_Static_assert(sizeof(((FormationShare *)0)->w_radps) == 8, "FormationShare.w_radps: size");
_Static_assert(offsetof(FormationShare, theta_rad) == 32, "FormationShare.theta_rad: offset");
_Static_assert(sizeof(((FormationShare *)0)->theta_rad) == 8, "FormationShare.theta_rad: size");
_Static_assert(offsetof(FormationShare, has_reference) == 40, "FormationShare.has_reference: offset");
_Static_assert(sizeof(((FormationShare *)0)->has_reference) == 4, "FormationShare.has_reference: size");
_Static_assert(offsetof(FormationShare, _pad2) == 44, "FormationShare._pad2: offset");
_Static_assert(sizeof(((FormationShare *)0)->_pad2) == 4, "FormationShare._pad2: size");
_Static_assert(offsetof(FormationShare, ref_tick) == 48, "FormationShare.ref_tick: offset");
_Static_assert(sizeof(((FormationShare *)0)->ref_tick) == 8, "FormationShare.ref_tick: size");
_Static_assert(offsetof(FormationShare, x_r_m) == 56, "FormationShare.x_r_m: offset");
_Static_assert(sizeof(((FormationShare *)0)->x_r_m) == 8, "FormationShare.x_r_m: size");
_Static_assert(offsetof(FormationShare, y_r_m) == 64, "FormationShare.y_r_m: offset");
_Static_assert(sizeof(((FormationShare *)0)->y_r_m) == 8, "FormationShare.y_r_m: size");
_Static_assert(offsetof(FormationShare, theta_r_rad) == 72, "FormationShare.theta_r_rad: offset");
_Static_assert(sizeof(((FormationShare *)0)->theta_r_rad) == 8, "FormationShare.theta_r_rad: size");
_Static_assert(offsetof(FormationShare, v_r_mps) == 80, "FormationShare.v_r_mps: offset");
_Static_assert(sizeof(((FormationShare *)0)->v_r_mps) == 8, "FormationShare.v_r_mps: size");
_Static_assert(offsetof(FormationShare, w_r_radps) == 88, "FormationShare.w_r_radps: offset");
_Static_assert(sizeof(((FormationShare *)0)->w_r_radps) == 8, "FormationShare.w_r_radps: size");

/* One robot's answer to a tick, an entry of its agent's commands sample: the voltages `u_k` and the
 * controller's diagnostics. iceoryx2 type name "formation::Command", 120 bytes, alignment 8.
 */
#define FORMATION_COMMAND_TYPE_NAME "formation::Command"
typedef struct FormationCommand {
    /* Tick `k` this answers (unused for a hello). */
    uint64_t tick;
    /* The robot's id. */
    uint32_t robot;
    /* A `CommandKind`. */
    uint32_t kind;
    /* Process id of the agent. */
    uint32_t pid;
    /* `SCHEMA_VERSION` of the agent. */
    uint32_t schema;
    /* `u_r`, right motor voltage, in V. */
    double u_r_v;
    /* `u_l`, left motor voltage, in V. */
    double u_l_v;
    /* The controller's errors `e1, e2, e3` (m, m, rad). */
    double e[3];
    /* `V_c = [v_c; w_c]`, in m/s and rad/s. */
    double vc[2];
    /* `|W1_hat|_2`. */
    double w1_norm;
    /* `|W2_hat|_2`. */
    double w2_norm;
    /* `rho_hat`. */
    double rho_hat;
    /* For a follower, the tick its leader sent the share it used at tick `tick` (older than `tick`
     * over a delayed or lossy link); `NO_TICK` when it has heard none yet, or for a robot without a
     * leader.
     */
    uint64_t heard_tick;
    /* Which diagnostics the law reports: `HAS_E`, `HAS_VC`, `HAS_ADAPTATION` or'd; the fields of
     * the others are 0 and logged as empty cells.
     */
    uint32_t diagnostics;
    /* Explicit padding, 0. */
    uint32_t _pad;
} FormationCommand;
_Static_assert(sizeof(FormationCommand) == 120, "FormationCommand: size");
_Static_assert(_Alignof(FormationCommand) == 8, "FormationCommand: alignment");
_Static_assert(offsetof(FormationCommand, tick) == 0, "FormationCommand.tick: offset");
_Static_assert(sizeof(((FormationCommand *)0)->tick) == 8, "FormationCommand.tick: size");
_Static_assert(offsetof(FormationCommand, robot) == 8, "FormationCommand.robot: offset");
_Static_assert(sizeof(((FormationCommand *)0)->robot) == 4, "FormationCommand.robot: size");
_Static_assert(offsetof(FormationCommand, kind) == 12, "FormationCommand.kind: offset");
_Static_assert(sizeof(((FormationCommand *)0)->kind) == 4, "FormationCommand.kind: size");
_Static_assert(offsetof(FormationCommand, pid) == 16, "FormationCommand.pid: offset");
_Static_assert(sizeof(((FormationCommand *)0)->pid) == 4, "FormationCommand.pid: size");
_Static_assert(offsetof(FormationCommand, schema) == 20, "FormationCommand.schema: offset");
_Static_assert(sizeof(((FormationCommand *)0)->schema) == 4, "FormationCommand.schema: size");
_Static_assert(offsetof(FormationCommand, u_r_v) == 24, "FormationCommand.u_r_v: offset");
_Static_assert(sizeof(((FormationCommand *)0)->u_r_v) == 8, "FormationCommand.u_r_v: size");
_Static_assert(offsetof(FormationCommand, u_l_v) == 32, "FormationCommand.u_l_v: offset");
_Static_assert(sizeof(((FormationCommand *)0)->u_l_v) == 8, "FormationCommand.u_l_v: size");
_Static_assert(offsetof(FormationCommand, e) == 40, "FormationCommand.e: offset");
_Static_assert(sizeof(((FormationCommand *)0)->e) == 24, "FormationCommand.e: size");
_Static_assert(offsetof(FormationCommand, vc) == 64, "FormationCommand.vc: offset");
_Static_assert(sizeof(((FormationCommand *)0)->vc) == 16, "FormationCommand.vc: size");
_Static_assert(offsetof(FormationCommand, w1_norm) == 80, "FormationCommand.w1_norm: offset");
_Static_assert(sizeof(((FormationCommand *)0)->w1_norm) == 8, "FormationCommand.w1_norm: size");
_Static_assert(offsetof(FormationCommand, w2_norm) == 88, "FormationCommand.w2_norm: offset");
_Static_assert(sizeof(((FormationCommand *)0)->w2_norm) == 8, "FormationCommand.w2_norm: size");
_Static_assert(offsetof(FormationCommand, rho_hat) == 96, "FormationCommand.rho_hat: offset");
_Static_assert(sizeof(((FormationCommand *)0)->rho_hat) == 8, "FormationCommand.rho_hat: size");
_Static_assert(offsetof(FormationCommand, heard_tick) == 104, "FormationCommand.heard_tick: offset");
_Static_assert(sizeof(((FormationCommand *)0)->heard_tick) == 8, "FormationCommand.heard_tick: size");
_Static_assert(offsetof(FormationCommand, diagnostics) == 112, "FormationCommand.diagnostics: offset");
_Static_assert(sizeof(((FormationCommand *)0)->diagnostics) == 4, "FormationCommand.diagnostics: size");
_Static_assert(offsetof(FormationCommand, _pad) == 116, "FormationCommand._pad: offset");
_Static_assert(sizeof(((FormationCommand *)0)->_pad) == 4, "FormationCommand._pad: size");

/* Orchestrator to plant. iceoryx2 type name "formation::PlantControl", 104 bytes, alignment 8. */
#define FORMATION_PLANT_CONTROL_TYPE_NAME "formation::PlantControl"
typedef struct FormationPlantControl {
    /* A `ControlKind`. */
    uint32_t kind;
    /* The robot of ADD_ROBOT / REMOVE_ROBOT. */
    uint32_t robot;
    /* Tick argument of RUN_UNTIL. */
    uint64_t tick;
    /* ADD_ROBOT: the leader. */
    uint32_t leader;
    /* ADD_ROBOT: 1 if `pose` is given, else the plant starts the body 1 m behind its slot. */
    uint32_t has_pose;
    /* ADD_ROBOT: desired separation `l_d`, in m. */
    double separation_m;
    /* ADD_ROBOT: desired bearing `psi_d`, in rad. */
    double bearing_rad;
    /* ADD_ROBOT: initial `x, y` (m) and `theta` (rad) when `has_pose`. */
    double pose[3];
    /* ADD_ROBOT: friction `mu1..mu4`. */
    double friction[4];
    /* REMOVE_ROBOT: 1 to hand the robot's followers to its leader. */
    uint32_t reassign;
    /* ADD_ROBOT: the process id of the agent started for the robot: only its hello admits the robot
     * (0: the first hello heard).
     */
    uint32_t pid;
} FormationPlantControl;
_Static_assert(sizeof(FormationPlantControl) == 104, "FormationPlantControl: size");
_Static_assert(_Alignof(FormationPlantControl) == 8, "FormationPlantControl: alignment");
_Static_assert(offsetof(FormationPlantControl, kind) == 0, "FormationPlantControl.kind: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->kind) == 4, "FormationPlantControl.kind: size");
_Static_assert(offsetof(FormationPlantControl, robot) == 4, "FormationPlantControl.robot: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->robot) == 4, "FormationPlantControl.robot: size");
_Static_assert(offsetof(FormationPlantControl, tick) == 8, "FormationPlantControl.tick: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->tick) == 8, "FormationPlantControl.tick: size");
_Static_assert(offsetof(FormationPlantControl, leader) == 16, "FormationPlantControl.leader: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->leader) == 4, "FormationPlantControl.leader: size");
_Static_assert(offsetof(FormationPlantControl, has_pose) == 20, "FormationPlantControl.has_pose: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->has_pose) == 4, "FormationPlantControl.has_pose: size");
_Static_assert(offsetof(FormationPlantControl, separation_m) == 24, "FormationPlantControl.separation_m: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->separation_m) == 8, "FormationPlantControl.separation_m: size");
_Static_assert(offsetof(FormationPlantControl, bearing_rad) == 32, "FormationPlantControl.bearing_rad: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->bearing_rad) == 8, "FormationPlantControl.bearing_rad: size");
_Static_assert(offsetof(FormationPlantControl, pose) == 40, "FormationPlantControl.pose: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->pose) == 24, "FormationPlantControl.pose: size");
_Static_assert(offsetof(FormationPlantControl, friction) == 64, "FormationPlantControl.friction: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->friction) == 32, "FormationPlantControl.friction: size");
_Static_assert(offsetof(FormationPlantControl, reassign) == 96, "FormationPlantControl.reassign: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->reassign) == 4, "FormationPlantControl.reassign: size");
_Static_assert(offsetof(FormationPlantControl, pid) == 100, "FormationPlantControl.pid: offset");
_Static_assert(sizeof(((FormationPlantControl *)0)->pid) == 4, "FormationPlantControl.pid: size");

/* Plant to orchestrator: a change of membership, at a tick boundary. iceoryx2 type name
 * "formation::PlantEvent", 24 bytes, alignment 8.
 */
#define FORMATION_PLANT_EVENT_TYPE_NAME "formation::PlantEvent"
typedef struct FormationPlantEvent {
    /* An `EventKind`. */
    uint32_t kind;
    /* The robot. */
    uint32_t robot;
    /* The tick boundary. */
    uint64_t tick;
    /* JOINED: its leader; RELINKED: the new leader; else `NO_ROBOT`. */
    uint32_t leader;
    /* Explicit padding, 0. */
    uint32_t _pad;
} FormationPlantEvent;
_Static_assert(sizeof(FormationPlantEvent) == 24, "FormationPlantEvent: size");
_Static_assert(_Alignof(FormationPlantEvent) == 8, "FormationPlantEvent: alignment");
_Static_assert(offsetof(FormationPlantEvent, kind) == 0, "FormationPlantEvent.kind: offset");
_Static_assert(sizeof(((FormationPlantEvent *)0)->kind) == 4, "FormationPlantEvent.kind: size");
_Static_assert(offsetof(FormationPlantEvent, robot) == 4, "FormationPlantEvent.robot: offset");
_Static_assert(sizeof(((FormationPlantEvent *)0)->robot) == 4, "FormationPlantEvent.robot: size");
_Static_assert(offsetof(FormationPlantEvent, tick) == 8, "FormationPlantEvent.tick: offset");
_Static_assert(sizeof(((FormationPlantEvent *)0)->tick) == 8, "FormationPlantEvent.tick: size");
_Static_assert(offsetof(FormationPlantEvent, leader) == 16, "FormationPlantEvent.leader: offset");
_Static_assert(sizeof(((FormationPlantEvent *)0)->leader) == 4, "FormationPlantEvent.leader: size");
_Static_assert(offsetof(FormationPlantEvent, _pad) == 20, "FormationPlantEvent._pad: offset");
_Static_assert(sizeof(((FormationPlantEvent *)0)->_pad) == 4, "FormationPlantEvent._pad: size");

/* A tool (`orchestrator add-follower`, `orchestrator remove`) to the running orchestrator. iceoryx2
 * type name "formation::Request", 1136 bytes, alignment 8.
 */
#define FORMATION_REQUEST_TYPE_NAME "formation::Request"
typedef struct FormationRequest {
    /* Matches the reply to the request. */
    uint64_t nonce;
    /* A `RequestKind`. */
    uint32_t kind;
    /* REMOVE: the robot. */
    uint32_t robot;
    /* ADD_FOLLOWER: the leader. */
    uint32_t leader;
    /* ADD_FOLLOWER: 1 if `pose` is given. */
    uint32_t has_pose;
    /* ADD_FOLLOWER: desired separation, in m. */
    double separation_m;
    /* ADD_FOLLOWER: desired bearing, in **degrees**. */
    double bearing_deg;
    /* ADD_FOLLOWER: initial `x, y` (m) and `theta` (**degrees**). */
    double pose[3];
    /* REMOVE: 1 to hand the robot's followers to its leader. */
    uint32_t reassign;
    /* ADD_FOLLOWER: length of `command`, 0 for the built-in agent. */
    uint32_t command_len;
    /* ADD_FOLLOWER: a robot of the running group whose process is to host the joiner
     * (`--into-group`), `NO_ROBOT` for a process of its own.
     */
    uint32_t into_group;
    /* Explicit padding, 0. */
    uint32_t _pad;
    /* ADD_FOLLOWER: the joiner's own agent process, its program and arguments each ended by a NUL
     * byte, UTF-8.
     */
    uint8_t command[FORMATION_REQUEST_COMMAND];
    /* ADD_FOLLOWER: the host whose daemon runs the joiner's agent (robots on other hosts:
     * docs/hosts.md), UTF-8, NUL-padded; all zeros for the orchestrator's own host.
     */
    uint8_t host[FORMATION_REQUEST_HOST];
} FormationRequest;
_Static_assert(sizeof(FormationRequest) == 1136, "FormationRequest: size");
_Static_assert(_Alignof(FormationRequest) == 8, "FormationRequest: alignment");
_Static_assert(offsetof(FormationRequest, nonce) == 0, "FormationRequest.nonce: offset");
_Static_assert(sizeof(((FormationRequest *)0)->nonce) == 8, "FormationRequest.nonce: size");
_Static_assert(offsetof(FormationRequest, kind) == 8, "FormationRequest.kind: offset");
_Static_assert(sizeof(((FormationRequest *)0)->kind) == 4, "FormationRequest.kind: size");
_Static_assert(offsetof(FormationRequest, robot) == 12, "FormationRequest.robot: offset");
_Static_assert(sizeof(((FormationRequest *)0)->robot) == 4, "FormationRequest.robot: size");
_Static_assert(offsetof(FormationRequest, leader) == 16, "FormationRequest.leader: offset");
_Static_assert(sizeof(((FormationRequest *)0)->leader) == 4, "FormationRequest.leader: size");
_Static_assert(offsetof(FormationRequest, has_pose) == 20, "FormationRequest.has_pose: offset");
_Static_assert(sizeof(((FormationRequest *)0)->has_pose) == 4, "FormationRequest.has_pose: size");
_Static_assert(offsetof(FormationRequest, separation_m) == 24, "FormationRequest.separation_m: offset");
_Static_assert(sizeof(((FormationRequest *)0)->separation_m) == 8, "FormationRequest.separation_m: size");
_Static_assert(offsetof(FormationRequest, bearing_deg) == 32, "FormationRequest.bearing_deg: offset");
_Static_assert(sizeof(((FormationRequest *)0)->bearing_deg) == 8, "FormationRequest.bearing_deg: size");
_Static_assert(offsetof(FormationRequest, pose) == 40, "FormationRequest.pose: offset");
_Static_assert(sizeof(((FormationRequest *)0)->pose) == 24, "FormationRequest.pose: size");
_Static_assert(offsetof(FormationRequest, reassign) == 64, "FormationRequest.reassign: offset");
_Static_assert(sizeof(((FormationRequest *)0)->reassign) == 4, "FormationRequest.reassign: size");
_Static_assert(offsetof(FormationRequest, command_len) == 68, "FormationRequest.command_len: offset");
_Static_assert(sizeof(((FormationRequest *)0)->command_len) == 4, "FormationRequest.command_len: size");
_Static_assert(offsetof(FormationRequest, into_group) == 72, "FormationRequest.into_group: offset");
_Static_assert(sizeof(((FormationRequest *)0)->into_group) == 4, "FormationRequest.into_group: size");
_Static_assert(offsetof(FormationRequest, _pad) == 76, "FormationRequest._pad: offset");
_Static_assert(sizeof(((FormationRequest *)0)->_pad) == 4, "FormationRequest._pad: size");
_Static_assert(offsetof(FormationRequest, command) == 80, "FormationRequest.command: offset");
_Static_assert(sizeof(((FormationRequest *)0)->command) == 1024, "FormationRequest.command: size");
_Static_assert(offsetof(FormationRequest, host) == 1104, "FormationRequest.host: offset");
_Static_assert(sizeof(((FormationRequest *)0)->host) == 32, "FormationRequest.host: size");

/* The orchestrator's answer to a `Request`. iceoryx2 type name "formation::Reply", 272 bytes,
 * alignment 8.
 */
#define FORMATION_REPLY_TYPE_NAME "formation::Reply"
typedef struct FormationReply {
    /* The request's nonce. */
    uint64_t nonce;
    /* The tick at which it took effect. */
    uint64_t tick;
    /* A `ReplyStatus`. */
    uint32_t status;
    /* The robot concerned (the new id for ADD_FOLLOWER). */
    uint32_t robot;
    /* Length of `text`. */
    uint32_t text_len;
    /* Explicit padding, 0. */
    uint32_t _pad;
    /* A message for the user, UTF-8. */
    uint8_t text[FORMATION_REPLY_TEXT];
} FormationReply;
_Static_assert(sizeof(FormationReply) == 272, "FormationReply: size");
_Static_assert(_Alignof(FormationReply) == 8, "FormationReply: alignment");
_Static_assert(offsetof(FormationReply, nonce) == 0, "FormationReply.nonce: offset");
_Static_assert(sizeof(((FormationReply *)0)->nonce) == 8, "FormationReply.nonce: size");
_Static_assert(offsetof(FormationReply, tick) == 8, "FormationReply.tick: offset");
_Static_assert(sizeof(((FormationReply *)0)->tick) == 8, "FormationReply.tick: size");
_Static_assert(offsetof(FormationReply, status) == 16, "FormationReply.status: offset");
_Static_assert(sizeof(((FormationReply *)0)->status) == 4, "FormationReply.status: size");
_Static_assert(offsetof(FormationReply, robot) == 20, "FormationReply.robot: offset");
_Static_assert(sizeof(((FormationReply *)0)->robot) == 4, "FormationReply.robot: size");
_Static_assert(offsetof(FormationReply, text_len) == 24, "FormationReply.text_len: offset");
_Static_assert(sizeof(((FormationReply *)0)->text_len) == 4, "FormationReply.text_len: size");
_Static_assert(offsetof(FormationReply, _pad) == 28, "FormationReply._pad: offset");
_Static_assert(sizeof(((FormationReply *)0)->_pad) == 4, "FormationReply._pad: size");
_Static_assert(offsetof(FormationReply, text) == 32, "FormationReply.text: offset");
_Static_assert(sizeof(((FormationReply *)0)->text) == 240, "FormationReply.text: size");

/* Plant to orchestrator: where the run is. iceoryx2 type name "formation::PlantStatus", 40 bytes,
 * alignment 8.
 */
#define FORMATION_PLANT_STATUS_TYPE_NAME "formation::PlantStatus"
typedef struct FormationPlantStatus {
    /* The tick being worked on (measurements published, commands awaited or done). */
    uint64_t tick;
    /* A `Phase`. */
    uint32_t phase;
    /* For `Phase::TimedOut`, the first robot that did not answer. */
    uint32_t robot;
    /* Active robots. */
    uint32_t active_robots;
    /* For a numerical fault (`Phase::Failed` at tick `tick`, robot `robot`): the quantity's code
     * (`plant::Quantity::code`, 1 to 8); 0 for none.
     */
    uint32_t fault_quantity;
    /* The faulty value. */
    double fault_value;
    /* The bound it broke; NaN for a non-finite value. */
    double fault_bound;
} FormationPlantStatus;
_Static_assert(sizeof(FormationPlantStatus) == 40, "FormationPlantStatus: size");
_Static_assert(_Alignof(FormationPlantStatus) == 8, "FormationPlantStatus: alignment");
_Static_assert(offsetof(FormationPlantStatus, tick) == 0, "FormationPlantStatus.tick: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->tick) == 8, "FormationPlantStatus.tick: size");
_Static_assert(offsetof(FormationPlantStatus, phase) == 8, "FormationPlantStatus.phase: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->phase) == 4, "FormationPlantStatus.phase: size");
_Static_assert(offsetof(FormationPlantStatus, robot) == 12, "FormationPlantStatus.robot: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->robot) == 4, "FormationPlantStatus.robot: size");
_Static_assert(offsetof(FormationPlantStatus, active_robots) == 16, "FormationPlantStatus.active_robots: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->active_robots) == 4, "FormationPlantStatus.active_robots: size");
_Static_assert(offsetof(FormationPlantStatus, fault_quantity) == 20, "FormationPlantStatus.fault_quantity: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->fault_quantity) == 4, "FormationPlantStatus.fault_quantity: size");
_Static_assert(offsetof(FormationPlantStatus, fault_value) == 24, "FormationPlantStatus.fault_value: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->fault_value) == 8, "FormationPlantStatus.fault_value: size");
_Static_assert(offsetof(FormationPlantStatus, fault_bound) == 32, "FormationPlantStatus.fault_bound: offset");
_Static_assert(sizeof(((FormationPlantStatus *)0)->fault_bound) == 8, "FormationPlantStatus.fault_bound: size");

/* Orchestrator to a group's agent process (`add-follower --into-group`): host robot `robot`, a
 * joiner, in this process beside the robots it runs. The process builds its controller from the
 * scenario and this slot (as a joiner's own process does from `--leader --separation
 * --bearing-deg`), opens its share and its leader's at the next tick boundary of its own and says
 * hello for it; the plant admits it as it admits any joiner, on a hello of process `pid`. iceoryx2
 * type name "formation::GroupJoin", 32 bytes, alignment 8.
 */
#define FORMATION_GROUP_JOIN_TYPE_NAME "formation::GroupJoin"
typedef struct FormationGroupJoin {
    /* The group's process id: every other process ignores the message. */
    uint32_t pid;
    /* The joiner's robot id. */
    uint32_t robot;
    /* The joiner's leader. */
    uint32_t leader;
    /* Explicit padding, 0. */
    uint32_t _pad;
    /* Desired separation `l_d`, in m. */
    double separation_m;
    /* Desired bearing `psi_d`, in **degrees** (as `--bearing-deg`). */
    double bearing_deg;
} FormationGroupJoin;
_Static_assert(sizeof(FormationGroupJoin) == 32, "FormationGroupJoin: size");
_Static_assert(_Alignof(FormationGroupJoin) == 8, "FormationGroupJoin: alignment");
_Static_assert(offsetof(FormationGroupJoin, pid) == 0, "FormationGroupJoin.pid: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->pid) == 4, "FormationGroupJoin.pid: size");
_Static_assert(offsetof(FormationGroupJoin, robot) == 4, "FormationGroupJoin.robot: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->robot) == 4, "FormationGroupJoin.robot: size");
_Static_assert(offsetof(FormationGroupJoin, leader) == 8, "FormationGroupJoin.leader: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->leader) == 4, "FormationGroupJoin.leader: size");
_Static_assert(offsetof(FormationGroupJoin, _pad) == 12, "FormationGroupJoin._pad: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->_pad) == 4, "FormationGroupJoin._pad: size");
_Static_assert(offsetof(FormationGroupJoin, separation_m) == 16, "FormationGroupJoin.separation_m: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->separation_m) == 8, "FormationGroupJoin.separation_m: size");
_Static_assert(offsetof(FormationGroupJoin, bearing_deg) == 24, "FormationGroupJoin.bearing_deg: offset");
_Static_assert(sizeof(((FormationGroupJoin *)0)->bearing_deg) == 8, "FormationGroupJoin.bearing_deg: size");

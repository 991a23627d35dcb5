"""The command line every Python agent takes, the same as the Rust `agent`'s:

    --sim NAME --scenario OUT/scenario.toml --robot ID [--robot ID ...] --wait block|spin|spin-nap:US
    [--leader ID --separation M --bearing-deg DEG]   (a robot that joins a running simulation)

(`--robot` once per robot of a group: a scenario's `[[groups]]`), and `main`, which parses it,
loads the scenario, builds the user's controller for each robot and runs them on the bus;
`main_group` builds one vectorised controller (`group.GroupController`) for all of them. Both exit
with the agent's exit codes (`bus.AgentExit`): 0 the run ended normally, 1 failed (bus error,
plant gone, controller error), 2 bad input, 3 refused (another process answers for the robot).
"""

import argparse
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from . import bus
from .controller import Controller
from .runtime import AgentFailed, Refused, run_group
from .scenario import RobotSpec, Scenario, ScenarioError, load
from .wait import WaitMode


@dataclass(frozen=True)
class AgentContext:
    """What a controller factory gets: the robot (from the scenario, or from the join flags),
    the scenario, and the parsed flags."""

    robot: RobotSpec
    scenario: Scenario
    args: argparse.Namespace


ControllerFactory = Callable[[AgentContext], Controller]
"""Builds a robot's controller at its first tick."""


@dataclass(frozen=True)
class GroupContext:
    """What a group controller factory gets: the group's robots (in the order of the `--robot`
    flags), the scenario, and the parsed flags."""

    robots: tuple[RobotSpec, ...]
    scenario: Scenario
    args: argparse.Namespace


GroupControllerFactory = Callable[[GroupContext], Any]
"""Builds the `group.GroupController` of a group's robots."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # exit code 2, as the Rust agent's clap does
        self.print_usage(sys.stderr)
        self.exit(int(bus.AgentExit.BAD_INPUT), f"{self.prog}: error: {message}\n")


def _sim_name(text: str) -> str:
    ok = 1 <= len(text) <= 64 and all(c.isascii() and (c.isalnum() or c in "-_.") for c in text)
    if not ok:
        raise argparse.ArgumentTypeError(
            f"`{text}` is not a simulation name: use 1 to 64 letters, digits, `-`, `_` or `.`"
        )
    return text


def _wait(text: str) -> WaitMode:
    try:
        return WaitMode.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"`{text}` is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"`{text}` is not a finite number")
    return v


def parser(prog: str, description: str) -> argparse.ArgumentParser:
    """The agent command line; its flags are the protocol's (`bus.*_FLAG`, generated from the
    Rust `bus_types::orchestrator_to_agent`), which the orchestrator and the hosts write."""
    p = _Parser(prog=prog, description=description)
    p.add_argument(
        bus.SIM_FLAG,
        default="formation",
        type=_sim_name,
        metavar="NAME",
        help="simulation name: the bus namespace shared with the orchestrator and the plant",
    )
    p.add_argument(
        bus.SCENARIO_FLAG,
        required=True,
        metavar="FILE",
        help="the resolved scenario (OUT/scenario.toml of the orchestrator)",
    )
    p.add_argument(
        bus.ROBOT_FLAG,
        required=True,
        type=int,
        action="append",
        dest="robots",
        metavar="ID",
        help="a robot this agent runs (once per robot of a group)",
    )
    p.add_argument(
        bus.WAIT_FLAG,
        default=WaitMode("block"),
        type=_wait,
        metavar="MODE",
        help="how to wait for samples: block, spin or spin-nap:US (as every process of the run)",
    )
    p.add_argument(
        bus.LEADER_FLAG, type=int, metavar="ID", help="for a robot that joins: its leader's id"
    )
    p.add_argument(
        bus.SEPARATION_FLAG,
        type=_finite,
        metavar="M",
        help="for a joining robot: desired separation l_d, in m",
    )
    p.add_argument(
        bus.BEARING_DEG_FLAG,
        type=_finite,
        metavar="DEG",
        help="for a joining robot: desired bearing psi_d in the leader's frame, in degrees",
    )
    return p


def _robot_spec(args: argparse.Namespace, robot: int, scenario: Scenario) -> RobotSpec:
    """Robot `robot` to run, or a bad-input message (`ValueError`)."""
    spec = scenario.robot(robot)
    joining = args.leader is not None
    if joining and len(args.robots) > 1:
        raise ValueError("--leader is for one robot that joins, not a group")
    if joining and (args.separation is None or args.bearing_deg is None):
        raise ValueError("--leader needs --separation and --bearing-deg")
    if not joining and (args.separation is not None or args.bearing_deg is not None):
        raise ValueError("--separation and --bearing-deg need --leader")
    if spec is not None and joining:
        raise ValueError(
            f"robot {robot} is in the scenario; --leader is only for a robot that joins"
        )
    if spec is not None:
        return spec
    if joining:
        return RobotSpec(
            id=robot,
            leader=args.leader,
            separation=args.separation,
            bearing_deg=args.bearing_deg,
        )
    ids = ", ".join(str(r.id) for r in scenario.robots)
    raise ValueError(
        f"{args.scenario} has no robot {robot} (robots: {ids}); a joining robot needs "
        "--leader, --separation and --bearing-deg"
    )


def _who(robots: Sequence[int]) -> str:
    """ "robot 3", or "robots 3, 4, 5": who the process answers for, in messages."""
    if len(robots) == 1:
        return f"robot {robots[0]}"
    return "robots " + ", ".join(str(r) for r in robots)


def _start(
    argv: Optional[Sequence[str]], prog: str, description: str
) -> tuple[argparse.Namespace, Optional[Scenario], list[RobotSpec], int]:
    """Parses the flags and loads the robots: `(args, scenario, specs, 0)`, or an exit code."""
    args = parser(prog, description).parse_args(argv)
    args.robot = args.robots[0]  # the robot of a one-robot agent, as before groups
    who = _who(args.robots)
    if len(set(args.robots)) != len(args.robots):
        print(f"{who}: error: a robot is named twice", file=sys.stderr)
        return args, None, [], int(bus.AgentExit.BAD_INPUT)
    try:
        scenario = load(args.scenario)
        specs = []
        for r in args.robots:
            try:
                specs.append(_robot_spec(args, r, scenario))
            except ValueError as e:
                raise ValueError(f"robot {r}: {e}" if len(args.robots) > 1 else str(e)) from None
    except (ScenarioError, ValueError) as e:
        print(f"{who}: error: {e}", file=sys.stderr)
        return args, None, [], int(bus.AgentExit.BAD_INPUT)
    return args, scenario, specs, 0


def _run(
    args: argparse.Namespace, scenario: Scenario, specs: list[RobotSpec], controllers: Any
) -> int:
    who = _who(args.robots)
    try:
        run_group(
            args.sim, [(s.id, s.leader) for s in specs], controllers, args.wait, scenario.link
        )
    except Refused as e:
        print(f"{who}: error: {e}", file=sys.stderr)
        return int(bus.AgentExit.REFUSED)
    except AgentFailed as e:
        print(f"{who}: error: {e}", file=sys.stderr)
        return int(bus.AgentExit.FAILED)
    except Exception as e:  # an iceoryx2 call that failed mid-run
        print(f"{who}: error: on the bus: {type(e).__name__}: {e}", file=sys.stderr)
        return int(bus.AgentExit.FAILED)
    return int(bus.AgentExit.OK)


def main(
    factory: ControllerFactory,
    argv: Optional[Sequence[str]] = None,
    prog: str = "formation-agent",
    description: str = "One robot's controller in the formation co-simulation, in Python.",
) -> int:
    """Runs one agent: parses `argv` (default: `sys.argv[1:]`), loads the scenario, builds the
    controller of each of its robots with `factory` (one, or a group's: `--robot` repeated) and
    runs them until the run ends for them. Returns the exit code (`bus.AgentExit`); use as
    `sys.exit(main(factory))`."""
    args, scenario, specs, code = _start(argv, prog, description)
    if scenario is None:
        return code
    controllers = []
    for spec in specs:
        try:
            controllers.append(factory(AgentContext(robot=spec, scenario=scenario, args=args)))
        except (ScenarioError, ValueError) as e:
            print(f"robot {spec.id}: error: {e}", file=sys.stderr)
            return int(bus.AgentExit.BAD_INPUT)
    return _run(args, scenario, specs, controllers)


def main_group(
    factory: GroupControllerFactory,
    argv: Optional[Sequence[str]] = None,
    prog: str = "formation-group-agent",
    description: str = "The controller of a group of robots in the formation co-simulation, "
    "in Python.",
) -> int:
    """`main` for a vectorised controller: builds one `group.GroupController` for every robot
    of the process with `factory` and runs it. Returns the exit code (`bus.AgentExit`)."""
    args, scenario, specs, code = _start(argv, prog, description)
    if scenario is None:
        return code
    try:
        controller = factory(GroupContext(robots=tuple(specs), scenario=scenario, args=args))
    except (ScenarioError, ValueError) as e:
        print(f"{_who(args.robots)}: error: {e}", file=sys.stderr)
        return int(bus.AgentExit.BAD_INPUT)
    return _run(args, scenario, specs, controller)

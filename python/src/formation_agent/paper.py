"""The paper's laws as a Python agent: `python -m formation_agent.paper` (or the console script
`formation-paper-agent`) with the agent command line, the leader law for a robot without a
leader and the follower law for the others, built from the scenario's gains and parameters as
the Rust registry (`scenario::laws::build_controller`) builds them.

It runs the Python port (follower.py, leader.py, adaptation.py, rbf.py), never Rust code.
"""

import sys

from .actuator import ActuatorModel
from .adaptation import AdaptiveVoltage
from .cli import AgentContext, main
from .controller import Controller
from .follower import FollowerLaw
from .leader import LeaderLaw
from .rbf import RbfLayer
from .scenario import LAWS, RobotSpec, Scenario, ScenarioError


def build_controller(scenario: Scenario, robot: RobotSpec) -> Controller:
    """The paper's controller of `robot` at its first tick (`robot` need not be one of the
    scenario's: a follower joining a running simulation)."""
    if robot.controller not in LAWS:
        raise ScenarioError(
            f"robot {robot.id}: this agent runs the paper's laws ({', '.join(LAWS)}), "
            f"not `{robot.controller}`"
        )
    model = ActuatorModel(scenario.body)
    layer = RbfLayer(scenario.rbf)
    h = scenario.step
    use_nn = scenario.neural_network and robot.controller != "paper-no-nn"

    def voltage(rates):
        return AdaptiveVoltage(layer, rates, model, h, use_nn, scenario.voltage_limit)

    if robot.leader is None:
        g = scenario.leader_gains
        return LeaderLaw(g, scenario.reference, h, voltage(g.rates()))
    g = scenario.follower_gains
    return FollowerLaw(
        g, robot.separation, robot.bearing, scenario.body.front_offset, h, voltage(g.rates())
    )


def factory(ctx: AgentContext) -> Controller:
    """`build_controller` for the agent's robot."""
    return build_controller(ctx.scenario, ctx.robot)


def entry() -> None:
    """The console script."""
    sys.exit(
        main(
            factory,
            prog="python -m formation_agent.paper",
            description="The paper's leader and follower laws (docs/model.md §3-5), ported to "
            "Python, "
            "as one robot's agent in the formation co-simulation.",
        )
    )


if __name__ == "__main__":
    entry()

"""Python agents for the formation co-simulation: write a `Controller`, run it as one robot of a
run in lockstep with the Rust plant and agents over iceoryx2.

    from formation_agent import Controller, Output, main

    class Stop(Controller):
        def step(self, obs):
            return Output(u_r=0.0, u_l=0.0)

    if __name__ == "__main__":
        raise SystemExit(main(lambda ctx: Stop()))

`python -m formation_agent.paper` runs the paper's laws, ported to Python;
`python -m formation_agent.paper_group` runs them for a group of robots in one process, the
followers' vectorised with numpy (`group` has the numpy views and `GroupController`). `bus` holds
the messages (generated from the Rust crate bus-types), `runtime` the protocol of
docs/protocol.md.
"""

from .cli import AgentContext, ControllerFactory, GroupContext, main, main_group
from .controller import Controller, ControllerError, LeaderObservation, Observation, Output, Own
from .scenario import RobotSpec, Scenario, ScenarioError

__all__ = [
    "AgentContext",
    "Controller",
    "ControllerError",
    "ControllerFactory",
    "GroupContext",
    "LeaderObservation",
    "Observation",
    "Output",
    "Own",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "main",
    "main_group",
]

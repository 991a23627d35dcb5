"""Python agents for the formation co-simulation: write a `Controller`, run it as one robot of a
run in lockstep with the Rust plant and agents over iceoryx2.

    from formation_agent import Controller, Output, main

    class Stop(Controller):
        def step(self, obs):
            return Output(u_r=0.0, u_l=0.0)

    if __name__ == "__main__":
        raise SystemExit(main(lambda ctx: Stop()))

`python -m formation_agent.paper` runs the paper's laws, ported to Python. `bus` holds the
messages (generated from the Rust crate bus-types), `runtime` the protocol of docs/protocol.md.
"""

from .cli import AgentContext, ControllerFactory, main
from .controller import Controller, ControllerError, LeaderObservation, Observation, Output, Own
from .scenario import RobotSpec, Scenario, ScenarioError

__all__ = [
    "AgentContext",
    "Controller",
    "ControllerError",
    "ControllerFactory",
    "LeaderObservation",
    "Observation",
    "Output",
    "Own",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "main",
]

"""A Python agent whose controller runs the paper's law, then raises at tick
`FORMATION_RAISE_AT` (default 57): the tests check how the failure is reported."""

import os

from formation_agent import AgentContext, Controller, main
from formation_agent.paper import build_controller


class Raising(Controller):
    """The paper's law until tick `at`, where it raises."""

    def __init__(self, ctx: AgentContext) -> None:
        self.law = build_controller(ctx.scenario, ctx.robot)
        self.at = int(os.environ.get("FORMATION_RAISE_AT", "57"))

    def step(self, obs):
        if obs.tick == self.at:
            raise RuntimeError(f"deliberate failure of robot {obs.robot}")
        return self.law.step(obs)


if __name__ == "__main__":
    raise SystemExit(main(Raising))

"""A Python agent that runs the paper's law, then fails at tick `FORMATION_FAIL_AT` (default
57) in the way `FORMATION_FAIL` says: `raise` (an exception in `step`), `bad-output` (`step`
returns `u_r = "x"`), `hang` (`step` never returns) or `exit` (the process exits with code 3):
the tests check how each is reported."""

import os
import sys
import time

from formation_agent import AgentContext, Controller, Output, main
from formation_agent.paper import build_controller


class Failing(Controller):
    """The paper's law until tick `at`, where it fails."""

    def __init__(self, ctx: AgentContext) -> None:
        self.law = build_controller(ctx.scenario, ctx.robot)
        self.at = int(os.environ.get("FORMATION_FAIL_AT", "57"))
        self.how = os.environ.get("FORMATION_FAIL", "raise")

    def step(self, obs):
        if obs.tick == self.at:
            if self.how == "hang":
                while True:
                    time.sleep(1.0)
            if self.how == "exit":
                os._exit(3)
            if self.how == "bad-output":
                return Output(u_r="x", u_l=0.0)  # type: ignore[arg-type]
            raise RuntimeError(f"deliberate failure of robot {obs.robot}")
        return self.law.step(obs)


if __name__ == "__main__":
    raise SystemExit(main(Failing))

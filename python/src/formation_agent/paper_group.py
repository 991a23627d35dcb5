"""The paper's laws for a group of robots in one Python process, the followers' vectorised with
numpy: `python -m formation_agent.paper_group` with the agent command line, `--robot ID` once
per robot (a scenario's `[[groups]]` with `agent = { command = ["python3", "-m",
"formation_agent.paper_group"] }`).

The group's followers run `follower_group.FollowerGroupLaw`, one numpy row each, over the frame
sample's memory (`GroupFrame.own`); a robot without a leader runs the per-robot `LeaderLaw` of
`paper`. Gains and parameters are the scenario's, as `paper.build_controller` takes them.
"""

import sys
from typing import Optional, Sequence

import numpy as np

from .actuator import ActuatorModel
from .cli import GroupContext, main_group
from .controller import LeaderObservation, Observation, Own
from .follower_group import AdaptiveVoltageGroup, FollowerGroupLaw
from .group import GroupController, GroupFrame, GroupOutput
from .link import ReferenceSample
from .paper import build_controller
from .rbf import RbfLayer
from .scenario import LAWS, RobotSpec, Scenario, ScenarioError


class PaperGroup(GroupController):
    """The paper's controllers of a group's robots: the followers (a leader at the start) in one
    `FollowerGroupLaw`, each leader by itself."""

    law = "paper-group"

    def __init__(self, scenario: Scenario, robots: Sequence[RobotSpec]) -> None:
        for r in robots:
            if r.controller not in LAWS:
                raise ScenarioError(
                    f"robot {r.id}: this agent runs the paper's laws ({', '.join(LAWS)}), "
                    f"not `{r.controller}`"
                )
        self.n = len(robots)
        self.followers = np.array([r.leader is not None for r in robots], dtype=bool)
        self.leaders = {
            i: build_controller(scenario, r) for i, r in enumerate(robots) if r.leader is None
        }
        rows = [r for r in robots if r.leader is not None]
        self.rows = np.flatnonzero(self.followers)
        """Each follower's place in the group."""
        no_nn = {r.controller == "paper-no-nn" for r in rows}
        if no_nn == {True, False}:
            raise ScenarioError(
                "this agent runs one follower law for its group: `paper` and `paper-no-nn` "
                "followers need two groups"
            )
        g = scenario.follower_gains
        h = scenario.step
        voltage = AdaptiveVoltageGroup(
            len(rows),
            RbfLayer(scenario.rbf),
            g.rates(),
            ActuatorModel(scenario.body),
            h,
            scenario.neural_network and True not in no_nn,
            scenario.voltage_limit,
        )
        self.law_of_followers = FollowerGroupLaw(
            g,
            np.array([r.separation for r in rows], dtype=np.float64),
            np.array([r.bearing for r in rows], dtype=np.float64),
            scenario.body.front_offset,
            h,
            voltage,
        )

    def reference_samples(self, tick: int) -> Optional[list[Optional[ReferenceSample]]]:
        """A leader's own reference sample of `tick`; the followers relay."""
        out: list[Optional[ReferenceSample]] = [None] * self.n
        for i, c in self.leaders.items():
            out[i] = c.reference_sample(tick)
        return out

    def step(self, frame: GroupFrame) -> GroupOutput:
        n = self.n
        u = np.zeros((n, 2))
        e = np.zeros((n, 3))
        vc = np.zeros((n, 2))
        w1, w2, rho = np.zeros(n), np.zeros(n), np.zeros(n)
        own = frame.own
        f = self.rows
        if len(f):
            missing = frame.active[f] & ~frame.has_leader[f]
            if missing.any():
                robot = int(frame.robots[f][missing][0])
                raise ValueError(
                    f"robot {robot}: the follower law needs its leader's observation at tick "
                    f"{frame.tick}, and none was given"
                )
            with np.errstate(all="ignore"):  # inactive rows hold no numbers
                out = self.law_of_followers.step(
                    frame.active[f],
                    own["theta_rad"][f],
                    own["v_mps"][f],
                    own["w_radps"][f],
                    own["separation_m"][f],
                    own["bearing_rad"][f],
                    frame.leader_v[f],
                    frame.leader_w[f],
                    frame.leader_theta[f],
                )
            u[f], e[f], vc[f] = out.u, out.e, out.vc
            w1[f], w2[f], rho[f] = out.w1_norm, out.w2_norm, out.rho_hat
        for i, c in self.leaders.items():
            if not frame.active[i]:
                continue
            r = own[i]
            obs = Observation(
                tick=frame.tick,
                t=frame.t,
                robot=int(frame.robots[i]),
                own=Own(
                    float(r["x_m"]),
                    float(r["y_m"]),
                    float(r["theta_rad"]),
                    float(r["v_mps"]),
                    float(r["w_radps"]),
                ),
                leader=None
                if not frame.has_leader[i]
                else LeaderObservation(
                    separation=float(r["separation_m"]),
                    bearing=float(r["bearing_rad"]),
                    v=float(frame.leader_v[i]),
                    w=float(frame.leader_w[i]),
                    theta=float(frame.leader_theta[i]),
                    leader=int(frame.leader[i]),
                ),
            )
            o = c.step(obs)
            u[i] = (o.u_r, o.u_l)
            e[i], vc[i] = o.e, o.vc
            w1[i], w2[i], rho[i] = o.w1_norm, o.w2_norm, o.rho_hat
        return GroupOutput(u=u, e=e, vc=vc, w1_norm=w1, w2_norm=w2, rho_hat=rho)


def factory(ctx: GroupContext) -> PaperGroup:
    """The group's `PaperGroup`."""
    return PaperGroup(ctx.scenario, ctx.robots)


def entry() -> None:
    """The console script."""
    sys.exit(
        main_group(
            factory,
            prog="python -m formation_agent.paper_group",
            description="The paper's leader and follower laws (docs/model.md §3-5), ported to "
            "Python, the followers' vectorised with numpy, as the agent of a group of robots in "
            "the formation co-simulation.",
        )
    )


if __name__ == "__main__":
    entry()

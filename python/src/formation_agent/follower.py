"""The paper's follower law, eqs. (4)-(18) (docs/model.md §4): separation-bearing control to a
leader, as `agents::follower::FollowerLaw`, operation for operation."""

import math
from dataclasses import dataclass
from typing import Optional

from .adaptation import AdaptationRates, AdaptiveVoltage
from .angle import wrap
from .controller import Controller, ControllerError, Observation, Output


@dataclass(frozen=True)
class FollowerGains:
    """Gains of the follower law (scenario `[follower_gains]`); the defaults are the paper's."""

    k1: float = 5.0
    """On `e1` in `v_c`."""
    k2: float = 5.0
    """On `e2` in `theta_jr'` and in `varpi`."""
    k3: float = 15.0
    """On `e3` in `w_c` and in `varpi`."""
    eta1: float = 0.01
    """Adaptation rate of `W1_hat`."""
    eta2: float = 0.01
    """Adaptation rate of `W2_hat`."""
    eta3: float = 0.01
    """Adaptation rate of `rho_hat`."""

    def rates(self) -> AdaptationRates:
        """The adaptation rates."""
        return AdaptationRates(self.eta1, self.eta2, self.eta3)


class FollowerLaw(Controller):
    """The paper's follower controller for robot `j` keeping separation `separation_d` (m) and
    bearing `bearing_d` (rad) to its leader; `d` is the front-point offset, `h` the step."""

    law = "paper-follower"

    def __init__(
        self,
        gains: FollowerGains,
        separation_d: float,
        bearing_d: float,
        d: float,
        h: float,
        voltage: AdaptiveVoltage,
    ) -> None:
        self.gains = gains
        self.separation_d = separation_d
        self.bearing_d = bearing_d
        self.d = d
        self.h = h
        self.voltage = voltage
        self.theta_jr: Optional[float] = None
        """`theta_jr` of eq. (5); None until the first tick, which sets it to the robot's heading
        (docs/model.md §4 [choice])."""

    def step(self, obs: Observation) -> Output:
        leader = obs.leader
        if leader is None:
            raise ControllerError(
                f"the follower law needs its leader's observation at tick {obs.tick}, "
                "and none was given"
            )
        own = obs.own
        if self.theta_jr is None:
            self.theta_jr = own.theta
        theta_jr = self.theta_jr
        g = self.gains
        l_d, psi_d, d = self.separation_d, self.bearing_d, self.d
        l_ij, psi = leader.separation, leader.bearing

        # Eqs. (4), (5) and (8).
        theta_ij = leader.theta - own.theta
        gamma_d = psi_d + theta_ij
        e1 = l_d * math.cos(gamma_d) - l_ij * math.cos(psi + theta_ij)
        e2 = l_d * math.sin(gamma_d) - l_ij * math.sin(psi + theta_ij)
        e3 = wrap(theta_jr - own.theta)
        # Eq. (5), with theta_ijr wrapped; the paper's mu_j uses the leader's v_i (a typo: see
        # docs/model.md, Deviations).
        theta_jr_dot = (
            leader.w * l_d * math.cos(gamma_d)
            + leader.v * math.sin(wrap(leader.theta - theta_jr))
            + g.k2 * e2
        ) / d
        vc = (
            leader.v * math.cos(theta_ij) + g.k1 * e1 - leader.w * l_d * math.sin(gamma_d),
            theta_jr_dot + g.k3 * e3 / d,
        )

        ec = (vc[0] - own.v, vc[1] - own.w)
        varpi = (g.k2 * e1, d * (g.k2 * e2 + g.k3 * e3))
        u, nn = self.voltage.voltages(vc, ec, varpi)

        # Step 3: theta_jr(k+1) = theta_jr(k) + h theta_jr'(k).
        self.theta_jr = theta_jr + self.h * theta_jr_dot

        return Output(
            u_r=u[0],
            u_l=u[1],
            e=(e1, e2, e3),
            vc=vc,
            w1_norm=nn.w1_norm,
            w2_norm=nn.w2_norm,
            rho_hat=nn.rho_hat,
        )

    def save(self) -> list[float]:
        """`has_theta_jr, theta_jr`, then the adaptive state, as the Rust law saves it."""
        has = self.theta_jr is not None
        return [1.0 if has else 0.0, self.theta_jr if has else 0.0, *self.voltage.save()]

    def restore(self, state: list[float]) -> None:
        """Restores what `save` wrote."""
        self.theta_jr = state[1] if state[0] != 0.0 else None
        self.voltage.restore(list(state[2:]))

"""The paper's leader law, eqs. (28)-(33) (docs/model.md §3): tracking of the virtual reference
robot, as `agents::leader::LeaderLaw`, operation for operation."""

import math
from dataclasses import dataclass

from .adaptation import AdaptationRates, AdaptiveVoltage
from .angle import wrap
from .controller import Controller, Observation, Output
from .link import ReferenceSample
from .reference import ReferencePose, ReferenceSpec


@dataclass(frozen=True)
class LeaderGains:
    """Gains of the leader law (scenario `[leader_gains]`); the defaults are the paper's."""

    k1: float = 12.0
    """On `e1` in `v_c`."""
    k2: float = 11.0
    """On `v_r e2` in `w_c` and in `varpi`."""
    k3: float = 6.65
    """On `v_r sin(e3)` in `w_c`."""
    eta1: float = 0.01
    """Adaptation rate of `W1_hat`."""
    eta2: float = 0.01
    """Adaptation rate of `W2_hat`."""
    eta3: float = 0.01
    """Adaptation rate of `rho_hat`."""

    def rates(self) -> AdaptationRates:
        """The adaptation rates."""
        return AdaptationRates(self.eta1, self.eta2, self.eta3)


def errors(q_r: ReferencePose, x: float, y: float, theta: float) -> tuple[float, float, float]:
    """`e = Rot(theta)^T (q_r - q)` with `e3 = wrap(theta_r - theta)`, eq. (28)."""
    s, c = math.sin(theta), math.cos(theta)
    dx, dy = q_r.x - x, q_r.y - y
    return (c * dx + s * dy, -s * dx + c * dy, wrap(q_r.theta - theta))


class LeaderLaw(Controller):
    """The paper's leader controller: owns the virtual reference robot, starting at its start
    pose at tick 0."""

    law = "paper-leader"

    def __init__(
        self, gains: LeaderGains, reference: ReferenceSpec, h: float, voltage: AdaptiveVoltage
    ) -> None:
        self.gains = gains
        self.reference = reference
        self.h = h
        self.voltage = voltage
        self.q_r = reference.start()
        """Reference pose at the next tick to be stepped."""

    def step(self, obs: Observation) -> Output:
        g = self.gains
        own = obs.own
        v_r, w_r = self.reference.velocity(obs.t)
        e = errors(self.q_r, own.x, own.y, own.theta)
        # V_c, eq. (28).
        vc = (
            v_r * math.cos(e[2]) + g.k1 * e[0],
            w_r + g.k2 * v_r * e[1] + g.k3 * v_r * math.sin(e[2]),
        )
        ec = (vc[0] - own.v, vc[1] - own.w)
        varpi = (e[0], math.sin(e[2]) / g.k2)
        u, nn = self.voltage.voltages(vc, ec, varpi)

        # Step 3: the reference moves on to t_{k+1}.
        t_next = float(obs.tick + 1) * self.h
        self.q_r = self.reference.advance(self.q_r, obs.t, t_next, self.h)

        return Output(
            u_r=u[0],
            u_l=u[1],
            e=e,
            vc=vc,
            w1_norm=nn.w1_norm,
            w2_norm=nn.w2_norm,
            rho_hat=nn.rho_hat,
        )

    def reference_sample(self, tick: int) -> ReferenceSample:
        """`q_r(t_k)` and `v_r(t_k), w_r(t_k)`: the reference sample this leader shares at tick
        `tick` before it steps (issue 16), as the Rust law does."""
        v, w = self.reference.velocity(float(tick) * self.h)
        return ReferenceSample(tick, self.q_r.x, self.q_r.y, self.q_r.theta, v, w)

    def save(self) -> list[float]:
        """`x_r, y_r, theta_r`, then the adaptive state, as the Rust law saves it."""
        return [self.q_r.x, self.q_r.y, self.q_r.theta, *self.voltage.save()]

    def restore(self, state: list[float]) -> None:
        """Restores what `save` wrote."""
        self.q_r = ReferencePose(state[0], state[1], state[2])
        self.voltage.restore(list(state[3:]))

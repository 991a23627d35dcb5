"""`slot_tracker.py`: a follower law of one's own in Python, as one robot's agent process.

The law of the Rust example agents/examples/slot-tracker, in Python: the follower steers its
front point `p_j = c_j + d e(theta_j)` to its slot `p* = c_i + l_d e(theta_i + psi_d)` with a
kinematic law, feeding forward the slot's own velocity, and turns the velocity command into
voltages with the paper's actuator inversion without the adaptive terms:

    p* - p_j = l_d e(theta_i + psi_d) - l_ij e(theta_i + psi_ij)   (from the sensed l, psi)
    p*'      = v_i e(theta_i) + l_d w_i e_perp(theta_i + psi_d)    (from the leader's share)
    p_j'     = p*' + k (p* - p_j)                                  (wanted front-point velocity)
    V_c      = [e(theta_j) . p_j';  e_perp(theta_j) . p_j' / d]    (front-point kinematics)
    u        = alpha1 X V_c + alpha2 B^-1 k_v (V_c - V_j)

Parameters, from the scenario's `controller = { law = "slot-tracker", k = 4.0, k_v = 20.0 }`:
`k` in 1/s, `k_v` in N s/m; a key the law does not know is refused naming the robot and the key.
"""

import math
from dataclasses import dataclass

from formation_agent import Controller, ControllerError, Output, main
from formation_agent.actuator import ActuatorModel, mat_vec
from formation_agent.angle import wrap


@dataclass(frozen=True)
class Gains:
    """The law's parameters, checked against the scenario's `controller` table."""

    k: float = 4.0
    k_v: float = 20.0


def unit(a: float) -> tuple[float, float]:
    return (math.cos(a), math.sin(a))


def perp(a: float) -> tuple[float, float]:
    return (-math.sin(a), math.cos(a))


def dot(a: tuple[float, float], b: tuple[float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1]


class SlotTracker(Controller):
    law = "slot-tracker"

    def __init__(self, ctx):
        robot = ctx.robot
        if robot.leader is None:
            raise ControllerError("slot-tracker is a follower law: the robot has no leader")
        gains = robot.params_as(Gains)
        if not (gains.k > 0 and math.isfinite(gains.k) and gains.k_v >= 0):
            raise ControllerError(f"slot-tracker: k must be > 0 and k_v >= 0 (got {gains.k}, {gains.k_v})")
        self.k, self.k_v = gains.k, gains.k_v
        self.separation, self.bearing = robot.separation, robot.bearing
        self.d = ctx.scenario.body.front_offset
        self.model = ActuatorModel(ctx.scenario.body)

    def step(self, obs):
        leader, own = obs.leader, obs.own
        if leader is None:
            raise ControllerError(f"tick {obs.tick}: no leader")
        ti, tj = leader.theta, own.theta
        slot, sensed = unit(ti + self.bearing), unit(ti + leader.bearing)
        error = (
            self.separation * slot[0] - leader.separation * sensed[0],
            self.separation * slot[1] - leader.separation * sensed[1],
        )
        along, across = unit(ti), perp(ti + self.bearing)
        wanted = (
            leader.v * along[0] + self.separation * leader.w * across[0] + self.k * error[0],
            leader.v * along[1] + self.separation * leader.w * across[1] + self.k * error[1],
        )
        vc = (dot(unit(tj), wanted), dot(perp(tj), wanted) / self.d)
        m = self.model
        feed = mat_vec(m.x, vc)
        loop = mat_vec(m.b_inv, (self.k_v * (vc[0] - own.v), self.k_v * (vc[1] - own.w)))
        u = (m.alpha1 * feed[0] + m.alpha2 * loop[0], m.alpha1 * feed[1] + m.alpha2 * loop[1])
        heading = wrap(ti - tj)
        return Output(
            u_r=u[0],
            u_l=u[1],
            e=(dot(unit(tj), error), dot(perp(tj), error), heading),
            vc=vc,
        )


if __name__ == "__main__":
    raise SystemExit(main(SlotTracker))

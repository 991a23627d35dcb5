"""The paper's follower law, eqs. (4)-(18) (docs/model.md §4-5), vectorised with numpy over a
group of followers: each array holds one row per follower, and every row is computed with the
operations of `follower.FollowerLaw` and `adaptation.AdaptiveVoltage`, in their order (sums over
the RBF units run unit by unit, left to right, as Rust's `Iterator::sum`; no BLAS, no fused
multiply-add). Plain maths: no IO, no bus.

The one operation numpy may round differently from the C library is `exp` (numpy dispatches it
to its own SIMD code on CPUs with AVX-512: within an ulp of libm's, not always equal); `sin`,
`cos`, `sqrt` and `fmod` give libm's bits. So a run of this law agrees with the Rust run to
rounding (tests/test_group.py measures it), bit for bit where numpy's `exp` is libm's.
"""

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .actuator import ActuatorModel
from .adaptation import AdaptationRates
from .follower import FollowerGains
from .rbf import RbfLayer

PI = math.pi
TAU = 2.0 * math.pi

exp = np.exp
"""The exponential of eq. (13)'s units, numpy's; a test swaps in libm's to show that it is the
only operation of this law whose bits may differ from the per-robot port's."""


def wrap(a: np.ndarray) -> np.ndarray:
    """`angle.wrap` of every element: into `(-pi, pi]`, as `plant::wrap`."""
    w = np.fmod(a, TAU)
    w = np.where(w < 0.0, w + TAU, w)
    return np.where(w > PI, w - TAU, w)


def sgn(x: np.ndarray) -> np.ndarray:
    """`angle.sgn` of every element: `sgn(0) = 0`, NaN gives 0, as in Rust."""
    return np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, 0.0))


def dot_rows(w: np.ndarray, h: np.ndarray) -> np.ndarray:
    """`rbf.dot` of each row: `sum_k w[:, k] h[:, k]`, added left to right from -0.0."""
    acc = np.full(w.shape[0], -0.0)
    for k in range(w.shape[1]):
        acc = acc + w[:, k] * h[:, k]
    return acc


class RbfGroupLayer:
    """`rbf.RbfLayer` over rows: `H_k(x) = exp(-|x - c_k|^2 / (2 b^2))`, eq. (13)."""

    def __init__(self, layer: RbfLayer) -> None:
        self.centres = list(layer.centres)
        self.two_b_squared = layer.two_b_squared

    def __len__(self) -> int:
        return len(self.centres)

    def activate(self, x: list[np.ndarray]) -> np.ndarray:
        """`H(x)` of each row: `x` is the input's components, each `(n,)`; `(n, units)` out."""
        n = x[0].shape[0]
        out = np.empty((n, len(self.centres)))
        for k, c in enumerate(self.centres):
            dist2 = np.full(n, -0.0)
            for xi in x:
                dist2 = dist2 + (xi - c) * (xi - c)
            out[:, k] = exp(-dist2 / self.two_b_squared)
        return out


@dataclass(frozen=True)
class GroupDiagnostics:
    """What the voltage law reports besides `u`, after this tick's update, per row."""

    w1_norm: np.ndarray
    w2_norm: np.ndarray
    rho_hat: np.ndarray


class AdaptiveVoltageGroup:
    """`adaptation.AdaptiveVoltage` over `n` rows: the weights `W1_hat`, `W2_hat` (`(n, units)`),
    `rho_hat` and the stored `V_c(k-1)` of each row. A step updates only the rows of `active`."""

    def __init__(
        self,
        n: int,
        layer: RbfLayer,
        rates: AdaptationRates,
        model: ActuatorModel,
        h: float,
        use_nn: bool = True,
        voltage_limit: Optional[float] = None,
    ) -> None:
        self.layer = RbfGroupLayer(layer)
        self.rates = rates
        self.model = model
        self.h = h
        self.use_nn = use_nn
        self.voltage_limit = voltage_limit
        units = len(self.layer)
        self.w1 = np.zeros((n, units))
        """`W1_hat`, a row per follower."""
        self.w2 = np.zeros((n, units))
        """`W2_hat`."""
        self.rho = np.zeros(n)
        """`rho_hat`."""
        self.prev_vc = np.zeros((n, 2))
        """`V_c(k-1)`, for the backward difference, where `has_prev`."""
        self.has_prev = np.zeros(n, dtype=bool)

    def voltages(
        self, active: np.ndarray, vc: tuple[Any, Any], ec: tuple[Any, Any], varpi: tuple[Any, Any]
    ) -> tuple[np.ndarray, GroupDiagnostics]:
        """`u_k` (`(n, 2)`) from `V_c(k)`, `e_c(k)` and `varpi(k)` (each a pair of `(n,)`);
        then the adaptation of the `active` rows (docs/model.md §7, steps 2 and 3)."""
        h = self.h
        prev = self.prev_vc
        vcd0 = np.where(self.has_prev, (vc[0] - prev[:, 0]) / h, 0.0)
        vcd1 = np.where(self.has_prev, (vc[1] - prev[:, 1]) / h, 0.0)
        hv = self.layer.activate([ec[0], ec[1], vcd0, vcd1])

        # Eq. (15) with the estimates of tick k.
        if self.use_nn:
            f1, f2 = dot_rows(self.w1, hv), dot_rows(self.w2, hv)
            robust = (f1 + self.rho * sgn(ec[0]), f2 + self.rho * sgn(ec[1]))
        else:
            robust = (0.0, 0.0)
        m = self.model
        xv = (m.x[0][0] * vc[0] + m.x[0][1] * vc[1], m.x[1][0] * vc[0] + m.x[1][1] * vc[1])
        r = (varpi[0] + robust[0], varpi[1] + robust[1])
        bv = (
            m.b_inv[0][0] * r[0] + m.b_inv[0][1] * r[1],
            m.b_inv[1][0] * r[0] + m.b_inv[1][1] * r[1],
        )
        u = np.stack(
            [m.alpha1 * xv[0] + m.alpha2 * bv[0], m.alpha1 * xv[1] + m.alpha2 * bv[1]], axis=1
        )
        if self.voltage_limit is not None:
            lim = self.voltage_limit
            u = np.where(u < -lim, -lim, np.where(u > lim, lim, u))

        # Adaptation (16)-(18), explicit Euler, of the active rows.
        g1 = h * self.rates.eta1 * ec[0]
        g2 = h * self.rates.eta2 * ec[1]
        on = active[:, None]
        self.w1 = np.where(on, self.w1 + g1[:, None] * hv, self.w1)
        self.w2 = np.where(on, self.w2 + g2[:, None] * hv, self.w2)
        # nalgebra's norm of a 2-vector: sqrt(0 + (a*a + b*b)).
        rho = self.rho + h * self.rates.eta3 * np.sqrt(ec[0] * ec[0] + ec[1] * ec[1])
        self.rho = np.where(active, rho, self.rho)
        self.prev_vc = np.where(on, np.stack([vc[0], vc[1]], axis=1), self.prev_vc)
        self.has_prev = self.has_prev | active

        diag = GroupDiagnostics(
            w1_norm=np.sqrt(dot_rows(self.w1, self.w1)),
            w2_norm=np.sqrt(dot_rows(self.w2, self.w2)),
            rho_hat=self.rho,
        )
        return u, diag


@dataclass(frozen=True)
class GroupStep:
    """One tick of the law over the group, a row per follower."""

    u: np.ndarray
    """`(n, 2)` voltages `u_r, u_l`, in V."""
    e: np.ndarray
    """`(n, 3)` errors `e1, e2, e3`."""
    vc: np.ndarray
    """`(n, 2)` velocity commands `v_c, w_c`."""
    w1_norm: np.ndarray
    w2_norm: np.ndarray
    rho_hat: np.ndarray


class FollowerGroupLaw:
    """`follower.FollowerLaw` of `n` followers at once: follower `i` keeps separation
    `separation_d[i]` (m) and bearing `bearing_d[i]` (rad) to its leader; `d` is the front-point
    offset, `h` the step; `theta_jr` starts at each follower's heading at its first step."""

    def __init__(
        self,
        gains: FollowerGains,
        separation_d: np.ndarray,
        bearing_d: np.ndarray,
        d: float,
        h: float,
        voltage: AdaptiveVoltageGroup,
    ) -> None:
        self.gains = gains
        self.separation_d = np.asarray(separation_d, dtype=np.float64)
        self.bearing_d = np.asarray(bearing_d, dtype=np.float64)
        self.d = d
        self.h = h
        self.voltage = voltage
        n = len(self.separation_d)
        self.theta_jr = np.zeros(n)
        """`theta_jr` of eq. (5), where `started`."""
        self.started = np.zeros(n, dtype=bool)

    def step(
        self,
        active: np.ndarray,
        theta: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        l_ij: np.ndarray,
        psi: np.ndarray,
        leader_v: np.ndarray,
        leader_w: np.ndarray,
        leader_theta: np.ndarray,
    ) -> GroupStep:
        """`u_k` of each follower from its own heading and velocities, its sensing of its
        leader (`l_ij`, `psi`) and the leader's shared `v_i, w_i, theta_i`; the `active` rows'
        states advance to `k + 1`, the others' are kept (their outputs are meaningless)."""
        self.theta_jr = np.where(active & ~self.started, theta, self.theta_jr)
        self.started = self.started | active
        theta_jr = self.theta_jr
        g = self.gains
        l_d, psi_d, d = self.separation_d, self.bearing_d, self.d

        # Eqs. (4), (5) and (8).
        theta_ij = leader_theta - theta
        gamma_d = psi_d + theta_ij
        e1 = l_d * np.cos(gamma_d) - l_ij * np.cos(psi + theta_ij)
        e2 = l_d * np.sin(gamma_d) - l_ij * np.sin(psi + theta_ij)
        e3 = wrap(theta_jr - theta)
        # Eq. (5), with theta_ijr wrapped; mu_j uses the leader's v_i (docs/model.md, Deviations).
        theta_jr_dot = (
            leader_w * l_d * np.cos(gamma_d)
            + leader_v * np.sin(wrap(leader_theta - theta_jr))
            + g.k2 * e2
        ) / d
        vc = (
            leader_v * np.cos(theta_ij) + g.k1 * e1 - leader_w * l_d * np.sin(gamma_d),
            theta_jr_dot + g.k3 * e3 / d,
        )
        ec = (vc[0] - v, vc[1] - w)
        varpi = (g.k2 * e1, d * (g.k2 * e2 + g.k3 * e3))
        u, nn = self.voltage.voltages(active, vc, ec, varpi)

        # Step 3: theta_jr(k+1) = theta_jr(k) + h theta_jr'(k).
        self.theta_jr = np.where(active, theta_jr + self.h * theta_jr_dot, theta_jr)
        return GroupStep(
            u=u,
            e=np.stack([e1, e2, e3], axis=1),
            vc=np.stack([vc[0], vc[1]], axis=1),
            w1_norm=nn.w1_norm,
            w2_norm=nn.w2_norm,
            rho_hat=nn.rho_hat,
        )

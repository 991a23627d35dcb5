"""The voltage law shared by both paper controllers and its adaptation laws (16)-(18)
(docs/model.md §5), as `agents::adaptation`.

`u = alpha1 X V_c + alpha2 B^-1 (varpi + f_hat + rho_hat sgn(e_c))`, with the RBF estimate
`f_hat` and the robust gain `rho_hat`, both adapted by explicit Euler after `u_k`. Every sum and
product is done in the Rust code's order, so the results are Rust's bit for bit.
"""

import math
from dataclasses import dataclass
from typing import Optional

from .actuator import ActuatorModel, mat_vec
from .angle import sgn
from .rbf import RbfLayer, dot

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class AdaptationRates:
    """Adaptation rates `eta1, eta2, eta3` of (16)-(18)."""

    eta1: float
    eta2: float
    eta3: float


@dataclass(frozen=True)
class AdaptiveDiagnostics:
    """What the voltage law reports besides `u`, after this tick's update."""

    w1_norm: float
    """`|W1_hat|_2`."""
    w2_norm: float
    """`|W2_hat|_2`."""
    rho_hat: float
    """`rho_hat`."""


def _clamp(x: float, lo: float, hi: float) -> float:
    """Rust's `f64::clamp`: NaN stays NaN."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


class AdaptiveVoltage:
    """The adaptive voltage law: the RBF network, its weights `W1_hat`, `W2_hat`, `rho_hat` and
    the stored `V_c(k-1)`.

    `use_nn = False` is the ablation of docs/model.md §7 (`f_hat = 0` and `rho_hat = 0` in `u`, the
    adaptation still runs); `voltage_limit` clamps each voltage to `[-limit, limit]` V.
    """

    def __init__(
        self,
        layer: RbfLayer,
        rates: AdaptationRates,
        model: ActuatorModel,
        h: float,
        use_nn: bool = True,
        voltage_limit: Optional[float] = None,
    ) -> None:
        self.layer = layer
        self.rates = rates
        self.model = model
        self.h = h
        self.use_nn = use_nn
        self.voltage_limit = voltage_limit
        n = len(layer)
        self.w1 = [0.0] * n
        """`W1_hat`."""
        self.w2 = [0.0] * n
        """`W2_hat`."""
        self.rho = 0.0
        """`rho_hat`."""
        self.prev_vc: Optional[Vec2] = None
        """`V_c(k-1)`, for the backward difference; None before the first tick."""

    def voltages(self, vc: Vec2, ec: Vec2, varpi: Vec2) -> tuple[Vec2, AdaptiveDiagnostics]:
        """`u_k` from `V_c(k)`, `e_c(k) = V_c - V` and `varpi(k)`; then updates `W1_hat`,
        `W2_hat`, `rho_hat` and the stored `V_c` (docs/model.md §7, steps 2 and 3).

        The network input is `x = [e_c1; e_c2; v_c'; w_c']` with `V_c'` the backward difference
        `(V_c(k) - V_c(k-1)) / h`, zero at the first tick.
        """
        h = self.h
        if self.prev_vc is None:
            vc_dot = (0.0, 0.0)
        else:
            vc_dot = ((vc[0] - self.prev_vc[0]) / h, (vc[1] - self.prev_vc[1]) / h)
        hv = self.layer.activate([ec[0], ec[1], vc_dot[0], vc_dot[1]])

        # Eq. (15) with the estimates of tick k.
        if self.use_nn:
            f1, f2 = dot(self.w1, hv), dot(self.w2, hv)
            robust = (f1 + self.rho * sgn(ec[0]), f2 + self.rho * sgn(ec[1]))
        else:
            robust = (0.0, 0.0)
        m = self.model
        xv = mat_vec(m.x, vc)
        bv = mat_vec(m.b_inv, (varpi[0] + robust[0], varpi[1] + robust[1]))
        u = (m.alpha1 * xv[0] + m.alpha2 * bv[0], m.alpha1 * xv[1] + m.alpha2 * bv[1])
        if self.voltage_limit is not None:
            lim = self.voltage_limit
            u = (_clamp(u[0], -lim, lim), _clamp(u[1], -lim, lim))

        # Adaptation (16)-(18), explicit Euler.
        g1 = h * self.rates.eta1 * ec[0]
        g2 = h * self.rates.eta2 * ec[1]
        w1, w2 = self.w1, self.w2
        for k, hk in enumerate(hv):
            w1[k] += g1 * hk
            w2[k] += g2 * hk
        # nalgebra's norm of a 2-vector: sqrt(0 + (a*a + b*b)).
        self.rho += h * self.rates.eta3 * math.sqrt(ec[0] * ec[0] + ec[1] * ec[1])
        self.prev_vc = vc

        diag = AdaptiveDiagnostics(
            w1_norm=math.sqrt(dot(w1, w1)),
            w2_norm=math.sqrt(dot(w2, w2)),
            rho_hat=self.rho,
        )
        return u, diag

    def save(self) -> list[float]:
        """The adaptive state as flat numbers: `has_prev, prev_vc (2), rho, W1 (n), W2 (n)`, as
        the Rust law saves it."""
        prev = self.prev_vc or (0.0, 0.0)
        return [
            1.0 if self.prev_vc is not None else 0.0,
            prev[0],
            prev[1],
            self.rho,
            *self.w1,
            *self.w2,
        ]

    def restore(self, state: list[float]) -> None:
        """Restores what `save` wrote."""
        n = len(self.layer)
        if len(state) != 4 + 2 * n:
            raise ValueError(
                f"cannot restore an adaptive law of {n} units from {len(state)} numbers"
            )
        self.prev_vc = (state[1], state[2]) if state[0] != 0.0 else None
        self.rho = state[3]
        self.w1 = list(state[4 : 4 + n])
        self.w2 = list(state[4 + n : 4 + 2 * n])

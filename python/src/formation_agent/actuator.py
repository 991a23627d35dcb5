"""The nominal actuator model the controllers know (docs/model.md §1 and 5), as
`plant::ActuatorModel` builds it from the scenario's `[plant.body]`."""

from dataclasses import dataclass

Matrix2 = tuple[tuple[float, float], tuple[float, float]]
"""A 2x2 matrix as rows."""


@dataclass(frozen=True)
class BodyParams:
    """Physical constants of the robots (scenario `[plant.body]`); defaults are the paper's."""

    wheel_spacing: float = 0.153
    """`R`, in m."""
    wheel_radius: float = 0.03
    """`r`, in m."""
    front_offset: float = 0.25
    """`d`, axle midpoint to front point, in m."""
    gear_ratio: float = 4.0
    """`N`."""
    armature_resistance: float = 2.0
    """`R_a`, in ohm."""
    back_emf_constant: float = 0.2
    """`K_b`, in V s/rad."""
    torque_constant: float = 0.5
    """`K_T`, in N m/A."""
    mass: float = 4.0
    """`m`, in kg (the plant's; no controller uses it)."""
    inertia: float = 2.5
    """`I`, in kg m^2 (the plant's; no controller uses it)."""


def mat_vec(m: Matrix2, v: tuple[float, float]) -> tuple[float, float]:
    """`m v`, as nalgebra's `gemv` computes it: column 0 times `v[0]`, then column 1 times `v[1]`
    added."""
    return (m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1])


class ActuatorModel:
    """`B = (1/r) [[1, 1], [R, -R]]`, `X = (1/r) [[1, R], [1, -R]]`, `B^-1`,
    `alpha1 = N K_b` and `alpha2 = R_a / (N K_T)`."""

    def __init__(self, p: BodyParams) -> None:
        r, big_r = p.wheel_radius, p.wheel_spacing
        self.b: Matrix2 = ((1.0 / r, 1.0 / r), (big_r / r, -big_r / r))
        self.x: Matrix2 = ((1.0 / r, big_r / r), (1.0 / r, -big_r / r))
        # nalgebra's `try_inverse` of a 2x2 matrix.
        (m11, m12), (m21, m22) = self.b
        det = m11 * m22 - m21 * m12
        if det == 0.0:
            raise ValueError(f"plant.body: B is singular (wheel_spacing {big_r}, wheel_radius {r})")
        self.b_inv: Matrix2 = ((m22 / det, -m12 / det), (-m21 / det, m11 / det))
        self.alpha1 = p.gear_ratio * p.back_emf_constant
        self.alpha2 = p.armature_resistance / (p.gear_ratio * p.torque_constant)

"""A run's scenario, read from the resolved OUT/scenario.toml that the orchestrator writes (every
default filled in) or from any scenario file, with the Rust defaults for what it leaves out.

Only what a controller needs is read: the step, the control switches, the body constants, the
gains, the RBF network, the link, the reference and the robots. The orchestrator has validated
the file; this module checks only what it relies on, and keeps the parsed TOML in `raw` for laws
of one's own (say, a table of extra gains).
"""

import math
import tomllib
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Optional, TypeVar, get_type_hints

from .actuator import BodyParams
from .angle import to_radians
from .follower import FollowerGains
from .leader import LeaderGains
from .link import LinkSettings
from .rbf import RbfSettings
from .reference import Piece, ReferenceSpec

P = TypeVar("P")

LAWS = ("paper", "paper-no-nn")
"""The paper's law names a scenario robot may have as `controller`."""


class ScenarioError(Exception):
    """A scenario that cannot be read, or lacks what a controller needs."""


@dataclass(frozen=True)
class RobotSpec:
    """One robot: its id and, for a follower, its leader and slot."""

    id: int
    leader: Optional[int] = None
    """Its leader's id; None for a robot that tracks the reference."""
    separation: Optional[float] = None
    """Desired separation `l_d`, in m (followers only)."""
    bearing_deg: Optional[float] = None
    """Desired bearing `psi_d` in the leader's frame, in degrees (followers only)."""
    controller: str = "paper"
    """The law the scenario names (`paper`, `paper-no-nn`, or a name of one's own)."""
    params: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    """The law's parameters from the scenario (`controller = { law = "...", k = 3.0 }` gives
    `{"k": 3.0}`), as TOML typed them; read-only. `params_as` checks them against a dataclass."""

    def params_as(self, schema: "type[P]") -> "P":
        """The law's parameters as an instance of the dataclass `schema`, with the refusals the
        Rust laws make (`#[serde(deny_unknown_fields)]`): a key `schema` has no field for, a
        field without a default that is missing, or a value of the wrong type (an integer is a
        good `float`) is a `ValueError` naming the law and the key (`main` adds the robot). A factory that
        lets it propagate makes the agent exit with `AgentExit.BAD_INPUT`."""
        if not is_dataclass(schema):
            raise TypeError(f"{schema!r} is not a dataclass")
        who = f"law `{self.controller}`"
        known = {f.name: f for f in fields(schema)}
        unknown = sorted(set(self.params) - set(known))
        if unknown:
            raise ValueError(
                f"{who}: unknown parameter `{unknown[0]}` (known: {', '.join(known) or 'none'})"
            )
        hints = get_type_hints(schema)
        values = {}
        for name, f in known.items():
            if name not in self.params:
                if f.default is MISSING and f.default_factory is MISSING:
                    raise ValueError(f"{who}: parameter `{name}` is missing")
                continue
            v, want = self.params[name], hints.get(name, Any)
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if want in (float, int, bool, str) and not (
                isinstance(v, want) and not (want is int and isinstance(v, bool))
            ):
                raise ValueError(
                    f"{who}: parameter `{name}` must be {want.__name__}, not {type(v).__name__} ({v!r})"
                )
            values[name] = v
        return schema(**values)

    @property
    def bearing(self) -> Optional[float]:
        """`psi_d` in rad, as Rust's `RobotSpec::slot` converts it."""
        return None if self.bearing_deg is None else to_radians(self.bearing_deg)


@dataclass(frozen=True)
class Scenario:
    """What a controller needs of a scenario."""

    name: str
    duration: float
    """`T`, in s (`inf` runs until stopped)."""
    step: float
    """`h`, in s."""
    neural_network: bool
    """`[control] neural_network`: false is the no-NN ablation."""
    voltage_limit: Optional[float]
    """`[control] voltage_limit`, in V, if any."""
    body: BodyParams
    leader_gains: LeaderGains
    follower_gains: FollowerGains
    rbf: RbfSettings
    link: LinkSettings
    reference: ReferenceSpec
    robots: tuple[RobotSpec, ...]
    raw: dict[str, Any]
    """The whole file as parsed."""
    origin: str = ""
    """Where it was read from, for messages."""

    def robot(self, id: int) -> Optional[RobotSpec]:
        """The robot of id `id`, if it is in the scenario."""
        return next((r for r in self.robots if r.id == id), None)

    def last_tick(self) -> Optional[int]:
        """`K = round(T / h)`; None for an unbounded run."""
        return round(self.duration / self.step) if math.isfinite(self.duration) else None


def _table(raw: dict[str, Any], key: str, origin: str) -> dict[str, Any]:
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise ScenarioError(f"{origin}: `{key}` must be a table")
    return value


def _dataclass(cls, raw: dict[str, Any], key: str, origin: str):
    """`cls` from table `key` of `raw`, its defaults for what is missing; floats as floats."""
    table = _table(raw, key, origin)
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for name, value in table.items():
        if name not in known:
            continue
        default = known[name].default
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as e:
        raise ScenarioError(f"{origin}: `{key}`: {e}") from e


def _schedule(raw: Any, field: str, origin: str) -> tuple[Piece, ...]:
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{origin}: reference.{field}: needs at least one piece")
    pieces = []
    for p in raw:
        until = p.get("until")
        pieces.append(
            Piece(
                value=float(p["value"]),
                until=None if until is None else float(until),
                inclusive=bool(p.get("inclusive", False)),
            )
        )
    return tuple(pieces)


def _reference(raw: dict[str, Any], origin: str) -> ReferenceSpec:
    ref = raw.get("reference")
    if not isinstance(ref, dict):
        raise ScenarioError(f"{origin}: missing table `reference`")
    mode = ref.get("mode")
    if mode == "turn-rate":
        return ReferenceSpec(
            mode=mode,
            speed=_schedule(ref.get("speed"), "speed", origin),
            turn_rate=_schedule(ref.get("turn_rate"), "turn_rate", origin),
        )
    if mode == "heading":
        return ReferenceSpec(
            mode=mode,
            speed=_schedule(ref.get("speed"), "speed", origin),
            heading_deg=_schedule(ref.get("heading_deg"), "heading_deg", origin),
        )
    raise ScenarioError(
        f"{origin}: reference.mode: unknown mode {mode!r} (known: turn-rate, heading)"
    )


def _robots(raw: dict[str, Any], origin: str) -> tuple[RobotSpec, ...]:
    robots = []
    for r in raw.get("robots", []):
        try:
            rid = int(r["id"])
        except (KeyError, TypeError, ValueError) as e:
            raise ScenarioError(f"{origin}: a robot without a valid `id`") from e
        leader = r.get("leader")
        separation, bearing = r.get("separation"), r.get("bearing_deg")
        if leader is not None and (separation is None or bearing is None):
            raise ScenarioError(
                f"{origin}: robot {rid}: a follower needs `separation` and `bearing_deg`"
            )
        robots.append(
            RobotSpec(
                id=rid,
                leader=None if leader is None else int(leader),
                separation=None if separation is None else float(separation),
                bearing_deg=None if bearing is None else float(bearing),
                **_controller(r.get("controller", "paper"), rid, origin),
            )
        )
    if not robots:
        raise ScenarioError(f"{origin}: robots: the scenario has no robot")
    return tuple(sorted(robots, key=lambda r: r.id))


def _controller(c: Any, rid: int, origin: str) -> dict:
    """A robot's `controller`: a law's name, or a table of its name (`law`) and its parameters."""
    if isinstance(c, str):
        return {"controller": c}
    if isinstance(c, dict) and isinstance(c.get("law"), str):
        params = {k: v for k, v in c.items() if k != "law"}
        return {"controller": c["law"], "params": MappingProxyType(params)}
    raise ScenarioError(
        f"{origin}: robot {rid}: `controller` must be a law's name or a table with `law`"
    )


def parse(text: str, origin: str = "scenario") -> Scenario:
    """A scenario from TOML text; `origin` names it in errors."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{origin}: {e}") from e
    control = _table(raw, "control", origin)
    plant = _table(raw, "plant", origin)
    limit = control.get("voltage_limit")
    step = float(raw.get("step", 0.001))
    if not step > 0.0:
        raise ScenarioError(f"{origin}: step: must be > 0 (got {step})")
    return Scenario(
        name=str(raw.get("name", "")),
        duration=float(raw.get("duration", math.inf)),
        step=step,
        neural_network=bool(control.get("neural_network", True)),
        voltage_limit=None if limit is None else float(limit),
        body=_dataclass(BodyParams, plant, "body", f"{origin}: plant"),
        leader_gains=_dataclass(LeaderGains, raw, "leader_gains", origin),
        follower_gains=_dataclass(FollowerGains, raw, "follower_gains", origin),
        rbf=_dataclass(RbfSettings, raw, "rbf", origin),
        link=_dataclass(LinkSettings, raw, "link", origin),
        reference=_reference(raw, origin),
        robots=_robots(raw, origin),
        raw=raw,
        origin=origin,
    )


def load(path: str) -> Scenario:
    """The scenario in file `path` (for an agent: the orchestrator's OUT/scenario.toml)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(
            f"{path}: cannot read the file ({e.strerror}); a Python agent reads scenario files, "
            "not built-in names: pass the orchestrator's OUT/scenario.toml"
        ) from e
    return parse(text, path)

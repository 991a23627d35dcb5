"""A law's parameters from the scenario reach a Python controller typed, as a Rust law gets them,
and a key the law does not know is refused naming the robot and the key."""

import dataclasses

import pytest

from formation_agent import main
from formation_agent.scenario import parse

from support import SCENARIOS

WEDGE = (SCENARIOS / "wedge-s-curve.toml").read_text()
ROBOT_2 = "friction = { mu1 = 0.9, mu2 = 0.8, mu3 = 0.2, mu4 = 0.6 }"


def wedge_with(controller: str) -> str:
    assert ROBOT_2 in WEDGE
    return WEDGE.replace(ROBOT_2, f"{ROBOT_2}\ncontroller = {controller}")


@dataclasses.dataclass(frozen=True)
class Gains:
    k: float
    limit: float = 12.0
    verbose: bool = False


def test_a_law_gets_its_parameters_typed():
    spec = parse(wedge_with('{ law = "p-follower", k = 3, verbose = true }')).robot(2)
    assert spec.controller == "p-follower"
    assert dict(spec.params) == {"k": 3, "verbose": True}
    with pytest.raises(TypeError):
        spec.params["k"] = 4.0  # read-only, as the scenario is
    gains = spec.params_as(Gains)
    assert gains == Gains(k=3.0, limit=12.0, verbose=True)
    assert type(gains.k) is float
    # A law named by a string has no parameters.
    assert dict(parse(WEDGE).robot(0).params) == {}


@pytest.mark.parametrize(
    "controller, message",
    [
        ('{ law = "p-follower", k = 3.0, kk = 1.0 }', "unknown parameter `kk` (known: k, limit, verbose)"),
        ('{ law = "p-follower" }', "parameter `k` is missing"),
        ('{ law = "p-follower", k = "3" }', "parameter `k` must be float, not str ('3')"),
        ('{ law = "p-follower", k = 3.0, verbose = 1 }', "parameter `verbose` must be bool, not int (1)"),
    ],
)
def test_a_bad_parameter_is_refused_naming_the_robot_and_the_key(tmp_path, capsys, controller, message):
    path = tmp_path / "scenario.toml"
    path.write_text(wedge_with(controller))
    built = []

    def factory(ctx):
        built.append(ctx.robot.params_as(Gains))
        raise AssertionError("a bad parameter must be refused before the controller is built")

    code = main(factory, ["--scenario", str(path), "--robot", "2"])
    assert code == 2
    err = capsys.readouterr().err
    assert f"robot 2: error: law `p-follower`: {message}" in err, err
    assert built == []

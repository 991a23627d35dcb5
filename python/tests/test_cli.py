"""The agent command line and its bad inputs: each refused with exit code 2 and a message that
names the robot and the problem, before anything touches the bus."""

import subprocess
import sys

import pytest

from formation_agent import bus, main
from formation_agent.controller import Output, OutputError, as_output
from formation_agent.link import LinkSettings, mix
from formation_agent.wait import WaitMode

from support import SCENARIOS

WEDGE = str(SCENARIOS / "wedge-s-curve.toml")


def never(ctx):
    raise AssertionError("the controller must not be built")


BAD = {
    "a robot the scenario does not have": (
        ["--scenario", WEDGE, "--robot", "7"],
        "robot 7: error: "
        + WEDGE
        + " has no robot 7 (robots: 0, 1, 2); a joining robot needs --leader",
    ),
    "a joiner flag on a scenario robot": (
        [
            "--scenario",
            WEDGE,
            "--robot",
            "1",
            "--leader",
            "0",
            "--separation",
            "2",
            "--bearing-deg",
            "90",
        ],
        "robot 1: error: robot 1 is in the scenario; --leader is only for a robot that joins",
    ),
    "a joiner without its slot": (
        ["--scenario", WEDGE, "--robot", "5", "--leader", "0"],
        "robot 5: error: --leader needs --separation and --bearing-deg",
    ),
    "a scenario file that does not exist": (
        ["--scenario", "/nonexistent/scenario.toml", "--robot", "0"],
        "robot 0: error: /nonexistent/scenario.toml: cannot read the file",
    ),
    "a built-in scenario name": (
        ["--scenario", "wedge-s-curve", "--robot", "0"],
        "not built-in names: pass the orchestrator's OUT/scenario.toml",
    ),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_input_exits_2_naming_the_problem(case, capsys):
    argv, message = BAD[case]
    assert main(never, argv) == bus.AgentExit.BAD_INPUT
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "flags", [["--wait", "auto"], ["--wait", "fast"], ["--sim", "a/b"], ["--robot", "x"]]
)
def test_a_refused_flag_exits_2(flags, capsys):
    argv = ["--scenario", WEDGE, "--robot", "0", *flags]
    with pytest.raises(SystemExit) as e:
        main(never, argv)
    assert e.value.code == bus.AgentExit.BAD_INPUT
    assert "error:" in capsys.readouterr().err


def test_a_bad_scenario_is_refused_with_its_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[reference]\nmode = "zigzag"\n[[robots]]\nid = 0\n')
    assert main(never, ["--scenario", str(bad), "--robot", "0"]) == bus.AgentExit.BAD_INPUT
    assert (
        f"{bad}: reference.mode: unknown mode 'zigzag' (known: turn-rate, heading)"
        in capsys.readouterr().err
    )


def test_wait_modes_parse_as_the_orchestrator_prints_them():
    for text in ["block", "spin", "spin-nap:1000"]:
        assert str(WaitMode.parse(text)) == text
    assert WaitMode.parse("block").notifies() and not WaitMode.parse("spin").notifies()


def test_a_step_may_return_voltages_only():
    assert as_output((1, 2.5)) == Output(1.0, 2.5)
    with pytest.raises(
        OutputError, match="is not an Output or a \\(u_r, u_l\\) tuple: Controller.step returned list"
    ):
        as_output([1.0, 2.0])
    with pytest.raises(OutputError) as e:
        as_output(Output(u_r="x", u_l=0.0))  # type: ignore[arg-type]
    assert str(e.value) == (
        "is not a number: u_r = 'x' (TypeError: must be real number, not str)"
    )
    with pytest.raises(OutputError, match=r"is not 3 numbers: e = \(1.0, 2.0\)"):
        as_output(Output(u_r=0.0, u_l=0.0, e=(1.0, 2.0)))  # type: ignore[arg-type]
    ok = Output(u_r=1.0, u_l=2.0, e=(0.0, 0.0, 0.0))
    assert as_output(ok) is ok, "an output of floats passes as it is"


def test_the_link_hash_is_splitmix64():
    # SplitMix64 seeded with 0: its first output is mix(0) with the state advanced once.
    assert mix(0) == 0xE220A8397B1DCDAF
    lossy = LinkSettings(drop_probability=0.3, seed=42)
    rate = sum(lossy.lost(0, 1, k) for k in range(20000)) / 20000
    assert abs(rate - 0.3) < 0.02


def test_an_agent_without_its_orchestrator_exits_1_naming_the_service(domain):
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "formation_agent.paper",
            "--sim",
            "nobody-runs-this",
            "--scenario",
            WEDGE,
            "--robot",
            "0",
            "--wait",
            "block",
        ],
        cwd=domain.cwd,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == bus.AgentExit.FAILED, run.stderr
    assert (
        "robot 0: error: service `formation/nobody-runs-this/measurements` does not exist: "
        "is an orchestrator running this simulation (`--sim`)?"
    ) in run.stderr
    assert domain.shm_leftovers() == [] and domain.record_leftovers() == []


def test_the_agent_reads_the_command_line_the_orchestrator_writes():
    """The flags are the protocol's (`bus.*_FLAG`, generated from `bus_types::AgentArgs`), in the
    order and number format `AgentArgs::command_line` writes them (Rust's shortest round-trip
    text of each `f64`)."""
    from formation_agent.cli import parser

    written = [
        bus.SIM_FLAG, "wedge.b-1",
        bus.SCENARIO_FLAG, "/tmp/out dir/scenario.toml",
        bus.ROBOT_FLAG, "7",
        bus.WAIT_FLAG, "spin-nap:2000",
        bus.LEADER_FLAG, "2",
        bus.SEPARATION_FLAG, "0.3333333333333333",
        bus.BEARING_DEG_FLAG, "-120.5",
    ]  # fmt: skip
    args = parser("agent", "test").parse_args(written)
    assert (args.sim, args.scenario, args.robots) == (
        "wedge.b-1",
        "/tmp/out dir/scenario.toml",
        [7],
    )
    assert str(args.wait) == "spin-nap:2000"
    assert (args.leader, args.separation, args.bearing_deg) == (2, 1.0 / 3.0, -120.5)
    flags = {a for action in parser("agent", "test")._actions for a in action.option_strings}
    protocol = {v for k, v in vars(bus).items() if k.endswith("_FLAG")}
    assert protocol <= flags, protocol - flags

"""The paper's laws ported to Python against the Rust ones.

A logged `simulate` run holds every robot's exact state at every tick (the logs write the
shortest round-trip form), so the Python laws can be replayed on it: each tick, the observation
is rebuilt as the plant builds it (own state; for a follower the sensing of its leader and the
leader's share of the same tick, through the simulated link), and the Python law's voltages,
errors and adaptive norms must equal the logged ones. They are compared bit for bit; the
requirement is a scaled difference of at most 1e-9.
"""

from pathlib import Path

import pytest

from formation_agent import scenario as scenario_mod
from formation_agent.angle import to_radians
from formation_agent.controller import ControllerError, LeaderObservation, Observation, Own
from formation_agent.link import LinkReceiver, Share
from formation_agent.paper import build_controller
from formation_agent.scenario import Scenario

from support import SCENARIOS, TOLERANCE, read_csv, sensing, simulate, struct_bits, ticks


def replay(run: Path, check_link: bool = False) -> dict[str, int]:
    """Steps the Python laws through the run logged in `run` and compares each tick with the
    log; returns how many values were compared and how many differed in any bit."""
    sc: Scenario = scenario_mod.load(str(run / "scenario.toml"))
    traj = ticks(read_csv(run / "trajectory.csv"))
    adapt = ticks(read_csv(run / "adaptation.csv"))
    link_log = ticks(read_csv(run / "link.csv")) if check_link else {}
    laws = {r.id: build_controller(sc, r) for r in sc.robots}
    links = {r.id: LinkReceiver(sc.link, r.id) for r in sc.robots}
    d = sc.body.front_offset
    compared = differing = 0
    worst = (0.0, "")
    for k in sorted(traj):
        rows = traj[k]
        for r in sc.robots:
            row = rows[r.id]
            own = Own(row["x"], row["y"], row["theta"], row["v"], row["omega"])
            leader = None
            heard_tick = None
            if r.leader is not None:
                lrow = rows[r.leader]
                sep, bearing = sensing(row, lrow, d)
                share, heard_tick = links[r.id].receive(
                    k, r.leader, Share(lrow["v"], lrow["omega"], lrow["theta"]), own.theta
                )
                leader = LeaderObservation(sep, bearing, share.v, share.w, share.theta, r.leader)
            out = laws[r.id].step(Observation(k, row["t"], r.id, own, leader))
            got = {
                "u_r": out.u_r,
                "u_l": out.u_l,
                "e1": out.e[0],
                "e2": out.e[1],
                "e3": out.e[2],
                "w1_norm": out.w1_norm,
                "w2_norm": out.w2_norm,
                "rho_hat": out.rho_hat,
            }
            want = {
                **{c: row[c] for c in ("u_r", "u_l", "e1", "e2", "e3")},
                **{c: adapt[k][r.id][c] for c in ("w1_norm", "w2_norm", "rho_hat")},
            }
            for c, v in got.items():
                compared += 1
                if struct_bits(v) != struct_bits(want[c]):
                    differing += 1
                    scaled = abs(v - want[c]) / max(1.0, abs(want[c]))
                    if scaled > worst[0]:
                        worst = (
                            scaled,
                            f"tick {k} robot {r.id} {c}: python {v!r}, rust {want[c]!r}",
                        )
            if check_link and r.leader is not None:
                logged = link_log[k][r.id]
                assert logged["sent_tick"] == (None if heard_tick is None else float(heard_tick)), (
                    f"tick {k} robot {r.id}: heard tick {heard_tick}, link.csv says {logged}"
                )
    assert worst[0] <= TOLERANCE, f"scaled difference {worst[0]:.3g} > {TOLERANCE}: {worst[1]}"
    return {"compared": compared, "differing": differing, "worst": worst}


CASES = {
    "s-curve": ("--scenario", "wedge-s-curve", "--duration", "3"),
    "right-angle": ("--scenario", "wedge-right-angle", "--duration", "4"),
    "s-curve without the network": ("--scenario", "wedge-s-curve", "--duration", "2", "--no-nn"),
    "s-curve past the load change": ("--scenario", "wedge-s-curve", "--duration", "6"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_the_python_laws_replay_a_rust_run_bit_for_bit(case, tmp_path):
    result = replay(simulate(tmp_path / "run", *CASES[case]))
    assert result["differing"] == 0, (
        f"{result['differing']} of {result['compared']} values differ in their bits; "
        f"largest: {result['worst']}"
    )


def test_a_delayed_lossy_link_is_heard_as_the_rust_agents_hear_it(tmp_path):
    run = simulate(
        tmp_path / "run",
        "--duration",
        "2",
        "--link-delay",
        "3",
        "--link-drop",
        "0.2",
        "--seed",
        "7",
    )
    result = replay(run, check_link=True)
    assert result["differing"] == 0, result


# The check values of docs/model.md §8 (the s-curve wedge, tick 0; 12 significant digits), which
# need no binary: at tick 0 every robot is at rest at its scenario pose.
CHECK_TICK_0 = {
    0: (577.212850573, 63.9185109061),
    1: (271.109669398, 200.525633704),
    2: (-10.6835732228, -171.245811879),
}


def test_tick_0_gives_the_voltages_of_spec_section_8():
    sc = scenario_mod.load(str(SCENARIOS / "wedge-s-curve.toml"))
    poses = {}
    for r in sc.raw["robots"]:
        p = r["pose"]
        poses[r["id"]] = {
            "x": float(p["x"]),
            "y": float(p["y"]),
            "theta": to_radians(float(p["theta_deg"])),
        }
    for r in sc.robots:
        me = poses[r.id]
        own = Own(me["x"], me["y"], me["theta"], 0.0, 0.0)
        leader = None
        if r.leader is not None:
            lp = poses[r.leader]
            sep, bearing = sensing(me, lp, sc.body.front_offset)
            leader = LeaderObservation(sep, bearing, 0.0, 0.0, lp["theta"], r.leader)
        out = build_controller(sc, r).step(Observation(0, 0.0, r.id, own, leader))
        for got, want in zip((out.u_r, out.u_l), CHECK_TICK_0[r.id], strict=True):
            assert abs(got - want) <= 1e-9 * abs(want), f"robot {r.id}: {got} vs the check value {want}"


def test_a_follower_without_its_leader_is_refused_with_the_tick():
    sc = scenario_mod.load(str(SCENARIOS / "wedge-s-curve.toml"))
    law = build_controller(sc, sc.robot(1))
    with pytest.raises(ControllerError, match="tick 7"):
        law.step(Observation(7, 0.007, 1, Own(0.0, 0.0, 0.0, 0.0, 0.0), None))


def test_save_and_restore_continue_exactly(tmp_path):
    sc = scenario_mod.load(str(SCENARIOS / "wedge-s-curve.toml"))
    for r in sc.robots:
        a, b = build_controller(sc, r), build_controller(sc, r)

        def obs(k, r=r):
            t = k * 0.001
            leader = (
                LeaderObservation(2.1 - t, 2.0 + 0.01 * t, 4.0, 0.5, 0.1 + t)
                if r.leader is not None
                else None
            )
            return Observation(
                k, t, r.id, Own(-1.0 + t, 0.1 * t, -0.5 + t, 2.0 + t, 0.3 - t), leader
            )

        for k in range(50):
            a.step(obs(k))
        b.restore(a.save())
        for k in range(50, 100):
            assert a.step(obs(k)) == b.step(obs(k))

"""Trust between hosts (docs/hosts.md, "Security"): a foreign zenoh peer, written with the PyPI
`eclipse-zenoh` package, attacks a real `formation-host serve` daemon during a real remote run
(robot 2's agent on "host B", over loopback), once with each kind of credentials an attacker may
have: none, a TLS client without a certificate, the certificates of another pairing, the host's
half of the run's own pairing, and the orchestrator's half of it (a peer with credentials that is
not the run's bridge). Each time no program of the attacker runs (its marker file stays absent),
the run exits 0 with the bytes of the all-local run, and the daemon names what it refused.

Attacks (issue 19, items 1 to 4): an Open whose robot names a program (`agent.command`, and an
undeclared `agent.program`); a join with a command; a robot's commands at 24 V and fake hellos;
fake shares; a signal, "end", a stop frame and two frames of one tick; bridge liveliness tokens;
reading the frames."""

import ctypes
import json
import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from cosim import Process, Spawn
from support import BIN_DIR, assert_same_output, processes_mentioning, simulate
from formation_agent import bus

zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh is a test dependency (pip)")

HOST = "B"
SCHEMA = bus.SCHEMA_VERSION


def formation_host() -> Path:
    b = BIN_DIR / "formation-host"
    if not b.exists():
        pytest.fail(f"{b} is missing: cargo build --release -p formation-hosts")
    return b


def pair(pairings: Path) -> None:
    """`formation-host pair --host B` into `pairings`."""
    run = subprocess.run(
        [str(formation_host()), "pair", "--host", HOST, "--pairings", str(pairings)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert run.returncode == 0, run.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def peer_config(endpoint: str, half: Path | None, client_cert: bool = True) -> "zenoh.Config":
    """A zenoh peer that connects to `endpoint` only, presenting `half` (a pairing's
    `orchestrator` or `host` folder) when given."""
    tls = {}
    if half is not None:
        tls = {
            "root_ca_certificate": str(half / "ca.pem"),
            "verify_name_on_connect": False,
        }
        if client_cert:
            tls |= {
                "enable_mtls": True,
                "connect_private_key": str(half / "key.pem"),
                "connect_certificate": str(half / "cert.pem"),
            }
    conf = {
        "mode": "peer",
        "connect": {"endpoints": [endpoint], "timeout_ms": 3000, "exit_on_failure": False},
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    return zenoh.Config.from_json5(json.dumps(conf))


def with_agent(text: str, agent: str) -> str:
    """The scenario `text` with robot 0's `agent = ...` line set to `agent`."""
    out, done = [], False
    for line in text.splitlines():
        out.append(line)
        if not done and line.strip() == "id = 0":
            out.append(f"agent = {agent}")
            done = True
    assert done, text
    return "\n".join(out) + "\n"


def wait_for_text(p: Process, text: str, deadline: float) -> None:
    while text not in "".join(p.stderr):
        if time.monotonic() > deadline or p.proc.poll() is not None:
            pytest.fail(f"no `{text}` from {p.args[0]}:\n{p.output()}")
        time.sleep(0.02)


class Attacker:
    """A zenoh peer with some credentials, and what it saw."""

    def __init__(self, config, sim: str) -> None:
        self.session = zenoh.open(config)
        self.sim = sim
        self.frames = 0
        self.layout = 0
        data = f"formation/v{SCHEMA}/{sim}/{HOST}"
        self.subs = [
            self.session.declare_subscriber(f"{data}/frames", self._frame),
            # A refusal names the daemon's layout fingerprint: to an authenticated peer only.
            self.session.declare_subscriber(f"formation/host/{HOST}/sim/*/report", self._report),
        ]

    def _frame(self, sample) -> None:
        # Its own fake frames (no attachment) come back to it locally: only the bridge's count.
        if sample.attachment is not None:
            self.frames += 1

    def _report(self, sample) -> None:
        import re

        m = re.search(r"layout ([0-9a-f]{16})\)", sample.payload.to_string())
        if m:
            self.layout = int(m.group(1), 16)

    def connected(self) -> bool:
        return len(list(self.session.info.peers_zid())) > 0

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()
        self.session.close()


def attack(a: Attacker, scenario: str, marker: Path) -> None:
    """One round of every attack."""
    session, sim = a.session, a.sim
    secrets = {"bridge": "0" * 32, "host": "1" * 32, "liveliness": "2" * 32}
    evil = ["/bin/sh", "-c", f"id > {marker}"]
    # 1. An Open whose robot names a program (a command line; an undeclared name).
    for i, agent in enumerate((f"{{ command = {json.dumps(evil)} }}", '{ program = "sh" }')):
        session.put(
            f"formation/host/{HOST}/open",
            json.dumps(
                {
                    "sim": f"{sim}x{i}",
                    "nonce": 7,
                    "schema": SCHEMA,
                    "fingerprint": a.layout,
                    "scenario": with_agent(scenario, agent),
                    "robots": [0],
                    "max_robots": 64,
                    "secrets": secrets,
                }
            ),
        )
    control = f"formation/host/{HOST}/sim/{sim}/control"
    # 2. A join with a command, and with an undeclared program.
    join = {"robot": 9, "leader": 0, "separation_m": 1.0, "bearing_deg": 180.0}
    session.put(control, json.dumps({"join": {**join, "command": evil}}))
    session.put(control, json.dumps({"join": {**join, "program": "sh"}}), attachment=b"0" * 32)
    data = f"formation/v{SCHEMA}/{sim}/{HOST}"
    # 3. Robot 2 at 24 V, and fake shares of robot 0.
    for tick in range(0, 400, 40):
        c = bus.Command(tick=tick, robot=2, kind=0, pid=1, schema=SCHEMA, u_r_v=24.0, u_l_v=24.0)
        session.put(f"{data}/commands", bytes(c))
        sh = bus.Share(tick=tick, robot=0, v_mps=5.0, w_radps=3.0, theta_rad=1.0)
        session.put(f"{data}/shares/down", bytes(sh))
    # 4. Hellos for robot 2, a signal, the end, a stop frame and two frames of one tick.
    hello = bus.Command(tick=0, robot=2, kind=1, pid=os.getpid(), schema=SCHEMA)
    session.put(f"{data}/commands", bytes(hello))
    session.put(control, json.dumps({"signal": {"robot": 2, "pid": 1, "signal": 9}}))
    session.put(control, json.dumps("end"))
    entries = bytes(bus.RobotMeasurement()) * 64
    session.put(f"{data}/frames", bytes(bus.FrameHeader(tick=5, flags=1)) + entries)
    session.put(f"{data}/frames", bytes(bus.FrameHeader(tick=5)) + entries)
    token = session.liveliness().declare_token(f"formation/host/{HOST}/sim/{sim}/bridge/{'3' * 32}")
    token.undeclare()


def test_a_foreign_peer_can_neither_run_a_program_nor_touch_a_remote_run(domain, tmp_path):
    pairings = tmp_path / "pairings"
    other = tmp_path / "other-pairing"
    pair(pairings)
    pair(other)
    endpoint = f"tls/127.0.0.1:{free_port()}"
    env = {"FORMATION_PAIRINGS": str(pairings)}
    daemon = Process(
        [str(formation_host()), "serve", "--name", HOST, "--listen", endpoint], domain.cwd, env
    )
    marker = tmp_path / "marker"
    kinds = {
        "no credentials (plain TCP to the TLS port)": (endpoint.replace("tls/", "tcp/"), None, True),
        "a TLS client without a certificate": (endpoint, pairings / HOST / "host", False),
        "the certificates of another pairing": (endpoint, other / HOST / "orchestrator", True),
        "the host's half of this pairing": (endpoint, pairings / HOST / "host", True),
        "the orchestrator's half of this pairing": (endpoint, pairings / HOST / "orchestrator", True),
    }
    try:
        wait_for_text(daemon, "is serving", time.monotonic() + 30)
        reference = simulate(tmp_path / "ref", "--robots", "3", "--duration", "4")
        scenario = (reference / "scenario.toml").read_text()
        for i, (kind, (ep, half, client_cert)) in enumerate(kinds.items()):
            spawn = Spawn(
                domain,
                tmp_path / f"run{i}",
                "--robots", "3", "--duration", "4", "--realtime", "2",
                "--remote", f"2@{HOST}", "--zenoh-connect", endpoint,
                env=env,
            )
            attacker = Attacker(peer_config(ep, half, client_cert), spawn.sim)
            wait_for_text(daemon, f"simulation `{spawn.sim}`: robots", spawn.deadline)
            connected = attacker.connected()
            while spawn.proc.poll() is None and time.monotonic() < spawn.deadline:
                attack(attacker, scenario, marker)
                time.sleep(0.05)
            code = spawn.wait(spawn.deadline)
            attacker.close()
            assert code == 0, f"{kind}: " + spawn.output() + daemon.output()
            assert not marker.exists(), f"{kind}: the attacker's program ran: {marker.read_text()}"
            try:
                assert_same_output(spawn.out, reference)
            except AssertionError as e:
                raise AssertionError(f"{kind}: {e}") from e
            assert attacker.frames == 0, f"{kind}: the peer read {attacker.frames} frames"
            # Only a peer with this pairing's credentials gets a zenoh session at all.
            assert connected == kind.endswith("of this pairing"), kind
            assert processes_mentioning(spawn.sim) == [], kind
    finally:
        daemon.stop()
    log = daemon.output()
    assert daemon.proc.returncode == 0, log
    # What the orchestrator's half could send reached the daemon, which named it and did nothing.
    assert "agent is a command line, which host B does not run" in log, log
    assert "ignored a frame that is not from this run's peer" in log, log
    assert "ignored a control message that is not from this run's peer" in log, log
    assert "ignored a share that is not from this run's peer" in log, log
    assert "ignored a bridge liveliness token" in log, log

"""Co-simulations with Python agents: `orchestrator spawn` with robots left out (`--external`),
their agents started by the test with the command line spawn prints, every process in the test's
own iceoryx2 domain (see `support.Domain`)."""

import itertools
import os
import queue
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Optional

import pytest

from support import (
    ORCHESTRATOR,
    Domain,
    need_binaries,
    printed_command,
    processes_mentioning,
    python_agent,
)

RUN_BUDGET = 120.0
"""Seconds a short run may take on a loaded 2-core machine before a test gives up; a stalled run
ends sooner, by the plant's tick timeout."""

_runs = itertools.count()
_started: list["Process"] = []
"""Every process a test started; `stop_all` ends those still running after the test."""


def deadline_for(tick_timeout: float) -> float:
    """The monotonic deadline of a run whose plant stops on a `tick_timeout` stall."""
    return time.monotonic() + RUN_BUDGET + 3 * tick_timeout


class Process:
    """A process the test started, in its own session, its output collected by threads."""

    def __init__(self, args: list[str], cwd: Path, env: Optional[dict[str, str]] = None) -> None:
        self.args = args
        self.proc = subprocess.Popen(
            args,
            cwd=cwd,
            env={**os.environ, **(env or {})},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.pid = self.proc.pid
        _started.append(self)
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        self.lines: "queue.Queue[Optional[str]]" = queue.Queue()
        self._threads = [
            threading.Thread(
                target=self._pump, args=(self.proc.stdout, self.stdout, True), daemon=True
            ),
            threading.Thread(
                target=self._pump, args=(self.proc.stderr, self.stderr, False), daemon=True
            ),
        ]
        for t in self._threads:
            t.start()

    def _pump(self, stream, sink: list[str], lines: bool) -> None:
        for line in stream:
            sink.append(line)
            if lines:
                self.lines.put(line)
        if lines:
            self.lines.put(None)

    def wait(self, deadline: float) -> int:
        """The exit code, waiting until `deadline`; fails (after killing it) past it."""
        try:
            code = self.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"{self.args[0]} did not end before its deadline:\n{self.output()}")
        for t in self._threads:
            t.join(timeout=5)
        return code

    def signal(self, sig: int) -> None:
        """Sends `sig` to this process."""
        if self.proc.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        """Kills this process's group (the orchestrator's children are in it), if still there."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()

    def stop(self, grace: float = 5.0) -> None:
        """SIGTERM (an orchestrator then stops its run), SIGKILL of the group after `grace`."""
        if self.proc.poll() is None:
            self.signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self.kill()

    def output(self) -> str:
        out, err = "".join(self.stdout), "".join(self.stderr)
        return f"$ {' '.join(self.args)}\n--- stdout\n{out}--- stderr\n{err}"


def stop_all() -> list[str]:
    """Ends every process the test started that still runs, newest first, then whatever still
    names a simulation of the test (an orchestrator's children live in groups of their own);
    returns what had to be ended."""
    ended = []
    sims = []
    while _started:
        p = _started.pop()
        if isinstance(p, Spawn):
            sims.append(p.sim)
        if p.proc.poll() is None:
            ended.append(" ".join(p.args))
            p.stop()
    for sim in sims:
        for line in processes_mentioning(f"--sim {sim} "):
            pid = int(line.split(":", 1)[0])
            ended.append(line)
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    return ended


class Spawn(Process):
    """`orchestrator spawn` with `externals` left out; `commands` are the printed lines."""

    def __init__(
        self,
        domain: Domain,
        out: Path,
        *flags: str,
        externals: tuple[str, ...] = (),
        tick_timeout: float = 2.0,
        bin_dir: Optional[Path] = None,
        env: Optional[dict[str, str]] = None,
    ) -> None:
        need_binaries()
        self.sim = f"pyt{os.getpid()}-{next(_runs)}"
        self.domain = domain
        self.out = out
        self.tick_timeout = tick_timeout
        self.deadline = deadline_for(tick_timeout)
        args = [
            str(ORCHESTRATOR),
            "spawn",
            "--sim",
            self.sim,
            "--out",
            str(out),
            "--tick-timeout",
            str(tick_timeout),
            *flags,
        ]
        if bin_dir is not None:
            args += ["--bin-dir", str(bin_dir)]
        for e in externals:
            args += ["--external", e]
        super().__init__(args, domain.cwd, env)
        self.commands = self._read_commands(len(externals)) if externals else {}

    def _read_commands(self, n: int) -> dict[str, list[str]]:
        """`{"plant" or robot id: command line}` of the `n` processes spawn asks the user to
        start."""
        found: dict[str, list[str]] = {}
        waiting_for: Optional[str] = None
        while len(found) < n:
            try:
                line = self.lines.get(timeout=max(0.0, self.deadline - time.monotonic()))
            except queue.Empty:
                line = None
            if line is None:
                self.kill()
                pytest.fail(f"spawn printed {len(found)} of {n} command lines:\n{self.output()}")
            line = line.strip()
            if waiting_for is not None:
                found[waiting_for] = printed_command(line)
                waiting_for = None
            elif line.startswith("start robot ") and line.endswith(" yourself:"):
                waiting_for = line[len("start robot ") : -len(" yourself:")]
            elif line == "start the plant yourself:":
                waiting_for = "plant"
        return found

    def logged_tick(self) -> Optional[int]:
        """The tick of the last whole row of the run's `trajectory.csv` so far (the plant writes
        it in whole ticks, some tens of kilobytes at a time), None before the first."""
        try:
            text = (self.out / "trajectory.csv").read_text()
        except FileNotFoundError:
            return None
        lines = text[: text.rfind("\n") + 1].splitlines()
        if len(lines) < 2:
            return None
        header = lines[0].split(",")
        return int(lines[-1].split(",")[header.index("tick")])

    def wait_for_tick(self, tick: int) -> None:
        """Waits until the run has logged tick `tick` (so that a test acts at a simulated time,
        not after a wall-clock sleep a loaded machine stretches), until the run's deadline;
        fails if the run ends first."""
        while (self.logged_tick() or -1) < tick:
            if self.proc.poll() is not None:
                pytest.fail(f"the run ended before tick {tick}:\n{self.output()}")
            if time.monotonic() > self.deadline:
                self.kill()
                pytest.fail(f"the run logged no tick {tick} before its deadline:\n{self.output()}")
            time.sleep(0.02)

    def start_plant(self) -> Process:
        """Starts the plant with the printed command line."""
        return Process(self.commands["plant"], self.domain.cwd)

    def start_python(
        self,
        robot: str,
        module: str = "formation_agent.paper",
        script: Optional[Path] = None,
        env: Optional[dict[str, str]] = None,
    ) -> Process:
        """Starts robot `robot`'s agent in Python with the printed arguments (the standard
        agent arguments, from `--sim` on, whatever program the printed line names)."""
        printed = self.commands[robot]
        args = printed[printed.index("--sim") :]
        cmd = (
            [python_agent(args, module)[0], str(script), *args]
            if script
            else python_agent(args, module)
        )
        return Process(cmd, self.domain.cwd, env)

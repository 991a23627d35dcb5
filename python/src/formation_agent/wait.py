"""How an agent waits for the next sample, as `bus_types::wait` (`--wait block|spin|spin-nap:US`).

- block: poll (yielding the CPU) for `BLOCK_SPIN`, then sleep on the event listener of the
  service; every sample is followed by a notification.
- spin: poll, yielding the CPU between polls; no notifications.
- spin-nap:US: like spin for US microseconds, then poll with `NAP` naps.

Every wait calls its idle check at least every `IDLE_CHECK` (stop requests, the plant's
liveness).
"""

import os
import time
from dataclasses import dataclass
from typing import Callable, Optional, TypeVar

import iceoryx2 as iox2

BLOCK_SPIN = 30e-6
"""Seconds a block-mode wait polls before it sleeps on its listener."""
NAP = 50e-6
"""Seconds of a spin-nap wait's nap between polls past its budget."""
IDLE_CHECK = 0.020
"""Seconds between two idle checks of a wait."""
SPINS_PER_CHECK = 64
"""Yields between two clock reads while spinning."""

T = TypeVar("T")


@dataclass(frozen=True)
class WaitMode:
    """A resolved wait mode: `block`, `spin`, or `spin-nap` with its budget in µs."""

    kind: str
    budget_us: int = 0

    @staticmethod
    def parse(text: str) -> "WaitMode":
        """`block`, `spin` or `spin-nap:US`, as the orchestrator passes it."""
        if text in ("block", "spin"):
            return WaitMode(text)
        if text.startswith("spin-nap:"):
            try:
                budget = int(text[len("spin-nap:") :])
            except ValueError:
                budget = -1
            if 0 <= budget <= 0xFFFF_FFFF:
                return WaitMode("spin-nap", budget)
        if text == "auto":
            raise ValueError(
                "a process needs a resolved wait mode (block, spin or spin-nap:US), not auto"
            )
        raise ValueError(f"unknown wait mode `{text}` (known: block, spin, spin-nap:US)")

    def notifies(self) -> bool:
        """Whether samples are followed by notifications (block mode)."""
        return self.kind == "block"

    def __str__(self) -> str:
        return f"spin-nap:{self.budget_us}" if self.kind == "spin-nap" else self.kind


class Waiter:
    """Waits for samples in one mode, on `listener` in block mode."""

    def __init__(self, mode: WaitMode, listener: Optional["iox2.Listener"]) -> None:
        if mode.notifies() and listener is None:
            raise ValueError("block mode needs a listener")
        self.mode = mode
        self.listener = listener
        self._timeout = iox2.Duration.from_secs_f64(IDLE_CHECK)

    def wait(self, poll: Callable[[], Optional[T]], idle: Callable[[], None]) -> T:
        """Calls `poll` until it returns something other than None; `idle` at least every
        `IDLE_CHECK` without a value (its exception ends the wait)."""
        now = time.monotonic
        start = now()
        last_idle = start
        spins = 0
        napping = False
        block = self.mode.notifies()
        budget = self.mode.budget_us * 1e-6
        spin_nap = self.mode.kind == "spin-nap"
        while True:
            v = poll()
            if v is not None:
                return v
            if block:
                if now() - start < BLOCK_SPIN:
                    os.sched_yield()
                    continue
                try:
                    self.listener.timed_wait(self._timeout)
                except iox2.ListenerWaitError as e:
                    # A signal woke the sleep: the idle check below sees a stop request.
                    if "InterruptSignal" not in repr(e):
                        raise
            elif napping:
                time.sleep(NAP)
            else:
                os.sched_yield()
                spins += 1
                if spins % SPINS_PER_CHECK:
                    continue
                if spin_nap:
                    napping = now() - start >= budget
            t = now()
            if t - last_idle >= IDLE_CHECK:
                idle()
                last_idle = t

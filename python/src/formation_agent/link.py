"""The simulated wireless link from a leader to a follower (scenario `[link]`), ported from
`agents::link`: every share arrives `delay_ticks` after it was sent, or is lost.

The bus itself stays lossless and in lockstep; the link is simulated on the follower's side, as a
pure function of the shares sent, so that a Python agent hears exactly what the Rust agent and
the single-process run hear. Whether a share is lost is a seeded hash of
`(seed, leader, follower, sent tick)` (SplitMix64's finalizer, written out as in Rust).

**Missing share** (the project's policy): the follower uses the newest share that has arrived,
whatever its age. Before the first share from its current leader arrives it assumes the leader
at rest with its own heading: `v_i = w_i = 0`, `theta_i = theta_j`.
"""

from collections import deque
from dataclasses import dataclass
from typing import Optional

_MASK = (1 << 64) - 1


@dataclass(frozen=True)
class LinkSettings:
    """The scenario's `[link]` table; the defaults are the paper's perfect link."""

    delay_ticks: int = 0
    """Ticks from a share's sending to its arrival."""
    drop_probability: float = 0.0
    """Probability that a share is lost, in `[0, 1]`."""
    seed: int = 0
    """Seed of the losses."""

    def is_perfect(self) -> bool:
        """The paper's link: no delay, no loss."""
        return self.delay_ticks == 0 and self.drop_probability == 0.0

    def lost(self, leader: int, follower: int, sent: int) -> bool:
        """Whether the share `leader` sent at tick `sent` is lost on its way to `follower`."""
        if self.drop_probability <= 0.0:
            return False
        key = mix(mix(mix(self.seed) ^ leader) ^ ((follower << 32) & _MASK)) ^ sent
        uniform = float(mix(key) >> 11) * (1.0 / float(1 << 53))
        return uniform < self.drop_probability


def mix(x: int) -> int:
    """SplitMix64's finalizer on 64 bits, as `agents::link::mix`."""
    z = (x + 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


@dataclass(frozen=True)
class ReferenceSample:
    """A sample of the formation root's reference at tick `tick` (`agents::ReferenceSample`):
    `x_r, y_r` (m), `theta_r` (rad), `v_r` (m/s), `w_r` (rad/s)."""

    tick: int
    x: float
    y: float
    theta: float
    v: float
    w: float


@dataclass(frozen=True)
class Share:
    """What a robot shares with its followers at a tick: its measured `v`, `w`, `theta`, and
    the newest sample of the root's reference it has (the root's own; a follower relays the
    one it heard last), if any."""

    v: float
    w: float
    theta: float
    reference: Optional[ReferenceSample] = None


@dataclass(frozen=True)
class HeardShare:
    """A share as the follower heard it, and the tick it was sent at."""

    share: Share
    sent: int


class LinkReceiver:
    """The follower's end of its link: the shares in flight and the newest that arrived."""

    def __init__(self, settings: LinkSettings, follower: int) -> None:
        self.settings = settings
        self.follower = follower
        self.leader: Optional[int] = None
        self.in_flight: deque[tuple[int, Share]] = deque()
        self.newest: Optional[HeardShare] = None

    def hear(self, k: int, leader: int, share: Share) -> Optional[HeardShare]:
        """Tick `k`: `leader` sends `share`. The newest share that has arrived by tick `k`, if
        any; a change of leader starts a new link."""
        s = self.settings
        if s.is_perfect():
            self.leader = leader
            return HeardShare(share, k)
        if self.leader != leader:
            self.leader = leader
            self.in_flight.clear()
            self.newest = None
        if not s.lost(leader, self.follower, k):
            self.in_flight.append((k, share))
        while self.in_flight:
            sent, sh = self.in_flight[0]
            if sent + s.delay_ticks > k:
                break
            self.in_flight.popleft()
            self.newest = HeardShare(sh, sent)
        return self.newest

    def receive(
        self, k: int, leader: int, share: Share, own_theta: float
    ) -> tuple[Share, Optional[int]]:
        """`hear`, with the policy for nothing heard applied: the share a follower with heading
        `own_theta` acts on at tick `k`, and the tick it was sent at (None: assumed)."""
        heard = self.hear(k, leader, share)
        if heard is None:
            return Share(0.0, 0.0, own_theta), None
        return heard.share, heard.sent

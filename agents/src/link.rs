//! The wireless link from a leader to a follower, beyond the paper's Assumption 2 (a perfect
//! link): every share arrives a fixed number of ticks after it was sent, or is lost.
//!
//! The bus itself stays lossless and in lockstep; the link is simulated on the follower's side,
//! as a pure function of the shares sent, so that the co-simulation and the single-process run
//! hear exactly the same thing. Whether a share is lost is a seeded hash of
//! `(seed, leader, follower, sent tick)`, not a random stream: any process decides it alone, in
//! any order.
//!
//! **Policy for a missing share** (this project's, the paper has none): the follower uses the
//! newest share that has arrived, whatever its age, and the age is logged (`link.csv`). Before
//! the first share from its current leader arrives (the first `delay` ticks, a join, a new
//! leader after a reassignment, or losses from the start) it assumes the leader at rest with
//! its own heading: `v_i = w_i = 0`, `theta_i = theta_j`.

use std::collections::VecDeque;

use plant::OwnMeasurement;
use serde::{Deserialize, Serialize};

use crate::controller::Share;

/// The link settings of a scenario's `[link]` table (and of `--link-delay`, `--link-drop`,
/// `--seed`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkSettings {
    /// Ticks from a share's sending to its arrival. Default 0 (the paper's same-tick link).
    pub delay_ticks: u64,
    /// Probability that a share is lost, in `[0, 1]`. Default 0.
    pub drop_probability: f64,
    /// Seed of the losses. Default 0.
    pub seed: u64,
}

impl Default for LinkSettings {
    fn default() -> Self {
        Self {
            delay_ticks: 0,
            drop_probability: 0.0,
            seed: 0,
        }
    }
}

impl LinkSettings {
    /// The paper's link: no delay, no loss.
    pub fn is_perfect(&self) -> bool {
        self.delay_ticks == 0 && self.drop_probability == 0.0
    }

    /// Whether the share `leader` sent at tick `sent` is lost on its way to `follower`.
    pub fn lost(&self, leader: u32, follower: u32, sent: u64) -> bool {
        if self.drop_probability <= 0.0 {
            return false;
        }
        let key = mix(mix(mix(self.seed) ^ u64::from(leader)) ^ (u64::from(follower) << 32)) ^ sent;
        let uniform = (mix(key) >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        uniform < self.drop_probability
    }
}

/// SplitMix64's finalizer: a fixed, well-mixed hash of 64 bits (written out so that the losses
/// of a seed never change under a dependency upgrade).
fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A share as the follower heard it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeardShare {
    /// What the leader shared.
    pub share: Share,
    /// The tick it was sent at; its age at tick `k` is `k - sent`.
    pub sent: u64,
}

/// The follower's end of its link: the shares in flight and the newest that arrived.
#[derive(Clone, Debug)]
pub struct LinkReceiver {
    settings: LinkSettings,
    follower: u32,
    leader: Option<u32>,
    in_flight: VecDeque<(u64, Share)>,
    newest: Option<HeardShare>,
}

impl LinkReceiver {
    /// The link of follower `follower`, nothing heard yet.
    pub fn new(settings: LinkSettings, follower: u32) -> Self {
        Self {
            settings,
            follower,
            leader: None,
            in_flight: VecDeque::new(),
            newest: None,
        }
    }

    /// Tick `k`: leader `leader` sends `share` (its measurement at `t_k`). Returns the newest
    /// share that has arrived by tick `k`, if any. A change of leader starts a new link.
    pub fn hear(&mut self, k: u64, leader: u32, share: Share) -> Option<HeardShare> {
        if self.settings.is_perfect() {
            self.leader = Some(leader);
            return Some(HeardShare { share, sent: k });
        }
        if self.leader != Some(leader) {
            self.leader = Some(leader);
            self.in_flight.clear();
            self.newest = None;
        }
        if !self.settings.lost(leader, self.follower, k) {
            self.in_flight.push_back((k, share));
        }
        while let Some(&(sent, share)) = self.in_flight.front() {
            if sent + self.settings.delay_ticks > k {
                break;
            }
            self.in_flight.pop_front();
            self.newest = Some(HeardShare { share, sent });
        }
        self.newest
    }

    /// [`hear`](Self::hear), with the policy for nothing heard applied: the share a follower
    /// whose own measurement is `own` acts on at tick `k`, and the tick it was sent at.
    pub fn receive(
        &mut self,
        k: u64,
        leader: u32,
        share: Share,
        own: &OwnMeasurement,
    ) -> (Share, Option<u64>) {
        match self.hear(k, leader, share) {
            Some(h) => (h.share, Some(h.sent)),
            None => (assumed_share(own), None),
        }
    }
}

/// What a follower that has heard nothing yet assumes of its leader: at rest, with the
/// follower's own heading (see the module's policy).
pub fn assumed_share(own: &OwnMeasurement) -> Share {
    Share {
        v: 0.0,
        w: 0.0,
        theta: own.theta,
        reference: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn share(k: u64) -> Share {
        Share {
            v: k as f64,
            w: 0.5,
            theta: -(k as f64),
            reference: None,
        }
    }

    #[test]
    fn a_perfect_link_hears_every_share_at_once() {
        let mut rx = LinkReceiver::new(LinkSettings::default(), 1);
        for k in 0..100 {
            assert_eq!(
                rx.hear(k, 0, share(k)),
                Some(HeardShare {
                    share: share(k),
                    sent: k
                })
            );
        }
    }

    #[test]
    fn a_delayed_link_hears_each_share_delay_ticks_later() {
        let settings = LinkSettings {
            delay_ticks: 3,
            ..LinkSettings::default()
        };
        let mut rx = LinkReceiver::new(settings, 1);
        for k in 0..3 {
            assert_eq!(rx.hear(k, 0, share(k)), None, "tick {k}: nothing yet");
        }
        for k in 3..50 {
            assert_eq!(rx.hear(k, 0, share(k)).map(|h| h.sent), Some(k - 3));
        }
        // A new leader: a new link, nothing heard for 3 ticks.
        assert_eq!(rx.hear(50, 7, share(50)), None);
        assert_eq!(rx.hear(53, 7, share(53)).map(|h| h.sent), Some(50));
    }

    #[test]
    fn losses_follow_the_probability_and_are_held_with_their_age() {
        let settings = LinkSettings {
            delay_ticks: 0,
            drop_probability: 0.3,
            seed: 42,
        };
        let n = 100_000;
        let lost = (0..n).filter(|k| settings.lost(0, 1, *k)).count();
        let rate = lost as f64 / n as f64;
        assert!((rate - 0.3).abs() < 0.01, "loss rate {rate}");
        // Another follower, seed or leader draws differently.
        let other = |s: LinkSettings, l, f| (0..64).map(|k| s.lost(l, f, k)).collect::<Vec<_>>();
        let base = other(settings, 0, 1);
        assert_ne!(base, other(settings, 0, 2));
        assert_ne!(base, other(settings, 3, 1));
        assert_ne!(
            base,
            other(
                LinkSettings {
                    seed: 43,
                    ..settings
                },
                0,
                1
            )
        );
        // A lost share leaves the newest one heard in place.
        let mut rx = LinkReceiver::new(settings, 1);
        let mut newest = None;
        for k in 0..1000 {
            let heard = rx.hear(k, 0, share(k));
            if !settings.lost(0, 1, k) {
                newest = Some(k);
            }
            assert_eq!(heard.map(|h| h.sent), newest, "tick {k}");
        }
    }

    #[test]
    fn everything_lost_is_never_heard() {
        let settings = LinkSettings {
            drop_probability: 1.0,
            ..LinkSettings::default()
        };
        let mut rx = LinkReceiver::new(settings, 1);
        assert!((0..1000).all(|k| rx.hear(k, 0, share(k)).is_none()));
    }
}

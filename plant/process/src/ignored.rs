//! What the plant does not act on, kept within fixed bounds whatever arrives: the commands it
//! refuses (logged once per sender and reason, the first [`LOGGED_SENDERS`] of them; the rest
//! only counted), and the control messages that wait for the next tick boundary (at most
//! [`DEFERRED_MAX`]; the rest dropped and counted). Every count is said at the end of the run.
//!
//! Any process of the user can publish on the command and control services, and the pid and
//! robot of a command are whatever it claims, so nothing here may grow with what it sends.

use std::collections::HashSet;
use std::mem::Discriminant;

use bus_types::text::count;
use bus_types::{Command, PlantControl, MAX_ROBOTS};
use lockstep::Rejection;

/// Most distinct (robot, pid, reason) triples the plant logs; the commands of any other triple
/// are only counted. Room for the mistakes of a few agents and strays; a flood of claimed pids
/// is said in one line at the end.
pub const LOGGED_SENDERS: usize = 128;

/// Most control messages held for the next tick boundary. The orchestrator sends at most one
/// join or removal per robot between two boundaries (and `RunUntil` is applied at once, not
/// held), so only a stray publisher reaches this.
pub const DEFERRED_MAX: usize = 2 * MAX_ROBOTS;

/// Most control messages the plant names on its stderr as not applied; the rest are counted.
pub const LOGGED_CONTROLS: usize = 128;

/// Why a command was not acted on, as a key: one log line per sender and key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reason {
    /// Another bus schema.
    Schema,
    /// An unknown `kind`.
    UnknownKind,
    /// A hello for an id the run's bus does not hold (`--max-robots`).
    IdTooLarge,
    /// A hello for a robot another process answers for.
    HelloRefused,
    /// Refused by the tick core.
    Core(Discriminant<Rejection>),
}

impl From<&Rejection> for Reason {
    fn from(r: &Rejection) -> Self {
        Reason::Core(std::mem::discriminant(r))
    }
}

/// Commands the plant refused to act on.
#[derive(Default)]
pub struct Rejected {
    /// The (robot, pid, reason) triples logged so far, at most [`LOGGED_SENDERS`].
    seen: HashSet<(u32, u32, Reason)>,
    /// Commands of a logged triple after its first.
    repeats: u64,
    /// Commands of triples past [`LOGGED_SENDERS`].
    unlogged: u64,
    /// Distinct triples among `unlogged`, counted up to [`LOGGED_SENDERS`] more (a bound on
    /// the work, not a figure the report relies on).
    unlogged_triples: HashSet<(u32, u32, Reason)>,
}

impl Rejected {
    /// Notes command `c`, refused for `reason`; `why` says it for the log, and is only called
    /// when the line is written.
    pub fn note(&mut self, c: &Command, reason: Reason, why: impl FnOnce() -> String) {
        let key = (c.robot, c.pid, reason);
        if self.seen.contains(&key) {
            self.repeats += 1;
            return;
        }
        if self.seen.len() >= LOGGED_SENDERS {
            self.unlogged += 1;
            if self.unlogged_triples.len() < LOGGED_SENDERS {
                self.unlogged_triples.insert(key);
            }
            return;
        }
        eprintln!(
            "plant: ignored a command from robot {} (pid {}): {}",
            c.robot,
            c.pid,
            why()
        );
        self.seen.insert(key);
    }

    /// Says how many more were ignored.
    pub fn report(&self) {
        if self.repeats > 0 {
            eprintln!(
                "plant: ignored {} more such commands (logged once each above)",
                self.repeats
            );
        }
        if self.unlogged > 0 {
            let more = if self.unlogged_triples.len() >= LOGGED_SENDERS {
                "at least "
            } else {
                ""
            };
            eprintln!(
                "plant: ignored {} of {more}{} other senders or reasons, not logged: the plant logs the first {LOGGED_SENDERS}",
                count(self.unlogged as usize, "command"),
                self.unlogged_triples.len()
            );
        }
    }
}

/// Control messages read between two tick boundaries, and the log of those not applied.
#[derive(Default)]
pub struct Controls {
    /// Held for the next boundary, at most [`DEFERRED_MAX`].
    deferred: Vec<PlantControl>,
    /// Messages dropped because `deferred` was full.
    dropped: u64,
    /// Lines written about messages not applied.
    logged: usize,
    /// Messages not applied and not named.
    unlogged: u64,
}

impl Controls {
    /// Holds `c` for the next boundary, or drops it (counted) when [`DEFERRED_MAX`] wait.
    pub fn defer(&mut self, c: PlantControl) {
        if self.deferred.len() < DEFERRED_MAX {
            self.deferred.push(c);
        } else {
            self.dropped += 1;
        }
    }

    /// The messages held, in the order they came; the queue is empty afterwards (and holds no
    /// memory: most boundaries have nothing to apply).
    pub fn take(&mut self) -> Vec<PlantControl> {
        std::mem::take(&mut self.deferred)
    }

    /// Names a message not applied, up to [`LOGGED_CONTROLS`] lines; then only counts.
    pub fn not_applied(&mut self, why: impl FnOnce() -> String) {
        if self.logged < LOGGED_CONTROLS {
            eprintln!("plant: {}", why());
            self.logged += 1;
        } else {
            self.unlogged += 1;
        }
    }

    /// Says how many were dropped or not named.
    pub fn report(&self) {
        if self.dropped > 0 {
            eprintln!(
                "plant: dropped {} control messages: more than {DEFERRED_MAX} waited for one tick boundary",
                self.dropped
            );
        }
        if self.unlogged > 0 {
            eprintln!(
                "plant: did not apply {} more control messages (the first {LOGGED_CONTROLS} are named above)",
                self.unlogged
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(robot: u32, pid: u32) -> Command {
        Command {
            robot,
            pid,
            ..Command::default()
        }
    }

    #[test]
    fn each_sender_and_reason_is_logged_once_and_the_log_is_bounded() {
        let mut r = Rejected::default();
        let mut lines = 0;
        for _ in 0..3 {
            r.note(&command(1, 7), Reason::Schema, || {
                lines += 1;
                "why".into()
            });
        }
        assert_eq!((lines, r.repeats), (1, 2));
        for pid in 0..10 * LOGGED_SENDERS as u32 {
            r.note(&command(40, pid), Reason::UnknownKind, || "why".into());
        }
        assert_eq!(r.seen.len(), LOGGED_SENDERS);
        assert_eq!(r.unlogged, 9 * LOGGED_SENDERS as u64 + 1);
        assert_eq!(r.unlogged_triples.len(), LOGGED_SENDERS, "bounded too");
    }

    #[test]
    fn the_control_queue_holds_at_most_its_bound() {
        let mut c = Controls::default();
        for robot in 0..3 * DEFERRED_MAX as u32 {
            c.defer(PlantControl {
                robot,
                ..PlantControl::default()
            });
        }
        let held = c.take();
        assert_eq!(held.len(), DEFERRED_MAX);
        assert_eq!(held[0].robot, 0, "the first ones are kept, in order");
        assert_eq!(c.dropped, 2 * DEFERRED_MAX as u64);
        assert!(c.take().is_empty());
        for _ in 0..LOGGED_CONTROLS + 5 {
            c.not_applied(|| "why".into());
        }
        assert_eq!((c.logged, c.unlogged), (LOGGED_CONTROLS, 5));
    }
}

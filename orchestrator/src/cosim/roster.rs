//! The roster: who is in a running co-simulation as the orchestrator knows it (each robot and the
//! life of its agent: joining, active, leaving, gone), and the rules for changing
//! it: `add-follower` and `remove` requests are checked here before anything is started or sent.
//!
//! **Ids.** A join takes the lowest id that no robot of the run has had in the log: never used,
//! or used by a join that never got in (refused, dropped, failed). Only when all of those are
//! taken does it take the id of the robot that left longest ago, so that an unbounded run with
//! churn never runs out, and a log has two robots of one id only past the run's capacity of
//! them (`spawn --max-robots`).
//! An id is free again only once the process that had it is gone ([`State::Gone`] until then):
//! two agents of one id never run at once.

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

/// Where a robot is in its life.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum State {
    /// In the lockstep.
    Active,
    /// Its agent was started; the plant has not admitted it yet.
    Joining {
        /// The request to answer when it is in.
        nonce: u64,
        /// When the join was requested.
        since: Instant,
    },
    /// Asked to leave; the plant has not removed it yet.
    Leaving {
        /// The request to answer when it is out.
        nonce: u64,
    },
    /// Out of the simulation (it left, or its join was dropped), its agent told to stop and not
    /// yet gone: its id is not free until [`Roster::release`].
    Gone {
        /// Whether the log has its rows (it was in the run).
        logged: bool,
        /// When its agent was told to stop.
        since: Instant,
    },
}

/// One robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    /// Its leader.
    pub leader: Option<u32>,
    /// Its state.
    pub state: State,
}

/// The robots of a running simulation.
#[derive(Debug, Clone)]
pub struct Roster {
    /// Robot ids run from 0 to `capacity - 1` (the bus's frame entries).
    capacity: u32,
    members: BTreeMap<u32, Member>,
    /// Ids of robots that left (their rows are in the log), free again, the oldest first.
    retired: VecDeque<u32>,
}

/// A refused request, with the reason for the user.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub String);

impl Roster {
    /// The robots of a scenario, all active, on a bus of `capacity` robot ids.
    pub fn new(capacity: u32, robots: impl IntoIterator<Item = (u32, Option<u32>)>) -> Self {
        let members: BTreeMap<u32, Member> = robots
            .into_iter()
            .map(|(id, leader)| {
                (
                    id,
                    Member {
                        leader,
                        state: State::Active,
                    },
                )
            })
            .collect();
        Self {
            capacity,
            members,
            retired: VecDeque::new(),
        }
    }

    /// Robot `id`.
    pub fn get(&self, id: u32) -> Option<&Member> {
        self.members.get(&id)
    }

    /// Robot `id`, mutable.
    pub fn get_mut(&mut self, id: u32) -> Option<&mut Member> {
        self.members.get_mut(&id)
    }

    /// Robot `id` is out of the simulation and its agent told to stop (see [`State::Gone`]);
    /// `logged`: the log has its rows. Returns what it was.
    pub fn gone(&mut self, id: u32, logged: bool) -> Option<Member> {
        let m = self.members.get_mut(&id)?;
        let was = *m;
        m.state = State::Gone {
            logged,
            since: Instant::now(),
        };
        Some(was)
    }

    /// Forgets robot `id`, whose process is gone, and frees its id; `logged`: the log has its
    /// rows. Returns what it was.
    pub fn release(&mut self, id: u32, logged: bool) -> Option<Member> {
        let m = self.members.remove(&id)?;
        if logged && !self.retired.contains(&id) {
            self.retired.push_back(id);
        }
        Some(m)
    }

    /// Ids of the active robots.
    pub fn active(&self) -> Vec<u32> {
        self.members
            .iter()
            .filter(|(_, m)| m.state == State::Active)
            .map(|(id, _)| *id)
            .collect()
    }

    /// Ids of the robots (joining or in) that follow `id`.
    pub fn followers_of(&self, id: u32) -> Vec<u32> {
        self.members
            .iter()
            .filter(|(_, m)| {
                m.leader == Some(id) && matches!(m.state, State::Active | State::Joining { .. })
            })
            .map(|(f, _)| *f)
            .collect()
    }

    /// The id a join takes (see the module's rules), if one is free.
    fn free_id(&self) -> Option<u32> {
        let unlogged = (0..self.capacity)
            .find(|id| !self.members.contains_key(id) && !self.retired.contains(id));
        unlogged.or_else(|| self.retired.front().copied())
    }

    /// Checks a join under `leader` and reserves a free id (see the module's rules).
    pub fn add(&mut self, leader: u32, nonce: u64) -> Result<u32, Refused> {
        match self.members.get(&leader) {
            Some(m) if m.state == State::Active => {}
            Some(_) => {
                return Err(Refused(format!(
                    "robot {leader} is joining or leaving; pick an active leader (active: {})",
                    list(&self.active())
                )))
            }
            None => {
                return Err(Refused(format!(
                    "leader {leader} is not a robot of this simulation (active: {})",
                    list(&self.active())
                )))
            }
        }
        let Some(id) = self.free_id() else {
            return Err(Refused(format!(
                "no robot id left: all {} ids (0 to {}) are in the run or on their way out (the simulation holds {} robots; start it with a larger --max-robots)",
                self.capacity,
                self.capacity - 1,
                self.capacity
            )));
        };
        self.retired.retain(|r| *r != id);
        self.members.insert(
            id,
            Member {
                leader: Some(leader),
                state: State::Joining {
                    nonce,
                    since: Instant::now(),
                },
            },
        );
        Ok(id)
    }

    /// Checks the removal of `id`: a robot that leads others is refused unless `reassign`, and
    /// then only if it has a leader of its own to hand them to.
    pub fn check_remove(&self, id: u32, reassign: bool) -> Result<(), Refused> {
        let Some(m) = self.members.get(&id) else {
            return Err(Refused(format!(
                "robot {id} is not in this simulation (active: {})",
                list(&self.active())
            )));
        };
        match m.state {
            State::Active => {}
            State::Joining { .. } | State::Leaving { .. } => {
                return Err(Refused(format!("robot {id} is already joining or leaving")))
            }
            State::Gone { .. } => {
                return Err(Refused(format!(
                    "robot {id} is not in this simulation (active: {})",
                    list(&self.active())
                )))
            }
        }
        if self.active() == [id] {
            return Err(Refused(format!(
                "robot {id} is the last robot of the simulation; stop the run instead (Ctrl-C)"
            )));
        }
        let followers = self.followers_of(id);
        if followers.is_empty() {
            return Ok(());
        }
        if !reassign {
            return Err(Refused(format!(
                "robot {id} leads robot(s) {}: refused; add --reassign to make them follow robot {id}'s own leader",
                list(&followers)
            )));
        }
        if m.leader.is_none() {
            return Err(Refused(format!(
                "robot {id} leads robot(s) {} and has no leader of its own to hand them to",
                list(&followers)
            )));
        }
        Ok(())
    }
}

fn list(ids: &[u32]) -> String {
    let v: Vec<String> = ids.iter().map(u32::to_string).collect();
    v.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The capacity of the runs of these tests: `spawn`'s least default.
    const CAPACITY: u32 = bus_types::services::DEFAULT_ROBOTS;

    fn wedge() -> Roster {
        Roster::new(CAPACITY, [(0, None), (1, Some(0)), (2, Some(0))])
    }

    #[test]
    fn joins_get_the_lowest_free_id_under_an_active_leader() {
        let mut m = wedge();
        assert_eq!(m.add(2, 7), Ok(3));
        assert!(m.add(3, 8).unwrap_err().0.contains("joining or leaving"));
        assert!(m
            .add(9, 8)
            .unwrap_err()
            .0
            .contains("leader 9 is not a robot of this simulation (active: 0, 1, 2)"));
        assert_eq!(m.add(1, 9), Ok(4));
    }

    #[test]
    fn the_id_of_a_join_that_never_got_in_is_free_once_its_agent_is_gone() {
        let mut m = wedge();
        assert_eq!(m.add(0, 1), Ok(3));
        // Dropped by the plant: its agent is told to stop; the id waits for it.
        m.gone(3, false);
        assert!(matches!(
            m.get(3).unwrap().state,
            State::Gone { logged: false, .. }
        ));
        assert_eq!(m.add(0, 2), Ok(4), "not while its agent may still run");
        m.release(3, false);
        assert_eq!(
            m.add(0, 3),
            Ok(3),
            "no rows of it in the log: reused at once"
        );
        assert!(m.check_remove(4, false).is_err(), "joining");
    }

    #[test]
    fn ids_of_robots_that_left_are_reused_only_when_no_other_is_free_oldest_first() {
        let mut m = wedge();
        m.gone(2, true);
        assert_eq!(
            m.check_remove(2, false).unwrap_err().0,
            "robot 2 is not in this simulation (active: 0, 1)"
        );
        assert!(
            m.followers_of(0) == [1],
            "a robot on its way out follows nobody"
        );
        m.release(2, true);
        m.gone(1, true);
        m.release(1, true);
        let mut taken = Vec::new();
        while let Ok(id) = m.add(0, 0) {
            taken.push(id);
        }
        let want: Vec<u32> = (3..CAPACITY).chain([2, 1]).collect();
        assert_eq!(
            taken, want,
            "the never-logged ids, then 2 (left first), then 1"
        );
        assert!(m.add(0, 0).unwrap_err().0.starts_with("no robot id left"));
    }

    /// An unbounded run with churn: a join and a leave, again and again, long past the 64 ids.
    #[test]
    fn churn_never_runs_out_of_ids() {
        let mut m = wedge();
        for round in 0..10 * u64::from(CAPACITY) {
            let id = m
                .add(0, round)
                .unwrap_or_else(|e| panic!("round {round}: {}", e.0));
            m.get_mut(id).unwrap().state = State::Active;
            if round % 3 == 0 {
                // Dropped instead of admitted.
                m.gone(id, false);
                m.release(id, false);
            } else {
                m.gone(id, true);
                m.release(id, true);
            }
        }
        assert_eq!(m.active(), [0, 1, 2]);
    }

    #[test]
    fn removing_a_leader_needs_reassign_and_a_leader_of_its_own() {
        let mut m = wedge();
        assert_eq!(m.check_remove(2, false), Ok(()));
        let e = m.check_remove(0, false).unwrap_err().0;
        assert!(
            e.contains("robot 0 leads robot(s) 1, 2: refused; add --reassign"),
            "{e}"
        );
        assert!(m
            .check_remove(0, true)
            .unwrap_err()
            .0
            .contains("has no leader of its own"));
        assert_eq!(m.add(1, 1), Ok(3));
        m.get_mut(3).unwrap().state = State::Active;
        assert!(m.check_remove(1, false).is_err());
        assert_eq!(m.check_remove(1, true), Ok(()));
        assert!(m
            .check_remove(7, false)
            .unwrap_err()
            .0
            .contains("robot 7 is not in this simulation"));
        let alone = Roster::new(CAPACITY, [(0, None)]);
        assert!(alone
            .check_remove(0, false)
            .unwrap_err()
            .0
            .contains("the last robot"));
    }
}

//! Who is in a running co-simulation, as the orchestrator knows it, and the rules for changing
//! it: `add-follower` and `remove` requests are checked here before anything is started or sent.

use std::collections::BTreeMap;
use std::time::Instant;

use bus_types::MAX_ROBOTS;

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
pub struct Membership {
    members: BTreeMap<u32, Member>,
    next_id: u32,
}

/// A refused request, with the reason for the user.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub String);

impl Membership {
    /// The robots of a scenario, all active.
    pub fn new(robots: impl IntoIterator<Item = (u32, Option<u32>)>) -> Self {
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
        let next_id = members.keys().next_back().map_or(0, |m| m + 1);
        Self { members, next_id }
    }

    /// Robot `id`.
    pub fn get(&self, id: u32) -> Option<&Member> {
        self.members.get(&id)
    }

    /// Robot `id`, mutable.
    pub fn get_mut(&mut self, id: u32) -> Option<&mut Member> {
        self.members.get_mut(&id)
    }

    /// Forgets robot `id`.
    pub fn remove(&mut self, id: u32) -> Option<Member> {
        self.members.remove(&id)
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
            .filter(|(_, m)| m.leader == Some(id) && !matches!(m.state, State::Leaving { .. }))
            .map(|(f, _)| *f)
            .collect()
    }

    /// Checks a join under `leader` and reserves the next free id (ids are never reused, so a
    /// log never has two robots of one id).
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
        let id = self.next_id;
        if id as usize >= MAX_ROBOTS {
            return Err(Refused(format!(
                "no robot id left: a co-simulation holds ids 0 to {} (the bus frame has {MAX_ROBOTS} slots)",
                MAX_ROBOTS - 1
            )));
        }
        self.next_id += 1;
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
        if m.state != State::Active {
            return Err(Refused(format!("robot {id} is already joining or leaving")));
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

    fn wedge() -> Membership {
        Membership::new([(0, None), (1, Some(0)), (2, Some(0))])
    }

    #[test]
    fn joins_get_the_next_free_id_under_an_active_leader() {
        let mut m = wedge();
        assert_eq!(m.add(2, 7), Ok(3));
        assert!(m.add(3, 8).unwrap_err().0.contains("joining or leaving"));
        assert!(m
            .add(9, 8)
            .unwrap_err()
            .0
            .contains("leader 9 is not a robot of this simulation (active: 0, 1, 2)"));
        m.remove(3);
        assert_eq!(m.add(1, 9), Ok(4), "ids are never reused");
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
        m.add(1, 1).unwrap();
        m.get_mut(3).unwrap().state = State::Active;
        assert!(m.check_remove(1, false).is_err());
        assert_eq!(m.check_remove(1, true), Ok(()));
        assert!(m
            .check_remove(7, false)
            .unwrap_err()
            .0
            .contains("robot 7 is not in this simulation"));
        let alone = Membership::new([(0, None)]);
        assert!(alone
            .check_remove(0, false)
            .unwrap_err()
            .0
            .contains("the last robot"));
    }
}

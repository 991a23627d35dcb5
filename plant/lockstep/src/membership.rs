//! Who is in a running simulation, and the rules for changing it at tick boundaries: a follower
//! joins, a robot leaves, a leaving leader's followers are handed to its own leader.
//!
//! The rules (this project's; the paper has a fixed formation):
//! - **Join.** A requested follower is admitted at the first tick boundary after its agent said
//!   hello, with its body at the requested pose or, by default, [`JOIN_BEHIND`] behind its slot,
//!   at rest, with its leader's heading. A join whose leader is gone by then is dropped, and so
//!   is one whose agent said no hello within [`JOIN_TIMEOUT`]. An id in use, pending, or at or
//!   above the id limit is refused.
//! - **Leave.** A robot asked to leave at boundary `k` still takes part in tick `k` and is
//!   removed at boundary `k + 1`. Leaving a pending join cancels it at once. A robot that leads
//!   others may leave only with `reassign` and only if it has a leader itself: its followers then
//!   follow that leader with their separation and bearing unchanged, from tick `k + 1` on; the
//!   frame of tick `k` announces the new leader (`next_leader`), so that a follower over a bus
//!   can subscribe to its share in time.
//! - **Hello.** An agent says hello until it sees itself in a frame; the robots of the start
//!   must all have said hello before tick 0.

use std::time::{Duration, Instant};

use plant::{slot_pose, Friction, Plant, Pose, Slot};

/// How far behind its slot a joining follower starts by default, in m.
pub const JOIN_BEHIND: f64 = 1.0;

/// How long a requested join may wait for its agent's hello before it is dropped.
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(20);

/// A follower that asks to join.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JoinRequest {
    /// Its id (not in use).
    pub robot: u32,
    /// Its leader and desired separation and bearing.
    pub slot: Slot,
    /// Its friction.
    pub friction: Friction,
    /// Its initial pose; `None`: [`JOIN_BEHIND`] behind its slot, with its leader's heading.
    pub pose: Option<Pose>,
}

/// Why a membership request was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// The id of a join is in use, pending, or too large.
    #[error("ignoring a join of robot {robot}: the id is taken or too large")]
    IdTaken {
        /// The id.
        robot: u32,
    },
    /// The robot to remove is not in the simulation.
    #[error("ignoring the removal of robot {robot}: it is not in the simulation")]
    NotActive {
        /// The id.
        robot: u32,
    },
    /// The robot to remove leads others, and they would be left without a leader.
    #[error("ignoring the removal of robot {robot}: its followers would have no leader")]
    Orphans {
        /// The id.
        robot: u32,
    },
}

/// What a leave request did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leave {
    /// The robot was a pending join, now cancelled ([`Change::JoinDropped`] at this boundary).
    JoinCancelled,
    /// The robot takes part in this tick and is removed at the next boundary.
    AtNextBoundary,
}

/// Why a pending join was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DropReason {
    /// Cancelled by a leave request.
    Cancelled,
    /// Its leader is not in the simulation.
    LeaderGone {
        /// The leader.
        leader: u32,
    },
    /// Its agent said no hello within [`JOIN_TIMEOUT`].
    NoHello,
}

impl std::fmt::Display for DropReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DropReason::Cancelled => write!(f, "it was removed before it was admitted"),
            DropReason::LeaderGone { leader } => {
                write!(f, "its leader {leader} is not in the simulation")
            }
            DropReason::NoHello => write!(f, "no hello within {JOIN_TIMEOUT:?}"),
        }
    }
}

/// A change of membership at a tick boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    /// `robot` is in the simulation from this tick on, following `leader`.
    Joined {
        /// The new robot.
        robot: u32,
        /// Its leader.
        leader: u32,
    },
    /// `robot` left; its last tick was the previous one.
    Left {
        /// The robot.
        robot: u32,
    },
    /// `robot`'s pending join was dropped.
    JoinDropped {
        /// The robot.
        robot: u32,
        /// Why.
        reason: DropReason,
    },
    /// `robot` follows `leader` from this tick on (a reassignment).
    Relinked {
        /// The follower.
        robot: u32,
        /// Its new leader.
        leader: u32,
    },
}

#[derive(Clone, Copy, Debug)]
struct PendingJoin {
    request: JoinRequest,
    hello: bool,
    since: Instant,
}

#[derive(Clone, Copy, Debug)]
struct Leaving {
    robot: u32,
    reassign: bool,
    /// The boundary it is removed at.
    at: u64,
}

/// Pending joins and leaves, hellos, and the changes not yet reported.
#[derive(Clone, Debug)]
pub struct Membership {
    id_limit: u32,
    joins: Vec<PendingJoin>,
    leaving: Vec<Leaving>,
    /// Robots not in the plant that said hello since the last boundary.
    hellos: Vec<u32>,
    /// Robots of the start that have not said hello yet.
    awaiting: Vec<u32>,
    changes: Vec<Change>,
}

impl Membership {
    /// The membership of a plant at its start: every robot must say hello; joins take ids below
    /// `id_limit`.
    pub fn new(plant: &Plant, id_limit: u32) -> Self {
        Self {
            id_limit,
            joins: Vec::new(),
            leaving: Vec::new(),
            hellos: Vec::new(),
            awaiting: plant.ids().to_vec(),
            changes: Vec::new(),
        }
    }

    /// The robots of the start that have not said hello yet, ascending.
    pub fn awaiting_hello(&self) -> &[u32] {
        &self.awaiting
    }

    /// Robot `robot`'s agent said hello; returns whether it was news (a robot of the start that
    /// had not said it, or a robot not in the plant that had not said it since the last
    /// boundary). Agents repeat their hello until they see themselves in a frame.
    pub fn hello(&mut self, plant: &Plant, robot: u32) -> bool {
        if let Some(i) = self.awaiting.iter().position(|r| *r == robot) {
            self.awaiting.remove(i);
            return true;
        }
        if plant.robot(robot).is_some() || self.hellos.contains(&robot) {
            return false;
        }
        // Bounded: only ids below the limit are kept.
        if robot >= self.id_limit {
            return false;
        }
        self.hellos.push(robot);
        true
    }

    /// Asks for a follower to join; it is admitted at a boundary after its hello.
    pub fn request_join(
        &mut self,
        plant: &Plant,
        request: JoinRequest,
        now: Instant,
    ) -> Result<(), Refusal> {
        let id = request.robot;
        if id >= self.id_limit
            || plant.robot(id).is_some()
            || self.joins.iter().any(|j| j.request.robot == id)
        {
            return Err(Refusal::IdTaken { robot: id });
        }
        self.joins.push(PendingJoin {
            request,
            hello: self.hellos.contains(&id),
            since: now,
        });
        Ok(())
    }

    /// Asks for `robot` to leave at boundary `k` (see the module's rules).
    pub fn request_leave(
        &mut self,
        plant: &Plant,
        robot: u32,
        reassign: bool,
        k: u64,
    ) -> Result<Leave, Refusal> {
        if let Some(i) = self.joins.iter().position(|j| j.request.robot == robot) {
            self.joins.remove(i);
            self.changes.push(Change::JoinDropped {
                robot,
                reason: DropReason::Cancelled,
            });
            return Ok(Leave::JoinCancelled);
        }
        if plant.robot(robot).is_none() {
            return Err(Refusal::NotActive { robot });
        }
        let leads = plant.followers_of(robot).next().is_some();
        if leads && (!reassign || plant.leader_of(robot).is_none()) {
            return Err(Refusal::Orphans { robot });
        }
        self.leaving.push(Leaving {
            robot,
            reassign,
            at: k + 1,
        });
        Ok(Leave::AtNextBoundary)
    }

    /// The leader a follower of `leader` will sense from tick `k + 1` on.
    pub fn next_leader(&self, plant: &Plant, leader: u32, k: u64) -> u32 {
        let handed_on = self
            .leaving
            .iter()
            .any(|l| l.robot == leader && l.reassign && l.at == k + 1);
        match plant.leader_of(leader) {
            Some(own) if handed_on => own,
            _ => leader,
        }
    }

    /// Applies, at boundary `k`, the leaves that are due and the joins that can be admitted,
    /// and returns every change since the last boundary, in order. `now` is the driver's clock,
    /// for [`JOIN_TIMEOUT`].
    pub fn boundary(&mut self, plant: &mut Plant, k: u64, now: Instant) -> Vec<Change> {
        self.apply_leaving(plant, k);
        self.admit_joins(plant, now);
        std::mem::take(&mut self.changes)
    }

    fn apply_leaving(&mut self, plant: &mut Plant, k: u64) {
        let mut i = 0;
        while i < self.leaving.len() {
            if self.leaving[i].at > k {
                i += 1;
                continue;
            }
            let l = self.leaving.remove(i);
            if let (true, Some(own)) = (l.reassign, plant.leader_of(l.robot)) {
                let followers: Vec<u32> = plant.followers_of(l.robot).collect();
                for f in followers {
                    let old = plant.robot(f).and_then(|r| r.slot).expect("a follower");
                    plant.set_slot(f, Some(Slot { leader: own, ..old }));
                    self.changes.push(Change::Relinked {
                        robot: f,
                        leader: own,
                    });
                }
            }
            plant.remove_robot(l.robot);
            self.changes.push(Change::Left { robot: l.robot });
        }
    }

    fn admit_joins(&mut self, plant: &mut Plant, now: Instant) {
        for id in std::mem::take(&mut self.hellos) {
            if let Some(j) = self.joins.iter_mut().find(|j| j.request.robot == id) {
                j.hello = true;
            }
        }
        let d = plant.params().body.front_offset;
        let joins = std::mem::take(&mut self.joins);
        for j in joins {
            let r = j.request;
            let leader = plant.robot(r.slot.leader).map(|l| l.body.state);
            match (j.hello, leader) {
                (true, Some(ls)) => {
                    let pose = r.pose.unwrap_or_else(|| {
                        let lp = Pose {
                            x: ls.x,
                            y: ls.y,
                            theta: ls.theta,
                        };
                        slot_pose(&lp, r.slot.separation, r.slot.bearing, d, JOIN_BEHIND)
                    });
                    plant.add_robot(r.robot, pose, r.friction, Some(r.slot));
                    self.changes.push(Change::Joined {
                        robot: r.robot,
                        leader: r.slot.leader,
                    });
                }
                (_, None) => self.changes.push(Change::JoinDropped {
                    robot: r.robot,
                    reason: DropReason::LeaderGone {
                        leader: r.slot.leader,
                    },
                }),
                (false, _) if now.saturating_duration_since(j.since) > JOIN_TIMEOUT => {
                    self.changes.push(Change::JoinDropped {
                        robot: r.robot,
                        reason: DropReason::NoHello,
                    })
                }
                (false, _) => self.joins.push(j),
            }
        }
    }
}

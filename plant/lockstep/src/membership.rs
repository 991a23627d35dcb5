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
//! - **Owner.** The process (by pid) whose hello for a robot is heard first answers for it: the
//!   robot's owner, from its first hello (a robot of the start) or its admission (a joiner)
//!   until it leaves. A join that names its agent's pid is owned by that process only, so that
//!   a hello of another (a stray, or a dropped joiner of the same id still on its way out) cannot
//!   take it. A hello for the robot from another process is refused
//!   ([`Hello::Refused`]), and so are its commands (the tick core checks them). Once the robot
//!   has left, its id has no owner and may join again, with a new one.

use std::collections::BTreeMap;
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
    /// The pid of the process started to answer for it: only its hello admits the robot.
    /// `None`: the first hello heard.
    pub agent: Option<u32>,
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
    /// The robot to remove is leaving already.
    #[error("ignoring the removal of robot {robot}: it is leaving already")]
    AlreadyLeaving {
        /// The id.
        robot: u32,
    },
    /// The robot to remove leads others, and they would be left without a leader.
    #[error("ignoring the removal of robot {robot}: its followers would have no leader")]
    Orphans {
        /// The id.
        robot: u32,
    },
    /// The join's pose or slot is out of the plant's sanity bounds (see
    /// [`plant::SanityLimits::check_start`]).
    #[error("ignoring a join of robot {robot}: its start is out of the sanity bounds ({why:?})")]
    BadStart {
        /// The id.
        robot: u32,
        /// What is wrong.
        why: plant::BadStart,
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
    /// The pose it would start at by default, behind its leader, is out of the sanity bounds.
    OutOfBounds,
}

impl std::fmt::Display for DropReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DropReason::Cancelled => write!(f, "it was removed before it was admitted"),
            DropReason::LeaderGone { leader } => {
                write!(f, "its leader {leader} is not in the simulation")
            }
            DropReason::NoHello => write!(f, "no hello within {JOIN_TIMEOUT:?}"),
            DropReason::OutOfBounds => write!(
                f,
                "its start behind its leader would be beyond plant.sanity.max_distance"
            ),
        }
    }
}

/// What a hello did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hello {
    /// News: a robot of the start that had not said it, or a robot not in the plant that had
    /// not said it since the last boundary. Its sender now answers for the robot (it owns it, or
    /// will own it when it is admitted).
    News,
    /// A repeat from the process already heard for this robot.
    Repeat,
    /// Another process answers for this robot (or said hello for it first): refused.
    Refused {
        /// The pid of the process heard first.
        owner: u32,
    },
    /// An id at or above the id limit: not kept.
    OutOfRange,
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
    /// The pid of its first hello.
    hello: Option<u32>,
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
    /// Robots not in the plant that said hello since the last boundary, with the pid of the
    /// first hello of each (at most one entry per id below the limit).
    hellos: Vec<(u32, u32)>,
    /// Robots of the start that have not said hello yet.
    awaiting: Vec<u32>,
    /// The pid that answers for each robot in the plant, by robot id.
    owners: BTreeMap<u32, u32>,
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
            owners: BTreeMap::new(),
            changes: Vec::new(),
        }
    }

    /// The robots of the start that have not said hello yet, ascending.
    pub fn awaiting_hello(&self) -> &[u32] {
        &self.awaiting
    }

    /// The pid that answers for robot `robot` (see the module's rules), if it has one.
    pub fn owner(&self, robot: u32) -> Option<u32> {
        self.owners.get(&robot).copied()
    }

    /// Process `pid` said hello for robot `robot`. Agents repeat their hello until they see
    /// themselves in a frame; the first process heard for a robot answers for it.
    pub fn hello(&mut self, plant: &Plant, robot: u32, pid: u32) -> Hello {
        let heard = |first: u32| {
            if first == pid {
                Hello::Repeat
            } else {
                Hello::Refused { owner: first }
            }
        };
        if let Some(&owner) = self.owners.get(&robot) {
            return heard(owner);
        }
        if let Some(i) = self.awaiting.iter().position(|r| *r == robot) {
            self.awaiting.remove(i);
            self.owners.insert(robot, pid);
            return Hello::News;
        }
        if plant.robot(robot).is_some() {
            // In the plant without an owner: a runner that says no hellos (in-process).
            return Hello::Repeat;
        }
        if let Some(j) = self.joins.iter_mut().find(|j| j.request.robot == robot) {
            return match (j.hello, j.request.agent) {
                (Some(first), _) => heard(first),
                (None, Some(agent)) if agent != pid => Hello::Refused { owner: agent },
                (None, _) => {
                    j.hello = Some(pid);
                    Hello::News
                }
            };
        }
        if let Some(&(_, first)) = self.hellos.iter().find(|(r, _)| *r == robot) {
            return heard(first);
        }
        // Bounded: only ids below the limit are kept, one entry each.
        if robot >= self.id_limit {
            return Hello::OutOfRange;
        }
        self.hellos.push((robot, pid));
        Hello::News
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
        // The numbers come off the bus: checked as a scenario robot's are.
        plant
            .params()
            .sanity
            .check_start(request.pose.as_ref(), Some(&request.slot))
            .map_err(|why| Refusal::BadStart { robot: id, why })?;
        self.joins.push(PendingJoin {
            request,
            hello: self
                .hellos
                .iter()
                .find(|(r, pid)| *r == id && request.agent.is_none_or(|a| a == *pid))
                .map(|(_, pid)| *pid),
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
        if self.leaving.iter().any(|l| l.robot == robot) {
            return Err(Refusal::AlreadyLeaving { robot });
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
            self.owners.remove(&l.robot);
            self.changes.push(Change::Left { robot: l.robot });
        }
    }

    fn admit_joins(&mut self, plant: &mut Plant, now: Instant) {
        for (id, pid) in std::mem::take(&mut self.hellos) {
            if let Some(j) = self.joins.iter_mut().find(|j| j.request.robot == id) {
                if j.request.agent.is_none_or(|a| a == pid) {
                    j.hello.get_or_insert(pid);
                }
            }
        }
        let d = plant.params().body.front_offset;
        let sanity = plant.params().sanity;
        let joins = std::mem::take(&mut self.joins);
        for j in joins {
            let r = j.request;
            let leader = plant.robot(r.slot.leader).map(|l| l.body.state);
            match (j.hello, leader) {
                (Some(pid), Some(ls)) => {
                    let pose = r.pose.unwrap_or_else(|| {
                        let lp = Pose {
                            x: ls.x,
                            y: ls.y,
                            theta: ls.theta,
                        };
                        slot_pose(&lp, r.slot.separation, r.slot.bearing, d, JOIN_BEHIND)
                    });
                    // Its distance, that is: the heading is its leader's, unwrapped as it is.
                    let at = Pose { theta: 0.0, ..pose };
                    if sanity.check_start(Some(&at), None).is_err() {
                        self.changes.push(Change::JoinDropped {
                            robot: r.robot,
                            reason: DropReason::OutOfBounds,
                        });
                        continue;
                    }
                    plant.add_robot(r.robot, pose, r.friction, Some(r.slot));
                    self.owners.insert(r.robot, pid);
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
                (None, _) if now.saturating_duration_since(j.since) > JOIN_TIMEOUT => {
                    self.changes.push(Change::JoinDropped {
                        robot: r.robot,
                        reason: DropReason::NoHello,
                    })
                }
                (None, _) => self.joins.push(j),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::{PlantConfig, PlantParams, PlantRobotConfig};

    const T0: Duration = Duration::ZERO;

    fn slot(leader: u32) -> Slot {
        Slot {
            leader,
            separation: 2.0,
            bearing: 120f64.to_radians(),
        }
    }

    fn friction() -> Friction {
        Friction {
            mu1: 0.1,
            mu2: 0.2,
            mu3: 0.3,
            mu4: 0.4,
        }
    }

    /// Robot 0 leads 1, 1 leads 2 (a column), all at rest.
    fn column() -> Plant {
        column_with(PlantParams::default())
    }

    /// [`column`] with `params`.
    fn column_with(params: PlantParams) -> Plant {
        let robot = |id: u32, leader: Option<u32>| PlantRobotConfig {
            id,
            pose: Pose {
                x: -3.0 * id as f64,
                y: 0.0,
                theta: 0.25,
            },
            friction: friction(),
            slot: leader.map(slot),
        };
        PlantConfig {
            step: 0.001,
            last_tick: None,
            params,
            robots: vec![robot(0, None), robot(1, Some(0)), robot(2, Some(1))],
        }
        .plant()
    }

    fn join(robot: u32, leader: u32) -> JoinRequest {
        JoinRequest {
            robot,
            slot: slot(leader),
            friction: friction(),
            pose: None,
            agent: None,
        }
    }

    struct Run {
        plant: Plant,
        members: Membership,
        start: Instant,
    }

    impl Run {
        fn new() -> Self {
            let plant = column();
            let members = Membership::new(&plant, 64);
            Self {
                plant,
                members,
                start: Instant::now(),
            }
        }

        fn boundary(&mut self, k: u64, after: Duration) -> Vec<Change> {
            self.members
                .boundary(&mut self.plant, k, self.start + after)
        }

        fn request_join(&mut self, r: JoinRequest) -> Result<(), Refusal> {
            self.members.request_join(&self.plant, r, self.start)
        }

        /// A hello of robot `robot`'s own agent (pid `1000 + robot`); whether it was news.
        fn hello(&mut self, robot: u32) -> bool {
            self.hello_from(robot, 1000 + robot) == Hello::News
        }

        fn hello_from(&mut self, robot: u32, pid: u32) -> Hello {
            self.members.hello(&self.plant, robot, pid)
        }

        fn leave(&mut self, robot: u32, reassign: bool, k: u64) -> Result<Leave, Refusal> {
            self.members.request_leave(&self.plant, robot, reassign, k)
        }
    }

    #[test]
    fn every_robot_of_the_start_must_say_hello_once() {
        let mut run = Run::new();
        assert_eq!(run.members.awaiting_hello(), [0, 1, 2]);
        assert!(run.hello(1));
        assert!(!run.hello(1), "a repeated hello is no news");
        assert_eq!(run.members.awaiting_hello(), [0, 2]);
        assert!(run.hello(0) && run.hello(2));
        assert!(run.members.awaiting_hello().is_empty());
        assert!(!run.hello(2), "an active robot's hello is no news");
    }

    #[test]
    fn a_join_is_admitted_at_the_first_boundary_after_its_hello() {
        let mut run = Run::new();
        run.request_join(join(3, 2)).unwrap();
        assert_eq!(run.boundary(10, T0), [], "no hello yet: still pending");
        assert!(run.plant.robot(3).is_none());
        assert!(run.hello(3));
        assert!(!run.hello(3), "repeated until admitted, recorded once");
        assert_eq!(
            run.boundary(11, T0),
            [Change::Joined {
                robot: 3,
                leader: 2
            }]
        );
        assert_eq!(run.plant.ids(), [0, 1, 2, 3]);
        assert_eq!(run.plant.robot(3).unwrap().slot, Some(slot(2)));
    }

    #[test]
    fn a_hello_before_the_request_counts() {
        let mut run = Run::new();
        assert!(run.hello(5));
        run.request_join(join(5, 0)).unwrap();
        assert_eq!(
            run.boundary(1, T0),
            [Change::Joined {
                robot: 5,
                leader: 0
            }]
        );
    }

    #[test]
    fn a_joiner_starts_behind_its_slot_with_its_leaders_heading_unless_a_pose_is_given() {
        let mut run = Run::new();
        let d = run.plant.params().body.front_offset;
        let leader = run.plant.robot(2).unwrap().body.state;
        run.request_join(join(3, 2)).unwrap();
        let pose = Pose {
            x: 7.0,
            y: -1.0,
            theta: 0.5,
        };
        run.request_join(JoinRequest {
            pose: Some(pose),
            ..join(4, 0)
        })
        .unwrap();
        run.hello(3);
        run.hello(4);
        run.boundary(1, T0);
        let want = slot_pose(
            &Pose {
                x: leader.x,
                y: leader.y,
                theta: leader.theta,
            },
            2.0,
            120f64.to_radians(),
            d,
            JOIN_BEHIND,
        );
        let got = run.plant.robot(3).unwrap().body.state;
        assert_eq!((got.x, got.y, got.theta), (want.x, want.y, want.theta));
        assert_eq!((got.v, got.w), (0.0, 0.0), "at rest");
        let got = run.plant.robot(4).unwrap().body.state;
        assert_eq!((got.x, got.y, got.theta), (7.0, -1.0, 0.5));
    }

    #[test]
    fn a_join_whose_leader_is_gone_is_dropped() {
        let mut run = Run::new();
        run.request_join(join(3, 9)).unwrap();
        run.hello(3);
        assert_eq!(
            run.boundary(1, T0),
            [Change::JoinDropped {
                robot: 3,
                reason: DropReason::LeaderGone { leader: 9 }
            }]
        );
        assert!(run.plant.robot(3).is_none());
    }

    #[test]
    fn a_join_out_of_the_sanity_bounds_is_refused_or_dropped() {
        let mut run = Run::new();
        let far = JoinRequest {
            pose: Some(Pose {
                x: 1e10,
                y: 0.0,
                theta: 0.0,
            }),
            ..join(3, 0)
        };
        assert!(matches!(
            run.request_join(far),
            Err(Refusal::BadStart {
                robot: 3,
                why: plant::BadStart::TooFar { .. }
            })
        ));
        let nan = JoinRequest {
            slot: Slot {
                separation: f64::NAN,
                ..slot(0)
            },
            ..join(3, 0)
        };
        assert!(matches!(
            run.request_join(nan),
            Err(Refusal::BadStart { robot: 3, .. })
        ));
        assert_eq!(run.boundary(1, T0), [], "nothing pending");

        // A separation within the bounds whose default start, behind the leader, is not.
        let mut params = PlantParams::default();
        params.sanity.max_distance = 10.0;
        run.plant = column_with(params);
        run.members = Membership::new(&run.plant, 64);
        let behind = JoinRequest {
            slot: Slot {
                separation: 9.0,
                ..slot(2)
            },
            ..join(4, 2)
        };
        run.request_join(behind).unwrap();
        run.hello(4);
        assert_eq!(
            run.boundary(2, T0),
            [Change::JoinDropped {
                robot: 4,
                reason: DropReason::OutOfBounds
            }]
        );
        assert!(run.plant.robot(4).is_none());
    }

    #[test]
    fn a_join_without_a_hello_is_dropped_after_the_join_timeout_only() {
        let mut run = Run::new();
        run.request_join(join(3, 0)).unwrap();
        assert_eq!(run.boundary(1, JOIN_TIMEOUT), []);
        assert_eq!(
            run.boundary(2, JOIN_TIMEOUT + Duration::from_millis(1)),
            [Change::JoinDropped {
                robot: 3,
                reason: DropReason::NoHello
            }]
        );
        assert_eq!(run.boundary(3, JOIN_TIMEOUT * 2), [], "reported once");
    }

    #[test]
    fn a_join_of_an_id_in_use_pending_or_too_large_is_refused() {
        let mut run = Run::new();
        assert_eq!(
            run.request_join(join(2, 0)),
            Err(Refusal::IdTaken { robot: 2 })
        );
        run.request_join(join(3, 0)).unwrap();
        assert_eq!(
            run.request_join(join(3, 1)),
            Err(Refusal::IdTaken { robot: 3 })
        );
        assert_eq!(
            run.request_join(join(64, 0)),
            Err(Refusal::IdTaken { robot: 64 })
        );
        assert!(!run.hello(64), "hellos beyond the id limit are not kept");
    }

    #[test]
    fn an_id_of_a_dropped_join_can_be_requested_again() {
        let mut run = Run::new();
        run.request_join(join(3, 9)).unwrap();
        run.hello(3);
        run.boundary(1, T0);
        run.request_join(join(3, 0)).unwrap();
        run.hello(3);
        assert_eq!(
            run.boundary(2, T0),
            [Change::Joined {
                robot: 3,
                leader: 0
            }]
        );
    }

    #[test]
    fn a_robot_asked_to_leave_takes_part_in_the_tick_and_is_removed_at_the_next_boundary() {
        let mut run = Run::new();
        assert_eq!(run.leave(2, false, 7), Ok(Leave::AtNextBoundary));
        assert_eq!(run.members.next_leader(&run.plant, 1, 7), 1);
        assert_eq!(run.boundary(7, T0), []);
        assert!(run.plant.robot(2).is_some(), "still in tick 7");
        assert_eq!(run.boundary(8, T0), [Change::Left { robot: 2 }]);
        assert_eq!(run.plant.ids(), [0, 1]);
    }

    #[test]
    fn a_second_removal_of_a_leaving_robot_is_refused() {
        let mut run = Run::new();
        run.leave(2, false, 7).unwrap();
        assert_eq!(
            run.leave(2, false, 7),
            Err(Refusal::AlreadyLeaving { robot: 2 })
        );
        assert_eq!(run.boundary(8, T0), [Change::Left { robot: 2 }]);
        assert_eq!(run.leave(2, false, 8), Err(Refusal::NotActive { robot: 2 }));
    }

    #[test]
    fn removing_a_pending_join_cancels_it() {
        let mut run = Run::new();
        run.request_join(join(3, 0)).unwrap();
        assert_eq!(run.leave(3, false, 4), Ok(Leave::JoinCancelled));
        run.hello(3);
        assert_eq!(
            run.boundary(4, T0),
            [Change::JoinDropped {
                robot: 3,
                reason: DropReason::Cancelled
            }]
        );
        assert!(run.plant.robot(3).is_none());
    }

    #[test]
    fn a_leader_leaves_only_with_reassign_and_a_leader_of_its_own() {
        let mut run = Run::new();
        assert_eq!(run.leave(1, false, 3), Err(Refusal::Orphans { robot: 1 }));
        assert_eq!(run.leave(0, true, 3), Err(Refusal::Orphans { robot: 0 }));
        assert!(run.plant.robot(0).is_some() && run.plant.robot(1).is_some());
    }

    #[test]
    fn a_reassignment_is_announced_one_tick_ahead_and_keeps_the_slot() {
        let mut run = Run::new();
        run.leave(1, true, 3).unwrap();
        assert_eq!(
            run.members.next_leader(&run.plant, 1, 3),
            0,
            "frame 3 tells robot 2 its next leader"
        );
        assert_eq!(run.members.next_leader(&run.plant, 1, 2), 1);
        assert_eq!(run.boundary(3, T0), []);
        assert_eq!(
            run.boundary(4, T0),
            [
                Change::Relinked {
                    robot: 2,
                    leader: 0
                },
                Change::Left { robot: 1 }
            ]
        );
        assert_eq!(
            run.plant.robot(2).unwrap().slot,
            Some(Slot {
                leader: 0,
                ..slot(1)
            })
        );
    }

    #[test]
    fn a_join_behind_a_robot_that_leaves_at_the_same_boundary_is_dropped() {
        // The race of a join request and its leader's removal: leaves go first.
        let mut run = Run::new();
        run.leave(2, false, 5).unwrap();
        run.request_join(join(3, 2)).unwrap();
        run.hello(3);
        assert_eq!(
            run.boundary(5, T0),
            [Change::Joined {
                robot: 3,
                leader: 2
            }],
            "at boundary 5 robot 2 is still in"
        );
        assert_eq!(
            run.leave(2, false, 5),
            Err(Refusal::AlreadyLeaving { robot: 2 })
        );
        let mut run = Run::new();
        run.leave(2, false, 5).unwrap();
        run.boundary(5, T0);
        run.request_join(join(3, 2)).unwrap();
        run.hello(3);
        assert_eq!(
            run.boundary(6, T0),
            [
                Change::Left { robot: 2 },
                Change::JoinDropped {
                    robot: 3,
                    reason: DropReason::LeaderGone { leader: 2 }
                }
            ]
        );
    }

    #[test]
    fn the_first_process_heard_for_a_robot_owns_it_and_another_is_refused() {
        let mut run = Run::new();
        assert_eq!(run.hello_from(0, 100), Hello::News);
        assert_eq!(run.hello_from(0, 200), Hello::Refused { owner: 100 });
        assert_eq!(run.hello_from(0, 100), Hello::Repeat);
        assert_eq!(run.members.owner(0), Some(100));
        assert_eq!(
            run.members.awaiting_hello(),
            [1, 2],
            "the refused hello counts for nothing"
        );
        assert_eq!(run.members.owner(1), None);
        assert_eq!(run.hello_from(64, 100), Hello::OutOfRange);
    }

    #[test]
    fn a_joiner_is_owned_by_the_process_of_its_first_hello() {
        let mut run = Run::new();
        run.request_join(join(3, 0)).unwrap();
        assert_eq!(run.hello_from(3, 300), Hello::News);
        assert_eq!(run.hello_from(3, 400), Hello::Refused { owner: 300 });
        assert_eq!(run.boundary(1, T0).len(), 1);
        assert_eq!(run.members.owner(3), Some(300));
        assert_eq!(run.hello_from(3, 400), Hello::Refused { owner: 300 });
        // A hello before its request, and one pending over several boundaries.
        assert_eq!(run.hello_from(5, 500), Hello::News);
        assert_eq!(run.hello_from(5, 600), Hello::Refused { owner: 500 });
        run.request_join(join(5, 0)).unwrap();
        run.request_join(join(6, 9)).unwrap();
        assert_eq!(run.hello_from(6, 600), Hello::News);
        assert_eq!(run.boundary(2, T0).len(), 2, "5 joins, 6 is dropped");
        assert_eq!(run.members.owner(5), Some(500));
        assert_eq!(run.members.owner(6), None, "a dropped join owns nothing");
        run.request_join(join(7, 9)).unwrap();
        run.members.joins[0].hello = Some(700);
        assert_eq!(run.hello_from(7, 701), Hello::Refused { owner: 700 });
    }

    #[test]
    fn an_id_that_left_can_join_again_with_a_new_owner() {
        let mut run = Run::new();
        run.hello(2);
        assert_eq!(run.members.owner(2), Some(1002));
        run.leave(2, false, 7).unwrap();
        assert_eq!(run.boundary(8, T0), [Change::Left { robot: 2 }]);
        assert_eq!(run.members.owner(2), None);
        run.request_join(join(2, 0)).unwrap();
        assert_eq!(run.hello_from(2, 999), Hello::News);
        assert_eq!(
            run.boundary(9, T0),
            [Change::Joined {
                robot: 2,
                leader: 0
            }]
        );
        assert_eq!(run.members.owner(2), Some(999));
        let r = run.plant.robot(2).unwrap();
        assert_eq!(r.slot, Some(slot(0)));
        assert_eq!(
            (r.body.state.v, r.body.state.w),
            (0.0, 0.0),
            "a new body, at rest"
        );
    }

    #[test]
    fn a_join_that_names_its_agent_is_admitted_by_that_process_only() {
        let mut run = Run::new();
        // A hello of another process for the id, before the request and after it.
        assert_eq!(run.hello_from(3, 666), Hello::News);
        run.request_join(JoinRequest {
            agent: Some(300),
            ..join(3, 0)
        })
        .unwrap();
        assert_eq!(run.hello_from(3, 667), Hello::Refused { owner: 300 });
        assert_eq!(run.boundary(1, T0), [], "no hello of its agent yet");
        assert_eq!(run.hello_from(3, 300), Hello::News);
        assert_eq!(run.hello_from(3, 300), Hello::Repeat);
        assert_eq!(run.boundary(2, T0).len(), 1);
        assert_eq!(run.members.owner(3), Some(300));
        // Its agent's hello before the request counts.
        assert_eq!(run.hello_from(4, 400), Hello::News);
        run.request_join(JoinRequest {
            agent: Some(400),
            ..join(4, 0)
        })
        .unwrap();
        assert_eq!(run.boundary(3, T0).len(), 1);
        assert_eq!(run.members.owner(4), Some(400));
    }
}

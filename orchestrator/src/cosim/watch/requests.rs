//! The requests of `add-follower` and `remove`, and the plant's membership events that answer
//! them: a join starts the new robot's agent and asks the plant to admit it; a removal asks the
//! plant to take the robot out; each is answered when the plant's event says it happened (or
//! that it did not).

use bus_types::codes::{ControlKind, EventKind, ReplyStatus, RequestKind};
use bus_types::{GroupJoin, JoinSlot, PlantControl, PlantEvent, Reply, Request, NO_ROBOT};
use scenario::generated_friction;

use super::Watch;
use crate::cosim::children::{ChildProcess, Role};
use crate::cosim::roster::{Member, State};
use crate::cosim::simbus::SimBus;

impl Watch<'_> {
    /// Cancels the join of robot `id`, whose agent is gone (killed or dead), and answers its
    /// tool.
    pub(super) fn cancel_join(&mut self, id: u32, nonce: u64, why: &str) {
        self.release(id, false);
        self.refuse_join(id, nonce, why);
    }

    /// Cancels the join of robot `id` handed to a group's process that runs on: its id stays
    /// taken until that process is gone ([`State::Gone`]), so that no other agent is started
    /// for an id the group may still say hello for.
    pub(super) fn cancel_group_join(&mut self, id: u32, nonce: u64, why: &str) {
        self.roster.gone(id, false);
        self.refuse_join(id, nonce, why);
    }

    /// Tells the plant to drop robot `id`'s join and its tool that it did not join.
    fn refuse_join(&mut self, id: u32, nonce: u64, why: &str) {
        let _ = self.bus.send(PlantControl {
            kind: ControlKind::RemoveRobot.as_u32(),
            robot: id,
            ..PlantControl::default()
        });
        self.bus.reply(Reply::new(
            nonce,
            ReplyStatus::Failed,
            id,
            self.status.tick,
            &format!("robot {id} did not join: {why}"),
        ));
    }

    /// Robot `id` is out of the simulation (`logged`: the log has its rows). An agent still
    /// running for it is told to stop (`terminate`, else it stops by itself; a group's process
    /// runs on for its other robots, its frame entry for `id` inactive) and its id waits for it
    /// to exit ([`State::Gone`], see `reap`); without one, the id is free at once. Returns what
    /// it was.
    pub(super) fn retire(
        &mut self,
        id: u32,
        logged: bool,
        terminate: bool,
        agents: &[ChildProcess],
    ) -> Option<Member> {
        match agents.iter().find(|a| a.runs(id)) {
            Some(a) => {
                if terminate && a.robots().len() == 1 {
                    a.signal(libc::SIGTERM);
                    a.signal(libc::SIGCONT);
                }
                self.roster.gone(id, logged)
            }
            None => self.release(id, logged),
        }
    }

    /// Robot `id`'s process is gone: frees what was made for it (its share services) and its
    /// id. Returns what it was.
    pub(super) fn release(&mut self, id: u32, logged: bool) -> Option<Member> {
        self.bus.remove_share(id);
        self.roster.release(id, logged)
    }

    /// A membership change the plant made at a tick boundary.
    pub(super) fn on_event(&mut self, e: &PlantEvent, agents: &[ChildProcess]) {
        let pid_of = |id: u32| {
            agents
                .iter()
                .find(|a| a.runs(id))
                .map_or("external".to_string(), |a| match a.host() {
                    Some(h) => format!("{} on host {h}", a.pid()),
                    None => a.pid().to_string(),
                })
        };
        match EventKind::try_from(e.kind) {
            Ok(EventKind::Joined) => {
                if let Some(m) = self.roster.get_mut(e.robot) {
                    if let State::Joining { nonce, .. } = m.state {
                        m.state = State::Active;
                        let text = format!(
                            "robot {} (pid {}) joined at tick {}, following robot {}",
                            e.robot,
                            pid_of(e.robot),
                            e.tick,
                            e.leader
                        );
                        eprintln!("orchestrator: {text}");
                        self.bus.reply(Reply::new(
                            nonce,
                            ReplyStatus::Done,
                            e.robot,
                            e.tick,
                            &text,
                        ));
                    }
                }
            }
            Ok(EventKind::JoinDropped) => {
                if let Some(State::Joining { nonce, .. }) =
                    self.roster.get(e.robot).map(|m| m.state)
                {
                    eprintln!(
                        "orchestrator: the plant dropped robot {}'s join; stopping its agent (pid {}), the run goes on",
                        e.robot,
                        pid_of(e.robot)
                    );
                    self.retire(e.robot, false, true, agents);
                    self.bus.reply(Reply::new(
                        nonce,
                        ReplyStatus::Failed,
                        e.robot,
                        e.tick,
                        &format!("robot {} did not join: the plant dropped it", e.robot),
                    ));
                }
            }
            Ok(EventKind::Left) => {
                let text = format!(
                    "robot {} left the simulation after tick {}",
                    e.robot,
                    e.tick.saturating_sub(1)
                );
                eprintln!("orchestrator: {text}");
                // Its agent saw its slot empty and exits by itself.
                if let Some(State::Leaving { nonce }) =
                    self.retire(e.robot, true, false, agents).map(|m| m.state)
                {
                    self.bus
                        .reply(Reply::new(nonce, ReplyStatus::Done, e.robot, e.tick, &text));
                }
            }
            Ok(EventKind::Relinked) => {
                eprintln!(
                    "orchestrator: robot {} follows robot {} from tick {} on",
                    e.robot, e.leader, e.tick
                );
                if let Some(m) = self.roster.get_mut(e.robot) {
                    m.leader = Some(e.leader);
                }
            }
            Err(unknown) => eprintln!("orchestrator: {unknown}"),
        }
    }

    /// A request of `add-follower` or `remove`.
    pub(super) fn on_request(&mut self, r: &Request, agents: &mut Vec<ChildProcess>) {
        let refuse = |bus: &SimBus, text: String| {
            bus.reply(Reply::new(
                r.nonce,
                ReplyStatus::Refused,
                NO_ROBOT,
                0,
                &text,
            ));
        };
        match RequestKind::try_from(r.kind) {
            Ok(RequestKind::AddFollower) => {
                // Checked as a robot of the scenario is, by the same function.
                let pose = (r.has_pose != 0).then_some(scenario::PoseSpec {
                    x: r.pose[0],
                    y: r.pose[1],
                    theta_deg: r.pose[2],
                });
                let slot = Some((r.separation_m, r.bearing_deg));
                if let Some(h) = r.host().filter(|h| !self.hosts.has(h)) {
                    return refuse(
                        self.bus,
                        format!(
                            "no host {h} in this simulation (its hosts: {})",
                            match self.hosts.names() {
                                n if n.is_empty() => "none, every robot runs here".to_string(),
                                n => n.join(", "),
                            }
                        ),
                    );
                }
                let group = match r.into_group() {
                    Some(g) => match self.host_of(g, r, agents) {
                        Ok(i) => Some(i),
                        Err(why) => return refuse(self.bus, why),
                    },
                    None => None,
                };
                let sanity = &self.scenario.plant.sanity;
                if let Err(e) = scenario::check_start(sanity, pose.as_ref(), slot) {
                    return refuse(self.bus, format!("the new follower's {e}"));
                }
                let id = match self.roster.add(r.leader, r.nonce) {
                    Ok(id) => id,
                    Err(e) => return refuse(self.bus, e.0),
                };
                // A joiner of its own process needs a place among the processes the bus admits.
                let here = agents
                    .iter_mut()
                    .filter(|a| a.host().is_none())
                    .filter_map(|a| a.poll().is_none().then_some(()))
                    .count() as u32;
                if group.is_none() && r.host().is_none() && here >= self.bus.capacity.agents {
                    self.release(id, false);
                    return refuse(
                        self.bus,
                        format!(
                            "no room for another agent process: the simulation admits {} at once, {here} running (spawn --join-processes); join into a running group's process with --into-group, or start the run with a larger --join-processes",
                            self.bus.capacity.agents
                        ),
                    );
                }
                let started = match group {
                    Some(i) => self.hand_to_group(id, r, &mut agents[i]),
                    None => self.start_joiner(id, r, agents),
                };
                if let Err(e) = started {
                    self.release(id, false);
                    // Said here in full too: the reply holds REPLY_TEXT bytes, a long PATH more.
                    let why = format!("robot {id} did not join: {e:#}");
                    eprintln!("orchestrator: {why}");
                    self.bus.reply(Reply::new(
                        r.nonce,
                        ReplyStatus::Failed,
                        id,
                        self.status.tick,
                        &why,
                    ));
                }
            }
            Ok(RequestKind::Remove) => {
                let reassign = r.reassign != 0;
                if let Err(e) = self.roster.check_remove(r.robot, reassign) {
                    return refuse(self.bus, e.0);
                }
                if let Some(m) = self.roster.get_mut(r.robot) {
                    m.state = State::Leaving { nonce: r.nonce };
                }
                let _ = self.bus.send(PlantControl {
                    kind: ControlKind::RemoveRobot.as_u32(),
                    robot: r.robot,
                    reassign: reassign as u32,
                    ..PlantControl::default()
                });
            }
            Err(unknown) => refuse(self.bus, unknown.to_string()),
        }
    }

    /// Creates the new robot's share service, starts its agent and tells the plant.
    fn start_joiner(
        &mut self,
        id: u32,
        r: &Request,
        agents: &mut Vec<ChildProcess>,
    ) -> anyhow::Result<()> {
        self.bus.add_share(id)?;
        let own = r.command().map(|command| scenario::AgentCommand {
            command,
            program: None,
            env: Default::default(),
            dir: None,
        });
        let join = JoinSlot {
            leader: r.leader,
            separation_m: r.separation_m,
            bearing_deg: r.bearing_deg,
        };
        let child = match r.host() {
            // On another host `command` holds the name of a program that host declares.
            Some(h) => {
                let program = r.command().and_then(|c| c.into_iter().next());
                self.hosts.start_joiner(&h, id, join, program)?
            }
            None => ChildProcess::spawn(
                Role::Robot(id),
                self.launcher.agent(id, Some(join), own.as_ref()),
                self.launcher.cpu,
            )?,
        };
        eprintln!(
            "orchestrator: starting {} to follow robot {} at {} m, {} deg",
            child.whom(),
            r.leader,
            r.separation_m,
            r.bearing_deg
        );
        if let Err(e) = self.add_robot(id, r, child.pid()) {
            let mut child = child;
            child.kill();
            return Err(e.into());
        }
        agents.push(child);
        Ok(())
    }

    /// The index among `agents` of the process that is to host the joiner of `r`
    /// (`--into-group g`): a running group of the built-in agent on this host that runs robot
    /// `g`, which is in the run. Else why not, for the tool.
    fn host_of(&self, g: u32, r: &Request, agents: &[ChildProcess]) -> Result<usize, String> {
        let refused = |why: String| format!("--into-group {g}: {why}");
        if r.command().is_some() || r.host().is_some() {
            return Err(refused(
                "a joiner in a group runs the group's built-in agent: no --command, --host or --program".into(),
            ));
        }
        let active = self.roster.active();
        if !active.contains(&g) {
            return Err(refused(format!(
                "robot {g} is not running in this simulation (active: {})",
                list(&active)
            )));
        }
        let Some(i) = agents.iter().position(|a| a.runs(g)) else {
            return Err(refused(format!(
                "robot {g} runs in an external process (spawn --external), which this orchestrator cannot hand a robot"
            )));
        };
        let a = &agents[i];
        if let Some(h) = a.host() {
            return Err(refused(format!(
                "robot {g} runs on host {h}; only a group of this host's processes can take a joiner"
            )));
        }
        if !a.is_local_group() {
            return Err(refused(format!(
                "robot {g} runs alone in its process, not in a group (spawn --robots-per-agent, a scenario's [[groups]])"
            )));
        }
        if a.robots().iter().any(|id| self.launcher.has_own_agent(*id)) {
            return Err(refused(format!(
                "robot {g}'s group runs its own agent program, not the built-in agent; only a group of the built-in agent can take a joiner"
            )));
        }
        Ok(i)
    }

    /// Creates the new robot's share service, tells the plant, which admits it on the hello of
    /// the group's process `group`, and hands it to that process. The plant first: should the
    /// hand-over fail, the plant's join is cancelled and the group never heard of the robot, so
    /// its id is free at once.
    fn hand_to_group(
        &mut self,
        id: u32,
        r: &Request,
        group: &mut ChildProcess,
    ) -> anyhow::Result<()> {
        self.bus.add_share(id)?;
        let pid = group.pid();
        self.add_robot(id, r, pid)?;
        let handed = self.bus.send_group_join(GroupJoin {
            pid,
            robot: id,
            leader: r.leader,
            _pad: 0,
            separation_m: r.separation_m,
            bearing_deg: r.bearing_deg,
        });
        if let Err(e) = handed {
            let _ = self.bus.send(PlantControl {
                kind: ControlKind::RemoveRobot.as_u32(),
                robot: id,
                ..PlantControl::default()
            });
            return Err(e.into());
        }
        eprintln!(
            "orchestrator: handing robot {id} to {} to follow robot {} at {} m, {} deg",
            group.whom(),
            r.leader,
            r.separation_m,
            r.bearing_deg
        );
        group.host_robot(id);
        Ok(())
    }

    /// Asks the plant to admit robot `id`, the joiner of `r`, on a hello of process `pid`.
    fn add_robot(&self, id: u32, r: &Request, pid: u32) -> Result<(), bus_types::BusError> {
        let f = generated_friction(self.scenario.friction_seed, id);
        self.bus.send(PlantControl {
            kind: ControlKind::AddRobot.as_u32(),
            robot: id,
            leader: r.leader,
            separation_m: r.separation_m,
            bearing_rad: r.bearing_deg.to_radians(),
            has_pose: r.has_pose,
            pose: [r.pose[0], r.pose[1], r.pose[2].to_radians()],
            friction: f.to_array(),
            // Only this process's hello admits the robot: not a stray's, nor that of an
            // earlier agent of this id on its way out.
            pid,
            ..PlantControl::default()
        })
    }

    /// Answers every request still waiting.
    pub(super) fn answer_pending(&mut self, why: &str) {
        for r in std::mem::take(&mut self.queued) {
            self.bus.reply(Reply::new(
                r.nonce,
                ReplyStatus::Failed,
                NO_ROBOT,
                self.status.tick,
                why,
            ));
        }
        for id in 0..self.bus.capacity.robots {
            let nonce = match self.roster.get(id).map(|m| m.state) {
                Some(State::Joining { nonce, .. }) | Some(State::Leaving { nonce }) => nonce,
                _ => continue,
            };
            self.bus.reply(Reply::new(
                nonce,
                ReplyStatus::Failed,
                id,
                self.status.tick,
                why,
            ));
        }
    }
}

fn list(ids: &[u32]) -> String {
    let v: Vec<String> = ids.iter().map(u32::to_string).collect();
    v.join(", ")
}

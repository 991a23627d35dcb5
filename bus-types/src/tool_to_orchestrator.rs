//! Tool to orchestrator: `orchestrator add-follower` and `orchestrator remove` asking the running
//! orchestrator for a join or a removal.

use iceoryx2::prelude::ZeroCopySend;

/// A tool (`orchestrator add-follower`, `orchestrator remove`) to the running orchestrator.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Request")]
pub struct Request {
    /// Matches the reply to the request.
    pub nonce: u64,
    /// A [`RequestKind`](crate::codes::RequestKind).
    pub kind: u32,
    /// REMOVE: the robot.
    pub robot: u32,
    /// ADD_FOLLOWER: the leader.
    pub leader: u32,
    /// ADD_FOLLOWER: 1 if `pose` is given.
    pub has_pose: u32,
    /// ADD_FOLLOWER: desired separation, in m.
    pub separation_m: f64,
    /// ADD_FOLLOWER: desired bearing, in **degrees**.
    pub bearing_deg: f64,
    /// ADD_FOLLOWER: initial `x, y` (m) and `theta` (**degrees**).
    pub pose: [f64; 3],
    /// REMOVE: 1 to hand the robot's followers to its leader.
    pub reassign: u32,
    /// ADD_FOLLOWER: length of `command`, 0 for the built-in agent.
    pub command_len: u32,
    /// ADD_FOLLOWER: a robot of the running group whose process is to host the joiner
    /// (`--into-group`), [`NO_ROBOT`](crate::NO_ROBOT) for a process of its own.
    pub into_group: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// ADD_FOLLOWER: the joiner's own agent process, its program and arguments each ended by a
    /// NUL byte, UTF-8.
    pub command: [u8; REQUEST_COMMAND],
    /// ADD_FOLLOWER: the host whose daemon runs the joiner's agent (robots on other hosts:
    /// docs/hosts.md), UTF-8, NUL-padded; all zeros for the orchestrator's own host.
    pub host: [u8; REQUEST_HOST],
}

impl Default for Request {
    fn default() -> Self {
        Self {
            nonce: 0,
            kind: 0,
            robot: 0,
            leader: 0,
            has_pose: 0,
            separation_m: 0.0,
            bearing_deg: 0.0,
            pose: [0.0; 3],
            reassign: 0,
            command_len: 0,
            into_group: crate::NO_ROBOT,
            _pad: 0,
            command: [0; REQUEST_COMMAND],
            host: [0; REQUEST_HOST],
        }
    }
}

/// Longest agent command of a [`Request`], in bytes.
pub const REQUEST_COMMAND: usize = 1024;

/// Longest host name of a [`Request`], in bytes.
pub const REQUEST_HOST: usize = 32;

impl Request {
    /// Sets the joiner's agent command; `None` if it does not fit in [`REQUEST_COMMAND`] bytes
    /// or an argument holds a NUL byte.
    pub fn with_command(mut self, argv: &[String]) -> Option<Self> {
        let mut at = 0;
        for a in argv {
            let b = a.as_bytes();
            if b.contains(&0) || at + b.len() + 1 > REQUEST_COMMAND {
                return None;
            }
            self.command[at..at + b.len()].copy_from_slice(b);
            at += b.len() + 1;
        }
        self.command_len = at as u32;
        Some(self)
    }

    /// Sets the host that runs the joiner's agent; `None` if the name does not fit in
    /// [`REQUEST_HOST`] bytes or holds a NUL byte.
    pub fn with_host(mut self, host: &str) -> Option<Self> {
        let b = host.as_bytes();
        if b.len() > REQUEST_HOST || b.contains(&0) {
            return None;
        }
        self.host = [0; REQUEST_HOST];
        self.host[..b.len()].copy_from_slice(b);
        Some(self)
    }

    /// The group whose process is to host the joiner (`--into-group`): one of its robots.
    pub fn into_group(&self) -> Option<u32> {
        (self.into_group != crate::NO_ROBOT).then_some(self.into_group)
    }

    /// The host that runs the joiner's agent, if another than the orchestrator's (and readable).
    pub fn host(&self) -> Option<String> {
        let n = self
            .host
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(REQUEST_HOST);
        let text = std::str::from_utf8(&self.host[..n]).ok()?;
        (!text.is_empty()).then(|| text.to_string())
    }

    /// The joiner's agent command, if one was given (and is readable).
    pub fn command(&self) -> Option<Vec<String>> {
        let n = (self.command_len as usize).min(REQUEST_COMMAND);
        if n == 0 {
            return None;
        }
        let text = std::str::from_utf8(&self.command[..n]).ok()?;
        Some(
            text.strip_suffix('\0')?
                .split('\0')
                .map(str::to_string)
                .collect(),
        )
    }
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<Request>() == 80 + REQUEST_COMMAND + REQUEST_HOST);

//! Orchestrator to plant: membership changes to apply at a tick boundary, and the end of a run.

use iceoryx2::prelude::ZeroCopySend;

/// Orchestrator to plant.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::PlantControl")]
pub struct PlantControl {
    /// A [`ControlKind`](crate::codes::ControlKind).
    pub kind: u32,
    /// The robot of ADD_ROBOT / REMOVE_ROBOT.
    pub robot: u32,
    /// Tick argument of RUN_UNTIL.
    pub tick: u64,
    /// ADD_ROBOT: the leader.
    pub leader: u32,
    /// ADD_ROBOT: 1 if `pose` is given, else the plant starts the body 1 m behind its slot.
    pub has_pose: u32,
    /// ADD_ROBOT: desired separation `l_d`, in m.
    pub separation_m: f64,
    /// ADD_ROBOT: desired bearing `psi_d`, in rad.
    pub bearing_rad: f64,
    /// ADD_ROBOT: initial `x, y` (m) and `theta` (rad) when `has_pose`.
    pub pose: [f64; 3],
    /// ADD_ROBOT: friction `mu1..mu4`.
    pub friction: [f64; 4],
    /// REMOVE_ROBOT: 1 to hand the robot's followers to its leader.
    pub reassign: u32,
    /// ADD_ROBOT: the process id of the agent started for the robot: only its hello admits the
    /// robot (0: the first hello heard).
    pub pid: u32,
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<PlantControl>() == 104);

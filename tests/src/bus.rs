//! The iceoryx2 bus as the tests see it: what a simulation left on it, and the sweep of what dead
//! processes left.

use crate::BUS_PREFIX;

/// Removes what dead processes left on the bus (creating a node does that).
pub fn sweep_dead_nodes() {
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    if let Ok(node) = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
    {
        let _ = node.try_cleanup_dead_nodes();
    }
}

/// Every iceoryx2 service and node of simulation `sim` that still exists.
pub fn bus_leftovers(sim: &str) -> Vec<String> {
    use iceoryx2::node::NodeView as _;
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    let prefix = format!("{BUS_PREFIX}/{sim}/");
    let config = Config::global_config();
    let mut left = Vec::new();
    let _ = ipc::Service::list(config, |s| {
        let name = s.static_details.name().as_str().to_string();
        if name.starts_with(&prefix) {
            left.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    });
    let _ = Node::<ipc::Service>::list(config, |n| {
        let name = match &n {
            NodeState::Alive(v) => v.details().as_ref().map(|d| d.name().as_str().to_string()),
            NodeState::Dead(v) => v.details().as_ref().map(|d| d.name().as_str().to_string()),
            _ => None,
        };
        if let Some(name) = name.filter(|n| n.starts_with(&prefix)) {
            left.push(format!("node {name}"));
        }
        CallbackProgression::Continue
    });
    left
}

/// Waits until simulation `sim` publishes a measurement frame (its plant has had every agent's
/// hello and runs ticks), at most `deadline`, and returns the frame's tick: a test sees a run
/// under way, even one whose log (written in whole chunks of ticks) shows nothing yet. It reads
/// as the view does, an observer the run does not wait for.
pub fn wait_for_a_frame(sim: &str, deadline: std::time::Duration) -> u64 {
    use bus_types::services::Access;
    use bus_types::{Bus, ServiceNames};
    let what = format!("a measurement frame of simulation `{sim}`");
    let bus = Bus::new(ServiceNames::new(sim), "test-observer").expect("a node on the bus");
    let frames = crate::wait_until(&what, deadline, || bus.measurements(Access::Open).ok());
    let rx = frames
        .subscriber_builder()
        .create()
        .expect("a subscriber of the measurements");
    crate::wait_until(&what, deadline, || {
        rx.receive().ok().flatten().map(|f| f.user_header().tick)
    })
}

/// Sends `c` alone as one commands sample (a slice of one), as an agent of one robot does.
pub fn send_command(
    tx: &iceoryx2::port::publisher::Publisher<
        iceoryx2::prelude::ipc::Service,
        [bus_types::Command],
        (),
    >,
    c: bus_types::Command,
) {
    tx.loan_slice_uninit(1)
        .expect("a commands sample")
        .write_from_slice(&[c])
        .send()
        .expect("a command sent");
}

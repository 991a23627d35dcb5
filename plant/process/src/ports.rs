//! The plant process's ports on the bus.

use anyhow::{anyhow, Context as _};
use bus_types::codes::{EventKind, Phase};
use bus_types::outbox::SliceOutbox;
use bus_types::services::port_error;
use bus_types::services::{Access, CommandService, Event, FrameService, PubSub};
use bus_types::wait::Waiter;
use bus_types::PlantEvent;
use bus_types::{Bus, Command, FrameHeader, PlantControl, PlantStatus, RobotMeasurement, WaitMode};
use iceoryx2::node::NodeView as _;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, CallbackProgression, Node, NodeState, PortFactory as _};

/// The pid of the process whose publisher `service` has, if it can be found.
fn publisher_pid(bus: &Bus, service: &FrameService) -> Option<u32> {
    let mut node = None;
    service.dynamic_config().list_publishers(|p| {
        node = Some(p.node_id);
        CallbackProgression::Stop
    });
    let node = node?;
    let mut pid = None;
    let _ = Node::<ipc::Service>::list(bus.node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if *view.id() == node {
                pid = view
                    .details()
                    .as_ref()
                    .map(|d| d.process_id().value() as u32);
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// Every port the plant uses, opened on services the orchestrator created.
pub struct Ports {
    pub commands: CommandService,
    _services: (FrameService, PubSub<PlantEvent>, Vec<Event>),
    frames: SliceOutbox<RobotMeasurement, FrameHeader>,
    pub command_rx: Subscriber<ipc::Service, [Command], ()>,
    pub command_wait: Waiter,
    pub control_rx: Subscriber<ipc::Service, PlantControl, ()>,
    pub control_wait: Waiter,
    status_tx: Publisher<ipc::Service, PlantStatus, ()>,
    event_tx: Publisher<ipc::Service, PlantEvent, ()>,
}

impl Ports {
    /// The plant's ports on `bus`, for frames of `max_robots` entries.
    pub fn open(bus: &Bus, wait: WaitMode, max_robots: u32) -> anyhow::Result<Self> {
        let measurements = bus.measurements(Access::Open)?;
        let measurements_event = bus.measurements_event(Access::Open)?;
        let commands = bus.commands(Access::Open)?;
        let commands_event = bus.commands_event(Access::Open)?;
        let control = bus.control(Access::Open)?;
        let control_event = bus.control_event(Access::Open)?;
        let status = bus.status(Access::Open)?;
        let events = bus.events(Access::Open)?;
        // First of all the plant's ports, and before any log file is opened: a second plant on a
        // running simulation stops here, having touched nothing of the run.
        let frames = measurements
            .publisher_builder()
            .initial_max_slice_len(max_robots as usize)
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => {
                    let sim = bus.names.sim();
                    let pid = publisher_pid(bus, &measurements)
                        .map_or_else(String::new, |p| format!(" (pid {p})"));
                    anyhow!(
                        "simulation `{sim}` already has a plant{pid}: a second plant cannot publish its measurements; it exits without touching the run (to run another simulation, give it its own --sim)"
                    )
                }
                e => anyhow::Error::from(port_error(e)).context("cannot create the measurement publisher"),
            })?;
        let frames =
            SliceOutbox::new(frames, &measurements_event, wait, &bus.names.measurements())?;
        let command_rx = commands
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the command subscriber")?;
        let command_listener = match wait {
            WaitMode::Block => Some(
                commands_event
                    .listener_builder()
                    .create()
                    .map_err(port_error)
                    .context("cannot create the command listener")?,
            ),
            WaitMode::Spin | WaitMode::SpinNap { .. } => None,
        };
        let control_rx = control
            .subscriber_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the control subscriber")?;
        let control_listener = control_event
            .listener_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the control listener")?;
        let status_tx = status
            .publisher_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the status publisher")?;
        let event_tx = events
            .publisher_builder()
            .create()
            .map_err(port_error)
            .context("cannot create the event publisher")?;
        Ok(Self {
            commands,
            _services: (
                measurements,
                events,
                vec![measurements_event, commands_event, control_event],
            ),
            frames,
            command_rx,
            command_wait: Waiter::new(wait, command_listener),
            control_rx,
            control_wait: Waiter::new(WaitMode::Block, Some(control_listener)),
            status_tx,
            event_tx,
        })
    }

    /// Publishes where the run is. Advisory: a full or missing orchestrator must not stop the
    /// physics, so failures are ignored.
    pub fn status(&self, tick: u64, phase: Phase, robot: u32, active: usize) {
        let _ = self.status_tx.send_copy(PlantStatus {
            tick,
            phase: phase.as_u32(),
            robot,
            active_robots: active as u32,
            ..PlantStatus::default()
        });
    }

    /// Publishes the numerical fault that stopped the run.
    pub fn fault(&self, f: &plant::NumericalFault, active: usize) {
        let _ = self.status_tx.send_copy(PlantStatus {
            tick: f.tick,
            phase: Phase::Failed.as_u32(),
            robot: f.robot,
            active_robots: active as u32,
            fault_quantity: f.quantity.code(),
            fault_value: f.value,
            fault_bound: f.bound.unwrap_or(f64::NAN),
        });
    }

    /// Publishes a membership change.
    pub fn event(&self, kind: EventKind, robot: u32, tick: u64, leader: u32) {
        let _ = self.event_tx.send_copy(PlantEvent {
            kind: kind.as_u32(),
            robot,
            tick,
            leader,
            _pad: 0,
        });
    }

    /// Publishes a frame, `header` and one entry per robot id, and, in block mode, wakes the
    /// agents.
    pub fn publish(&self, header: FrameHeader, entries: &[RobotMeasurement]) -> anyhow::Result<()> {
        Ok(self.frames.send(header, entries)?)
    }
}

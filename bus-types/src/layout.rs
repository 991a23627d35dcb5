//! The wire described from the Rust types themselves, for programs written in other languages:
//! every payload field by field (offsets by `offset_of!`, sizes by `size_of`), every constant and
//! code, every service with its limits, every node name.
//!
//! `tests/protocol_files.rs` renders this description, with the doc comments of the source
//! files, into the tables of `docs/protocol.md` and into `include/formation_bus.h`.
//!
//! Each payload's fields are listed once, in a `wire_struct!` call below. The listing is checked
//! at compile time: its struct pattern names every field without `..` (a field added to a struct
//! but not to its list fails to compile), and the listed fields must tile the struct, each one
//! starting where the one before ends and the last one ending at `size_of` (the payloads have no
//! implicit padding, so a field left out would leave a gap).

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::{
    AgentExit, BridgeExit, CommandKind, ControlKind, EventKind, OrchestratorExit, Phase, PlantExit,
    ReplyStatus, RequestKind,
};
use crate::names::ServiceNames;
use crate::orchestrator_to_agent::{
    BEARING_DEG_FLAG, LEADER_FLAG, ROBOT_FLAG, SCENARIO_FLAG, SEPARATION_FLAG, SIM_FLAG, WAIT_FLAG,
};
use crate::services::{Qos, DEFAULT_ROBOTS, MAX_TOOLS, MAX_VIEWERS, SCHEMA_KEY, SYSTEM_NODES};
use crate::{
    Command, FrameHeader, GroupJoin, PlantControl, PlantEvent, PlantStatus, Reply, Request,
    RobotMeasurement, Share, FRAME_STOP, HAS_ADAPTATION, HAS_E, HAS_VC, NO_ROBOT, NO_TICK,
    REPLY_TEXT, REQUEST_COMMAND, REQUEST_HOST,
};
use crate::{MAX_ROBOTS, SCHEMA_VERSION};

/// The element type of a field, in C terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Element {
    /// `uint8_t`.
    U8,
    /// `uint32_t`.
    U32,
    /// `uint64_t`.
    U64,
    /// `double` (IEEE 754 binary64).
    F64,
    /// A payload struct of this crate, by its Rust name.
    Struct(&'static str),
}

impl Element {
    /// The C type, with `prefix` before the name of a struct.
    pub fn c_name(self, prefix: &str) -> String {
        match self {
            Element::U8 => "uint8_t".into(),
            Element::U32 => "uint32_t".into(),
            Element::U64 => "uint64_t".into(),
            Element::F64 => "double".into(),
            Element::Struct(name) => format!("{prefix}{name}"),
        }
    }
}

/// How a field is stored: an element, or a one-dimensional array of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CType {
    /// The element.
    pub element: Element,
    /// The array length, if an array.
    pub len: Option<usize>,
}

/// A type that can be a field of a payload.
pub trait Wire {
    /// Its C type.
    const C: CType;
}

macro_rules! wire_scalar {
    ($($t:ty => $e:ident),+) => {
        $(impl Wire for $t {
            const C: CType = CType { element: Element::$e, len: None };
        })+
    };
}
wire_scalar!(u8 => U8, u32 => U32, u64 => U64, f64 => F64);

impl<T: Wire, const N: usize> Wire for [T; N] {
    const C: CType = {
        assert!(T::C.len.is_none(), "arrays of arrays are not on the wire");
        CType {
            element: T::C.element,
            len: Some(N),
        }
    };
}

/// One field of a payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Its Rust (and C) name.
    pub name: &'static str,
    /// Its C type.
    pub c: CType,
    /// The constant that its array length is, e.g. `MAX_ROBOTS`.
    pub len_name: Option<&'static str>,
    /// Its offset from the start of the payload, in bytes.
    pub offset: usize,
    /// Its size, in bytes.
    pub size: usize,
}

/// A payload whose fields are described.
pub trait WireStruct: Wire {
    /// Its Rust (and, with a prefix, C) name.
    const NAME: &'static str;
    /// Its fields, in memory order.
    const FIELDS: &'static [Field];
}

/// The size of the field that `get` reads.
pub const fn size_of_field<S, F>(_get: fn(&S) -> &F) -> usize {
    core::mem::size_of::<F>()
}

/// The C type of the field that `get` reads.
pub const fn c_type_of_field<S, F: Wire>(_get: fn(&S) -> &F) -> CType {
    F::C
}

/// Whether `fields` cover `0..size` exactly, in order, without gaps or overlaps.
pub const fn tiles(fields: &[Field], size: usize) -> bool {
    let mut end = 0;
    let mut i = 0;
    while i < fields.len() {
        if fields[i].offset != end {
            return false;
        }
        end += fields[i].size;
        i += 1;
    }
    end == size
}

/// Describes struct `$ty` from the list of its fields, each optionally with the constant its
/// array length is (`robots[MAX_ROBOTS]`), checked at compile time against the struct.
macro_rules! wire_struct {
    ($ty:ident { $($f:ident $([$len:ident])?),+ $(,)? }) => {
        impl Wire for $ty {
            const C: CType = CType { element: Element::Struct(stringify!($ty)), len: None };
        }

        impl WireStruct for $ty {
            const NAME: &'static str = stringify!($ty);
            const FIELDS: &'static [Field] = &[$(Field {
                name: stringify!($f),
                c: c_type_of_field(|s: &$ty| &s.$f),
                len_name: wire_struct!(@len $($len)?),
                offset: core::mem::offset_of!($ty, $f),
                size: size_of_field(|s: &$ty| &s.$f),
            }),+];
        }

        const _: () = {
            assert!(
                tiles(<$ty as WireStruct>::FIELDS, core::mem::size_of::<$ty>()),
                concat!("the fields listed for ", stringify!($ty), " do not tile it")
            );
            $($(assert!(
                matches!(c_type_of_field(|s: &$ty| &s.$f).len, Some(n) if n == $len),
                concat!(stringify!($ty), "::", stringify!($f), " is not ", stringify!($len), " long")
            );)?)+
        };

        // Names every field: a field of the struct missing from the list fails to compile.
        const _: fn(&$ty) = |$ty { $($f: _),+ }| {};
    };
    (@len) => { None };
    (@len $len:ident) => { Some(stringify!($len)) };
}

wire_struct!(RobotMeasurement {
    active,
    has_leader,
    leader,
    next_leader,
    owner_pid,
    _pad,
    x_m,
    y_m,
    theta_rad,
    v_mps,
    w_radps,
    separation_m,
    bearing_rad,
});
wire_struct!(FrameHeader {
    tick,
    t_s,
    flags,
    active_robots,
});
wire_struct!(Share {
    tick,
    robot,
    _pad,
    v_mps,
    w_radps,
    theta_rad,
    has_reference,
    _pad2,
    ref_tick,
    x_r_m,
    y_r_m,
    theta_r_rad,
    v_r_mps,
    w_r_radps,
});
wire_struct!(Command {
    tick,
    robot,
    kind,
    pid,
    schema,
    u_r_v,
    u_l_v,
    e,
    vc,
    w1_norm,
    w2_norm,
    rho_hat,
    heard_tick,
    diagnostics,
    _pad,
});
wire_struct!(PlantControl {
    kind,
    robot,
    tick,
    leader,
    has_pose,
    separation_m,
    bearing_rad,
    pose,
    friction,
    reassign,
    pid,
});
wire_struct!(PlantEvent {
    kind,
    robot,
    tick,
    leader,
    _pad,
});
wire_struct!(Request {
    nonce,
    kind,
    robot,
    leader,
    has_pose,
    separation_m,
    bearing_deg,
    pose,
    reassign,
    command_len,
    into_group,
    _pad,
    command[REQUEST_COMMAND],
    host[REQUEST_HOST],
});
wire_struct!(Reply {
    nonce,
    tick,
    status,
    robot,
    text_len,
    _pad,
    text[REPLY_TEXT],
});
wire_struct!(GroupJoin {
    pid,
    robot,
    leader,
    _pad,
    separation_m,
    bearing_deg,
});
wire_struct!(PlantStatus {
    tick,
    phase,
    robot,
    active_robots,
    fault_quantity,
    fault_value,
    fault_bound,
});

/// A payload as iceoryx2 sees it: every process must declare the same type name, size and
/// alignment, or opening the service fails.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Payload {
    /// The Rust name.
    pub name: &'static str,
    /// The iceoryx2 type name (`#[type_name]`).
    pub type_name: &'static str,
    /// `size_of`, in bytes.
    pub size: usize,
    /// `align_of`, in bytes.
    pub align: usize,
    /// The fields, in memory order.
    pub fields: &'static [Field],
}

impl Payload {
    /// The description of `T`.
    pub fn of<T: WireStruct + ZeroCopySend>() -> Self {
        Self {
            name: T::NAME,
            // SAFETY: reading the name has no precondition; the layout contract it stands for is
            // what this module describes.
            type_name: unsafe { <T as ZeroCopySend>::type_name() },
            size: core::mem::size_of::<T>(),
            align: core::mem::align_of::<T>(),
            fields: T::FIELDS,
        }
    }
}

/// Every payload, nested ones first.
pub fn payloads() -> Vec<Payload> {
    vec![
        Payload::of::<RobotMeasurement>(),
        Payload::of::<FrameHeader>(),
        Payload::of::<Share>(),
        Payload::of::<Command>(),
        Payload::of::<PlantControl>(),
        Payload::of::<PlantEvent>(),
        Payload::of::<Request>(),
        Payload::of::<Reply>(),
        Payload::of::<PlantStatus>(),
        Payload::of::<GroupJoin>(),
    ]
}

/// The value of a constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Value {
    /// A `u32`.
    U32(u32),
    /// A `u64`.
    U64(u64),
    /// A count (array length, limit).
    Count(usize),
    /// A string.
    Str(&'static str),
}

/// A constant that the wire depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Constant {
    /// Its Rust name (its doc comment is on the item of that name).
    pub name: &'static str,
    /// Its value.
    pub value: Value,
}

/// Every constant of the wire.
pub fn constants() -> Vec<Constant> {
    let c = |name, value| Constant { name, value };
    vec![
        c("SCHEMA_VERSION", Value::U32(SCHEMA_VERSION)),
        c("SCHEMA_KEY", Value::Str(SCHEMA_KEY)),
        c("MAX_ROBOTS", Value::Count(MAX_ROBOTS)),
        c("DEFAULT_ROBOTS", Value::U32(DEFAULT_ROBOTS)),
        c("SYSTEM_NODES", Value::Count(SYSTEM_NODES)),
        c("MAX_TOOLS", Value::Count(MAX_TOOLS)),
        c("MAX_VIEWERS", Value::Count(MAX_VIEWERS)),
        c("NO_ROBOT", Value::U32(NO_ROBOT)),
        c("NO_TICK", Value::U64(NO_TICK)),
        c("FRAME_STOP", Value::U32(FRAME_STOP)),
        c("HAS_E", Value::U32(HAS_E)),
        c("HAS_VC", Value::U32(HAS_VC)),
        c("HAS_ADAPTATION", Value::U32(HAS_ADAPTATION)),
        c("REPLY_TEXT", Value::Count(REPLY_TEXT)),
        c("REQUEST_COMMAND", Value::Count(REQUEST_COMMAND)),
        c("REQUEST_HOST", Value::Count(REQUEST_HOST)),
        c("SIM_FLAG", Value::Str(SIM_FLAG)),
        c("SCENARIO_FLAG", Value::Str(SCENARIO_FLAG)),
        c("ROBOT_FLAG", Value::Str(ROBOT_FLAG)),
        c("WAIT_FLAG", Value::Str(WAIT_FLAG)),
        c("LEADER_FLAG", Value::Str(LEADER_FLAG)),
        c("SEPARATION_FLAG", Value::Str(SEPARATION_FLAG)),
        c("BEARING_DEG_FLAG", Value::Str(BEARING_DEG_FLAG)),
    ]
}

/// The variants of one code enum of [`crate::codes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Codes {
    /// The enum's Rust name.
    pub name: &'static str,
    /// What its numbers mean, as error messages say.
    pub what: &'static str,
    /// Whether it travels on the bus (`u32`) rather than being an exit code (`u8`).
    pub on_bus: bool,
    /// `(variant, value)`, ascending.
    pub variants: Vec<(&'static str, u64)>,
}

/// Every code enum.
pub fn codes() -> Vec<Codes> {
    fn bus<T: Copy>(
        name: &'static str,
        what: &'static str,
        all: &[T],
        f: fn(T) -> (&'static str, u32),
    ) -> Codes {
        Codes {
            name,
            what,
            on_bus: true,
            variants: all
                .iter()
                .map(|c| f(*c))
                .map(|(n, v)| (n, v.into()))
                .collect(),
        }
    }
    fn exit<T: Copy>(
        name: &'static str,
        what: &'static str,
        all: &[T],
        f: fn(T) -> (&'static str, u8),
    ) -> Codes {
        Codes {
            name,
            what,
            on_bus: false,
            variants: all
                .iter()
                .map(|c| f(*c))
                .map(|(n, v)| (n, v.into()))
                .collect(),
        }
    }
    vec![
        bus("CommandKind", CommandKind::WHAT, CommandKind::ALL, |c| {
            (c.name(), c.as_u32())
        }),
        bus("ControlKind", ControlKind::WHAT, ControlKind::ALL, |c| {
            (c.name(), c.as_u32())
        }),
        bus("EventKind", EventKind::WHAT, EventKind::ALL, |c| {
            (c.name(), c.as_u32())
        }),
        bus("RequestKind", RequestKind::WHAT, RequestKind::ALL, |c| {
            (c.name(), c.as_u32())
        }),
        bus("Phase", Phase::WHAT, Phase::ALL, |c| (c.name(), c.as_u32())),
        bus("ReplyStatus", ReplyStatus::WHAT, ReplyStatus::ALL, |c| {
            (c.name(), c.as_u32())
        }),
        exit("PlantExit", PlantExit::WHAT, PlantExit::ALL, |c| {
            (c.name(), c.code())
        }),
        exit("AgentExit", AgentExit::WHAT, AgentExit::ALL, |c| {
            (c.name(), c.code())
        }),
        exit("BridgeExit", BridgeExit::WHAT, BridgeExit::ALL, |c| {
            (c.name(), c.code())
        }),
        exit(
            "OrchestratorExit",
            OrchestratorExit::WHAT,
            OrchestratorExit::ALL,
            |c| (c.name(), c.code()),
        ),
    ]
}

/// One service name of a simulation and what is on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Service {
    /// The name, with `{sim}` for the simulation name and `{id}` for a robot id.
    pub name: String,
    /// The [`ServiceNames`] method that builds it (its doc says who talks to whom).
    pub method: &'static str,
    /// The pub-sub service's payload (the element type, if a slice).
    pub payload: Payload,
    /// Whether the payload is a slice of `payload`s (its length set by the publisher) rather
    /// than one.
    pub slice: bool,
    /// The user header beside the payload, if any.
    pub header: Option<Payload>,
    /// The pub-sub service's limits.
    pub qos: Qos,
    /// Whether an event service of the same name exists (with
    /// [`EVENT_PORTS`](crate::services::EVENT_PORTS) notifiers and listeners), to wake the
    /// subscribers in block mode.
    pub event: bool,
}

/// Every service of a simulation, as the orchestrator creates them.
pub fn services() -> Vec<Service> {
    let n = ServiceNames::new("{sim}");
    let s = |name, method, payload, qos, event| Service {
        name,
        method,
        payload,
        slice: false,
        header: None,
        qos,
        event,
    };
    vec![
        Service {
            slice: true,
            header: Some(Payload::of::<FrameHeader>()),
            ..s(
                n.measurements(),
                "measurements",
                Payload::of::<RobotMeasurement>(),
                Qos::MEASUREMENTS,
                true,
            )
        },
        Service {
            slice: true,
            ..s(
                n.commands(),
                "commands",
                Payload::of::<Command>(),
                Qos::COMMANDS,
                true,
            )
        },
        s(
            n.share_of("{id}"),
            "share",
            Payload::of::<Share>(),
            Qos::SHARE,
            true,
        ),
        s(
            n.control(),
            "control",
            Payload::of::<PlantControl>(),
            Qos::CONTROL,
            true,
        ),
        s(
            n.status(),
            "status",
            Payload::of::<PlantStatus>(),
            Qos::STATUS,
            false,
        ),
        s(
            n.events(),
            "events",
            Payload::of::<PlantEvent>(),
            Qos::EVENTS,
            false,
        ),
        s(
            n.requests(),
            "requests",
            Payload::of::<Request>(),
            Qos::REQUESTS,
            false,
        ),
        s(
            n.replies(),
            "replies",
            Payload::of::<Reply>(),
            Qos::REPLIES,
            false,
        ),
        s(
            n.group_joins(),
            "group_joins",
            Payload::of::<GroupJoin>(),
            Qos::GROUP_JOINS,
            false,
        ),
    ]
}

/// Every node name, with `{sim}`, `{id}` (a robot id) and `{pid}` (a process id), and the
/// [`ServiceNames`] method that builds it.
pub fn nodes() -> Vec<(String, &'static str)> {
    let n = ServiceNames::new("{sim}");
    vec![
        (n.orchestrator_node(), "orchestrator_node"),
        (n.plant_node(), "plant_node"),
        (n.agent_node_of("{id}"), "agent_node"),
        (n.tool_node_of("{pid}"), "tool_node"),
        (n.view_node_of("{pid}"), "view_node"),
        (n.bridge_node_of("{host}"), "bridge_node"),
        (n.host_node(), "host_node"),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_described_layouts_are_the_pinned_ones() {
        let got: Vec<(&str, &str, usize, usize)> = payloads()
            .iter()
            .map(|p| (p.name, p.type_name, p.size, p.align))
            .collect();
        assert_eq!(
            got,
            [
                ("RobotMeasurement", "formation::RobotMeasurement", 80, 8),
                ("FrameHeader", "formation::FrameHeader", 24, 8),
                ("Share", "formation::Share", 96, 8),
                ("Command", "formation::Command", 120, 8),
                ("PlantControl", "formation::PlantControl", 104, 8),
                ("PlantEvent", "formation::PlantEvent", 24, 8),
                (
                    "Request",
                    "formation::Request",
                    80 + REQUEST_COMMAND + REQUEST_HOST,
                    8
                ),
                ("Reply", "formation::Reply", 32 + REPLY_TEXT, 8),
                ("PlantStatus", "formation::PlantStatus", 40, 8),
                ("GroupJoin", "formation::GroupJoin", 32, 8),
            ]
        );
    }

    #[test]
    fn fields_carry_their_c_types_and_array_lengths() {
        let request = Payload::of::<Request>();
        let host = request.fields.last().unwrap();
        assert_eq!(
            (host.name, host.c, host.len_name),
            (
                "host",
                CType {
                    element: Element::U8,
                    len: Some(REQUEST_HOST)
                },
                Some("REQUEST_HOST"),
            )
        );
        let command = Payload::of::<Command>();
        let e = command.fields.iter().find(|f| f.name == "e").unwrap();
        assert_eq!(
            (e.c.element, e.c.len, e.offset, e.size),
            (Element::F64, Some(3), 40, 24)
        );
        assert_eq!(
            Element::Struct("Command").c_name("Formation"),
            "FormationCommand"
        );
    }

    #[test]
    fn a_field_left_out_does_not_tile() {
        let fields = <Share as WireStruct>::FIELDS;
        assert!(tiles(fields, 96));
        let without_pad: Vec<Field> = fields
            .iter()
            .copied()
            .filter(|f| f.name != "_pad")
            .collect();
        assert!(!tiles(&without_pad, 96));
        assert!(!tiles(&fields[..fields.len() - 1], 96));
    }

    #[test]
    fn patterns_name_every_service_and_node() {
        let names: Vec<String> = services().into_iter().map(|s| s.name).collect();
        assert!(names.contains(&"formation/{sim}/robot/{id}/share".to_string()));
        assert_eq!(names.len(), 9);
        assert_eq!(nodes()[2].0, "formation/{sim}/robot/{id}");
    }
}

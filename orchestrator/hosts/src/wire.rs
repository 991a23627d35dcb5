//! The bytes on zenoh: the bus's own `#[repr(C)]` messages, copied as they are, and the layout
//! fingerprint both sides compare before anything else.
//!
//! Every message here is made of `u8`, `u32`, `u64` and `f64` fields with explicit padding
//! (`bus_types::layout` describes them field by field, and a test below checks that the fields
//! cover every byte), so every byte of a value is initialised and every bit pattern of the right
//! length is a value. Incoming bytes are never trusted beyond that: [`read`] takes exactly
//! `size_of::<T>()` bytes or nothing, and the receivers check what the values say.

use bus_types::{Command, FrameHeader, RobotMeasurement, Share, SCHEMA_VERSION};

/// A bus message that may cross hosts as raw bytes.
///
/// # Safety
/// The type is `#[repr(C)]`, `Copy`, made only of `u8`/`u32`/`u64`/`f64` (or arrays and structs
/// of those) with no implicit padding, so that all its bytes are initialised and any bytes of its
/// size are a valid value.
pub unsafe trait Plain: Copy + 'static {}

// SAFETY: pinned by bus-types (sizes asserted at compile time, explicit `_pad` fields) and by
// `the_wire_types_have_no_hidden_padding` below.
unsafe impl Plain for FrameHeader {}
// SAFETY: as above.
unsafe impl Plain for RobotMeasurement {}
// SAFETY: as above.
unsafe impl Plain for Command {}
// SAFETY: as above.
unsafe impl Plain for Share {}

/// The bytes of `value`, as the bus holds them.
pub fn bytes_of<T: Plain>(value: &T) -> &[u8] {
    // SAFETY: `Plain` guarantees every byte of `T` is initialised; the slice borrows `value`.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// The value whose bytes are `bytes`, if they are exactly as many as a `T` has.
pub fn read<T: Plain>(bytes: &[u8]) -> Option<T> {
    if bytes.len() != size_of::<T>() {
        return None;
    }
    // SAFETY: the length is checked; `Plain` says any bytes of that length are a `T`;
    // `read_unaligned` copes with zenoh's buffer alignment.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// The bytes of a measurement frame on zenoh: its header, then its entries.
pub fn frame_bytes(header: &FrameHeader, entries: &[RobotMeasurement]) -> Vec<u8> {
    let mut b = Vec::with_capacity(size_of::<FrameHeader>() + size_of_val(entries));
    b.extend_from_slice(bytes_of(header));
    for e in entries {
        b.extend_from_slice(bytes_of(e));
    }
    b
}

/// The frame whose bytes are `bytes` (a header and whole entries), if it has at most
/// `max_entries` entries: a frame longer than this host's bus holds is refused before anything
/// is allocated for it.
pub fn read_frame(
    bytes: &[u8],
    max_entries: usize,
) -> Option<(FrameHeader, Vec<RobotMeasurement>)> {
    let (head, rest) = bytes.split_at_checked(size_of::<FrameHeader>())?;
    let entry = size_of::<RobotMeasurement>();
    if rest.len() % entry != 0 || rest.len() / entry > max_entries {
        return None;
    }
    let header = read::<FrameHeader>(head)?;
    let entries = rest
        .chunks_exact(entry)
        .map(read)
        .collect::<Option<Vec<_>>>()?;
    Some((header, entries))
}

/// A 64-bit FNV-1a digest of every payload layout (names, sizes, alignments, field offsets) and
/// wire constant of this build: two builds that agree on it read each other's bytes alike. It
/// catches a layout changed without a [`SCHEMA_VERSION`] bump.
pub fn fingerprint() -> u64 {
    let text = format!(
        "{SCHEMA_VERSION}{:?}{:?}",
        bus_types::layout::payloads(),
        bus_types::layout::constants()
    );
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wire_types_have_no_hidden_padding() {
        for name in ["FrameHeader", "Command", "Share", "RobotMeasurement"] {
            let p = bus_types::layout::payloads()
                .into_iter()
                .find(|p| p.name == name)
                .unwrap();
            let mut at = 0;
            for f in p.fields {
                assert_eq!(f.offset, at, "{name}.{}: a gap before it", f.name);
                at += f.size;
            }
            assert_eq!(at, p.size, "{name}: a gap at its end");
        }
    }

    #[test]
    fn a_message_survives_its_bytes_and_a_wrong_length_is_refused() {
        let c = Command {
            tick: 7,
            robot: 2,
            pid: 4121,
            schema: SCHEMA_VERSION,
            u_r_v: 1.5,
            ..Command::default()
        };
        let b = bytes_of(&c).to_vec();
        assert_eq!(read::<Command>(&b), Some(c));
        assert_eq!(read::<Command>(&b[1..]), None);
        let mut longer = b.clone();
        longer.push(0);
        assert_eq!(read::<Command>(&longer), None);
        assert_eq!(read::<Share>(&b), None);
    }

    #[test]
    fn a_frame_survives_its_bytes_and_a_longer_or_ragged_one_is_refused() {
        let header = FrameHeader {
            tick: 9,
            t_s: 0.009,
            flags: 0,
            active_robots: 2,
        };
        let entries = vec![
            RobotMeasurement {
                active: 1,
                x_m: 1.5,
                ..RobotMeasurement::default()
            };
            3
        ];
        let b = frame_bytes(&header, &entries);
        assert_eq!(b.len(), 24 + 3 * 80);
        assert_eq!(read_frame(&b, 3), Some((header, entries)));
        assert_eq!(read_frame(&b, 2), None, "more entries than the bus holds");
        assert_eq!(read_frame(&b[..b.len() - 1], 3), None, "a cut entry");
        assert_eq!(read_frame(&b[..10], 3), None, "a cut header");
        assert_eq!(read_frame(&b[..24], 3).map(|f| f.1.len()), Some(0));
    }

    #[test]
    fn the_fingerprint_is_stable_within_a_build() {
        assert_eq!(fingerprint(), fingerprint());
        assert_ne!(fingerprint(), 0);
    }
}

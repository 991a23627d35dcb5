//! Orchestrator to tool: the answer to a [`Request`](crate::Request).

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::ReplyStatus;

/// Longest [`Reply`] message, in bytes.
pub const REPLY_TEXT: usize = 240;

/// The orchestrator's answer to a [`Request`].
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("formation::Reply")]
pub struct Reply {
    /// The request's nonce.
    pub nonce: u64,
    /// The tick at which it took effect.
    pub tick: u64,
    /// A [`ReplyStatus`](crate::codes::ReplyStatus).
    pub status: u32,
    /// The robot concerned (the new id for ADD_FOLLOWER).
    pub robot: u32,
    /// Length of `text`.
    pub text_len: u32,
    /// Explicit padding, 0.
    pub _pad: u32,
    /// A message for the user, UTF-8.
    pub text: [u8; REPLY_TEXT],
}

impl Reply {
    /// A reply with `text` (cut at [`REPLY_TEXT`] bytes, on a character boundary).
    pub fn new(nonce: u64, status: ReplyStatus, robot: u32, tick: u64, text: &str) -> Self {
        let mut end = text.len().min(REPLY_TEXT);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut buf = [0u8; REPLY_TEXT];
        buf[..end].copy_from_slice(&text.as_bytes()[..end]);
        Self {
            nonce,
            tick,
            status: status.as_u32(),
            robot,
            text_len: end as u32,
            _pad: 0,
            text: buf,
        }
    }

    /// The message.
    pub fn text(&self) -> &str {
        let n = (self.text_len as usize).min(REPLY_TEXT);
        std::str::from_utf8(&self.text[..n]).unwrap_or("(unreadable reply)")
    }
}

// Layouts are pinned: a change here must bump SCHEMA_VERSION.
const _: () = assert!(core::mem::size_of::<Reply>() == 32 + REPLY_TEXT);

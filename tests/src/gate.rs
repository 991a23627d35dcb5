//! Who may run processes while a test times them. All integration tests are one binary, so its
//! tests run side by side; a test that checks how fast a run ends (the fault tests) takes
//! [`exclusive`], and every helper that starts a binary takes a shared turn, so that no other
//! test's co-simulation shares the two cores with the timed one.
//!
//! A shared turn is only refused while an exclusive one is held (not while one waits): a test
//! may take shared turns in a row, nested (a run in the background and commands beside it), and
//! the thread that holds the exclusive turn takes shared ones freely. A thread spawned by the
//! exclusive test would wait for its end: start binaries from the test's own thread.

use std::sync::{Condvar, Mutex, MutexGuard};
use std::thread::ThreadId;

struct State {
    /// Shared turns held now.
    shared: usize,
    /// The thread holding the exclusive turn.
    exclusive: Option<ThreadId>,
}

static STATE: Mutex<State> = Mutex::new(State {
    shared: 0,
    exclusive: None,
});
static CHANGED: Condvar = Condvar::new();

fn state() -> MutexGuard<'static, State> {
    // A test that panicked holding the lock left the counts right: the guards' drops ran.
    STATE.lock().unwrap_or_else(|p| p.into_inner())
}

/// The exclusive turn, held until dropped: while it is held, only its own thread starts
/// binaries through this crate's helpers.
#[must_use = "the turn ends when the guard is dropped"]
pub struct Exclusive(());

/// Waits until no other test runs a binary of the workspace, then keeps them from starting
/// one until the guard is dropped. Exclusive turns are taken one at a time.
pub fn exclusive() -> Exclusive {
    let mut s = state();
    while s.shared > 0 || s.exclusive.is_some() {
        s = CHANGED.wait(s).unwrap_or_else(|p| p.into_inner());
    }
    s.exclusive = Some(std::thread::current().id());
    Exclusive(())
}

impl Drop for Exclusive {
    fn drop(&mut self) {
        state().exclusive = None;
        CHANGED.notify_all();
    }
}

/// A shared turn, held by a helper while the binary it started runs.
#[must_use = "the turn ends when the guard is dropped"]
pub(crate) struct Shared {
    counted: bool,
}

/// Waits while another thread holds the exclusive turn; returns a shared turn.
pub(crate) fn shared() -> Shared {
    let me = std::thread::current().id();
    let mut s = state();
    if s.exclusive == Some(me) {
        return Shared { counted: false };
    }
    while s.exclusive.is_some() {
        s = CHANGED.wait(s).unwrap_or_else(|p| p.into_inner());
    }
    s.shared += 1;
    Shared { counted: true }
}

impl Drop for Shared {
    fn drop(&mut self) {
        if self.counted {
            state().shared -= 1;
            CHANGED.notify_all();
        }
    }
}

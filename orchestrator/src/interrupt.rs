//! Ctrl-C (SIGINT) and SIGTERM, counted once per process for every run it makes (`bench` and
//! `report` run many in one process; a signal handler can be installed only once).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Once;

static COUNT: AtomicUsize = AtomicUsize::new(0);
static INSTALL: Once = Once::new();

/// The interrupts of one run: those that arrive after [`Interrupts::start`].
#[derive(Debug, Clone, Copy)]
pub struct Interrupts {
    base: usize,
}

impl Interrupts {
    /// Installs the handler (once per process) and starts counting for a run.
    pub fn start() -> Self {
        INSTALL.call_once(|| {
            if let Err(e) = ctrlc::set_handler(|| {
                COUNT.fetch_add(1, Ordering::SeqCst);
            }) {
                eprintln!("orchestrator: cannot handle Ctrl-C: {e}");
            }
        });
        Self {
            base: COUNT.load(Ordering::SeqCst),
        }
    }

    /// How many interrupts arrived since the run started.
    pub fn count(&self) -> usize {
        COUNT.load(Ordering::SeqCst) - self.base
    }
}

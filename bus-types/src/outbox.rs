//! A process's sending end of one message: the publisher of a pub-sub service and the notifier of
//! its event service, sending in the simulation's wait mode. The plant, the agent runtime and the
//! bench's bare lockstep all send through it, so the bus calls of a sample (loan, write, send,
//! wake) are written once.

use std::fmt::Debug;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{ipc, ZeroCopySend};

use crate::services::{BusError, Event};
use crate::WaitMode;

/// Sends `T` samples, waking the receivers in [`WaitMode::Block`].
pub struct Outbox<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    wake: Notifier<ipc::Service>,
    mode: WaitMode,
    /// The service, for messages.
    service: String,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Outbox<T> {
    /// The outbox of `publisher`, whose wake-ups go through `event` (the event service of the
    /// same name), for processes waiting in `mode`.
    pub fn new(
        publisher: Publisher<ipc::Service, T, ()>,
        event: &Event,
        mode: WaitMode,
        service: &str,
    ) -> Result<Self, BusError> {
        let wake = event
            .notifier_builder()
            .create()
            .map_err(|e| BusError::Other {
                what: "cannot create the notifier of",
                service: service.to_string(),
                reason: format!("{e:?}"),
            })?;
        Ok(Self {
            publisher,
            wake,
            mode,
            service: service.to_string(),
        })
    }

    /// Sends `value` as one sample written in place (no copy of a large frame on the stack),
    /// then, in block mode, wakes the receivers: sample first, notify second.
    pub fn send(&self, value: T) -> Result<(), BusError> {
        let fail = |what, e: &dyn Debug| BusError::Other {
            what,
            service: self.service.clone(),
            reason: format!("{e:?}"),
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| fail("cannot loan a sample of", &e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| fail("cannot send on", &e))?;
        if self.mode == WaitMode::Block {
            self.wake
                .notify()
                .map_err(|e| fail("cannot notify on", &e))?;
        }
        Ok(())
    }
}

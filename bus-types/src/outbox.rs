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

/// The wake-up half of an outbox: the notifier of the event service beside a pub-sub service,
/// used in [`WaitMode::Block`] only.
struct Wake {
    notifier: Notifier<ipc::Service>,
    mode: WaitMode,
    /// The service, for messages.
    service: String,
}

impl Wake {
    fn new(event: &Event, mode: WaitMode, service: &str) -> Result<Self, BusError> {
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| BusError::Other {
                what: "cannot create the notifier of",
                service: service.to_string(),
                reason: format!("{e:?}"),
            })?;
        Ok(Self {
            notifier,
            mode,
            service: service.to_string(),
        })
    }

    /// A failure of `what` on the service.
    fn fail(&self, what: &'static str, e: &dyn Debug) -> BusError {
        BusError::Other {
            what,
            service: self.service.clone(),
            reason: format!("{e:?}"),
        }
    }

    /// After a sample went out: wakes the receivers in block mode.
    fn after_send(&self) -> Result<(), BusError> {
        if self.mode == WaitMode::Block {
            self.notifier
                .notify()
                .map_err(|e| self.fail("cannot notify on", &e))?;
        }
        Ok(())
    }
}

/// Sends `T` samples, waking the receivers in [`WaitMode::Block`].
pub struct Outbox<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    wake: Wake,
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
        Ok(Self {
            publisher,
            wake: Wake::new(event, mode, service)?,
        })
    }

    /// Sends `value` as one sample written in place (no copy of a large frame on the stack),
    /// then, in block mode, wakes the receivers: sample first, notify second.
    pub fn send(&self, value: T) -> Result<(), BusError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| self.wake.fail("cannot loan a sample of", &e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| self.wake.fail("cannot send on", &e))?;
        self.wake.after_send()
    }
}

/// Sends samples that are a slice of `E` with a user header `H` (the measurement frame, an
/// agent's commands), waking the receivers in [`WaitMode::Block`].
pub struct SliceOutbox<E: Debug + ZeroCopySend + 'static, H: Debug + ZeroCopySend + 'static = ()> {
    publisher: Publisher<ipc::Service, [E], H>,
    wake: Wake,
}

impl<
        E: Debug + ZeroCopySend + Copy + 'static,
        H: Debug + ZeroCopySend + Copy + Default + 'static,
    > SliceOutbox<E, H>
{
    /// The outbox of `publisher` (made with `initial_max_slice_len` of the longest slice it
    /// sends), whose wake-ups go through `event`, for processes waiting in `mode`.
    pub fn new(
        publisher: Publisher<ipc::Service, [E], H>,
        event: &Event,
        mode: WaitMode,
        service: &str,
    ) -> Result<Self, BusError> {
        Ok(Self {
            publisher,
            wake: Wake::new(event, mode, service)?,
        })
    }

    /// Sends `header` and a copy of `entries` as one sample, then, in block mode, wakes the
    /// receivers: sample first, notify second.
    pub fn send(&self, header: H, entries: &[E]) -> Result<(), BusError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(entries.len())
            .map_err(|e| self.wake.fail("cannot loan a sample of", &e))?;
        *sample.user_header_mut() = header;
        sample
            .write_from_slice(entries)
            .send()
            .map_err(|e| self.wake.fail("cannot send on", &e))?;
        self.wake.after_send()
    }
}

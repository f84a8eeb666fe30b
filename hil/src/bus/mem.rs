//! An in-memory CAN FD bus for tests: every endpoint is a controller on the bus model
//! ([`super::model`]: bit times, arbitration, retransmission), on a virtual clock, with a hook that
//! can drop, delay, corrupt, reorder or duplicate each frame before it reaches the bus (faults of
//! a sender's software, beyond what CAN itself does).
//!
//! ```
//! use hil::bus::mem::{Fault, MemBus};
//! use hil::bus::FdTransport;
//! use shared_model::wire::{Message, Sync};
//!
//! let bus = MemBus::new();
//! let (mut a, mut b) = (bus.endpoint(), bus.endpoint());
//! bus.set_hook(|_n, _f| Fault::Delay(50)); // every frame requested 50 µs late
//! a.send(&Message::Sync(Sync { cycle: 1 }).encode()).unwrap();
//! bus.advance(80);
//! assert!(b.try_recv().unwrap().is_none(), "still on the bus");
//! bus.advance(50);
//! let rx = b.try_recv().unwrap().unwrap();
//! assert_eq!(rx.timestamp_us, 50, "stamped with its start of frame");
//! ```

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use super::model::{BusConfig, BusFrame, CanFdBus, ControllerConfig, ControllerStats, TxOrder};
use super::{FdTransport, Frame, RxFrame, TransportError};

/// What the hook does with one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Send it now.
    Deliver,
    /// Lose it (the sender's software never requests it).
    Drop,
    /// Request it this many µs later (later frames may overtake it).
    Delay(u64),
    /// Flip the bits `xor` in byte `byte` before sending (a corruption the CAN CRC cannot see).
    Corrupt {
        /// Byte index (ignored if beyond the frame).
        byte: usize,
        /// Bits to flip.
        xor: u8,
    },
    /// Hold it back and send it right after the next frame (swaps the two).
    SwapWithNext,
    /// Send it twice.
    Duplicate,
}

/// The hook: (index of the frame since creation, the frame) → what to do.
pub type Hook = Box<dyn FnMut(u64, &Frame) -> Fault + Send>;

/// A test endpoint's controller: deep Tx buffers (one endpoint often stands for several nodes),
/// queue mode, retransmission on.
pub const ENDPOINT: ControllerConfig = ControllerConfig {
    tx_buffers: 64,
    auto_retransmit: true,
    tx_order: TxOrder::Priority,
    bus_off_recovery: true,
};

struct Inner {
    model: CanFdBus,
    now_us: u64,
    sent: u64,
    held: Option<(usize, Frame)>,
    queues: Vec<VecDeque<RxFrame>>,
    hook: Option<Hook>,
}

impl Inner {
    fn run(&mut self) {
        self.model.advance_to(self.now_us * 1000);
        let deliveries: Vec<_> = self.model.take_deliveries().collect();
        for d in deliveries {
            if let Some(q) = self.queues.get_mut(d.to) {
                q.push_back(RxFrame {
                    frame: d.frame,
                    timestamp_us: d.sof_ns / 1000,
                });
            }
        }
    }

    fn submit(&mut self, from: usize, f: &Frame, delay_us: u64) -> Result<(), TransportError> {
        let at = (self.now_us + delay_us) * 1000;
        self.model
            .submit(at, from, BusFrame::fd(f))
            .map_err(|_| TransportError::WouldBlock)
    }
}

/// The bus; cheap to clone (all clones are the same bus).
#[derive(Clone)]
pub struct MemBus {
    inner: Arc<Mutex<Inner>>,
}

impl Default for MemBus {
    fn default() -> Self {
        MemBus::new()
    }
}

impl MemBus {
    /// An idle 1 / 5 Mbit/s bus at virtual time 0.
    pub fn new() -> Self {
        Self::with_config(BusConfig::ARM)
    }

    /// A bus with the given rates and stuffing.
    pub fn with_config(cfg: BusConfig) -> Self {
        MemBus {
            inner: Arc::new(Mutex::new(Inner {
                model: CanFdBus::new(cfg),
                now_us: 0,
                sent: 0,
                held: None,
                queues: Vec::new(),
                hook: None,
            })),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panic while holding the lock (in a test) poisons it; the data is still usable.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A new endpoint with a test controller ([`ENDPOINT`]).
    pub fn endpoint(&self) -> MemEndpoint {
        self.endpoint_with(ENDPOINT)
    }

    /// A new endpoint with the controller `cfg` (e.g. [`ControllerConfig::BOARD`]).
    pub fn endpoint_with(&self, cfg: ControllerConfig) -> MemEndpoint {
        let mut g = self.lock();
        let index = g.model.add_controller(cfg);
        g.queues.push(VecDeque::new());
        MemEndpoint {
            bus: self.clone(),
            index,
        }
    }

    /// Installs the fault hook (replacing any earlier one).
    pub fn set_hook(&self, hook: impl FnMut(u64, &Frame) -> Fault + Send + 'static) {
        self.lock().hook = Some(Box::new(hook));
    }

    /// Removes the hook: every frame is sent as requested.
    pub fn clear_hook(&self) {
        self.lock().hook = None;
    }

    /// Advances the virtual clock by `dt_us` and delivers what has ended by then.
    pub fn advance(&self, dt_us: u64) {
        let mut g = self.lock();
        g.now_us += dt_us;
        g.run();
    }

    /// The virtual clock, µs.
    pub fn now_us(&self) -> u64 {
        self.lock().now_us
    }

    /// Frames requested on the bus so far (the hook's index).
    pub fn frames_sent(&self) -> u64 {
        self.lock().sent
    }

    /// Endpoint `i`'s controller counters.
    pub fn stats(&self, i: usize) -> ControllerStats {
        self.lock().model.stats(i)
    }
}

/// One node's connection to a [`MemBus`].
pub struct MemEndpoint {
    bus: MemBus,
    index: usize,
}

impl MemEndpoint {
    /// The endpoint's controller index (for [`MemBus::stats`]).
    pub fn index(&self) -> usize {
        self.index
    }
}

impl FdTransport for MemEndpoint {
    fn send(&mut self, frame: &Frame) -> Result<(), TransportError> {
        let mut g = self.bus.lock();
        let n = g.sent;
        g.sent += 1;
        let fault = match g.hook.as_mut() {
            Some(h) => h(n, frame),
            None => Fault::Deliver,
        };
        let held = g.held.take();
        let result = match fault {
            Fault::Deliver => g.submit(self.index, frame, 0),
            Fault::Drop => Ok(()),
            Fault::Delay(d) => g.submit(self.index, frame, d),
            Fault::Corrupt { byte, xor } => {
                let mut f = *frame;
                if byte < usize::from(f.len)
                    && let Some(b) = f.data.get_mut(byte)
                {
                    *b ^= xor;
                }
                g.submit(self.index, &f, 0)
            }
            Fault::SwapWithNext => {
                g.held = Some((self.index, *frame));
                Ok(())
            }
            Fault::Duplicate => g
                .submit(self.index, frame, 0)
                .and_then(|()| g.submit(self.index, frame, 0)),
        };
        if let Some((from, f)) = held {
            // After the frame just sent: requested a nanosecond later, so it loses no arbitration
            // against it.
            let at = g.now_us * 1000 + 1;
            let _ = g.model.submit(at, from, BusFrame::fd(&f));
        }
        g.run();
        result
    }

    fn try_recv(&mut self) -> Result<Option<RxFrame>, TransportError> {
        let mut g = self.bus.lock();
        g.run();
        Ok(g.queues.get_mut(self.index).and_then(|q| q.pop_front()))
    }
}

//! The node's transmit queue: the frames it wants on the bus, in the order it produced them,
//! taken one at a time by the driver (`poll_transmit`). Bounded; a full queue drops the new frame
//! and counts it (the next cycle supersedes what a node sends cyclically).

use heapless::Deque;
use shared_model::wire::Frame;

/// Frames waiting for the driver, at most `Q`.
#[derive(Clone, Debug, Default)]
pub struct TxQueue<const Q: usize> {
    frames: Deque<Frame, Q>,
    queued: u32,
    overflow: u32,
}

impl<const Q: usize> TxQueue<Q> {
    /// Empty.
    pub const fn new() -> Self {
        Self {
            frames: Deque::new(),
            queued: 0,
            overflow: 0,
        }
    }

    /// Queues `f`; counts an overflow if the queue is full.
    pub fn push(&mut self, f: Frame) {
        if self.frames.push_back(f).is_ok() {
            self.queued = self.queued.wrapping_add(1);
        } else {
            self.overflow = self.overflow.wrapping_add(1);
        }
    }

    /// The oldest frame.
    pub fn pop(&mut self) -> Option<Frame> {
        self.frames.pop_front()
    }

    /// Frames waiting.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Nothing waiting.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Frames queued so far.
    pub fn queued(&self) -> u32 {
        self.queued
    }

    /// Frames dropped because the queue was full.
    pub fn overflow(&self) -> u32 {
        self.overflow
    }
}

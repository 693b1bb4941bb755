//! The event queue: run ends ordered by time, ties broken by swimmer index.
//!
//! A binary min-heap of `(time, swimmer)`. Times are finite and non-negative (the engine only
//! pushes run ends that fall inside the simulated interval), so [`f64::total_cmp`] orders them
//! exactly like `<`. Ties (two swimmers ending runs at the same instant, common with fixed run
//! lengths and `V = 1`) are broken by the smaller swimmer index, so the processing order, and
//! hence every output bit, is a function of the realization's random stream alone.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// One pending run end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Time of the run end (time units, `length / V`).
    pub time: f64,
    /// Index of the swimmer whose run ends.
    pub swimmer: u32,
}

impl Eq for Event {}

impl Ord for Event {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap and we want the earliest event on top.
        other
            .time
            .total_cmp(&self.time)
            .then_with(|| other.swimmer.cmp(&self.swimmer))
    }
}

impl PartialOrd for Event {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Run ends in time order (earliest first; equal times by swimmer index).
#[derive(Debug, Default, Clone)]
pub struct EventQueue {
    heap: BinaryHeap<Event>,
}

impl EventQueue {
    /// An empty queue with room for `n` events (one pending run end per swimmer).
    pub fn with_capacity(n: usize) -> Self {
        EventQueue {
            heap: BinaryHeap::with_capacity(n),
        }
    }

    /// Schedule the run end of `swimmer` at `time`.
    #[inline]
    pub fn push(&mut self, time: f64, swimmer: u32) {
        self.heap.push(Event { time, swimmer });
    }

    /// Remove and return the earliest event if it happens at or before `t` (time).
    #[inline]
    pub fn pop_until(&mut self, t: f64) -> Option<Event> {
        match self.heap.peek() {
            Some(e) if e.time <= t => self.heap.pop(),
            _ => None,
        }
    }

    /// The earliest pending event, if any.
    #[inline]
    pub fn peek(&self) -> Option<Event> {
        self.heap.peek().copied()
    }

    /// Number of pending events.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// Whether no event is pending.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_time_order_with_index_ties() {
        let mut q = EventQueue::with_capacity(4);
        q.push(2.0, 0);
        q.push(1.0, 3);
        q.push(1.0, 1);
        q.push(0.5, 2);
        let mut out = vec![];
        while let Some(e) = q.pop_until(1.5) {
            out.push((e.time, e.swimmer));
        }
        assert_eq!(out, vec![(0.5, 2), (1.0, 1), (1.0, 3)]);
        assert_eq!(q.len(), 1);
        assert!(q.pop_until(1.9).is_none());
        assert_eq!(q.pop_until(2.0).map(|e| e.swimmer), Some(0));
        assert!(q.is_empty());
    }
}

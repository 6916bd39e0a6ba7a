//! Where an episode's events go.

use crate::TimedEvent;

/// Receives an episode's events in order. Called on the episode's task; keep it cheap or buffer.
pub trait EventSink: Send + Sync {
    fn on_event(&mut self, event: &TimedEvent);
}

/// Keeps every event in memory.
#[derive(Default, Debug, Clone)]
pub struct VecSink(pub Vec<TimedEvent>);

impl EventSink for VecSink {
    fn on_event(&mut self, event: &TimedEvent) {
        self.0.push(event.clone());
    }
}

/// Discards events.
#[derive(Default, Debug, Clone, Copy)]
pub struct NullSink;

impl EventSink for NullSink {
    fn on_event(&mut self, _event: &TimedEvent) {}
}

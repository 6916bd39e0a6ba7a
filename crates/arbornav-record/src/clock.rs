//! Simulated seconds to MCAP log times, the one rule shared by the recorder and
//! [`crate::expected_message_counts`].

use arbornav_trace::WorldSnapshot;

/// Seconds → nanoseconds; non-finite or negative times give 0.
pub(crate) fn to_ns(time_s: f64) -> u64 {
    if time_s.is_finite() && time_s > 0.0 {
        (time_s * 1e9).round() as u64
    } else {
        0
    }
}

/// The recorder's clock: log times never decrease.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Clock {
    last_ns: u64,
}

impl Clock {
    /// The log time of an event: its own time, or the last log time if that is later (or the time is not
    /// finite).
    pub fn event(&mut self, time_s: f64) -> u64 {
        self.last_ns = self.last_ns.max(to_ns(time_s));
        self.last_ns
    }

    /// The frames of a motion event that are recorded, with their log times: frames with a finite time,
    /// not before the clock (the motion event's own log time), each strictly after the previous recorded
    /// frame. Advances the clock to the last recorded frame.
    pub fn motion(&mut self, frames: &[WorldSnapshot]) -> Vec<(usize, u64)> {
        let mut kept: Vec<(usize, u64)> = Vec::with_capacity(frames.len());
        for (i, f) in frames.iter().enumerate() {
            if !f.time_s.is_finite() {
                continue;
            }
            let ns = to_ns(f.time_s);
            let after = kept
                .last()
                .map_or(ns >= self.last_ns, |&(_, prev)| ns > prev);
            if after {
                kept.push((i, ns));
            }
        }
        if let Some(&(_, ns)) = kept.last() {
            self.last_ns = self.last_ns.max(ns);
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(time_s: f64) -> WorldSnapshot {
        WorldSnapshot {
            time_s,
            robot_center_m: arbornav_core::Vec3::default(),
            robot_yaw_rad: 0.0,
            bodies: Vec::new(),
        }
    }

    #[test]
    fn motion_frames_are_kept_in_order_from_the_event_time_on() {
        let mut c = Clock::default();
        assert_eq!(c.event(1.0), 1_000_000_000);
        let frames: Vec<_> = [0.5, 1.0, f64::NAN, 1.02, 1.01, 1.02, 1.04, f64::INFINITY]
            .into_iter()
            .map(frame)
            .collect();
        let kept = c.motion(&frames);
        assert_eq!(
            kept,
            [(1, 1_000_000_000), (3, 1_020_000_000), (6, 1_040_000_000)]
        );
        // The next event cannot go back before the last frame.
        assert_eq!(c.event(1.03), 1_040_000_000);
        assert_eq!(c.event(2.0), 2_000_000_000);
        assert!(c.motion(&[frame(1.5)]).is_empty());
        assert_eq!(to_ns(-1.0), 0);
    }
}

//! The CoM positions the controller referenced over the last step: the past half of the
//! window over which [`super::Reference::mean_velocity_m_s`] averages the walk's velocity
//! (one period of the lateral sway, two steps, centred on the tick: one step of references
//! already given, one step of the plan in force). A ring sized at construction; recording
//! allocates nothing.

use crate::geometry::Vec2;

/// The referenced CoM positions of the last `capacity` ticks.
#[derive(Debug, Clone)]
pub(super) struct ComHistory {
    positions: Vec<Vec2>,
    /// The tick of the newest entry, and how many entries are filled.
    newest_tick: Option<u64>,
    filled: usize,
}

impl ComHistory {
    /// Room for the positions of `ticks` ticks (at least one).
    pub(super) fn new(ticks: usize) -> Self {
        Self {
            positions: vec![Vec2::zeros(); ticks.max(1)],
            newest_tick: None,
            filled: 0,
        }
    }

    /// Forgets every position (a controller put back to standing).
    pub(super) fn clear(&mut self) {
        self.newest_tick = None;
        self.filled = 0;
    }

    /// The tick after the newest recorded one (the next to record), if any is recorded.
    pub(super) fn next_tick(&self) -> Option<u64> {
        self.newest_tick.map(|t| t + 1)
    }

    /// Records `position` at `tick`, the tick after the newest (or the first).
    pub(super) fn record(&mut self, tick: u64, position: Vec2) {
        let len = self.positions.len();
        self.positions[(tick % len as u64) as usize] = position;
        self.newest_tick = Some(tick);
        self.filled = (self.filled + 1).min(len);
    }

    /// The oldest recorded position at or after `tick`, with its tick; `None` when nothing
    /// is recorded.
    pub(super) fn at_or_after(&self, tick: u64) -> Option<(u64, Vec2)> {
        let newest = self.newest_tick?;
        let oldest = newest + 1 - self.filled as u64;
        let t = tick.clamp(oldest, newest);
        let len = self.positions.len() as u64;
        Some((t, self.positions[(t % len) as usize]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_last_ticks_and_clamps_to_what_it_has() {
        let mut h = ComHistory::new(3);
        assert_eq!(h.at_or_after(0), None);
        for t in 10..15 {
            h.record(t, Vec2::new(t as f64, 0.0));
        }
        assert_eq!(h.next_tick(), Some(15));
        // 12, 13, 14 are kept.
        assert_eq!(h.at_or_after(0), Some((12, Vec2::new(12.0, 0.0))));
        assert_eq!(h.at_or_after(13), Some((13, Vec2::new(13.0, 0.0))));
        assert_eq!(h.at_or_after(99), Some((14, Vec2::new(14.0, 0.0))));
        h.clear();
        assert_eq!(h.at_or_after(13), None);
        h.record(20, Vec2::new(1.0, 2.0));
        assert_eq!(h.at_or_after(0), Some((20, Vec2::new(1.0, 2.0))));
    }
}

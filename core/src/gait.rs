//! The support-phase state machine of Section 2.5.3 / Fig. 2.9 and its preview over the MPC
//! horizon. Time is counted in control ticks (integers) so that every event lands exactly on
//! the sample grid and runs are bit-reproducible.
//!
//! Walking alternates single supports of `single_support` ticks with double supports of
//! `double_support` ticks. The robot stands in double support until a non-zero command; it
//! then keeps both feet down for `start_double_support` ticks and lifts the first swing foot.
//! When the command returns to zero it makes `steps_before_stop` more footsteps, the last one
//! placing the feet side by side (aligned in the frontal plane), and stands again.
//!
//! Sampling convention (2.5.1): a sample at the lift-off or touchdown tick of a single support
//! belongs to that single support; no sample falls strictly inside a walking double support.

use crate::robot::{Foot, GaitTiming};

/// Gait durations in control ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GaitTicks {
    /// Control ticks per MPC sample.
    pub per_sample: u64,
    /// Single-support duration.
    pub single_support: u64,
    /// Double-support duration between steps.
    pub double_support: u64,
    /// Double support after a start command, before the first lift-off.
    pub start_double_support: u64,
    /// Footsteps after the command returns to zero.
    pub steps_before_stop: u32,
}

impl GaitTicks {
    /// The durations the height profile of chapter 3 follows.
    pub fn support_ticks(&self) -> crate::vertical::SupportTicks {
        crate::vertical::SupportTicks {
            single_support: self.single_support,
            double_support: self.double_support,
            start_double_support: self.start_double_support,
        }
    }

    /// Converts validated durations (multiples of the control period) into ticks.
    pub fn from_timing(timing: &GaitTiming) -> Self {
        let ticks = |d: f64| (d / timing.control_period_s).round() as u64;
        Self {
            per_sample: ticks(timing.sample_period_s),
            single_support: ticks(timing.single_support_s),
            double_support: ticks(timing.double_support_s),
            start_double_support: ticks(timing.start_double_support_s),
            steps_before_stop: timing.steps_before_stop,
        }
    }

    /// Duration of one step (single plus double support), ticks.
    pub fn step_period(&self) -> u64 {
        self.single_support + self.double_support
    }
}

/// The support phase at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SupportPhase {
    /// Both feet down, no step planned.
    Standing,
    /// Both feet down after a start command; `support` will carry the robot from `lift_tick`.
    Starting {
        /// The future support foot.
        support: Foot,
        /// Tick at which the other foot lifts.
        lift_tick: u64,
    },
    /// Single support on `support`; the other foot swings from `lift_tick` to `land_tick`.
    Single {
        /// The stance foot.
        support: Foot,
        /// Lift-off tick of the swing foot.
        lift_tick: u64,
        /// Touchdown tick of the swing foot.
        land_tick: u64,
    },
    /// Both feet down between two steps; `support` (the foot that just landed) carries the
    /// robot from `lift_tick`, when the other foot lifts.
    Double {
        /// The next stance foot.
        support: Foot,
        /// Lift-off tick of the other foot.
        lift_tick: u64,
    },
}

/// Something the gait did at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitEvent {
    /// `foot` left the ground.
    Lift {
        /// The swing foot.
        foot: Foot,
    },
    /// `foot` touched down; `final_step` when this was the aligned step of a stop.
    Land {
        /// The foot that landed.
        foot: Foot,
        /// True for the last step of a stop (the robot now stands).
        final_step: bool,
    },
}

/// Where a sample's support foot is: on the ground now, or the j-th previewed landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The current pose of this foot, on the ground at the replan.
    Known(Foot),
    /// The j-th previewed landing (index into [`GaitPreview::steps`]).
    Step(usize),
}

/// The support of one MPC sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleSupport {
    /// Single support on `foot`, located at `anchor`.
    Single {
        /// The stance foot.
        foot: Foot,
        /// Where it is.
        anchor: Anchor,
    },
    /// Double support on the two feet currently on the ground.
    DoubleKnown,
    /// Double support after the aligned final step of a stop, placed beside `foot` (at
    /// `anchor`).
    DoubleAligned {
        /// The foot beside which the final step landed.
        foot: Foot,
        /// Where it is.
        anchor: Anchor,
    },
}

/// One previewed footstep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PreviewStep {
    /// The landing foot.
    pub foot: Foot,
    /// Lift-off tick (may be in the past for the foot in the air).
    pub lift_tick: u64,
    /// Touchdown tick.
    pub land_tick: u64,
    /// The support foot during this step's swing, which the kinematic polygon refers to.
    pub previous: Anchor,
    /// True for the final step of a stop: placed beside `previous`, not optimized.
    pub aligned_stop: bool,
}

/// The gait over one MPC horizon.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GaitPreview {
    /// Landings that at least one sample depends on, in time order.
    pub steps: Vec<PreviewStep>,
    /// Support of each sample.
    pub samples: Vec<SampleSupport>,
    /// Support at the replan tick, where the first interval starts: the stance foot in single
    /// support, [`SampleSupport::DoubleKnown`] whenever both feet are on the ground.
    pub now: SampleSupport,
}

/// The support-phase state machine (Fig. 2.9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gait {
    ticks: GaitTicks,
    phase: SupportPhase,
    /// Landings left before standing, when stopping.
    stop_after: Option<u32>,
}

impl Default for GaitPreview {
    fn default() -> Self {
        Self::with_capacity(0, 0)
    }
}

impl GaitPreview {
    /// An empty preview with room for `samples` samples and `steps` steps.
    pub fn with_capacity(samples: usize, steps: usize) -> Self {
        Self {
            steps: Vec::with_capacity(steps),
            samples: Vec::with_capacity(samples),
            now: SampleSupport::DoubleKnown,
        }
    }
}

impl Gait {
    /// A robot standing in double support.
    pub fn standing(ticks: GaitTicks) -> Self {
        Self {
            ticks,
            phase: SupportPhase::Standing,
            stop_after: None,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> SupportPhase {
        self.phase
    }

    /// Applies the command at a replan tick: `walk` is true for a non-zero command, and
    /// `first_swing` the foot to lift first when starting from standing.
    pub fn set_command(&mut self, tick: u64, walk: bool, first_swing: Foot) {
        match (self.phase, walk) {
            (SupportPhase::Standing, true) => {
                // The first lift-off, and with it every later phase change, falls on an MPC
                // sample: the CoP constraints (2.58) hold at the samples, so a support change
                // between two samples would leave the ticks up to the next one unconstrained.
                let per = self.ticks.per_sample.max(1);
                self.phase = SupportPhase::Starting {
                    support: first_swing.other(),
                    lift_tick: (tick + self.ticks.start_double_support).div_ceil(per) * per,
                };
                self.stop_after = None;
            }
            (SupportPhase::Starting { .. }, false) => self.phase = SupportPhase::Standing,
            (SupportPhase::Single { .. } | SupportPhase::Double { .. }, false) => {
                if self.stop_after.is_none() {
                    self.stop_after = Some(self.ticks.steps_before_stop.max(1));
                }
            }
            (_, true) => self.stop_after = None,
            (SupportPhase::Standing, false) => {}
        }
    }

    /// Makes the walk end after `landings` more touchdowns (the swing in the air counted, at
    /// least one), the last of them the final step of a stop: a footstep plan that ends
    /// standing. Call after [`Self::set_command`] of the same tick; a standing gait ignores it.
    pub fn stop_after_landings(&mut self, landings: u32) {
        if self.phase != SupportPhase::Standing {
            self.stop_after = Some(landings.max(1));
        }
    }

    /// Advances to `tick` (called once per control tick, in order) and reports what happened.
    pub fn advance(&mut self, tick: u64) -> Option<GaitEvent> {
        let (phase, stop, event) = step_phase(&self.ticks, self.phase, self.stop_after, tick);
        self.phase = phase;
        self.stop_after = stop;
        event
    }

    /// The lift-offs from now on, up to the first one after `until`, assuming the command
    /// stays as it is now: each with whether the step it begins is the final step of a stop
    /// (into `out`, cleared first). The controller fixes the height profile of chapter 3 from
    /// them.
    pub fn lifts_until(&self, until: u64, out: &mut Vec<(u64, bool)>) {
        out.clear();
        let (mut phase, mut stop) = (self.phase, self.stop_after);
        while let Some(tick) = next_event_tick(&phase) {
            let (next, next_stop, event) = step_phase(&self.ticks, phase, stop, tick);
            if let Some(GaitEvent::Lift { .. }) = event {
                out.push((tick, next_stop == Some(1)));
                if tick > until {
                    break;
                }
            }
            (phase, stop) = (next, next_stop);
        }
    }

    /// One more step before standing: the foot in the air is no longer the final step of the
    /// stop, the next one is. Nothing unless the final step is in the air.
    pub fn defer_stop(&mut self) {
        if self.swinging_final_step() {
            self.stop_after = Some(2);
        }
    }

    /// True when the foot in the air is the final step of a stop (it lands and the robot
    /// stands), as far as the gait knows now.
    pub fn swinging_final_step(&self) -> bool {
        matches!(self.phase, SupportPhase::Single { .. }) && self.stop_after == Some(1)
    }

    /// Previews the supports at the given future sample ticks into `out`, assuming the command
    /// stays as it is now (`out` is cleared first, and its storage reused).
    pub fn preview(&self, sample_ticks: &[u64], out: &mut GaitPreview) {
        out.steps.clear();
        out.samples.clear();
        out.now = match self.phase {
            SupportPhase::Single { support, .. } => SampleSupport::Single {
                foot: support,
                anchor: Anchor::Known(support),
            },
            _ => SampleSupport::DoubleKnown,
        };
        let Some(&last_tick) = sample_ticks.last() else {
            return;
        };
        let mut phase = self.phase;
        let mut stop = self.stop_after;
        let mut last_landing = [Anchor::Known(Foot::Left), Anchor::Known(Foot::Right)];
        let anchor_of = |ll: &[Anchor; 2], f: Foot| ll[f.index()];
        let mut final_beside: Option<(Foot, Anchor)> = None;
        // The foot in the air now, if any: its landing is step 0.
        if let SupportPhase::Single {
            support,
            lift_tick,
            land_tick,
        } = phase
            && land_tick < last_tick
        {
            out.steps.push(PreviewStep {
                foot: support.other(),
                lift_tick,
                land_tick,
                previous: Anchor::Known(support),
                aligned_stop: stop == Some(1),
            });
        }
        for &ts in sample_ticks {
            // Apply every event strictly before ts.
            while let Some(ev_tick) = next_event_tick(&phase).filter(|t| *t < ts) {
                let (p, s, ev) = step_phase(&self.ticks, phase, stop, ev_tick);
                phase = p;
                stop = s;
                match ev {
                    Some(GaitEvent::Land { foot, final_step }) => {
                        let j = out
                            .steps
                            .iter()
                            .position(|st| st.land_tick == ev_tick && st.foot == foot);
                        if let Some(j) = j {
                            last_landing[foot.index()] = Anchor::Step(j);
                            if final_step {
                                final_beside = Some((foot.other(), out.steps[j].previous));
                            }
                        }
                    }
                    Some(GaitEvent::Lift { foot }) => {
                        if let SupportPhase::Single {
                            support,
                            lift_tick,
                            land_tick,
                        } = phase
                            && land_tick < last_tick
                        {
                            out.steps.push(PreviewStep {
                                foot,
                                lift_tick,
                                land_tick,
                                previous: anchor_of(&last_landing, support),
                                aligned_stop: stop == Some(1),
                            });
                        }
                    }
                    None => {}
                }
            }
            // Events strictly before ts are applied: a touchdown at ts still belongs to the
            // ending single support, a lift-off at ts already to the next one.
            let support = match phase {
                SupportPhase::Starting { lift_tick, .. } if lift_tick > ts => {
                    SampleSupport::DoubleKnown
                }
                // Strictly inside a walking double support (off-grid timings only), the foot
                // that just landed is used: the more restrictive choice.
                SupportPhase::Single { support, .. }
                | SupportPhase::Double { support, .. }
                | SupportPhase::Starting { support, .. } => SampleSupport::Single {
                    foot: support,
                    anchor: anchor_of(&last_landing, support),
                },
                SupportPhase::Standing => match final_beside {
                    Some((foot, anchor)) => SampleSupport::DoubleAligned { foot, anchor },
                    None => SampleSupport::DoubleKnown,
                },
            };
            out.samples.push(support);
        }
    }
}

/// The tick of the next event of `phase`, if it has one.
fn next_event_tick(phase: &SupportPhase) -> Option<u64> {
    match *phase {
        SupportPhase::Standing => None,
        SupportPhase::Starting { lift_tick, .. } | SupportPhase::Double { lift_tick, .. } => {
            Some(lift_tick)
        }
        SupportPhase::Single { land_tick, .. } => Some(land_tick),
    }
}

/// One transition of the state machine at `tick` (no-op when no event is due).
fn step_phase(
    ticks: &GaitTicks,
    phase: SupportPhase,
    stop_after: Option<u32>,
    tick: u64,
) -> (SupportPhase, Option<u32>, Option<GaitEvent>) {
    match phase {
        SupportPhase::Starting { support, lift_tick }
        | SupportPhase::Double { support, lift_tick }
            if tick >= lift_tick =>
        {
            let next = SupportPhase::Single {
                support,
                lift_tick,
                land_tick: lift_tick + ticks.single_support,
            };
            (
                next,
                stop_after,
                Some(GaitEvent::Lift {
                    foot: support.other(),
                }),
            )
        }
        SupportPhase::Single {
            support, land_tick, ..
        } if tick >= land_tick => {
            let landed = support.other();
            let remaining = stop_after.map(|n| n.saturating_sub(1));
            if remaining == Some(0) {
                (
                    SupportPhase::Standing,
                    None,
                    Some(GaitEvent::Land {
                        foot: landed,
                        final_step: true,
                    }),
                )
            } else {
                (
                    SupportPhase::Double {
                        support: landed,
                        lift_tick: land_tick + ticks.double_support,
                    },
                    remaining,
                    Some(GaitEvent::Land {
                        foot: landed,
                        final_step: false,
                    }),
                )
            }
        }
        _ => (phase, stop_after, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticks() -> GaitTicks {
        GaitTicks {
            per_sample: 20,
            single_support: 140,
            double_support: 20,
            start_double_support: 20,
            steps_before_stop: 2,
        }
    }

    fn samples(from: u64, n: u64) -> Vec<u64> {
        (1..=n).map(|k| from + 20 * k).collect()
    }

    #[test]
    fn starts_walks_alternating_and_stops_aligned() {
        let mut g = Gait::standing(ticks());
        let mut events = Vec::new();
        for tick in 0..2000u64 {
            if tick % 20 == 0 {
                let walk = (160..800).contains(&tick);
                g.set_command(tick, walk, Foot::Right);
            }
            if let Some(e) = g.advance(tick) {
                events.push((tick, e));
            }
        }
        // First lift at 160 + 20 of the right foot, landing 140 ticks later.
        assert_eq!(events[0], (180, GaitEvent::Lift { foot: Foot::Right }));
        assert_eq!(
            events[1],
            (
                320,
                GaitEvent::Land {
                    foot: Foot::Right,
                    final_step: false
                }
            )
        );
        assert_eq!(events[2], (340, GaitEvent::Lift { foot: Foot::Left }));
        let lands: Vec<_> = events
            .iter()
            .filter_map(|(t, e)| match e {
                GaitEvent::Land { foot, final_step } => Some((*t, *foot, *final_step)),
                _ => None,
            })
            .collect();
        for w in lands.windows(2) {
            assert_ne!(w[0].1, w[1].1, "feet alternate");
            assert_eq!(w[1].0 - w[0].0, 160, "one step every 0.8 s");
        }
        let last = lands.last().unwrap();
        assert!(last.2, "the walk ends with the final aligned step");
        // Command zero at 800: the swing in progress lands (1) then one more (2).
        let after: Vec<_> = lands.iter().filter(|l| l.0 >= 800).collect();
        assert_eq!(after.len(), 2);
        assert_eq!(g.phase(), SupportPhase::Standing);
    }

    #[test]
    fn a_deferred_stop_lands_the_swing_free_and_stands_one_step_later() {
        let run = |defer: bool| {
            let mut g = Gait::standing(ticks());
            let mut lands = Vec::new();
            for tick in 0..2000u64 {
                if tick % 20 == 0 {
                    g.set_command(tick, (160..800).contains(&tick), Foot::Right);
                    // Once, while the final step of the stop is in the air.
                    if defer && g.swinging_final_step() && lands.len() == 4 {
                        g.defer_stop();
                        assert!(!g.swinging_final_step());
                    }
                }
                if let Some(GaitEvent::Land { final_step, .. }) = g.advance(tick) {
                    lands.push((tick, final_step));
                }
            }
            assert_eq!(g.phase(), SupportPhase::Standing);
            lands
        };
        let (plain, deferred) = (run(false), run(true));
        assert_eq!(plain.len(), 5);
        assert_eq!(deferred.len(), 6);
        assert_eq!(deferred[..4], plain[..4]);
        assert_eq!(deferred[4], (plain[4].0, false), "the swing lands free");
        assert_eq!(
            deferred[5],
            (plain[4].0 + 160, true),
            "one step later, aligned"
        );
        // Outside the final step it does nothing.
        let mut g = Gait::standing(ticks());
        g.defer_stop();
        assert_eq!(g, Gait::standing(ticks()));
    }

    #[test]
    fn preview_assigns_samples_to_supports() {
        let mut g = Gait::standing(ticks());
        g.set_command(0, true, Foot::Right);
        // Standing -> Starting: lift at 20.
        let mut p = GaitPreview::default();
        g.preview(&samples(0, 16), &mut p);
        assert_eq!(
            p.samples[0],
            SampleSupport::Single {
                foot: Foot::Left,
                anchor: Anchor::Known(Foot::Left)
            }
        );
        // Samples at 20..160 (8 samples) on the left, landing at 160 belongs to the left.
        for s in &p.samples[0..8] {
            assert!(matches!(
                s,
                SampleSupport::Single {
                    foot: Foot::Left,
                    ..
                }
            ));
        }
        // Then the right foot (step 0) carries 180..320.
        for s in &p.samples[8..16] {
            assert_eq!(
                *s,
                SampleSupport::Single {
                    foot: Foot::Right,
                    anchor: Anchor::Step(0)
                }
            );
        }
        assert_eq!(p.steps.len(), 1);
        assert_eq!(p.steps[0].previous, Anchor::Known(Foot::Left));
    }

    #[test]
    fn preview_of_a_stop_ends_in_aligned_double_support() {
        let mut g = Gait::standing(ticks());
        for tick in 0..=340u64 {
            if tick % 20 == 0 {
                g.set_command(tick, tick < 340, Foot::Right);
            }
            g.advance(tick);
        }
        // At 340 the right foot just lifted; it lands at 480, then the left (final) at 640.
        let mut p = GaitPreview::default();
        g.preview(&samples(340, 16), &mut p);
        assert_eq!(p.steps.len(), 2);
        assert!(!p.steps[0].aligned_stop);
        assert!(p.steps[1].aligned_stop);
        assert_eq!(p.steps[1].previous, Anchor::Step(0));
        assert_eq!(
            *p.samples.last().unwrap(),
            SampleSupport::DoubleAligned {
                foot: Foot::Right,
                anchor: Anchor::Step(0)
            }
        );
    }
}

//! The leg-mass terms of the three-point-mass CoP (3.43)-(3.44): at the replan instant and at
//! every sample, `κ (f̈_l + f̈_r)` and its rate `κ (f⃛_l + f⃛_r)` as affine functions of the
//! footstep variables ([`crate::three_mass`] derives `z = c − (h_w/g) c̈ + κ (f̈_l + f̈_r)`).
//!
//! The feet follow the swing polynomials (3.33)-(3.42) of [`Quintic`]: the foot in the air from
//! its current state to its landing, every later swing from rest at the previous landing of
//! that foot to its own landing; a foot on the ground does not accelerate. Each quintic is
//! linear in its target, so a foot's acceleration at time `τ` of a swing of duration `T` is
//! `q(τ) + u(τ) p_n` with `q` the polynomial to the origin and `u` the one from rest at 0 to 1
//! (and `u(τ) (p_n − p_0)` from rest): this is the `S_p ĉ_p + U_p P` of (3.43).

use super::{Lmpc, LmpcInput, ResolvedAnchor};
use crate::geometry::Vec2;
use crate::robot::Foot;
use crate::swing::Quintic;

/// Most footstep variables one leg term depends on: two (a swing's start and its landing) for
/// an acceleration, four for the sum of an acceleration and a rate in a Bézier control point.
const MAX_VARS: usize = 4;

/// `constant + Σ coef_j P_j` over footstep variables `j`, the same coefficients for x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LegTerm {
    /// The constant part (x, y), metres.
    pub(super) constant_m: Vec2,
    vars: [(usize, f64); MAX_VARS],
    len: usize,
}

impl LegTerm {
    /// Zero.
    pub(super) const ZERO: LegTerm = LegTerm {
        constant_m: Vec2::new(0.0, 0.0),
        vars: [(0, 0.0); MAX_VARS],
        len: 0,
    };

    /// The (variable, coefficient) pairs.
    pub(super) fn vars(&self) -> &[(usize, f64)] {
        &self.vars[..self.len]
    }

    /// Adds `coef` times the position of `anchor`.
    fn add_anchor(&mut self, anchor: &ResolvedAnchor, coef: f64) {
        self.constant_m += coef * anchor.offset_m;
        if let Some(j) = anchor.var {
            self.push(j, coef);
        }
    }

    fn push(&mut self, var: usize, coef: f64) {
        if let Some(slot) = self.vars[..self.len].iter_mut().find(|(v, _)| *v == var) {
            slot.1 += coef;
        } else if self.len < MAX_VARS {
            self.vars[self.len] = (var, coef);
            self.len += 1;
        }
    }

    /// `wa a + wb b`.
    pub(super) fn combine(a: &LegTerm, wa: f64, b: &LegTerm, wb: f64) -> LegTerm {
        let mut out = LegTerm::ZERO;
        out.constant_m = wa * a.constant_m + wb * b.constant_m;
        for &(j, c) in a.vars() {
            out.push(j, wa * c);
        }
        for &(j, c) in b.vars() {
            out.push(j, wb * c);
        }
        out
    }

    /// True if the term is not zero.
    fn is_zero(&self) -> bool {
        self.constant_m == Vec2::zeros() && self.vars().iter().all(|&(_, c)| c == 0.0)
    }

    fn scale(&mut self, k: f64) {
        self.constant_m *= k;
        for v in &mut self.vars[..self.len] {
            v.1 *= k;
        }
    }
}

/// The leg terms of one replan, point 0 the replan instant and point `k + 1` sample `k`.
#[derive(Debug, Clone)]
pub(super) struct LegScratch {
    /// `κ Σ f̈` at each point (the CoP's leg term).
    pub(super) cop: Vec<LegTerm>,
    /// `κ Σ f⃛` just after each point (the CoP rate at the start of the interval it begins).
    pub(super) rate_after: Vec<LegTerm>,
    /// `κ Σ f⃛` just before each point (the CoP rate at the end of the interval it ends).
    pub(super) rate_before: Vec<LegTerm>,
    /// The ticks of the points.
    ticks: Vec<u64>,
}

impl LegScratch {
    /// Room for a horizon of `horizon` samples.
    pub(super) fn new(horizon: usize) -> Self {
        Self {
            cop: Vec::with_capacity(horizon + 1),
            rate_after: Vec::with_capacity(horizon + 1),
            rate_before: Vec::with_capacity(horizon + 1),
            ticks: Vec::with_capacity(horizon + 1),
        }
    }

    /// The leg terms of `input` (step anchors `steps`), with the CoP coefficient `kappa_s2`
    /// and the control period `tick_s`.
    pub(super) fn preview(
        &mut self,
        input: &LmpcInput,
        steps: &[ResolvedAnchor],
        kappa_s2: f64,
        tick_s: f64,
    ) {
        let n = input.model.horizon;
        let first_ticks = (input.model.first_interval_s / tick_s).round() as u64;
        let now = input.sample_ticks[0].saturating_sub(first_ticks);
        self.ticks.clear();
        self.ticks.push(now);
        self.ticks.extend_from_slice(&input.sample_ticks[..n]);
        for v in [&mut self.cop, &mut self.rate_after, &mut self.rate_before] {
            v.clear();
            v.resize(n + 1, LegTerm::ZERO);
        }
        // Where each foot last stood (left, right).
        let mut last = [Foot::Left, Foot::Right].map(|foot| Lmpc::resolve_known(input, foot));
        for (j, step) in input.gait.steps.iter().enumerate() {
            let landing = steps[j];
            let start = last[step.foot.index()];
            last[step.foot.index()] = landing;
            match input.swing.filter(|_| j == 0 && step.lift_tick <= now) {
                // The foot in the air: from its state now.
                Some(sw) => {
                    let duration_s = step.land_tick.saturating_sub(now) as f64 * tick_s;
                    let unit = Quintic::to_rest(0.0, 0.0, 0.0, 1.0, duration_s);
                    let free = [0, 1].map(|axis| {
                        Quintic::to_rest(
                            sw.position_m[axis],
                            sw.velocity_m_s[axis],
                            sw.acceleration_m_s2[axis],
                            0.0,
                            duration_s,
                        )
                    });
                    self.add_swing((now, step.land_tick), tick_s, |term, t, which| {
                        let (value, gain) = match which {
                            Derivative::Acceleration => (
                                Vec2::new(free[0].eval(t).2, free[1].eval(t).2),
                                unit.eval(t).2,
                            ),
                            Derivative::Jerk => {
                                (Vec2::new(free[0].jerk(t), free[1].jerk(t)), unit.jerk(t))
                            }
                        };
                        term.constant_m += value;
                        term.add_anchor(&landing, gain);
                    });
                }
                // A later swing: from rest at the previous landing.
                None => {
                    let duration_s = step.land_tick.saturating_sub(step.lift_tick) as f64 * tick_s;
                    let unit = Quintic::to_rest(0.0, 0.0, 0.0, 1.0, duration_s);
                    self.add_swing(
                        (step.lift_tick, step.land_tick),
                        tick_s,
                        |term, t, which| {
                            let gain = match which {
                                Derivative::Acceleration => unit.eval(t).2,
                                Derivative::Jerk => unit.jerk(t),
                            };
                            term.add_anchor(&landing, gain);
                            term.add_anchor(&start, -gain);
                        },
                    );
                }
            }
        }
        for v in [&mut self.cop, &mut self.rate_after, &mut self.rate_before] {
            for term in v.iter_mut() {
                term.scale(kappa_s2);
            }
        }
    }

    /// True if a foot moves during interval `i` (from point `i` to point `i + 1`): its leg
    /// terms are not all zero.
    pub(super) fn moves(&self, i: usize) -> bool {
        !(self.cop[i].is_zero()
            && self.cop[i + 1].is_zero()
            && self.rate_after[i].is_zero()
            && self.rate_before[i + 1].is_zero())
    }

    /// Adds a swing over the ticks `[start, land]` to every point it covers: `add(term, t,
    /// derivative)` adds the foot's derivative at `t` seconds into the swing.
    fn add_swing(
        &mut self,
        (start, land): (u64, u64),
        tick_s: f64,
        mut add: impl FnMut(&mut LegTerm, f64, Derivative),
    ) {
        for (p, &tick) in self.ticks.iter().enumerate() {
            if tick < start || tick > land {
                continue;
            }
            let t = (tick - start) as f64 * tick_s;
            add(&mut self.cop[p], t, Derivative::Acceleration);
            if tick < land {
                add(&mut self.rate_after[p], t, Derivative::Jerk);
            }
            if tick > start {
                add(&mut self.rate_before[p], t, Derivative::Jerk);
            }
        }
    }
}

/// Which derivative of a foot position.
#[derive(Debug, Clone, Copy)]
enum Derivative {
    Acceleration,
    Jerk,
}

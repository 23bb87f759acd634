//! Swing-foot trajectories at the control period. Horizontally (and in yaw) a fifth-order
//! polynomial (3.33)-(3.42) from the foot's current position, velocity and acceleration to the
//! planned landing, with zero velocity and acceleration at touchdown; it is re-aimed at every
//! replan from the state it has then, so it stays continuous in velocity and acceleration.
//! Vertically the foot rises to the swing height and comes down with zero velocity.

/// A quintic `p(t) = a t^5 + b t^4 + c t^3 + d t^2 + e t + f` on `[0, duration_s]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    coefficients: [f64; 6],
    duration_s: f64,
}

impl Quintic {
    /// The polynomial of (3.37)-(3.42) from `(p0, v0, a0)` to `target` at `duration_s` with zero
    /// final velocity and acceleration. A non-positive duration gives a constant at `target`.
    pub fn to_rest(p0: f64, v0: f64, a0: f64, target: f64, duration_s: f64) -> Self {
        if duration_s <= 0.0 {
            return Self {
                coefficients: [0.0, 0.0, 0.0, 0.0, 0.0, target],
                duration_s: 0.0,
            };
        }
        let t = duration_s;
        let (t2, t3) = (t * t, t * t * t);
        let a = -0.5 * (a0 * t2 + 6.0 * v0 * t + 12.0 * p0 - 12.0 * target) / (t3 * t2);
        let b = 0.5 * (3.0 * a0 * t2 + 16.0 * v0 * t + 30.0 * p0 - 30.0 * target) / (t2 * t2);
        let c = -0.5 * (3.0 * a0 * t2 + 12.0 * v0 * t + 20.0 * p0 - 20.0 * target) / t3;
        Self {
            coefficients: [a, b, c, 0.5 * a0, v0, p0],
            duration_s,
        }
    }

    /// Position, velocity and acceleration at `t_s` (clamped to the duration).
    pub fn eval(&self, t_s: f64) -> (f64, f64, f64) {
        let t = t_s.clamp(0.0, self.duration_s);
        let [a, b, c, d, e, f] = self.coefficients;
        let p = ((((a * t + b) * t + c) * t + d) * t + e) * t + f;
        let v = (((5.0 * a * t + 4.0 * b) * t + 3.0 * c) * t + 2.0 * d) * t + e;
        let acc = ((20.0 * a * t + 12.0 * b) * t + 6.0 * c) * t + 2.0 * d;
        (p, v, acc)
    }

    /// Jerk `60 a t^2 + 24 b t + 6 c` at `t_s` (clamped to the duration), m/s^3.
    pub fn jerk(&self, t_s: f64) -> f64 {
        let t = t_s.clamp(0.0, self.duration_s);
        let [a, b, c, ..] = self.coefficients;
        (60.0 * a * t + 24.0 * b) * t + 6.0 * c
    }
}

/// Height of the swing foot at phase `s` in `[0, 1]` of its swing: `64 s^3 (1 - s)^3 h`,
/// which peaks at `h` mid-swing and leaves and reaches the ground with zero velocity and
/// acceleration.
pub fn lift_height_m(phase: f64, swing_height_m: f64) -> f64 {
    let s = phase.clamp(0.0, 1.0);
    64.0 * (s * (1.0 - s)).powi(3) * swing_height_m
}

/// A swing in progress: x, y and yaw polynomials re-aimed at `start_tick`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    /// Tick at which the polynomials start.
    pub start_tick: u64,
    /// Lift-off tick.
    pub lift_tick: u64,
    /// Touchdown tick.
    pub land_tick: u64,
    /// Horizontal x.
    pub x: Quintic,
    /// Horizontal y.
    pub y: Quintic,
    /// Yaw.
    pub yaw: Quintic,
}

/// Pose and velocity of a swing foot at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingSample {
    /// x, y, z (height above ground), metres.
    pub position_m: [f64; 3],
    /// Yaw, radians.
    pub yaw_rad: f64,
    /// Horizontal velocity, m/s.
    pub velocity_m_s: [f64; 2],
}

impl SwingTrajectory {
    /// A swing from rest at `(x, y, yaw)` lifting at `lift_tick`, aimed at `target`.
    pub fn lift(
        lift_tick: u64,
        land_tick: u64,
        from: (f64, f64, f64),
        target: (f64, f64, f64),
        tick_s: f64,
    ) -> Self {
        let d = (land_tick - lift_tick) as f64 * tick_s;
        Self {
            start_tick: lift_tick,
            lift_tick,
            land_tick,
            x: Quintic::to_rest(from.0, 0.0, 0.0, target.0, d),
            y: Quintic::to_rest(from.1, 0.0, 0.0, target.1, d),
            yaw: Quintic::to_rest(from.2, 0.0, 0.0, target.2, d),
        }
    }

    /// The same swing re-aimed at `tick` towards a new `target`, from its state at `tick`.
    pub fn reaim(&self, tick: u64, target: (f64, f64, f64), tick_s: f64) -> Self {
        let t = (tick.saturating_sub(self.start_tick)) as f64 * tick_s;
        let d = self.land_tick.saturating_sub(tick) as f64 * tick_s;
        let (x0, vx, ax) = self.x.eval(t);
        let (y0, vy, ay) = self.y.eval(t);
        let (w0, vw, aw) = self.yaw.eval(t);
        Self {
            start_tick: tick,
            lift_tick: self.lift_tick,
            land_tick: self.land_tick,
            x: Quintic::to_rest(x0, vx, ax, target.0, d),
            y: Quintic::to_rest(y0, vy, ay, target.1, d),
            yaw: Quintic::to_rest(w0, vw, aw, target.2, d),
        }
    }

    /// The foot at `tick`.
    pub fn sample(&self, tick: u64, tick_s: f64, swing_height_m: f64) -> SwingSample {
        let t = tick.saturating_sub(self.start_tick) as f64 * tick_s;
        let (x, vx, _) = self.x.eval(t);
        let (y, vy, _) = self.y.eval(t);
        let (yaw, _, _) = self.yaw.eval(t);
        let span = self.land_tick.saturating_sub(self.lift_tick).max(1) as f64;
        let phase = tick.saturating_sub(self.lift_tick) as f64 / span;
        SwingSample {
            position_m: [x, y, lift_height_m(phase, swing_height_m)],
            yaw_rad: yaw,
            velocity_m_s: [vx, vy],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_meets_its_boundary_conditions() {
        let q = Quintic::to_rest(0.1, 0.3, -2.0, 0.5, 0.4);
        let (p, v, a) = q.eval(0.0);
        assert!((p - 0.1).abs() < 1e-12 && (v - 0.3).abs() < 1e-12 && (a + 2.0).abs() < 1e-12);
        let (p, v, a) = q.eval(0.4);
        assert!((p - 0.5).abs() < 1e-12 && v.abs() < 1e-9 && a.abs() < 1e-8);
    }

    #[test]
    fn reaiming_keeps_velocity_and_acceleration_continuous() {
        let dt = 0.005;
        let s = SwingTrajectory::lift(0, 140, (0.0, -0.1, 0.0), (0.2, -0.1, 0.1), dt);
        let r = s.reaim(60, (0.25, -0.12, 0.05), dt);
        let t = 60.0 * dt;
        let before = (s.x.eval(t), s.y.eval(t));
        let after = (r.x.eval(0.0), r.y.eval(0.0));
        assert!((before.0.1 - after.0.1).abs() < 1e-12);
        assert!((before.0.2 - after.0.2).abs() < 1e-12);
        assert!((before.1.1 - after.1.1).abs() < 1e-12);
        let end = r.sample(140, dt, 0.05);
        assert!((end.position_m[0] - 0.25).abs() < 1e-12);
        assert!(end.position_m[2].abs() < 1e-12);
        assert!((s.sample(70, dt, 0.05).position_m[2] - 0.05).abs() < 1e-12);
    }
}

//! Settings of the fake robot, read from TOML or JSON by the process edge, and their
//! validation. Every validation error names the offending key (dotted for tables, as in
//! `noise.velocity_std_m_s`) and the value found.
//!
//! The plant is layered; each layer is switched by its own keys:
//! - **CoP response**: [`FakeRobotSettings::cop_lag_s`] (first-order lag) and
//!   [`FakeRobotSettings::saturate_cop`] (the commanded CoP clamped to the real soles);
//! - **stabilizer**: [`StabilizerSettings`] (`[fake_robot.stabilizer]`), the DCM feedback of a
//!   whole-body tracker, its gains placed for the lag;
//! - **sensing**: [`FakeRobotSettings::estimate_delay_ticks`],
//!   [`FakeRobotSettings::velocity_filter`] and [`NoiseSettings`];
//! - **body** ([`FakeRobotSettings::body`], [`PlantBody`]): a point mass, or the multi-body
//!   robot of the URDF whose legs move the CoP away from the LIPM's;
//! - **falls**: the capture-point criterion (always on), and the emergency criterion of the
//!   CoP held at the border ([`FakeRobotSettings::cop_check_margin_m`],
//!   [`FakeRobotSettings::cop_hold_fall_s`]).
//!
//! [`FakeRobotSettings::default`] is the *ideal* plant, the controller's own model (no lag, no
//! saturation, no stabilizer, no delay, no filter); [`FakeRobotSettings::realistic`] is the
//! tracker of a real HRP-2 with the published figures.

use serde::{Deserialize, Serialize};

/// The longest estimate delay the fake robot can buffer, ticks.
pub const MAX_ESTIMATE_DELAY_TICKS: u32 = 4;

/// Why fake-robot settings were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FakeRobotSettingsError {
    /// A value is NaN or infinite.
    #[error("key `{}`: {}", self.key(), self.reason())]
    NotFinite {
        /// The offending key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
    /// A time constant or standard deviation is negative.
    #[error("key `{}`: {}", self.key(), self.reason())]
    Negative {
        /// The offending key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
    /// A value outside its range (other than negative).
    #[error("key `{}`: {}", self.key(), self.reason())]
    OutOfRange {
        /// The offending key.
        key: &'static str,
        /// The value found.
        value: f64,
        /// The range, in words.
        expected: &'static str,
    },
}

impl FakeRobotSettingsError {
    /// The offending key, relative to the settings' table.
    pub fn key(&self) -> &'static str {
        match self {
            Self::NotFinite { key, .. }
            | Self::Negative { key, .. }
            | Self::OutOfRange { key, .. } => key,
        }
    }

    /// Why the value was rejected, without the key.
    pub fn reason(&self) -> String {
        match self {
            Self::NotFinite { value, .. } => format!("must be finite, got {value}"),
            Self::Negative { value, .. } => format!("must be >= 0, got {value}"),
            Self::OutOfRange {
                value, expected, ..
            } => format!("must be {expected}, got {value}"),
        }
    }
}

/// How the fake robot tracks the reference and how noisy its estimate is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FakeRobotSettings {
    /// Time constant `T_z` of the first-order lag `p' = (z_cmd - p) / T_z` with which the
    /// realized CoP `p` follows the commanded one `z_cmd` (the reference, plus the
    /// stabilizer's correction when it is on; it ramps over each tick to its new value),
    /// seconds; 0 is perfect tracking. Default 0, the assumption of the LMPC, which does not
    /// model the tracker. A real HRP-2: 0.04 s (hrpsys-base's ZMP delay time constant), 0.055 s
    /// in its newer versions; [`Self::realistic`] takes 0.05 s.
    #[serde(default = "FakeRobotSettings::default_cop_lag_s")]
    pub cop_lag_s: f64,
    /// Saturation of the CoP at the real support polygon (the stance sole in single support,
    /// the hull of both soles in double support, no safety margin): the commanded CoP is
    /// clamped to its closest point in the polygon before the lag acts on it, which keeps the
    /// realized CoP inside (the polygon is convex and the lag a convex combination); when the
    /// support changes, the realized CoP is carried to the new polygon at once (a lifted foot
    /// carries no load). Each tick with the commanded CoP outside counts in
    /// `FakeRobotStats::cop_saturations`. Default `false` (the ideal plant realizes any CoP;
    /// a referenced CoP outside the soles is still counted as a violation); `true` in
    /// [`Self::realistic`].
    #[serde(default)]
    pub saturate_cop: bool,
    /// The robot's own stabilizer (`[fake_robot.stabilizer]`): off by default.
    #[serde(default)]
    pub stabilizer: StabilizerSettings,
    /// Transport delay of the state estimate, ticks (0..=4): the estimate returned after tick
    /// `k` describes the state after tick `k - delay` (the initial state before that).
    /// Default 0; 1 (5 ms) in [`Self::realistic`].
    #[serde(default)]
    pub estimate_delay_ticks: u32,
    /// Low-pass filter of the estimated CoM velocity, the weight of the previous estimate in
    /// `v = a v_prev + (1 - a) v_new`, applied once per tick (0..1, 0 = off). hrpsys-base: 0.9
    /// at 5 ms (a cut-off of about 3.4 Hz). Default 0; 0.9 in [`Self::realistic`].
    #[serde(default)]
    pub velocity_filter: f64,
    /// Emergency fall criterion (hrpsys-base's `cop_check_margin`): the realized CoP counts as
    /// held at the border of the support when it is within this distance of it (or
    /// outside), metres. Default 0.02.
    #[serde(default = "FakeRobotSettings::default_cop_check_margin_m")]
    pub cop_check_margin_m: f64,
    /// Emergency fall criterion: the robot has fallen when its realized CoP has been held at
    /// the border (within [`Self::cop_check_margin_m`]) while the commanded CoP was outside
    /// the support for longer than this, seconds (0 = criterion off). Default 0.1.
    #[serde(default = "FakeRobotSettings::default_cop_hold_fall_s")]
    pub cop_hold_fall_s: f64,
    /// Noise of the state estimate.
    #[serde(default)]
    pub noise: NoiseSettings,
    /// Seed of the noise generator: the same seed gives the same noise sequence.
    #[serde(default)]
    pub seed: u64,
    /// What the ground's CoP acts on: `"lipm"` (default, a point mass at the LIPM height) or
    /// `"multibody"` (the whole robot of the URDF follows the references, and the CoP its
    /// legs' motion adds acts on the CoM: `fake_robot::WholeBody`).
    #[serde(default)]
    pub body: PlantBody,
}

/// What the CoP the ground exerts acts on (`body`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PlantBody {
    /// A point mass at the LIPM height: the controller's own model.
    #[default]
    #[serde(rename = "lipm")]
    Lipm,
    /// The multi-body robot of the URDF ([`super::WholeBody`]), which the process edges
    /// load from the robot file and attach with [`super::FakeRobot::with_whole_body`].
    #[serde(rename = "multibody")]
    MultiBody,
}

/// The stabilizer of a whole-body tracker: a feedback on the DCM (capture point)
/// `xi = c + c' / omega` that outputs the commanded CoP, as in mc_rtc's LIPM stabilizer and
/// hrpsys-base (the pole placement with ZMP lag of Morisawa et al. 2014 and Kajita et al.
/// 2010). With `e = xi - xi_ref` (measured minus referenced), `p` the realized CoP and `z_ref`
/// the referenced one,
///
/// `z_cmd = z_ref + k_zp e + k_zi I + k_zd e'`, with `e' = omega (e - (p - z_ref))`
///
/// and `I` the exponentially forgotten integral `I' = e - I / T_i` ([`Self::integral_time_s`]),
/// the target `xi_ref` being the capture point of the previous reference (the one for now),
/// the law skipped after a missed reference. The stabilizer sees the true state and the actual
/// CoP (the tracker's own estimator and force sensors); the delay, the filter and the noise
/// are those of the published estimate only. The integral has no anti-windup: under
/// saturation the CoP is clamped, not the integral.
/// Converted to the DCM gains of mc_rtc: `K_p = omega (k_zp - 1)`, `K_i = omega T_i k_zi`,
/// `K_d = omega k_zd`.
///
/// **How the gains follow from the poles.** The DCM obeys `e' = omega (e - e_p)` and the CoP a
/// lag `e_p' = omega_z (u - e_p)`, with `e_p = p - z_ref` and `u = z_cmd - z_ref`. With the
/// integral `I' = e` (no forgetting), the state `(I, e, e_p)` has the closed-loop matrix
///
/// ```text
/// [ 0                 1                              0                         ]
/// [ 0                 omega                          -omega                    ]
/// [ omega_z k_zi      omega_z (k_zp + omega k_zd)    -omega_z (1 + omega k_zd) ]
/// ```
///
/// whose characteristic polynomial is
///
/// ```text
/// s^3 + (omega_z (1 + omega k_zd) - omega) s^2 + omega omega_z (k_zp - 1) s + omega omega_z k_zi
/// ```
///
/// (the `k_zd` terms cancel in `s`). Equal to `(s - alpha)(s - beta)(s - gamma)`, it gives
/// `k_zp = (alpha beta + beta gamma + gamma alpha + omega omega_z) / (omega omega_z)`,
/// `k_zi = -alpha beta gamma / (omega omega_z)` and
/// `k_zd = -(alpha + beta + gamma + omega_z - omega) / (omega omega_z)`: the formulas of the
/// notes. Computed once at construction ([`StabilizerGains::placed`]); each explicit gain
/// overrides its placed value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilizerSettings {
    /// The stabilizer is on. Default `false`: the commanded CoP is the referenced one (the
    /// open plant); `true` in [`FakeRobotSettings::realistic`].
    #[serde(default)]
    pub enabled: bool,
    /// The closed-loop poles `(alpha, beta, gamma)`, 1/s, each < 0. Default `[-10, -5, -1]`
    /// (mc_rtc's defaults).
    #[serde(default = "StabilizerSettings::default_poles")]
    pub poles: [f64; 3],
    /// The CoP lag rate `omega_z` the gains are placed for, 1/s (> 0). Default 10 (mc_rtc's
    /// default); 20 in [`FakeRobotSettings::realistic`], the inverse of its lag
    /// ([`FakeRobotSettings::cop_lag_s`]): the gains placed for the tracker's own lag.
    #[serde(default = "StabilizerSettings::default_zmp_lag_rate_s")]
    pub zmp_lag_rate_s: f64,
    /// Time constant `T_i` of the forgetting of the integral, seconds (> 0). Default 10
    /// (mc_rtc on HRP-4; 30 s on HRP-2 DRC).
    #[serde(default = "StabilizerSettings::default_integral_time_s")]
    pub integral_time_s: f64,
    /// Explicit `k_zp` (CoP per metre of DCM error), instead of the placed one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_zp: Option<f64>,
    /// Explicit `k_zi` (CoP per metre-second of integrated DCM error, 1/s), instead of the
    /// placed one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_zi: Option<f64>,
    /// Explicit `k_zd` (CoP per m/s of DCM error rate, s), instead of the placed one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_zd: Option<f64>,
}

/// The gains of the stabilizer's CoP law (see [`StabilizerSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilizerGains {
    /// On the DCM error, dimensionless.
    pub k_zp: f64,
    /// On its forgotten integral, 1/s.
    pub k_zi: f64,
    /// On its rate, s.
    pub k_zd: f64,
}

impl StabilizerGains {
    /// No feedback.
    pub const ZERO: Self = Self {
        k_zp: 0.0,
        k_zi: 0.0,
        k_zd: 0.0,
    };

    /// The gains that put the poles of the DCM with a CoP lag of rate `omega_z` at `poles`,
    /// for a pendulum of natural frequency `omega` (see [`StabilizerSettings`]).
    pub fn placed(poles: [f64; 3], omega: f64, omega_z: f64) -> Self {
        let [a, b, c] = poles;
        let w = omega * omega_z;
        Self {
            k_zp: (a * b + b * c + c * a + w) / w,
            k_zi: -a * b * c / w,
            k_zd: -(a + b + c + omega_z - omega) / w,
        }
    }

    /// The same gains as mc_rtc's DCM gains `(K_p, K_i, K_d)` for an integral forgotten over
    /// `integral_time_s`.
    pub fn dcm_gains(&self, omega: f64, integral_time_s: f64) -> [f64; 3] {
        [
            omega * (self.k_zp - 1.0),
            omega * integral_time_s * self.k_zi,
            omega * self.k_zd,
        ]
    }

    /// Whether every gain is zero (the open plant).
    pub fn is_zero(&self) -> bool {
        *self == Self::ZERO
    }
}

impl StabilizerSettings {
    fn default_poles() -> [f64; 3] {
        [-10.0, -5.0, -1.0]
    }
    fn default_zmp_lag_rate_s() -> f64 {
        10.0
    }
    fn default_integral_time_s() -> f64 {
        10.0
    }

    /// The gains in force for a pendulum of natural frequency `omega`: zero when off, else the
    /// placed ones with the explicit ones in their place.
    pub fn gains(&self, omega: f64) -> StabilizerGains {
        if !self.enabled {
            return StabilizerGains::ZERO;
        }
        let placed = StabilizerGains::placed(self.poles, omega, self.zmp_lag_rate_s);
        StabilizerGains {
            k_zp: self.k_zp.unwrap_or(placed.k_zp),
            k_zi: self.k_zi.unwrap_or(placed.k_zi),
            k_zd: self.k_zd.unwrap_or(placed.k_zd),
        }
    }

    /// The pole-placed stabilizer, on.
    pub fn on() -> Self {
        Self {
            enabled: true,
            ..Self::default()
        }
    }
}

impl Default for StabilizerSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            poles: Self::default_poles(),
            zmp_lag_rate_s: Self::default_zmp_lag_rate_s(),
            integral_time_s: Self::default_integral_time_s(),
            k_zp: None,
            k_zi: None,
            k_zd: None,
        }
    }
}

/// Standard deviations of the zero-mean Gaussian noise added to each axis of the estimated
/// CoM state, independently at every step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSettings {
    /// CoM position noise, metres (default 1e-4: a tenth of a millimetre, a kinematic
    /// estimate from encoders).
    #[serde(default = "NoiseSettings::default_position_std_m")]
    pub position_std_m: f64,
    /// CoM velocity noise, m/s (default 1e-3).
    #[serde(default = "NoiseSettings::default_velocity_std_m_s")]
    pub velocity_std_m_s: f64,
    /// CoM acceleration noise, m/s^2 (default 1e-2: 0.8 mm of CoP through `h/g`, the
    /// resolution of a force-sensor CoP).
    #[serde(default = "NoiseSettings::default_acceleration_std_m_s2")]
    pub acceleration_std_m_s2: f64,
}

impl FakeRobotSettings {
    fn default_cop_lag_s() -> f64 {
        0.0
    }
    fn default_cop_check_margin_m() -> f64 {
        0.02
    }
    fn default_cop_hold_fall_s() -> f64 {
        0.1
    }

    /// The tracker of a real HRP-2, with the published figures: a CoP lag of 0.05 s (between
    /// hrpsys-base's 0.04 and 0.055 s), the CoP saturated at the soles, the pole-placed
    /// stabilizer on (poles -10, -5, -1, integral forgotten over 10 s) with its gains placed
    /// for that lag (rate 1 / 0.05 s = 20 /s, as hrpsys-base places its gains with its own
    /// ZMP delay time constant; mc_rtc's default rate of 10 /s, placed for a lag of 0.1 s,
    /// lets the open-loop walk fall at lags of 0.05 s and above), the
    /// estimate one tick late with hrpsys-base's velocity filter (0.9) and the default noise,
    /// the emergency fall after 0.1 s at the border (20 mm).
    pub fn realistic() -> Self {
        const LAG_S: f64 = 0.05;
        Self {
            cop_lag_s: LAG_S,
            saturate_cop: true,
            stabilizer: StabilizerSettings {
                zmp_lag_rate_s: 1.0 / LAG_S,
                ..StabilizerSettings::on()
            },
            estimate_delay_ticks: 1,
            velocity_filter: 0.9,
            ..Self::default()
        }
    }

    /// Checks every value; the error names the first offending key.
    pub fn validate(&self) -> Result<(), FakeRobotSettingsError> {
        let n = &self.noise;
        let s = &self.stabilizer;
        [
            ("cop_lag_s", self.cop_lag_s),
            ("velocity_filter", self.velocity_filter),
            ("cop_check_margin_m", self.cop_check_margin_m),
            ("cop_hold_fall_s", self.cop_hold_fall_s),
            ("noise.position_std_m", n.position_std_m),
            ("noise.velocity_std_m_s", n.velocity_std_m_s),
            ("noise.acceleration_std_m_s2", n.acceleration_std_m_s2),
        ]
        .into_iter()
        .try_for_each(|(key, value)| non_negative(key, value))?;
        if self.velocity_filter >= 1.0 {
            return Err(FakeRobotSettingsError::OutOfRange {
                key: "velocity_filter",
                value: self.velocity_filter,
                expected: "in [0, 1)",
            });
        }
        if self.estimate_delay_ticks > MAX_ESTIMATE_DELAY_TICKS {
            return Err(FakeRobotSettingsError::OutOfRange {
                key: "estimate_delay_ticks",
                value: f64::from(self.estimate_delay_ticks),
                expected: "at most 4",
            });
        }
        let keys = [
            "stabilizer.poles[0]",
            "stabilizer.poles[1]",
            "stabilizer.poles[2]",
        ];
        for (key, value) in keys.into_iter().zip(s.poles) {
            finite(key, value)?;
            if value >= 0.0 {
                return Err(FakeRobotSettingsError::OutOfRange {
                    key,
                    value,
                    expected: "< 0 (a stable pole)",
                });
            }
        }
        for (key, value) in [
            ("stabilizer.zmp_lag_rate_s", s.zmp_lag_rate_s),
            ("stabilizer.integral_time_s", s.integral_time_s),
        ] {
            finite(key, value)?;
            if value <= 0.0 {
                return Err(FakeRobotSettingsError::OutOfRange {
                    key,
                    value,
                    expected: "> 0",
                });
            }
        }
        for (key, value) in [
            ("stabilizer.k_zp", s.k_zp),
            ("stabilizer.k_zi", s.k_zi),
            ("stabilizer.k_zd", s.k_zd),
        ] {
            if let Some(v) = value {
                finite(key, v)?;
            }
        }
        Ok(())
    }
}

impl Default for FakeRobotSettings {
    /// The ideal plant: the controller's own model.
    fn default() -> Self {
        Self {
            cop_lag_s: Self::default_cop_lag_s(),
            saturate_cop: false,
            stabilizer: StabilizerSettings::default(),
            estimate_delay_ticks: 0,
            velocity_filter: 0.0,
            cop_check_margin_m: Self::default_cop_check_margin_m(),
            cop_hold_fall_s: Self::default_cop_hold_fall_s(),
            noise: NoiseSettings::default(),
            seed: 0,
            body: PlantBody::Lipm,
        }
    }
}

impl NoiseSettings {
    fn default_position_std_m() -> f64 {
        1e-4
    }
    fn default_velocity_std_m_s() -> f64 {
        1e-3
    }
    fn default_acceleration_std_m_s2() -> f64 {
        1e-2
    }

    /// No noise at all.
    pub fn none() -> Self {
        Self {
            position_std_m: 0.0,
            velocity_std_m_s: 0.0,
            acceleration_std_m_s2: 0.0,
        }
    }
}

impl Default for NoiseSettings {
    fn default() -> Self {
        Self {
            position_std_m: Self::default_position_std_m(),
            velocity_std_m_s: Self::default_velocity_std_m_s(),
            acceleration_std_m_s2: Self::default_acceleration_std_m_s2(),
        }
    }
}

fn finite(key: &'static str, value: f64) -> Result<(), FakeRobotSettingsError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(FakeRobotSettingsError::NotFinite { key, value })
    }
}

fn non_negative(key: &'static str, value: f64) -> Result<(), FakeRobotSettingsError> {
    finite(key, value)?;
    if value < 0.0 {
        Err(FakeRobotSettingsError::Negative { key, value })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_missing_keys_and_validate() {
        let s: FakeRobotSettings =
            toml::from_str("seed = 7\n[noise]\nposition_std_m = 0.0\n").expect("parses");
        assert_eq!(s.seed, 7);
        assert_eq!(s.cop_lag_s, 0.0);
        assert_eq!(s.noise.position_std_m, 0.0);
        assert_eq!(s.noise.velocity_std_m_s, 1e-3);
        assert_eq!(s.validate(), Ok(()));
        assert_eq!(FakeRobotSettings::default().validate(), Ok(()));
    }

    #[test]
    fn unknown_keys_are_rejected_with_their_name() {
        let e = toml::from_str::<FakeRobotSettings>("cop_lag = 0.01\n").unwrap_err();
        assert!(e.to_string().contains("cop_lag"), "{e}");
        let e = toml::from_str::<FakeRobotSettings>("[noise]\nposition_std = 0.1\n").unwrap_err();
        assert!(e.to_string().contains("position_std"), "{e}");
    }

    #[test]
    fn validation_names_the_bad_key() {
        let mut s = FakeRobotSettings::default();
        s.noise.velocity_std_m_s = -1e-3;
        let e = s.validate().unwrap_err();
        assert_eq!(
            e,
            FakeRobotSettingsError::Negative {
                key: "noise.velocity_std_m_s",
                value: -1e-3
            }
        );
        assert!(e.to_string().contains("`noise.velocity_std_m_s`"), "{e}");
        let s = FakeRobotSettings {
            cop_lag_s: f64::NAN,
            ..FakeRobotSettings::default()
        };
        let e = s.validate().unwrap_err();
        assert!(matches!(
            e,
            FakeRobotSettingsError::NotFinite {
                key: "cop_lag_s",
                ..
            }
        ));
        let mut s = FakeRobotSettings::default();
        s.noise.acceleration_std_m_s2 = f64::INFINITY;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("acceleration_std_m_s2")
        );
        let mut s = FakeRobotSettings::realistic();
        assert_eq!(s.validate(), Ok(()));
        s.stabilizer.poles[1] = 2.0;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("`stabilizer.poles[1]`")
        );
        let mut s = FakeRobotSettings::realistic();
        s.velocity_filter = 1.0;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("`velocity_filter`")
        );
        s.velocity_filter = 0.5;
        s.estimate_delay_ticks = 9;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("`estimate_delay_ticks`")
        );
        s.estimate_delay_ticks = 1;
        s.stabilizer.k_zi = Some(f64::NAN);
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("`stabilizer.k_zi`")
        );
    }

    #[test]
    fn the_stabilizer_table_parses_and_explicit_gains_override_the_placed_ones() {
        let s: FakeRobotSettings =
            toml::from_str("[stabilizer]\nenabled = true\nk_zi = 0.0\n").expect("parses");
        let omega = (9.81f64 / 0.814).sqrt();
        let placed = StabilizerGains::placed([-10.0, -5.0, -1.0], omega, 10.0);
        let gains = s.stabilizer.gains(omega);
        assert_eq!(
            (gains.k_zp, gains.k_zi, gains.k_zd),
            (placed.k_zp, 0.0, placed.k_zd)
        );
        assert!(
            FakeRobotSettings::default()
                .stabilizer
                .gains(omega)
                .is_zero()
        );
        let e = toml::from_str::<FakeRobotSettings>("[stabilizer]\ngain = 1.0\n").unwrap_err();
        assert!(e.to_string().contains("gain"), "{e}");
    }
}

//! Settings of the fake robot, read from TOML or JSON by the process edge, and their
//! validation. Every validation error names the offending key (dotted for tables, as in
//! `noise.velocity_std_m_s`) and the value found.

use serde::{Deserialize, Serialize};

/// Why fake-robot settings were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FakeRobotSettingsError {
    /// A value is NaN or infinite.
    #[error("key `{key}`: must be finite, got {value}")]
    NotFinite {
        /// The offending key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
    /// A time constant or standard deviation is negative.
    #[error("key `{key}`: must be >= 0, got {value}")]
    Negative {
        /// The offending key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
}

/// How the fake robot tracks the reference and how noisy its estimate is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FakeRobotSettings {
    /// Time constant of the first-order lag with which the actual CoP follows the referenced
    /// one (which ramps over each tick to the new reference), seconds; 0 is perfect tracking.
    /// Default 0, the assumption of the LMPC, which does not model the tracker. Measured with
    /// the daemon's core replanning every tick from the measured state, a 0.3 m/s walk of
    /// HRP-2 survives 10 ms of lag without noise and 5 ms with the default noise
    /// (`tests/physics/daemon_closed_loop.rs`); replanning every 0.1 s it falls from a few ms.
    #[serde(default = "FakeRobotSettings::default_cop_lag_s")]
    pub cop_lag_s: f64,
    /// Gain `k` of the robot's own stabilizer on the capture point (DCM): the CoP it realizes
    /// is `r + k (xi - xi_ref)`, with `xi = c + c' / omega` its capture point and `xi_ref` the
    /// referenced one, so a tracking error decays as `exp(omega (1 - k) t)` for `k > 1`.
    /// Default 0: no stabilizer, the CoP reference is realized as is (then only measured
    /// feedback in the daemon keeps the robot upright; with `feedback = "model"` the
    /// open-loop pendulum diverges from any tiny mismatch, as a real robot would).
    #[serde(default)]
    pub stabilizer_gain: f64,
    /// Noise of the state estimate.
    #[serde(default)]
    pub noise: NoiseSettings,
    /// Seed of the noise generator: the same seed gives the same noise sequence.
    #[serde(default)]
    pub seed: u64,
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

    /// Checks every value; the error names the first offending key.
    pub fn validate(&self) -> Result<(), FakeRobotSettingsError> {
        let n = &self.noise;
        [
            ("cop_lag_s", self.cop_lag_s),
            ("stabilizer_gain", self.stabilizer_gain),
            ("noise.position_std_m", n.position_std_m),
            ("noise.velocity_std_m_s", n.velocity_std_m_s),
            ("noise.acceleration_std_m_s2", n.acceleration_std_m_s2),
        ]
        .into_iter()
        .try_for_each(|(key, value)| non_negative(key, value))
    }
}

impl Default for FakeRobotSettings {
    fn default() -> Self {
        Self {
            cop_lag_s: Self::default_cop_lag_s(),
            stabilizer_gain: 0.0,
            noise: NoiseSettings::default(),
            seed: 0,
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

fn non_negative(key: &'static str, value: f64) -> Result<(), FakeRobotSettingsError> {
    if !value.is_finite() {
        Err(FakeRobotSettingsError::NotFinite { key, value })
    } else if value < 0.0 {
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
            stabilizer_gain: 0.0,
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
    }
}

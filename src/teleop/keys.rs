//! The keyboard mapping of `walkgen teleop`, as a pure state machine: a key changes the
//! command by one increment, within limits. The terminal edge ([`super::terminal`]) turns raw
//! bytes into [`Key`]s.

use crate::controller::TrunkVelocity;

/// A key the teleop understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Up arrow or `w`: faster forward.
    Forward,
    /// Down arrow or `s`: slower forward (backward).
    Backward,
    /// `a`: more to the left.
    Left,
    /// `d`: more to the right.
    Right,
    /// Left arrow or `q`: turn left (counter-clockwise).
    TurnLeft,
    /// Right arrow or `e`: turn right.
    TurnRight,
    /// Space: zero command (the robot steps to a stop).
    Stop,
    /// `x`, Esc or Ctrl-C: zero command, then quit.
    Quit,
}

/// Increments and limits of the keyboard teleop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyStep {
    /// Per key press, m/s.
    pub speed_m_s: f64,
    /// Per key press, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Limit of |vx| and |vy|, m/s.
    pub max_speed_m_s: f64,
    /// Limit of |wz|, rad/s.
    pub max_yaw_rate_rad_s: f64,
}

impl Default for KeyStep {
    fn default() -> Self {
        Self {
            speed_m_s: 0.05,
            yaw_rate_rad_s: 0.1,
            max_speed_m_s: 0.4,
            max_yaw_rate_rad_s: 0.6,
        }
    }
}

/// Decodes the bytes of one read from a raw terminal into keys (arrow keys arrive as the
/// escape sequences `ESC [ A` .. `ESC [ D`).
pub fn decode(bytes: &[u8], out: &mut Vec<Key>) {
    let mut i = 0;
    while i < bytes.len() {
        let key = match bytes[i] {
            0x1b if bytes.get(i + 1) == Some(&b'[') && i + 2 < bytes.len() => {
                i += 2;
                match bytes[i] {
                    b'A' => Some(Key::Forward),
                    b'B' => Some(Key::Backward),
                    b'C' => Some(Key::TurnRight),
                    b'D' => Some(Key::TurnLeft),
                    _ => None,
                }
            }
            0x1b | 0x03 | b'x' | b'X' => Some(Key::Quit),
            b'w' | b'W' => Some(Key::Forward),
            b's' | b'S' => Some(Key::Backward),
            b'a' | b'A' => Some(Key::Left),
            b'd' | b'D' => Some(Key::Right),
            b'q' | b'Q' => Some(Key::TurnLeft),
            b'e' | b'E' => Some(Key::TurnRight),
            b' ' => Some(Key::Stop),
            _ => None,
        };
        out.extend(key);
        i += 1;
    }
}

/// The command after `key`.
pub fn apply(command: TrunkVelocity, key: Key, step: &KeyStep) -> TrunkVelocity {
    let clamp = |v: f64, max: f64| v.clamp(-max, max);
    let mut c = command;
    match key {
        Key::Forward => c.vx_m_s = clamp(c.vx_m_s + step.speed_m_s, step.max_speed_m_s),
        Key::Backward => c.vx_m_s = clamp(c.vx_m_s - step.speed_m_s, step.max_speed_m_s),
        Key::Left => c.vy_m_s = clamp(c.vy_m_s + step.speed_m_s, step.max_speed_m_s),
        Key::Right => c.vy_m_s = clamp(c.vy_m_s - step.speed_m_s, step.max_speed_m_s),
        Key::TurnLeft => {
            c.wz_rad_s = clamp(c.wz_rad_s + step.yaw_rate_rad_s, step.max_yaw_rate_rad_s)
        }
        Key::TurnRight => {
            c.wz_rad_s = clamp(c.wz_rad_s - step.yaw_rate_rad_s, step.max_yaw_rate_rad_s)
        }
        Key::Stop | Key::Quit => c = TrunkVelocity::default(),
    }
    // Keep exact zeros after +/- round trips.
    for v in [&mut c.vx_m_s, &mut c.vy_m_s, &mut c.wz_rad_s] {
        if v.abs() < 1e-9 {
            *v = 0.0;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrows_and_letters_decode_to_the_same_keys() {
        let mut keys = Vec::new();
        decode(b"\x1b[A\x1b[B\x1b[C\x1b[Dwsadqe x", &mut keys);
        use Key::*;
        assert_eq!(
            keys,
            vec![
                Forward, Backward, TurnRight, TurnLeft, Forward, Backward, Left, Right, TurnLeft,
                TurnRight, Stop, Quit
            ]
        );
        keys.clear();
        decode(b"\x1b", &mut keys);
        assert_eq!(keys, vec![Quit]);
    }

    #[test]
    fn keys_step_the_command_within_limits_and_back_to_exact_zero() {
        let step = KeyStep::default();
        let mut c = TrunkVelocity::default();
        for _ in 0..20 {
            c = apply(c, Key::Forward, &step);
        }
        assert_eq!(c.vx_m_s, step.max_speed_m_s);
        for _ in 0..8 {
            c = apply(c, Key::Backward, &step);
        }
        assert_eq!(c.vx_m_s, 0.0);
        c = apply(c, Key::TurnLeft, &step);
        c = apply(c, Key::Right, &step);
        assert!((c.wz_rad_s - 0.1).abs() < 1e-12 && (c.vy_m_s + 0.05).abs() < 1e-12);
        assert!(!apply(c, Key::Stop, &step).is_walking());
    }
}

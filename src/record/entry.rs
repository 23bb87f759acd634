//! What the tick hands to the logger: [`Entry`], one fixed-size `Copy` value per received
//! input, per tick and per status, and the byte view of the wire messages ([`Plain`]) that
//! makes a recording replay bit for bit (a JSON number cannot carry a NaN or every bit of a
//! float through every reader; the bytes can).

use crate::daemon::{CommandVerdict, PlanVerdict, StateVerdict};
use crate::msg::{self, DaemonStatus, WalkingReference};

/// What the QP of one tick did (the `/walkgen/qp` channel).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QpStats {
    /// A QP was solved or attempted at this tick.
    pub solved: bool,
    /// The solver returned a solution.
    pub ok: bool,
    /// Solver iterations (interior-point iterations, or active-set additions and removals).
    pub iterations: u32,
    /// Rows of the active set at the solution; -1 when the solver keeps none (Clarabel, a
    /// failed solve).
    pub active_set: i32,
    /// Constraint rows of the QP.
    pub rows: u32,
    /// Variables of the QP.
    pub variables: u32,
    /// The solve started from the previous active set.
    pub warm_started: bool,
    /// The fallback solver solved it.
    pub fell_back: bool,
    /// Solve time on the monotonic clock, ns.
    pub solve_ns: u64,
    /// The daemon's [`msg::error_code`] of the failure (`NONE` when solved).
    pub error_code: u32,
}

/// One tick's own record (the `/walkgen/tick`, `/walkgen/reference` and `/walkgen/qp`
/// channels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    /// Tick index.
    pub tick: u64,
    /// Wake-up time handed to the core, `CLOCK_MONOTONIC` ns.
    pub now_ns: u64,
    /// Wake-up lateness, ns.
    pub late_ns: u64,
    /// Ticks skipped before this one by an overrun.
    pub skipped_ticks: u64,
    /// The tick's CPU time up to the publish, ns.
    pub cpu_ns: u64,
    /// The core's mode after the tick ([`msg::mode`]).
    pub mode: u32,
    /// The reference as published (its `seq` and `solve_us` set by the edge).
    pub reference: WalkingReference,
    /// The QP's statistics.
    pub qp: QpStats,
}

/// An input message as received, with the input policy's verdict on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<M, V> {
    /// The tick it was offered at.
    pub tick: u64,
    /// The time it was offered at (the tick's wake-up), ns.
    pub now_ns: u64,
    /// The iceoryx2 publisher's id.
    pub publisher: u128,
    /// The message.
    pub msg: M,
    /// The verdict.
    pub verdict: V,
}

/// One value the tick hands to the logger thread.
// Fixed-size on purpose: the ring holds entries by value, so the tick never allocates (a
// boxed footstep plan would).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Entry {
    /// A velocity command; its verdict `None` when offered inside
    /// [`crate::daemon::DaemonCore::tick`], as `walkgen sim` does, so not seen.
    Command(Received<msg::VelocityCommand, Option<CommandVerdict>>),
    /// A CoM state; its verdict `None` when not seen, as for a command.
    State(Received<msg::ComState, Option<StateVerdict>>),
    /// A footstep plan.
    Plan(Received<msg::FootstepPlan, PlanVerdict>),
    /// A goal pose.
    Goal(Received<msg::GoalPose, PlanVerdict>),
    /// The tick ran.
    Tick(TickRecord),
    /// A status was published.
    Status(DaemonStatus),
    /// The daemon asked the core to stop (a signal), after tick `after_tick`.
    StopRequested {
        /// The last tick run before the request.
        after_tick: u64,
    },
}

impl Entry {
    /// The tick the entry belongs to.
    pub fn tick(&self) -> u64 {
        match self {
            Self::Command(r) => r.tick,
            Self::State(r) => r.tick,
            Self::Plan(r) => r.tick,
            Self::Goal(r) => r.tick,
            Self::Tick(t) => t.tick,
            Self::Status(s) => s.ticks,
            Self::StopRequested { after_tick } => *after_tick,
        }
    }
}

/// A wire message whose every byte is a field: `#[repr(C)]`, only `u32`, `u64`, `f64` and
/// arrays or structs of them, no padding (the size asserts of [`crate::msg`] pin the
/// layouts), so that every byte pattern of its size is a valid value.
///
/// # Safety
/// Implement only for such types.
pub unsafe trait Plain: Copy + 'static {
    /// The message's bytes, in the machine's byte order.
    fn to_bytes(&self) -> Vec<u8> {
        let size = core::mem::size_of::<Self>();
        // SAFETY: `Self: Plain` has no padding, so all its `size` bytes are initialised.
        unsafe { core::slice::from_raw_parts((self as *const Self).cast::<u8>(), size) }.to_vec()
    }

    /// The message of these bytes; `None` when `bytes` is not its size.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != core::mem::size_of::<Self>() {
            return None;
        }
        let mut value = core::mem::MaybeUninit::<Self>::uninit();
        // SAFETY: `bytes` holds exactly size_of::<Self>() bytes, every byte pattern is a
        // valid `Self` (`Plain`), and the copy is unaligned-safe (byte-wise).
        unsafe {
            core::ptr::copy_nonoverlapping(
                bytes.as_ptr(),
                value.as_mut_ptr().cast::<u8>(),
                bytes.len(),
            );
            Some(value.assume_init())
        }
    }
}

// SAFETY: all of these are `#[repr(C)]` of u32, u64, f64 and arrays of them, laid out without
// padding (their size asserts in crate::msg and tests/physics/msg_layout.rs).
unsafe impl Plain for msg::VelocityCommand {}
// SAFETY: as above.
unsafe impl Plain for msg::ComState {}
// SAFETY: as above.
unsafe impl Plain for msg::FootstepPlan {}
// SAFETY: as above.
unsafe impl Plain for msg::GoalPose {}
// SAFETY: as above (FootReference and PlannedFootstep are plain too).
unsafe impl Plain for WalkingReference {}
// SAFETY: as above (WindowStats is three f64).
unsafe impl Plain for DaemonStatus {}
// SAFETY: as above.
unsafe impl Plain for msg::RobotDescription {}

const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (RFC 4648 §4), the `raw` field of the recorded messages.
pub fn base64_encode(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(BASE64[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Decodes [`base64_encode`]'s output; `None` on any other character or a bad length.
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let text = text.as_bytes();
    if !text.len().is_multiple_of(4) {
        return None;
    }
    let value = |c: u8| BASE64.iter().position(|&b| b == c).map(|p| p as u32);
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    for (i, quad) in text.chunks(4).enumerate() {
        let last = i + 1 == text.len() / 4;
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && !last) {
            return None;
        }
        let mut n = 0u32;
        for &c in &quad[..4 - pad] {
            n = (n << 6) | value(c)?;
        }
        n <<= 6 * pad as u32;
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_every_length() {
        for len in 0..10 {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 37 + 11) as u8).collect();
            let text = base64_encode(&bytes);
            assert_eq!(base64_decode(&text).as_deref(), Some(&bytes[..]), "{text}");
        }
        assert_eq!(base64_encode(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64_encode(b"fo"), "Zm8=");
        assert!(base64_decode("Zm8").is_none());
        assert!(base64_decode("Z!8=").is_none());
    }

    #[test]
    fn plain_messages_round_trip_their_bits_nan_included() {
        let mut r = WalkingReference::zeroed();
        r.com_position_m = [f64::NAN, -0.0, f64::from_bits(0x7ff8_0000_dead_beef)];
        let back = WalkingReference::from_bytes(&r.to_bytes()).expect("size");
        assert_eq!(back.to_bytes(), r.to_bytes());
        assert_eq!(back.com_position_m[2].to_bits(), 0x7ff8_0000_dead_beef);
        assert!(WalkingReference::from_bytes(&[0; 3]).is_none());
    }
}

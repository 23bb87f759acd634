//! `include/walkgen.h`, generated from the Rust types: the structs of [`walkgen::msg`] with
//! their fields in declaration order (offsets from `offset_of!`, C types from the Rust field
//! types), the constants, the result codes ([`Code`]), the port bits ([`Ports`]) and the
//! prototypes of [`crate::abi`]. The tables [`structs`] and [`constants`] are the only lists
//! to edit when a message changes: one line per struct, one name per constant. A struct whose
//! list misses a field does not compile (an exhaustive destructuring), and the layout tests
//! compile the header with `gcc` and compare every `sizeof`/`offsetof` with these tables.
//!
//! Regenerate the file with `WALKGEN_BLESS=1 cargo test -p walkgen-client --test header`.

use std::fmt::Write;
use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;
use walkgen::msg;

use crate::client::Ports;
use crate::error::Code;

/// A C type of a field: a scalar or struct name and an array length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CType {
    /// `uint32_t`, `uint64_t`, `double` or a `Walkgen...` struct.
    pub base: &'static str,
    /// `Some(n)` for an array of `n`.
    pub len: Option<usize>,
}

/// A Rust type that is one C element (a scalar or a struct of [`structs`]).
pub trait CElement {
    /// Its C name.
    const C_NAME: &'static str;
}

/// A Rust field type and its [`CType`].
pub trait CField {
    /// The C type.
    const C_TYPE: CType;
}

macro_rules! scalars {
    ($($rust:ty => $c:literal),+) => {
        $(impl CElement for $rust {
            const C_NAME: &'static str = $c;
        }
        impl CField for $rust {
            const C_TYPE: CType = CType { base: $c, len: None };
        })+
    };
}
scalars!(u32 => "uint32_t", u64 => "uint64_t", f64 => "double");

impl<T: CElement, const N: usize> CField for [T; N] {
    const C_TYPE: CType = CType {
        base: T::C_NAME,
        len: Some(N),
    };
}

/// One field of a C struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldLayout {
    /// The field's name (the same in Rust and C).
    pub name: &'static str,
    /// `offset_of!`, bytes.
    pub offset: usize,
    /// `size_of` of the field, bytes.
    pub size: usize,
    /// Its C type.
    pub c_type: CType,
}

/// One struct of the header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructLayout {
    /// The Rust name in [`walkgen::msg`].
    pub rust_name: &'static str,
    /// The C name (`Walkgen` + the Rust name).
    pub c_name: &'static str,
    /// The iceoryx2 type name (`walkgen::...`).
    pub type_name: &'static str,
    /// `size_of`, bytes.
    pub size: usize,
    /// `align_of`, bytes.
    pub align: usize,
    /// The fields in declaration order.
    pub fields: Vec<FieldLayout>,
}

fn c_type_of<S, F: CField>(_: fn(&S) -> &F) -> CType {
    F::C_TYPE
}

fn size_of_field<S, F>(_: fn(&S) -> &F) -> usize {
    size_of::<F>()
}

/// The struct table: `Name { field, field, ... }`, nested structs before the messages that
/// hold them. Each entry makes the type a [`CElement`], checks at compile time that every
/// field is listed (a struct literal of the listed fields), and yields its [`StructLayout`].
macro_rules! structs {
    ($($ty:ident { $($field:ident),+ $(,)? })+) => {
        $(
            impl CElement for msg::$ty {
                const C_NAME: &'static str = concat!("Walkgen", stringify!($ty));
            }
            impl CField for msg::$ty {
                const C_TYPE: CType = CType { base: <msg::$ty as CElement>::C_NAME, len: None };
            }
            // Fails to compile ("missing fields ... in initializer") when a field of the
            // struct is missing from the table.
            const _: fn(msg::$ty) -> msg::$ty = |v| msg::$ty { $($field: v.$field),+ };
        )+

        /// Every struct of the header, in header order.
        pub fn structs() -> Vec<StructLayout> {
            vec![$(StructLayout {
                rust_name: stringify!($ty),
                c_name: <msg::$ty as CElement>::C_NAME,
                // SAFETY: `type_name` is unsafe to implement, not to call.
                type_name: unsafe { <msg::$ty as ZeroCopySend>::type_name() },
                size: size_of::<msg::$ty>(),
                align: align_of::<msg::$ty>(),
                fields: vec![$(FieldLayout {
                    name: stringify!($field),
                    offset: offset_of!(msg::$ty, $field),
                    size: size_of_field::<msg::$ty, _>(|s| &s.$field),
                    c_type: c_type_of::<msg::$ty, _>(|s| &s.$field),
                }),+],
            }),+]
        }
    };
}

structs! {
    WindowStats { p50_us, p99_us, max_us }
    FootReference { position_m, yaw_rad, velocity_m_s, reserved }
    PlannedFootstep { position_m, yaw_rad, touchdown_in_s, foot, reserved }
    VelocityCommand { version, flags, seq, stamp_ns, vx_m_s, vy_m_s, wz_rad_s }
    ComState { version, flags, seq, stamp_ns, position_m, velocity_m_s, acceleration_m_s2 }
    WalkingReference {
        version, flags, seq, stamp_ns, tick, state_stamp_ns, state_seq, solve_us,
        com_position_m, com_velocity_m_s, com_acceleration_m_s2, cop_m, trunk_yaw_rad,
        trunk_yaw_rate_rad_s, left_foot, right_foot, phase, support, step_index,
        footstep_count, footsteps, com_mean_velocity_m_s, com_sway_velocity_m_s
    }
    Push { version, flags, seq, stamp_ns, delta_velocity_m_s }
    RobotDescription {
        version, flags, seq, stamp_ns, gravity_m_s2, com_height_m, control_period_s,
        sample_period_s, single_support_s, double_support_s, sole_length_m, sole_width_m,
        sole_center_m, cop_margin_m, max_feet_angle_rad, max_feet_opening_rad,
        max_forward_m_s, max_backward_m_s, max_lateral_m_s, max_yaw_rate_rad_s,
        linear_acceleration_m_s2, yaw_acceleration_rad_s2
    }
    DaemonStatus {
        version, mode, seq, stamp_ns, ticks, overruns, qp_failures, fallbacks,
        commands_rejected, commands_clamped, commands_ignored, command_timeouts,
        states_rejected, states_jumped, states_stale, state_timeouts, cop_corrections,
        fault_stops, solve_time, tick_time, tick_lateness, rt_setup, last_error,
        reference_flags, fault_reason, command, guard_faults, references_rejected,
        clock_fallback_ticks, plans_accepted, plans_rejected, goals_accepted, goals_rejected,
        plan_rejection, plan_rejection_index, command_source, record_dropped
    }
    Foothold { position_m, yaw_rad, step_duration_s, foot, reserved }
    FootstepPlan { version, flags, seq, stamp_ns, frame, end, first_step, count, reserved, footholds }
    GoalPose { version, flags, seq, stamp_ns, frame, reserved, position_m, yaw_rad }
}

/// One constant of the header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Constant {
    /// The Rust path under `walkgen::msg` (`foot::LEFT`), as docs/messages.md names it.
    pub rust_path: String,
    /// The C name (`WALKGEN_FOOT_LEFT`).
    pub c_name: String,
    /// The value.
    pub value: u64,
}

/// The constant table: paths under [`walkgen::msg`].
macro_rules! constants {
    ($($($seg:ident)::+),+ $(,)?) => {
        /// Every constant of the header, in header order.
        pub fn constants() -> Vec<Constant> {
            vec![$({
                let segments = [$(stringify!($seg)),+];
                Constant {
                    rust_path: segments.join("::"),
                    c_name: format!("WALKGEN_{}", segments.join("_").to_uppercase()),
                    value: msg::$($seg)::+ as u64,
                }
            }),+]
        }
    };
}

constants! {
    MESSAGE_VERSION, MAX_PLANNED_FOOTSTEPS, MAX_FOOTHOLDS,
    COMMAND_RESET_FAULT, COMMAND_OVERRIDE_PLAN, COM_STATE_VALID, COM_STATE_FALLEN,
    PLAN_FRAME_WORLD, PLAN_FRAME_SUPPORT, PLAN_END_STOP, PLAN_END_CONTINUE,
    REFERENCE_REPLANNED, REFERENCE_PLAN_STALE, REFERENCE_FROM_MODEL, REFERENCE_STOPPING,
    REFERENCE_FELL_BACK, REFERENCE_COMMAND_TIMEOUT, REFERENCE_STATE_LOST,
    REFERENCE_COP_CORRECTED, REFERENCE_FAULT_STOP, REFERENCE_PLAN_EXPIRED, REFERENCE_FAULT,
    REFERENCE_REACH_RELAXED,
    foot::BOTH, foot::LEFT, foot::RIGHT,
    phase::STANDING, phase::STARTING, phase::SINGLE, phase::DOUBLE,
    mode::STANDING, mode::WALKING, mode::STOPPING, mode::PLAN_STALE, mode::FAULT,
    fault_reason::NONE, fault_reason::CAPTURE_POINT_UNREACHABLE, fault_reason::REPLANS_FAILING,
    fault_reason::STATE_DIVERGED, fault_reason::ROBOT_FALLEN,
    error_code::NONE, error_code::QP_INFEASIBLE, error_code::QP_ITERATION_LIMIT,
    error_code::QP_NON_FINITE, error_code::QP_SOLVER_FAILURE, error_code::COMMAND_REJECTED,
    error_code::STATE_REJECTED, error_code::COMMAND_CLAMPED, error_code::COMMAND_IGNORED,
    error_code::COMMAND_TIMEOUT, error_code::STATE_JUMP, error_code::STATE_STALE,
    error_code::STATE_TIMEOUT, error_code::COP_CORRECTED, error_code::FAULT_STOP,
    error_code::GUARD_FAULT, error_code::COMMAND_STALE, error_code::PLAN_REJECTED,
    error_code::GOAL_REJECTED,
    command_source::VELOCITY, command_source::PLAN, command_source::GOAL,
    plan_rejection::NONE, plan_rejection::EMPTY, plan_rejection::TOO_MANY,
    plan_rejection::NON_FINITE, plan_rejection::WRONG_FIRST_FOOT, plan_rejection::NOT_ALTERNATING,
    plan_rejection::CROSSING_FEET, plan_rejection::OUTSIDE_STEP_POLYGON, plan_rejection::FEET_ANGLE,
    plan_rejection::IN_THE_PAST, plan_rejection::AHEAD, plan_rejection::BAD_FOOT,
    plan_rejection::BAD_FRAME, plan_rejection::BAD_END, plan_rejection::HEIGHT_UNSUPPORTED,
    plan_rejection::DURATION_UNSUPPORTED, plan_rejection::GOAL_UNREACHABLE, plan_rejection::STALE,
    plan_rejection::OUT_OF_SEQUENCE, plan_rejection::VERSION, plan_rejection::BAD_FLAGS,
    plan_rejection::STOP_IN_FORCE, plan_rejection::SUPERSEDED, plan_rejection::UNWALKABLE,
    plan_rejection::CONTROLLER_UNSUPPORTED,
}

/// The `WALKGEN_PORT_*` bits of `walkgen_open`.
pub fn ports() -> &'static [(&'static str, u32, &'static str)] {
    &[
        (
            "WALKGEN_PORT_REFERENCE",
            Ports::REFERENCE,
            "receive references (can wait)",
        ),
        (
            "WALKGEN_PORT_STATUS",
            Ports::STATUS,
            "receive the daemon status",
        ),
        (
            "WALKGEN_PORT_ROBOT",
            Ports::ROBOT,
            "receive the robot description",
        ),
        (
            "WALKGEN_PORT_COM_STATE",
            Ports::COM_STATE,
            "publish CoM states",
        ),
        (
            "WALKGEN_PORT_CMD_VEL",
            Ports::CMD_VEL,
            "publish velocity commands",
        ),
        (
            "WALKGEN_PORT_FOOTSTEP_PLAN",
            Ports::FOOTSTEP_PLAN,
            "publish footstep plans",
        ),
        ("WALKGEN_PORT_GOAL", Ports::GOAL, "publish goal poses"),
        (
            "WALKGEN_PORTS_TRACKER",
            Ports::TRACKER,
            "REFERENCE | STATUS | ROBOT | COM_STATE",
        ),
        (
            "WALKGEN_PORTS_COMMANDER",
            Ports::COMMANDER,
            "CMD_VEL | STATUS",
        ),
    ]
}

/// The function prototypes: the C side of [`crate::abi`].
const API: &str = r#"/* ---- The client API (walkgen-client). ----
 * Every function returns a WALKGEN_* result code (>= 0: an outcome, < 0: a failure whose
 * message walkgen_last_error_message gives) and never lets a panic out. A client is used from
 * the thread that opened it. After walkgen_open the library allocates nothing of its own;
 * iceoryx2 0.10 allocates one small Rc per published sample, freed at the send. */

/** An open client: an iceoryx2 node and the ports asked for. */
typedef struct WalkgenClient WalkgenClient;

/** Opens a client on `domain` (NULL: "iox2_"), `root_path` (NULL: walkgen's default, the
 *  user's $RUNTIME_DIRECTORY/iceoryx2, $XDG_RUNTIME_DIR/walkgen or /tmp/walkgen-UID, created
 *  0700; refused if another user owns it or others may write it) and `service_prefix`
 *  (NULL: "walkgen") with the WALKGEN_PORT_* bits of `ports`; stores the handle in *out. */
int32_t walkgen_open(const char *domain, const char *root_path, const char *service_prefix,
                     uint32_t ports, WalkgenClient **out);

/** Closes a client (NULL: nothing to do). */
void walkgen_close(WalkgenClient *client);

/** The newest reference received since the last take: WALKGEN_OK, or WALKGEN_NO_DATA. */
int32_t walkgen_take_reference(const WalkgenClient *client, WalkgenWalkingReference *out);

/** As walkgen_take_reference, but sleeps up to `timeout_ns` for the next one when none is
 *  queued: WALKGEN_OK, or WALKGEN_TIMEOUT. */
int32_t walkgen_wait_reference(const WalkgenClient *client, uint64_t timeout_ns,
                               WalkgenWalkingReference *out);

/** The newest daemon status received since the last take: WALKGEN_OK, or WALKGEN_NO_DATA. */
int32_t walkgen_take_status(const WalkgenClient *client, WalkgenDaemonStatus *out);

/** The newest robot description received since the last take: WALKGEN_OK, or
 *  WALKGEN_NO_DATA. */
int32_t walkgen_take_robot(const WalkgenClient *client, WalkgenRobotDescription *out);

/** Publishes a CoM state (`version` is set by the library) and notifies the daemon. */
int32_t walkgen_publish_com_state(const WalkgenClient *client, const WalkgenComState *state);

/** Publishes a velocity command (`version` is set by the library) and notifies the daemon. */
int32_t walkgen_publish_velocity_command(const WalkgenClient *client,
                                         const WalkgenVelocityCommand *command);

/** Publishes a footstep plan (`version` is set by the library) and notifies the daemon. */
int32_t walkgen_publish_footstep_plan(const WalkgenClient *client,
                                      const WalkgenFootstepPlan *plan);

/** Publishes a goal pose (`version` is set by the library) and notifies the daemon. */
int32_t walkgen_publish_goal(const WalkgenClient *client, const WalkgenGoalPose *goal);

/** The name of a result code ("WALKGEN_ERR_SERVICE"), or "WALKGEN_UNKNOWN"; static. */
const char *walkgen_error_name(int32_t code);

/** Copies the message of the last failure on this thread into buf (NUL-terminated, at most
 *  len bytes); returns its full length, 0 if none. buf may be NULL. */
size_t walkgen_last_error_message(char *buf, size_t len);

/** CLOCK_MONOTONIC now, ns: the clock of every stamp_ns. */
uint64_t walkgen_monotonic_now_ns(void);
"#;

fn c_declarator(field: &FieldLayout) -> String {
    match field.c_type.len {
        Some(n) => format!("{} {}[{n}];", field.c_type.base, field.name),
        None => format!("{} {};", field.c_type.base, field.name),
    }
}

/// The screaming-case name of a struct (`WalkingReference` -> `WALKING_REFERENCE`).
fn screaming(rust_name: &str) -> String {
    let mut out = String::new();
    for (i, c) in rust_name.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// The text of `include/walkgen.h`.
pub fn render() -> String {
    let mut h = String::new();
    h.push_str(
        "/* walkgen.h: the C API of walkgen-client and the walkgen messages (docs/messages.md).\n \
         * GENERATED from the Rust types by client/src/header.rs; do not edit. Regenerate:\n \
         * WALKGEN_BLESS=1 cargo test -p walkgen-client --test header\n \
         * SPDX-License-Identifier: MIT OR Apache-2.0 */\n\
         #ifndef WALKGEN_H\n#define WALKGEN_H\n\n#include <stddef.h>\n#include <stdint.h>\n\n\
         #ifdef __cplusplus\n#define WALKGEN_STATIC_ASSERT(c, m) static_assert(c, m)\n\
         extern \"C\" {\n#else\n#define WALKGEN_STATIC_ASSERT(c, m) _Static_assert(c, m)\n\
         #endif\n\n/* ---- Constants (walkgen::msg; docs/messages.md, \"Constants\"). ---- */\n",
    );
    for c in constants() {
        let _ = writeln!(h, "#define {} {}u /* {} */", c.c_name, c.value, c.rust_path);
    }
    h.push_str("\n/* ---- Result codes. ---- */\n");
    for code in Code::ALL {
        let name = code.c_name().trim_end_matches('\0');
        let _ = writeln!(
            h,
            "#define {name} ({}) /* {} */",
            code as i32,
            code.meaning()
        );
    }
    h.push_str("\n/* ---- Ports of walkgen_open. ---- */\n");
    for &(name, bits, meaning) in ports() {
        let _ = writeln!(h, "#define {name} {bits}u /* {meaning} */");
    }
    h.push_str(
        "\n/* ---- Messages: the #[repr(C)] structs of walkgen::msg, fields in order, no padding.\n \
         * Each carries its iceoryx2 type name (for the raw iceoryx2 route). ---- */\n",
    );
    for s in structs() {
        let _ = writeln!(
            h,
            "\n/** walkgen::msg::{}: {} bytes, alignment {}. */\n#define WALKGEN_{}_TYPE_NAME \"{}\"\n\
             typedef struct {} {{",
            s.rust_name,
            s.size,
            s.align,
            screaming(s.rust_name),
            s.type_name,
            s.c_name
        );
        for f in &s.fields {
            let _ = writeln!(h, "    {:<40} /* offset {} */", c_declarator(f), f.offset);
        }
        let _ = writeln!(
            h,
            "}} {};\nWALKGEN_STATIC_ASSERT(sizeof({}) == {}, \"{} layout\");",
            s.c_name, s.c_name, s.size, s.c_name
        );
    }
    h.push('\n');
    h.push_str(API);
    h.push_str("\n#ifdef __cplusplus\n}\n#endif\n\n#endif /* WALKGEN_H */\n");
    h
}

/// A C program that prints, from the header, what [`probe_expected`] prints from the Rust
/// types: `struct NAME SIZE ALIGN`, `field NAME.FIELD OFFSET SIZE`, `const NAME VALUE`,
/// `code NAME VALUE`.
pub fn probe_program() -> String {
    let mut c = String::from(
        "#include <stdalign.h>\n#include <stdio.h>\n#include \"walkgen.h\"\nint main(void) {\n",
    );
    for s in structs() {
        let _ = writeln!(
            c,
            "    printf(\"struct {} %zu %zu\\n\", sizeof({}), alignof({}));",
            s.c_name, s.c_name, s.c_name
        );
        for f in &s.fields {
            let _ = writeln!(
                c,
                "    printf(\"field {}.{} %zu %zu\\n\", offsetof({}, {}), sizeof((({} *)0)->{}));",
                s.c_name, f.name, s.c_name, f.name, s.c_name, f.name
            );
        }
    }
    for k in constants() {
        let _ = writeln!(
            c,
            "    printf(\"const {} %llu\\n\", (unsigned long long){});",
            k.c_name, k.c_name
        );
    }
    for code in Code::ALL {
        let name = code.c_name().trim_end_matches('\0');
        let _ = writeln!(c, "    printf(\"code {name} %d\\n\", (int){name});");
    }
    c.push_str("    return 0;\n}\n");
    c
}

/// What [`probe_program`] must print: the same lines from `size_of`, `align_of`, `offset_of!`
/// and the Rust constants.
pub fn probe_expected() -> String {
    let mut out = String::new();
    for s in structs() {
        let _ = writeln!(out, "struct {} {} {}", s.c_name, s.size, s.align);
        for f in &s.fields {
            let _ = writeln!(out, "field {}.{} {} {}", s.c_name, f.name, f.offset, f.size);
        }
    }
    for k in constants() {
        let _ = writeln!(out, "const {} {}", k.c_name, k.value);
    }
    for code in Code::ALL {
        let _ = writeln!(
            out,
            "code {} {}",
            code.c_name().trim_end_matches('\0'),
            code as i32
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_tile_every_struct_in_order() {
        for s in structs() {
            let mut end = 0;
            for f in &s.fields {
                assert_eq!(
                    f.offset, end,
                    "{}.{} leaves a gap or is out of order",
                    s.rust_name, f.name
                );
                end = f.offset + f.size;
            }
            assert_eq!(
                end, s.size,
                "{}: the fields do not fill the struct",
                s.rust_name
            );
        }
    }

    #[test]
    fn the_c_types_have_the_rust_sizes() {
        let all = structs();
        let size_of_c = |base: &str| match base {
            "uint32_t" => 4,
            "uint64_t" | "double" => 8,
            name => all.iter().find(|s| s.c_name == name).expect(name).size,
        };
        for s in &all {
            for f in &s.fields {
                let n = f.c_type.len.unwrap_or(1);
                assert_eq!(
                    size_of_c(f.c_type.base) * n,
                    f.size,
                    "{}.{}",
                    s.rust_name,
                    f.name
                );
            }
        }
    }
}

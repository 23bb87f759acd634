//! `docs/messages.md` is the wire contract for C++ and Python programs. This test parses its
//! message tables and its constants table and checks them against the Rust definitions in
//! `walkgen::msg`: type names, sizes, alignments, every field's offset and size, the C and Rust
//! type columns, that the fields tile each struct without a gap (so no field is left out), and
//! every constant's value. A change on either side alone fails here. The Python mirror of the
//! messages (`scripts/walkgen_msgs.py`) is checked the same way: every class, field, ctypes
//! type and C offset against the Rust struct, and every topic's capacities.

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;
use walkgen::msg::{
    self, ComState, DaemonStatus, FootReference, Foothold, FootstepPlan, GoalPose, PlannedFootstep,
    Push, RobotDescription, VelocityCommand, WalkingReference, WindowStats,
};

/// One documented field.
#[derive(Debug, Clone, PartialEq)]
struct DocField {
    offset: usize,
    name: String,
    c_type: String,
    rust_type: String,
}

/// One documented message.
#[derive(Debug, Default)]
struct DocMessage {
    type_name: Option<String>,
    size: Option<usize>,
    alignment: Option<usize>,
    fields: Vec<DocField>,
}

/// What the Rust side says about one struct.
struct Actual {
    type_name: &'static str,
    size: usize,
    alignment: usize,
    /// (name, offset, size), in declaration order.
    fields: Vec<(&'static str, usize, usize)>,
}

fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// The layout of `$ty` from the compiler: every listed field with `offset_of!` and its size.
macro_rules! actual {
    ($ty:ty { $($field:ident),+ $(,)? }) => {
        Actual {
            // SAFETY: `type_name` is an `unsafe fn` of the trait only because implementors
            // promise it is unique; calling it has no precondition.
            type_name: unsafe { <$ty as ZeroCopySend>::type_name() },
            size: size_of::<$ty>(),
            alignment: align_of::<$ty>(),
            fields: vec![$((
                stringify!($field),
                offset_of!($ty, $field),
                size_of_field::<$ty, _>(|s| &s.$field),
            )),+],
        }
    };
}

fn actual_layouts() -> BTreeMap<&'static str, Actual> {
    BTreeMap::from([
        (
            "VelocityCommand",
            actual!(VelocityCommand {
                version,
                flags,
                seq,
                stamp_ns,
                vx_m_s,
                vy_m_s,
                wz_rad_s
            }),
        ),
        (
            "ComState",
            actual!(ComState {
                version,
                flags,
                seq,
                stamp_ns,
                position_m,
                velocity_m_s,
                acceleration_m_s2
            }),
        ),
        (
            "FootReference",
            actual!(FootReference {
                position_m,
                yaw_rad,
                velocity_m_s,
                reserved
            }),
        ),
        (
            "PlannedFootstep",
            actual!(PlannedFootstep {
                position_m,
                yaw_rad,
                touchdown_in_s,
                foot,
                reserved
            }),
        ),
        (
            "WalkingReference",
            actual!(WalkingReference {
                version,
                flags,
                seq,
                stamp_ns,
                tick,
                state_stamp_ns,
                state_seq,
                solve_us,
                com_position_m,
                com_velocity_m_s,
                com_acceleration_m_s2,
                cop_m,
                trunk_yaw_rad,
                trunk_yaw_rate_rad_s,
                left_foot,
                right_foot,
                phase,
                support,
                step_index,
                footstep_count,
                footsteps,
                com_mean_velocity_m_s,
                com_sway_velocity_m_s
            }),
        ),
        (
            "Foothold",
            actual!(Foothold {
                position_m,
                yaw_rad,
                step_duration_s,
                foot,
                reserved
            }),
        ),
        (
            "FootstepPlan",
            actual!(FootstepPlan {
                version,
                flags,
                seq,
                stamp_ns,
                frame,
                end,
                first_step,
                count,
                reserved,
                footholds
            }),
        ),
        (
            "GoalPose",
            actual!(GoalPose {
                version,
                flags,
                seq,
                stamp_ns,
                frame,
                reserved,
                position_m,
                yaw_rad
            }),
        ),
        (
            "Push",
            actual!(Push {
                version,
                flags,
                seq,
                stamp_ns,
                delta_velocity_m_s
            }),
        ),
        (
            "RobotDescription",
            actual!(RobotDescription {
                version,
                flags,
                seq,
                stamp_ns,
                gravity_m_s2,
                com_height_m,
                control_period_s,
                sample_period_s,
                single_support_s,
                double_support_s,
                sole_length_m,
                sole_width_m,
                sole_center_m,
                cop_margin_m,
                max_feet_angle_rad,
                max_feet_opening_rad,
                max_forward_m_s,
                max_backward_m_s,
                max_lateral_m_s,
                max_yaw_rate_rad_s,
                linear_acceleration_m_s2,
                yaw_acceleration_rad_s2
            }),
        ),
        (
            "WindowStats",
            actual!(WindowStats {
                p50_us,
                p99_us,
                max_us
            }),
        ),
        (
            "DaemonStatus",
            actual!(DaemonStatus {
                version,
                mode,
                seq,
                stamp_ns,
                ticks,
                overruns,
                qp_failures,
                fallbacks,
                commands_rejected,
                commands_clamped,
                commands_ignored,
                command_timeouts,
                states_rejected,
                states_jumped,
                states_stale,
                state_timeouts,
                cop_corrections,
                fault_stops,
                solve_time,
                tick_time,
                tick_lateness,
                rt_setup,
                last_error,
                reference_flags,
                fault_reason,
                command,
                guard_faults,
                references_rejected,
                clock_fallback_ticks,
                plans_accepted,
                plans_rejected,
                goals_accepted,
                goals_rejected,
                plan_rejection,
                plan_rejection_index,
                command_source,
                record_dropped
            }),
        ),
    ])
}

/// Every constant of the contract with its Rust value.
fn actual_constants() -> BTreeMap<&'static str, u64> {
    BTreeMap::from([
        ("MESSAGE_VERSION", msg::MESSAGE_VERSION as u64),
        ("MAX_PLANNED_FOOTSTEPS", msg::MAX_PLANNED_FOOTSTEPS as u64),
        ("MAX_FOOTHOLDS", msg::MAX_FOOTHOLDS as u64),
        ("COMMAND_RESET_FAULT", msg::COMMAND_RESET_FAULT as u64),
        ("COMMAND_OVERRIDE_PLAN", msg::COMMAND_OVERRIDE_PLAN as u64),
        ("PLAN_FRAME_WORLD", msg::PLAN_FRAME_WORLD as u64),
        ("PLAN_FRAME_SUPPORT", msg::PLAN_FRAME_SUPPORT as u64),
        ("PLAN_END_STOP", msg::PLAN_END_STOP as u64),
        ("PLAN_END_CONTINUE", msg::PLAN_END_CONTINUE as u64),
        ("COM_STATE_VALID", msg::COM_STATE_VALID as u64),
        ("COM_STATE_FALLEN", msg::COM_STATE_FALLEN as u64),
        ("REFERENCE_REPLANNED", msg::REFERENCE_REPLANNED as u64),
        ("REFERENCE_PLAN_STALE", msg::REFERENCE_PLAN_STALE as u64),
        ("REFERENCE_FROM_MODEL", msg::REFERENCE_FROM_MODEL as u64),
        ("REFERENCE_STOPPING", msg::REFERENCE_STOPPING as u64),
        ("REFERENCE_FELL_BACK", msg::REFERENCE_FELL_BACK as u64),
        (
            "REFERENCE_COMMAND_TIMEOUT",
            msg::REFERENCE_COMMAND_TIMEOUT as u64,
        ),
        ("REFERENCE_STATE_LOST", msg::REFERENCE_STATE_LOST as u64),
        (
            "REFERENCE_COP_CORRECTED",
            msg::REFERENCE_COP_CORRECTED as u64,
        ),
        ("REFERENCE_FAULT_STOP", msg::REFERENCE_FAULT_STOP as u64),
        ("REFERENCE_PLAN_EXPIRED", msg::REFERENCE_PLAN_EXPIRED as u64),
        ("REFERENCE_FAULT", msg::REFERENCE_FAULT as u64),
        (
            "REFERENCE_REACH_RELAXED",
            msg::REFERENCE_REACH_RELAXED as u64,
        ),
        ("foot::BOTH", msg::foot::BOTH as u64),
        ("foot::LEFT", msg::foot::LEFT as u64),
        ("foot::RIGHT", msg::foot::RIGHT as u64),
        ("phase::STANDING", msg::phase::STANDING as u64),
        ("phase::STARTING", msg::phase::STARTING as u64),
        ("phase::SINGLE", msg::phase::SINGLE as u64),
        ("phase::DOUBLE", msg::phase::DOUBLE as u64),
        ("mode::STANDING", msg::mode::STANDING as u64),
        ("mode::WALKING", msg::mode::WALKING as u64),
        ("mode::STOPPING", msg::mode::STOPPING as u64),
        ("mode::PLAN_STALE", msg::mode::PLAN_STALE as u64),
        ("mode::FAULT", msg::mode::FAULT as u64),
        ("fault_reason::NONE", msg::fault_reason::NONE as u64),
        (
            "fault_reason::CAPTURE_POINT_UNREACHABLE",
            msg::fault_reason::CAPTURE_POINT_UNREACHABLE as u64,
        ),
        (
            "fault_reason::REPLANS_FAILING",
            msg::fault_reason::REPLANS_FAILING as u64,
        ),
        (
            "fault_reason::STATE_DIVERGED",
            msg::fault_reason::STATE_DIVERGED as u64,
        ),
        (
            "fault_reason::ROBOT_FALLEN",
            msg::fault_reason::ROBOT_FALLEN as u64,
        ),
        ("error_code::NONE", msg::error_code::NONE as u64),
        (
            "error_code::QP_INFEASIBLE",
            msg::error_code::QP_INFEASIBLE as u64,
        ),
        (
            "error_code::QP_ITERATION_LIMIT",
            msg::error_code::QP_ITERATION_LIMIT as u64,
        ),
        (
            "error_code::QP_NON_FINITE",
            msg::error_code::QP_NON_FINITE as u64,
        ),
        (
            "error_code::QP_SOLVER_FAILURE",
            msg::error_code::QP_SOLVER_FAILURE as u64,
        ),
        (
            "error_code::COMMAND_REJECTED",
            msg::error_code::COMMAND_REJECTED as u64,
        ),
        (
            "error_code::STATE_REJECTED",
            msg::error_code::STATE_REJECTED as u64,
        ),
        (
            "error_code::COMMAND_CLAMPED",
            msg::error_code::COMMAND_CLAMPED as u64,
        ),
        (
            "error_code::COMMAND_IGNORED",
            msg::error_code::COMMAND_IGNORED as u64,
        ),
        (
            "error_code::COMMAND_TIMEOUT",
            msg::error_code::COMMAND_TIMEOUT as u64,
        ),
        ("error_code::STATE_JUMP", msg::error_code::STATE_JUMP as u64),
        (
            "error_code::STATE_STALE",
            msg::error_code::STATE_STALE as u64,
        ),
        (
            "error_code::STATE_TIMEOUT",
            msg::error_code::STATE_TIMEOUT as u64,
        ),
        (
            "error_code::COP_CORRECTED",
            msg::error_code::COP_CORRECTED as u64,
        ),
        ("error_code::FAULT_STOP", msg::error_code::FAULT_STOP as u64),
        (
            "error_code::GUARD_FAULT",
            msg::error_code::GUARD_FAULT as u64,
        ),
        (
            "error_code::COMMAND_STALE",
            msg::error_code::COMMAND_STALE as u64,
        ),
        (
            "error_code::PLAN_REJECTED",
            msg::error_code::PLAN_REJECTED as u64,
        ),
        (
            "error_code::GOAL_REJECTED",
            msg::error_code::GOAL_REJECTED as u64,
        ),
        (
            "command_source::VELOCITY",
            msg::command_source::VELOCITY as u64,
        ),
        ("command_source::PLAN", msg::command_source::PLAN as u64),
        ("command_source::GOAL", msg::command_source::GOAL as u64),
        ("plan_rejection::NONE", msg::plan_rejection::NONE as u64),
        ("plan_rejection::EMPTY", msg::plan_rejection::EMPTY as u64),
        (
            "plan_rejection::TOO_MANY",
            msg::plan_rejection::TOO_MANY as u64,
        ),
        (
            "plan_rejection::NON_FINITE",
            msg::plan_rejection::NON_FINITE as u64,
        ),
        (
            "plan_rejection::WRONG_FIRST_FOOT",
            msg::plan_rejection::WRONG_FIRST_FOOT as u64,
        ),
        (
            "plan_rejection::NOT_ALTERNATING",
            msg::plan_rejection::NOT_ALTERNATING as u64,
        ),
        (
            "plan_rejection::CROSSING_FEET",
            msg::plan_rejection::CROSSING_FEET as u64,
        ),
        (
            "plan_rejection::OUTSIDE_STEP_POLYGON",
            msg::plan_rejection::OUTSIDE_STEP_POLYGON as u64,
        ),
        (
            "plan_rejection::FEET_ANGLE",
            msg::plan_rejection::FEET_ANGLE as u64,
        ),
        (
            "plan_rejection::IN_THE_PAST",
            msg::plan_rejection::IN_THE_PAST as u64,
        ),
        ("plan_rejection::AHEAD", msg::plan_rejection::AHEAD as u64),
        (
            "plan_rejection::BAD_FOOT",
            msg::plan_rejection::BAD_FOOT as u64,
        ),
        (
            "plan_rejection::BAD_FRAME",
            msg::plan_rejection::BAD_FRAME as u64,
        ),
        (
            "plan_rejection::BAD_END",
            msg::plan_rejection::BAD_END as u64,
        ),
        (
            "plan_rejection::HEIGHT_UNSUPPORTED",
            msg::plan_rejection::HEIGHT_UNSUPPORTED as u64,
        ),
        (
            "plan_rejection::DURATION_UNSUPPORTED",
            msg::plan_rejection::DURATION_UNSUPPORTED as u64,
        ),
        (
            "plan_rejection::GOAL_UNREACHABLE",
            msg::plan_rejection::GOAL_UNREACHABLE as u64,
        ),
        ("plan_rejection::STALE", msg::plan_rejection::STALE as u64),
        (
            "plan_rejection::OUT_OF_SEQUENCE",
            msg::plan_rejection::OUT_OF_SEQUENCE as u64,
        ),
        (
            "plan_rejection::VERSION",
            msg::plan_rejection::VERSION as u64,
        ),
        (
            "plan_rejection::BAD_FLAGS",
            msg::plan_rejection::BAD_FLAGS as u64,
        ),
        (
            "plan_rejection::STOP_IN_FORCE",
            msg::plan_rejection::STOP_IN_FORCE as u64,
        ),
        (
            "plan_rejection::SUPERSEDED",
            msg::plan_rejection::SUPERSEDED as u64,
        ),
        (
            "plan_rejection::UNWALKABLE",
            msg::plan_rejection::UNWALKABLE as u64,
        ),
        (
            "plan_rejection::CONTROLLER_UNSUPPORTED",
            msg::plan_rejection::CONTROLLER_UNSUPPORTED as u64,
        ),
    ])
}

fn doc_text() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/messages.md");
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The cells of a table row `| a | b | ... |`, trimmed, with backticks removed.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner
        .split('|')
        .map(|c| c.trim().replace('`', ""))
        .collect()
}

fn parse_usize(what: &str, text: &str) -> usize {
    text.trim()
        .parse()
        .unwrap_or_else(|_| panic!("docs/messages.md: {what}: {text:?} is not a number"))
}

/// The message sections (`### Name` under `## Messages`) and the constants table
/// (`| constant | value | meaning |` under `## Constants`).
fn parse_doc(text: &str) -> (BTreeMap<String, DocMessage>, BTreeMap<String, u64>) {
    let mut messages: BTreeMap<String, DocMessage> = BTreeMap::new();
    let mut constants = BTreeMap::new();
    let mut section = String::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            section = h.trim().to_string();
            current = None;
            continue;
        }
        if section == "Messages" {
            if let Some(h) = line.strip_prefix("### ") {
                let name = h.trim().replace('`', "");
                assert!(
                    !messages.contains_key(&name),
                    "docs/messages.md: {name} documented twice"
                );
                messages.insert(name.clone(), DocMessage::default());
                current = Some(name);
                continue;
            }
            if line.starts_with("#### ") {
                current = None;
                continue;
            }
            let Some(name) = &current else { continue };
            let m = messages.get_mut(name).expect("current message");
            if let Some(v) = line.strip_prefix("- type name:") {
                m.type_name = Some(v.trim().replace('`', ""));
            } else if let Some(v) = line.strip_prefix("- size:") {
                m.size = Some(parse_usize(&format!("{name} size"), v));
            } else if let Some(v) = line.strip_prefix("- alignment:") {
                m.alignment = Some(parse_usize(&format!("{name} alignment"), v));
            } else if line.starts_with('|') {
                let c = cells(line);
                // Header and separator rows have no number in the first cell.
                if let Ok(offset) = c[0].parse::<usize>() {
                    assert_eq!(c.len(), 6, "docs/messages.md: {name}: row {line:?}");
                    m.fields.push(DocField {
                        offset,
                        name: c[1].clone(),
                        c_type: c[2].clone(),
                        rust_type: c[3].clone(),
                    });
                }
            }
        } else if section == "Constants" && line.starts_with('|') {
            let c = cells(line);
            if c.len() >= 2
                && let Ok(value) = c[1].parse::<u64>()
            {
                assert!(
                    constants.insert(c[0].clone(), value).is_none(),
                    "docs/messages.md: constant {} documented twice",
                    c[0]
                );
            }
        }
    }
    (messages, constants)
}

/// Size in bytes of a documented Rust type (`u32`, `[f64; 3]`, `FootReference`, ...), using
/// the documented sizes of the nested structs.
fn rust_type_size(ty: &str, doc: &BTreeMap<String, DocMessage>) -> usize {
    let ty = ty.trim();
    if let Some(inner) = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let (elem, n) = inner
            .split_once(';')
            .unwrap_or_else(|| panic!("bad array type {ty:?}"));
        return rust_type_size(elem, doc) * parse_usize(ty, n);
    }
    match ty {
        "u8" | "i8" => 1,
        "u16" | "i16" => 2,
        "u32" | "i32" | "f32" => 4,
        "u64" | "i64" | "f64" => 8,
        other => doc
            .get(other)
            .and_then(|m| m.size)
            .unwrap_or_else(|| panic!("docs/messages.md: unknown Rust type {other:?}")),
    }
}

/// The C type matching a documented Rust type.
fn c_type_of(rust: &str) -> String {
    let rust = rust.trim();
    if let Some(inner) = rust.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let (elem, n) = inner.split_once(';').expect("array type");
        return format!("{}[{}]", c_type_of(elem), n.trim());
    }
    match rust {
        "u8" => "uint8_t".into(),
        "u16" => "uint16_t".into(),
        "u32" => "uint32_t".into(),
        "u64" => "uint64_t".into(),
        "i32" => "int32_t".into(),
        "i64" => "int64_t".into(),
        "f32" => "float".into(),
        "f64" => "double".into(),
        other => other.into(),
    }
}

#[test]
fn every_message_is_documented_with_its_exact_layout() {
    let text = doc_text();
    let (doc, _) = parse_doc(&text);
    let actual = actual_layouts();
    let documented: Vec<&str> = doc.keys().map(String::as_str).collect();
    let expected: Vec<&str> = actual.keys().copied().collect();
    assert_eq!(
        documented, expected,
        "docs/messages.md documents other messages than walkgen::msg has"
    );
    for (name, a) in &actual {
        let d = &doc[*name];
        assert_eq!(
            d.type_name.as_deref(),
            Some(a.type_name),
            "{name}: type name"
        );
        assert_eq!(d.size, Some(a.size), "{name}: size");
        assert_eq!(d.alignment, Some(a.alignment), "{name}: alignment");
        let doc_names: Vec<&str> = d.fields.iter().map(|f| f.name.as_str()).collect();
        let rust_names: Vec<&str> = a.fields.iter().map(|f| f.0).collect();
        assert_eq!(doc_names, rust_names, "{name}: fields and their order");
        let mut end = 0;
        for (f, &(field, offset, size)) in d.fields.iter().zip(&a.fields) {
            assert_eq!(f.offset, offset, "{name}::{field}: offset");
            assert_eq!(
                rust_type_size(&f.rust_type, &doc),
                size,
                "{name}::{field}: the documented Rust type {:?} has another size",
                f.rust_type
            );
            assert_eq!(
                f.c_type,
                c_type_of(&f.rust_type),
                "{name}::{field}: C type does not match the Rust type"
            );
            assert_eq!(
                offset, end,
                "{name}::{field}: a gap before this field (padding or an undocumented field)"
            );
            end = offset + size;
        }
        assert_eq!(
            end, a.size,
            "{name}: the documented fields do not fill the struct (padding or a missing field)"
        );
    }
}

#[test]
fn every_constant_is_documented_with_its_value() {
    let (_, doc) = parse_doc(&doc_text());
    let actual: BTreeMap<String, u64> = actual_constants()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    assert_eq!(doc, actual, "docs/messages.md constants vs walkgen::msg");
}

#[test]
fn the_parser_sees_every_table_row() {
    // Guards the parser itself: a table row that it skipped would hide a mismatch.
    let (doc, constants) = parse_doc(&doc_text());
    let rows: usize = doc.values().map(|m| m.fields.len()).sum();
    let expected: usize = actual_layouts().values().map(|a| a.fields.len()).sum();
    assert_eq!(rows, expected);
    assert_eq!(constants.len(), actual_constants().len());
    assert_eq!(size_of::<WalkingReference>(), 656);
}

/// One field of a `ctypes.Structure` in `scripts/walkgen_msgs.py`: its name, its element type
/// and its array length (1 for a scalar).
#[derive(Debug)]
struct PyField {
    name: String,
    element: String,
    count: usize,
}

/// The `_fields_` and the `type_name()` of every `ctypes.Structure` class of the Python
/// mirror, by class name.
fn python_layouts() -> BTreeMap<String, (Vec<PyField>, Option<String>)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/walkgen_msgs.py");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut classes = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_fields = false;
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some(rest) = line.strip_prefix("class ") {
            current = rest.strip_suffix("(ctypes.Structure):").map(str::to_string);
            if let Some(name) = &current {
                classes.insert(name.clone(), (Vec::new(), None));
            }
            in_fields = false;
            continue;
        }
        let Some(name) = &current else { continue };
        let entry = classes.get_mut(name).unwrap();
        if trimmed == "_fields_ = [" {
            in_fields = true;
        } else if in_fields && trimmed == "]" {
            in_fields = false;
        } else if in_fields {
            // ("name", ctypes.c_double * 3),
            let inner = trimmed
                .strip_prefix("(\"")
                .and_then(|t| t.strip_suffix("),"))
                .unwrap_or_else(|| panic!("{path}: unexpected field line {trimmed:?}"));
            let (field, ty) = inner.split_once("\", ").unwrap();
            let (element, count) = match ty.split_once(" * ") {
                Some((e, n)) => (
                    e,
                    match n {
                        "MAX_PLANNED_FOOTSTEPS" => msg::MAX_PLANNED_FOOTSTEPS,
                        "MAX_FOOTHOLDS" => msg::MAX_FOOTHOLDS,
                        n => n.parse().unwrap_or_else(|_| panic!("{path}: count {n:?}")),
                    },
                ),
                None => (ty, 1),
            };
            entry.0.push(PyField {
                name: field.into(),
                element: element.trim_start_matches("ctypes.").into(),
                count,
            });
        } else if let Some(t) = trimmed
            .strip_prefix("return \"")
            .and_then(|t| t.strip_suffix('"'))
        {
            entry.1 = Some(t.to_string());
        }
    }
    classes
}

#[test]
fn the_python_mirror_has_every_message_with_the_rust_layout() {
    let rust = actual_layouts();
    let python = python_layouts();
    assert_eq!(
        python.keys().map(String::as_str).collect::<Vec<_>>(),
        rust.keys().copied().collect::<Vec<_>>(),
        "the ctypes classes of scripts/walkgen_msgs.py and the Rust messages"
    );
    // (size, alignment) of a ctypes element type, a nested class from its Rust struct.
    let element = |ty: &str| match ty {
        "c_uint32" => (4, 4),
        "c_uint64" | "c_double" => (8, 8),
        nested => {
            let a = rust
                .get(nested)
                .unwrap_or_else(|| panic!("unknown ctypes type {nested}"));
            (a.size, a.alignment)
        }
    };
    for (name, (fields, type_name)) in &python {
        let actual = &rust[name.as_str()];
        assert_eq!(
            type_name.as_deref(),
            Some(actual.type_name),
            "{name}.type_name()"
        );
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        let rust_names: Vec<&str> = actual.fields.iter().map(|f| f.0).collect();
        assert_eq!(names, rust_names, "the fields of {name}, in order");
        // The C layout of the ctypes fields: each at the next multiple of its alignment.
        let mut offset: usize = 0;
        let mut alignment: usize = 1;
        for (field, (rust_field, rust_offset, rust_size)) in fields.iter().zip(&actual.fields) {
            let (size, align) = element(&field.element);
            offset = offset.next_multiple_of(align);
            alignment = alignment.max(align);
            assert_eq!(
                (offset, size * field.count),
                (*rust_offset, *rust_size),
                "{name}.{rust_field}: offset and size in Python, then in Rust"
            );
            offset += size * field.count;
        }
        assert_eq!(
            offset.next_multiple_of(alignment),
            actual.size,
            "{name}: size"
        );
    }
}

#[test]
fn the_python_mirror_opens_every_topic_with_the_rust_capacities() {
    use walkgen::ipc::Topic;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/walkgen_msgs.py");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    for (topic, constant) in [
        (Topic::CmdVel, "COMMAND_CAPACITY"),
        (Topic::ComState, "COM_STATE_CAPACITY"),
        (Topic::Reference, "REFERENCE_CAPACITY"),
        (Topic::Status, "STATUS_CAPACITY"),
        (Topic::Push, "PUSH_CAPACITY"),
        (Topic::Robot, "ROBOT_CAPACITY"),
        (Topic::FootstepPlan, "PLAN_CAPACITY"),
        (Topic::Goal, "GOAL_CAPACITY"),
    ] {
        let c = topic.capacity();
        let expected = format!(
            "{constant} = dict(history={}, buffer={}, publishers={}, subscribers={})",
            c.history, c.buffer, c.publishers, c.subscribers
        );
        assert!(
            text.lines().any(|l| l == expected),
            "{path} should have `{expected}` for topic {}",
            topic.name()
        );
    }
}

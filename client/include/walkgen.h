/* walkgen.h: the C API of walkgen-client and the walkgen messages (docs/messages.md).
 * GENERATED from the Rust types by client/src/header.rs; do not edit. Regenerate:
 * WALKGEN_BLESS=1 cargo test -p walkgen-client --test header
 * SPDX-License-Identifier: MIT OR Apache-2.0 */
#ifndef WALKGEN_H
#define WALKGEN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
#define WALKGEN_STATIC_ASSERT(c, m) static_assert(c, m)
extern "C" {
#else
#define WALKGEN_STATIC_ASSERT(c, m) _Static_assert(c, m)
#endif

/* ---- Constants (walkgen::msg; docs/messages.md, "Constants"). ---- */
#define WALKGEN_MESSAGE_VERSION 6u /* MESSAGE_VERSION */
#define WALKGEN_MAX_PLANNED_FOOTSTEPS 8u /* MAX_PLANNED_FOOTSTEPS */
#define WALKGEN_MAX_FOOTHOLDS 32u /* MAX_FOOTHOLDS */
#define WALKGEN_COMMAND_RESET_FAULT 1u /* COMMAND_RESET_FAULT */
#define WALKGEN_COMMAND_OVERRIDE_PLAN 2u /* COMMAND_OVERRIDE_PLAN */
#define WALKGEN_COM_STATE_VALID 1u /* COM_STATE_VALID */
#define WALKGEN_COM_STATE_FALLEN 2u /* COM_STATE_FALLEN */
#define WALKGEN_PLAN_FRAME_WORLD 0u /* PLAN_FRAME_WORLD */
#define WALKGEN_PLAN_FRAME_SUPPORT 1u /* PLAN_FRAME_SUPPORT */
#define WALKGEN_PLAN_END_STOP 0u /* PLAN_END_STOP */
#define WALKGEN_PLAN_END_CONTINUE 1u /* PLAN_END_CONTINUE */
#define WALKGEN_REFERENCE_REPLANNED 1u /* REFERENCE_REPLANNED */
#define WALKGEN_REFERENCE_PLAN_STALE 2u /* REFERENCE_PLAN_STALE */
#define WALKGEN_REFERENCE_FROM_MODEL 4u /* REFERENCE_FROM_MODEL */
#define WALKGEN_REFERENCE_STOPPING 8u /* REFERENCE_STOPPING */
#define WALKGEN_REFERENCE_FELL_BACK 16u /* REFERENCE_FELL_BACK */
#define WALKGEN_REFERENCE_COMMAND_TIMEOUT 32u /* REFERENCE_COMMAND_TIMEOUT */
#define WALKGEN_REFERENCE_STATE_LOST 64u /* REFERENCE_STATE_LOST */
#define WALKGEN_REFERENCE_COP_CORRECTED 128u /* REFERENCE_COP_CORRECTED */
#define WALKGEN_REFERENCE_FAULT_STOP 256u /* REFERENCE_FAULT_STOP */
#define WALKGEN_REFERENCE_PLAN_EXPIRED 512u /* REFERENCE_PLAN_EXPIRED */
#define WALKGEN_REFERENCE_FAULT 1024u /* REFERENCE_FAULT */
#define WALKGEN_REFERENCE_REACH_RELAXED 2048u /* REFERENCE_REACH_RELAXED */
#define WALKGEN_FOOT_BOTH 0u /* foot::BOTH */
#define WALKGEN_FOOT_LEFT 1u /* foot::LEFT */
#define WALKGEN_FOOT_RIGHT 2u /* foot::RIGHT */
#define WALKGEN_PHASE_STANDING 0u /* phase::STANDING */
#define WALKGEN_PHASE_STARTING 1u /* phase::STARTING */
#define WALKGEN_PHASE_SINGLE 2u /* phase::SINGLE */
#define WALKGEN_PHASE_DOUBLE 3u /* phase::DOUBLE */
#define WALKGEN_MODE_STANDING 0u /* mode::STANDING */
#define WALKGEN_MODE_WALKING 1u /* mode::WALKING */
#define WALKGEN_MODE_STOPPING 2u /* mode::STOPPING */
#define WALKGEN_MODE_PLAN_STALE 3u /* mode::PLAN_STALE */
#define WALKGEN_MODE_FAULT 4u /* mode::FAULT */
#define WALKGEN_FAULT_REASON_NONE 0u /* fault_reason::NONE */
#define WALKGEN_FAULT_REASON_CAPTURE_POINT_UNREACHABLE 1u /* fault_reason::CAPTURE_POINT_UNREACHABLE */
#define WALKGEN_FAULT_REASON_REPLANS_FAILING 2u /* fault_reason::REPLANS_FAILING */
#define WALKGEN_FAULT_REASON_STATE_DIVERGED 3u /* fault_reason::STATE_DIVERGED */
#define WALKGEN_FAULT_REASON_ROBOT_FALLEN 4u /* fault_reason::ROBOT_FALLEN */
#define WALKGEN_ERROR_CODE_NONE 0u /* error_code::NONE */
#define WALKGEN_ERROR_CODE_QP_INFEASIBLE 1u /* error_code::QP_INFEASIBLE */
#define WALKGEN_ERROR_CODE_QP_ITERATION_LIMIT 2u /* error_code::QP_ITERATION_LIMIT */
#define WALKGEN_ERROR_CODE_QP_NON_FINITE 3u /* error_code::QP_NON_FINITE */
#define WALKGEN_ERROR_CODE_QP_SOLVER_FAILURE 4u /* error_code::QP_SOLVER_FAILURE */
#define WALKGEN_ERROR_CODE_COMMAND_REJECTED 5u /* error_code::COMMAND_REJECTED */
#define WALKGEN_ERROR_CODE_STATE_REJECTED 6u /* error_code::STATE_REJECTED */
#define WALKGEN_ERROR_CODE_COMMAND_CLAMPED 7u /* error_code::COMMAND_CLAMPED */
#define WALKGEN_ERROR_CODE_COMMAND_IGNORED 8u /* error_code::COMMAND_IGNORED */
#define WALKGEN_ERROR_CODE_COMMAND_TIMEOUT 9u /* error_code::COMMAND_TIMEOUT */
#define WALKGEN_ERROR_CODE_STATE_JUMP 10u /* error_code::STATE_JUMP */
#define WALKGEN_ERROR_CODE_STATE_STALE 11u /* error_code::STATE_STALE */
#define WALKGEN_ERROR_CODE_STATE_TIMEOUT 12u /* error_code::STATE_TIMEOUT */
#define WALKGEN_ERROR_CODE_COP_CORRECTED 13u /* error_code::COP_CORRECTED */
#define WALKGEN_ERROR_CODE_FAULT_STOP 14u /* error_code::FAULT_STOP */
#define WALKGEN_ERROR_CODE_GUARD_FAULT 15u /* error_code::GUARD_FAULT */
#define WALKGEN_ERROR_CODE_COMMAND_STALE 16u /* error_code::COMMAND_STALE */
#define WALKGEN_ERROR_CODE_PLAN_REJECTED 17u /* error_code::PLAN_REJECTED */
#define WALKGEN_ERROR_CODE_GOAL_REJECTED 18u /* error_code::GOAL_REJECTED */
#define WALKGEN_COMMAND_SOURCE_VELOCITY 0u /* command_source::VELOCITY */
#define WALKGEN_COMMAND_SOURCE_PLAN 1u /* command_source::PLAN */
#define WALKGEN_COMMAND_SOURCE_GOAL 2u /* command_source::GOAL */
#define WALKGEN_PLAN_REJECTION_NONE 0u /* plan_rejection::NONE */
#define WALKGEN_PLAN_REJECTION_EMPTY 1u /* plan_rejection::EMPTY */
#define WALKGEN_PLAN_REJECTION_TOO_MANY 2u /* plan_rejection::TOO_MANY */
#define WALKGEN_PLAN_REJECTION_NON_FINITE 3u /* plan_rejection::NON_FINITE */
#define WALKGEN_PLAN_REJECTION_WRONG_FIRST_FOOT 4u /* plan_rejection::WRONG_FIRST_FOOT */
#define WALKGEN_PLAN_REJECTION_NOT_ALTERNATING 5u /* plan_rejection::NOT_ALTERNATING */
#define WALKGEN_PLAN_REJECTION_CROSSING_FEET 6u /* plan_rejection::CROSSING_FEET */
#define WALKGEN_PLAN_REJECTION_OUTSIDE_STEP_POLYGON 7u /* plan_rejection::OUTSIDE_STEP_POLYGON */
#define WALKGEN_PLAN_REJECTION_FEET_ANGLE 8u /* plan_rejection::FEET_ANGLE */
#define WALKGEN_PLAN_REJECTION_IN_THE_PAST 9u /* plan_rejection::IN_THE_PAST */
#define WALKGEN_PLAN_REJECTION_AHEAD 10u /* plan_rejection::AHEAD */
#define WALKGEN_PLAN_REJECTION_BAD_FOOT 11u /* plan_rejection::BAD_FOOT */
#define WALKGEN_PLAN_REJECTION_BAD_FRAME 12u /* plan_rejection::BAD_FRAME */
#define WALKGEN_PLAN_REJECTION_BAD_END 13u /* plan_rejection::BAD_END */
#define WALKGEN_PLAN_REJECTION_HEIGHT_UNSUPPORTED 14u /* plan_rejection::HEIGHT_UNSUPPORTED */
#define WALKGEN_PLAN_REJECTION_DURATION_UNSUPPORTED 15u /* plan_rejection::DURATION_UNSUPPORTED */
#define WALKGEN_PLAN_REJECTION_GOAL_UNREACHABLE 16u /* plan_rejection::GOAL_UNREACHABLE */
#define WALKGEN_PLAN_REJECTION_STALE 17u /* plan_rejection::STALE */
#define WALKGEN_PLAN_REJECTION_OUT_OF_SEQUENCE 18u /* plan_rejection::OUT_OF_SEQUENCE */
#define WALKGEN_PLAN_REJECTION_VERSION 19u /* plan_rejection::VERSION */
#define WALKGEN_PLAN_REJECTION_BAD_FLAGS 20u /* plan_rejection::BAD_FLAGS */
#define WALKGEN_PLAN_REJECTION_STOP_IN_FORCE 21u /* plan_rejection::STOP_IN_FORCE */
#define WALKGEN_PLAN_REJECTION_SUPERSEDED 22u /* plan_rejection::SUPERSEDED */
#define WALKGEN_PLAN_REJECTION_UNWALKABLE 23u /* plan_rejection::UNWALKABLE */
#define WALKGEN_PLAN_REJECTION_CONTROLLER_UNSUPPORTED 24u /* plan_rejection::CONTROLLER_UNSUPPORTED */

/* ---- Result codes. ---- */
#define WALKGEN_OK (0) /* done */
#define WALKGEN_NO_DATA (1) /* nothing new since the last take; the output is untouched */
#define WALKGEN_TIMEOUT (2) /* no new sample within the timeout; the output is untouched */
#define WALKGEN_ERR_NULL_ARGUMENT (-1) /* a pointer argument was NULL */
#define WALKGEN_ERR_INVALID_ARGUMENT (-2) /* a string was not UTF-8, or not a valid domain, root path or service prefix */
#define WALKGEN_ERR_PORT_NOT_OPEN (-3) /* the client was opened without this call's WALKGEN_PORT_* bit */
#define WALKGEN_ERR_NODE (-4) /* the iceoryx2 node could not be created */
#define WALKGEN_ERR_SERVICE (-5) /* a service could not be opened (another iceoryx2 version: ServiceInCorruptedState; another layout: IncompatibleTypes; limits) */
#define WALKGEN_ERR_PORT (-6) /* a publisher, subscriber, notifier or listener could not be created */
#define WALKGEN_ERR_SEND (-7) /* loaning, sending or notifying a sample failed */
#define WALKGEN_ERR_RECEIVE (-8) /* receiving a sample failed */
#define WALKGEN_ERR_VERSION (-9) /* a received message had another version; it was dropped */
#define WALKGEN_ERR_PANIC (-10) /* the library panicked (a bug); caught at the boundary */
#define WALKGEN_ERR_UNSAFE_ROOT (-11) /* the root path or a file of the domain belongs to another user or is writable by others; the last error message names it and the fix */

/* ---- Ports of walkgen_open. ---- */
#define WALKGEN_PORT_REFERENCE 1u /* receive references (can wait) */
#define WALKGEN_PORT_STATUS 2u /* receive the daemon status */
#define WALKGEN_PORT_ROBOT 4u /* receive the robot description */
#define WALKGEN_PORT_COM_STATE 8u /* publish CoM states */
#define WALKGEN_PORT_CMD_VEL 16u /* publish velocity commands */
#define WALKGEN_PORT_FOOTSTEP_PLAN 32u /* publish footstep plans */
#define WALKGEN_PORT_GOAL 64u /* publish goal poses */
#define WALKGEN_PORTS_TRACKER 15u /* REFERENCE | STATUS | ROBOT | COM_STATE */
#define WALKGEN_PORTS_COMMANDER 18u /* CMD_VEL | STATUS */

/* ---- Messages: the #[repr(C)] structs of walkgen::msg, fields in order, no padding.
 * Each carries its iceoryx2 type name (for the raw iceoryx2 route). ---- */

/** walkgen::msg::WindowStats: 24 bytes, alignment 8. */
#define WALKGEN_WINDOW_STATS_TYPE_NAME "walkgen::WindowStats"
typedef struct WalkgenWindowStats {
    double p50_us;                           /* offset 0 */
    double p99_us;                           /* offset 8 */
    double max_us;                           /* offset 16 */
} WalkgenWindowStats;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenWindowStats) == 24, "WalkgenWindowStats layout");

/** walkgen::msg::FootReference: 64 bytes, alignment 8. */
#define WALKGEN_FOOT_REFERENCE_TYPE_NAME "walkgen::FootReference"
typedef struct WalkgenFootReference {
    double position_m[3];                    /* offset 0 */
    double yaw_rad;                          /* offset 24 */
    double velocity_m_s[3];                  /* offset 32 */
    double reserved;                         /* offset 56 */
} WalkgenFootReference;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenFootReference) == 64, "WalkgenFootReference layout");

/** walkgen::msg::PlannedFootstep: 40 bytes, alignment 8. */
#define WALKGEN_PLANNED_FOOTSTEP_TYPE_NAME "walkgen::PlannedFootstep"
typedef struct WalkgenPlannedFootstep {
    double position_m[2];                    /* offset 0 */
    double yaw_rad;                          /* offset 16 */
    double touchdown_in_s;                   /* offset 24 */
    uint32_t foot;                           /* offset 32 */
    uint32_t reserved;                       /* offset 36 */
} WalkgenPlannedFootstep;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenPlannedFootstep) == 40, "WalkgenPlannedFootstep layout");

/** walkgen::msg::VelocityCommand: 48 bytes, alignment 8. */
#define WALKGEN_VELOCITY_COMMAND_TYPE_NAME "walkgen::VelocityCommand"
typedef struct WalkgenVelocityCommand {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    double vx_m_s;                           /* offset 24 */
    double vy_m_s;                           /* offset 32 */
    double wz_rad_s;                         /* offset 40 */
} WalkgenVelocityCommand;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenVelocityCommand) == 48, "WalkgenVelocityCommand layout");

/** walkgen::msg::ComState: 96 bytes, alignment 8. */
#define WALKGEN_COM_STATE_TYPE_NAME "walkgen::ComState"
typedef struct WalkgenComState {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    double position_m[3];                    /* offset 24 */
    double velocity_m_s[3];                  /* offset 48 */
    double acceleration_m_s2[3];             /* offset 72 */
} WalkgenComState;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenComState) == 96, "WalkgenComState layout");

/** walkgen::msg::WalkingReference: 656 bytes, alignment 8. */
#define WALKGEN_WALKING_REFERENCE_TYPE_NAME "walkgen::WalkingReference"
typedef struct WalkgenWalkingReference {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    uint64_t tick;                           /* offset 24 */
    uint64_t state_stamp_ns;                 /* offset 32 */
    uint64_t state_seq;                      /* offset 40 */
    double solve_us;                         /* offset 48 */
    double com_position_m[3];                /* offset 56 */
    double com_velocity_m_s[3];              /* offset 80 */
    double com_acceleration_m_s2[3];         /* offset 104 */
    double cop_m[2];                         /* offset 128 */
    double trunk_yaw_rad;                    /* offset 144 */
    double trunk_yaw_rate_rad_s;             /* offset 152 */
    WalkgenFootReference left_foot;          /* offset 160 */
    WalkgenFootReference right_foot;         /* offset 224 */
    uint32_t phase;                          /* offset 288 */
    uint32_t support;                        /* offset 292 */
    uint32_t step_index;                     /* offset 296 */
    uint32_t footstep_count;                 /* offset 300 */
    WalkgenPlannedFootstep footsteps[8];     /* offset 304 */
    double com_mean_velocity_m_s[2];         /* offset 624 */
    double com_sway_velocity_m_s[2];         /* offset 640 */
} WalkgenWalkingReference;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenWalkingReference) == 656, "WalkgenWalkingReference layout");

/** walkgen::msg::Push: 40 bytes, alignment 8. */
#define WALKGEN_PUSH_TYPE_NAME "walkgen::Push"
typedef struct WalkgenPush {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    double delta_velocity_m_s[2];            /* offset 24 */
} WalkgenPush;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenPush) == 40, "WalkgenPush layout");

/** walkgen::msg::RobotDescription: 176 bytes, alignment 8. */
#define WALKGEN_ROBOT_DESCRIPTION_TYPE_NAME "walkgen::RobotDescription"
typedef struct WalkgenRobotDescription {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    double gravity_m_s2;                     /* offset 24 */
    double com_height_m;                     /* offset 32 */
    double control_period_s;                 /* offset 40 */
    double sample_period_s;                  /* offset 48 */
    double single_support_s;                 /* offset 56 */
    double double_support_s;                 /* offset 64 */
    double sole_length_m;                    /* offset 72 */
    double sole_width_m;                     /* offset 80 */
    double sole_center_m[2];                 /* offset 88 */
    double cop_margin_m;                     /* offset 104 */
    double max_feet_angle_rad;               /* offset 112 */
    double max_feet_opening_rad;             /* offset 120 */
    double max_forward_m_s;                  /* offset 128 */
    double max_backward_m_s;                 /* offset 136 */
    double max_lateral_m_s;                  /* offset 144 */
    double max_yaw_rate_rad_s;               /* offset 152 */
    double linear_acceleration_m_s2;         /* offset 160 */
    double yaw_acceleration_rad_s2;          /* offset 168 */
} WalkgenRobotDescription;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenRobotDescription) == 176, "WalkgenRobotDescription layout");

/** walkgen::msg::DaemonStatus: 320 bytes, alignment 8. */
#define WALKGEN_DAEMON_STATUS_TYPE_NAME "walkgen::DaemonStatus"
typedef struct WalkgenDaemonStatus {
    uint32_t version;                        /* offset 0 */
    uint32_t mode;                           /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    uint64_t ticks;                          /* offset 24 */
    uint64_t overruns;                       /* offset 32 */
    uint64_t qp_failures;                    /* offset 40 */
    uint64_t fallbacks;                      /* offset 48 */
    uint64_t commands_rejected;              /* offset 56 */
    uint64_t commands_clamped;               /* offset 64 */
    uint64_t commands_ignored;               /* offset 72 */
    uint64_t command_timeouts;               /* offset 80 */
    uint64_t states_rejected;                /* offset 88 */
    uint64_t states_jumped;                  /* offset 96 */
    uint64_t states_stale;                   /* offset 104 */
    uint64_t state_timeouts;                 /* offset 112 */
    uint64_t cop_corrections;                /* offset 120 */
    uint64_t fault_stops;                    /* offset 128 */
    WalkgenWindowStats solve_time;           /* offset 136 */
    WalkgenWindowStats tick_time;            /* offset 160 */
    WalkgenWindowStats tick_lateness;        /* offset 184 */
    uint32_t rt_setup;                       /* offset 208 */
    uint32_t last_error;                     /* offset 212 */
    uint32_t reference_flags;                /* offset 216 */
    uint32_t fault_reason;                   /* offset 220 */
    double command[3];                       /* offset 224 */
    uint64_t guard_faults;                   /* offset 248 */
    uint64_t references_rejected;            /* offset 256 */
    uint64_t clock_fallback_ticks;           /* offset 264 */
    uint64_t plans_accepted;                 /* offset 272 */
    uint64_t plans_rejected;                 /* offset 280 */
    uint64_t goals_accepted;                 /* offset 288 */
    uint64_t goals_rejected;                 /* offset 296 */
    uint32_t plan_rejection;                 /* offset 304 */
    uint32_t plan_rejection_index;           /* offset 308 */
    uint32_t command_source;                 /* offset 312 */
    uint32_t record_dropped;                 /* offset 316 */
} WalkgenDaemonStatus;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenDaemonStatus) == 320, "WalkgenDaemonStatus layout");

/** walkgen::msg::Foothold: 48 bytes, alignment 8. */
#define WALKGEN_FOOTHOLD_TYPE_NAME "walkgen::Foothold"
typedef struct WalkgenFoothold {
    double position_m[3];                    /* offset 0 */
    double yaw_rad;                          /* offset 24 */
    double step_duration_s;                  /* offset 32 */
    uint32_t foot;                           /* offset 40 */
    uint32_t reserved;                       /* offset 44 */
} WalkgenFoothold;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenFoothold) == 48, "WalkgenFoothold layout");

/** walkgen::msg::FootstepPlan: 1584 bytes, alignment 8. */
#define WALKGEN_FOOTSTEP_PLAN_TYPE_NAME "walkgen::FootstepPlan"
typedef struct WalkgenFootstepPlan {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    uint32_t frame;                          /* offset 24 */
    uint32_t end;                            /* offset 28 */
    uint64_t first_step;                     /* offset 32 */
    uint32_t count;                          /* offset 40 */
    uint32_t reserved;                       /* offset 44 */
    WalkgenFoothold footholds[32];           /* offset 48 */
} WalkgenFootstepPlan;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenFootstepPlan) == 1584, "WalkgenFootstepPlan layout");

/** walkgen::msg::GoalPose: 56 bytes, alignment 8. */
#define WALKGEN_GOAL_POSE_TYPE_NAME "walkgen::GoalPose"
typedef struct WalkgenGoalPose {
    uint32_t version;                        /* offset 0 */
    uint32_t flags;                          /* offset 4 */
    uint64_t seq;                            /* offset 8 */
    uint64_t stamp_ns;                       /* offset 16 */
    uint32_t frame;                          /* offset 24 */
    uint32_t reserved;                       /* offset 28 */
    double position_m[2];                    /* offset 32 */
    double yaw_rad;                          /* offset 48 */
} WalkgenGoalPose;
WALKGEN_STATIC_ASSERT(sizeof(WalkgenGoalPose) == 56, "WalkgenGoalPose layout");

/* ---- The client API (walkgen-client). ----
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

#ifdef __cplusplus
}
#endif

#endif /* WALKGEN_H */

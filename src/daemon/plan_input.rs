//! The daemon's plan input: which received footstep plan or goal pose is handed to the
//! controller, and the counters and last refusal the status reports. Pure and
//! allocation-free (a plan is stored inline); the caller passes the time.
//!
//! Policy, in the order applied to every received `walkgen::FootstepPlan` and
//! `walkgen::GoalPose`; the first rule that fails refuses it as a whole, counts it and keeps
//! its reason ([`RejectionCode`]), and the plan, goal or velocity command in force stays:
//! 1. its form ([`crate::msg::convert::MessageRejection`]): the version, the flags and
//!    reserved fields (0), the frame and end codes, the count (1 to `MAX_FOOTHOLDS`), and
//!    foothold by foothold its foot code, finite values, a ground height of 0 and a step
//!    duration of 0 (the gait's);
//! 2. a `stamp_ns` more than `daemon.command_stale_ms` from the tick that receives it: stale
//!    (the command's rule);
//! 3. a `seq` not above the last one of the same publisher on the same topic: out of
//!    sequence (plans and goals keep separate sequences, as commands do);
//! 4. it then waits for the tick ([`PlanInput::take_pending`]); a newer one that passes
//!    before that tick replaces it, and the replaced one is refused as superseded.
//!
//! At the tick the core refuses it while it imposes a stop, else hands it to the controller,
//! which checks it against the feet and the gait (`PlanRejection`, `GoalRejection`); the core
//! reports the outcome back with [`PlanInput::count_accepted`] or [`PlanInput::count_rejected`].

use crate::footstep_plan::PlanFrame;
use crate::geometry::Pose2;
use crate::msg::convert::{PlanRequest, RejectionCode};
use crate::msg::{self, command_source, plan_rejection};

use super::command::Sequences;

/// Whether a request is a footstep plan or a goal pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequestKind {
    /// A `walkgen::FootstepPlan`.
    Plan,
    /// A `walkgen::GoalPose`.
    Goal,
}

impl RequestKind {
    /// The [`command_source`] of a request of this kind once taken.
    pub fn source(self) -> u32 {
        match self {
            Self::Plan => command_source::PLAN,
            Self::Goal => command_source::GOAL,
        }
    }

    /// The [`msg::error_code`] of a refusal of this kind.
    pub fn error_code(self) -> u32 {
        match self {
            Self::Plan => msg::error_code::PLAN_REJECTED,
            Self::Goal => msg::error_code::GOAL_REJECTED,
        }
    }
}

/// A plan or goal that passed the message policy, for the controller at the next tick.
// Stored inline, as the plan itself is: boxing the large variant would allocate in the tick.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// A footstep plan.
    Plan(PlanRequest),
    /// A goal stance in its frame.
    Goal {
        /// The stance (midpoint between the feet and their yaw).
        pose: Pose2,
        /// The frame of `pose`.
        frame: PlanFrame,
    },
}

impl Request {
    /// Its kind.
    pub fn kind(&self) -> RequestKind {
        match self {
            Self::Plan(_) => RequestKind::Plan,
            Self::Goal { .. } => RequestKind::Goal,
        }
    }
}

/// What happened to one received plan or goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanVerdict {
    /// It passed the message policy and goes to the controller at the next tick.
    Pending,
    /// As [`Self::Pending`], replacing one that waited for the same tick, which is refused
    /// ([`plan_rejection::SUPERSEDED`]).
    Superseding {
        /// The kind of the one replaced.
        replaced: RequestKind,
    },
    /// Refused, for this reason.
    Rejected(RejectionCode),
}

/// Counters of [`PlanInput`]: every received plan and goal ends in exactly one of them
/// (once its tick has run).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlanCounters {
    /// Footstep plans taken by the controller, their first replan solved.
    pub plans_accepted: u64,
    /// Footstep plans refused, by the message policy, the core or the controller.
    pub plans_rejected: u64,
    /// Goal poses taken.
    pub goals_accepted: u64,
    /// Goal poses refused.
    pub goals_rejected: u64,
}

/// The plan side of the daemon's state.
#[derive(Debug, Clone)]
pub struct PlanInput {
    stale_ns: u64,
    plan_sequences: Sequences,
    goal_sequences: Sequences,
    pending: Option<Request>,
    counters: PlanCounters,
    last_rejection: RejectionCode,
}

impl PlanInput {
    /// Nothing received yet; plans and goals stamped farther than `stale_ns` from their
    /// receipt are refused.
    pub fn new(stale_ns: u64) -> Self {
        Self {
            stale_ns,
            plan_sequences: Sequences::new(),
            goal_sequences: Sequences::new(),
            pending: None,
            counters: PlanCounters::default(),
            last_rejection: RejectionCode::of(plan_rejection::NONE),
        }
    }

    /// Takes one received plan from `publisher`, heard at `now_ns`.
    pub fn offer_plan(
        &mut self,
        publisher: u128,
        m: &msg::FootstepPlan,
        now_ns: u64,
    ) -> PlanVerdict {
        let request = match m.to_request() {
            Ok(p) => Request::Plan(p),
            Err(why) => return self.reject(RequestKind::Plan, (&why).into()),
        };
        self.screen(publisher, m.seq, m.stamp_ns, now_ns, request)
    }

    /// Takes one received goal from `publisher`, heard at `now_ns`.
    pub fn offer_goal(&mut self, publisher: u128, m: &msg::GoalPose, now_ns: u64) -> PlanVerdict {
        let request = match m.to_goal() {
            Ok((pose, frame)) => Request::Goal { pose, frame },
            Err(why) => return self.reject(RequestKind::Goal, (&why).into()),
        };
        self.screen(publisher, m.seq, m.stamp_ns, now_ns, request)
    }

    /// Rules 2 to 4 of the policy for a well-formed `request`.
    fn screen(
        &mut self,
        publisher: u128,
        seq: u64,
        stamp_ns: u64,
        now_ns: u64,
        request: Request,
    ) -> PlanVerdict {
        let kind = request.kind();
        if stamp_ns.abs_diff(now_ns) > self.stale_ns {
            return self.reject(kind, RejectionCode::of(plan_rejection::STALE));
        }
        let sequences = match kind {
            RequestKind::Plan => &mut self.plan_sequences,
            RequestKind::Goal => &mut self.goal_sequences,
        };
        if !sequences.advance(publisher, seq, now_ns) {
            return self.reject(kind, RejectionCode::of(plan_rejection::OUT_OF_SEQUENCE));
        }
        let superseded = self.cancel_pending();
        self.pending = Some(request);
        match superseded {
            Some(replaced) => PlanVerdict::Superseding { replaced },
            None => PlanVerdict::Pending,
        }
    }

    fn reject(&mut self, kind: RequestKind, why: RejectionCode) -> PlanVerdict {
        self.count_rejected(kind, why);
        PlanVerdict::Rejected(why)
    }

    /// Refuses the request waiting for the tick, if any, as superseded; returns its kind.
    pub fn cancel_pending(&mut self) -> Option<RequestKind> {
        let kind = self.pending.take()?.kind();
        self.count_rejected(kind, RejectionCode::of(plan_rejection::SUPERSEDED));
        Some(kind)
    }

    /// The request waiting for the tick, if any (the core hands it to the controller).
    pub fn take_pending(&mut self) -> Option<Request> {
        self.pending.take()
    }

    /// Counts a request of `kind` the controller took.
    pub fn count_accepted(&mut self, kind: RequestKind) {
        match kind {
            RequestKind::Plan => self.counters.plans_accepted += 1,
            RequestKind::Goal => self.counters.goals_accepted += 1,
        }
    }

    /// Counts a request of `kind` refused for `why`, which becomes the last refusal.
    pub fn count_rejected(&mut self, kind: RequestKind, why: RejectionCode) {
        match kind {
            RequestKind::Plan => self.counters.plans_rejected += 1,
            RequestKind::Goal => self.counters.goals_rejected += 1,
        }
        self.last_rejection = why;
    }

    /// Counters so far.
    pub fn counters(&self) -> PlanCounters {
        self.counters
    }

    /// The reason of the last refusal ([`plan_rejection::NONE`] before the first).
    pub fn last_rejection(&self) -> RejectionCode {
        self.last_rejection
    }
}

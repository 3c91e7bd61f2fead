//! Walks, and joining a new plan onto a walk at any instant (docs/theory.md §2.5).
//!
//! A [`Walk`] is what the controller samples while walking: a [`Trajectory`] with its time
//! origin on the controller clock, the index of its first foothold among the walk's, and a
//! [`Blend`], the offset that makes it continue the desired state the walk had when it was
//! started or replaced.
//!
//! A replacement at controller time t_s keeps every foothold already begun (the support and,
//! in single support, the swing foot's target) and appends the new steps: the *equivalent*
//! plan. Its trajectory ξ_eq is what the equivalent plan sent before the walk would give from
//! the kept footholds on; it differs from the walked ξ at t_s by Δξ₀ = ξ(t_s) − ξ_eq(t_s)
//! (the backwards recursion (2.11) propagates the new steps into the corner points). The blend
//! adds to ξ_eq a cubic Δξ(τ), τ = t − t_s, from (Δξ₀, Δξ̇₀) to (0, 0) at a join time t_j,
//! (2.15) with zero end values, so that
//! * ξ and ξ̇ are continuous at t_s, hence the VRP r = ξ − ξ̇/ω (2.13) too;
//! * from t_j on, ξ = ξ_eq exactly;
//! * the CoM solves (2.9) exactly from the walked CoM at t_s: Δx = P(τ) + C e^{−ωτ} with the
//!   polynomial particular solution P = Δξ − Δξ̇/ω + Δξ̈/ω² − Δξ⃛/ω³ before t_j and
//!   Δx(t_j) e^{−ω(t − t_j)} after.
//!
//! The join time is the end of the current segment or of a later one that still belongs to
//! the kept footholds, the first for which the blended VRP stays in the support polygon (at
//! least [`REPLAN_SUPPORT_MARGIN`] inside, or no further out than the plan itself puts it) at
//! every millisecond of the blend, and at 32 points at least (a blend shorter than a tick has
//! a VRP excursion growing as 1/T). The support phase (contacts, load-transfer shares, foot
//! poses) at t_s must be the walked one; otherwise, or when no join time works, the plan
//! cannot be joined at this instant and is refused, except a stop, which then keeps one more
//! of the walked footholds and tries again.

use super::{ControllerError, EdgeContacts};
use crate::contact::{FootGeometry, SupportPolygon};
use crate::plan::{Footstep, Plan, PlanError, PlanLimits, StanceForm};
use crate::planner::{SegmentKind, SegmentPhase, StartState, Trajectory};
use crate::types::{Feet, SupportPhase, TrajectorySample, Vec3};

/// How far inside the support polygon \[m\] the blended VRP must stay (unless the plan itself
/// comes closer to the edge, e.g. heel and toe points on the sole edge).
pub const REPLAN_SUPPORT_MARGIN: f64 = 0.01;

/// Largest step \[s\] between two checks of the blended VRP.
const CHECK_STEP: f64 = 1e-3;

/// Fewest checks of the blended VRP over a blend, however short.
const MIN_CHECKS: usize = 32;

/// A DCM offset this small \[m\], \[m/s\] needs no blend.
const NO_OFFSET: f64 = 1e-12;

/// Phases, shares and poses equal within this.
const SAME_PHASE: f64 = 1e-9;

/// The offset added to a walk's trajectory (see the module docs). Times are trajectory times
/// \[s\]; offsets in the world frame \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blend {
    /// Where the offset starts, t_s \[s\].
    t0: f64,
    /// The join time t_j \[s\]: no DCM offset from here on.
    t1: f64,
    /// Δξ(τ) = c₀ + c₁τ + c₂τ² + c₃τ³, τ = t − t0 \[m/sⁿ\].
    dcm: [Vec3; 4],
    /// C of Δx = P(τ) + C e^{−ωτ} on [t0, t1] \[m\].
    com_free: Vec3,
    /// Δx(t1) \[m\], decaying as e^{−ω(t − t1)} after t1.
    com_after: Vec3,
}

impl Blend {
    /// Only a CoM offset `com` \[m\] at trajectory time `t0`, decaying by (2.9): a walk started
    /// while the desired CoM still converged on a previous walk's tail.
    pub(crate) fn com_only(t0: f64, com: Vec3) -> Blend {
        Blend {
            t0,
            t1: t0,
            dcm: [Vec3::zeros(); 4],
            com_free: Vec3::zeros(),
            com_after: com,
        }
    }

    /// The blend from the walked state `walked` to the trajectory state `eq`, both at
    /// trajectory time `t0`, joining at `t1` ≥ `t0`, for ω = `omega`.
    fn between(
        walked: &TrajectorySample,
        eq: &TrajectorySample,
        t0: f64,
        t1: f64,
        omega: f64,
    ) -> Blend {
        let p0 = walked.dcm - eq.dcm;
        let v0 = walked.dcm_velocity - eq.dcm_velocity;
        let x0 = walked.com_position - eq.com_position;
        let length = t1 - t0;
        if length <= 0.0 {
            return Blend::com_only(t0, x0);
        }
        // (2.15) with zero end values.
        let dcm = crate::planner::hermite(p0, v0, Vec3::zeros(), Vec3::zeros(), length);
        let mut blend = Blend {
            t0,
            t1,
            dcm,
            com_free: Vec3::zeros(),
            com_after: Vec3::zeros(),
        };
        blend.com_free = x0 - blend.particular(0.0, omega);
        blend.com_after =
            blend.particular(length, omega) + blend.com_free * (-omega * length).exp();
        blend
    }

    /// Δξ, Δξ̇ at τ.
    fn dcm_offset(&self, tau: f64) -> (Vec3, Vec3) {
        let [c0, c1, c2, c3] = self.dcm;
        let p = c0 + (c1 + (c2 + c3 * tau) * tau) * tau;
        let v = c1 + (c2 * 2.0 + c3 * (3.0 * tau)) * tau;
        (p, v)
    }

    /// P(τ) = Δξ − Δξ̇/ω + Δξ̈/ω² − Δξ⃛/ω³, the particular solution of Δẋ = ω(Δξ − Δx).
    fn particular(&self, tau: f64, omega: f64) -> Vec3 {
        let [_, _, c2, c3] = self.dcm;
        let (p, v) = self.dcm_offset(tau);
        let a = c2 * 2.0 + c3 * (6.0 * tau);
        let j = c3 * 6.0;
        p - v / omega + a / (omega * omega) - j / (omega * omega * omega)
    }

    /// Adds the offset to a sample of the trajectory at trajectory time `t` \[s\].
    pub(crate) fn apply(&self, s: &mut TrajectorySample, t: f64, omega: f64) {
        let tau = (t - self.t0).max(0.0);
        if t < self.t1 {
            let (p, v) = self.dcm_offset(tau);
            s.dcm += p;
            s.dcm_velocity += v;
            s.vrp += p - v / omega; // (2.13)
            s.com_position += self.particular(tau, omega) + self.com_free * (-omega * tau).exp();
        } else if self.com_after != Vec3::zeros() {
            s.com_position += self.com_after * (-omega * (t - self.t1)).exp();
        } else {
            return;
        }
        s.com_velocity = (s.dcm - s.com_position) * omega; // (2.9)
    }

    /// The join time t_j \[s\] (trajectory time).
    pub fn join_time(&self) -> f64 {
        self.t1
    }

    /// The switch time t_s \[s\] where the blend starts (trajectory time).
    pub fn start_time(&self) -> f64 {
        self.t0
    }
}

/// A walk: the trajectory the controller samples, placed on the controller clock.
#[derive(Clone, Debug)]
pub struct Walk {
    pub(crate) ticket: u64,
    pub(crate) plan_id: u32,
    /// The plan the trajectory was built from (stance included; its footstep 0 is the walk's
    /// footstep `base`).
    pub(crate) plan: Plan,
    pub(crate) start: StartState,
    pub(crate) trajectory: Trajectory,
    /// Controller time of trajectory time 0 \[s\].
    pub(crate) origin: f64,
    /// Index of the plan's footstep 0 among the footholds of the walk since it began.
    pub(crate) base: usize,
    pub(crate) blend: Blend,
    pub(crate) edges: EdgeContacts,
}

impl Walk {
    /// The desired state at controller time `now` \[s\] (blend applied; `footstep_index`
    /// counted from the walk's first foothold; `time` = trajectory time).
    pub fn sample(&self, now: f64) -> TrajectorySample {
        let t = now - self.origin;
        let mut s = self.trajectory.sample(t);
        self.blend.apply(&mut s, t, self.trajectory.omega());
        s.footstep_index += self.base;
        s
    }

    /// The plan id this walk was sent with.
    pub fn plan_id(&self) -> u32 {
        self.plan_id
    }

    /// The trajectory (in trajectory time, without the blend).
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The plan the trajectory was built from (stance included).
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Index of the plan's footstep 0 among the footholds of the walk since it began.
    pub fn base(&self) -> usize {
        self.base
    }

    /// Controller time \[s\] of trajectory time 0.
    pub fn origin(&self) -> f64 {
        self.origin
    }

    /// The blend that continues the previous desired state.
    pub fn blend(&self) -> &Blend {
        &self.blend
    }

    /// Controller time \[s\] at which the walk's trajectory ends (its rest phase is over).
    pub fn end_time(&self) -> f64 {
        self.origin + self.trajectory.duration()
    }
}

/// What [`join`] needs besides the two plans.
pub(crate) struct JoinContext<'a> {
    pub limits: &'a PlanLimits,
    pub foot: &'a FootGeometry,
}

/// Builds into `into` the walk that replaces `old` at controller time `switch` \[s\] with the
/// steps of `steps` (a `stance: current` plan whose parameters were checked against the
/// walk's). Nothing but `into` changes; on error `into` may hold a partial build (it is a
/// spare).
pub(crate) fn join(
    old: &Walk,
    steps: &Plan,
    switch: f64,
    into: &mut Walk,
    ctx: &JoinContext<'_>,
) -> Result<(), ControllerError> {
    let t_old = switch - old.origin;
    if !(t_old >= 0.0 && t_old < old.trajectory.duration()) {
        return Err(ControllerError::WalkEnding);
    }
    let Some(segment) = old.trajectory.segment_at(t_old) else {
        return Err(ControllerError::WalkEnding);
    };
    // The footholds already begun: through `kept`; the trajectory may start `anchor`
    // footholds later (the footholds before it no longer shape anything ahead).
    let (kept, anchor) = match segment.phase {
        SegmentPhase::SingleSupport { support } => (support + 1, support.saturating_sub(1)),
        SegmentPhase::DoubleSupport { leading, .. } => (leading, leading.saturating_sub(2)),
        SegmentPhase::InitialTransfer { to, .. } => (to, 0),
        SegmentPhase::Standing { .. } => return Err(ControllerError::WalkEnding),
    };
    let last = old.plan.footsteps.len() - 1;
    if kept > last {
        return Err(ControllerError::WalkEnding);
    }
    let walked = old.sample(switch);
    let stop = steps.footsteps.is_empty();
    let mut kept = kept;
    loop {
        match join_keeping(old, steps, switch, &walked, kept, anchor, into, ctx) {
            Ok(()) => return Ok(()),
            // A stop ends the walk at the next stance it can: keep one more walked foothold.
            Err(ControllerError::JoinInfeasible { .. } | ControllerError::JoinPhase)
                if stop && kept < last =>
            {
                kept += 1;
            }
            Err(e) => return Err(e),
        }
    }
}

/// [`join`] keeping the walked footholds through `kept`, the trajectory starting at foothold
/// `anchor`.
#[allow(clippy::too_many_arguments)]
fn join_keeping(
    old: &Walk,
    steps: &Plan,
    switch: f64,
    walked: &TrajectorySample,
    kept: usize,
    anchor: usize,
    into: &mut Walk,
    ctx: &JoinContext<'_>,
) -> Result<(), ControllerError> {
    let footsteps = old.plan.footsteps.get(anchor..=kept).unwrap_or(&[]);
    let lift = Vec3::new(0.0, 0.0, old.plan.vrp_height);
    let (start, origin) = if anchor == 0 {
        (old.start, old.origin)
    } else {
        // The trajectory starts with a transfer onto `anchor + 1` ending where that foothold's
        // walked phase begins; it lies before `switch` and is never sampled.
        let (Some(a), Some(b)) = (footsteps.first(), footsteps.get(1)) else {
            return Err(ControllerError::WalkEnding);
        };
        let Some(t_support) = old
            .trajectory
            .phases()
            .iter()
            .find(|p| p.footstep == anchor + 1)
            .map(|p| p.t0)
        else {
            return Err(ControllerError::WalkEnding);
        };
        (
            StartState::at_rest(0.5 * (a.position + b.position) + lift),
            old.origin + t_support - a.duration,
        )
    };
    let plan = &mut into.plan;
    plan.clone_from(&old.plan);
    plan.ending = steps.ending;
    plan.stance = StanceForm::Included;
    plan.initial_com = start.com_position;
    plan.footsteps.clear();
    plan.footsteps.extend_from_slice(footsteps);
    plan.footsteps.extend_from_slice(&steps.footsteps);
    let own = footsteps.len();
    plan.validate(ctx.limits)
        .map_err(|e| ControllerError::Plan(renumbered(e, own)))?;
    into.trajectory.rebuild_checked(plan, Some(&start))?;
    let omega = into.trajectory.omega();
    let t_new = switch - origin;
    let eq = into.trajectory.sample(t_new);
    same_phase(walked, &eq, old.base + anchor)?;

    // The join: the end of the current segment or of a later one of the kept footholds.
    let kept_local = kept - anchor;
    let mut best = f64::NEG_INFINITY;
    let no_offset = (walked.dcm - eq.dcm).norm() <= NO_OFFSET
        && (walked.dcm_velocity - eq.dcm_velocity).norm() <= NO_OFFSET;
    let candidates = into
        .trajectory
        .segments()
        .iter()
        .filter(|s| s.t1 > t_new && s.kind != SegmentKind::Constant)
        .take_while(|s| s.footstep_index <= kept_local)
        .map(|s| s.t1);
    let candidates = std::iter::once(t_new)
        .filter(|_| no_offset)
        .chain(candidates);
    for t_join in candidates {
        let blend = Blend::between(walked, &eq, t_new, t_join, omega);
        match support_margin(&into.trajectory, &blend, old.edges, ctx.foot) {
            Ok(()) => {
                into.ticket = 0;
                into.plan_id = 0;
                into.start = start;
                into.origin = origin;
                into.base = old.base + anchor;
                into.blend = blend;
                into.edges = old.edges;
                return Ok(());
            }
            Err(excess) => best = best.max(-excess),
        }
    }
    Err(ControllerError::JoinInfeasible {
        excess: if best.is_finite() {
            -best
        } else {
            f64::INFINITY
        },
    })
}

/// Refuses a join whose support phase at the switch differs from the walked one.
fn same_phase(
    walked: &TrajectorySample,
    eq: &TrajectorySample,
    base: usize,
) -> Result<(), ControllerError> {
    let phase_equal = |a: &SupportPhase, b: &SupportPhase| {
        a.left == b.left
            && a.right == b.right
            && match (a.transfer, b.transfer) {
                (None, None) => true,
                (Some(x), Some(y)) => {
                    x.from == y.from
                        && (x.progress - y.progress).abs() <= SAME_PHASE
                        && (x.start_share - y.start_share).abs() <= SAME_PHASE
                        && (x.end_share - y.end_share).abs() <= SAME_PHASE
                }
                _ => false,
            }
    };
    let pose_equal = |a: &crate::types::FootPose, b: &crate::types::FootPose| {
        (a.position - b.position).norm() <= SAME_PHASE && (a.yaw - b.yaw).abs() <= SAME_PHASE
    };
    if phase_equal(&walked.phase, &eq.phase)
        && pose_equal(&walked.left_foot, &eq.left_foot)
        && pose_equal(&walked.right_foot, &eq.right_foot)
        && walked.footstep_index == eq.footstep_index + base
    {
        Ok(())
    } else {
        Err(ControllerError::JoinPhase)
    }
}

/// Checks the blended VRP over the blend, every [`CHECK_STEP`] at most (at [`MIN_CHECKS`]
/// points at least) and at both ends:
/// `Err(excess)` \[m\] with the largest shortfall from the required margin.
fn support_margin(
    trajectory: &Trajectory,
    blend: &Blend,
    edges: EdgeContacts,
    foot: &FootGeometry,
) -> Result<(), f64> {
    let omega = trajectory.omega();
    let lift = Vec3::new(0.0, 0.0, trajectory.vrp_height());
    let length = blend.t1 - blend.t0;
    // At least MIN_CHECKS points: a blend shorter than a tick still has its VRP excursion
    // (|Δr| grows as 1/T) inside.
    let steps = ((length / CHECK_STEP).ceil() as usize).max(MIN_CHECKS);
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = blend.t0 + length * (k as f64 / steps as f64);
        let mut s = trajectory.sample(t);
        edges.model(&mut s.phase);
        let planned_ecmp = s.vrp - lift;
        blend.apply(&mut s, t, omega);
        let ground = planned_ecmp.z;
        let Ok(polygon) = SupportPolygon::of_contacts(
            &s.phase,
            &s.feet(),
            &Feet::splat(*foot),
            &s.com_position,
            ground,
        ) else {
            return Err(f64::INFINITY);
        };
        let required = polygon
            .signed_distance(&planned_ecmp)
            .min(REPLAN_SUPPORT_MARGIN);
        let margin = polygon.signed_distance(&(s.vrp - lift));
        worst = worst.max(required - margin);
    }
    if worst <= 1e-9 {
        Ok(())
    } else {
        Err(worst)
    }
}

/// A validation error of an equivalent plan, its footstep indices counted in the new steps
/// (the first `kept` footholds are the walked ones).
fn renumbered(error: PlanError, kept: usize) -> PlanError {
    let shift = |i: usize| i.saturating_sub(kept);
    match error {
        PlanError::Invalid { footstep, value } => PlanError::Invalid {
            footstep: footstep.map(shift),
            value,
        },
        PlanError::SidesNotAlternating { footstep, side } => PlanError::SidesNotAlternating {
            footstep: shift(footstep),
            side,
        },
        PlanError::DoubleSupportTooLong {
            footstep,
            duration,
            window,
            part,
        } => PlanError::DoubleSupportTooLong {
            footstep: shift(footstep),
            duration,
            window,
            part,
        },
        PlanError::StepTooLong {
            footstep,
            distance,
            limit,
        } => PlanError::StepTooLong {
            footstep: shift(footstep),
            distance,
            limit,
        },
        PlanError::StepTooHigh {
            footstep,
            height,
            limit,
        } => PlanError::StepTooHigh {
            footstep: shift(footstep),
            height,
            limit,
        },
        PlanError::TurnTooLarge {
            footstep,
            turn,
            limit,
        } => PlanError::TurnTooLarge {
            footstep: shift(footstep),
            turn,
            limit,
        },
        other => other,
    }
}

/// The footholds of a `stance: current` plan started while standing: the stance prepended,
/// the foot that steps first as `footsteps[0]` (both stance durations: the first step's).
pub(crate) fn with_stance(steps: &Plan, rest: &TrajectorySample, into: &mut Plan) {
    into.clone_from(steps);
    into.stance = StanceForm::Included;
    into.footsteps.clear();
    if let Some(first) = steps.footsteps.first() {
        let stance = |side| Footstep {
            side,
            position: rest.foot(side).position,
            yaw: rest.foot(side).yaw,
            duration: first.duration,
        };
        into.footsteps.push(stance(first.side));
        into.footsteps.push(stance(first.side.opposite()));
    }
    into.footsteps.extend_from_slice(&steps.footsteps);
    into.initial_com = rest.com_position;
}

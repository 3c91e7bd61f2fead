//! Preparing plans off the control thread ([`PlanBuilder`]): validation, the walk of a plan
//! started standing, and joining a new plan onto a walk at any instant (docs/theory.md §2.5).
//!
//! A replacement at controller time t_s keeps every foothold already begun (the support and,
//! in single support, the swing foot's target) and appends the new steps: the *equivalent*
//! plan. Its trajectory ξ_eq is what the equivalent plan sent before the walk would give from
//! the kept footholds on; it differs from the walked ξ at t_s by Δξ₀ = ξ(t_s) − ξ_eq(t_s)
//! (the backwards recursion (2.11) propagates the new steps into the corner points). The
//! walk's [`Blend`] adds to ξ_eq a cubic offset from (Δξ₀, Δξ̇₀) at t_s to zero at a join time
//! t_j ((2.15) with zero end values), with the CoM following by (2.9) (`controller/walk.rs`).
//!
//! The join time is the end of the current segment or of a later one that still belongs to
//! the kept footholds, the first for which the blended VRP stays in the support polygon (at
//! least [`REPLAN_SUPPORT_MARGIN`] inside, or no further out than the plan itself puts it) at
//! every millisecond of the blend, and at 32 points at least (a blend shorter than a tick has
//! a VRP excursion growing as 1/T). The support phase (contacts, load-transfer shares, foot
//! poses) at t_s must be the walked one; otherwise, or when no join time works, the plan
//! cannot be joined at this instant and is refused, except a stop, which then keeps one more
//! of the walked footholds and tries again.

use super::walk::EdgeContacts;
#[cfg(doc)]
use super::Controller;
use super::{Blend, ConfigError, ControllerConfig, PlanReference, PlanRefusal, Walk};
use crate::check::non_negative;
use crate::contact::{FootGeometry, SupportPolygon};
use crate::plan::{Footstep, Plan, PlanError, PlanLimits, StanceForm, StartMode, SupportMode};
use crate::planner::{SegmentKind, SegmentPhase, StartState, Trajectory};
use crate::swing::{SwingParams, SwingPlan};
use crate::types::{
    heading_difference, Feet, FootContact, FootPose, Side, SupportPhase, TrajectorySample, Vec3,
};

/// A heel or toe offset within this distance \[m\] of the sole edge (L/2) counts as on the
/// edge (line contact kept); further inside, the foot is modelled `Flat` (1 mm).
pub const EDGE_CONTACT_TOLERANCE: f64 = 1e-3;

/// Offsets up to this much \[m\] beyond L/2 count as L/2 (rounding of L/2 itself).
const OFFSET_ROUNDING: f64 = 1e-12;

/// Plans of up to this many footsteps (or the plan limit, if lower) are planned into buffers
/// allocated by [`Controller::new`]; larger ones allocate once when submitted.
pub const RESERVED_FOOTSTEPS: usize = 1000;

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

/// A plan's Δz_vrp \[m\] equals the controller's when they differ by at most this fraction
/// of max(Δz_vrp, 1 m) (relative). Both are the same decimal number sent twice (plan file or
/// message, and the configuration): 1e-9 absorbs any rounding on the way (f64 rounding is
/// ~1e-16 relative) and is far below any height difference that would change ω noticeably.
const VRP_HEIGHT_TOLERANCE: f64 = 1e-9;

/// A replacement's timing and VRP parameters (Δt_DS \[s\], α, α_HT, heel / toe offsets
/// \[m\]) equal the walked plan's when they differ by at most this fraction of
/// max(|walked value|, 1) (relative). A replacement repeats the walked plan's numbers, so only
/// rounding may differ; 1e-12 allows a few thousand ulps and refuses any real change.
const REPLAN_PARAMETER_TOLERANCE: f64 = 1e-12;

/// A shortfall \[m\] of the blended VRP from its required margin up to this counts as none.
/// Where the plan itself comes closer to the edge than [`REPLAN_SUPPORT_MARGIN`], the required
/// margin is the plan's own distance, which the blended VRP meets only up to the rounding of
/// the blend and of the polygon distances (far below 1 nm); 1e-9 m keeps such joins feasible
/// and is physically nothing.
const SUPPORT_MARGIN_TOLERANCE: f64 = 1e-9;

/// What a prepared plan was prepared for. (Its size does not matter: it lives in a
/// [`PreparedPlan`], which is boxed to cross threads.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Prepared {
    /// To start from this rest.
    Standing { rest: TrajectorySample },
    /// To replace the walk `ticket` at controller time `switch` \[s\].
    Walking { ticket: u64, switch: f64 },
}

/// A plan validated and planned for a [`PlanReference`], ready for [`Controller::accept`].
/// Box it to hand it between threads by moving a pointer.
#[derive(Debug)]
pub struct PreparedPlan {
    pub(super) base: Prepared,
    pub(super) walk: Walk,
}

impl PreparedPlan {
    /// The id the plan was sent with.
    pub fn plan_id(&self) -> u32 {
        self.walk.plan_id
    }

    /// Its walk (after [`Controller::accept`]: a spare).
    pub fn walk(&self) -> &Walk {
        &self.walk
    }

    /// Its trajectory (after [`Controller::accept`]: a spare's).
    pub fn trajectory(&self) -> &Trajectory {
        &self.walk.trajectory
    }

    /// For a replacement, the controller time \[s\] it is switched in at.
    pub fn switch_time(&self) -> Option<f64> {
        match self.base {
            Prepared::Walking { switch, .. } => Some(switch),
            Prepared::Standing { .. } => None,
        }
    }
}

/// Validates footstep plans and plans their walks off the control thread (docs/theory.md
/// §5.1 D18 and §2.5 list the rules). Walks handed back with [`PlanBuilder::recycle`] are
/// rebuilt in place, so once warm, preparing a plan of up to [`RESERVED_FOOTSTEPS`]
/// footsteps reuses their buffers. The builder keeps a copy of each walk it prepared, so
/// that a later plan can replace it when the controller reports it walked
/// ([`PlanReference::Walking`]).
#[derive(Debug)]
pub struct PlanBuilder {
    vrp_height: f64,
    foot: FootGeometry,
    plan_limits: PlanLimits,
    stance_position_tolerance: f64,
    stance_yaw_tolerance: f64,
    swing: SwingParams,
    spare: Vec<Walk>,
    /// Copies of the walks prepared by [`PlanBuilder::prepare`], oldest first.
    shadows: Vec<Walk>,
    next_ticket: u64,
}

/// Spare walks a [`PlanBuilder`] keeps.
const SPARE_WALKS: usize = 4;

/// Copies of prepared walks a [`PlanBuilder`] keeps.
const SHADOWS: usize = 8;

impl PlanBuilder {
    /// A builder for the controller configuration `config` (validated by
    /// [`Controller::new`]).
    pub fn new(config: &ControllerConfig) -> Result<PlanBuilder, ConfigError> {
        let mut builder = PlanBuilder {
            vrp_height: config.vrp_height,
            foot: config.foot,
            plan_limits: config.plan_limits,
            stance_position_tolerance: config.stance_position_tolerance,
            stance_yaw_tolerance: config.stance_yaw_tolerance,
            swing: config.swing,
            spare: Vec::with_capacity(SPARE_WALKS),
            shadows: Vec::with_capacity(SHADOWS + 1),
            next_ticket: 1,
        };
        let warm = builder.new_walk()?;
        builder.spare.push(warm);
        Ok(builder)
    }

    /// A walk (standing on the initial stance, ticket 0, plan id 0) whose buffers hold the
    /// largest accepted plan (up to [`RESERVED_FOOTSTEPS`]).
    pub(super) fn new_walk(&self) -> Result<Walk, PlanError> {
        let standing = standing_sample(
            &FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            &FootPose {
                position: Vec3::new(0.0, -0.1, 0.0),
                yaw: 0.0,
            },
            self.vrp_height,
        );
        let mut plan = stance_plan(&standing, self.vrp_height);
        let room = self.plan_limits.max_footsteps.min(RESERVED_FOOTSTEPS);
        plan.footsteps.reserve(room);
        let mut trajectory = Trajectory::new(&plan)?;
        trajectory.reserve(room);
        let mut swings = SwingPlan::default();
        swings.reserve(room);
        Ok(Walk {
            ticket: 0,
            plan_id: 0,
            start: StartState::at_rest(standing.com_position),
            plan,
            trajectory,
            origin: 0.0,
            base: 0,
            blend: Blend::com_only(0.0, Vec3::zeros()),
            edges: EdgeContacts::default(),
            swings,
        })
    }

    /// Validates `plan` (sent with `plan_id`) for `reference` and plans its walk: from rest
    /// at the stance while standing; while walking, joined onto the walk (which this builder
    /// prepared) at controller time `switch` \[s\] (docs/theory.md §2.5). Errors say which
    /// rule the plan breaks; nothing changes.
    pub fn prepare(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        reference: &PlanReference,
        switch: f64,
    ) -> Result<PreparedPlan, PlanRefusal> {
        let walk = match *reference {
            PlanReference::Standing { .. } => None,
            PlanReference::Walking {
                ticket,
                origin,
                blend,
                ..
            } => {
                let Some(k) = self.shadows.iter().position(|w| w.ticket == ticket) else {
                    return Err(PlanRefusal::StanceChanged);
                };
                // Older walks can no longer be referenced.
                self.shadows.drain(..k);
                if let Some(w) = self.shadows.first_mut() {
                    w.origin = origin;
                    w.blend = blend;
                }
                self.shadows.first().cloned()
            }
        };
        let prepared = self.prepare_from(plan, plan_id, reference, walk.as_ref(), switch)?;
        if self.shadows.len() >= SHADOWS {
            self.shadows.remove(1.min(self.shadows.len() - 1));
        }
        self.shadows.push(prepared.walk.clone());
        Ok(prepared)
    }

    /// [`PlanBuilder::prepare`] with the walked walk `walk` given (required while walking).
    pub fn prepare_from(
        &mut self,
        plan: &Plan,
        plan_id: u32,
        reference: &PlanReference,
        walk: Option<&Walk>,
        switch: f64,
    ) -> Result<PreparedPlan, PlanRefusal> {
        if let (Some(walk), StanceForm::Included) = (walk, plan.stance) {
            return Err(PlanRefusal::StanceWhileWalking {
                active: walk.plan_id,
            });
        }
        plan.validate(&self.plan_limits)?;
        if plan.start == StartMode::Seed {
            return Err(PlanRefusal::SeedStart);
        }
        let height_tolerance = VRP_HEIGHT_TOLERANCE * self.vrp_height.max(1.0);
        if (plan.vrp_height - self.vrp_height).abs() > height_tolerance {
            return Err(PlanRefusal::VrpHeightMismatch {
                plan: plan.vrp_height,
                controller: self.vrp_height,
            });
        }
        let mut spare = match self.spare.pop() {
            Some(w) => w,
            None => self.new_walk()?,
        };
        let result = match (reference, walk) {
            (PlanReference::Standing { rest }, _) => self.plan_standing(plan, rest, &mut spare),
            (PlanReference::Walking { ticket, .. }, Some(walk)) => self
                .plan_replacement(plan, walk, switch, &mut spare)
                .map(|()| Prepared::Walking {
                    ticket: *ticket,
                    switch,
                }),
            (PlanReference::Walking { .. }, None) => Err(PlanRefusal::StanceChanged),
        };
        match result {
            Ok(base) => {
                spare.ticket = self.next_ticket;
                self.next_ticket += 1;
                spare.plan_id = plan_id;
                Ok(PreparedPlan { base, walk: spare })
            }
            Err(e) => {
                self.spare.push(spare);
                Err(e)
            }
        }
    }

    /// A plan started from rest at `rest`: its stance checked (or prepended), its trajectory
    /// planned into `into`.
    fn plan_standing(
        &self,
        plan: &Plan,
        rest: &TrajectorySample,
        into: &mut Walk,
    ) -> Result<Prepared, PlanRefusal> {
        match plan.stance {
            StanceForm::Included => {
                self.check_stance(plan, rest)?;
                into.plan.clone_from(plan);
                into.plan.initial_com = rest.com_position;
            }
            StanceForm::Current if plan.footsteps.is_empty() => {
                return Err(PlanRefusal::NothingToStop)
            }
            StanceForm::Current => {
                with_stance(plan, rest, &mut into.plan);
                into.plan.validate(&self.plan_limits)?;
            }
        }
        into.edges = self.edge_contacts(&into.plan)?;
        into.start = StartState::from_sample(rest);
        // Validated above (by `prepare_from`, or after the stance was prepended).
        into.trajectory
            .rebuild_checked(&into.plan, Some(&into.start))?;
        into.swings
            .rebuild(&into.trajectory, &self.swing, &self.foot)?;
        into.origin = 0.0;
        into.base = 0;
        into.blend = Blend::com_only(0.0, Vec3::zeros());
        Ok(Prepared::Standing { rest: *rest })
    }

    /// A replacement of `walk` at controller time `switch` \[s\], planned into `into`.
    fn plan_replacement(
        &self,
        plan: &Plan,
        walk: &Walk,
        switch: f64,
        into: &mut Walk,
    ) -> Result<(), PlanRefusal> {
        let walked = &walk.plan;
        if !plan.footsteps.is_empty() {
            if plan.support != walked.support {
                return Err(PlanRefusal::ReplanParameter {
                    field: "support",
                    walked: f64::from(walked.support as u8),
                    plan: f64::from(plan.support as u8),
                });
            }
            let windows = walked.support != SupportMode::Single;
            let heel_to_toe = walked.support == SupportMode::HeelToToe;
            for (field, used, w, p) in [
                (
                    "double_support_duration",
                    windows,
                    walked.double_support_duration,
                    plan.double_support_duration,
                ),
                (
                    "double_support_ratio",
                    windows,
                    walked.double_support_ratio,
                    plan.double_support_ratio,
                ),
                (
                    "heel_to_toe_ratio",
                    heel_to_toe,
                    walked.heel_to_toe_ratio,
                    plan.heel_to_toe_ratio,
                ),
                (
                    "heel_offset",
                    heel_to_toe,
                    walked.heel_offset,
                    plan.heel_offset,
                ),
                (
                    "toe_offset",
                    heel_to_toe,
                    walked.toe_offset,
                    plan.toe_offset,
                ),
            ] {
                if used && (w - p).abs() > REPLAN_PARAMETER_TOLERANCE * w.abs().max(1.0) {
                    return Err(PlanRefusal::ReplanParameter {
                        field,
                        walked: w,
                        plan: p,
                    });
                }
            }
        }
        join(
            walk,
            plan,
            switch,
            into,
            &JoinContext {
                limits: &self.plan_limits,
                foot: &self.foot,
                swing: &self.swing,
            },
        )
    }

    /// Takes back a prepared plan's walk (an accepted plan returns a spare) to rebuild into
    /// later.
    pub fn recycle(&mut self, plan: PreparedPlan) {
        if self.spare.len() < SPARE_WALKS {
            self.spare.push(plan.walk);
        }
    }

    /// How far \[m\] and \[rad\] a plan's stance footholds may be from where the feet stand,
    /// from the next plan on. Both must be finite and ≥ 0; on error nothing changes.
    pub fn set_stance_tolerances(&mut self, position: f64, yaw: f64) -> Result<(), ConfigError> {
        non_negative("stance_position_tolerance", position)?;
        non_negative("stance_yaw_tolerance", yaw)?;
        self.stance_position_tolerance = position;
        self.stance_yaw_tolerance = yaw;
        Ok(())
    }

    /// The stance tolerances in force (position \[m\], yaw \[rad\]).
    pub fn stance_tolerances(&self) -> (f64, f64) {
        (self.stance_position_tolerance, self.stance_yaw_tolerance)
    }

    /// For a `heel_to_toe` plan: refuses heel / toe offsets beyond L/2 (VRP off the sole) and
    /// says whether the heel and the toe point are inside the sole (then modelled `Flat`).
    fn edge_contacts(&self, plan: &Plan) -> Result<EdgeContacts, PlanRefusal> {
        let mut edges = EdgeContacts::default();
        if plan.support != SupportMode::HeelToToe {
            return Ok(edges);
        }
        let half_length = 0.5 * self.foot.length;
        for (flag, field, value) in [
            (&mut edges.flat_heel, "heel_offset", plan.heel_offset),
            (&mut edges.flat_toe, "toe_offset", plan.toe_offset),
        ] {
            if value > half_length + OFFSET_ROUNDING {
                return Err(PlanRefusal::FootOffsetOffSole {
                    field,
                    value,
                    half_length,
                });
            }
            *flag = value < half_length - EDGE_CONTACT_TOLERANCE;
        }
        Ok(edges)
    }

    fn check_stance(&self, plan: &Plan, standing: &TrajectorySample) -> Result<(), PlanRefusal> {
        let [first, second, ..] = plan.footsteps.as_slice() else {
            return Err(PlanRefusal::StanceSides);
        };
        if first.side == second.side {
            return Err(PlanRefusal::StanceSides);
        }
        for (index, step) in [(0, first), (1, second)] {
            let stands = standing.foot(step.side);
            let distance = (step.position - stands.position).norm();
            let yaw_error = heading_difference(stands.yaw, step.yaw).abs();
            if distance > self.stance_position_tolerance || yaw_error > self.stance_yaw_tolerance {
                return Err(PlanRefusal::StanceMismatch {
                    index,
                    side: step.side.as_str(),
                    distance,
                    yaw_error,
                });
            }
        }
        Ok(())
    }
}

/// Standing at rest over the midpoint of two soles: ξ = x = midpoint + (0, 0, Δz_vrp), both
/// feet flat.
pub(super) fn standing_sample(
    left: &FootPose,
    right: &FootPose,
    vrp_height: f64,
) -> TrajectorySample {
    let mid = 0.5 * (left.position + right.position);
    let dcm = mid + Vec3::new(0.0, 0.0, vrp_height);
    TrajectorySample {
        time: 0.0,
        com_position: dcm,
        com_velocity: Vec3::zeros(),
        dcm,
        dcm_velocity: Vec3::zeros(),
        vrp: dcm,
        phase: SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Flat,
            transfer: None,
        },
        footstep_index: 0,
        left_foot: *left,
        right_foot: *right,
    }
}

/// A plan that only stands on the two feet of `standing` (two stance footholds, 1 s each);
/// the controller's trajectory object is first built from it so that later plans rebuild
/// into its buffers.
fn stance_plan(standing: &TrajectorySample, vrp_height: f64) -> Plan {
    let foot = |side: Side, pose: &FootPose| Footstep {
        side,
        position: pose.position,
        yaw: pose.yaw,
        duration: 1.0,
        swing_height: None,
    };
    Plan {
        support: SupportMode::Double,
        vrp_height,
        heel_offset: 0.0,
        toe_offset: 0.0,
        initial_com: standing.com_position,
        footsteps: vec![
            foot(Side::Left, &standing.left_foot),
            foot(Side::Right, &standing.right_foot),
        ],
        ..Plan::default()
    }
}

/// What [`join`] needs besides the two plans.
pub(crate) struct JoinContext<'a> {
    pub limits: &'a PlanLimits,
    pub foot: &'a FootGeometry,
    pub swing: &'a SwingParams,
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
) -> Result<(), PlanRefusal> {
    let t_old = switch - old.origin;
    if !(t_old >= 0.0 && t_old < old.trajectory.duration()) {
        return Err(PlanRefusal::WalkEnding);
    }
    let Some(segment) = old.trajectory.segment_at(t_old) else {
        return Err(PlanRefusal::WalkEnding);
    };
    // The footholds already begun: through `kept`; the trajectory may start `anchor`
    // footholds later (the footholds before it no longer shape anything ahead).
    let (kept, anchor) = match segment.phase {
        SegmentPhase::SingleSupport { support } => (support + 1, support.saturating_sub(1)),
        SegmentPhase::DoubleSupport { leading, .. } => (leading, leading.saturating_sub(2)),
        SegmentPhase::InitialTransfer { to, .. } => (to, 0),
        SegmentPhase::Standing { .. } => return Err(PlanRefusal::WalkEnding),
    };
    let last = old.plan.footsteps.len() - 1;
    if kept > last {
        return Err(PlanRefusal::WalkEnding);
    }
    let walked = old.sample(switch);
    let stop = steps.footsteps.is_empty();
    let mut kept = kept;
    loop {
        match join_keeping(old, steps, switch, &walked, kept, anchor, into, ctx) {
            Ok(()) => return Ok(()),
            // A stop ends the walk at the next stance it can: keep one more walked foothold.
            Err(PlanRefusal::JoinInfeasible { .. } | PlanRefusal::JoinPhase)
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
) -> Result<(), PlanRefusal> {
    let footsteps = old.plan.footsteps.get(anchor..=kept).unwrap_or(&[]);
    let lift = Vec3::new(0.0, 0.0, old.plan.vrp_height);
    let (start, origin) = if anchor == 0 {
        (old.start, old.origin)
    } else {
        // The trajectory starts with a transfer onto `anchor + 1` ending where that foothold's
        // walked phase begins; it lies before `switch` and is never sampled.
        let (Some(a), Some(b)) = (footsteps.first(), footsteps.get(1)) else {
            return Err(PlanRefusal::WalkEnding);
        };
        let Some(t_support) = old
            .trajectory
            .phases()
            .iter()
            .find(|p| p.footstep == anchor + 1)
            .map(|p| p.t0)
        else {
            return Err(PlanRefusal::WalkEnding);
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
        .map_err(|e| PlanRefusal::Plan(e.renumbered(own)))?;
    into.trajectory.rebuild_checked(plan, Some(&start))?;
    into.swings
        .rebuild(&into.trajectory, ctx.swing, ctx.foot)
        .map_err(|e| PlanRefusal::Plan(e.renumbered(own)))?;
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
                // The swing in progress goes on exactly as walked (docs/theory.md §2.6).
                into.swings
                    .keep_in_progress(&old.swings, old.origin - origin, t_new);
                return Ok(());
            }
            Err(excess) => best = best.max(-excess),
        }
    }
    Err(PlanRefusal::JoinInfeasible {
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
) -> Result<(), PlanRefusal> {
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
    let pose_equal = |a: &FootPose, b: &FootPose| {
        (a.position - b.position).norm() <= SAME_PHASE && (a.yaw - b.yaw).abs() <= SAME_PHASE
    };
    if phase_equal(&walked.phase, &eq.phase)
        && pose_equal(&walked.left_foot, &eq.left_foot)
        && pose_equal(&walked.right_foot, &eq.right_foot)
        && walked.footstep_index == eq.footstep_index + base
    {
        Ok(())
    } else {
        Err(PlanRefusal::JoinPhase)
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
    let length = blend.join_time() - blend.start_time();
    // At least MIN_CHECKS points: a blend shorter than a tick still has its VRP excursion
    // (|Δr| grows as 1/T) inside.
    let steps = ((length / CHECK_STEP).ceil() as usize).max(MIN_CHECKS);
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = blend.start_time() + length * (k as f64 / steps as f64);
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
    if worst <= SUPPORT_MARGIN_TOLERANCE {
        Ok(())
    } else {
        Err(worst)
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
            swing_height: None,
        };
        into.footsteps.push(stance(first.side));
        into.footsteps.push(stance(first.side.opposite()));
    }
    into.footsteps.extend_from_slice(&steps.footsteps);
    into.initial_com = rest.com_position;
}

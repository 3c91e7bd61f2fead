//! Building a [`Trajectory`] from a plan, in three stages (docs/theory.md §2.2): the skeleton
//! of constant-VRP phases, their DCM corner points by the backwards recursion (2.11), and the
//! DCM segments with the closed-form CoM, the foot poses and the contact states.

use super::{hermite, Hermite, Segment, SegmentKind, SegmentPhase, StartState, VrpPhase, VrpPoint};
use crate::contact::ratio_share;
use crate::plan::{
    check_finite_vec, component_names, EndingMode, Footstep, Plan, PlanError, StartMode,
    SupportMode,
};
use crate::types::{FootContact, FootPose, LoadTransfer, Side, SupportPhase, Vec3};

/// Scalars of a successful build.
pub(super) struct Built {
    /// ω \[1/s\].
    pub(super) omega: f64,
    /// Time \[s\] from the plan start to the end of its rest phase.
    pub(super) duration: f64,
    /// The end point E \[m\] (VRP height included).
    pub(super) end_point: Vec3,
}

/// Largest accepted deviation [m/s] of the start state's CoM velocity from ω(ξ − x) (2.9).
const START_VELOCITY_TOLERANCE: f64 = 1e-6;

/// Checks a start state: finite, and consistent with (2.9).
fn check_start_state(start: &StartState, omega: f64) -> Result<(), PlanError> {
    let fields = [
        ("com_position", &start.com_position),
        ("com_velocity", &start.com_velocity),
        ("dcm", &start.dcm),
        ("dcm_velocity", &start.dcm_velocity),
    ];
    for (field, v) in fields {
        check_finite_vec(None, field, v).map_err(|e| match e {
            PlanError::Invalid { value: v, .. } => PlanError::InvalidStartState {
                field: v.field,
                value: v.value,
                reason: "not a finite number",
            },
            other => other,
        })?;
    }
    let expected = (start.dcm - start.com_position) * omega; // (2.9)
    let names = component_names("com_velocity");
    for ((name, v), e) in names
        .iter()
        .zip(start.com_velocity.iter())
        .zip(expected.iter())
    {
        if (v - e).abs() > START_VELOCITY_TOLERANCE * (1.0 + e.abs()) {
            return Err(PlanError::InvalidStartState {
                field: name,
                value: *v,
                reason: "differs from omega * (dcm - com_position), (2.9)",
            });
        }
    }
    Ok(())
}

/// Builds the plan (checked by [`Plan::check_structure`]) into the given buffers, in three
/// stages: the skeleton of constant-VRP phases ([`skeleton`]), their DCM corner points
/// ([`corner_points`], (2.11)), and the DCM segments with the CoM, the foot poses and the
/// contact states ([`segments_of`]).
pub(super) fn build(
    plan: &Plan,
    start: Option<&StartState>,
    footsteps: &mut Vec<Footstep>,
    phases: &mut Vec<VrpPhase>,
    segments: &mut Vec<Segment>,
) -> Result<Built, PlanError> {
    let omega = plan.omega();
    let start_state = match (plan.start, start) {
        (StartMode::Seed, Some(_)) => return Err(PlanError::StartStateWithSeedStart),
        (StartMode::Seed, None) => None,
        (StartMode::Rest, Some(s)) => {
            check_start_state(s, omega)?;
            Some(*s)
        }
        (StartMode::Rest, None) => Some(StartState::at_rest(plan.initial_com)),
    };
    footsteps.clear();
    footsteps.extend_from_slice(&plan.footsteps);
    let stance = Stance::of(plan)?;
    let duration = skeleton(plan, &stance, phases);
    corner_points(phases, stance.end_point, omega);
    segments_of(plan, &stance, start_state, phases, segments, omega);
    Ok(Built {
        omega,
        duration,
        end_point: stance.end_point,
    })
}

/// The footholds and points every stage needs.
struct Stance<'a> {
    first: &'a Footstep,
    second: &'a Footstep,
    last: &'a Footstep,
    /// The end point E \[m\] (VRP height included).
    end_point: Vec3,
    /// (0, 0, Δz_vrp) \[m\] (2.6).
    lift: Vec3,
}

impl Stance<'_> {
    fn of(plan: &Plan) -> Result<Stance<'_>, PlanError> {
        // Two footsteps at least; with two, the first is also the one before the last.
        let ([first, second, ..], [.., before_last, last]) =
            (plan.footsteps.as_slice(), plan.footsteps.as_slice())
        else {
            return Err(PlanError::TooFewFootsteps {
                found: plan.footsteps.len(),
                required: 2,
            });
        };
        let lift = Vec3::new(0.0, 0.0, plan.vrp_height); // (2.6)
        let end_point = match plan.ending {
            EndingMode::LastFoot => last.position + lift,
            EndingMode::BetweenFeet => {
                ((before_last.position + lift) + (last.position + lift)) * 0.5
            }
        };
        Ok(Stance {
            first,
            second,
            last,
            end_point,
            lift,
        })
    }
}

/// Stage 1: the constant-VRP phases, one per walking support (two in `heel_to_toe`), then the
/// rest phase at E (docs/theory.md §2.2.1); returns the plan's duration \[s\].
fn skeleton(plan: &Plan, stance: &Stance<'_>, phases: &mut Vec<VrpPhase>) -> f64 {
    let (f_first, f_last, end_point, lift) =
        (stance.first, stance.last, stance.end_point, stance.lift);
    let last = plan.footsteps.len() - 1;
    let first = plan.first_support();
    let centre = |f: &Footstep| f.position + lift;
    let windows = plan.support != SupportMode::Single;
    let heel_to_toe = plan.support == SupportMode::HeelToToe;
    let ratio_ht = plan.heel_to_toe_ratio;
    phases.clear();
    let mut t = match plan.start {
        StartMode::Rest => f_first.duration,
        StartMode::Seed => 0.0,
    };
    let mut push = |t: &mut f64,
                    vrp: Vec3,
                    length: f64,
                    footstep: usize,
                    point: VrpPoint,
                    window_at_start: bool,
                    label: SegmentPhase| {
        phases.push(VrpPhase {
            t0: *t,
            t1: *t + length,
            vrp,
            dcm_start: vrp,
            dcm_end: vrp,
            footstep,
            point,
            window_at_start,
            decay: 1.0,
            label,
        });
        *t += length;
    };
    for (k, f) in plan.footsteps.iter().enumerate().take(last).skip(first) {
        let label = SegmentPhase::SingleSupport { support: k };
        if heel_to_toe {
            let forward = f.pose().forward();
            let heel = centre(f) - forward * plan.heel_offset;
            let toe = centre(f) + forward * plan.toe_offset;
            push(
                &mut t,
                heel,
                ratio_ht * f.duration,
                k,
                VrpPoint::Heel,
                k > first,
                label,
            );
            push(
                &mut t,
                toe,
                (1.0 - ratio_ht) * f.duration,
                k,
                VrpPoint::Toe,
                false,
                label,
            );
        } else {
            push(
                &mut t,
                centre(f),
                f.duration,
                k,
                VrpPoint::Centre,
                windows && k > first,
                label,
            );
        }
    }
    let standing = SegmentPhase::Standing { footstep: last };
    if heel_to_toe && last > first {
        let heel = centre(f_last) - f_last.pose().forward() * plan.heel_offset;
        push(
            &mut t,
            heel,
            ratio_ht * f_last.duration,
            last,
            VrpPoint::Heel,
            true,
            standing,
        );
        let rest_length = (1.0 - ratio_ht) * f_last.duration;
        // A window around the final corner (heel → E) too, so that the VRP moves continuously
        // onto E (docs/theory.md §2.2.3, §5.1 D4).
        push(
            &mut t,
            end_point,
            rest_length,
            last,
            VrpPoint::Rest,
            true,
            standing,
        );
    } else {
        let window = windows && last > first;
        push(
            &mut t,
            end_point,
            f_last.duration,
            last,
            VrpPoint::Rest,
            window,
            standing,
        );
    }
    t
}

/// Stage 2: the DCM corner points by the backwards recursion (2.11); the rest phase keeps
/// ξ ≡ E.
fn corner_points(phases: &mut [VrpPhase], end_point: Vec3, omega: f64) {
    let mut next_start = end_point;
    for phase in phases.iter_mut().rev() {
        phase.dcm_end = next_start;
        if phase.point != VrpPoint::Rest {
            // (2.11)
            phase.decay = (-omega * (phase.t1 - phase.t0)).exp();
            phase.dcm_start = phase.vrp + (phase.dcm_end - phase.vrp) * phase.decay;
        }
        next_start = phase.dcm_start;
    }
}

/// Stage 3: the DCM segments ((2.12a) exponentials, (2.14)–(2.15) windows, the initial transfer
/// of a rest start, the final rest) with the closed-form CoM, foot poses and contact states.
fn segments_of(
    plan: &Plan,
    stance: &Stance<'_>,
    start_state: Option<StartState>,
    phases: &[VrpPhase],
    segments: &mut Vec<Segment>,
    omega: f64,
) {
    segments.clear();
    let mut poses = initial_poses(stance.first, stance.second);
    let com = match start_state {
        Some(s) => s.com_position,
        None => plan.initial_com,
    };
    let mut out = SegmentSink {
        segments,
        com,
        omega,
    };
    let ctx = Labeler {
        footsteps: &plan.footsteps,
        heel_to_toe: plan.support == SupportMode::HeelToToe,
    };
    if let (Some(s), Some(p1)) = (start_state, phases.first()) {
        initial_transfer(&ctx, stance, &s, p1, &poses, &mut out);
    }
    let windows = Windows::of(plan, omega);
    for (k, phase) in phases.iter().enumerate() {
        let next = phases.get(k + 1);
        let start_cut = if phase.window_at_start {
            windows.after
        } else {
            0.0
        };
        let end_cut = match next {
            Some(n) if n.window_at_start => windows.before,
            _ => 0.0,
        };
        ctx.touch_down(&phase.label, &mut poses);
        let t0 = phase.t0 + start_cut;
        let t1 = phase.t1 - end_cut;
        let r = phase.vrp;
        if next.is_none() {
            let segment = ctx.segment(
                SegmentKind::Constant,
                phase.label,
                t0,
                phase.t1,
                (r, Vec3::zeros(), r),
                (r, Vec3::zeros(), r),
                [Vec3::zeros(); 4],
                &poses,
            );
            let decay = (-omega * segment.length()).exp();
            out.emit(segment, decay);
            continue;
        }
        // (2.12a) anchored at the phase end: ξ(t) = r + e^{ω(t − t_eos)} (ξ_eos − r), at
        // t0 = t_ini + start_cut and t1 = t_eos − end_cut, from the phase's decay (2.11) and
        // the windows' exponentials.
        let growth_start = if start_cut > 0.0 {
            phase.decay * windows.growth_after
        } else {
            phase.decay
        };
        let growth_end = if end_cut > 0.0 {
            windows.decay_before
        } else {
            1.0
        };
        let d0 = r + (phase.dcm_end - r) * growth_start;
        let d1 = r + (phase.dcm_end - r) * growth_end;
        out.emit(
            ctx.segment(
                SegmentKind::Exponential,
                phase.label,
                t0,
                t1,
                (d0, (d0 - r) * omega, r),
                (d1, (d1 - r) * omega, r),
                [Vec3::zeros(); 4],
                &poses,
            ),
            growth_start / growth_end,
        );
        if let Some(n) = next.filter(|n| n.window_at_start) {
            window_segment(
                &ctx,
                plan,
                stance.lift,
                phase,
                n,
                &windows,
                &mut poses,
                &mut out,
            );
        }
    }
}

/// Where [`segments_of`] appends its segments, with the CoM carried from one to the next by
/// the closed form (2.9).
struct SegmentSink<'a> {
    segments: &'a mut Vec<Segment>,
    /// The CoM \[m\] at the end of the last segment appended (the next one's start).
    com: Vec3,
    /// ω \[1/s\].
    omega: f64,
}

impl SegmentSink<'_> {
    /// Appends `segment` starting from the CoM reached so far and moves the CoM to its end;
    /// `decay` is e^{−ωT} over the segment, from the exponentials the caller has. Inlined, as
    /// [`Labeler::segment`] is: the segment is built in place, not copied.
    #[inline(always)]
    fn emit(&mut self, segment: Segment, decay: f64) {
        let mut segment = segment;
        segment.com_start = self.com;
        self.com = segment.end(self.omega, self.com, decay).com;
        self.segments.push(segment);
    }
}

/// The DS windows' lengths, exponentials and cubic basis, the same for every window of a plan
/// (2.14), (2.15): computed once per build.
struct Windows {
    /// Δt_DS,ini \[s\], the part of a window before its corner.
    before: f64,
    /// Δt_DS,end \[s\], the part of a window after its corner.
    after: f64,
    /// e^{−ω Δt_DS,ini}.
    decay_before: f64,
    /// e^{ω Δt_DS,end}.
    growth_after: f64,
    /// e^{−ω Δt_DS} over a whole window.
    window_decay: f64,
    /// The cubic basis of (2.15) over Δt_DS.
    hermite: Hermite,
}

impl Windows {
    fn of(plan: &Plan, omega: f64) -> Windows {
        let before = plan.ds_before_corner();
        let after = plan.ds_after_corner();
        Windows {
            before,
            after,
            decay_before: (-omega * before).exp(),
            growth_after: (omega * after).exp(),
            window_decay: (-omega * (before + after)).exp(),
            hermite: Hermite::new(before + after),
        }
    }
}

/// The initial transfer of a rest start: (2.15) from the start state `s` to (ξ_ini,1,
/// ξ̇_ini,1) of the first phase `p1`, over `footsteps[0].duration`.
#[inline(always)]
fn initial_transfer(
    ctx: &Labeler<'_>,
    stance: &Stance<'_>,
    s: &StartState,
    p1: &VrpPhase,
    poses: &[FootPose; 2],
    out: &mut SegmentSink<'_>,
) {
    let omega = out.omega;
    let (f_first, f_second) = (stance.first, stance.second);
    let target_velocity = (p1.dcm_start - p1.vrp) * omega; // (2.12b) at t = 0
    let length = f_first.duration;
    let cubic = hermite(s.dcm, s.dcm_velocity, p1.dcm_start, target_velocity, length);
    let label = SegmentPhase::InitialTransfer { from: 0, to: 1 };
    // (2.13)
    let start_vrp = s.dcm - s.dcm_velocity / omega;
    // From what standing gives for the start state (the robot stands on both feet before
    // the plan) to what the first support takes.
    let start_share = ratio_share(
        &(start_vrp - stance.lift),
        &f_first.position,
        &f_second.position,
    );
    let segment = ctx.segment(
        SegmentKind::Cubic,
        label,
        0.0,
        length,
        (s.dcm, s.dcm_velocity, start_vrp),
        (p1.dcm_start, target_velocity, p1.vrp),
        cubic,
        poses,
    );
    out.emit(
        with_shares(
            segment,
            start_share,
            end_share(p1, f_first, f_second, stance.lift),
        ),
        (-omega * length).exp(),
    );
}

/// The DS window around the corner ξ_ini of phase `n`, which follows `phase` (2.14), cubic
/// (2.15); `lift` = (0, 0, Δz_vrp) \[m\].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn window_segment(
    ctx: &Labeler<'_>,
    plan: &Plan,
    lift: Vec3,
    phase: &VrpPhase,
    n: &VrpPhase,
    windows: &Windows,
    poses: &mut [FootPose; 2],
    out: &mut SegmentSink<'_>,
) {
    let omega = out.omega;
    let r = phase.vrp;
    let corner = n.dcm_start;
    let ini = r + (corner - r) * windows.decay_before; // (2.14a)
    let ini_velocity = (corner - r) * (omega * windows.decay_before); // (2.14c)
    let eo = n.vrp + (corner - n.vrp) * windows.growth_after; // (2.14b)
    let eo_velocity = (corner - n.vrp) * (omega * windows.growth_after); // (2.14d)

    // Between two footholds: a load transfer. Heel-to-toe's final corner (the last
    // foothold's heel point → E, both feet down at their final places): standing, the
    // eCMP ratio split following the continuous VRP.
    let label = if n.footstep == phase.footstep {
        SegmentPhase::Standing {
            footstep: n.footstep,
        }
    } else {
        SegmentPhase::DoubleSupport {
            trailing: phase.footstep,
            leading: n.footstep,
        }
    };
    ctx.touch_down(&label, poses);
    let segment = ctx.segment(
        SegmentKind::Cubic,
        label,
        n.t0 - windows.before,
        n.t0 + windows.after,
        (ini, ini_velocity, r),
        (eo, eo_velocity, n.vrp),
        windows
            .hermite
            .coefficients(ini, ini_velocity, eo, eo_velocity),
        poses,
    );
    let segment = match (
        plan.footsteps.get(phase.footstep),
        plan.footsteps.get(n.footstep),
    ) {
        (Some(trailing), Some(leading)) => {
            with_shares(segment, 0.0, end_share(n, trailing, leading, lift))
        }
        _ => segment,
    };
    out.emit(segment, windows.window_decay);
}

/// The leading foot's share of the load where a transfer into `next` ends: all of it when
/// `next` is a single support; when `next` stands on both feet, what the distributor's
/// standing ratio split gives for its planned eCMP (VRP − Δz_vrp, (2.6); `lift` =
/// (0, 0, Δz_vrp) \[m\]), so the load-share target is continuous there.
#[inline]
fn end_share(next: &VrpPhase, trailing: &Footstep, leading: &Footstep, lift: Vec3) -> f64 {
    match next.label {
        SegmentPhase::Standing { .. } => {
            ratio_share(&(next.vrp - lift), &trailing.position, &leading.position)
        }
        _ => 1.0,
    }
}

/// `segment` with its load transfer (if any) running from the leading foot's share `start` to
/// `end` (see [`LoadTransfer`]).
fn with_shares(segment: Segment, start: f64, end: f64) -> Segment {
    let mut segment = segment;
    if let Some(t) = segment.contacts.transfer.as_mut() {
        t.start_share = start;
        t.end_share = end;
    }
    segment
}

/// Foot poses before the first touchdown: `footsteps[0]` and `footsteps[1]` (with `start: seed`
/// `footsteps[1]` is the swing foot's target, the only pose the plan gives for it).
fn initial_poses(a: &Footstep, b: &Footstep) -> [FootPose; 2] {
    let mut poses = [a.pose(), a.pose()];
    poses[side_slot(a.side)] = a.pose();
    poses[side_slot(b.side)] = b.pose();
    poses
}

fn side_slot(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// Turns phase labels into contact states and tracks where the feet stand.
struct Labeler<'a> {
    footsteps: &'a [Footstep],
    heel_to_toe: bool,
}

impl Labeler<'_> {
    fn side(&self, index: usize) -> Side {
        self.footsteps.get(index).map_or(Side::Left, |f| f.side)
    }

    /// Updates the poses when a foot touches down at the start of a labelled part.
    fn touch_down(&self, label: &SegmentPhase, poses: &mut [FootPose; 2]) {
        let landing = match *label {
            SegmentPhase::SingleSupport { support } => Some(support),
            SegmentPhase::DoubleSupport { leading, .. } => Some(leading),
            SegmentPhase::Standing { footstep } => Some(footstep),
            SegmentPhase::InitialTransfer { .. } => None,
        };
        if let Some(f) = landing.and_then(|i| self.footsteps.get(i)) {
            poses[side_slot(f.side)] = f.pose();
        }
    }

    fn contacts(&self, label: &SegmentPhase) -> (SupportPhase, usize) {
        let both = |left, right, transfer| SupportPhase {
            left,
            right,
            transfer,
        };
        let flat = FootContact::Flat;
        match *label {
            SegmentPhase::Standing { footstep } => (both(flat, flat, None), footstep),
            SegmentPhase::InitialTransfer { from, to } => {
                let transfer = LoadTransfer {
                    from: self.side(from),
                    progress: 0.0,
                    start_share: 0.0,
                    end_share: 1.0,
                };
                (both(flat, flat, Some(transfer)), to)
            }
            SegmentPhase::SingleSupport { support } => {
                let phase = match self.side(support) {
                    Side::Left => both(flat, FootContact::Swing, None),
                    Side::Right => both(FootContact::Swing, flat, None),
                };
                (phase, support)
            }
            SegmentPhase::DoubleSupport { trailing, leading } => {
                let (trail, lead) = if self.heel_to_toe {
                    (FootContact::Toe, FootContact::Heel)
                } else {
                    (flat, flat)
                };
                let from = self.side(trailing);
                let transfer = Some(LoadTransfer {
                    from,
                    progress: 0.0,
                    start_share: 0.0,
                    end_share: 1.0,
                });
                let phase = match from {
                    Side::Left => both(trail, lead, transfer),
                    Side::Right => both(lead, trail, transfer),
                };
                (phase, leading)
            }
        }
    }

    /// A segment with its boundary values; `start`/`end` are (ξ, ξ̇, VRP).
    /// Always inlined: built in place in its caller, not returned through a copy of its
    /// 400-odd bytes (left to the compiler, a 100-footstep build took 15 % longer).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn segment(
        &self,
        kind: SegmentKind,
        label: SegmentPhase,
        t0: f64,
        t1: f64,
        start: (Vec3, Vec3, Vec3),
        end: (Vec3, Vec3, Vec3),
        cubic: [Vec3; 4],
        poses: &[FootPose; 2],
    ) -> Segment {
        let (contacts, footstep_index) = self.contacts(&label);
        Segment {
            kind,
            phase: label,
            t0,
            t1,
            dcm_start: start.0,
            dcm_end: end.0,
            dcm_velocity_start: start.1,
            dcm_velocity_end: end.1,
            vrp_start: start.2,
            vrp_end: end.2,
            com_start: Vec3::zeros(),
            left_foot: poses[0],
            right_foot: poses[1],
            cubic,
            contacts,
            footstep_index,
        }
    }
}

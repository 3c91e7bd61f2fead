//! The DCM planner: turns a footstep [`Plan`] into a [`Trajectory`], the desired CoM, DCM,
//! VRP and support phase as functions of time, sampled without allocating.
//!
//! The equations are those of docs/theory.md §2.2; the places where the planner departs from
//! the seed are listed in docs/theory.md §5.1 (D1–D8). Section numbers (§) below refer to
//! docs/theory.md.
//!
//! # Use
//!
//! * [`Trajectory::new`] builds a plan from its own start (rest over `initial_com`, or the
//!   seed's ξ_ini,1); [`Trajectory::from_state`] builds a `start: rest` plan whose initial
//!   transfer begins at a given desired [`StartState`] (e.g. where a running trajectory is).
//!   [`Trajectory::rebuild`] does either in place and, after [`Trajectory::reserve`], without
//!   allocating. Building runs [`Plan::check_structure`]; the plausibility limits are
//!   [`Plan::validate`]'s.
//! * [`Trajectory::sample`] gives the [`TrajectorySample`] at a time t \[s\] from the plan start,
//!   in O(log n) without allocating.
//! * [`Trajectory::phases`] and [`Trajectory::segments`] expose the construction (for plots and
//!   tests).
//!
//! Units are SI; every point and velocity is in the world frame (z up). A VRP lies Δz_vrp
//! (`vrp_height`) above the eCMP it belongs to (2.6); foothold z and yaw are used as given
//! (docs/theory.md §2.2.4).
//!
//! # What is built
//!
//! 1. The **skeleton** ([`VrpPhase`]): constant-VRP phases, one per walking support (two, heel
//!    and toe, in `heel_to_toe`), then the rest phase at the end point E (docs/theory.md
//!    §2.2.1).
//! 2. The DCM corner points by the backwards recursion (2.11), from ξ ≡ E in the rest phase.
//! 3. The DCM **segments** ([`Segment`], [`SegmentKind`]): exponentials (2.12a) anchored at
//!    the phase ends, cubic double-support windows (2.14)–(2.15), the initial transfer of a
//!    rest start, and the final rest, which extends to +∞.
//! 4. The desired **CoM** in closed form on each segment, (P3)–(P5) (docs/theory.md §2.2.6);
//!    the VRP of a sample is (2.13).
//!
//! # Modes
//!
//! * `support` ([`SupportMode`]): `single`, point contacts and instantaneous switches
//!   (§2.2.1); `double`, a DS window around every corner from the second support on, the final
//!   one included (§2.2.2, §5.1 D3); `heel_to_toe`, a heel and a toe VRP per foot, a DS window
//!   around every heel corner and the final corner, toe corners instantaneous (§2.2.3, §5.1
//!   D4).
//! * `start` ([`StartMode`]): `rest`, a DS transfer over `footsteps[0].duration` from the start
//!   state onto the first support, the DCM continuous in position and velocity (§2.2.5,
//!   §5.1 D1); `seed`, the DCM starts at ξ_ini,1 (offline reproduction only).
//! * `ending` ([`EndingMode`]): `between_feet`, at rest over the midpoint of the last two
//!   footholds (§5.1 D2); `last_foot`, over the last foothold as in the seed.
//!
//! # Support phase
//!
//! The [`SupportPhase`] of a sample:
//!
//! * single support: the support foot `Flat`, the other `Swing`, `transfer: None`;
//! * a DS window between two footholds: both loaded, `transfer` a [`LoadTransfer`] from the
//!   trailing foot with progress 0 → 1 over the window; in `heel_to_toe` the trailing foot
//!   is `Toe` and the leading one `Heel` (the controller models them `Flat` when the heel / toe
//!   points are inside the sole, docs/theory.md §5.1 D10), otherwise both `Flat`;
//! * the initial transfer of `start: rest`: both `Flat`, the load moving from `footsteps[0]`
//!   onto `footsteps[1]`;
//! * standing (before t = 0 with `start: rest`, the rest phase, and in `heel_to_toe` the last
//!   foothold's heel phase and the final window): both `Flat`, `transfer: None`, the
//!   distributor splitting the load by the eCMP.
//!
//! A transfer's start and end shares are chosen so that the distributor's load-share target
//! is continuous across every phase boundary, up to the minimum normal force at touchdown and
//! lift-off ((P12)–(P14), docs/theory.md §3.3, §5.1 D9).
//!
//! `footstep_index` is the current support (in a transfer: the foothold being loaded; while
//! standing at the end: the last foothold; before the start with `start: rest`: 1). Each foot's
//! pose is its current or last support pose; a foot takes its new pose when it touches down
//! (the start of its DS window, or its corner in `single`). With `start: seed` the foot that is
//! not `footsteps[0]` is reported at `footsteps[1]` from the start.
//!
//! # Outside the plan
//!
//! Before t = 0, and for t = NaN: the start state. After the end, and for t = +∞: the DCM and
//! VRP at rest at E while the CoM keeps converging onto E by (2.9) (docs/theory.md §2.2.5,
//! §5.1 D7).

mod segment;

pub use segment::{Segment, SegmentKind, SegmentPhase};

pub(crate) use segment::{hermite, Hermite};

use super::contact::ratio_share;
use super::plan::{
    check_finite_vec, component_names, EndingMode, Footstep, Plan, PlanError, StartMode,
    SupportMode,
};
use super::types::{
    FootContact, FootPose, LoadTransfer, Side, SupportPhase, TrajectorySample, Vec3,
};

/// The desired state the initial transfer of a `start: rest` plan begins from (see
/// [`Trajectory::from_state`]). World frame, \[m\] and [m/s]. Must satisfy (2.9):
/// `com_velocity` = ω (`dcm` − `com_position`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartState {
    /// CoM position x \[m\].
    pub com_position: Vec3,
    /// CoM velocity ẋ [m/s].
    pub com_velocity: Vec3,
    /// DCM ξ \[m\].
    pub dcm: Vec3,
    /// DCM velocity ξ̇ [m/s].
    pub dcm_velocity: Vec3,
}

impl StartState {
    /// At rest with the CoM (and DCM) at `point` \[m\].
    pub fn at_rest(point: Vec3) -> StartState {
        StartState {
            com_position: point,
            com_velocity: Vec3::zeros(),
            dcm: point,
            dcm_velocity: Vec3::zeros(),
        }
    }

    /// The desired state of a sample (to start a new plan where a running one is).
    pub fn from_sample(sample: &TrajectorySample) -> StartState {
        StartState {
            com_position: sample.com_position,
            com_velocity: sample.com_velocity,
            dcm: sample.dcm,
            dcm_velocity: sample.dcm_velocity,
        }
    }
}

/// Which point of a foothold a skeleton phase's VRP sits above.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VrpPoint {
    /// Sole centre (single, double).
    Centre,
    /// Heel point, `heel_offset` behind the centre along the foot's yaw.
    Heel,
    /// Toe point, `toe_offset` ahead of the centre along the foot's yaw.
    Toe,
    /// The end point E where the robot comes to rest.
    Rest,
}

/// One constant-VRP phase of the single-support skeleton (2.10)–(2.12): the DCM corner
/// points ξ_ini (`dcm_start`) and ξ_eos (`dcm_end`) of the backwards recursion (2.11).
/// Times \[s\] from the plan start, points \[m\] in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VrpPhase {
    /// Start time \[s\] (the corner point's time).
    pub t0: f64,
    /// End time \[s\].
    pub t1: f64,
    /// VRP r_vrp \[m\].
    pub vrp: Vec3,
    /// ξ_ini, the DCM corner point at t0 \[m\] (2.11).
    pub dcm_start: Vec3,
    /// ξ_eos, the DCM at t1 \[m\] (= next phase's ξ_ini).
    pub dcm_end: Vec3,
    /// The foothold the phase belongs to.
    pub footstep: usize,
    /// Which point of that foothold.
    pub point: VrpPoint,
    /// Whether a DS window is placed around this phase's start corner.
    pub window_at_start: bool,
    /// e^{−ω(t1 − t0)}, the decay of (2.11) over the phase (1 for the rest phase).
    pub(crate) decay: f64,
    /// Phase label of the phase's single-support (exponential) part.
    pub(crate) label: SegmentPhase,
}

/// A planned trajectory: built once per plan, sampled at any time without allocation.
#[derive(Clone, Debug)]
pub struct Trajectory {
    omega: f64,
    vrp_height: f64,
    duration: f64,
    support: SupportMode,
    start: StartMode,
    end_point: Vec3,
    footsteps: Vec<Footstep>,
    phases: Vec<VrpPhase>,
    segments: Vec<Segment>,
    spare_footsteps: Vec<Footstep>,
    spare_phases: Vec<VrpPhase>,
    spare_segments: Vec<Segment>,
}

/// Scalars of a successful build.
struct Built {
    omega: f64,
    duration: f64,
    end_point: Vec3,
}

/// Largest accepted deviation [m/s] of the start state's CoM velocity from ω(ξ − x) (2.9).
const START_VELOCITY_TOLERANCE: f64 = 1e-6;

impl Trajectory {
    /// Builds the trajectory of `plan` from its own start (rest over `initial_com`, or the
    /// seed's ξ_ini,1). Runs [`Plan::check_structure`]; apply [`Plan::validate`] for limits.
    pub fn new(plan: &Plan) -> Result<Trajectory, PlanError> {
        let mut t = Trajectory::empty();
        t.rebuild(plan, None)?;
        Ok(t)
    }

    /// Builds a `start: rest` plan whose initial transfer begins from `start` (a possibly
    /// moving desired state) instead of rest over `initial_com`; `sample(0)` reproduces
    /// `start`. Refuses `start: seed` plans ([`PlanError::StartStateWithSeedStart`]) and
    /// start states that are non-finite or violate (2.9).
    pub fn from_state(plan: &Plan, start: &StartState) -> Result<Trajectory, PlanError> {
        let mut t = Trajectory::empty();
        t.rebuild(plan, Some(start))?;
        Ok(t)
    }

    /// Rebuilds in place for `plan` (from `start` if given, see [`Trajectory::from_state`]),
    /// reusing the buffers: no allocation once they are large enough. On error the
    /// trajectory is left exactly as it was.
    pub fn rebuild(&mut self, plan: &Plan, start: Option<&StartState>) -> Result<(), PlanError> {
        plan.check_structure()?;
        self.rebuild_checked(plan, start)
    }

    /// [`Trajectory::rebuild`] of a plan that has passed [`Plan::check_structure`] (the
    /// controller's [`Plan::validate`] runs it), which is not run again.
    pub(crate) fn rebuild_checked(
        &mut self,
        plan: &Plan,
        start: Option<&StartState>,
    ) -> Result<(), PlanError> {
        let built = build(
            plan,
            start,
            &mut self.spare_footsteps,
            &mut self.spare_phases,
            &mut self.spare_segments,
        )?;
        std::mem::swap(&mut self.footsteps, &mut self.spare_footsteps);
        std::mem::swap(&mut self.phases, &mut self.spare_phases);
        std::mem::swap(&mut self.segments, &mut self.spare_segments);
        self.omega = built.omega;
        self.vrp_height = plan.vrp_height;
        self.duration = built.duration;
        self.support = plan.support;
        self.start = plan.start;
        self.end_point = built.end_point;
        Ok(())
    }

    /// Reserves room in both buffer sets for plans of up to `footsteps` footholds, so that
    /// every later [`Trajectory::rebuild`] of such a plan allocates nothing (the controller
    /// calls it once with its plan limit). A foothold gives at most two VRP phases (heel and
    /// toe) and at most four segments (exponentials, a DS window, the initial transfer or the
    /// rest).
    pub fn reserve(&mut self, footsteps: usize) {
        fn room<T>(buffer: &mut Vec<T>, len: usize) {
            buffer.reserve(len.saturating_sub(buffer.len()));
        }
        let (phases, segments) = (2 * footsteps + 2, 4 * footsteps + 4);
        room(&mut self.footsteps, footsteps);
        room(&mut self.spare_footsteps, footsteps);
        room(&mut self.phases, phases);
        room(&mut self.spare_phases, phases);
        room(&mut self.segments, segments);
        room(&mut self.spare_segments, segments);
    }

    fn empty() -> Trajectory {
        Trajectory {
            omega: 1.0,
            vrp_height: super::types::GRAVITY,
            duration: 0.0,
            support: SupportMode::Single,
            start: StartMode::Rest,
            end_point: Vec3::zeros(),
            footsteps: Vec::new(),
            phases: Vec::new(),
            segments: Vec::new(),
            spare_footsteps: Vec::new(),
            spare_phases: Vec::new(),
            spare_segments: Vec::new(),
        }
    }

    /// Total planned time \[s\], from 0 to the end of the rest phase.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// ω = √(g / Δz_vrp) [1/s].
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Δz_vrp \[m\].
    pub fn vrp_height(&self) -> f64 {
        self.vrp_height
    }

    /// The plan's support mode.
    pub fn support(&self) -> SupportMode {
        self.support
    }

    /// The end point E \[m\] where the DCM comes to rest (VRP height included).
    pub fn end_point(&self) -> Vec3 {
        self.end_point
    }

    /// The plan's footholds.
    pub fn footsteps(&self) -> &[Footstep] {
        &self.footsteps
    }

    /// The constant-VRP skeleton with the DCM corner points of the recursion (2.11).
    pub fn phases(&self) -> &[VrpPhase] {
        &self.phases
    }

    /// The DCM segments in time order (exponential, cubic, and the final constant).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The segment holding time `t` \[s\] (the first before the start, the last after the
    /// end); `None` for NaN.
    pub fn segment_at(&self, t: f64) -> Option<&Segment> {
        if t.is_nan() {
            return None;
        }
        let index = self.segments.partition_point(|s| s.t1 <= t);
        self.segments.get(index).or(self.segments.last())
    }

    /// The desired state at time `t` \[s\] from the plan start. Allocation-free, O(log n).
    pub fn sample(&self, t: f64) -> TrajectorySample {
        let (Some(first), Some(last)) = (self.segments.first(), self.segments.last()) else {
            return self.rest_sample(t);
        };
        if t.is_nan() || t < first.t0 {
            let mut s = self.sample_segment(first, first.t0);
            s.time = t;
            if self.start == StartMode::Rest {
                s.phase = SupportPhase {
                    left: FootContact::Flat,
                    right: FootContact::Flat,
                    transfer: None,
                };
                s.footstep_index = 1;
            }
            return s;
        }
        let index = self.segments.partition_point(|s| s.t1 <= t);
        let segment = self.segments.get(index).unwrap_or(last);
        self.sample_segment(segment, t)
    }

    fn sample_segment(&self, segment: &Segment, t: f64) -> TrajectorySample {
        let tau = t - segment.t0;
        let p = segment.eval(tau, self.omega, segment.com_start);
        let mut phase = segment.contacts;
        if let Some(transfer) = phase.transfer.as_mut() {
            let length = segment.length();
            transfer.progress = if length > 0.0 {
                (tau / length).clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
        TrajectorySample {
            time: t,
            com_position: p.com,
            com_velocity: (p.dcm - p.com) * self.omega, // (2.9)
            dcm: p.dcm,
            dcm_velocity: p.dcm_velocity,
            vrp: p.vrp,
            phase,
            footstep_index: segment.footstep_index,
            left_foot: segment.left_foot,
            right_foot: segment.right_foot,
        }
    }

    /// Only reachable for an unbuilt trajectory (never returned to callers): rest at E.
    fn rest_sample(&self, t: f64) -> TrajectorySample {
        let pose = FootPose {
            position: self.end_point,
            yaw: 0.0,
        };
        TrajectorySample {
            time: t,
            com_position: self.end_point,
            com_velocity: Vec3::zeros(),
            dcm: self.end_point,
            dcm_velocity: Vec3::zeros(),
            vrp: self.end_point,
            phase: SupportPhase {
                left: FootContact::Flat,
                right: FootContact::Flat,
                transfer: None,
            },
            footstep_index: 0,
            left_foot: pose,
            right_foot: pose,
        }
    }
}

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
fn build(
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
    let (f_first, f_second, lift) = (stance.first, stance.second, stance.lift);
    let heel_to_toe = plan.support == SupportMode::HeelToToe;
    segments.clear();
    let mut poses = initial_poses(f_first, f_second);
    let mut com = match start_state {
        Some(s) => s.com_position,
        None => plan.initial_com,
    };
    let before = plan.ds_before_corner();
    let after = plan.ds_after_corner();
    // Appends `segment` starting from the CoM `com` and moves `com` to its end; `decay` is
    // e^{−ωT} over the segment, from the exponentials the caller has.
    let mut emit = |segment: Segment, decay: f64, com: &mut Vec3| {
        let mut segment = segment;
        segment.com_start = *com;
        *com = segment.end(omega, *com, decay).com;
        segments.push(segment);
    };
    let ctx = Labeler {
        footsteps: &plan.footsteps,
        heel_to_toe,
    };
    // The leading foot's share of the load where a transfer into `next` ends: all of it when
    // `next` is a single support; when `next` stands on both feet, what the distributor's
    // standing ratio split gives for its planned eCMP (VRP − Δz_vrp, (2.6)), so the
    // load-share target is continuous there.
    let end_share = |next: &VrpPhase, trailing: &Footstep, leading: &Footstep| match next.label {
        SegmentPhase::Standing { .. } => {
            ratio_share(&(next.vrp - lift), &trailing.position, &leading.position)
        }
        _ => 1.0,
    };
    if let (Some(s), Some(p1)) = (start_state, phases.first()) {
        // (2.15) from the start state to (ξ_ini,1, ξ̇_ini,1), over footsteps[0].duration.
        let target_velocity = (p1.dcm_start - p1.vrp) * omega; // (2.12b) at t = 0
        let length = f_first.duration;
        let cubic = hermite(s.dcm, s.dcm_velocity, p1.dcm_start, target_velocity, length);
        let label = SegmentPhase::InitialTransfer { from: 0, to: 1 };
        // (2.13)
        let start_vrp = s.dcm - s.dcm_velocity / omega;
        // From what standing gives for the start state (the robot stands on both feet before
        // the plan) to what the first support takes.
        let start_share = ratio_share(&(start_vrp - lift), &f_first.position, &f_second.position);
        let segment = ctx.segment(
            SegmentKind::Cubic,
            label,
            0.0,
            length,
            (s.dcm, s.dcm_velocity, start_vrp),
            (p1.dcm_start, target_velocity, p1.vrp),
            cubic,
            &poses,
        );
        emit(
            with_shares(segment, start_share, end_share(p1, f_first, f_second)),
            (-omega * length).exp(),
            &mut com,
        );
    }
    // The windows' exponentials and cubic basis, the same for every window of the plan
    // (2.14), (2.15).
    let decay_before = (-omega * before).exp();
    let growth_after = (omega * after).exp();
    let window_decay = (-omega * (before + after)).exp();
    let window = Hermite::new(before + after);
    for (k, phase) in phases.iter().enumerate() {
        let next = phases.get(k + 1);
        let start_cut = if phase.window_at_start { after } else { 0.0 };
        let end_cut = match next {
            Some(n) if n.window_at_start => before,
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
            emit(segment, decay, &mut com);
            continue;
        }
        // (2.12a) anchored at the phase end: ξ(t) = r + e^{ω(t − t_eos)} (ξ_eos − r), at
        // t0 = t_ini + start_cut and t1 = t_eos − end_cut, from the phase's decay (2.11) and
        // the windows' exponentials.
        let growth_start = if start_cut > 0.0 {
            phase.decay * growth_after
        } else {
            phase.decay
        };
        let growth_end = if end_cut > 0.0 { decay_before } else { 1.0 };
        let d0 = r + (phase.dcm_end - r) * growth_start;
        let d1 = r + (phase.dcm_end - r) * growth_end;
        emit(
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
            &mut com,
        );
        if let Some(n) = next.filter(|n| n.window_at_start) {
            // DS window around the corner ξ_ini of `n` (2.14), cubic (2.15).
            let corner = n.dcm_start;
            let ini = r + (corner - r) * decay_before; // (2.14a)
            let ini_velocity = (corner - r) * (omega * decay_before); // (2.14c)
            let eo = n.vrp + (corner - n.vrp) * growth_after; // (2.14b)
            let eo_velocity = (corner - n.vrp) * (omega * growth_after); // (2.14d)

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
            ctx.touch_down(&label, &mut poses);
            let segment = ctx.segment(
                SegmentKind::Cubic,
                label,
                n.t0 - before,
                n.t0 + after,
                (ini, ini_velocity, r),
                (eo, eo_velocity, n.vrp),
                window.coefficients(ini, ini_velocity, eo, eo_velocity),
                &poses,
            );
            let segment = match (
                plan.footsteps.get(phase.footstep),
                plan.footsteps.get(n.footstep),
            ) {
                (Some(trailing), Some(leading)) => {
                    with_shares(segment, 0.0, end_share(n, trailing, leading))
                }
                _ => segment,
            };
            emit(segment, window_decay, &mut com);
        }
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

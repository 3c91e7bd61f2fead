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

mod build;
mod segment;

pub use segment::{Segment, SegmentKind, SegmentPhase};

pub(crate) use segment::{hermite, Hermite};

use build::build;

#[cfg(doc)]
use super::plan::EndingMode;
use super::plan::{Footstep, Plan, PlanError, StartMode, SupportMode};
#[cfg(doc)]
use super::types::LoadTransfer;
use super::types::{FootContact, FootPose, SupportPhase, TrajectorySample, Vec3};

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

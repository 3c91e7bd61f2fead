//! Footstep plans: the YAML plan file (e.g. `config/plans/walk.yaml`) as typed data, with
//! validation. The ROS plan message converts to the same [`Plan`] and is validated the same way.
//!
//! A [`Plan`] mirrors the plan file field by field (`deny_unknown_fields`); the modes and
//! timing fields are explained in docs/theory.md §2.2:
//!
//! ```yaml
//! support: double            # single | double | heel_to_toe
//! start: rest                # rest | seed
//! ending: between_feet       # between_feet | last_foot
//! stance: included           # included | current (default included; docs/theory.md §2.5)
//! vrp_height: 0.8            # Δz_vrp \[m\]
//! double_support_duration: 0.2   # Δt_DS \[s\]       (double, heel_to_toe; default 0.2)
//! double_support_ratio: 0.5      # α in [0, 1]     (double, heel_to_toe; default 0.5)
//! heel_to_toe_ratio: 0.5         # α_HT in (0, 1)  (heel_to_toe; default 0.5)
//! heel_offset: 0.06              # \[m\]             (heel_to_toe; default 0.06)
//! toe_offset: 0.08               # \[m\]             (heel_to_toe; default 0.08)
//! initial_com: [0.0, 0.0, 0.8]   # \[m\]
//! footsteps:
//!   - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
//!   - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
//! ```
//!
//! Validation has two layers. [`Plan::check_structure`] checks what the planner's mathematics
//! needs (finite numbers, positive durations, ratios in range, alternating feet, double-support
//! windows that fit inside their steps); the planner runs it on every build.
//! [`Plan::validate`] adds the physical plausibility limits of [`PlanLimits`] (reach, step
//! height, turn per step, duration bounds, footstep count, ...). [`Plan::from_yaml_str`]
//! parses and runs [`Plan::validate`] with [`PlanLimits::default`].

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::check::{self, InvalidValue};
use super::types::{turn_between, FootPose, Side, Vec3};

/// Which support model the DCM plan uses (docs/theory.md §2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportMode {
    /// Single support with point feet and instantaneous switches (2.10)–(2.12), docs/theory.md
    /// §2.2.1: the DCM is C0 and the VRP jumps at every corner point.
    Single,
    /// Continuous double support (2.13)–(2.15), docs/theory.md §2.2.2: cubic DCM windows around
    /// every corner point.
    Double,
    /// Heel-to-toe (docs/theory.md §2.2.3): heel and toe VRP points per foot, DS windows at heel
    /// corners.
    HeelToToe,
}

impl SupportMode {
    /// The plan-file name: "single", "double" or "heel_to_toe".
    pub const fn as_str(self) -> &'static str {
        match self {
            SupportMode::Single => "single",
            SupportMode::Double => "double",
            SupportMode::HeelToToe => "heel_to_toe",
        }
    }
}

/// How the plan begins (docs/theory.md §2.2.5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartMode {
    /// The robot stands at rest over `initial_com` on `footsteps[0]` and `footsteps[1]`; a
    /// double-support transfer of `footsteps[0].duration` seconds brings the DCM onto the plan.
    Rest,
    /// As in the seed: footsteps are the successive supports r_f,1..r_f,N and the DCM starts
    /// at ξ_ini,1 of the backwards recursion (2.11); the CoM starts at `initial_com` with the
    /// velocity (2.2) gives it.
    Seed,
}

impl StartMode {
    /// The plan-file name: "rest" or "seed".
    pub const fn as_str(self) -> &'static str {
        match self {
            StartMode::Rest => "rest",
            StartMode::Seed => "seed",
        }
    }
}

/// Where the robot comes to rest (docs/theory.md §2.2.1, §5.1 D2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndingMode {
    /// At rest over the midpoint of the last two footholds (VRP height above it).
    BetweenFeet,
    /// At rest over the last foothold (as in the seed: ξ_eos,N−1 = r_vrp,N).
    LastFoot,
}

impl EndingMode {
    /// The plan-file name: "between_feet" or "last_foot".
    pub const fn as_str(self) -> &'static str {
        match self {
            EndingMode::BetweenFeet => "between_feet",
            EndingMode::LastFoot => "last_foot",
        }
    }
}

/// What a plan's footsteps list (docs/theory.md §2.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StanceForm {
    /// `footsteps[0]` and `footsteps[1]` are where the two feet stand when the plan starts
    /// (plan files, the offline planner). The controller checks them against where the feet
    /// stand. Only accepted while the robot stands.
    #[default]
    Included,
    /// The footsteps are only the steps to take (footstep planners, teleoperation): the
    /// controller prepends where the feet stand (standing) or the steps already begun
    /// (walking: the new steps replace every step not yet begun). No footsteps at all while
    /// walking is a stop request. Needs the robot's state, so the offline planner refuses it.
    Current,
}

impl StanceForm {
    /// The plan-file name: "included" or "current".
    pub const fn as_str(self) -> &'static str {
        match self {
            StanceForm::Included => "included",
            StanceForm::Current => "current",
        }
    }
}

/// One foothold of the plan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Footstep {
    /// Which foot stands here.
    pub side: Side,
    /// Sole centre in the world frame \[m\] (z up; z is honoured: 3-D VRPs).
    pub position: Vec3,
    /// Heading of the foot about world z \[rad\]; 0 points the toe along world +x.
    pub yaw: f64,
    /// Time \[s\] attached to this foothold: with `start: rest`, `footsteps[0].duration` is the
    /// initial transfer and every later duration the time that foothold is the support; with
    /// `start: seed`, the step time t_step,i. The last foothold's duration is the time the
    /// robot stands after arriving.
    pub duration: f64,
    /// Apex height H \[m\] of the swing that lands on this foothold, above the higher of its
    /// two footholds (docs/theory.md §2.6), in (0, 0.5]; absent: the controller's
    /// `swing_height`. Ignored for the stance footholds (nothing lands on them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swing_height: Option<f64>,
}

impl Footstep {
    /// The sole pose (centre \[m\], yaw \[rad\]) of this foothold, world frame.
    pub fn pose(&self) -> FootPose {
        FootPose {
            position: self.position,
            yaw: self.yaw,
        }
    }
}

/// Shortest double-support window Δt_DS \[s\] any plan may have (see [`Plan::check_structure`]).
pub const MIN_DOUBLE_SUPPORT_DURATION: f64 = 1e-3;

fn default_double_support_duration() -> f64 {
    0.2
}
fn default_double_support_ratio() -> f64 {
    0.5
}
fn default_heel_to_toe_ratio() -> f64 {
    0.5
}
fn default_heel_offset() -> f64 {
    0.06
}
fn default_toe_offset() -> f64 {
    0.08
}

fn is_included(form: &StanceForm) -> bool {
    *form == StanceForm::Included
}

/// A footstep plan (a YAML plan file, see the module docs). All points in the world frame, z up.
/// `clone_from` reuses the footsteps' buffer (the controller copies plans without allocating).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// Support model.
    pub support: SupportMode,
    /// How the walk begins.
    pub start: StartMode,
    /// Where the robot comes to rest.
    pub ending: EndingMode,
    /// Whether the footsteps include the stance (default) or are only the steps to take.
    #[serde(default, skip_serializing_if = "is_included")]
    pub stance: StanceForm,
    /// VRP height above the eCMP / foot point, Δz_vrp \[m\] (2.6); ω = √(g/Δz_vrp).
    pub vrp_height: f64,
    /// Length Δt_DS \[s\] of each double-support window (2.14); `double` and `heel_to_toe`
    /// only. Default 0.2 s.
    #[serde(default = "default_double_support_duration")]
    pub double_support_duration: f64,
    /// α ∈ [0, 1]: the part Δt_DS,ini = α Δt_DS of a window lies before its corner point
    /// (2.14). Default 0.5.
    #[serde(default = "default_double_support_ratio")]
    pub double_support_ratio: f64,
    /// α_HT ∈ (0, 1): the heel phase lasts α_HT t_step, the toe phase (1 − α_HT) t_step
    /// (§2.2.3); `heel_to_toe` only. Default 0.5.
    #[serde(default = "default_heel_to_toe_ratio")]
    pub heel_to_toe_ratio: f64,
    /// Distance \[m\] of the heel VRP point behind the sole centre along the foot's yaw
    /// (`heel_to_toe`). Default 0.06 m.
    #[serde(default = "default_heel_offset")]
    pub heel_offset: f64,
    /// Distance \[m\] of the toe VRP point ahead of the sole centre along the foot's yaw
    /// (`heel_to_toe`). Default 0.08 m.
    #[serde(default = "default_toe_offset")]
    pub toe_offset: f64,
    /// Initial CoM position x_0 \[m\], world frame. With `start: rest` the robot is at rest
    /// there (ξ = x_0, ẋ = 0).
    pub initial_com: Vec3,
    /// The footholds, in walking order.
    pub footsteps: Vec<Footstep>,
}

/// Plausibility limits applied by [`Plan::validate`] on top of [`Plan::check_structure`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanLimits {
    /// Largest number of footsteps in one plan.
    pub max_footsteps: usize,
    /// Largest horizontal distance \[m\] between consecutive footholds (sole centres).
    pub max_step_reach: f64,
    /// Largest height change |Δz| \[m\] between consecutive footholds.
    pub max_step_height: f64,
    /// Largest yaw change \[rad\] (wrapped to (−π, π]) between consecutive footholds.
    pub max_step_turn: f64,
    /// Smallest footstep duration \[s\].
    pub min_duration: f64,
    /// Largest footstep duration \[s\].
    pub max_duration: f64,
    /// Smallest VRP height Δz_vrp \[m\].
    pub min_vrp_height: f64,
    /// Largest VRP height Δz_vrp \[m\].
    pub max_vrp_height: f64,
    /// Largest heel or toe offset \[m\].
    pub max_foot_offset: f64,
    /// Largest distance \[m\] from `initial_com` to the midpoint of the VRPs of the first two
    /// footholds.
    pub max_initial_com_offset: f64,
}

impl Default for PlanLimits {
    /// Limits for a human-sized robot: 1000 footsteps, 0.8 m reach, 0.3 m step height,
    /// π/2 rad turn per step, durations 0.01–60 s, Δz_vrp 0.2–3 m, foot offsets ≤ 0.3 m,
    /// initial CoM within 0.5 m of the first stance VRPs' midpoint.
    fn default() -> Self {
        PlanLimits {
            max_footsteps: 1000,
            max_step_reach: 0.8,
            max_step_height: 0.3,
            max_step_turn: std::f64::consts::FRAC_PI_2,
            min_duration: 0.01,
            max_duration: 60.0,
            min_vrp_height: 0.2,
            max_vrp_height: 3.0,
            max_foot_offset: 0.3,
            max_initial_com_offset: 0.5,
        }
    }
}

/// Why a plan (or a start state) was refused. Footstep indices are 0-based positions in
/// `footsteps`.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PlanError {
    /// The YAML text does not parse into a plan (syntax, unknown key, wrong type, missing
    /// field); the message is the parser's.
    #[error("plan does not parse: {message}")]
    Parse {
        /// The parser's message, with the location.
        message: String,
    },
    /// Fewer footsteps than the plan needs (two: the stance feet, or two seed supports).
    #[error("plan has {found} footsteps; at least {required} are needed")]
    TooFewFootsteps {
        /// Number of footsteps in the plan.
        found: usize,
        /// Smallest allowed number.
        required: usize,
    },
    /// More footsteps than [`PlanLimits::max_footsteps`].
    #[error("plan has {found} footsteps; at most {max} are allowed")]
    TooManyFootsteps {
        /// Number of footsteps in the plan.
        found: usize,
        /// Largest allowed number.
        max: usize,
    },
    /// A number breaks its rule (not finite, out of range): the field (components as
    /// `position.x`), its value and the rule.
    #[error("{}{value}", at(*.footstep))]
    Invalid {
        /// Footstep index, or `None` for a plan-level field.
        footstep: Option<usize>,
        /// The field, the offending value and the rule it breaks.
        value: InvalidValue,
    },
    /// Two consecutive footholds belong to the same foot.
    #[error("footstep {footstep}: side = {} repeats the previous footstep's side; feet must alternate", .side.as_str())]
    SidesNotAlternating {
        /// Index of the second of the two footholds.
        footstep: usize,
        /// Their common side.
        side: Side,
    },
    /// A double-support window (or the part of it inside this footstep) does not fit inside
    /// the footstep's time, leaving no single-support time.
    #[error("footstep {footstep}: duration = {duration} s does not exceed the {window} s of double support it must contain ({part})")]
    DoubleSupportTooLong {
        /// Footstep index.
        footstep: usize,
        /// The footstep's duration \[s\].
        duration: f64,
        /// Double-support time \[s\] that must fit strictly inside the part named by `part`.
        window: f64,
        /// Which part of the step: "step", "heel phase", "toe phase" or "final stand".
        part: &'static str,
    },
    /// Horizontal distance to the previous foothold exceeds [`PlanLimits::max_step_reach`].
    #[error("footstep {footstep}: position is {distance} m from the previous foothold; the reach limit is {limit} m")]
    StepTooLong {
        /// Footstep index.
        footstep: usize,
        /// Horizontal distance \[m\].
        distance: f64,
        /// Limit \[m\].
        limit: f64,
    },
    /// Height change from the previous foothold exceeds [`PlanLimits::max_step_height`].
    #[error("footstep {footstep}: position.z changes by {height} m from the previous foothold; the limit is {limit} m")]
    StepTooHigh {
        /// Footstep index.
        footstep: usize,
        /// Height change \[m\] (signed).
        height: f64,
        /// Limit \[m\].
        limit: f64,
    },
    /// Yaw change from the previous foothold exceeds [`PlanLimits::max_step_turn`].
    #[error("footstep {footstep}: yaw turns by {turn} rad from the previous foothold; the limit is {limit} rad")]
    TurnTooLarge {
        /// Footstep index.
        footstep: usize,
        /// Wrapped yaw change \[rad\] (signed).
        turn: f64,
        /// Limit \[rad\].
        limit: f64,
    },
    /// The swing landing on this footstep comes closer to the stance sole than the lateral
    /// clearance, measured along the stance foot's lateral axis (negative: the soles overlap
    /// or the feet cross; docs/theory.md §2.6).
    #[error("footstep {footstep}: the swing onto it passes {gap} m from the stance sole (laterally); the feet would cross or collide, the lateral clearance is {clearance} m")]
    FeetTooClose {
        /// Footstep index (the swing's touchdown foothold).
        footstep: usize,
        /// Smallest lateral gap between the soles during the swing \[m\].
        gap: f64,
        /// Required clearance \[m\] (`swing_lateral_clearance`).
        clearance: f64,
    },
    /// `initial_com` is too far from the first stance.
    #[error("initial_com is {distance} m from the midpoint of the first two footholds' VRPs; the limit is {limit} m")]
    InitialComTooFar {
        /// Distance \[m\].
        distance: f64,
        /// Limit \[m\].
        limit: f64,
    },
    /// A `stance: current` plan was given to something that does not know where the feet
    /// stand (the offline planner).
    #[error("stance: current lists only the steps to take; it needs the robot's stance, which only the controller knows (use stance: included to plan offline)")]
    NeedsCurrentStance,
    /// A start state was given for a `start: seed` plan, whose initial DCM the recursion
    /// fixes (2.11).
    #[error("a start state cannot be used with start: seed (the seed fixes the initial DCM); use start: rest")]
    StartStateWithSeedStart,
    /// The start state given to the planner is unusable.
    #[error("start state {field} = {value}: {reason}")]
    InvalidStartState {
        /// Field name (components as `dcm.x`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
}

fn at(footstep: Option<usize>) -> String {
    match footstep {
        Some(i) => format!("footstep {i}: "),
        None => String::new(),
    }
}

/// Component names of a 3-vector field, for error messages.
pub(crate) fn component_names(field: &'static str) -> [&'static str; 3] {
    match field {
        "position" => ["position.x", "position.y", "position.z"],
        "initial_com" => ["initial_com.x", "initial_com.y", "initial_com.z"],
        "com_position" => ["com_position.x", "com_position.y", "com_position.z"],
        "com_velocity" => ["com_velocity.x", "com_velocity.y", "com_velocity.z"],
        "dcm" => ["dcm.x", "dcm.y", "dcm.z"],
        "dcm_velocity" => ["dcm_velocity.x", "dcm_velocity.y", "dcm_velocity.z"],
        _ => [field, field, field],
    }
}

/// Refuses NaN / ±∞ in a 3-vector.
pub(crate) fn check_finite_vec(
    footstep: Option<usize>,
    field: &'static str,
    v: &Vec3,
) -> Result<(), PlanError> {
    for (name, value) in component_names(field).into_iter().zip(v.iter()) {
        check::finite(name, *value).map_err(PlanError::field(footstep))?;
    }
    Ok(())
}

impl PlanError {
    /// Wraps a field check of footstep `footstep` (`None`: a plan-level field).
    pub(crate) fn field(footstep: Option<usize>) -> impl Fn(InvalidValue) -> PlanError {
        move |value| PlanError::Invalid { footstep, value }
    }

    /// The same error with its footstep index counted from footstep `offset` on: index i
    /// becomes i − `offset` (0 for an index below `offset`). For a plan validated with
    /// `offset` footholds in front of the ones its sender listed (a replacement's equivalent
    /// plan begins with the walked footholds it keeps), so that the error names the sender's
    /// own footstep. Errors without a footstep index are returned unchanged.
    pub fn renumbered(mut self, offset: usize) -> PlanError {
        match &mut self {
            PlanError::Invalid {
                footstep: Some(footstep),
                ..
            }
            | PlanError::SidesNotAlternating { footstep, .. }
            | PlanError::DoubleSupportTooLong { footstep, .. }
            | PlanError::StepTooLong { footstep, .. }
            | PlanError::StepTooHigh { footstep, .. }
            | PlanError::TurnTooLarge { footstep, .. }
            | PlanError::FeetTooClose { footstep, .. } => {
                *footstep = footstep.saturating_sub(offset);
            }
            PlanError::Invalid { footstep: None, .. }
            | PlanError::Parse { .. }
            | PlanError::TooFewFootsteps { .. }
            | PlanError::TooManyFootsteps { .. }
            | PlanError::InitialComTooFar { .. }
            | PlanError::NeedsCurrentStance
            | PlanError::StartStateWithSeedStart
            | PlanError::InvalidStartState { .. } => {}
        }
        self
    }
}

impl Default for Plan {
    /// The plan-file defaults where a field has one (`stance: included`, Δt_DS = 0.2 s,
    /// α = 0.5, α_HT = 0.5, heel / toe offsets 0.06 / 0.08 m); for the fields a plan file must
    /// give, the simplest plan of the example biped: `support: single` (no DS windows, so no
    /// window parameter matters), `start: rest`, `ending: between_feet`, Δz_vrp = 0.8 m (the
    /// default controller's, [`crate::controller::ControllerConfig::default`]) and
    /// `initial_com` (0, 0, 0.8) m, at rest Δz_vrp above the world origin. No footsteps: the
    /// default plan is not valid until at least two are given (`Plan { footsteps,
    /// ..Plan::default() }`).
    fn default() -> Plan {
        Plan {
            support: SupportMode::Single,
            start: StartMode::Rest,
            ending: EndingMode::BetweenFeet,
            stance: StanceForm::default(),
            vrp_height: 0.8,
            double_support_duration: default_double_support_duration(),
            double_support_ratio: default_double_support_ratio(),
            heel_to_toe_ratio: default_heel_to_toe_ratio(),
            heel_offset: default_heel_offset(),
            toe_offset: default_toe_offset(),
            initial_com: Vec3::new(0.0, 0.0, 0.8),
            footsteps: Vec::new(),
        }
    }
}

impl Clone for Plan {
    fn clone(&self) -> Plan {
        Plan {
            footsteps: self.footsteps.clone(),
            ..*self
        }
    }

    fn clone_from(&mut self, source: &Plan) {
        let mut footsteps = std::mem::take(&mut self.footsteps);
        footsteps.clone_from(&source.footsteps);
        *self = Plan {
            footsteps,
            ..*source
        };
    }
}

impl Plan {
    /// Parses a plan from YAML text and validates it with [`PlanLimits::default`].
    /// Unknown keys, wrong types and missing fields give [`PlanError::Parse`].
    pub fn from_yaml_str(text: &str) -> Result<Plan, PlanError> {
        let plan: Plan =
            crate::yaml::from_str(text).map_err(|e| PlanError::Parse { message: e.message })?;
        plan.validate(&PlanLimits::default())?;
        Ok(plan)
    }

    /// ω = √(g / Δz_vrp) [1/s] (docs/theory.md, "Conventions"); meaningful once the plan is
    /// valid.
    pub fn omega(&self) -> f64 {
        (super::types::GRAVITY / self.vrp_height).sqrt()
    }

    /// Index of the first support foothold: 0 for `start: seed`, 1 for `start: rest`.
    pub fn first_support(&self) -> usize {
        match self.start {
            StartMode::Seed => 0,
            StartMode::Rest => 1,
        }
    }

    /// Δt_DS,ini = α Δt_DS \[s\], the part of a DS window before its corner (2.14).
    pub fn ds_before_corner(&self) -> f64 {
        self.double_support_ratio * self.double_support_duration
    }

    /// Δt_DS,end = (1 − α) Δt_DS \[s\], the part of a DS window after its corner (2.14).
    pub fn ds_after_corner(&self) -> f64 {
        (1.0 - self.double_support_ratio) * self.double_support_duration
    }

    /// Checks everything the planner's mathematics needs: at least two footsteps, finite
    /// numbers, Δz_vrp > 0, durations > 0, Δt_DS ≥ [`MIN_DOUBLE_SUPPORT_DURATION`] and
    /// α ∈ [0, 1] (double, heel_to_toe), α_HT ∈ (0, 1) and offsets ≥ 0 (heel_to_toe),
    /// alternating feet, and DS windows that fit strictly inside the step parts that contain
    /// them (docs/theory.md §5.1 D6). Does not apply [`PlanLimits`].
    /// A `stance: current` plan fails with [`PlanError::NeedsCurrentStance`].
    pub fn check_structure(&self) -> Result<(), PlanError> {
        if self.stance == StanceForm::Current {
            return Err(PlanError::NeedsCurrentStance);
        }
        let n = self.footsteps.len();
        if n < 2 {
            return Err(PlanError::TooFewFootsteps {
                found: n,
                required: 2,
            });
        }
        self.check_fields()?;
        self.check_windows_fit()
    }

    /// The checks of [`Plan::check_structure`] that need no stance: finite numbers, ranges,
    /// alternating feet.
    fn check_fields(&self) -> Result<(), PlanError> {
        let plan = |r: Result<f64, InvalidValue>| r.map(drop).map_err(PlanError::field(None));
        // Every number finite first, so a NaN is reported as such wherever it is.
        plan(check::finite("vrp_height", self.vrp_height))?;
        plan(check::finite(
            "double_support_duration",
            self.double_support_duration,
        ))?;
        plan(check::finite(
            "double_support_ratio",
            self.double_support_ratio,
        ))?;
        plan(check::finite("heel_to_toe_ratio", self.heel_to_toe_ratio))?;
        plan(check::finite("heel_offset", self.heel_offset))?;
        plan(check::finite("toe_offset", self.toe_offset))?;
        check_finite_vec(None, "initial_com", &self.initial_com)?;
        for (i, f) in self.footsteps.iter().enumerate() {
            check_finite_vec(Some(i), "position", &f.position)?;
            check::finite("yaw", f.yaw).map_err(PlanError::field(Some(i)))?;
            check::finite("duration", f.duration).map_err(PlanError::field(Some(i)))?;
            if let Some(h) = f.swing_height {
                check::finite("swing_height", h).map_err(PlanError::field(Some(i)))?;
            }
        }
        plan(check::positive("vrp_height", self.vrp_height))?;
        for (i, f) in self.footsteps.iter().enumerate() {
            check::positive("duration", f.duration).map_err(PlanError::field(Some(i)))?;
            if let Some(h) = f.swing_height {
                check::positive("swing_height", h).map_err(PlanError::field(Some(i)))?;
                check::at_most("swing_height", h, crate::swing::MAX_SWING_HEIGHT)
                    .map_err(PlanError::field(Some(i)))?;
            }
        }
        for (i, pair) in self.footsteps.windows(2).enumerate() {
            if let [a, b] = pair {
                if a.side == b.side {
                    return Err(PlanError::SidesNotAlternating {
                        footstep: i + 1,
                        side: b.side,
                    });
                }
            }
        }
        if self.support != SupportMode::Single {
            // The window's cubic (2.15) divides by Δt_DS³: below a millisecond it is a corner in
            // all but name and its coefficients overflow, so it is refused here, limits or not
            // (a plan without double support says `support: single`).
            plan(check::at_least(
                "double_support_duration",
                self.double_support_duration,
                MIN_DOUBLE_SUPPORT_DURATION,
            ))?;
            plan(check::in_range(
                "double_support_ratio",
                self.double_support_ratio,
                0.0..=1.0,
            ))?;
        }
        if self.support == SupportMode::HeelToToe {
            plan(check::between(
                "heel_to_toe_ratio",
                self.heel_to_toe_ratio,
                0.0,
                1.0,
            ))?;
            plan(check::non_negative("heel_offset", self.heel_offset))?;
            plan(check::non_negative("toe_offset", self.toe_offset))?;
        }
        Ok(())
    }

    /// The DS windows must leave single-support time in every step part (strictly), so that
    /// every exponential segment of the planner has positive length. Mirrors the skeleton
    /// built by [`crate::planner`]: a window sits at every corner between footholds
    /// except the first support's start; in `heel_to_toe` the heel corners are the windows'
    /// corners, the last foothold's heel phase follows the last window and a final window
    /// joins it to the final stand.
    fn check_windows_fit(&self) -> Result<(), PlanError> {
        let before = self.ds_before_corner();
        let after = self.ds_after_corner();
        let first = self.first_support();
        let last = self.footsteps.len() - 1;
        let too_long = |footstep: usize, duration: f64, window: f64, part: &'static str| {
            PlanError::DoubleSupportTooLong {
                footstep,
                duration,
                window,
                part,
            }
        };
        match self.support {
            SupportMode::Single => Ok(()),
            SupportMode::Double => {
                for (k, f) in self.footsteps.iter().enumerate().take(last).skip(first) {
                    let need = if k > first { after + before } else { before };
                    if f.duration <= need {
                        return Err(too_long(k, f.duration, need, "step"));
                    }
                }
                let f_last = self.footsteps.get(last);
                if let Some(f) = f_last {
                    if last > first && f.duration <= after {
                        return Err(too_long(last, f.duration, after, "final stand"));
                    }
                }
                Ok(())
            }
            SupportMode::HeelToToe => {
                let a = self.heel_to_toe_ratio;
                for (k, f) in self.footsteps.iter().enumerate().take(last).skip(first) {
                    if k > first && a * f.duration <= after {
                        return Err(too_long(k, f.duration, after, "heel phase"));
                    }
                    if (1.0 - a) * f.duration <= before {
                        return Err(too_long(k, f.duration, before, "toe phase"));
                    }
                }
                if let Some(f) = self.footsteps.get(last) {
                    // The last heel phase holds the last window's after part and the final
                    // (heel → rest) window's before part; the final stand its after part.
                    if last > first && a * f.duration <= after + before {
                        return Err(too_long(last, f.duration, after + before, "heel phase"));
                    }
                    if last > first && (1.0 - a) * f.duration <= after {
                        return Err(too_long(last, f.duration, after, "final stand"));
                    }
                }
                Ok(())
            }
        }
    }

    /// Full validation: [`Plan::check_structure`] and then the plausibility `limits`. A
    /// `stance: current` plan gets every check that needs no stance (any number of footsteps
    /// up to the limit, `initial_com` not checked); the controller validates it again once
    /// the stance is prepended.
    pub fn validate(&self, limits: &PlanLimits) -> Result<(), PlanError> {
        let n = self.footsteps.len();
        if n > limits.max_footsteps {
            return Err(PlanError::TooManyFootsteps {
                found: n,
                max: limits.max_footsteps,
            });
        }
        match self.stance {
            StanceForm::Included => self.check_structure()?,
            StanceForm::Current => self.check_fields()?,
        }
        check::in_range(
            "vrp_height",
            self.vrp_height,
            limits.min_vrp_height..=limits.max_vrp_height,
        )
        .map_err(PlanError::field(None))?;
        if self.support == SupportMode::HeelToToe {
            check::at_most("heel_offset", self.heel_offset, limits.max_foot_offset)
                .map_err(PlanError::field(None))?;
            check::at_most("toe_offset", self.toe_offset, limits.max_foot_offset)
                .map_err(PlanError::field(None))?;
        }
        for (i, f) in self.footsteps.iter().enumerate() {
            check::in_range(
                "duration",
                f.duration,
                limits.min_duration..=limits.max_duration,
            )
            .map_err(PlanError::field(Some(i)))?;
        }
        // Each footstep's heading once: (sin, cos) of its yaw.
        let mut from = self
            .footsteps
            .first()
            .map_or((0.0, 1.0), |f| f.yaw.sin_cos());
        for (i, pair) in self.footsteps.windows(2).enumerate() {
            if let [a, b] = pair {
                let d = b.position - a.position;
                let reach = d.xy().norm();
                if reach > limits.max_step_reach {
                    return Err(PlanError::StepTooLong {
                        footstep: i + 1,
                        distance: reach,
                        limit: limits.max_step_reach,
                    });
                }
                if d.z.abs() > limits.max_step_height {
                    return Err(PlanError::StepTooHigh {
                        footstep: i + 1,
                        height: d.z,
                        limit: limits.max_step_height,
                    });
                }
                let to = b.yaw.sin_cos();
                let turn = turn_between(from, to);
                from = to;
                if turn.abs() > limits.max_step_turn {
                    return Err(PlanError::TurnTooLarge {
                        footstep: i + 1,
                        turn,
                        limit: limits.max_step_turn,
                    });
                }
            }
        }
        if let (StanceForm::Included, [a, b, ..]) = (self.stance, self.footsteps.as_slice()) {
            let mid = 0.5 * (a.position + b.position) + Vec3::new(0.0, 0.0, self.vrp_height);
            let distance = (self.initial_com - mid).norm();
            if distance > limits.max_initial_com_offset {
                return Err(PlanError::InitialComTooFar {
                    distance,
                    limit: limits.max_initial_com_offset,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = "
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
heel_to_toe_ratio: 0.5
heel_offset: 0.06
toe_offset: 0.08
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: left,  position: [0.2,  0.1, 0.0], yaw: 0.0, duration: 0.6}
";

    #[test]
    fn a_vanishing_double_support_window_is_refused_not_planned_as_nan() {
        for dt in [1e-120, 5e-4] {
            let text = EXAMPLE.replace(
                "double_support_duration: 0.2",
                &format!("double_support_duration: {dt:e}"),
            );
            match Plan::from_yaml_str(&text) {
                Err(PlanError::Invalid {
                    footstep: None,
                    value: v,
                }) => {
                    assert_eq!(v.field, "double_support_duration");
                    assert_eq!(v.value, dt);
                    assert_eq!(
                        v.rule,
                        check::Rule::AtLeast {
                            min: MIN_DOUBLE_SUPPORT_DURATION
                        }
                    );
                }
                other => panic!("Δt_DS = {dt}: {other:?}"),
            }
        }
        let text = EXAMPLE.replace(
            "double_support_duration: 0.2",
            "double_support_duration: 1e-3",
        );
        let plan = Plan::from_yaml_str(&text).expect("a 1 ms window is valid");
        let trajectory = crate::planner::Trajectory::new(&plan).expect("plans");
        for k in 0..=400 {
            let s = trajectory.sample(f64::from(k) * 0.005);
            assert!(s
                .com_position
                .iter()
                .chain(s.dcm.iter())
                .all(|v| v.is_finite()));
        }
    }

    #[test]
    fn parses_the_issue_example() {
        let plan = Plan::from_yaml_str(EXAMPLE).expect("example plan");
        assert_eq!(plan.support, SupportMode::Double);
        assert_eq!(plan.start, StartMode::Rest);
        assert_eq!(plan.ending, EndingMode::BetweenFeet);
        assert_eq!(plan.footsteps.len(), 3);
        assert_eq!(plan.footsteps[2].position, Vec3::new(0.2, 0.1, 0.0));
        assert_eq!(plan.footsteps[1].side, Side::Right);
        assert!((plan.omega() - (9.81f64 / 0.8).sqrt()).abs() < 1e-15);
    }

    /// A plan file with only the required fields.
    const MINIMAL: &str = "
support: single
start: rest
ending: between_feet
vrp_height: 0.8
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.6}
  - {side: right, position: [0.2, -0.1, 0.0], yaw: 0.0, duration: 0.6}
";

    #[test]
    fn optional_fields_take_their_documented_defaults() {
        let text = MINIMAL
            .replace("start: rest", "start: seed")
            .replace("ending: between_feet", "ending: last_foot");
        let plan = Plan::from_yaml_str(&text).expect("plan");
        assert_eq!(plan.double_support_duration, 0.2);
        assert_eq!(plan.double_support_ratio, 0.5);
        assert_eq!(plan.heel_to_toe_ratio, 0.5);
        assert_eq!(plan.heel_offset, 0.06);
        assert_eq!(plan.toe_offset, 0.08);
    }

    #[test]
    fn renumbered_counts_footstep_indices_from_the_offset() {
        let long = PlanError::StepTooLong {
            footstep: 5,
            distance: 1.0,
            limit: 0.8,
        };
        assert_eq!(
            long.clone().renumbered(3),
            PlanError::StepTooLong {
                footstep: 2,
                distance: 1.0,
                limit: 0.8,
            }
        );
        assert_eq!(long.clone().renumbered(0), long);
        let value = check::positive("duration", -1.0).unwrap_err();
        let invalid = |footstep| PlanError::Invalid { footstep, value };
        // Below the offset (a kept foothold): 0.
        assert_eq!(invalid(Some(1)).renumbered(3), invalid(Some(0)));
        assert_eq!(invalid(None).renumbered(3), invalid(None));
        let few = PlanError::TooFewFootsteps {
            found: 1,
            required: 2,
        };
        assert_eq!(few.clone().renumbered(3), few);
    }

    #[test]
    fn the_default_plan_has_the_plan_file_defaults() {
        let parsed = Plan::from_yaml_str(MINIMAL).expect("plan");
        let footsteps = parsed.footsteps.clone();
        assert_eq!(
            Plan {
                footsteps,
                ..Plan::default()
            },
            parsed
        );
        assert!(matches!(
            Plan::default().validate(&PlanLimits::default()),
            Err(PlanError::TooFewFootsteps { found: 0, .. })
        ));
    }

    #[test]
    fn round_trips_through_yaml() {
        let plan = Plan::from_yaml_str(EXAMPLE).expect("plan");
        let text = crate::yaml::to_string(&plan).expect("serialise");
        assert_eq!(Plan::from_yaml_str(&text).expect("reparse"), plan);
    }
}

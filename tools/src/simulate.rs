//! `dcm_walking simulate`: the real [`Controller`] in closed loop with the point-mass plant
//! [`ComPlant`], offline (no DDS, no threads, no clock: simulated time only).
//!
//! [`simulate`] builds a controller for the plan (its stance, its Δz_vrp, the given m̂ and k_ξ),
//! gives it a first estimate at t = 0, submits the plan ([`Controller::submit_plan`], the plan
//! starts at t = 0) and then, every `dt` from t = 0 through the plan's duration plus
//! [`SimulationOptions::tail`]:
//!
//! 1. the plant's measurement (true state plus the constant CoM bias Δx of (2.21a), no noise,
//!    no delay) is the estimate of [`Controller::tick`] at the plant's time t;
//! 2. the setpoint's contact force (after the output guard) is held over [t, t + dt)
//!    (zero-order hold, as the node applies it) on the plant
//!    m ẍ = F_contact + m **g** + ΔF, with the plant's first-order lag (2.27) of rate k_f on
//!    F_contact when one is given.
//!
//! [`AppliedForce`] says which contact force reaches the plant: the commanded one,
//! F_c − m̂ **g** of (2.19) (the seed's model: the plant then feels
//! m ẍ = F_c + (m − m̂) **g** + ΔF, (P15)), or the sum of the distributed foot forces
//! (§3.3; foot torques are dropped, the plant is a point mass). Either way the plant adds its
//! own weight m **g** with the true mass m.
//!
//! The plant starts at rest at the controller's standing rest point (the midpoint of the
//! plan's two stance footholds, Δz_vrp above), so without disturbances nothing moves before
//! the walk does; the plan's `initial_com` is validated but not used, as in the node (a walk
//! starts from the desired state, docs/theory.md §5.1 D18).
//!
//! **Input guard.** The controller's [`EstimateLimits`] (0.25 m from the desired CoM and from
//! the support polygon, 2 m/s) are those of the node, widened by what the given disturbances
//! themselves cause (see [`widened_limits`]), so that a large bias or force is simulated
//! rather than refused; without disturbances they are exactly the node's. The output guard is
//! left as it is: a commanded eCMP outside the support is clamped, and the CSV says so.
//!
//! The simulation is pure ([`simulate`] returns every tick; [`Simulation::csv`] formats them);
//! only [`Simulation::plot`] writes a file. World frame, z up, SI units throughout.

use std::fmt;
use std::fmt::Write as _;
use std::path::Path;

use thiserror::Error;

use crate::core::analysis::{
    AnalysisError, AnalysisParams, GainAnalysis, Stability, StaticDisturbance,
};
use crate::core::check::{finite_vec, in_range, positive, InvalidValue};
use crate::core::controller::{
    ComEstimate, ConfigError, Controller, ControllerConfig, ControllerState, GuardAction,
    PlanEvent, PlanRefusal,
};
use crate::core::guard::{EstimateLimits, FeedbackMode};
use crate::core::plan::{Plan, PlanError};
use crate::core::planner::Trajectory;
use crate::core::plant::{ComPlant, PlantError, PlantParams};
use crate::core::types::{FootPose, Side, TrajectorySample, Vec3};
use crate::plot::{plot_walk, ExecutedSample, PlotError, WalkPlot};

/// Largest number of ticks one simulation runs (each keeps a sample of about half a kilobyte).
pub const MAX_TICKS: usize = 1_000_000;

/// Accepted tick periods `dt` \[s\].
pub const DT_RANGE: (f64, f64) = (1e-5, 0.1);

/// Accepted standing times after the plan, `tail` \[s\].
pub const TAIL_RANGE: (f64, f64) = (0.0, 600.0);

/// Which contact force the plant receives each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AppliedForce {
    /// The commanded contact force F_c − m̂ **g** (2.19), as the setpoint carries it
    /// (`contact_wrench.force`, after the output guard): the seed's model.
    #[default]
    Commanded,
    /// The sum of the distributed foot forces (§3.3), world axes: what the feet realise, so a
    /// saturated distribution shows in the motion.
    Contacts,
}

/// What to simulate. [`SimulationOptions::default`] is the node's default robot, undisturbed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationOptions {
    /// Tick period dt \[s\] of controller and plant, in [`DT_RANGE`] (`--dt`).
    pub dt: f64,
    /// Time \[s\] simulated after the end of the plan (the controller standing at the walk's
    /// end, on its tail, D7), in [`TAIL_RANGE`] (`--tail`).
    pub tail: f64,
    /// True plant mass m \[kg\], > 0 (`--mass`).
    pub mass: f64,
    /// Controller mass m̂ \[kg\] of the tracking law (2.20), > 0; `None`: m̂ = m
    /// (`--mass-estimate`).
    pub mass_estimate: Option<f64>,
    /// DCM feedback gain k_ξ of (2.16) \[1/s\], > 0 (`--k-xi`).
    pub k_xi: f64,
    /// Constant unknown external force ΔF on the CoM \[N\], world frame (2.25)
    /// (`--external-force`).
    pub external_force: Vec3,
    /// Constant CoM position estimate bias Δx = x̂ − x \[m\], world frame (2.21a)
    /// (`--com-bias`).
    pub com_bias: Vec3,
    /// Contact-force lag rate k_f of (2.27) \[1/s\], > 0; `None`: the force acts at once
    /// (`--force-lag`).
    pub force_lag: Option<f64>,
    /// Which contact force reaches the plant (`--contacts`: [`AppliedForce::Contacts`]).
    pub applied_force: AppliedForce,
}

impl Default for SimulationOptions {
    /// 1 ms ticks, 1 s of standing after the plan, m = m̂ = 36 kg, k_ξ = 4 1/s (the node's
    /// defaults), no disturbance, no lag, the commanded force.
    fn default() -> SimulationOptions {
        let config = ControllerConfig::default();
        SimulationOptions {
            dt: 1e-3,
            tail: 1.0,
            mass: config.mass,
            mass_estimate: None,
            k_xi: config.k_xi,
            external_force: Vec3::zeros(),
            com_bias: Vec3::zeros(),
            force_lag: None,
            applied_force: AppliedForce::Commanded,
        }
    }
}

impl SimulationOptions {
    /// The controller's mass m̂ \[kg\].
    pub fn controller_mass(&self) -> f64 {
        self.mass_estimate.unwrap_or(self.mass)
    }

    /// Checks every option; the error names the command-line option and its value.
    pub fn validate(&self) -> Result<(), SimulationError> {
        in_range("--dt", self.dt, DT_RANGE.0..=DT_RANGE.1)?;
        in_range("--tail", self.tail, TAIL_RANGE.0..=TAIL_RANGE.1)?;
        positive("--mass", self.mass)?;
        if let Some(m_hat) = self.mass_estimate {
            positive("--mass-estimate", m_hat)?;
        }
        positive("--k-xi", self.k_xi)?;
        finite_vec("--external-force", &self.external_force)?;
        finite_vec("--com-bias", &self.com_bias)?;
        if let Some(k_f) = self.force_lag {
            positive("--force-lag", k_f)?;
        }
        Ok(())
    }
}

/// Why a simulation could not run. Nothing is simulated when this is returned.
#[derive(Debug, Error)]
pub enum SimulationError {
    /// An option is out of range or not finite (named as on the command line).
    #[error("invalid option: {0}")]
    Invalid(#[from] InvalidValue),
    /// The plan cannot be planned.
    #[error("invalid plan: {0}")]
    Plan(#[from] PlanError),
    /// The controller refused its configuration (the reason says which rule).
    #[error("controller: {0}")]
    Config(#[from] ConfigError),
    /// The controller refused the plan (the reason says which rule).
    #[error("controller: {0}")]
    Refused(#[from] PlanRefusal),
    /// The plant refused its parameters or a step.
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    /// The gain analysis refused its parameters.
    #[error("analysis: {0}")]
    Analysis(#[from] AnalysisError),
    /// The run would take more than [`MAX_TICKS`] ticks.
    #[error("{duration} s at dt = {dt} s is {ticks} ticks (at most {MAX_TICKS}); choose a larger --dt or a shorter plan or --tail")]
    TooLong {
        /// Simulated time \[s\].
        duration: f64,
        /// The tick period \[s\].
        dt: f64,
        /// Ticks it would take.
        ticks: f64,
    },
}

/// One tick of the simulation: the plant's true state at time t and what the controller did
/// with it. World frame.
#[derive(Clone, Copy, Debug)]
pub struct SimulationSample {
    /// Time t \[s\] since the plan started (plant and controller clock).
    pub time: f64,
    /// The controller's state during the tick.
    pub state: ControllerState,
    /// True CoM position x \[m\].
    pub com_position: Vec3,
    /// True CoM velocity ẋ \[m/s\].
    pub com_velocity: Vec3,
    /// True DCM ξ = x + b ẋ (2.1) \[m\].
    pub dcm: Vec3,
    /// The controller's desired state (ξ_d, ξ̇_d, x_d, planned VRP r_vrp,d, phase, feet), its
    /// `time` set to [`SimulationSample::time`].
    pub desired: TrajectorySample,
    /// DCM the controller measured, ξ̂ = x̂ + b x̂̇ (2.22) \[m\].
    pub measured_dcm: Vec3,
    /// Commanded VRP (2.17a) \[m\], after the output guard.
    pub commanded_vrp: Vec3,
    /// Contact force \[N\] the plant was commanded over [t, t + dt) ([`AppliedForce`]).
    pub applied_force: Vec3,
    /// Contact force \[N\] acting on the plant at t (equal to the previous tick's applied force
    /// without lag; the lag state (2.27) with it).
    pub plant_contact_force: Vec3,
    /// How the controller used the estimate.
    pub feedback: FeedbackMode,
    /// What the output guard did.
    pub guard: GuardAction,
    /// The input guard rejected this tick's estimate (the controller used the previous one).
    pub estimate_rejected: bool,
}

impl SimulationSample {
    /// True DCM error e_ξ = ξ − ξ_d (2.16) \[m\].
    pub fn dcm_error(&self) -> Vec3 {
        self.dcm - self.desired.dcm
    }
}

/// A finished simulation: every tick, the settings and the analysis' prediction.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The options it ran with.
    pub options: SimulationOptions,
    /// One sample per tick, from t = 0 through [`Simulation::duration`].
    pub samples: Vec<SimulationSample>,
    /// The plan's duration \[s\] (through its rest phase).
    pub plan_duration: f64,
    /// The closed loop's analysis for these gains, masses and lag (docs/theory.md §4).
    pub analysis: GainAnalysis,
    /// The estimate limits the controller ran with ([`widened_limits`]).
    pub estimate_limits: EstimateLimits,
    /// The plan's footholds (for the picture).
    pub footprints: Vec<(Side, FootPose)>,
    /// Sole length and width \[m\] of the controller.
    pub foot_size: (f64, f64),
    /// Time \[s\] of the tick at which the controller reported the plan finished.
    pub finished_at: Option<f64>,
    /// Setpoints the output guard replaced.
    pub guard_interventions: u64,
    /// Estimates the input guard rejected.
    pub estimate_rejections: u64,
}

/// The predicted static DCM error e_ξ,∞ \[m\] of (P21) for these options: −Δx plus
/// b (ΔF + (m − m̂) **g**) / (m̂ k_ξ); meaningful only when the loop is stable.
pub fn predicted_static_error(analysis: &GainAnalysis, options: &SimulationOptions) -> Vec3 {
    analysis.static_error(&StaticDisturbance {
        external_force: options.external_force,
        position_bias: options.com_bias,
        velocity_bias: Vec3::zeros(),
    })
}

/// The gain analysis of the loop the options describe.
pub fn analysis_of(
    options: &SimulationOptions,
    vrp_height: f64,
) -> Result<GainAnalysis, SimulationError> {
    Ok(GainAnalysis::new(AnalysisParams {
        k_xi: options.k_xi,
        vrp_height,
        mass: options.mass,
        force_lag: options.force_lag,
        mass_estimate: options.mass_estimate,
    })?)
}

/// The node's [`EstimateLimits`] widened for the disturbances of `options`.
///
/// At rest the disturbances put the estimate at x̂ − x_d = e_ξ,∞ + Δx = e_F with
/// e_F = b (ΔF + (m − m̂) **g**) / (m̂ k_ξ) (P21 without its bias term), and at the start the
/// CoM is at rest on x_d so that x̂ − x_d = Δx. With d = ‖Δx‖ + ‖e_F‖ \[m\], the distance limits
/// (from the desired CoM, outside the support polygon) grow by d and the speed limit by
/// max(ω, k_ξ) d \[m/s\] (the faster of the loop's lag-free modes (2.18) carrying the CoM over
/// d). With no disturbance (d = 0) they are the node's limits exactly.
pub fn widened_limits(analysis: &GainAnalysis, options: &SimulationOptions) -> EstimateLimits {
    let force_part = analysis.static_error(&StaticDisturbance {
        external_force: options.external_force,
        ..StaticDisturbance::default()
    });
    let d = options.com_bias.norm() + force_part.norm();
    let node = EstimateLimits::default();
    EstimateLimits {
        max_com_error: node.max_com_error + d,
        max_support_distance: node.max_support_distance + d,
        max_com_speed: node.max_com_speed + analysis.omega().max(options.k_xi) * d,
        ..node
    }
}

/// The stance foothold of `side` among the plan's first two footsteps (the first of them if
/// neither is that side; the controller then refuses the plan, naming the rule).
fn stance_foot(plan: &Plan, side: Side) -> Option<FootPose> {
    let stance = plan.footsteps.get(..2)?;
    stance
        .iter()
        .find(|f| f.side == side)
        .or(stance.first())
        .map(|f| f.pose())
}

/// Runs the closed loop (see the module docs). Deterministic: the same plan and options give
/// the same samples.
pub fn simulate(plan: &Plan, options: &SimulationOptions) -> Result<Simulation, SimulationError> {
    options.validate()?;
    let plan_duration = Trajectory::new(plan)?.duration();
    let analysis = analysis_of(options, plan.vrp_height)?;
    let estimate_limits = widened_limits(&analysis, options);
    let dt = options.dt;
    let duration = plan_duration + options.tail;
    // Ticks after the one at t = 0; the last is at or just after `duration`.
    let ticks = (duration / dt - 1e-9).ceil().max(0.0);
    if ticks >= MAX_TICKS as f64 {
        return Err(SimulationError::TooLong {
            duration,
            dt,
            ticks,
        });
    }
    let ticks = ticks as usize;

    let defaults = ControllerConfig::default();
    let config = ControllerConfig {
        mass: options.controller_mass(),
        vrp_height: plan.vrp_height,
        k_xi: options.k_xi,
        initial_left_foot: stance_foot(plan, Side::Left).unwrap_or(defaults.initial_left_foot),
        initial_right_foot: stance_foot(plan, Side::Right).unwrap_or(defaults.initial_right_foot),
        estimate_limits,
        ..defaults
    };
    let start = 0.5 * (config.initial_left_foot.position + config.initial_right_foot.position)
        + Vec3::new(0.0, 0.0, config.vrp_height);
    let foot_size = (config.foot.length, config.foot.width);
    let mut controller = Controller::new(config)?;
    let b = controller.tracking().b();
    let plant_params = PlantParams {
        mass: options.mass,
        force_lag: options.force_lag,
        external_force: options.external_force,
        position_bias: options.com_bias,
        min_step: dt,
        max_step: dt,
        ..PlantParams::ideal(options.mass)
    };
    let mut plant = ComPlant::new(plant_params, start)?;

    // The first estimate turns the controller to standing; the plan starts at t = 0.
    controller.tick(0.0, Some(&ComEstimate::from(plant.measurement())));
    controller.submit_plan(plan, 1, 0.0)?;

    let mut samples = Vec::with_capacity(ticks + 1);
    let mut finished_at = None;
    for tick in 0..=ticks {
        let t = plant.time();
        let truth = plant.true_state();
        let rejected_before = controller.stats().estimate_rejections.total();
        let sp = *controller.tick(t, Some(&ComEstimate::from(plant.measurement())));
        let estimate_rejected = controller.stats().estimate_rejections.total() > rejected_before;
        if finished_at.is_none()
            && sp
                .events
                .iter()
                .any(|event| matches!(event, PlanEvent::Finished { .. }))
        {
            finished_at = Some(t);
        }
        let applied_force = match options.applied_force {
            AppliedForce::Commanded => sp.contact_wrench.force,
            AppliedForce::Contacts => {
                sp.distribution.feet.left.world.force + sp.distribution.feet.right.world.force
            }
        };
        let mut desired = sp.desired;
        desired.time = t;
        samples.push(SimulationSample {
            time: t,
            state: sp.state,
            com_position: truth.com_position,
            com_velocity: truth.com_velocity,
            dcm: truth.com_position + truth.com_velocity * b, // (2.1)
            desired,
            measured_dcm: sp.command.dcm,
            commanded_vrp: sp.command.vrp,
            applied_force,
            plant_contact_force: truth.contact_force,
            feedback: sp.feedback,
            guard: sp.guard,
            estimate_rejected,
        });
        if tick < ticks {
            plant.step(t, dt, &applied_force)?;
        }
    }
    Ok(Simulation {
        options: *options,
        samples,
        plan_duration,
        analysis,
        estimate_limits,
        footprints: plan.footsteps.iter().map(|f| (f.side, f.pose())).collect(),
        foot_size,
        finished_at,
        guard_interventions: controller.stats().guard_interventions,
        estimate_rejections: controller.stats().estimate_rejections.total(),
    })
}

/// CSV columns of [`Simulation::csv`]: `t` \[s\]; `state`; `footstep_index`; true CoM `com_*`
/// \[m\] and `com_v*` \[m/s\]; true DCM `dcm_*`, desired DCM `dcm_d_*`, true DCM error
/// `dcm_err_*` = ξ − ξ_d, the controller's measured DCM `dcm_est_*`, commanded VRP `vrp_*`
/// (2.17a), planned VRP `vrp_d_*` \[m\]; the contact force commanded to the plant over the
/// tick `force_*` and the one acting at t `plant_force_*` \[N\]; `feedback`
/// (`closed|fault|recovering`), `guard` (`passed|clamped|feed_forward|held`),
/// `estimate` (`used|rejected`). World frame.
pub const CSV_HEADER: &str = "t,state,footstep_index,com_x,com_y,com_z,com_vx,com_vy,com_vz,\
dcm_x,dcm_y,dcm_z,dcm_d_x,dcm_d_y,dcm_d_z,dcm_err_x,dcm_err_y,dcm_err_z,\
dcm_est_x,dcm_est_y,dcm_est_z,vrp_x,vrp_y,vrp_z,vrp_d_x,vrp_d_y,vrp_d_z,\
force_x,force_y,force_z,plant_force_x,plant_force_y,plant_force_z,feedback,guard,estimate";

/// Sampling step \[s\] of the picture's curves.
const PLOT_STEP: f64 = 0.01;

impl Simulation {
    /// Simulated time \[s\]: the time of the last sample.
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.time)
    }

    /// The last sample.
    pub fn last(&self) -> Option<&SimulationSample> {
        self.samples.last()
    }

    /// The predicted static DCM error e_ξ,∞ \[m\] (P21) for these options.
    pub fn predicted_static_error(&self) -> Vec3 {
        predicted_static_error(&self.analysis, &self.options)
    }

    /// Largest change \[m\] of the true DCM error over the last `window` seconds, relative to
    /// the last sample's: small when the loop has settled.
    pub fn error_spread(&self, window: f64) -> f64 {
        let Some(last) = self.last() else {
            return 0.0;
        };
        let end = last.dcm_error();
        self.samples
            .iter()
            .rev()
            .take_while(|s| s.time >= last.time - window - 1e-9)
            .map(|s| (s.dcm_error() - end).norm())
            .fold(0.0, f64::max)
    }

    /// Ticks that did not run closed-loop on a fresh estimate (fault mode or recovering).
    pub fn open_loop_ticks(&self) -> usize {
        self.samples
            .iter()
            .filter(|s| s.feedback != FeedbackMode::Closed)
            .count()
    }

    /// The samples as CSV ([`CSV_HEADER`], one row per tick).
    pub fn csv(&self) -> String {
        let mut out = String::with_capacity((self.samples.len() + 1) * 420);
        out.push_str(CSV_HEADER);
        out.push('\n');
        for s in &self.samples {
            let v = |out: &mut String, x: &Vec3| {
                let _ = write!(out, ",{:.9},{:.9},{:.9}", x.x, x.y, x.z);
            };
            let _ = write!(
                out,
                "{:.6},{},{}",
                s.time,
                s.state.as_str(),
                s.desired.footstep_index
            );
            v(&mut out, &s.com_position);
            v(&mut out, &s.com_velocity);
            v(&mut out, &s.dcm);
            v(&mut out, &s.desired.dcm);
            v(&mut out, &s.dcm_error());
            v(&mut out, &s.measured_dcm);
            v(&mut out, &s.commanded_vrp);
            v(&mut out, &s.desired.vrp);
            let f = |out: &mut String, x: &Vec3| {
                let _ = write!(out, ",{:.6},{:.6},{:.6}", x.x, x.y, x.z);
            };
            f(&mut out, &s.applied_force);
            f(&mut out, &s.plant_contact_force);
            let _ = writeln!(
                out,
                ",{},{},{}",
                s.feedback.as_str(),
                s.guard.as_str(),
                if s.estimate_rejected {
                    "rejected"
                } else {
                    "used"
                }
            );
        }
        out
    }

    /// Draws the run with [`plot_walk`]: the controller's desired state as the plan, the true
    /// CoM and DCM and the commanded VRP as the executed walk, every 10 ms. Writes `path`
    /// atomically (nothing is left on error).
    pub fn plot(&self, path: &Path, title: &str) -> Result<(), PlotError> {
        let every = ((PLOT_STEP / self.options.dt).round() as usize).max(1);
        let picked = || {
            self.samples
                .iter()
                .enumerate()
                .filter(|(i, _)| i % every == 0 || *i + 1 == self.samples.len())
                .map(|(_, s)| s)
        };
        let planned: Vec<TrajectorySample> = picked().map(|s| s.desired).collect();
        let executed: Vec<ExecutedSample> = picked()
            .map(|s| ExecutedSample {
                time: s.time,
                com_position: s.com_position,
                dcm: s.dcm,
                commanded_vrp: s.commanded_vrp,
            })
            .collect();
        plot_walk(
            path,
            &WalkPlot {
                title,
                footprints: &self.footprints,
                foot_length: self.foot_size.0,
                foot_width: self.foot_size.1,
                planned: &planned,
                executed: Some(&executed),
                feet: &[],
            },
        )
    }
}

/// Writes a vector in millimetres.
fn mm(v: &Vec3) -> String {
    // Adding 0.0 turns −0.0 into 0.0 for printing.
    let v = (v * 1e3).add_scalar(0.0);
    format!("[{:.4}, {:.4}, {:.4}] mm", v.x, v.y, v.z)
}

impl fmt::Display for Simulation {
    /// The summary `dcm_walking simulate` prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = &self.options;
        let a = &self.analysis;
        writeln!(
            f,
            "simulated {:.3} s ({} ticks of {} s): the plan's {:.3} s and {:.3} s standing after it",
            self.duration(),
            self.samples.len(),
            o.dt,
            self.plan_duration,
            o.tail
        )?;
        let lag = o
            .force_lag
            .map_or("none".to_owned(), |k_f| format!("k_f = {k_f} 1/s"));
        writeln!(
            f,
            "plant: m = {} kg, external force [{}, {}, {}] N, force lag {lag}, fed the {} contact force",
            o.mass,
            o.external_force.x,
            o.external_force.y,
            o.external_force.z,
            match o.applied_force {
                AppliedForce::Commanded => "commanded",
                AppliedForce::Contacts => "distributed (sum of the feet's)",
            }
        )?;
        writeln!(
            f,
            "controller: m̂ = {} kg, k_xi = {} 1/s, CoM estimate bias [{}, {}, {}] m",
            o.controller_mass(),
            o.k_xi,
            o.com_bias.x,
            o.com_bias.y,
            o.com_bias.z
        )?;
        let l = &self.estimate_limits;
        writeln!(
            f,
            "input guard: estimates within {:.4} m of the desired CoM, {:.4} m of the support, \
             at most {:.4} m/s (the node's 0.25 m, 0.25 m, 2 m/s widened for the disturbances)",
            l.max_com_error, l.max_support_distance, l.max_com_speed
        )?;
        writeln!(
            f,
            "analysis: {}, largest real part {:.6} 1/s, force-lag bound k_f > {:.6} 1/s",
            a.stability(),
            a.largest_real_part(),
            a.force_lag_bound()
        )?;
        match a.stability() {
            Stability::Stable => writeln!(
                f,
                "predicted static DCM error (P21): {}",
                mm(&self.predicted_static_error())
            )?,
            _ => writeln!(
                f,
                "predicted static DCM error: none (the loop is not stable)"
            )?,
        }
        if let Some(last) = self.last() {
            writeln!(
                f,
                "final DCM error ξ − ξ_d at t = {:.3} s: {} (moved {:.3e} m over the last 1 s)",
                last.time,
                mm(&last.dcm_error()),
                self.error_spread(1.0)
            )?;
        }
        match self.finished_at {
            Some(t) => write!(f, "plan finished at t = {t:.3} s")?,
            None => write!(f, "plan not finished")?,
        }
        write!(
            f,
            "; output-guard interventions {}, estimates rejected {}, ticks not closed-loop {}",
            self.guard_interventions,
            self.estimate_rejections,
            self.open_loop_ticks()
        )
    }
}

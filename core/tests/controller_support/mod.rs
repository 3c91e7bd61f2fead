//! Shared by the controller tests: the example plans and a closed loop of the controller with
//! the point-mass plant at 1 kHz (controller tick, then one plant step under the contact force
//! the feet realise, the sum of the distributed per-foot forces, held constant over the step).

#![allow(dead_code)] // each test binary uses part of it

use dcm_walking_core::contact::SupportPolygon;
use dcm_walking_core::controller::{ComEstimate, Controller, ControllerConfig, Setpoint};
use dcm_walking_core::plan::{Footstep, Plan, SupportMode};
use dcm_walking_core::plant::{splitmix64, ComPlant, PlantParams, PlantState};
use dcm_walking_core::{Feet, Side, Vec3};

/// Control period \[s\] (1 kHz).
pub const DT: f64 = 1e-3;

/// A plan from `config/plans/NAME.yaml`.
pub fn plan(name: &str) -> Plan {
    let path = format!("{}/../config/plans/{name}.yaml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Plan::from_yaml_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The CoM \[m\] at rest over the configured stance: midpoint of the soles, Δz_vrp above.
pub fn standing_com(config: &ControllerConfig) -> Vec3 {
    0.5 * (config.initial_left_foot.position + config.initial_right_foot.position)
        + Vec3::new(0.0, 0.0, config.vrp_height)
}

/// The contact force \[N\], world frame, that the feet realise at a setpoint: the sum of the
/// per-foot forces of its distribution (zero on unloaded feet).
pub fn realised_force(setpoint: &Setpoint) -> Vec3 {
    let d = &setpoint.distribution;
    d.feet.left.world.force + d.feet.right.world.force
}

/// The support polygon of a setpoint's desired phase, computed as the controller does (the
/// loaded feet's contact points on the VHP at the ground under the planned VRP, projected
/// through the desired CoM).
pub fn support(c: &Controller, sp: &Setpoint) -> SupportPolygon {
    let config = c.config();
    let d = &sp.desired;
    SupportPolygon::of_contacts(
        &d.phase,
        &d.feet(),
        &Feet::splat(config.foot),
        &d.com_position,
        d.vrp.z - config.vrp_height,
    )
    .unwrap_or(SupportPolygon::EMPTY)
}

/// Controller and plant in a loop; tick `k` runs at controller time k·DT.
pub struct Loop {
    pub controller: Controller,
    pub plant: ComPlant,
    pub k: u64,
}

impl Loop {
    /// The controller with `config`, the plant with `plant` starting at rest at the standing
    /// CoM of `config`.
    pub fn new(config: ControllerConfig, plant: PlantParams) -> Loop {
        let com = standing_com(&config);
        Loop {
            controller: Controller::new(config).expect("controller config"),
            plant: ComPlant::new(plant, com).expect("plant params"),
            k: 0,
        }
    }

    /// The default controller and an ideal plant of the same mass.
    pub fn ideal() -> Loop {
        let config = ControllerConfig::default();
        let mass = config.mass;
        Loop::new(config, PlantParams::ideal(mass))
    }

    /// Controller time of the next tick \[s\].
    pub fn now(&self) -> f64 {
        self.k as f64 * DT
    }

    /// The plant's current measurement as a controller estimate.
    pub fn estimate(&self) -> ComEstimate {
        ComEstimate::from(self.plant.measurement())
    }

    /// Applies the contact force the feet realise (the sum of the distributed per-foot forces,
    /// not the command: a saturated distribution shows in the motion) for one period.
    pub fn advance(&mut self, setpoint: &Setpoint) {
        let t = self.plant.time();
        self.plant
            .step(t, DT, &realised_force(setpoint))
            .expect("plant step");
        self.k += 1;
    }

    /// One closed-loop period: the true plant state the tick saw, and the tick's setpoint.
    pub fn tick(&mut self) -> (PlantState, Setpoint) {
        let truth = self.plant.true_state();
        let estimate = self.estimate();
        let setpoint = *self.controller.tick(self.now(), Some(&estimate));
        self.advance(&setpoint);
        (truth, setpoint)
    }

    /// Runs `seconds` of closed loop, discarding the output.
    pub fn run(&mut self, seconds: f64) {
        for _ in 0..(seconds / DT).round() as u64 {
            self.tick();
        }
    }
}

/// Uniform in [lo, hi).
pub fn uniform(rng: &mut u64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * (splitmix64(rng) >> 11) as f64 / (1u64 << 53) as f64
}

/// A plan of `footsteps` in `support` mode, every other field the default.
pub fn plan_with(support: SupportMode, footsteps: Vec<Footstep>) -> Plan {
    Plan {
        support,
        footsteps,
        ..Plan::default()
    }
}

/// A straight walk of `steps` random steps from the default stance (feet at y = ±0.1 m).
pub fn random_walk(rng: &mut u64, support: SupportMode, steps: usize) -> Plan {
    let mut footsteps = vec![
        foot(Side::Left, 0.0, 0.1, 0.0, 0.8),
        foot(Side::Right, 0.0, -0.1, 0.0, uniform(rng, 0.6, 0.9)),
    ];
    let mut x = 0.0;
    for k in 0..steps {
        x += uniform(rng, 0.05, 0.3);
        let side = if k % 2 == 0 { Side::Left } else { Side::Right };
        let y = if side == Side::Left { 0.1 } else { -0.1 };
        let last = k + 1 == steps;
        let duration = if last { 0.8 } else { uniform(rng, 0.6, 0.9) };
        footsteps.push(foot(side, x, y, 0.0, duration));
    }
    plan_with(support, footsteps)
}

/// A footstep of `side` at (x, y, 0) \[m\] with `yaw` \[rad\], lasting `duration` \[s\].
pub fn foot(side: Side, x: f64, y: f64, yaw: f64, duration: f64) -> Footstep {
    Footstep {
        side,
        position: Vec3::new(x, y, 0.0),
        yaw,
        duration,
        swing_height: None,
    }
}

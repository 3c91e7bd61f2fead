//! Shared by the controller tests: the example plans and a closed loop of the controller with
//! the point-mass plant at 1 kHz (controller tick, then one plant step under the contact force
//! the feet realise, the sum of the distributed per-foot forces, held constant over the step).

#![allow(dead_code)] // each test binary uses part of it

use dcm_walking_core::controller::{ComEstimate, Controller, ControllerConfig, Setpoint};
use dcm_walking_core::plan::Plan;
use dcm_walking_core::plant::{ComPlant, PlantParams, PlantState};
use dcm_walking_core::Vec3;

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

//! A standing controller that has had one CoM estimate, and its twin: built and ticked
//! identically, except that only the first ([`Twins::subject`]) is offered the fuzzed plan or
//! estimate. What the subject refused must leave it equal to the twin.

use dcm_walking::core::controller::{
    ComEstimate, Controller, ControllerConfig, ControllerState, PlanBuilder, PlanEvent,
    PlanReference, Setpoint,
};
use dcm_walking::core::plan::Plan;
use dcm_walking::core::{TrajectorySample, Vec3};
use dcm_walking::ros::markers::PlanPreview;
use dcm_walking::ros::node::io::replan_lead;
use dcm_walking::ros::node::NodeConfig;

/// Control period \[s\] (the node's default 1 kHz).
pub const DT: f64 = 1e-3;

/// The node's default world frame, required of every plan and estimate.
pub const WORLD: &str = "world";

/// Ticks a walk is followed for after it was accepted.
const WALK_TICKS: u32 = 5;

/// The controller configuration of a node started without parameters.
pub fn config() -> ControllerConfig {
    NodeConfig::default().controller
}

/// The CoM \[m\] at rest over the configured stance: midpoint of the soles, Δz_vrp above.
pub fn standing_com(config: &ControllerConfig) -> Vec3 {
    0.5 * (config.initial_left_foot.position + config.initial_right_foot.position)
        + Vec3::new(0.0, 0.0, config.vrp_height)
}

/// A fresh estimate at rest over the stance, stamped `time`.
pub fn rest_estimate(config: &ControllerConfig, time: f64) -> ComEstimate {
    ComEstimate {
        time,
        com_position: standing_com(config),
        com_velocity: Vec3::zeros(),
    }
}

/// The rest state a controller of `config` stands in after its first estimate at rest: the
/// reference a plan sent while standing is prepared for.
pub fn rest_sample(config: &ControllerConfig) -> TrajectorySample {
    let mut c = Controller::new(config.clone()).expect("the controller of config");
    c.tick(0.0, Some(&rest_estimate(config, 0.0)));
    match c.plan_reference() {
        Ok(PlanReference::Standing { rest }) => rest,
        other => panic!("a standing controller reports {other:?}"),
    }
}

/// Every state of a desired-trajectory sample is finite.
pub fn assert_finite_sample(s: &TrajectorySample, what: &str) {
    for (field, v) in [
        ("com_position", s.com_position),
        ("com_velocity", s.com_velocity),
        ("dcm", s.dcm),
        ("dcm_velocity", s.dcm_velocity),
        ("vrp", s.vrp),
    ] {
        assert!(
            v.iter().all(|c| c.is_finite()),
            "{what}: {field} = {v:?} is not finite"
        );
    }
}

/// Every published quantity of a setpoint (what `OutputLimits::check` requires finite) is
/// finite.
pub fn assert_finite(s: &Setpoint, what: &str) {
    if let Some(field) = super::finite_support::non_finite_field(s) {
        panic!("{what}: setpoint {field} is not finite");
    }
}

/// The plan a controller walks for `plan`: valid with the controller's limits, and its
/// footsteps are the plan's, after the stance the controller prepended to a plan without one.
pub fn check_walked(plan: &Plan, walked: &Plan, config: &ControllerConfig) {
    assert!(
        walked.validate(&config.plan_limits).is_ok() && walked.check_structure().is_ok(),
        "the controller walks an invalid plan: {:?}",
        walked.validate(&config.plan_limits)
    );
    let (n, m) = (plan.footsteps.len(), walked.footsteps.len());
    assert!(
        (m == n || m == n + 2) && walked.footsteps.ends_with(&plan.footsteps),
        "the walk's {m} footsteps do not end with the plan's {n}"
    );
}

/// A controller offered fuzzed input and its twin, in lockstep.
pub struct Twins {
    /// The controller offered the input.
    pub subject: Controller,
    /// The controller that never sees it.
    pub twin: Controller,
    /// Controller time of the next tick \[s\].
    pub now: f64,
    config: ControllerConfig,
}

impl Twins {
    /// Two controllers of [`config`] that ticked once at time 0 with an estimate at rest: both
    /// standing.
    pub fn standing() -> Twins {
        let config = config();
        let build = || {
            let mut c = Controller::new(config.clone()).expect("the default controller");
            c.tick(0.0, Some(&rest_estimate(&config, 0.0)));
            assert_eq!(c.state(), ControllerState::Standing);
            c
        };
        let subject = build();
        let twin = build();
        Twins {
            subject,
            twin,
            now: DT,
            config,
        }
    }

    /// The configuration of both.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Ticks both at [`Twins::now`], the subject with `subject_estimate`, the twin with
    /// `twin_estimate`; returns copies of their setpoints and advances the clock.
    pub fn tick(
        &mut self,
        subject_estimate: Option<&ComEstimate>,
        twin_estimate: Option<&ComEstimate>,
    ) -> (Setpoint, Setpoint) {
        let s = *self.subject.tick(self.now, subject_estimate);
        let t = *self.twin.tick(self.now, twin_estimate);
        self.now += DT;
        (s, t)
    }

    /// Ticks both with the same fresh estimate at rest.
    pub fn tick_fresh(&mut self) -> (Setpoint, Setpoint) {
        let e = rest_estimate(&self.config, self.now);
        self.tick(Some(&e), Some(&e))
    }

    /// The subject, which refused something (`why`), is indistinguishable from the twin: same
    /// state, same standing reference, and on the next tick the same plan events (none from
    /// the refusal) and the same setpoint, field for field.
    pub fn assert_unchanged(&mut self, why: &dyn std::fmt::Display) {
        assert_eq!(
            self.subject.state(),
            self.twin.state(),
            "refused ({why}) but the state changed"
        );
        assert_eq!(
            self.subject.plan_reference(),
            self.twin.plan_reference(),
            "refused ({why}) but the plan reference changed"
        );
        let (s, t) = self.tick_fresh();
        assert_eq!(
            s.events, t.events,
            "refused ({why}) but the next tick's events differ from the twin's"
        );
        assert_eq!(
            format!("{s:?}"),
            format!("{t:?}"),
            "refused ({why}) but the next setpoint differs from the twin's"
        );
    }

    /// The subject accepted `plan` as plan `plan_id`: it walks it (the walk's plan is valid
    /// and ends with the plan's footsteps: all of them, or after the stance it prepended),
    /// reports it started, and its setpoints over the next ticks are finite.
    pub fn assert_walking(&mut self, plan: &Plan, plan_id: u32) {
        assert_eq!(self.subject.state(), ControllerState::Walking);
        assert_eq!(self.subject.walk().plan_id(), plan_id);
        check_walked(plan, self.subject.walk().plan(), &self.config);
        let mut events = Vec::new();
        for k in 0..WALK_TICKS {
            let (s, _) = self.tick_fresh();
            assert_finite(&s, "walking");
            assert_eq!(s.plan_id, plan_id);
            if k == 0 {
                assert_eq!(
                    s.events.iter().next(),
                    Some(PlanEvent::Started { plan_id }),
                    "the first tick reports the start"
                );
            }
            events.extend(s.events.iter());
        }
        // Nothing else, but the end of a walk shorter than these ticks.
        let started = PlanEvent::Started { plan_id };
        let finished = PlanEvent::Finished { plan_id };
        assert!(
            events == [started] || events == [started, finished],
            "{events:?}"
        );
    }

    /// Offers `plan` (id `plan_id`) with [`Controller::submit_plan`] at [`Twins::now`] and
    /// checks the outcome: accepted → walking ([`Twins::assert_walking`]), refused → unchanged
    /// ([`Twins::assert_unchanged`]). Returns whether it was accepted.
    pub fn submit(&mut self, plan: &Plan, plan_id: u32) -> bool {
        match self.subject.submit_plan(plan, plan_id, self.now) {
            Ok(()) => {
                self.assert_walking(plan, plan_id);
                true
            }
            Err(e) => {
                assert!(!e.to_string().is_empty());
                self.assert_unchanged(&e);
                false
            }
        }
    }

    /// Offers `plan` the node's way: [`PlanBuilder::prepare`] on the receiving thread for the
    /// reference the loop reports (switch time [`replan_lead`] ahead), the markers preview of the prepared plan
    /// ([`PlanPreview::of_prepared`], made before the hand-over), then [`Controller::accept`] on
    /// the loop; checks the outcome as [`Twins::submit`] does. Returns the preview (`None`:
    /// not prepared) and whether the plan was accepted.
    pub fn prepare_and_accept(&mut self, plan: &Plan, plan_id: u32) -> (Option<PlanPreview>, bool) {
        let mut builder = PlanBuilder::new(&self.config).expect("the default builder");
        let reference = self
            .subject
            .plan_reference()
            .expect("a standing controller takes plans");
        let switch = self.now + replan_lead(NodeConfig::default().rate);
        let mut prepared = match builder.prepare(plan, plan_id, &reference, switch) {
            Ok(p) => p,
            Err(e) => {
                self.assert_unchanged(&e);
                return (None, false);
            }
        };
        assert_eq!(prepared.plan_id(), plan_id);
        let walked = prepared.walk().plan();
        check_walked(plan, walked, &self.config);
        let preview = PlanPreview::of_prepared(&prepared);
        assert_eq!(
            preview.footholds.len(),
            walked.footsteps.len(),
            "the preview's footholds are not the walk's"
        );
        let accepted = match self.subject.accept(&mut prepared, self.now) {
            Ok(()) => {
                self.assert_walking(plan, plan_id);
                true
            }
            Err(e) => {
                self.assert_unchanged(&e);
                false
            }
        };
        builder.recycle(prepared);
        (Some(preview), accepted)
    }
}

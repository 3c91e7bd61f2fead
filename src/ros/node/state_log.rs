//! Log lines (and so `/rosout` lines, [`crate::ros::rosout`]) for the controller's state
//! changes and faults, from the setpoints the publishing thread receives: the loop itself
//! never logs.

use crate::core::controller::{ControllerState, GuardAction, Setpoint};
use crate::core::guard::FeedbackMode;

/// The last state and fault mode seen, to log their changes.
#[derive(Clone, Copy, Debug, Default)]
pub struct StateLog {
    last: Option<(ControllerState, FeedbackMode, bool)>,
}

impl StateLog {
    /// Logs what changed since the previous setpoint: the controller state, the fault mode
    /// (estimate stale → DCM feedback fading out; fresh again → fading back in; closed loop),
    /// and when the output guard starts or stops holding the last safe setpoint.
    pub fn observe(&mut self, s: &Setpoint) {
        let held = s.guard == GuardAction::Held;
        let now = (s.state, s.feedback, held);
        let Some((state, feedback, was_held)) = self.last.replace(now) else {
            log::info!("first CoM estimate: controller {}", s.state.as_str());
            return;
        };
        if state != s.state {
            log::info!(
                "controller {} -> {} (plan {})",
                state.as_str(),
                s.state.as_str(),
                s.plan_id
            );
        }
        if feedback != s.feedback {
            match s.feedback {
                FeedbackMode::Fault => log::error!(
                    "fault: the CoM estimate is {:.3} s old (stale); DCM feedback fading out",
                    s.estimate_age
                ),
                FeedbackMode::Recovering => {
                    log::warn!("CoM estimates fresh again; DCM feedback fading back in");
                }
                FeedbackMode::Closed => log::info!("DCM feedback closed again"),
            }
        }
        if held != was_held {
            if held {
                log::error!(
                    "fault: the output guard refused every setpoint; holding the last safe one"
                );
            } else {
                log::warn!("the output guard passes setpoints again");
            }
        }
    }
}

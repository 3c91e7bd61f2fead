//! Every enumeration a message carries as a `u8`, in one place: the controller's and the
//! plan's types ⇄ the `*_` constants of the messages ([`super::msg`], mirroring `msg/*.msg`
//! and `diagnostic_msgs`).
//!
//! | type | message field | constants |
//! | --- | --- | --- |
//! | [`Side`] | `Footstep.side`, `Setpoint.transfer_from` | `Footstep::SIDE_*` ([`msg::side`]) |
//! | [`FootContact`] | `FootWrench.contact` | `FootWrench::CONTACT_*` |
//! | [`SupportMode`] | `FootstepPlan.support` | `FootstepPlan::SUPPORT_*` |
//! | [`StartMode`] | `FootstepPlan.start` | `FootstepPlan::START_*` |
//! | [`EndingMode`] | `FootstepPlan.ending` | `FootstepPlan::ENDING_*` |
//! | [`StanceForm`] | `FootstepPlan.stance` | `FootstepPlan::STANCE_*` |
//! | [`ControllerState`] | `Setpoint.state` | `Setpoint::STATE_*` (out only) |
//! | [`FeedbackMode`] | `Setpoint.feedback` | `Setpoint::FEEDBACK_*` (out only) |
//! | [`GuardAction`] | `Setpoint.guard` | `Setpoint::GUARD_*` (out only) |
//! | [`Level`] | `DiagnosticStatus.level` | `DiagnosticStatus::{OK, WARN, ERROR}` (out only) |
//!
//! `*_to_u8` is total; `*_from_u8` refuses a value no constant has with a [`MsgFieldError`]
//! naming the field, never a panic.

use crate::core::controller::{ControllerState, GuardAction};
use crate::core::guard::FeedbackMode;
use crate::core::health::Level;
use crate::core::plan::{EndingMode, StanceForm, StartMode, SupportMode};
use crate::core::types::{FootContact, Side};

use super::msg::{self, side, DiagnosticStatus, FootWrench, FootstepPlan, MsgFieldError};

/// The wire value of a foot side.
pub fn side_to_u8(s: Side) -> u8 {
    match s {
        Side::Left => side::LEFT,
        Side::Right => side::RIGHT,
    }
}

/// The foot side of a wire value, or an error naming `field`.
pub fn side_from_u8(value: u8, field: &str) -> Result<Side, MsgFieldError> {
    match value {
        side::LEFT => Ok(Side::Left),
        side::RIGHT => Ok(Side::Right),
        _ => Err(MsgFieldError::new(
            field,
            value,
            "must be SIDE_LEFT (0) or SIDE_RIGHT (1)",
        )),
    }
}

/// Wire value of a foot contact state (`FootWrench.CONTACT_*`).
pub fn contact_to_u8(c: FootContact) -> u8 {
    match c {
        FootContact::Swing => FootWrench::CONTACT_SWING,
        FootContact::Flat => FootWrench::CONTACT_FLAT,
        FootContact::Heel => FootWrench::CONTACT_HEEL,
        FootContact::Toe => FootWrench::CONTACT_TOE,
    }
}

/// The foot contact state of a wire value, or an error naming `field`.
pub fn contact_from_u8(value: u8, field: &str) -> Result<FootContact, MsgFieldError> {
    match value {
        FootWrench::CONTACT_SWING => Ok(FootContact::Swing),
        FootWrench::CONTACT_FLAT => Ok(FootContact::Flat),
        FootWrench::CONTACT_HEEL => Ok(FootContact::Heel),
        FootWrench::CONTACT_TOE => Ok(FootContact::Toe),
        _ => Err(MsgFieldError::new(
            field,
            value,
            "must be a CONTACT_* constant (0..=3)",
        )),
    }
}

/// The support mode of `FootstepPlan.support`, or an error naming the field.
pub fn support_from_u8(value: u8) -> Result<SupportMode, MsgFieldError> {
    match value {
        FootstepPlan::SUPPORT_SINGLE => Ok(SupportMode::Single),
        FootstepPlan::SUPPORT_DOUBLE => Ok(SupportMode::Double),
        FootstepPlan::SUPPORT_HEEL_TO_TOE => Ok(SupportMode::HeelToToe),
        _ => Err(MsgFieldError::new(
            "support",
            value,
            "must be SUPPORT_SINGLE (0), SUPPORT_DOUBLE (1) or SUPPORT_HEEL_TO_TOE (2)",
        )),
    }
}

/// The `FootstepPlan.support` value of a support mode.
pub fn support_to_u8(mode: SupportMode) -> u8 {
    match mode {
        SupportMode::Single => FootstepPlan::SUPPORT_SINGLE,
        SupportMode::Double => FootstepPlan::SUPPORT_DOUBLE,
        SupportMode::HeelToToe => FootstepPlan::SUPPORT_HEEL_TO_TOE,
    }
}

/// The start mode of `FootstepPlan.start`, or an error naming the field.
pub fn start_from_u8(value: u8) -> Result<StartMode, MsgFieldError> {
    match value {
        FootstepPlan::START_REST => Ok(StartMode::Rest),
        FootstepPlan::START_SEED => Ok(StartMode::Seed),
        _ => Err(MsgFieldError::new(
            "start",
            value,
            "must be START_REST (0) or START_SEED (1)",
        )),
    }
}

/// The `FootstepPlan.start` value of a start mode.
pub fn start_to_u8(mode: StartMode) -> u8 {
    match mode {
        StartMode::Rest => FootstepPlan::START_REST,
        StartMode::Seed => FootstepPlan::START_SEED,
    }
}

/// The ending mode of `FootstepPlan.ending`, or an error naming the field.
pub fn ending_from_u8(value: u8) -> Result<EndingMode, MsgFieldError> {
    match value {
        FootstepPlan::ENDING_BETWEEN_FEET => Ok(EndingMode::BetweenFeet),
        FootstepPlan::ENDING_LAST_FOOT => Ok(EndingMode::LastFoot),
        _ => Err(MsgFieldError::new(
            "ending",
            value,
            "must be ENDING_BETWEEN_FEET (0) or ENDING_LAST_FOOT (1)",
        )),
    }
}

/// The `FootstepPlan.ending` value of an ending mode.
pub fn ending_to_u8(mode: EndingMode) -> u8 {
    match mode {
        EndingMode::BetweenFeet => FootstepPlan::ENDING_BETWEEN_FEET,
        EndingMode::LastFoot => FootstepPlan::ENDING_LAST_FOOT,
    }
}

/// The stance form of `FootstepPlan.stance`, or an error naming the field.
pub fn stance_from_u8(value: u8) -> Result<StanceForm, MsgFieldError> {
    match value {
        FootstepPlan::STANCE_INCLUDED => Ok(StanceForm::Included),
        FootstepPlan::STANCE_CURRENT => Ok(StanceForm::Current),
        _ => Err(MsgFieldError::new(
            "stance",
            value,
            "must be STANCE_INCLUDED (0) or STANCE_CURRENT (1)",
        )),
    }
}

/// The `FootstepPlan.stance` value of a stance form.
pub fn stance_to_u8(form: StanceForm) -> u8 {
    match form {
        StanceForm::Included => FootstepPlan::STANCE_INCLUDED,
        StanceForm::Current => FootstepPlan::STANCE_CURRENT,
    }
}

/// The `Setpoint.state` value of a controller state.
pub fn state_to_u8(state: ControllerState) -> u8 {
    match state {
        ControllerState::WaitingForEstimate => msg::Setpoint::STATE_WAITING_FOR_ESTIMATE,
        ControllerState::Standing => msg::Setpoint::STATE_STANDING,
        ControllerState::Walking => msg::Setpoint::STATE_WALKING,
    }
}

/// The `Setpoint.feedback` value of a fault mode.
pub fn feedback_to_u8(mode: FeedbackMode) -> u8 {
    match mode {
        FeedbackMode::Closed => msg::Setpoint::FEEDBACK_CLOSED,
        FeedbackMode::Fault => msg::Setpoint::FEEDBACK_FAULT,
        FeedbackMode::Recovering => msg::Setpoint::FEEDBACK_RECOVERING,
    }
}

/// The `Setpoint.guard` value of what the output guard did.
pub fn guard_to_u8(action: GuardAction) -> u8 {
    match action {
        GuardAction::Passed => msg::Setpoint::GUARD_PASSED,
        GuardAction::Clamped => msg::Setpoint::GUARD_CLAMPED,
        GuardAction::FeedForward => msg::Setpoint::GUARD_FEED_FORWARD,
        GuardAction::Held => msg::Setpoint::GUARD_HELD,
    }
}

/// The `DiagnosticStatus.level` of a health level.
pub fn level_to_u8(level: Level) -> u8 {
    match level {
        Level::Ok => DiagnosticStatus::OK,
        Level::Warn => DiagnosticStatus::WARN,
        Level::Error => DiagnosticStatus::ERROR,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every table with a reverse maps each variant to a constant and back, and refuses a
    /// value no constant has (naming the field); the one-way tables give distinct constants.
    #[test]
    fn enum_constants_round_trip_and_reject_unknown_values() {
        for s in [Side::Left, Side::Right] {
            assert_eq!(side_from_u8(side_to_u8(s), "side").unwrap(), s);
        }
        let e = side_from_u8(7, "footsteps[0].side").unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("footsteps[0].side", "7")
        );
        for c in [
            FootContact::Swing,
            FootContact::Flat,
            FootContact::Heel,
            FootContact::Toe,
        ] {
            assert_eq!(contact_from_u8(contact_to_u8(c), "c").unwrap(), c);
        }
        assert!(contact_from_u8(4, "c").is_err());
        for m in [
            SupportMode::Single,
            SupportMode::Double,
            SupportMode::HeelToToe,
        ] {
            assert_eq!(support_from_u8(support_to_u8(m)), Ok(m));
        }
        for m in [StartMode::Rest, StartMode::Seed] {
            assert_eq!(start_from_u8(start_to_u8(m)), Ok(m));
        }
        for m in [EndingMode::BetweenFeet, EndingMode::LastFoot] {
            assert_eq!(ending_from_u8(ending_to_u8(m)), Ok(m));
        }
        for f in [StanceForm::Included, StanceForm::Current] {
            assert_eq!(stance_from_u8(stance_to_u8(f)), Ok(f));
        }
        for (e, field) in [
            (support_from_u8(3).unwrap_err(), "support"),
            (start_from_u8(2).unwrap_err(), "start"),
            (ending_from_u8(2).unwrap_err(), "ending"),
            (stance_from_u8(2).unwrap_err(), "stance"),
        ] {
            assert_eq!(e.field, field);
        }
        let distinct = |codes: &[u8]| {
            let mut sorted = codes.to_vec();
            sorted.sort_unstable();
            sorted.dedup();
            sorted.len() == codes.len()
        };
        assert!(distinct(&[
            state_to_u8(ControllerState::WaitingForEstimate),
            state_to_u8(ControllerState::Standing),
            state_to_u8(ControllerState::Walking),
        ]));
        assert!(distinct(&[
            feedback_to_u8(FeedbackMode::Closed),
            feedback_to_u8(FeedbackMode::Fault),
            feedback_to_u8(FeedbackMode::Recovering),
        ]));
        assert!(distinct(&[
            guard_to_u8(GuardAction::Passed),
            guard_to_u8(GuardAction::Clamped),
            guard_to_u8(GuardAction::FeedForward),
            guard_to_u8(GuardAction::Held),
        ]));
        assert!(distinct(&[
            level_to_u8(Level::Ok),
            level_to_u8(Level::Warn),
            level_to_u8(Level::Error),
        ]));
    }
}

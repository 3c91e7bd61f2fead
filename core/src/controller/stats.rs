//! The controller's counters, in one `Copy` struct ([`ControllerStats`]) that the node's
//! snapshot, its final report, its diagnostics and health rules, `simulate` and `bench` all
//! carry whole.

use crate::contact::DistributorStats;
use crate::guard::EstimateRejections;

/// What the controller counted since it was made (every field is monotonic: a count since
/// construction, except the distributor's `last_status` / `last_iterations`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerStats {
    /// Contact distributor: the paths the ticks took (closed form, active set, QP), QP calls,
    /// failures and fallbacks.
    pub distribution: DistributorStats,
    /// Ticks whose contact request the distributor refused (nothing was sent to the feet).
    pub distribution_errors: u64,
    /// Ticks that ran on a stale estimate (older than
    /// [`ControllerConfig::max_estimate_age`](super::ControllerConfig::max_estimate_age)).
    pub stale_ticks: u64,
    /// Estimates the input guard rejected, by reason.
    pub estimate_rejections: EstimateRejections,
    /// Setpoints the output guard replaced (clamped, feed-forward or held).
    pub guard_interventions: u64,
    /// Of those, setpoints for which the last safe one was repeated.
    pub guard_holds: u64,
    /// Times the fault mode was entered (the estimate went stale).
    pub faults: u64,
    /// Times it was left again (feedback faded back in).
    pub recoveries: u64,
    /// Ticks on which the CoM state seen (the fresh estimate, or one the input guard refused
    /// as too far from the plan or the support) had a DCM error that no VRP in the support
    /// can reduce ([`crate::guard::dcm_error_beyond_support`]).
    pub beyond_support_ticks: u64,
}

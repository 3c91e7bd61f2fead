//! The DDS watchdog: a process whose DDS layer has died says so and stops.
//!
//! RustDDS runs two threads per participant: `dp_event_loop` (all sending and receiving) and
//! discovery (matching with peers). Each ends on an error it cannot go on from (it logs it)
//! and nothing restarts it; the process would go on ticking deaf and mute. The watchdog
//! thread asks the participant every [`WATCH_PERIOD`] whether one of them has ended
//! (`DomainParticipant::ended_event_loop`, a function of the vendored RustDDS, see
//! `vendor/README.md`). When one has, it logs an error (which also goes to `/rosout` when
//! the thread has a [`RosoutHandle`](super::rosout::RosoutHandle) attached; it reaches peers
//! only while `dp_event_loop` still runs, i.e. when discovery ended) and sets the shutdown
//! flag, and the executable exits with status 1 so that `launch` (`respawn`) or a supervisor
//! starts it again. From the end of a loop to the flag: at most one period.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rustdds::DomainParticipant;

/// How often the watchdog looks at the DDS threads.
pub const WATCH_PERIOD: Duration = Duration::from_millis(100);

/// A DDS thread of the process ended while the participant lives.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the DDS {thread} thread has ended (its error is logged above): this process can no longer \
     send or receive as it should, so it stops (exit status 1) to be restarted"
)]
pub struct DdsThreadEnded {
    /// Which thread: `dp_event_loop` or `discovery`.
    pub thread: &'static str,
}

/// Watches one participant's threads.
pub struct DdsWatchdog {
    participant: DomainParticipant,
}

impl std::fmt::Debug for DdsWatchdog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DdsWatchdog").finish_non_exhaustive()
    }
}

impl DdsWatchdog {
    /// Watches the participant of `context`.
    pub fn new(context: &ros2_client::Context) -> DdsWatchdog {
        DdsWatchdog {
            participant: context.domain_participant(),
        }
    }

    /// Whether both DDS threads still run.
    pub fn check(&self) -> Result<(), DdsThreadEnded> {
        match self.participant.ended_event_loop() {
            None => Ok(()),
            Some(thread) => Err(DdsThreadEnded { thread }),
        }
    }

    /// Checks every [`WATCH_PERIOD`] until `stop` is set (then `Ok`) or a DDS thread has
    /// ended: then logs the error, sets `shutdown` and returns it.
    pub fn watch(&self, stop: &AtomicBool, shutdown: &AtomicBool) -> Result<(), DdsThreadEnded> {
        while !stop.load(Ordering::Relaxed) {
            if let Err(e) = self.check() {
                log::error!("{e}");
                shutdown.store(true, Ordering::Relaxed);
                return Err(e);
            }
            std::thread::sleep(WATCH_PERIOD);
        }
        Ok(())
    }
}

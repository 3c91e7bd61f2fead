//! A fixed-rate loop with absolute deadlines (`ros2-client` has no timers).
//!
//! Tick k is due at `start + k·period`, so the rate does not drift with the time each tick
//! takes. A tick that starts after its successor's deadline has passed is an overrun: the
//! missed deadlines are skipped (counted in [`RateStats::missed_ticks`]), keeping the phase, so
//! the loop never bursts to catch up.

use std::time::{Duration, Instant};

/// Lowest and highest accepted loop rates \[Hz\].
pub const RATE_RANGE_HZ: (f64, f64) = (1.0, 10_000.0);

/// The loop rate is outside [`RATE_RANGE_HZ`] or not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("loop rate {rate_hz} Hz is invalid: expected a finite value in [{}, {}] Hz", RATE_RANGE_HZ.0, RATE_RANGE_HZ.1)]
pub struct RateError {
    /// The rejected rate \[Hz\].
    pub rate_hz: f64,
}

/// Timing of one tick, returned by [`FixedRate::wait`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    /// Index k of the tick (0 for the first); skipped ticks leave gaps.
    pub index: u64,
    /// When the tick was due, `start + index·period`.
    pub deadline: Instant,
    /// How late the wait returned after the deadline.
    pub lateness: Duration,
    /// Deadlines skipped before this tick (an overrun when > 0).
    pub skipped: u64,
}

/// Counters of a [`FixedRate`] loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RateStats {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that began after the next tick's deadline (the previous tick ran too long or the
    /// thread was descheduled).
    pub overruns: u64,
    /// Deadlines skipped because of overruns.
    pub missed_ticks: u64,
    /// Largest lateness seen.
    pub max_lateness: Duration,
}

/// A loop clock that ticks at a fixed rate with absolute deadlines.
#[derive(Clone, Debug)]
pub struct FixedRate {
    period: Duration,
    start: Instant,
    next_index: u64,
    stats: RateStats,
}

impl FixedRate {
    /// A clock at `rate_hz` \[Hz\] whose first tick is due now.
    pub fn new(rate_hz: f64) -> Result<FixedRate, RateError> {
        FixedRate::starting_at(rate_hz, Instant::now())
    }

    /// A clock at `rate_hz` \[Hz\] whose first tick is due at `start`.
    pub fn starting_at(rate_hz: f64, start: Instant) -> Result<FixedRate, RateError> {
        if !rate_hz.is_finite() || rate_hz < RATE_RANGE_HZ.0 || rate_hz > RATE_RANGE_HZ.1 {
            return Err(RateError { rate_hz });
        }
        Ok(FixedRate {
            period: Duration::from_secs_f64(1.0 / rate_hz),
            start,
            next_index: 0,
            stats: RateStats::default(),
        })
    }

    /// The tick period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// When tick `index` is due.
    pub fn deadline(&self, index: u64) -> Instant {
        // In integer nanoseconds (Duration only multiplies by u32).
        let whole = self.period.as_nanos().saturating_mul(u128::from(index));
        let nanos = u64::try_from(whole).unwrap_or(u64::MAX);
        self.start + Duration::from_nanos(nanos)
    }

    /// Sleeps until the next deadline and returns that tick. If the next deadline and at least
    /// one after it have already passed, the passed ones are skipped (counted as missed) and
    /// the latest passed one is returned at once, with its lateness.
    pub fn wait(&mut self) -> Tick {
        let now = Instant::now();
        let missed_before = self.stats.missed_ticks;
        let (index, deadline) = self.next_due(now);
        if deadline > now {
            std::thread::sleep(deadline - now);
        }
        let lateness = Instant::now().saturating_duration_since(deadline);
        self.stats.max_lateness = self.stats.max_lateness.max(lateness);
        Tick {
            index,
            deadline,
            lateness,
            skipped: self.stats.missed_ticks - missed_before,
        }
    }

    /// The tick to run when the clock reads `now`: the next one, or, if its deadline and at
    /// least one after it have passed, the most recent passed one (the older ones are skipped
    /// and counted). Counts the tick; does not sleep, so the tests can drive it with any
    /// clock readings.
    fn next_due(&mut self, now: Instant) -> (u64, Instant) {
        let mut index = self.next_index;
        let mut deadline = self.deadline(index);
        if now >= deadline {
            // Skip every deadline that has passed except the most recent one.
            let behind = now.duration_since(deadline).as_nanos() / self.period.as_nanos().max(1);
            let skip = u64::try_from(behind).unwrap_or(u64::MAX);
            if skip > 0 {
                self.stats.overruns += 1;
                self.stats.missed_ticks += skip;
                index = index.saturating_add(skip);
                deadline = self.deadline(index);
            }
        }
        self.stats.ticks += 1;
        self.next_index = index.saturating_add(1);
        (index, deadline)
    }

    /// The counters so far.
    pub fn stats(&self) -> RateStats {
        self.stats
    }

    /// Moves every later deadline by `nanos` \[ns\] (later when positive): the phase
    /// correction of a [`PhaseLock`]. The period is unchanged.
    pub fn shift(&mut self, nanos: i64) {
        let by = Duration::from_nanos(nanos.unsigned_abs());
        self.start = if nanos >= 0 {
            self.start + by
        } else {
            self.start.checked_sub(by).unwrap_or(self.start)
        };
    }
}

/// A [`PhaseLock`] lead that is not shorter than the loop period (or not finite).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "estimate_lead {lead} s is invalid: expected 0 (off) or less than the loop period {period} s"
)]
pub struct PhaseLockError {
    /// The lead asked for \[s\].
    pub lead: f64,
    /// The loop period \[s\].
    pub period: f64,
}

/// Locks the loop's phase onto the arrivals of the CoM estimates, so each tick starts `lead`
/// after the newest estimate was received: the estimate every tick uses is then
/// `lead` + transport old, whatever the phase of the estimator's own clock (without it the
/// age is anywhere in one loop period, set by when the two processes started).
///
/// After each tick that used a newly received estimate, the phase error
/// e = wrap(deadline − received − lead) into [−T/2, T/2) (T the period) moves the later
/// deadlines by −[`PHASE_LOCK_GAIN`]·e, at most [`PHASE_LOCK_MAX_STEP`]·T per tick: a
/// first-order loop that settles in some 50 ticks from the worst phase and passes a fraction
/// `PHASE_LOCK_GAIN` of the arrival jitter into the tick times. The rate stays T on average;
/// a tick may be up to 1 % longer or shorter while the lock moves. An estimator at an integer
/// fraction of the loop rate locks the same way (one tick in n follows each estimate); at
/// other rates the corrections pull both ways and the lock only dithers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseLock {
    period: i64,
    lead: i64,
    max_step: i64,
}

/// Fraction of the phase error corrected per tick.
pub const PHASE_LOCK_GAIN: f64 = 0.1;

/// Largest correction per tick, as a fraction of the period.
pub const PHASE_LOCK_MAX_STEP: f64 = 0.01;

impl PhaseLock {
    /// The lock for a loop of `period` \[s\] at `lead` \[s\] after the estimates;
    /// `None` when `lead` is 0 (the loop keeps the phase it started with). Errors unless
    /// 0 ≤ lead < period.
    pub fn new(period: f64, lead: f64) -> Result<Option<PhaseLock>, PhaseLockError> {
        if !(lead.is_finite() && period.is_finite() && lead >= 0.0 && lead < period) {
            return Err(PhaseLockError { lead, period });
        }
        if lead == 0.0 {
            return Ok(None);
        }
        let period = (period * 1e9).round() as i64;
        Ok(Some(PhaseLock {
            period,
            lead: (lead * 1e9).round() as i64,
            max_step: ((period as f64 * PHASE_LOCK_MAX_STEP).round() as i64).max(1),
        }))
    }

    /// The shift \[ns\] of the later deadlines ([`FixedRate::shift`]) after a tick due at
    /// `deadline` that used an estimate received at `received`.
    pub fn correction(&self, deadline: Instant, received: Instant) -> i64 {
        let ahead = match deadline.checked_duration_since(received) {
            Some(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
            None => -i64::try_from((received - deadline).as_nanos()).unwrap_or(i64::MAX),
        };
        let half = self.period / 2;
        let error =
            (ahead.saturating_sub(self.lead).saturating_add(half)).rem_euclid(self.period) - half;
        let step = (-(error as f64) * PHASE_LOCK_GAIN).round() as i64;
        step.clamp(-self.max_step, self.max_step)
    }
}

/// Why [`set_realtime_priority`] left the thread's scheduling as it was.
#[derive(Debug, thiserror::Error)]
pub enum PriorityError {
    /// The priority is outside the `SCHED_FIFO` range 1..=99.
    #[error("priority {priority} is outside 1..=99")]
    OutOfRange {
        /// The priority asked for.
        priority: u8,
    },
    /// The system refused the policy (usually a missing `CAP_SYS_NICE` or rtprio limit).
    #[error(transparent)]
    Refused(std::io::Error),
}

/// Puts the calling thread under the real-time policy `SCHED_FIFO` with `priority` (1–99,
/// as ros2_control does for its loop), so a busy machine delays the control loop less.
/// Usually needs root or `CAP_SYS_NICE` (or an rtprio limit); the error says why it failed.
pub fn set_realtime_priority(priority: u8) -> Result<(), PriorityError> {
    if !(1..=99).contains(&priority) {
        return Err(PriorityError::OutOfRange { priority });
    }
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: pthread_self() is the calling thread and `param` is a valid sched_param.
    let code =
        unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if code == 0 {
        Ok(())
    } else {
        Err(PriorityError::Refused(std::io::Error::from_raw_os_error(
            code,
        )))
    }
}

/// Locks every current and future page of the process in memory (`mlockall`), so the loop
/// never waits for a page fault. Needs root or `CAP_IPC_LOCK` (or a large `RLIMIT_MEMLOCK`).
pub fn lock_memory() -> Result<(), std::io::Error> {
    // SAFETY: mlockall takes flags only and has no memory-safety preconditions.
    let code = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if code == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Sets the calling thread's timer slack to `nanoseconds` (Linux `PR_SET_TIMERSLACK`; the
/// default 50 µs lets every sleep end up to 50 µs late).
pub fn set_timer_slack(nanoseconds: u64) -> Result<(), std::io::Error> {
    let slack = libc::c_ulong::try_from(nanoseconds.max(1)).unwrap_or(libc::c_ulong::MAX);
    // SAFETY: PR_SET_TIMERSLACK takes an integer argument and affects only this thread.
    let code = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack, 0, 0, 0) };
    if code == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn realtime_priority_is_range_checked_and_applied_or_refused_with_a_reason() {
        assert!(matches!(
            set_realtime_priority(0),
            Err(PriorityError::OutOfRange { priority: 0 })
        ));
        assert!(matches!(
            set_realtime_priority(100),
            Err(PriorityError::OutOfRange { priority: 100 })
        ));
        // On a thread of its own: it ends right after, whatever the outcome.
        let outcome = std::thread::spawn(|| {
            let result = set_realtime_priority(10);
            let mut policy = 0;
            let mut param = libc::sched_param { sched_priority: 0 };
            // SAFETY: valid out-pointers for the calling thread.
            unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
            (result, policy, param.sched_priority)
        })
        .join()
        .unwrap();
        match outcome {
            (Ok(()), policy, priority) => {
                assert_eq!((policy, priority), (libc::SCHED_FIFO, 10));
            }
            (Err(why), policy, _) => {
                assert!(matches!(why, PriorityError::Refused(_)), "{why:?}");
                assert!(why.to_string().to_lowercase().contains("permit"), "{why}");
                assert_ne!(policy, libc::SCHED_FIFO);
            }
        }
    }
    use super::*;

    #[test]
    fn rejects_bad_rates() {
        for r in [0.0, -5.0, 0.5, 1e5, f64::NAN, f64::INFINITY] {
            assert!(FixedRate::new(r).is_err(), "{r}");
        }
        assert_eq!(
            FixedRate::new(1000.0).unwrap().period(),
            Duration::from_millis(1)
        );
    }

    #[test]
    fn deadlines_are_absolute() {
        let t0 = Instant::now();
        let r = FixedRate::starting_at(250.0, t0).unwrap();
        assert_eq!(r.deadline(0), t0);
        assert_eq!(r.deadline(1000), t0 + Duration::from_secs(4));
    }

    #[test]
    fn keeps_the_phase_and_skips_after_an_overrun() {
        // Driven with chosen clock readings: no timing luck involved.
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut r = FixedRate::starting_at(500.0, t0).unwrap(); // 2 ms
                                                                // On time or early: the next tick, due on its grid point.
        assert_eq!(r.next_due(t0), (0, t0));
        assert_eq!(r.next_due(t0 + ms(1)), (1, t0 + ms(2)));
        // Late by less than a period: still the next tick, no overrun.
        assert_eq!(r.next_due(t0 + ms(5)), (2, t0 + ms(4)));
        assert_eq!(r.stats().overruns, 0);
        // Stalled until 17 ms: ticks 3..=7 (due 6..=14 ms) are skipped, tick 8 (16 ms) runs.
        assert_eq!(r.next_due(t0 + ms(17)), (8, t0 + ms(16)));
        let stats = r.stats();
        assert_eq!((stats.ticks, stats.overruns, stats.missed_ticks), (4, 1, 5));
        // Exactly on a later deadline: that one runs, the one before is skipped.
        assert_eq!(r.next_due(t0 + ms(20)), (10, t0 + ms(20)));
        assert_eq!((r.stats().overruns, r.stats().missed_ticks), (2, 6));
        // And then it is back on its grid.
        assert_eq!(r.next_due(t0 + ms(20)), (11, t0 + ms(22)));
    }

    #[test]
    fn phase_lock_checks_its_lead_and_corrects_towards_it() {
        assert_eq!(PhaseLock::new(1e-3, 0.0), Ok(None));
        for lead in [-1e-6, 1e-3, 2e-3] {
            assert_eq!(
                PhaseLock::new(1e-3, lead),
                Err(PhaseLockError { lead, period: 1e-3 })
            );
        }
        assert!(PhaseLock::new(1e-3, f64::NAN).is_err());
        let lock = PhaseLock::new(1e-3, 200e-6).unwrap().unwrap();
        let t = Instant::now() + Duration::from_secs(1);
        let us = Duration::from_micros;
        // Received exactly `lead` before the deadline: locked.
        assert_eq!(lock.correction(t, t - us(200)), 0);
        // 300 µs before: 100 µs too early, so the next ticks come 10 µs earlier.
        assert_eq!(lock.correction(t, t - us(300)), -10_000);
        // 150 µs before: 50 µs too late, 5 µs later.
        assert_eq!(lock.correction(t, t - us(150)), 5_000);
        // Large errors are limited to 1 % of the period, in the shorter direction: 900 µs
        // before is 300 µs short of the lead that the next estimate (100 µs after) gives.
        assert_eq!(lock.correction(t, t - us(600)), -10_000);
        assert_eq!(lock.correction(t, t - us(900)), 10_000);
        // Received after the deadline (while the tick was late): later ticks.
        assert_eq!(lock.correction(t, t + us(20)), 10_000);
    }

    /// Ticks of a 1 kHz loop under `lock`, each using the newest of `arrivals` received before
    /// it starts and corrected after it when that one is new (as the node's loop does):
    /// the lead (deadline − receipt) of every tick with a new estimate \[ns\], and the clock.
    fn locked_ticks(lock: &PhaseLock, arrivals: &[Instant], ticks: usize) -> (Vec<i64>, FixedRate) {
        let mut rate = FixedRate::starting_at(1000.0, arrivals[0]).unwrap();
        let mut leads = Vec::new();
        let mut used = None;
        for _ in 0..ticks {
            let (_, deadline) = rate.next_due(rate.deadline(rate.next_index));
            let newest = arrivals.iter().rposition(|&a| a <= deadline);
            if newest.is_some() && newest != used {
                used = newest;
                let received = arrivals[newest.unwrap_or(0)];
                leads.push(deadline.duration_since(received).as_nanos() as i64);
                rate.shift(lock.correction(deadline, received));
            }
        }
        (leads, rate)
    }

    /// Receipts every `every` ns from `phase` ns after `t0`, ±30 µs of jitter.
    fn arrivals(t0: Instant, phase: i64, every: i64, count: i64) -> Vec<Instant> {
        let mut seed = 12345u64;
        (0..count)
            .map(|k| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let jitter = ((seed >> 33) % 60_001) as i64 - 30_000;
                t0 + Duration::from_nanos((phase + k * every + jitter) as u64)
            })
            .collect()
    }

    #[test]
    fn phase_lock_settles_on_a_jittery_estimate_stream_of_another_phase() {
        // Estimates every 1 ms at 0.73 ms into the loop's grid.
        let lock = PhaseLock::new(1e-3, 200e-6).unwrap().unwrap();
        let t0 = Instant::now();
        let (leads, rate) = locked_ticks(&lock, &arrivals(t0, 730_000, 1_000_000, 3000), 2900);
        // Settled after 100 ticks: the lead within the jitter of its target.
        let settled = &leads[100..];
        let mean = settled.iter().sum::<i64>() / settled.len() as i64;
        assert!((mean - 200_000).abs() < 5_000, "mean lead {mean} ns");
        assert!(
            settled.iter().all(|&l| (l - 200_000).abs() < 50_000),
            "leads {:?}",
            &settled[..20]
        );
        // The rate is kept: 2900 ticks span 2900 periods within the corrections' bound.
        let span = rate.deadline(rate.next_index).duration_since(t0).as_nanos() as i64;
        assert!((span - 2_900_000_000i64).abs() < 1_000_000, "{span}");
    }

    #[test]
    fn phase_lock_follows_slower_estimators_and_keeps_the_rate() {
        let lock = PhaseLock::new(1e-3, 200e-6).unwrap().unwrap();
        let t0 = Instant::now();
        // 500 Hz, an integer fraction: every other tick starts 200 µs after an estimate.
        let (leads, _) = locked_ticks(&lock, &arrivals(t0, 410_000, 2_000_000, 2000), 3900);
        let settled = &leads[100..];
        assert!(
            settled.iter().all(|&l| (l - 200_000).abs() < 50_000),
            "leads {:?}",
            &settled[..20]
        );
        // 300 Hz, not a fraction: the estimates cannot all be met and the corrections pull
        // both ways, so the lock only dithers and the loop keeps its rate: 0.28 ms over 3.9 s
        // measured, against 39 ms if every tick moved the most it may (1 % of a period).
        let (_, rate) = locked_ticks(&lock, &arrivals(t0, 410_000, 3_333_333, 1200), 3900);
        let span = rate.deadline(rate.next_index).duration_since(t0).as_nanos() as i64;
        assert!((span - 3_900_000_000i64).abs() < 3_900_000, "{span}");
    }

    #[test]
    fn wait_never_returns_before_the_deadline() {
        // Only what holds however the thread is scheduled: no early return, indices increase,
        // counts add up (skips depend on the load, so their number is not asserted).
        let mut r = FixedRate::new(1000.0).unwrap();
        let mut last = None;
        for _ in 0..5 {
            let tick = r.wait();
            assert!(Instant::now() >= tick.deadline);
            assert_eq!(tick.deadline, r.deadline(tick.index));
            assert!(
                last.is_none_or(|l| tick.index > l),
                "{last:?} then {}",
                tick.index
            );
            last = Some(tick.index);
        }
        let stats = r.stats();
        assert_eq!(stats.ticks, 5);
        assert_eq!(last, Some(4 + stats.missed_ticks));
    }
}

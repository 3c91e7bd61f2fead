//! Point-mass CoM plant for the mock estimator: m ẍ = F_contact + m **g** + ΔF + pushes, with an
//! optional first-order lag of the contact force (2.27), and a measurement that is biased, noisy
//! and delayed as a real estimator's would be.
//!
//! * Integration is exact for a contact-force command held constant over a step (zero-order
//!   hold, as a fixed-rate controller applies it): the step is split at push start and end
//!   times, and over each piece the force is constant (no lag) or an exponential towards the
//!   command (lag), both of which integrate in closed form.
//! * The lagged contact force starts at (0, 0, m g), the force that holds the robot at rest.
//! * Measurements: position and velocity plus a constant bias plus zero-mean Gaussian noise
//!   from an own seeded generator (splitmix64 and Box–Muller; the same seed gives the same
//!   stream), taken at the end of every step, then delayed by a fixed time through a ring
//!   buffer allocated in the constructor. [`ComPlant::measurement`] returns the newest sample
//!   taken at or before `time − delay`.
//! * No ground contact constraint: the node commands the vertical force as well.
//!
//! World frame, z up, SI units.

use thiserror::Error;

use super::check::{finite, finite_vec, non_negative, positive, InvalidValue};
use super::types::{gravity_vector, Vec3, GRAVITY};

/// Time tolerance \[s\] for matching step start times and delayed sample times.
const TIME_TOLERANCE: f64 = 1e-9;

/// Largest delay ring buffer \[samples\] the constructor accepts (about 56 MB).
pub const MAX_DELAY_SAMPLES: usize = 1_000_000;

/// A push: a constant force on the CoM over a time interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// Force on the CoM \[N\], world frame.
    pub force: Vec3,
    /// Start time \[s\] on the plant's clock (which starts at 0).
    pub start: f64,
    /// Duration \[s\], > 0. The push acts on [start, start + duration).
    pub duration: f64,
}

/// Parameters of the plant and its measurement, validated by [`ComPlant::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlantParams {
    /// True robot mass m \[kg\]; > 0. A mass mismatch is this value differing from the
    /// controller's m̂.
    pub mass: f64,
    /// Contact-force lag rate k_f [1/s] of (2.27), Ḟ = −k_f (F − F_cmd); `None` applies the
    /// command at once. > 0 when given.
    pub force_lag: Option<f64>,
    /// Constant unknown external force ΔF on the CoM \[N\], world frame (2.25).
    pub external_force: Vec3,
    /// Pushes, applied in addition to `external_force` (they may overlap).
    pub pushes: Vec<Push>,
    /// Constant CoM position measurement bias Δx \[m\], world frame (2.21).
    pub position_bias: Vec3,
    /// Constant CoM velocity measurement bias Δẋ [m/s], world frame.
    pub velocity_bias: Vec3,
    /// Standard deviation of the position noise per axis \[m\]; ≥ 0.
    pub noise_std_position: f64,
    /// Standard deviation of the velocity noise per axis [m/s]; ≥ 0.
    pub noise_std_velocity: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// Publication delay \[s\]; ≥ 0. The measurement at time t is the sample taken at t − delay.
    pub delay: f64,
    /// Smallest step \[s\] [`ComPlant::step`] accepts; > 0. Sizes the delay buffer.
    pub min_step: f64,
    /// Largest step \[s\] [`ComPlant::step`] accepts; ≥ `min_step`.
    pub max_step: f64,
}

impl PlantParams {
    /// A plant of the given mass \[kg\] with no disturbances, no lag, no noise, no delay, and
    /// steps from 1 µs to 0.1 s.
    pub fn ideal(mass: f64) -> PlantParams {
        PlantParams {
            mass,
            force_lag: None,
            external_force: Vec3::zeros(),
            pushes: Vec::new(),
            position_bias: Vec3::zeros(),
            velocity_bias: Vec3::zeros(),
            noise_std_position: 0.0,
            noise_std_velocity: 0.0,
            seed: 0,
            delay: 0.0,
            min_step: 1e-6,
            max_step: 0.1,
        }
    }
}

/// Invalid plant parameters or step inputs: the field and its value. On error nothing changes.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PlantError {
    /// A parameter or step argument is not finite, or not > 0 or ≥ 0 where it must be (its
    /// name is the field of [`PlantParams`] or the argument of [`ComPlant::new`],
    /// [`ComPlant::in_motion`],
    /// [`ComPlant::step`] or [`ComPlant::reset`]).
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A push has a non-finite start or force, or a duration that is not finite and > 0.
    #[error("push {index}: {invalid}")]
    InvalidPush {
        /// Index into [`PlantParams::pushes`].
        index: usize,
        /// The field of [`Push`] (`start`, `duration` or `force`) and its value.
        invalid: InvalidValue,
    },
    /// `min_step` exceeds `max_step`.
    #[error("plant `min_step` ({min_step} s) exceeds `max_step` ({max_step} s)")]
    StepBounds {
        /// The smallest step \[s\].
        min_step: f64,
        /// The largest step \[s\].
        max_step: f64,
    },
    /// The delay buffer would exceed [`MAX_DELAY_SAMPLES`].
    #[error("plant `delay` {delay} s over `min_step` {min_step} s needs {samples} buffered samples (max {MAX_DELAY_SAMPLES})")]
    DelayTooLong {
        /// The delay \[s\].
        delay: f64,
        /// The smallest step \[s\].
        min_step: f64,
        /// Samples the buffer would need.
        samples: f64,
    },
    /// A step size outside [`PlantParams::min_step`, `PlantParams::max_step`].
    #[error("plant step `dt` = {dt} s is outside [{min_step}, {max_step}] s")]
    StepOutOfRange {
        /// The offending step \[s\].
        dt: f64,
        /// The smallest step \[s\].
        min_step: f64,
        /// The largest step \[s\].
        max_step: f64,
    },
    /// The step start time is not the plant's current time.
    #[error("plant step starts at t = {got} s but the plant is at {expected} s")]
    TimeMismatch {
        /// The plant's time \[s\].
        expected: f64,
        /// The `t` passed \[s\].
        got: f64,
    },
}

/// The true simulated state. World frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Time on the plant's clock \[s\].
    pub time: f64,
    /// CoM position x \[m\].
    pub com_position: Vec3,
    /// CoM velocity ẋ [m/s].
    pub com_velocity: Vec3,
    /// Contact force the feet apply now \[N\] (after the lag, if any).
    pub contact_force: Vec3,
}

/// What the estimator publishes: biased, noisy, delayed. World frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComMeasurement {
    /// Time at which the measured state was true \[s\] (plant clock): the sample time, i.e. the
    /// current time minus the delay (or 0 before the delay has elapsed).
    pub time: f64,
    /// Measured CoM position x̂ \[m\].
    pub com_position: Vec3,
    /// Measured CoM velocity x̂̇ [m/s].
    pub com_velocity: Vec3,
}

/// One step of the splitmix64 generator (Steele, Lea and Flood 2014): advances `state` and
/// returns the next 64 pseudo-random bits. The same seed gives the same stream on every
/// platform; good enough for noise and test inputs, not for cryptography.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// [`splitmix64`] generator with Box–Muller normals.
#[derive(Clone, Copy, Debug, PartialEq)]
struct NoiseSource {
    state: u64,
}

impl NoiseSource {
    fn next_u64(&mut self) -> u64 {
        splitmix64(&mut self.state)
    }

    /// Two independent standard normal numbers (Box–Muller).
    fn normal_pair(&mut self) -> (f64, f64) {
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        let u1 = ((self.next_u64() >> 11) + 1) as f64 * SCALE; // (0, 1]
        let u2 = (self.next_u64() >> 11) as f64 * SCALE; // [0, 1)
        let r = (-2.0 * u1.ln()).sqrt();
        let theta = 2.0 * std::f64::consts::PI * u2;
        (r * theta.cos(), r * theta.sin())
    }

    /// Two vectors of three independent standard normal numbers each.
    fn normal_vectors(&mut self) -> (Vec3, Vec3) {
        let (a, b) = self.normal_pair();
        let (c, d) = self.normal_pair();
        let (e, f) = self.normal_pair();
        (Vec3::new(a, b, c), Vec3::new(d, e, f))
    }
}

/// (1 − e^{−a})/a for a ≥ 0, accurate near 0.
fn phi1(a: f64) -> f64 {
    if a < 1e-12 {
        1.0 - 0.5 * a
    } else {
        -(-a).exp_m1() / a
    }
}

/// (a − (1 − e^{−a}))/a² for a ≥ 0, accurate near 0: below 0.1 the series
/// Σ (−a)ⁿ/(n + 2)! to n = 11 (truncation < 1e-20), above it the direct form.
fn phi2(a: f64) -> f64 {
    if a < 0.1 {
        // Terms t_n = (−a)ⁿ/(n + 2)!, from t_0 = 1/2.
        let mut term = 0.5;
        let mut sum = 0.0;
        for n in 0..12u32 {
            sum += term;
            term *= -a / f64::from(n + 3);
        }
        sum
    } else {
        (a + (-a).exp_m1()) / (a * a)
    }
}

/// The point-mass CoM simulator.
#[derive(Clone, Debug)]
pub struct ComPlant {
    params: PlantParams,
    state: PlantState,
    noise: NoiseSource,
    /// Ring buffer of measurement samples, oldest at `head`; length fixed at construction.
    samples: Vec<ComMeasurement>,
    head: usize,
    len: usize,
}

impl ComPlant {
    /// Validates the parameters and the initial CoM position \[m\] and builds a plant at rest
    /// there at time 0, with the first measurement sample taken.
    pub fn new(params: PlantParams, initial_com: Vec3) -> Result<ComPlant, PlantError> {
        ComPlant::in_motion(params, initial_com, Vec3::zeros())
    }

    /// As [`ComPlant::new`], with the CoM moving at `initial_velocity` \[m/s\] (world frame)
    /// at time 0: a plant (an estimator) started where a walking robot really is. The contact
    /// force starts at (0, 0, m g), as at rest. A non-finite velocity is an error.
    pub fn in_motion(
        params: PlantParams,
        initial_com: Vec3,
        initial_velocity: Vec3,
    ) -> Result<ComPlant, PlantError> {
        positive("mass", params.mass)?;
        if let Some(k_f) = params.force_lag {
            positive("force_lag", k_f)?;
        }
        finite_vec("external_force", &params.external_force)?;
        for (index, push) in params.pushes.iter().enumerate() {
            finite("start", push.start)
                .and(positive("duration", push.duration))
                .and(finite_vec("force", &push.force))
                .map_err(|invalid| PlantError::InvalidPush { index, invalid })?;
        }
        finite_vec("position_bias", &params.position_bias)?;
        finite_vec("velocity_bias", &params.velocity_bias)?;
        non_negative("noise_std_position", params.noise_std_position)?;
        non_negative("noise_std_velocity", params.noise_std_velocity)?;
        non_negative("delay", params.delay)?;
        positive("min_step", params.min_step)?;
        positive("max_step", params.max_step)?;
        if params.min_step > params.max_step {
            return Err(PlantError::StepBounds {
                min_step: params.min_step,
                max_step: params.max_step,
            });
        }
        finite_vec("initial_com", &initial_com)?;
        finite_vec("initial_velocity", &initial_velocity)?;
        // Samples newer than t − delay, at most floor(delay/min_step) + 1, plus the one at or
        // before it, plus slack for rounding.
        let samples = (params.delay / params.min_step).ceil() + 3.0;
        if samples > MAX_DELAY_SAMPLES as f64 {
            return Err(PlantError::DelayTooLong {
                delay: params.delay,
                min_step: params.min_step,
                samples,
            });
        }
        let blank = ComMeasurement {
            time: 0.0,
            com_position: initial_com,
            com_velocity: initial_velocity,
        };
        let mut plant = ComPlant {
            state: PlantState {
                com_velocity: initial_velocity,
                ..Self::rest_state(&params, initial_com)
            },
            noise: NoiseSource { state: params.seed },
            samples: vec![blank; samples as usize],
            head: 0,
            len: 0,
            params,
        };
        plant.record_sample();
        Ok(plant)
    }

    /// At rest at `com` at time 0, the contact force holding the weight.
    fn rest_state(params: &PlantParams, com: Vec3) -> PlantState {
        PlantState {
            time: 0.0,
            com_position: com,
            com_velocity: Vec3::zeros(),
            contact_force: Vec3::new(0.0, 0.0, params.mass * GRAVITY),
        }
    }

    /// Back to the state right after [`ComPlant::new`] with this CoM position \[m\]: at rest,
    /// time 0, noise generator re-seeded, delay buffer holding one fresh sample. A non-finite
    /// position is an error and changes nothing.
    pub fn reset(&mut self, com: Vec3) -> Result<(), PlantError> {
        finite_vec("com", &com)?;
        self.state = Self::rest_state(&self.params, com);
        self.noise = NoiseSource {
            state: self.params.seed,
        };
        self.head = 0;
        self.len = 0;
        self.record_sample();
        Ok(())
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Current time on the plant's clock \[s\].
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// The true state (no bias, noise or delay).
    pub fn true_state(&self) -> PlantState {
        self.state
    }

    /// Sum of the external force and the pushes active at time `t` \[N\] (push intervals are
    /// half-open, [start, start + duration)).
    pub fn disturbance_force(&self, t: f64) -> Vec3 {
        self.params
            .pushes
            .iter()
            .filter(|p| p.start <= t && t < p.start + p.duration)
            .fold(self.params.external_force, |sum, p| sum + p.force)
    }

    /// Advances the plant from time `t` \[s\] (which must be [`ComPlant::time`] within
    /// 1e-9 · max(1, |t|) s) by `dt` \[s\], with the contact-force command \[N\] (world frame)
    /// held constant over the step; then takes a measurement sample. No allocation. On error
    /// nothing changes.
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        commanded_contact_force: &Vec3,
    ) -> Result<(), PlantError> {
        finite("t", t)?;
        finite("dt", dt)?;
        let (min_step, max_step) = (self.params.min_step, self.params.max_step);
        if dt < min_step * (1.0 - 1e-9) || dt > max_step {
            return Err(PlantError::StepOutOfRange {
                dt,
                min_step,
                max_step,
            });
        }
        if (t - self.state.time).abs() > TIME_TOLERANCE * t.abs().max(1.0) {
            return Err(PlantError::TimeMismatch {
                expected: self.state.time,
                got: t,
            });
        }
        finite_vec("commanded_contact_force", commanded_contact_force)?;

        let end = t + dt;
        let mut now = t;
        while now < end {
            // The next push boundary inside (now, end), if any.
            let next = self
                .params
                .pushes
                .iter()
                .flat_map(|p| [p.start, p.start + p.duration])
                .filter(|&b| b > now && b < end)
                .fold(end, f64::min);
            let disturbance = self.disturbance_force(0.5 * (now + next));
            self.integrate(next - now, commanded_contact_force, &disturbance);
            now = next;
        }
        self.state.time = end;
        self.record_sample();
        Ok(())
    }

    /// Exact integration over `h` \[s\] with the command and the disturbance constant.
    fn integrate(&mut self, h: f64, command: &Vec3, disturbance: &Vec3) {
        let m = self.params.mass;
        let x0 = self.state.com_position;
        let v0 = self.state.com_velocity;
        // Constant part of the acceleration: command, gravity, disturbance.
        let accel = (command + disturbance) / m + gravity_vector();
        match self.params.force_lag {
            None => {
                self.state.com_position = x0 + v0 * h + accel * (0.5 * h * h);
                self.state.com_velocity = v0 + accel * h;
                self.state.contact_force = *command;
            }
            Some(k_f) => {
                // (2.27): F(s) = F_cmd + (F_0 − F_cmd) e^{−k_f s}.
                let a = k_f * h;
                let gap = self.state.contact_force - command;
                let gap_accel = gap / m;
                self.state.com_position =
                    x0 + v0 * h + accel * (0.5 * h * h) + gap_accel * (h * h * phi2(a));
                self.state.com_velocity = v0 + accel * h + gap_accel * (h * phi1(a));
                self.state.contact_force = command + gap * (-a).exp();
            }
        }
    }

    /// Takes a measurement of the current true state into the delay buffer, and drops the
    /// samples no longer needed.
    fn record_sample(&mut self) {
        let (noise_p, noise_v) = self.noise.normal_vectors();
        let sample = ComMeasurement {
            time: self.state.time,
            com_position: self.state.com_position
                + self.params.position_bias
                + noise_p * self.params.noise_std_position,
            com_velocity: self.state.com_velocity
                + self.params.velocity_bias
                + noise_v * self.params.noise_std_velocity,
        };
        let cap = self.samples.len();
        if cap == 0 {
            return;
        }
        if self.len == cap {
            // Cannot happen with steps ≥ min_step; keep the newest samples if it does.
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        if let Some(slot) = self.samples.get_mut((self.head + self.len) % cap) {
            *slot = sample;
            self.len += 1;
        }
        // Keep the newest sample at or before t − delay, and everything after it.
        let target = self.state.time - self.params.delay + TIME_TOLERANCE;
        while self.len >= 2 {
            let second = self.samples.get((self.head + 1) % cap).map(|s| s.time);
            match second {
                Some(time) if time <= target => {
                    self.head = (self.head + 1) % cap;
                    self.len -= 1;
                }
                _ => break,
            }
        }
    }

    /// The measurement the estimator publishes now: the newest sample taken at or before
    /// `time − delay` (the first sample, at time 0, before the delay has elapsed), with bias
    /// and noise.
    pub fn measurement(&self) -> ComMeasurement {
        // After `record_sample` the oldest sample kept is exactly that one.
        self.samples
            .get(self.head)
            .copied()
            .unwrap_or(ComMeasurement {
                time: self.state.time,
                com_position: self.state.com_position,
                com_velocity: self.state.com_velocity,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference series Σ (−a)^n / (n + k)! · k!/… with many terms: φ₁ = Σ (−a)^n/(n+1)!,
    /// φ₂ = Σ (−a)^n/(n+2)!.
    fn series(a: f64, offset: u32) -> f64 {
        let mut term = 1.0;
        for k in 1..=offset {
            term /= f64::from(k);
        }
        let mut sum = 0.0;
        for n in 0..30u32 {
            sum += term;
            term *= -a / f64::from(n + offset + 1);
        }
        sum
    }

    #[test]
    fn phi_functions_are_accurate_near_zero_and_beyond() {
        for a in [
            0.0, 1e-9, 1e-6, 1e-4, 9.99e-4, 1.001e-3, 0.01, 0.1, 0.5, 2.0,
        ] {
            assert!((phi1(a) - series(a, 1)).abs() < 1e-15, "phi1({a})");
            assert!(
                (phi2(a) - series(a, 2)).abs() < 1e-14,
                "phi2({a}): {} vs {}",
                phi2(a),
                series(a, 2)
            );
        }
        for a in [5.0, 30.0] {
            assert!((phi1(a) - (1.0 - (-a).exp()) / a).abs() < 1e-15);
            assert!((phi2(a) - (a - 1.0 + (-a).exp()) / (a * a)).abs() < 1e-15);
        }
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut n = NoiseSource { state: 42 };
        let count = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..count {
            let (a, b) = n.normal_pair();
            sum += a + b;
            sq += a * a + b * b;
        }
        let mean = sum / f64::from(2 * count);
        let var = sq / f64::from(2 * count) - mean * mean;
        // Derived statistical bounds (seeded, deterministic): over 2n = 40 000 standard
        // normals the mean has the standard error 1/√(2n) = 0.005 (0.03 is 6 of them) and the
        // sample variance √(2/(2n)) = 0.007 (0.03 is 4.2 of them).
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.03, "var {var}");
    }
}

//! The mock estimator: simulates the CoM under the contact force the node commands (plus
//! gravity and the disturbances of [`MockConfig`]) and publishes the state it "estimates".
//!
//! * Subscribes `/dcm/contact_wrench` (`geometry_msgs/WrenchStamped`, the node's total
//!   contact-force setpoint; only the force is used, the torque is ignored: the plant is a point
//!   mass) best effort, keep last 1, and applies the newest command, held constant until the
//!   next tick (zero-order hold, as the node applies it).
//! * Publishes `/dcm/com_state` (`dcm_walking/ComState`) at [`MockConfig::rate`] on a
//!   [`FixedRate`] clock: one state per tick, reliable and never blocking
//!   ([`stream_publisher_qos`]); a full send window drops the sample and counts it.
//! * The plant is [`ComPlant`] (m ẍ = F_contact + m **g** + ΔF + pushes, optional force lag
//!   (2.27), bias, seeded noise and a delay in the measurement). Its clock is the seconds since
//!   the mock started (the first tick is t = 0); tick k is at t = k / rate, taken from the
//!   tick's absolute deadline, not from when the thread woke, so the simulated time does not
//!   jitter. Pushes are on that clock.
//! * Before the first command the plant holds the CoM with (0, 0, m g) (the true mass m), the
//!   force its lag state starts at, so the CoM stays put until the node speaks.
//! * The header stamp of a published state is the time at which the measured state was true
//!   (the sample time, i.e. minus the delay) as ROS time from the system clock: the wall-clock
//!   time at which the mock started plus the plant time of the sample. `frame_id` is
//!   [`MockConfig::world_frame`].
//!
//! * Its parameters are declared in [`MOCK_PARAMETERS`]; a second thread runs the node's
//!   ros2-client `Spinner` and its parameter services ([`crate::ros::param_server`]; every
//!   parameter is read-only, sets are refused with the reason) and logs to `/rosout`.
//!
//! A command with a non-finite force is ignored (the previous command stays) and counted in
//! [`MockReport::commands_rejected`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::core::plant::{ComMeasurement, ComPlant, PlantError, PlantParams, Push};
use crate::core::types::{Vec3, GRAVITY};

use crate::ros::args::{ArgsError, ParamValue, Parameters};
use crate::ros::context::{dds_context, new_node_with, ContextError, DdsConfig};
use crate::ros::msg::{ComState, Header, Time, WrenchStamped};
use crate::ros::param_decl::{
    self, Access, Checked, DefaultValue, Length, Param, ParamDecl, ParamKind, Range,
};
use crate::ros::param_server::{
    refuse_all, serve_with_spinner, ParamServer, ParamServerError, ParamStore,
};
use crate::ros::qos::{
    create_publisher, create_subscription, latest_only_subscription_qos, stream_publisher_qos,
    CountingPublisher, EndpointError, SendOutcome,
};
use crate::ros::rate::{FixedRate, RateError, RATE_RANGE_HZ};
use crate::ros::rosout::{logger_name, RosoutHandle};
use crate::ros::topics;
use crate::ros::watchdog::{DdsThreadEnded, DdsWatchdog};
use ros2_client::{NodeOptions, Subscription};

/// Default node base name of the mock estimator.
pub const DEFAULT_NODE_NAME: &str = "mock_estimator";

/// How a `double[]` row reads and writes its value in [`MockConfig`].
type VectorAccess = (fn(&MockConfig) -> Vec<f64>, fn(&mut MockConfig, &[f64]));

const fn vector(
    name: &'static str,
    unit: &'static str,
    default: &'static [f64],
    length: Length,
    (min, max): (f64, f64),
    description: &'static str,
    (get, set): VectorAccess,
) -> Param<MockConfig> {
    Param {
        decl: ParamDecl {
            name,
            kind: ParamKind::DoubleArray,
            unit,
            default: DefaultValue::DoubleArray(default),
            range: Range::Double { min, max },
            length,
            description,
            read_only: true,
            from_robot: false,
        },
        access: Access::DoubleArray { get, set },
    }
}

/// `[x, y, z]` of a vector.
fn components(v: &Vec3) -> Vec<f64> {
    vec![v.x, v.y, v.z]
}

/// Sets `v` from `[x, y, z]`; another length changes nothing (the declaration's length check
/// refuses it first).
fn set_components(v: &mut Vec3, values: &[f64]) {
    if let [x, y, z] = *values {
        *v = Vec3::new(x, y, z);
    }
}

/// Sets one column of the pushes (`push_forces` \[N\] 3 values a push, `push_starts` \[s\],
/// `push_durations` \[s\]): the pushes become `values.len() / per_push` many, those added
/// with zero force, start and duration. [`MockConfig::from_parameters`] checks first that
/// the three columns agree.
fn set_pushes(
    config: &mut MockConfig,
    values: &[f64],
    per_push: usize,
    set: fn(&mut Push, &[f64]),
) {
    let pushes = &mut config.plant.pushes;
    let zero = Push {
        force: Vec3::zeros(),
        start: 0.0,
        duration: 0.0,
    };
    pushes.resize(values.len() / per_push, zero);
    for (push, v) in pushes.iter_mut().zip(values.chunks_exact(per_push)) {
        set(push, v);
    }
}

const COMPONENTS: (f64, f64) = (-COMPONENT_MAX, COMPONENT_MAX);
const ZERO3: &[f64] = &[0.0, 0.0, 0.0];

/// `world_frame`: an empty one is refused as [`MockError::EmptyFrame`].
pub const WORLD_FRAME: Param<MockConfig> = param_decl::world_frame(
    "frame_id of the published states",
    |c| &c.world_frame,
    |c, s| c.world_frame = s.to_owned(),
);

/// `push_forces`: 3 values a push, as many pushes as `push_starts` and `push_durations`.
pub const PUSH_FORCES: Param<MockConfig> = vector(
    "push_forces",
    "N",
    &[],
    Length::MultipleOf(3),
    COMPONENTS,
    "pushes: 3 force components per push",
    (
        |c| {
            c.plant
                .pushes
                .iter()
                .flat_map(|p| [p.force.x, p.force.y, p.force.z])
                .collect()
        },
        |c, v| set_pushes(c, v, 3, |p, f| set_components(&mut p.force, f)),
    ),
);

/// `push_starts`: one value a push.
pub const PUSH_STARTS: Param<MockConfig> = vector(
    "push_starts",
    "s",
    &[],
    Length::Any,
    (0.0, COMPONENT_MAX),
    "pushes: start time of each (plant clock)",
    (
        |c| c.plant.pushes.iter().map(|p| p.start).collect(),
        |c, v| set_pushes(c, v, 1, |p, s| p.start = s[0]),
    ),
);

/// `push_durations`: one value a push, each > 0.
pub const PUSH_DURATIONS: Param<MockConfig> = vector(
    "push_durations",
    "s",
    &[],
    Length::Any,
    (0.0, COMPONENT_MAX),
    "pushes: duration of each (> 0)",
    (
        |c| c.plant.pushes.iter().map(|p| p.duration).collect(),
        |c, v| set_pushes(c, v, 1, |p, d| p.duration = d[0]),
    ),
);

/// `use_sim_time`: `true` is refused as [`MockError::SimTime`]; not stored.
pub const USE_SIM_TIME: Param<MockConfig> =
    param_decl::use_sim_time("accepted for launch files; the mock runs on the system clock");

/// Every parameter of the mock estimator: the one table that
/// [`MockConfig::from_parameters`], [`MockConfig::default`], its parameter services,
/// `--help`, the tables of docs/interfaces.md and `config/dcm_walking.yaml` come from. All are read-only: the plant
/// is built once at start.
pub const MOCK_PARAMETERS: &[Param<MockConfig>] = &[
    param_decl::read_only_double(
        "rate",
        "Hz",
        1000.0,
        RATE_RANGE_HZ,
        "simulation and publication rate",
        (|c| c.rate, MockConfig::set_rate),
    ),
    WORLD_FRAME,
    param_decl::read_only_double(
        "mass",
        "kg",
        36.0,
        MASS_RANGE_KG,
        "true plant mass m (differ from the node's m̂ to test a mass error)",
        (|c| c.plant.mass, |c, x| c.plant.mass = x),
    ),
    vector(
        "initial_com",
        "m",
        &[0.0, 0.0, 0.8],
        Length::Exactly(3),
        COMPONENTS,
        "initial CoM position",
        (
            |c| components(&c.initial_com),
            |c, v| set_components(&mut c.initial_com, v),
        ),
    ),
    vector(
        "initial_com_velocity",
        "m/s",
        ZERO3,
        Length::Exactly(3),
        COMPONENTS,
        "initial CoM velocity (a restarted estimator: where the robot really is)",
        (
            |c| components(&c.initial_com_velocity),
            |c, v| set_components(&mut c.initial_com_velocity, v),
        ),
    ),
    vector(
        "external_force",
        "N",
        ZERO3,
        Length::Exactly(3),
        COMPONENTS,
        "constant unknown external force ΔF on the CoM (2.25)",
        (
            |c| components(&c.plant.external_force),
            |c, v| set_components(&mut c.plant.external_force, v),
        ),
    ),
    PUSH_FORCES,
    PUSH_STARTS,
    PUSH_DURATIONS,
    vector(
        "position_bias",
        "m",
        ZERO3,
        Length::Exactly(3),
        COMPONENTS,
        "constant CoM position measurement bias Δx (2.21)",
        (
            |c| components(&c.plant.position_bias),
            |c, v| set_components(&mut c.plant.position_bias, v),
        ),
    ),
    vector(
        "velocity_bias",
        "m/s",
        ZERO3,
        Length::Exactly(3),
        COMPONENTS,
        "constant CoM velocity measurement bias",
        (
            |c| components(&c.plant.velocity_bias),
            |c, v| set_components(&mut c.plant.velocity_bias, v),
        ),
    ),
    param_decl::read_only_double(
        "noise_std_position",
        "m",
        0.0,
        (0.0, NOISE_STD_MAX),
        "white position measurement noise, standard deviation per axis",
        (
            |c| c.plant.noise_std_position,
            |c, x| c.plant.noise_std_position = x,
        ),
    ),
    param_decl::read_only_double(
        "noise_std_velocity",
        "m/s",
        0.0,
        (0.0, NOISE_STD_MAX),
        "white velocity measurement noise, standard deviation per axis",
        (
            |c| c.plant.noise_std_velocity,
            |c, x| c.plant.noise_std_velocity = x,
        ),
    ),
    Param {
        decl: ParamDecl {
            name: "seed",
            kind: ParamKind::Integer,
            unit: "",
            default: DefaultValue::Integer(0),
            range: Range::Integer {
                min: 0,
                max: i64::MAX,
            },
            length: Length::Any,
            description: "seed of the measurement noise",
            read_only: true,
            from_robot: false,
        },
        access: Access::Integer {
            get: |c| i64::try_from(c.plant.seed).unwrap_or(i64::MAX),
            set: |c, i| c.plant.seed = u64::try_from(i).unwrap_or(0),
        },
    },
    param_decl::read_only_double(
        "force_lag",
        "1/s",
        0.0,
        FORCE_LAG_RANGE,
        "contact-force lag rate k_f of (2.27); 0: the command acts at once",
        (
            |c| c.plant.force_lag.unwrap_or(0.0),
            // k_f = 0 means no lag; anything else is passed on for the plant to check.
            |c, x| c.plant.force_lag = (x != 0.0).then_some(x),
        ),
    ),
    param_decl::read_only_double(
        "delay",
        "s",
        0.0,
        DELAY_RANGE_S,
        "publication delay: the state published at t is the one true at t − delay",
        (|c| c.plant.delay, |c, x| c.plant.delay = x),
    ),
    USE_SIM_TIME,
];

/// Accepted true plant mass m \[kg\].
pub const MASS_RANGE_KG: (f64, f64) = (1e-3, 1e5);
/// Accepted force lag rate k_f \[1/s\] of (2.27) (0 = no lag).
pub const FORCE_LAG_RANGE: (f64, f64) = (0.0, 1e6);
/// Accepted publication delay \[s\].
pub const DELAY_RANGE_S: (f64, f64) = (0.0, 10.0);
/// Accepted noise standard deviations (position \[m\], velocity \[m/s\]).
pub const NOISE_STD_MAX: f64 = 10.0;
/// Largest magnitude of any force, bias or position component accepted from parameters
/// (\[N\], \[m\] or \[m/s\]): anything larger is a typo, not a disturbance.
pub const COMPONENT_MAX: f64 = 1e6;

/// Configuration of the mock estimator (its ROS parameters, [`MOCK_PARAMETERS`]), validated
/// by [`MockConfig::from_parameters`] and again by [`run`]. All vectors in the world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct MockConfig {
    /// Publication and simulation rate \[Hz\] (parameter `rate`), in [`RATE_RANGE_HZ`].
    pub rate: f64,
    /// Frame id of the published states (parameter `world_frame`).
    pub world_frame: String,
    /// Initial CoM position \[m\] (parameter `initial_com`).
    pub initial_com: Vec3,
    /// Initial CoM velocity \[m/s\] (parameter `initial_com_velocity`, default 0: at rest), so
    /// that an estimator restarted during a walk can start where the robot really is
    /// ([`ComPlant::in_motion`]).
    pub initial_com_velocity: Vec3,
    /// The plant and its measurement: true mass m \[kg\] (`mass`; a mass mismatch is this
    /// differing from the node's m̂), force lag (`force_lag`, `None` for 0), external force
    /// (`external_force`), pushes on the plant clock (`push_forces`, `push_starts`,
    /// `push_durations`), biases, noise, `seed` and `delay`. Its step bounds are not
    /// parameters: they follow `rate` ([`MockConfig::plant_params`]).
    pub plant: PlantParams,
}

impl Default for MockConfig {
    /// Every parameter at its declared default ([`MOCK_PARAMETERS`]): 1 kHz, frame `world`,
    /// 36 kg, CoM at rest at (0, 0, 0.8) m, no disturbance.
    fn default() -> MockConfig {
        // Each field is a parameter (or follows one): set to its declared default below.
        let mut config = MockConfig {
            rate: 0.0,
            world_frame: String::new(),
            initial_com: Vec3::zeros(),
            initial_com_velocity: Vec3::zeros(),
            plant: PlantParams::ideal(0.0),
        };
        // Every row's default has the row's type (checked by the tests), so this sets all.
        let _ = param_decl::apply_defaults(MOCK_PARAMETERS, &mut config);
        config
    }
}

/// What went wrong configuring or running the mock estimator.
#[derive(Debug, thiserror::Error)]
pub enum MockError {
    /// A parameter has the wrong type, is unknown, or is out of range.
    #[error(transparent)]
    Parameter(#[from] ArgsError),
    /// A vector parameter does not have exactly 3 values.
    #[error("parameter {name}: expected 3 values [x, y, z], got {len}")]
    VectorLength {
        /// Parameter name.
        name: &'static str,
        /// Number of values given.
        len: usize,
    },
    /// `push_forces`, `push_starts` and `push_durations` do not describe the same pushes.
    #[error(
        "push parameters disagree: push_forces has {forces} values (3 per push), push_starts {starts}, push_durations {durations}"
    )]
    PushArrays {
        /// Values in `push_forces`.
        forces: usize,
        /// Values in `push_starts`.
        starts: usize,
        /// Values in `push_durations`.
        durations: usize,
    },
    /// `world_frame` is empty.
    #[error("parameter world_frame must not be empty")]
    EmptyFrame,
    /// `use_sim_time` is true: the mock runs on the system clock only.
    #[error("parameter use_sim_time = true is not supported: the mock estimator runs on the system clock")]
    SimTime,
    /// The rate is outside [`RATE_RANGE_HZ`].
    #[error(transparent)]
    Rate(#[from] RateError),
    /// The plant refused the configuration (field and value), or a step (never expected).
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    /// The DDS participant or node could not be created.
    #[error(transparent)]
    Context(#[from] ContextError),
    /// A topic, publisher or subscription could not be created.
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    /// The parameter services could not be created.
    #[error(transparent)]
    Services(#[from] ParamServerError),
    /// The node's `Spinner` could not be created.
    #[error("cannot create the mock estimator's spinner: {0}")]
    Spinner(String),
    /// The parameter service thread could not be started.
    #[error("cannot start a thread of the mock estimator: {0}")]
    ThreadSpawn(#[source] std::io::Error),
    /// A DDS thread ended while the mock ran: it stopped.
    #[error(transparent)]
    DdsThreadEnded(#[from] DdsThreadEnded),
    /// The watchdog thread panicked.
    #[error("the mock estimator's DDS watchdog thread panicked")]
    WatchdogPanicked,
}

/// Sets the flag when dropped (stops the service thread on every way out of the loop).
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// What a [`run`] did, returned when it stops.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MockReport {
    /// Loop ticks run; each advanced the plant to the tick's time (except the first, at t = 0)
    /// and published one state.
    pub steps: u64,
    /// Contact-wrench commands received (including rejected ones).
    pub commands_received: u64,
    /// Commands ignored because their force was not finite.
    pub commands_rejected: u64,
    /// Ticks that began after the next tick's deadline (see [`FixedRate`]).
    pub overruns: u64,
    /// Deadlines skipped because of overruns (the plant still advanced over them).
    pub missed_ticks: u64,
    /// States dropped because the reliable send window was full.
    pub dropped_sends: u64,
    /// States lost to other write errors.
    pub failed_sends: u64,
}

/// DDS names of the mock estimator: node, namespace and its two topics (after remapping).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MockEndpoints {
    /// Absolute namespace of the node, e.g. `/`.
    pub namespace: String,
    /// Node base name.
    pub node_name: String,
    /// Absolute topic of the commanded contact wrench (default `/dcm/contact_wrench`).
    pub command_topic: String,
    /// Absolute topic of the published CoM state (default `/dcm/com_state`).
    pub state_topic: String,
}

impl Default for MockEndpoints {
    /// Node `/mock_estimator` on `/dcm/contact_wrench` and `/dcm/com_state`.
    fn default() -> MockEndpoints {
        MockEndpoints {
            namespace: "/".to_owned(),
            node_name: DEFAULT_NODE_NAME.to_owned(),
            command_topic: topics::CONTACT_WRENCH.to_owned(),
            state_topic: topics::COM_STATE.to_owned(),
        }
    }
}

impl MockConfig {
    /// Reads the configuration from ROS parameters, checked against [`MOCK_PARAMETERS`]
    /// (unknown names, wrong types, lengths and ranges are refused), with the declared
    /// defaults, and validates it.
    pub fn from_parameters(params: &Parameters) -> Result<MockConfig, MockError> {
        if params.get(USE_SIM_TIME.name) == Some(&ParamValue::Bool(true)) {
            return Err(MockError::SimTime);
        }
        if params.get(WORLD_FRAME.name) == Some(&ParamValue::String(String::new())) {
            return Err(MockError::EmptyFrame);
        }
        let vectors = MOCK_PARAMETERS
            .iter()
            .filter(|p| p.length == Length::Exactly(3));
        for p in vectors {
            let len = match params.get(p.name) {
                Some(ParamValue::DoubleArray(v)) => v.len(),
                Some(ParamValue::IntegerArray(v)) => v.len(),
                _ => 3,
            };
            if len != 3 {
                return Err(MockError::VectorLength { name: p.name, len });
            }
        }
        let checked = param_decl::check_all(MOCK_PARAMETERS, params)?;
        check_pushes(&checked)?;
        let mut config = MockConfig::default();
        checked.apply(MOCK_PARAMETERS, &mut config)?;
        if let Some(bad) = config.plant.pushes.iter().find(|p| p.duration <= 0.0) {
            return Err(ArgsError::ParamRange {
                name: PUSH_DURATIONS.name.to_owned(),
                value: bad.duration.to_string(),
                reason: "every value must be > 0 [s]".to_owned(),
            }
            .into());
        }
        config.validate()?;
        Ok(config)
    }

    /// The value of every declared parameter for this configuration, in table order (what
    /// the parameter services report).
    pub fn parameter_values(&self) -> Vec<(&'static str, ParamValue)> {
        param_decl::values_of(MOCK_PARAMETERS, self)
    }

    /// Sets the rate \[Hz\] and the plant's step bounds that follow it.
    fn set_rate(&mut self, rate: f64) {
        self.rate = rate;
        let period = tick_period(rate);
        self.plant.min_step = period;
        self.plant.max_step = max_step(period);
    }

    /// Checks what the fields cannot state by their types (rate range, non-empty frame, and
    /// everything [`ComPlant::new`] checks), so that a [`run`] with this configuration does not
    /// fail on it.
    pub fn validate(&self) -> Result<(), MockError> {
        FixedRate::new(self.rate)?;
        if self.world_frame.is_empty() {
            return Err(MockError::EmptyFrame);
        }
        self.plant()?;
        Ok(())
    }

    /// The plant of this configuration at time 0: at `initial_com`, moving at
    /// `initial_com_velocity`.
    pub fn plant(&self) -> Result<ComPlant, PlantError> {
        ComPlant::in_motion(
            self.plant_params(),
            self.initial_com,
            self.initial_com_velocity,
        )
    }

    /// The plant parameters of this configuration: [`MockConfig::plant`] with steps from one
    /// tick period \[s\] (which sizes the delay buffer) up to max(0.1 s, two periods); [`run`]
    /// splits longer gaps.
    pub fn plant_params(&self) -> PlantParams {
        let period = tick_period(self.rate);
        PlantParams {
            min_step: period,
            max_step: max_step(period),
            ..self.plant.clone()
        }
    }
}

/// The tick period \[s\] of `rate` \[Hz\] as [`FixedRate`] rounds it (whole nanoseconds); a rate
/// [`FixedRate`] refuses gives a placeholder (validation reports the rate first).
fn tick_period(rate: f64) -> f64 {
    FixedRate::new(rate)
        .map(|r| r.period().as_secs_f64())
        .unwrap_or(1e-3)
}

/// Largest plant step \[s\] for a tick period \[s\]: at least two periods, so that a longer gap
/// split into equal pieces of at most this size gives pieces of at least one period.
fn max_step(period: f64) -> f64 {
    (2.0 * period).max(0.1)
}

/// Checks that `push_forces` (3 per push), `push_starts` and `push_durations` describe the
/// same pushes.
fn check_pushes(checked: &Checked) -> Result<(), MockError> {
    let len = |p: &Param<MockConfig>| match checked.values().get(p.name) {
        Some(ParamValue::DoubleArray(v)) => v.len(),
        _ => 0,
    };
    let (forces, starts, durations) = (len(&PUSH_FORCES), len(&PUSH_STARTS), len(&PUSH_DURATIONS));
    if forces != 3 * starts || starts != durations {
        return Err(MockError::PushArrays {
            forces,
            starts,
            durations,
        });
    }
    Ok(())
}

/// Runs the mock estimator on its own participant with the default node name and
/// topics ([`MockEndpoints::default`]) until `shutdown` is set (checked every tick). See
/// [`run_with`].
pub fn run(
    dds: &DdsConfig,
    config: MockConfig,
    shutdown: &AtomicBool,
) -> Result<MockReport, MockError> {
    run_with(dds, &config, &MockEndpoints::default(), shutdown)
}

/// Runs the mock estimator as node `endpoints` on its own participant
/// ([`dds_context`]) until `shutdown` is set, then drops the endpoints, node and context
/// (in that order) and returns the counts. Blocks the calling thread. Errors while setting up
/// (bad configuration, DDS); once the loop runs, only a plant step refusing its input could
/// end it with an error, which the step sizes chosen here rule out.
pub fn run_with(
    dds: &DdsConfig,
    config: &MockConfig,
    endpoints: &MockEndpoints,
    shutdown: &AtomicBool,
) -> Result<MockReport, MockError> {
    config.validate()?;
    let mut plant = config.plant()?;
    let context = dds_context(dds)?;
    let options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false);
    let mut node = new_node_with(
        &context,
        &endpoints.namespace,
        &endpoints.node_name,
        options,
    )?;
    let logger = logger_name(&endpoints.namespace, &endpoints.node_name);
    // Declared after the node: detached before it is dropped.
    let main_log = RosoutHandle::new(&node, logger.clone()).attach();
    let commands = create_subscription::<WrenchStamped>(
        &mut node,
        &endpoints.command_topic,
        latest_only_subscription_qos(),
    )?;
    let publisher =
        create_publisher::<ComState>(&mut node, &endpoints.state_topic, stream_publisher_qos())?;
    log::info!(
        "mock estimator {}/{} on domain {}: {} -> {} at {} Hz, mass {} kg",
        endpoints.namespace.trim_end_matches('/'),
        endpoints.node_name,
        dds.domain_id,
        endpoints.command_topic,
        endpoints.state_topic,
        config.rate,
        config.plant.mass
    );

    let spinner = node
        .spinner()
        .map_err(|e| MockError::Spinner(e.to_string()))?;
    let store = ParamStore::new(MOCK_PARAMETERS, config.parameter_values());
    let mut params = ParamServer::create(&mut node, &context, store)?;
    let params_log = RosoutHandle::new(&node, logger.clone());
    let watch_log = RosoutHandle::new(&node, logger);
    let watchdog = DdsWatchdog::new(&context);
    let stop_services = AtomicBool::new(false);
    let report = std::thread::scope(|scope| -> Result<MockReport, MockError> {
        let _stop = StopOnDrop(&stop_services);
        std::thread::Builder::new()
            .name("mock_estimator_params".into())
            .spawn_scoped(scope, || {
                let _rosout = params_log.attach();
                serve_with_spinner(spinner, &mut params, &mut refuse_all, &stop_services);
            })
            .map_err(MockError::ThreadSpawn)?;
        let watch = std::thread::Builder::new()
            .name("mock_estimator_watch".into())
            .spawn_scoped(scope, || {
                let _rosout = watch_log.attach();
                watchdog.watch(&stop_services, shutdown)
            })
            .map_err(MockError::ThreadSpawn)?;
        let report = simulate(
            config, &mut plant, &commands, &publisher, endpoints, shutdown,
        )?;
        stop_services.store(true, Ordering::Relaxed);
        watch.join().map_err(|_| MockError::WatchdogPanicked)??;
        Ok(report)
    })?;
    log::info!("mock estimator stopping: {report:?}");
    drop(main_log);
    drop(params);
    drop(publisher);
    drop(commands);
    drop(node);
    drop(watchdog);
    drop(context);
    Ok(report)
}

/// The mock's loop, until `shutdown` is set (checked every tick): takes the newest command,
/// advances `plant` to the tick's deadline and publishes the measurement; then the counts.
fn simulate(
    config: &MockConfig,
    plant: &mut ComPlant,
    commands: &Subscription<WrenchStamped>,
    publisher: &CountingPublisher<ComState>,
    endpoints: &MockEndpoints,
    shutdown: &AtomicBool,
) -> Result<MockReport, MockError> {
    let start = Instant::now();
    let start_wall = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    let mut clock = FixedRate::starting_at(config.rate, start)?;
    // Until the node speaks the plant holds the CoM with (0, 0, m g).
    let mut command = Vec3::new(0.0, 0.0, config.plant.mass * GRAVITY);
    let mut report = MockReport::default();
    while !shutdown.load(Ordering::Relaxed) {
        let tick = clock.wait();
        take_commands(
            commands,
            &endpoints.command_topic,
            &mut command,
            &mut report,
        );
        let target = tick.deadline.duration_since(start).as_secs_f64();
        advance(plant, target, &command)?;
        let state = state_msg(&plant.measurement(), start_wall, &config.world_frame);
        match publisher.publish(state) {
            SendOutcome::Sent => {}
            SendOutcome::Dropped => report.dropped_sends += 1,
            SendOutcome::Failed => report.failed_sends += 1,
        }
        report.steps += 1;
    }
    let stats = clock.stats();
    report.overruns = stats.overruns;
    report.missed_ticks = stats.missed_ticks;
    Ok(report)
}

/// Takes every command that arrived on `topic` since the last tick: the newest finite force
/// \[N\] becomes `command`; the others are counted in `report`.
fn take_commands(
    commands: &Subscription<WrenchStamped>,
    topic: &str,
    command: &mut Vec3,
    report: &mut MockReport,
) {
    loop {
        match commands.take() {
            Ok(Some((wrench, _info))) => {
                report.commands_received += 1;
                match wrench.wrench.force.to_finite_vec3("wrench.force") {
                    Ok(force) => *command = force,
                    Err(e) => {
                        report.commands_rejected += 1;
                        if report.commands_rejected.is_power_of_two() {
                            log::warn!(
                                "ignoring command ({} so far): {e}",
                                report.commands_rejected
                            );
                        }
                    }
                }
            }
            Ok(None) => break,
            Err(e) => {
                log::warn!("cannot read a command on {topic}: {e}");
                break;
            }
        }
    }
}

/// Advances `plant` to plant time `target` \[s\] under `command` \[N\], in equal pieces of
/// at most its `max_step` when a stall skipped ticks.
fn advance(plant: &mut ComPlant, target: f64, command: &Vec3) -> Result<(), MockError> {
    let gap = target - plant.time();
    if gap > 0.0 {
        let pieces = (gap / plant.params().max_step).ceil().max(1.0);
        let dt = gap / pieces;
        for _ in 0..pieces as u64 {
            let t = plant.time();
            plant.step(t, dt, command)?;
        }
    }
    Ok(())
}

/// The `ComState` of a measurement, stamped with the wall-clock time at which the measured
/// state was true (`start_wall`, the mock's start since the Unix epoch, plus the sample's
/// plant time), in `frame`.
fn state_msg(m: &ComMeasurement, start_wall: Duration, frame: &str) -> ComState {
    let stamp = start_wall + Duration::from_secs_f64(m.time.max(0.0));
    ComState {
        header: Header {
            stamp: Time {
                sec: i32::try_from(stamp.as_secs()).unwrap_or(i32::MAX),
                nanosec: stamp.subsec_nanos(),
            },
            frame_id: frame.to_owned(),
        },
        position: m.com_position.into(),
        velocity: m.com_velocity.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plant_steps_cover_one_period_and_long_gaps() {
        let c = MockConfig {
            rate: 3.0,
            ..MockConfig::default()
        };
        let p = c.plant_params();
        // FixedRate rounds the period to whole nanoseconds.
        assert_eq!(p.min_step, 0.333_333_333);
        assert_eq!(p.max_step, 0.666_666_666);
        assert_eq!(MockConfig::default().plant_params().max_step, 0.1);
        assert_eq!(c.plant_params().force_lag, None);
        // force_lag 0 is no lag (None), both ways.
        let force_lag = param_decl::find(MOCK_PARAMETERS, "force_lag").unwrap();
        let mut lagged = MockConfig::default();
        force_lag
            .set(&mut lagged, &ParamValue::Double(50.0))
            .unwrap();
        assert_eq!(lagged.plant_params().force_lag, Some(50.0));
        assert_eq!(force_lag.get(&lagged), ParamValue::Double(50.0));
        force_lag.set(&mut lagged, &ParamValue::Integer(0)).unwrap();
        assert_eq!(lagged.plant.force_lag, None);
        assert_eq!(force_lag.get(&lagged), ParamValue::Double(0.0));
        // Pieces of a split gap are never shorter than one period.
        for gap_periods in [1.0, 1.5, 2.0, 2.01, 7.3, 1000.0] {
            let gap = gap_periods * p.min_step;
            let pieces = (gap / p.max_step).ceil().max(1.0);
            assert!(gap / pieces >= p.min_step * (1.0 - 1e-12), "{gap_periods}");
            assert!(gap / pieces <= p.max_step, "{gap_periods}");
        }
    }

    #[test]
    fn defaults_validate() {
        let c = MockConfig::from_parameters(&Parameters::default()).unwrap();
        assert_eq!(c, MockConfig::default());
        assert!(c.validate().is_ok());
        // Every row reads and writes its declared type, and reads back its default.
        let mut d = MockConfig::default();
        assert!(param_decl::apply_defaults(MOCK_PARAMETERS, &mut d).is_ok());
        for (row, (name, value)) in MOCK_PARAMETERS.iter().zip(c.parameter_values()) {
            assert_eq!(row.access.kind(), row.kind, "{name}");
            assert_eq!(value, row.default.value(), "{name}");
        }
    }
}

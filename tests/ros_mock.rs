//! The mock estimator over real DDS on loopback: a test participant commands contact forces
//! and reads back the published CoM states; and the node walking on it, with a constant
//! external force, against the static error of the analysis (2.26). Each test has its own domain (161–170); every wait
//! is bounded and says what never arrived. The DDS tests run one at a time
//! ([`ros_support::serial_dds_test`]): parallel 1 kHz loops would starve each other on a small
//! machine.

mod ros_support;

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use dcm_walking::core::analysis::{AnalysisParams, GainAnalysis, Stability, StaticDisturbance};
use dcm_walking::core::types::{Vec3, GRAVITY};
use dcm_walking::ros::args::{ArgsError, ParamValue, Parameters};
use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::msg::{ComState, Header, Setpoint, Vector3, Wrench, WrenchStamped};
use dcm_walking::ros::node::{self, NodeConfig, NodeError, NodeReport};
use dcm_walking::ros::qos::stream_publisher_qos;
use dcm_walking::ros::qos::{create_publisher, create_subscription, reliable_subscription_qos};
use dcm_walking::ros::topics;
use dcm_walking_tools::mock::{run, MockConfig, MockError, MockReport};
use ros2_client::{Context, Node, Subscription};
use ros_support::{
    assert_refuses_parameter, join_within, serial_dds_test, SetpointRecorder, STOP_TIMEOUT,
};

const DOMAIN_CONSTANT_FORCE: u16 = 161;
const DOMAIN_NO_COMMAND: u16 = 162;
const DOMAIN_PUSH: u16 = 163;
const DOMAIN_BINARY: u16 = 164;

/// Longest wait for anything over DDS.
const TIMEOUT: Duration = Duration::from_secs(20);

/// A mock estimator on its own thread; stopped (and joined) when dropped, so that a failing
/// test does not leave it running.
struct MockThread {
    shutdown: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<MockReport, MockError>>>,
}

impl MockThread {
    fn start(domain: u16, config: MockConfig) -> MockThread {
        let shutdown = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&shutdown);
        let dds = DdsConfig::loopback(domain).unwrap();
        let handle = std::thread::spawn(move || run(&dds, config, &flag));
        MockThread {
            shutdown,
            handle: Some(handle),
        }
    }

    /// Stops the mock and returns its report (bounded: it checks the flag every tick).
    fn stop(mut self) -> MockReport {
        self.shutdown.store(true, Ordering::Relaxed);
        let handle = self.handle.take().unwrap();
        match join_within(handle, STOP_TIMEOUT, "mock estimator thread") {
            Ok(Ok(report)) => report,
            Ok(Err(e)) => panic!("the mock estimator failed: {e}"),
            Err(e) => panic!("{e} of the shutdown flag"),
        }
    }
}

impl Drop for MockThread {
    fn drop(&mut self) {
        self.shutdown.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            if let Err(e) = join_within(h, STOP_TIMEOUT, "mock estimator thread") {
                eprintln!("{e} of the shutdown flag (left running)");
            }
        }
    }
}

/// The test's own participant with a reliable subscription to the CoM states.
struct Observer {
    states: Subscription<ComState>,
    _node: Node,
    context: Context,
}

impl Observer {
    fn new(domain: u16, name: &str, topic: &str) -> Observer {
        let context = dds_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
        let mut node = new_node(&context, "/", name).unwrap();
        let states =
            create_subscription::<ComState>(&mut node, topic, reliable_subscription_qos()).unwrap();
        Observer {
            states,
            _node: node,
            context,
        }
    }

    /// Takes states until `done` holds for what was received, calling `between` every
    /// millisecond or so; panics after [`TIMEOUT`] naming `what`.
    fn collect(
        &self,
        what: &str,
        mut between: impl FnMut(),
        done: impl Fn(&[ComState]) -> bool,
    ) -> Vec<ComState> {
        let deadline = Instant::now() + TIMEOUT;
        let mut got = Vec::new();
        while !done(&got) {
            assert!(
                Instant::now() < deadline,
                "{what} never arrived within {TIMEOUT:?} ({} CoM states received)",
                got.len()
            );
            while let Some((s, _)) = self.states.take().expect("decoding a ComState failed") {
                got.push(s);
            }
            between();
            std::thread::sleep(Duration::from_millis(1));
        }
        got
    }
}

/// Stamp as seconds relative to `origin` \[s\], in exact integer nanoseconds.
fn rel(h: &Header, origin: &Header) -> f64 {
    let ns = |h: &Header| i64::from(h.stamp.sec) * 1_000_000_000 + i64::from(h.stamp.nanosec);
    (ns(h) - ns(origin)) as f64 * 1e-9
}

fn wall_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

#[test]
fn constant_force_surplus_accelerates_the_com_at_f_over_m() {
    let _serial = serial_dds_test();
    let mass = MockConfig::default().plant.mass;
    let surplus = 10.0;
    let observer = Observer::new(
        DOMAIN_CONSTANT_FORCE,
        "mock_test_observer",
        topics::COM_STATE,
    );
    let mut commander = new_node(&observer.context, "/", "mock_test_commander").unwrap();
    let publisher = create_publisher::<WrenchStamped>(
        &mut commander,
        topics::CONTACT_WRENCH,
        stream_publisher_qos(),
    )
    .unwrap();
    let command = WrenchStamped {
        header: Header {
            frame_id: "world".to_owned(),
            ..Header::default()
        },
        wrench: Wrench {
            force: Vector3 {
                x: surplus,
                y: 0.0,
                z: mass * GRAVITY,
            },
            torque: Vector3::default(),
        },
    };
    let mock = MockThread::start(DOMAIN_CONSTANT_FORCE, MockConfig::default());
    let accelerating = |s: &ComState| s.velocity.x > 0.0;
    let states = observer.collect(
        "200 accelerating CoM states (vx > 0) under the commanded force",
        || {
            publisher.publish(command.clone());
        },
        |got| got.iter().filter(|s| accelerating(s)).count() >= 200,
    );
    let report = mock.stop();
    assert!(report.commands_received > 0, "{report:?}");
    assert_eq!(report.commands_rejected, 0);
    assert!(report.steps >= 200, "{report:?}");

    let moving: Vec<&ComState> = states.iter().filter(|s| accelerating(s)).collect();
    let origin = &moving[0].header;
    // Least-squares slope of vx(t): the acceleration.
    let n = moving.len() as f64;
    let (mut st, mut sv, mut stt, mut stv) = (0.0, 0.0, 0.0, 0.0);
    for s in &moving {
        let t = rel(&s.header, origin);
        st += t;
        sv += s.velocity.x;
        stt += t * t;
        stv += t * s.velocity.x;
    }
    let slope = (n * stv - st * sv) / (n * stt - st * st);
    let expected = surplus / mass;
    assert!(
        (slope - expected).abs() < 1e-6 * expected,
        "fitted a_x = {slope} m/s², expected {expected} m/s² (F/m)"
    );
    for pair in moving.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let dt = rel(&b.header, &a.header);
        assert!(dt > 0.0, "stamps must increase");
        // Constant acceleration: the displacement is the mean velocity times the time.
        let dx = b.position.x - a.position.x;
        let mean_v = 0.5 * (a.velocity.x + b.velocity.x);
        assert!(
            (dx - mean_v * dt).abs() < 1e-9,
            "dx {dx} vs {}",
            mean_v * dt
        );
        // m g holds the weight: nothing moves in y or z.
        assert!(b.velocity.y.abs() < 1e-12 && b.velocity.z.abs() < 1e-9);
        assert!(b.position.y.abs() < 1e-12 && (b.position.z - 0.8).abs() < 1e-9);
    }
}

#[test]
fn without_a_command_the_com_stays_put() {
    let _serial = serial_dds_test();
    let mut params = Parameters::default();
    params.set("rate", ParamValue::Integer(500));
    params.set("world_frame", ParamValue::String("odom".into()));
    params.set("initial_com", ParamValue::DoubleArray(vec![0.1, -0.2, 0.9]));
    let config = MockConfig::from_parameters(&params).unwrap();
    let observer = Observer::new(DOMAIN_NO_COMMAND, "mock_test_observer", topics::COM_STATE);
    let mock = MockThread::start(DOMAIN_NO_COMMAND, config);
    let states = observer.collect("100 CoM states", || {}, |got| got.len() >= 100);
    let now = wall_now();
    let report = mock.stop();
    assert_eq!(report.commands_received, 0);
    for s in &states {
        assert_eq!(s.header.frame_id, "odom");
        let p = [s.position.x, s.position.y, s.position.z];
        for (got, want) in p.iter().zip([0.1, -0.2, 0.9]) {
            assert!((got - want).abs() < 1e-12, "position {p:?}");
        }
        let v = [s.velocity.x, s.velocity.y, s.velocity.z];
        assert!(v.iter().all(|c| c.abs() < 1e-12), "velocity {v:?}");
        // The stamp is wall-clock time of the sample.
        let stamp = s.header.stamp.as_secs_f64();
        assert!(
            stamp <= now + 1e-3 && stamp > now - 30.0,
            "stamp {stamp}, now {now}"
        );
    }
    // Stamps on the 2 ms tick grid.
    for pair in states.windows(2) {
        let dt = rel(&pair[1].header, &pair[0].header);
        let ticks = dt / 0.002;
        assert!(
            ticks >= 0.999 && (ticks - ticks.round()).abs() < 1e-5,
            "dt {dt}"
        );
    }
}

#[test]
fn a_push_changes_the_velocity_by_its_impulse_over_the_mass() {
    let _serial = serial_dds_test();
    let (force_y, start, duration, mass) = (18.0, 1.0, 0.1, 36.0);
    let mut params = Parameters::default();
    params.set("rate", ParamValue::Integer(200));
    params.set(
        "push_forces",
        ParamValue::DoubleArray(vec![0.0, force_y, 0.0]),
    );
    params.set("push_starts", ParamValue::DoubleArray(vec![start]));
    params.set("push_durations", ParamValue::DoubleArray(vec![duration]));
    let config = MockConfig::from_parameters(&params).unwrap();
    assert_eq!(config.plant.mass, mass);
    let dv = force_y * duration / mass; // 0.05 m/s
    let accel = force_y / mass;
    let observer = Observer::new(DOMAIN_PUSH, "mock_test_observer", topics::COM_STATE);
    let mock = MockThread::start(DOMAIN_PUSH, config);
    let states = observer.collect(
        "CoM states before, during and 20 ticks after the push",
        || {},
        |got| got.iter().filter(|s| s.velocity.y >= dv - 1e-9).count() >= 20,
    );
    let report = mock.stop();
    assert_eq!(report.commands_received, 0);

    let ramp: Vec<&ComState> = states
        .iter()
        .filter(|s| s.velocity.y > 1e-12 && s.velocity.y < dv - 1e-9)
        .collect();
    assert!(
        ramp.len() >= 10,
        "only {} states during the push",
        ramp.len()
    );
    let before = states.iter().filter(|s| s.velocity.y.abs() < 1e-12).count();
    assert!(before > 0, "no state before the push arrived");
    // During the push v_y = a (t − t_push): every ramp state gives the same push start.
    let origin = &states[0].header;
    let push_at = |s: &ComState| rel(&s.header, origin) - s.velocity.y / accel;
    let t_push = push_at(ramp[0]);
    for s in &ramp {
        assert!(
            (push_at(s) - t_push).abs() < 1e-6,
            "ramp not linear in time"
        );
    }
    for s in &states {
        let t = rel(&s.header, origin);
        let vy = s.velocity.y;
        if t <= t_push + 1e-6 {
            assert!(vy.abs() < 1e-12, "moving before the push: {vy} at {t}");
        } else if t >= t_push + duration - 1e-6 {
            assert!(
                (vy - dv).abs() < 1e-9,
                "v_y {vy} after the push, expected {dv}"
            );
            // y = ½ a d² + Δv (t − t_push − d).
            let y = 0.5 * accel * duration * duration + dv * (t - t_push - duration);
            assert!((s.position.y - y).abs() < 1e-6, "y {} vs {y}", s.position.y);
        }
        assert!(s.velocity.x.abs() < 1e-12 && s.velocity.z.abs() < 1e-9);
    }
}

#[test]
fn bad_parameters_are_typed_errors() {
    let with = |pairs: &[(&str, ParamValue)]| {
        let mut p = Parameters::default();
        for (name, value) in pairs {
            p.set(name, value.clone());
        }
        MockConfig::from_parameters(&p)
    };
    let range = |r: Result<MockConfig, MockError>| match r {
        Err(MockError::Parameter(ArgsError::ParamRange { name, .. })) => name,
        other => panic!("expected a range error, got {other:?}"),
    };
    use ParamValue::{Bool, Double, DoubleArray, Integer, String as Str, StringArray};

    assert!(matches!(
        with(&[("mas", Double(30.0))]),
        Err(MockError::Parameter(ArgsError::UnknownParam { name, .. })) if name == "mas"
    ));
    assert!(matches!(
        with(&[("mass", Str("heavy".into()))]),
        Err(MockError::Parameter(ArgsError::ParamType { name, .. })) if name == "mass"
    ));
    assert_eq!(range(with(&[("mass", Double(-1.0))])), "mass");
    assert_eq!(range(with(&[("rate", Integer(0))])), "rate");
    assert_eq!(range(with(&[("rate", Double(f64::NAN))])), "rate");
    assert_eq!(range(with(&[("seed", Integer(-1))])), "seed");
    assert_eq!(range(with(&[("force_lag", Double(-5.0))])), "force_lag");
    assert_eq!(range(with(&[("delay", Double(20.0))])), "delay");
    assert_eq!(
        range(with(&[("noise_std_velocity", Double(-0.1))])),
        "noise_std_velocity"
    );
    assert_eq!(
        range(with(&[(
            "external_force",
            DoubleArray(vec![0.0, f64::INFINITY, 0.0])
        )])),
        "external_force"
    );
    assert!(matches!(
        with(&[("initial_com", DoubleArray(vec![0.0, 0.8]))]),
        Err(MockError::VectorLength {
            name: "initial_com",
            len: 2
        })
    ));
    assert!(matches!(
        with(&[("initial_com_velocity", DoubleArray(vec![0.3]))]),
        Err(MockError::VectorLength {
            name: "initial_com_velocity",
            len: 1
        })
    ));
    // A restarted estimator starts where the robot is: moving, its first state says so.
    let moving = with(&[("initial_com_velocity", DoubleArray(vec![0.3, -0.1, 0.0]))]).unwrap();
    let first = moving.plant().unwrap().measurement();
    assert_eq!(first.com_velocity, Vec3::new(0.3, -0.1, 0.0));
    assert_eq!(first.com_position, MockConfig::default().initial_com);
    assert!(matches!(
        with(&[
            ("push_forces", DoubleArray(vec![1.0, 0.0, 0.0])),
            ("push_starts", DoubleArray(vec![0.5, 1.0])),
            ("push_durations", DoubleArray(vec![0.1])),
        ]),
        Err(MockError::PushArrays {
            forces: 3,
            starts: 2,
            durations: 1
        })
    ));
    let one_push = |duration: f64| {
        with(&[
            ("push_forces", DoubleArray(vec![1.0, 0.0, 0.0])),
            ("push_starts", DoubleArray(vec![0.5])),
            ("push_durations", DoubleArray(vec![duration])),
        ])
    };
    assert_eq!(range(one_push(0.0)), "push_durations");
    assert_eq!(one_push(0.2).unwrap().plant.pushes.len(), 1);
    assert!(matches!(
        with(&[("world_frame", Str(String::new()))]),
        Err(MockError::EmptyFrame)
    ));
    assert!(matches!(
        with(&[("use_sim_time", Bool(true))]),
        Err(MockError::SimTime)
    ));
    // An empty YAML list (`push_forces: []`) is typed string[]: it means no pushes.
    let none = with(&[
        ("push_forces", StringArray(vec![])),
        ("push_starts", StringArray(vec![])),
        ("push_durations", DoubleArray(vec![])),
    ])
    .unwrap();
    assert!(none.plant.pushes.is_empty());
    // A configuration built in code is checked by run() before any DDS is touched.
    let mut bad = MockConfig::default();
    bad.plant.mass = 0.0;
    let dds = DdsConfig::loopback(170).unwrap();
    assert!(matches!(
        run(&dds, bad, &AtomicBool::new(false)),
        Err(MockError::Plant(_))
    ));
}

#[test]
fn binary_refuses_bad_parameters_with_one_line() {
    for (param, needle) in [
        ("mass:=-1", "mass"),
        ("bogus:=1", "bogus"),
        ("initial_com:=[0, 1]", "initial_com"),
    ] {
        assert_refuses_parameter(
            ros_support::exe_support::tools_exe("mock_estimator"),
            "mock_estimator",
            param,
            needle,
            169,
        );
    }
}

#[test]
fn binary_publishes_on_the_remapped_topic_and_stops_on_sigint() {
    let _serial = serial_dds_test();
    let observer = Observer::new(DOMAIN_BINARY, "mock_test_observer", "/mock/com");
    let mut child = Command::new(ros_support::exe_support::tools_exe("mock_estimator"))
        .args([
            "--ros-args",
            "-r",
            "__node:=mock_under_test",
            "-r",
            "/dcm/com_state:=/mock/com",
            "-p",
            "rate:=100",
            "-p",
            "world_frame:=map",
        ])
        .env("ROS_DOMAIN_ID", DOMAIN_BINARY.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RUST_LOG", "off")
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    let states = observer.collect(
        "a CoM state from the binary on /mock/com",
        || {},
        |got| !got.is_empty(),
    );
    assert_eq!(states[0].header.frame_id, "map");
    assert!(
        child.try_wait().unwrap().is_none(),
        "the binary exited early"
    );
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the binary did not exit within 10 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(status.code(), Some(0));
}

const DOMAIN_STATIC_ERROR: u16 = 165;

/// The node on its own thread; stopped (and joined) when dropped.
struct NodeThread {
    shutdown: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<NodeReport, NodeError>>>,
}

impl NodeThread {
    fn start(domain: u16, config: NodeConfig) -> NodeThread {
        let shutdown = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&shutdown);
        let dds = DdsConfig::loopback(domain).unwrap();
        let handle = std::thread::spawn(move || node::run(&dds, config, &flag));
        NodeThread {
            shutdown,
            handle: Some(handle),
        }
    }

    fn stop(mut self) -> NodeReport {
        self.shutdown.store(true, Ordering::Relaxed);
        let handle = self.handle.take().unwrap();
        match join_within(handle, STOP_TIMEOUT, "node thread") {
            Ok(Ok(report)) => report,
            Ok(Err(e)) => panic!("the node failed: {e}"),
            Err(e) => panic!("{e} of the shutdown flag"),
        }
    }
}

impl Drop for NodeThread {
    fn drop(&mut self) {
        self.shutdown.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            if let Err(e) = join_within(h, STOP_TIMEOUT, "node thread") {
                eprintln!("{e} of the shutdown flag (left running)");
            }
        }
    }
}

/// Over DDS, node and mock estimator as separate participants at 1 kHz: a constant external
/// force ΔF on the mock's plant makes the standing node's DCM error settle at (2.26),
/// b ΔF / (m̂ k_ξ), as in the offline closed loop (tests/simulate.rs).
///
/// **What the transport delay does.** Between the plant's state and the force that acts on
/// it lie the estimate's transport, its wait for the node's tick, the command's transport and
/// the mock's hold: a delay τ of a few milliseconds. To first order e^{−sτ} = 1/(1 + sτ), so
/// a delay τ in the loop acts like the force lag (2.27) with k_f = 1/τ: by (P17) the loop
/// stays stable while τ < b + 1/k_ξ = 0.536 s, and by §4.4 the static error does not depend
/// on k_f. Exactly, without the expansion: at the equilibrium every signal is constant, and a
/// constant delayed by any τ (even a varying one) is the same constant; so the delay does
/// not move the static error at all. What it changes is the transient: the slowest mode
/// decays at σ_τ, the largest real part of (P16) with k_f = 1/τ (−3.3 1/s for τ = 5 ms instead
/// of −3.5 1/s), and the error left after the settling time T is about
/// |e(t₀) − e_∞| e^{σ_τ T}, with e(t₀) the error when the loop closed. That residue is how much
/// the delay widens the tolerance: tolerance = min(5 % |e_∞|, 1 mm) (the offline one) +
/// |e(t₀) − e_∞| e^{σ_τ T}, with τ bounded by twice the largest estimate age the node reports
/// in the run (the command's transport taken as long as the estimate's) plus a 1 ms hold.
///
/// Measured: the mean of `/dcm/setpoint`'s DCM error over 1 s, after 3 s of setpoints that
/// all ran closed-loop on fresh estimates with no guard intervention (a stale estimate would
/// fade the feedback out, §2.3, and the loop would not be the analysed one; any such
/// setpoint restarts the count).
#[test]
fn over_dds_a_constant_external_force_gives_the_static_error_of_2_26() {
    let _serial = serial_dds_test();
    let force = Vec3::new(6.0, -4.0, 8.0);
    let node_config = NodeConfig::default();
    let controller = node_config.controller.clone();
    let analysis = GainAnalysis::new(AnalysisParams {
        k_xi: controller.k_xi,
        vrp_height: controller.vrp_height,
        mass: MockConfig::default().plant.mass,
        force_lag: None,
        mass_estimate: Some(controller.mass),
    })
    .unwrap();
    let predicted = analysis.static_error(&StaticDisturbance {
        external_force: force,
        ..StaticDisturbance::default()
    });
    let b = (controller.vrp_height / GRAVITY).sqrt();
    assert!((predicted - force * (b / (controller.mass * controller.k_xi))).norm() < 1e-12);

    let recorder = SetpointRecorder::new(DOMAIN_STATIC_ERROR);
    let node = NodeThread::start(DOMAIN_STATIC_ERROR, node_config);
    let mock = MockThread::start(DOMAIN_STATIC_ERROR, {
        let mut mock = MockConfig::default();
        mock.plant.external_force = force;
        mock
    });
    let (settle, window) = (3.0, 1.0);
    let good = |s: &Setpoint| {
        s.state == Setpoint::STATE_STANDING
            && s.feedback == Setpoint::FEEDBACK_CLOSED
            && s.guard == Setpoint::GUARD_PASSED
            && !s.estimate_stale
    };
    let error = |s: &Setpoint| Vec3::new(s.dcm_error.x, s.dcm_error.y, s.dcm_error.z);
    let deadline = Instant::now() + Duration::from_secs(40);
    let mut run: Vec<Setpoint> = Vec::new();
    let mut restarts = 0;
    loop {
        for s in recorder.record_for(Duration::from_millis(50)) {
            if good(&s) {
                run.push(s);
            } else {
                restarts += usize::from(!run.is_empty());
                run.clear();
            }
        }
        let span = match (run.first(), run.last()) {
            (Some(a), Some(z)) => z.header.stamp.as_secs_f64() - a.header.stamp.as_secs_f64(),
            _ => 0.0,
        };
        if span >= settle + window {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no {} s of closed-loop standing setpoints within 40 s ({restarts} restarts, {} in the current run)",
            settle + window,
            run.len()
        );
    }
    let mock_report = mock.stop();
    let node_report = node.stop();
    assert_eq!(mock_report.commands_rejected, 0);
    assert_eq!(node_report.controller.distribution_errors, 0);

    let t0 = run[0].header.stamp.as_secs_f64();
    let end = run.last().unwrap().header.stamp.as_secs_f64();
    let measured: Vec<&Setpoint> = run
        .iter()
        .filter(|s| s.header.stamp.as_secs_f64() >= end - window)
        .collect();
    assert!(
        measured.len() > 500,
        "only {} setpoints in the window",
        measured.len()
    );
    let mean = measured.iter().map(|s| error(s)).sum::<Vec3>() / measured.len() as f64;
    let spread = measured
        .iter()
        .map(|s| (error(s) - mean).norm())
        .fold(0.0, f64::max);
    let max_age = run.iter().map(|s| s.estimate_age).fold(0.0, f64::max);
    let tau = 2.0 * max_age + 1e-3;
    let lagged = GainAnalysis::new(AnalysisParams {
        force_lag: Some(1.0 / tau),
        ..*analysis.params()
    })
    .unwrap();
    assert_eq!(lagged.stability(), Stability::Stable, "τ = {tau} s");
    let settled_for = end - window - t0;
    let residue =
        (error(&run[0]) - predicted).norm() * (lagged.largest_real_part() * settled_for).exp();
    let tolerance = (0.05 * predicted.norm()).min(1e-3) + residue;
    let miss = (mean - predicted).norm();
    println!(
        "over DDS: e_ξ = {:?} mm (mean of {} setpoints, spread {spread:.2e} m), predicted \
         {:?} mm, |difference| {miss:.3e} m; largest estimate age {:.2} ms, τ ≤ {:.2} ms, \
         σ_τ = {:.4} 1/s (lag-free {:.4}), delay residue {residue:.2e} m after {settled_for:.2} s, \
         tolerance {tolerance:.3e} m; {restarts} restarts",
        (mean * 1e3).as_slice(),
        measured.len(),
        (predicted * 1e3).as_slice(),
        max_age * 1e3,
        tau * 1e3,
        lagged.largest_real_part(),
        analysis.largest_real_part()
    );
    assert!(
        miss <= tolerance,
        "over DDS: {mean:?} vs predicted {predicted:?}: {miss:e} m > {tolerance:e} m"
    );
}

//! The mock estimator over real DDS on loopback: a test participant commands contact forces
//! and reads back the published CoM states. Each test has its own domain (161–170); every wait
//! is bounded and says what never arrived. The DDS tests run one at a time
//! ([`ros_support::serial_dds_test`]): parallel 1 kHz loops would starve each other on a small
//! machine.

mod ros_support;

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use dcm_walking::core::types::GRAVITY;
use dcm_walking::ros::args::{ArgsError, ParamValue, Parameters};
use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
use dcm_walking::ros::mock::{run, MockConfig, MockError, MockReport};
use dcm_walking::ros::msg::{ComState, Header, Vector3, Wrench, WrenchStamped};
use dcm_walking::ros::qos::stream_publisher_qos;
use dcm_walking::ros::qos::{create_publisher, create_subscription, reliable_subscription_qos};
use dcm_walking::ros::topics;
use ros2_client::{Context, Node, Subscription};
use ros_support::{assert_refuses_parameter, join_within, serial_dds_test, STOP_TIMEOUT};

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
        let mut node = new_node(&context, "/", name, false).unwrap();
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
    let mass = MockConfig::default().mass;
    let surplus = 10.0;
    let observer = Observer::new(
        DOMAIN_CONSTANT_FORCE,
        "mock_test_observer",
        topics::COM_STATE,
    );
    let mut commander = new_node(&observer.context, "/", "mock_test_commander", false).unwrap();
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
    assert_eq!(config.mass, mass);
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
    assert_eq!(one_push(0.2).unwrap().pushes.len(), 1);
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
    assert!(none.pushes.is_empty());
    // A configuration built in code is checked by run() before any DDS is touched.
    let bad = MockConfig {
        mass: 0.0,
        ..MockConfig::default()
    };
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
            env!("CARGO_BIN_EXE_mock_estimator"),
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
    let mut child = Command::new(env!("CARGO_BIN_EXE_mock_estimator"))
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

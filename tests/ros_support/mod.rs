//! Helpers shared by the ROS/DDS integration tests: the interop Python and its child processes,
//! the node and mock estimator on threads, a setpoint recorder, and the lock that runs the DDS
//! tests of one test binary one at a time.

#![allow(dead_code)] // each test file uses a subset

#[path = "../exe_support/mod.rs"]
pub mod exe_support;
pub mod walk_checks;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

static DDS_TESTS: Mutex<()> = Mutex::new(());

/// Takes the lock that serialises the DDS tests of this test binary; hold the guard for the
/// whole test (bind it first, so it is dropped last). The tests of a binary run in parallel
/// threads, and two 1 kHz node + estimator pairs on a loaded 2-core machine starve each other's
/// loops, so rate checks such as "95 % of the ticks arrived" would fail for reasons unrelated
/// to the code. A test that failed while holding the lock poisons it; the next test takes it
/// anyway (the protected state is nothing).
pub fn serial_dds_test() -> MutexGuard<'static, ()> {
    DDS_TESTS.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Joins `handle` if its thread ends within `timeout` (polled every 5 ms); otherwise leaves it
/// running (detached) and returns an error naming `what` did not stop. A panic in the thread
/// is an error naming `what` too.
pub fn join_within<T>(handle: JoinHandle<T>, timeout: Duration, what: &str) -> Result<T, String> {
    let deadline = Instant::now() + timeout;
    while !handle.is_finished() {
        if Instant::now() >= deadline {
            return Err(format!("the {what} did not stop within {timeout:?}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    handle.join().map_err(|_| format!("the {what} panicked"))
}

/// Runs the executable `exe` (named `name` in its messages) with `--ros-args -p param`
/// and asserts it refuses it: exit status 2 and one line on stderr, `name: ...`, containing
/// `needle`. It must stop before DDS; `ROS_DOMAIN_ID` is set to `domain` (and the range to
/// `LOCALHOST`) in case it does not.
pub fn assert_refuses_parameter(exe: &str, name: &str, param: &str, needle: &str, domain: u16) {
    let out = Command::new(exe)
        .args(["--ros-args", "-p", param])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RUST_LOG", "off")
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {exe}: {e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{param}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{param}: {stderr}");
    assert!(
        stderr.starts_with(&format!("{name}: ")) && stderr.contains(needle),
        "{param}: {stderr}"
    );
}

/// How long a node or mock thread may take to stop after its shutdown flag is set (each
/// checks the flag every tick; dropping the participant takes a few milliseconds).
pub const STOP_TIMEOUT: Duration = Duration::from_secs(10);

/// The Python of the interop tests: `$DCM_WALKING_PYTHON`, else `.venv/bin/python` of the
/// crate. Panics with what to do when it does not exist (the tests must fail, not skip).
pub fn python() -> PathBuf {
    let path = match std::env::var_os("DCM_WALKING_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
    };
    assert!(
        path.exists(),
        "the interop tests need a Python with cyclonedds, catkin_pkg and rosbags at {} \
         (run scripts/setup, or set DCM_WALKING_PYTHON)",
        path.display()
    );
    path
}

/// Path of a script in tests/interop/.
pub fn interop_script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/interop")
        .join(name)
}

/// Path of a file in the crate.
pub fn crate_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// What a finished child printed.
pub struct ChildOutput {
    /// Exit status (None when killed by a signal).
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

/// A Python script run as a child process on a given ROS domain.
pub struct PythonChild {
    child: Option<Child>,
    what: String,
}

impl PythonChild {
    /// Starts `script args...` with ROS_DOMAIN_ID=`domain`, stdout/stderr captured.
    pub fn spawn(domain: u16, script: &Path, args: &[&str]) -> PythonChild {
        let child = Command::new(python())
            .arg(script)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("PYTHONUNBUFFERED", "1")
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", script.display()));
        PythonChild {
            child: Some(child),
            what: format!("{} {}", script.display(), args.join(" ")),
        }
    }

    /// True while the child has not exited.
    pub fn is_running(&mut self) -> bool {
        match self.child.as_mut() {
            Some(c) => matches!(c.try_wait(), Ok(None)),
            None => false,
        }
    }

    fn collect(&mut self) -> ChildOutput {
        let Some(mut child) = self.child.take() else {
            return ChildOutput {
                code: None,
                stdout: String::new(),
                stderr: String::new(),
            };
        };
        let status = child.wait().ok();
        let mut stdout = String::new();
        let mut stderr = String::new();
        if let Some(mut s) = child.stdout.take() {
            let _ = s.read_to_string(&mut stdout);
        }
        if let Some(mut s) = child.stderr.take() {
            let _ = s.read_to_string(&mut stderr);
        }
        ChildOutput {
            code: status.and_then(|s| s.code()),
            stdout,
            stderr,
        }
    }

    /// Waits (at most 30 s) for the child and asserts it exited 0, showing its output if not.
    pub fn finish(mut self) -> ChildOutput {
        let deadline = Instant::now() + Duration::from_secs(30);
        while self.is_running() {
            if Instant::now() > deadline {
                let out = self.kill_and_output();
                panic!("{} did not exit within 30 s:\n{out}", self.what);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let out = self.collect();
        assert_eq!(
            out.code,
            Some(0),
            "{} failed:\nstdout:\n{}\nstderr:\n{}",
            self.what,
            out.stdout,
            out.stderr
        );
        out
    }

    /// Kills the child (if still running) and returns what it printed, for a failure message.
    pub fn kill_and_output(&mut self) -> String {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
        }
        let out = self.collect();
        format!("stdout:\n{}\nstderr:\n{}", out.stdout, out.stderr)
    }
}

impl Drop for PythonChild {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// How the node thread ended.
pub type NodeOutcome = Result<dcm_walking::ros::node::NodeReport, String>;
/// How the mock estimator thread ended.
pub type MockOutcome = Result<dcm_walking_tools::mock::MockReport, String>;

/// The node and the mock estimator running on threads of their own (separate participants)
/// on one loopback domain; dropping it stops both and waits (bounded) for them.
pub struct Running {
    node_stop: Arc<AtomicBool>,
    mock_stop: Arc<AtomicBool>,
    node: Option<JoinHandle<NodeOutcome>>,
    mock: Option<JoinHandle<MockOutcome>>,
}

const NODE_THREAD: &str = "node thread (dcm_walking::ros::node::run)";
const MOCK_THREAD: &str = "mock estimator thread (dcm_walking_tools::mock::run)";

impl Running {
    /// Starts the node (default configuration) and the mock estimator (default) on `domain`.
    pub fn start(domain: u16) -> Running {
        Running::start_with(domain, dcm_walking::ros::node::NodeConfig::default())
    }

    /// Starts the node with `config` and the mock estimator (default) on `domain`.
    pub fn start_with(domain: u16, config: dcm_walking::ros::node::NodeConfig) -> Running {
        Running::start_both(
            domain,
            config,
            dcm_walking_tools::mock::MockConfig::default(),
        )
    }

    /// Starts the node with `config` and the mock estimator with `mock` on `domain`.
    pub fn start_both(
        domain: u16,
        config: dcm_walking::ros::node::NodeConfig,
        mock: dcm_walking_tools::mock::MockConfig,
    ) -> Running {
        use dcm_walking::ros::context::DdsConfig;
        let dds = DdsConfig::loopback(domain).unwrap();
        let node_stop = Arc::new(AtomicBool::new(false));
        let mock_stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&node_stop);
        let node = std::thread::spawn(move || {
            dcm_walking::ros::node::run(&dds, config, &flag).map_err(|e| e.to_string())
        });
        let flag = Arc::clone(&mock_stop);
        let mock = std::thread::spawn(move || {
            dcm_walking_tools::mock::run(&dds, mock, &flag).map_err(|e| e.to_string())
        });
        Running {
            node_stop,
            mock_stop,
            node: Some(node),
            mock: Some(mock),
        }
    }

    /// Panics with the node's or mock's error if either has already stopped (a mock stopped
    /// by [`Running::stop_mock`] does not count).
    pub fn assert_alive(&mut self) {
        for (what, finished) in [
            (
                "node",
                self.node.as_ref().is_some_and(JoinHandle::is_finished),
            ),
            (
                "mock estimator",
                self.mock.as_ref().is_some_and(JoinHandle::is_finished),
            ),
        ] {
            if finished {
                let (n, m) = self.stop_both();
                panic!("the {what} stopped early: node {n:?}, mock {m:?}");
            }
        }
    }

    /// Stops the mock estimator alone (the node keeps running without estimates) and returns
    /// its report; panics if it did not stop within [`STOP_TIMEOUT`] or failed.
    pub fn stop_mock(&mut self) -> dcm_walking_tools::mock::MockReport {
        self.mock_stop.store(true, Ordering::Relaxed);
        let handle = self
            .mock
            .take()
            .expect("the mock estimator was already stopped");
        match join_within(handle, STOP_TIMEOUT, MOCK_THREAD).and_then(|r| r) {
            Ok(report) => report,
            Err(e) => panic!("mock estimator: {e}"),
        }
    }

    /// Sets both shutdown flags and joins both threads, each within [`STOP_TIMEOUT`]; one that
    /// did not stop (left detached) or panicked is an `Err` naming it.
    fn stop_both(&mut self) -> (Option<NodeOutcome>, Option<MockOutcome>) {
        self.node_stop.store(true, Ordering::Relaxed);
        self.mock_stop.store(true, Ordering::Relaxed);
        let n = self
            .node
            .take()
            .map(|h| join_within(h, STOP_TIMEOUT, NODE_THREAD).and_then(|r| r));
        let m = self
            .mock
            .take()
            .map(|h| join_within(h, STOP_TIMEOUT, MOCK_THREAD).and_then(|r| r));
        (n, m)
    }

    /// Stops both and returns the node's report (panics if either failed or did not stop).
    pub fn stop(mut self) -> dcm_walking::ros::node::NodeReport {
        let (n, m) = self.stop_both();
        if let Some(Err(e)) = m {
            panic!("mock estimator: {e}");
        }
        match n {
            Some(Ok(report)) => report,
            Some(Err(e)) => panic!("node: {e}"),
            None => panic!("node: already stopped"),
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.stop_both();
    }
}

/// A recorder participant subscribed to `/dcm/setpoint`.
pub struct SetpointRecorder {
    subscription: ros2_client::Subscription<dcm_walking::ros::msg::Setpoint>,
    _node: ros2_client::Node,
    _context: ros2_client::Context,
}

impl SetpointRecorder {
    /// A recorder on `domain`.
    pub fn new(domain: u16) -> SetpointRecorder {
        use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
        use dcm_walking::ros::qos::{create_subscription, reliable_subscription_qos};
        let context = dds_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
        let mut node = new_node(&context, "/", "test_setpoint_recorder").unwrap();
        let subscription = create_subscription(
            &mut node,
            dcm_walking::ros::topics::SETPOINT,
            reliable_subscription_qos(),
        )
        .unwrap();
        SetpointRecorder {
            subscription,
            _node: node,
            _context: context,
        }
    }

    /// Every setpoint that arrives within `span` (polled every millisecond).
    pub fn record_for(&self, span: Duration) -> Vec<dcm_walking::ros::msg::Setpoint> {
        let end = Instant::now() + span;
        let mut out = Vec::new();
        while Instant::now() < end {
            while let Ok(Some((s, _))) = self.subscription.take() {
                out.push(s);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        out
    }

    /// Waits (at most `timeout`) for a first setpoint; panics naming the topic otherwise.
    pub fn wait_first(&self, timeout: Duration) -> dcm_walking::ros::msg::Setpoint {
        self.wait_for(
            "any setpoint (node and mock estimator not talking)",
            timeout,
            |_| true,
        )
    }

    /// Waits (at most `timeout`) for a setpoint for which `wanted` holds and returns it;
    /// panics naming `what` never arrived (and the last setpoint seen) otherwise.
    pub fn wait_for(
        &self,
        what: &str,
        timeout: Duration,
        wanted: impl Fn(&dcm_walking::ros::msg::Setpoint) -> bool,
    ) -> dcm_walking::ros::msg::Setpoint {
        let end = Instant::now() + timeout;
        let mut last = None;
        loop {
            while let Ok(Some((s, _))) = self.subscription.take() {
                if wanted(&s) {
                    return s;
                }
                last = Some(s);
            }
            assert!(
                Instant::now() < end,
                "no setpoint on /dcm/setpoint within {timeout:?}: {what}; last seen: {last:?}"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

/// A message as a serde value (field names in struct order).
pub fn to_value<M: serde::Serialize>(m: &M) -> serde_json::Value {
    serde_json::to_value(m).unwrap()
}

/// Compares the Rust struct (as a serde value: field names in struct order) with the message
/// rosbags decoded (field names in .msg order): same names in the same order, same values.
pub fn assert_same(rust: &serde_json::Value, ros: &serde_json::Value, path: &str) {
    match (rust, ros) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let ka: Vec<&String> = a.keys().collect();
            let kb: Vec<&String> = b.keys().collect();
            assert_eq!(ka, kb, "{path}: field names/order differ (Rust vs .msg)");
            for (k, v) in a {
                assert_same(v, &b[k], &format!("{path}.{k}"));
            }
        }
        (serde_json::Value::Array(a), serde_json::Value::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{path}: length");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_same(x, y, &format!("{path}[{i}]"));
            }
        }
        (serde_json::Value::Number(a), serde_json::Value::Number(b)) => {
            assert_eq!(a.as_f64(), b.as_f64(), "{path}");
        }
        (a, b) => assert_eq!(a, b, "{path}"),
    }
}

/// One message for the CDR comparison with rosbags: its ROS type name, its CDR bytes (as
/// RustDDS encodes them) and its serde value.
pub type CdrCase = (String, Vec<u8>, serde_json::Value);

/// The [`CdrCase`] of `m`.
pub fn cdr_case<M: dcm_walking::ros::msg::RosMessage>(m: M) -> CdrCase {
    use rustdds::no_key::SerializerAdapter;
    let bytes = <rustdds::CDRSerializerAdapter<M> as SerializerAdapter<M>>::to_bytes(&m)
        .unwrap()
        .to_vec();
    (
        format!("{}/msg/{}", M::PACKAGE, M::NAME),
        bytes,
        to_value(&m),
    )
}

/// Writes `cases` as `NAME HEX` lines into `cases.txt` in a fresh temporary directory named
/// after `tag` and this process; returns the directory and the file (remove the directory
/// when done).
pub fn write_cdr_cases(tag: &str, cases: &[CdrCase]) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("dcm_walking_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("cases.txt");
    let text: String = cases
        .iter()
        .map(|(name, bytes, _)| {
            let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
            format!("{name} {hex}\n")
        })
        .collect();
    std::fs::write(&file, text).unwrap();
    (dir, file)
}

// ---------------------------------------------------------------------------------------------
// Built executables as child processes, and topics recorded on a thread of their own
// (tests/ros_faults.rs).

/// A built executable (`env!("CARGO_BIN_EXE_...")`) run as a child process on one loopback
/// domain (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`), its stdout and stderr in files (a full
/// pipe cannot stall it). Dropping it kills it (SIGKILL) if it still runs; its files are
/// removed unless the thread is panicking (their paths are in every failure message).
pub struct ExeChild {
    what: String,
    child: Option<Child>,
    stdout: PathBuf,
    stderr: PathBuf,
    status: Option<std::process::ExitStatus>,
}

impl ExeChild {
    /// Starts `exe args...` on `domain` with `RUST_LOG=info` (the executables log their state
    /// changes and, on a clean stop, their final counters to stderr) and `env` added; `tag`
    /// names its log files and messages.
    pub fn spawn(exe: &str, args: &[&str], env: &[(&str, &str)], domain: u16, tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("dcm_walking_children_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let stdout = dir.join(format!("{tag}.out"));
        let stderr = dir.join(format!("{tag}.err"));
        let what = format!("{tag} ({exe} {})", args.join(" "));
        let child = Command::new(exe)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("ROS_LOCALHOST_ONLY")
            .env_remove("ROS_STATIC_PEERS")
            .env("RUST_LOG", "info,rustdds=error,ros2_client=error")
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout).unwrap())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        ExeChild {
            what,
            child: Some(child),
            stdout,
            stderr,
            status: None,
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// True while the process has not exited.
    pub fn is_running(&mut self) -> bool {
        if let Some(c) = self.child.as_mut() {
            if let Ok(Some(status)) = c.try_wait() {
                self.status = Some(status);
            }
        }
        self.status.is_none() && self.child.is_some()
    }

    /// What it printed so far on stdout.
    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.stdout).unwrap_or_default()
    }

    /// What it printed so far on stderr.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// Its name, command line, log files and output so far, for a failure message.
    pub fn output(&self) -> String {
        format!(
            "{} [{} / {}]\n--- stdout:\n{}--- stderr:\n{}",
            self.what,
            self.stdout.display(),
            self.stderr.display(),
            self.stdout(),
            self.stderr()
        )
    }

    /// Waits (at most `timeout`) for a line of stdout starting with `prefix` and returns it;
    /// panics naming `what` never came (and what the process printed) otherwise, or when the
    /// process exits first.
    pub fn wait_stdout_line(&mut self, prefix: &str, timeout: Duration, what: &str) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(line) = self.stdout().lines().find(|l| l.starts_with(prefix)) {
                return line.to_owned();
            }
            assert!(
                self.is_running(),
                "{what} never came: the process exited\n{}",
                self.output()
            );
            assert!(
                Instant::now() < deadline,
                "{what} never came within {timeout:?}\n{}",
                self.output()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits (at most `timeout`) for the process to exit and returns its status; kills it and
    /// panics naming it otherwise.
    pub fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let deadline = Instant::now() + timeout;
        while self.is_running() {
            if Instant::now() > deadline {
                let _ = self.kill();
                panic!("did not exit within {timeout:?}: {}", self.output());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.status.expect("the process was never started")
    }

    /// SIGKILL (no clean-up of any kind: its participant is not disposed, so its peers keep
    /// it until its lease runs out) and reaps it; returns its status.
    pub fn kill(&mut self) -> std::process::ExitStatus {
        if let Some(status) = self.status {
            return status;
        }
        let child = self.child.as_mut().expect("the process was never started");
        let _ = child.kill();
        let status = child.wait().expect("cannot reap a killed child");
        self.status = Some(status);
        status
    }

    /// SIGINT, then waits (at most [`STOP_TIMEOUT`]) for a clean exit (status 0); returns
    /// stderr, where the executables log their final counters.
    pub fn interrupt(&mut self) -> String {
        assert!(
            self.is_running(),
            "exited before it was stopped: {}",
            self.output()
        );
        // SAFETY: kill(2) has no memory preconditions; the pid is our own unreaped child.
        let sent = unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGINT) };
        assert_eq!(sent, 0, "cannot send SIGINT to {}", self.what);
        let status = self.wait_exit(STOP_TIMEOUT);
        assert_eq!(status.code(), Some(0), "after SIGINT: {}", self.output());
        self.stderr()
    }
}

impl ExeChild {
    /// Sends `signal` (e.g. `libc::SIGSTOP`, `libc::SIGCONT`) to the child.
    pub fn signal(&mut self, signal: libc::c_int) {
        assert!(self.is_running(), "exited: {}", self.output());
        // SAFETY: kill(2) has no memory preconditions; the pid is our own unreaped child.
        let sent = unsafe { libc::kill(self.pid() as libc::pid_t, signal) };
        assert_eq!(sent, 0, "cannot send signal {signal} to {}", self.what);
    }
}

impl Drop for ExeChild {
    fn drop(&mut self) {
        if self.is_running() {
            let _ = self.kill();
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_file(&self.stdout);
            let _ = std::fs::remove_file(&self.stderr);
            // The directory goes with its last file.
            if let Some(dir) = self.stdout.parent() {
                let _ = std::fs::remove_dir(dir);
            }
        }
    }
}

/// Every sample of one topic, taken by a thread of its own (a participant of its own on a
/// loopback domain) as soon as it arrives, each with the instant it was taken: the test thread
/// can start and kill processes without losing samples. Dropping it stops the thread.
pub struct TopicLog<M> {
    samples: Arc<Mutex<Vec<(Instant, M)>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    topic: String,
}

/// Reliable, volatile, keep last 1000: a recorder that never loses a sample to its own
/// history while the test thread is busy (the writer's window is the writer's; this reader
/// acknowledges on receipt).
pub fn deep_reliable_qos() -> ros2_client::QosProfile {
    dcm_walking::ros::qos::reliable_subscription_qos()
        .history(ros2_client::qos::History::KeepLast { depth: 1000 })
}

/// Best effort, volatile, keep last 1000: a recorder that can never hold the writer back.
pub fn deep_best_effort_qos() -> ros2_client::QosProfile {
    dcm_walking::ros::qos::latest_only_subscription_qos()
        .history(ros2_client::qos::History::KeepLast { depth: 1000 })
}

impl<M: dcm_walking::ros::msg::RosMessage + Clone + Send> TopicLog<M> {
    /// Starts recording `topic` on `domain` with `qos`, as node `name`; returns once the
    /// subscription exists.
    pub fn start(domain: u16, topic: &str, qos: ros2_client::QosProfile, name: &str) -> Self {
        use dcm_walking::ros::context::{dds_context, new_node, DdsConfig};
        let samples = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = {
            let (samples, stop, topic, name) = (
                Arc::clone(&samples),
                Arc::clone(&stop),
                topic.to_owned(),
                name.to_owned(),
            );
            std::thread::Builder::new()
                .name(format!("log {topic}"))
                .spawn(move || {
                    let context = dds_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
                    let mut node = new_node(&context, "/", &name).unwrap();
                    let subscription =
                        dcm_walking::ros::qos::create_subscription::<M>(&mut node, &topic, qos)
                            .unwrap();
                    let _ = ready_tx.send(());
                    while !stop.load(Ordering::Relaxed) {
                        let mut got = Vec::new();
                        while let Ok(Some((m, _))) = subscription.take() {
                            got.push((Instant::now(), m));
                        }
                        if !got.is_empty() {
                            samples
                                .lock()
                                .unwrap_or_else(PoisonError::into_inner)
                                .extend(got);
                        }
                        std::thread::sleep(Duration::from_micros(500));
                    }
                })
                .unwrap()
        };
        ready_rx
            .recv_timeout(STOP_TIMEOUT)
            .unwrap_or_else(|_| panic!("the recorder of {topic} did not start"));
        TopicLog {
            samples,
            stop,
            thread: Some(thread),
            topic: topic.to_owned(),
        }
    }

    /// Samples recorded so far.
    pub fn len(&self) -> usize {
        self.samples
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    /// A copy of the samples from index `from` on, with their arrival instants.
    pub fn since(&self, from: usize) -> Vec<(Instant, M)> {
        let samples = self.samples.lock().unwrap_or_else(PoisonError::into_inner);
        samples.get(from..).map(<[_]>::to_vec).unwrap_or_default()
    }

    /// Waits (at most `timeout`) for a sample at index `from` or later for which `wanted`
    /// holds; returns its index, arrival and value. Panics naming `what` (and the last
    /// sample seen) otherwise.
    pub fn wait_for(
        &self,
        from: usize,
        what: &str,
        timeout: Duration,
        wanted: impl Fn(&M) -> bool,
    ) -> (usize, Instant, M) {
        let deadline = Instant::now() + timeout;
        let mut next = from;
        loop {
            {
                let samples = self.samples.lock().unwrap_or_else(PoisonError::into_inner);
                if let Some(i) = (next..samples.len()).find(|&i| wanted(&samples[i].1)) {
                    return (i, samples[i].0, samples[i].1.clone());
                }
                next = next.max(samples.len());
                if Instant::now() >= deadline {
                    panic!(
                        "nothing on {} within {timeout:?}: {what}; last seen: {:?}",
                        self.topic,
                        samples.last().map(|s| to_value(&s.1))
                    );
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl<M> Drop for TopicLog<M> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = join_within(thread, STOP_TIMEOUT, "topic recorder");
        }
    }
}

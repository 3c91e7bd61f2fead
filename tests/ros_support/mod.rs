//! Helpers shared by the ROS/DDS integration tests: the interop Python and its child processes.

#![allow(dead_code)] // each test file uses a subset

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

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
pub type MockOutcome = Result<dcm_walking::ros::mock::MockReport, String>;

/// The node and the mock estimator running on threads of their own (separate participants)
/// on one loopback domain; dropping it stops both and waits for them.
pub struct Running {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    node: Option<std::thread::JoinHandle<NodeOutcome>>,
    mock: Option<std::thread::JoinHandle<MockOutcome>>,
}

impl Running {
    /// Starts the node (default configuration) and the mock estimator (default) on `domain`.
    pub fn start(domain: u16) -> Running {
        use dcm_walking::ros::context::DdsConfig;
        use std::sync::atomic::AtomicBool;
        use std::sync::Arc;
        let dds = DdsConfig::loopback(domain).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let node_stop = Arc::clone(&stop);
        let node = std::thread::spawn(move || {
            dcm_walking::ros::node::run(
                &dds,
                dcm_walking::ros::node::NodeConfig::default(),
                &node_stop,
            )
            .map_err(|e| e.to_string())
        });
        let mock_stop = Arc::clone(&stop);
        let mock = std::thread::spawn(move || {
            dcm_walking::ros::mock::run(
                &dds,
                dcm_walking::ros::mock::MockConfig::default(),
                &mock_stop,
            )
            .map_err(|e| e.to_string())
        });
        Running {
            stop,
            node: Some(node),
            mock: Some(mock),
        }
    }

    /// Panics with the node's or mock's error if either has already stopped.
    pub fn assert_alive(&mut self) {
        for (what, finished) in [
            ("node", self.node.as_ref().is_some_and(|h| h.is_finished())),
            (
                "mock estimator",
                self.mock.as_ref().is_some_and(|h| h.is_finished()),
            ),
        ] {
            if finished {
                let (n, m) = self.stop_both();
                panic!("the {what} stopped early: node {n:?}, mock {m:?}");
            }
        }
    }

    fn stop_both(&mut self) -> (Option<NodeOutcome>, Option<MockOutcome>) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let n = self
            .node
            .take()
            .map(|h| h.join().unwrap_or_else(|_| Err("node panicked".into())));
        let m = self
            .mock
            .take()
            .map(|h| h.join().unwrap_or_else(|_| Err("mock panicked".into())));
        (n, m)
    }

    /// Stops both and returns the node's report (panics if either failed).
    pub fn stop(mut self) -> dcm_walking::ros::node::NodeReport {
        let (n, m) = self.stop_both();
        m.expect("mock estimator joined")
            .expect("mock estimator ran");
        n.expect("node joined").expect("node ran")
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
        use dcm_walking::ros::context::{loopback_context, new_node, DdsConfig};
        use dcm_walking::ros::qos::{create_subscription, reliable_subscription_qos};
        let context = loopback_context(&DdsConfig::loopback(domain).unwrap()).unwrap();
        let mut node = new_node(&context, "/", "test_setpoint_recorder", false).unwrap();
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
        let end = Instant::now() + timeout;
        loop {
            if let Ok(Some((s, _))) = self.subscription.take() {
                return s;
            }
            assert!(
                Instant::now() < end,
                "no setpoint on /dcm/setpoint within {timeout:?} (node and mock estimator not talking)"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

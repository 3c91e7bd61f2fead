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

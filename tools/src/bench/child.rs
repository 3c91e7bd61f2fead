//! The bench's child processes (node, mock estimator, load processes): started with a
//! parent-death signal, so none outlives a bench that is killed, and stopped when their guard
//! is dropped (SIGINT, then SIGKILL after [`STOP_TIMEOUT`]), on every exit path.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};

/// Longest wait for a child process to stop after SIGINT before SIGKILL.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// A child process that is stopped when dropped: SIGINT, then SIGKILL after [`STOP_TIMEOUT`].
/// Its stderr is collected (last 1000 lines).
pub(super) struct ChildGuard {
    name: String,
    child: Child,
    log: Arc<Mutex<Vec<String>>>,
    reader: Option<JoinHandle<()>>,
}

/// Asks the kernel to send `signal` to this process when its parent thread exits (called in
/// the child between fork and exec).
fn set_parent_death_signal(signal: libc::c_int) -> std::io::Result<()> {
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes an integer signal number and touches no memory.
    let rc = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, signal as libc::c_ulong, 0, 0, 0) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

impl ChildGuard {
    /// Starts `command` (stdin and stdout null, stderr collected); `death_signal` is what the
    /// child gets should this thread die first. Call from the main thread (the signal follows
    /// the thread that forked).
    pub(super) fn spawn(
        name: &str,
        mut command: Command,
        death_signal: libc::c_int,
    ) -> Result<ChildGuard> {
        command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        // SAFETY: the closure only calls prctl, which is async-signal-safe, between fork and
        // exec; it allocates nothing and takes no lock.
        unsafe {
            command.pre_exec(move || set_parent_death_signal(death_signal));
        }
        let mut child = command
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        let log = Arc::new(Mutex::new(Vec::new()));
        let reader = child.stderr.take().map(|stderr| {
            let log = Arc::clone(&log);
            std::thread::spawn(move || {
                for line in BufReader::new(stderr).lines() {
                    let Ok(line) = line else { break };
                    if let Ok(mut log) = log.lock() {
                        if log.len() >= 1000 {
                            log.remove(0);
                        }
                        log.push(line);
                    }
                }
            })
        });
        Ok(ChildGuard {
            name: name.to_owned(),
            child,
            log,
            reader,
        })
    }

    pub(super) fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if it has exited.
    fn exited(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    pub(super) fn log_text(&self) -> String {
        self.log.lock().map(|l| l.join("\n")).unwrap_or_default()
    }

    /// Fails when the child has exited, with its status and stderr.
    pub(super) fn check_running(&mut self) -> Result<()> {
        if let Some(status) = self.exited() {
            bail!(
                "{} exited early ({status}); its stderr:\n{}",
                self.name,
                self.log_text()
            );
        }
        Ok(())
    }

    /// SIGINT, wait up to `timeout`, then SIGKILL; returns the exit status.
    pub(super) fn stop(&mut self, timeout: Duration) -> Option<ExitStatus> {
        if let Some(status) = self.exited() {
            return Some(status);
        }
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: kill() with a pid of our own unreaped child and a valid signal number.
            unsafe {
                libc::kill(pid, libc::SIGINT);
            }
        }
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Some(status) = self.exited() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        self.stop(STOP_TIMEOUT);
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

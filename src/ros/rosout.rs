//! `/rosout` for the DDS threads of a node: the `log` records of a thread that a node
//! attached ([`RosoutHandle::attach`]) also go to that node's `/rosout` writer
//! (`rcl_interfaces/Log`, with the node's logger name, e.g. `robot.walker`).
//!
//! Only this crate's records at info and above are forwarded (not RustDDS's or ros2-client's),
//! whatever `RUST_LOG` says for stderr. The attachment is per thread, so several nodes in one
//! process (the tests, the demo) each log to their own `/rosout` name, and a thread that is not
//! attached never touches DDS: the control loop never is, so its rare warnings (scheduler
//! refused) go to stderr only and the loop never writes to DDS. [`install`] makes the bridge
//! the process's logger (the executables do it in [`crate::ros::exe::main_with`]).

use std::cell::{Cell, RefCell};

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::LogLevel;
use ros2_client::{NodeLoggingHandle, RosoutRaw};

thread_local! {
    static ATTACHED: RefCell<Option<RosoutHandle>> = const { RefCell::new(None) };
    static FORWARDING: Cell<bool> = const { Cell::new(false) };
}

/// A node's `/rosout` writer and logger name, to attach to one thread.
pub struct RosoutHandle {
    handle: NodeLoggingHandle,
    logger_name: String,
}

impl std::fmt::Debug for RosoutHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosoutHandle")
            .field("logger_name", &self.logger_name)
            .finish_non_exhaustive()
    }
}

/// The ROS 2 logger name of node `name` in `namespace` (rcl's: the namespace segments and the
/// name joined by dots, `/robot` + `walker` → `robot.walker`).
pub fn logger_name(namespace: &str, name: &str) -> String {
    namespace
        .split('/')
        .filter(|s| !s.is_empty())
        .chain(std::iter::once(name))
        .collect::<Vec<_>>()
        .join(".")
}

/// Detaches the thread's node when dropped (so the node's writer does not outlive it).
#[derive(Debug)]
pub struct Attached(());

impl Drop for Attached {
    fn drop(&mut self) {
        ATTACHED.with(|a| a.borrow_mut().take());
    }
}

impl RosoutHandle {
    /// The handle of `node`, logging as `logger_name`.
    pub fn new(node: &ros2_client::Node, logger_name: String) -> RosoutHandle {
        RosoutHandle {
            handle: node.logging_handle(),
            logger_name,
        }
    }

    /// From now until the guard is dropped, this thread's records also go to the node's
    /// `/rosout`.
    pub fn attach(self) -> Attached {
        ATTACHED.with(|a| *a.borrow_mut() = Some(self));
        Attached(())
    }
}

fn level(l: log::Level) -> Option<LogLevel> {
    match l {
        log::Level::Error => Some(LogLevel::Error),
        log::Level::Warn => Some(LogLevel::Warn),
        log::Level::Info => Some(LogLevel::Info),
        log::Level::Debug | log::Level::Trace => None,
    }
}

/// Sends `record` to the `/rosout` of the node attached to this thread, if any.
fn forward(record: &log::Record<'_>) {
    let Some(level) = level(record.level()) else {
        return;
    };
    if !record.target().starts_with("dcm_walking") || FORWARDING.with(Cell::get) {
        return;
    }
    FORWARDING.with(|f| f.set(true));
    ATTACHED.with(|a| {
        if let Some(h) = a.borrow().as_ref() {
            h.handle.rosout_raw(
                Time::now(),
                level,
                &h.logger_name,
                &record.args().to_string(),
                record.file().unwrap_or(""),
                record.module_path().unwrap_or(""),
                record.line().unwrap_or(0),
            );
        }
    });
    FORWARDING.with(|f| f.set(false));
}

struct Bridge {
    stderr: env_logger::Logger,
}

impl log::Log for Bridge {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        self.stderr.enabled(metadata) || metadata.level() <= log::Level::Info
    }

    fn log(&self, record: &log::Record<'_>) {
        if self.stderr.enabled(record.metadata()) {
            self.stderr.log(record);
        }
        forward(record);
    }

    fn flush(&self) {
        self.stderr.flush();
    }
}

/// Makes the bridge the process's logger: stderr as `env_logger` with `RUST_LOG` (default
/// `default_filter`), and `/rosout` for attached threads. Does nothing when a logger is set
/// already.
pub fn install(default_filter: &str) {
    let stderr =
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default_filter))
            .build();
    let max = stderr.filter().max(log::LevelFilter::Info);
    if log::set_boxed_logger(Box::new(Bridge { stderr })).is_ok() {
        log::set_max_level(max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_follow_rcl() {
        assert_eq!(logger_name("/", "dcm_walking"), "dcm_walking");
        assert_eq!(logger_name("/robot/legs", "walker"), "robot.legs.walker");
    }
}

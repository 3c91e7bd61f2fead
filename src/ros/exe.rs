//! What the executables (`dcm_walking_node`, `mock_estimator`) share: logging, `--ros-args`,
//! the signal handler and exit statuses.

use std::fmt::Display;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::args::RosArgs;

/// Exit status for a bad command line, parameter or environment variable.
pub const EXIT_USAGE: u8 = 2;
/// Exit status when DDS could not be set up or the loop died.
pub const EXIT_RUNTIME: u8 = 1;

/// Why an executable stops early: its exit status and a one-line message.
pub type Failure = (u8, String);

/// A usage failure (exit status [`EXIT_USAGE`]) with `error`'s message.
pub fn usage(error: &dyn Display) -> Failure {
    (EXIT_USAGE, error.to_string())
}

/// Runs an executable's body: sets up logging (RustDDS logs every discovery event at info and
/// warn, so its level defaults to error; `RUST_LOG` overrides), runs `body`, and turns a
/// failure into `NAME: message` on stderr and its exit status.
pub fn main_with(name: &str, body: impl FnOnce() -> Result<(), Failure>) -> ExitCode {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("info,rustdds=error,ros2_client=error"),
    )
    .init();
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, message)) => {
            eprintln!("{name}: {message}");
            ExitCode::from(code)
        }
    }
}

/// The process's `--ros-args`; any other argument is a usage failure.
pub fn ros_args() -> Result<RosArgs, Failure> {
    let args = RosArgs::parse(std::env::args().skip(1)).map_err(|e| usage(&e))?;
    if let Some(extra) = args.other.first() {
        return Err((
            EXIT_USAGE,
            format!("unexpected argument {extra:?} (only --ros-args ... is accepted)"),
        ));
    }
    Ok(args)
}

/// A flag that SIGINT, SIGTERM and SIGHUP set (ctrlc with its `termination` feature).
pub fn shutdown_on_signal() -> Result<Arc<AtomicBool>, Failure> {
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).map_err(|e| {
        (
            EXIT_RUNTIME,
            format!("cannot install the signal handler: {e}"),
        )
    })?;
    Ok(shutdown)
}

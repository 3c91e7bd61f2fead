//! What the executables (`dcm_walking_node`, `mock_estimator`) share: logging, `--ros-args`,
//! the signal handler and exit statuses.

use std::error::Error;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::args::RosArgs;
use super::param_decl::{help_table, ParamDecl};

/// How an executable that stops early exits (a clean stop exits 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExitStatus {
    /// Exit status 1: DDS could not be set up, the signal handler could not be installed, or
    /// the loop died.
    Runtime,
    /// Exit status 2: a bad command line, parameter or environment variable.
    Usage,
}

impl ExitStatus {
    /// The process exit status.
    pub fn code(self) -> u8 {
        match self {
            ExitStatus::Runtime => 1,
            ExitStatus::Usage => 2,
        }
    }
}

/// Why an executable stops early: its exit status and the error, which [`main_with`] prints
/// as one line.
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct Failure {
    /// How the process exits.
    pub status: ExitStatus,
    /// What went wrong.
    pub error: Box<dyn Error + Send + Sync>,
}

impl Failure {
    /// A failure with exit status [`ExitStatus::Usage`].
    pub fn usage(error: impl Into<Box<dyn Error + Send + Sync>>) -> Failure {
        Failure {
            status: ExitStatus::Usage,
            error: error.into(),
        }
    }

    /// A failure with exit status [`ExitStatus::Runtime`].
    pub fn runtime(error: impl Into<Box<dyn Error + Send + Sync>>) -> Failure {
        Failure {
            status: ExitStatus::Runtime,
            error: error.into(),
        }
    }
}

/// What the shared start-up of the executables refuses or fails at.
#[derive(Debug, thiserror::Error)]
pub enum ExeError {
    /// An argument outside `--ros-args`.
    #[error("unexpected argument {0:?} (only --help or --ros-args ... is accepted)")]
    UnexpectedArgument(String),
    /// The signal handler could not be installed.
    #[error("cannot install the signal handler: {0}")]
    SignalHandler(#[source] ctrlc::Error),
}

/// Runs an executable's body: sets up logging (RustDDS logs every discovery event at info and
/// warn, so its level defaults to error; `RUST_LOG` overrides; the node's DDS threads also log
/// to `/rosout`, [`super::rosout`]), runs `body`, and turns a
/// failure into `NAME: message` on stderr and its exit status.
pub fn main_with(name: &str, body: impl FnOnce() -> Result<(), Failure>) -> ExitCode {
    super::rosout::install("info,rustdds=error,ros2_client=error");
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { status, error }) => {
            eprintln!("{name}: {error}");
            ExitCode::from(status.code())
        }
    }
}

/// What `--help` prints for an executable.
#[derive(Clone, Copy, Debug)]
pub struct Help<'a, D = ParamDecl> {
    /// The executable's name.
    pub name: &'a str,
    /// What it does (one paragraph, already wrapped).
    pub about: &'a str,
    /// Its parameter declarations (or table rows).
    pub parameters: &'a [D],
}

/// The `--help` text: usage, `about`, the ROS arguments understood, and the parameter table
/// ([`help_table`]).
pub fn help_text<D: AsRef<ParamDecl>>(help: &Help<'_, D>) -> String {
    format!(
        "usage: {name} [--help] [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... \
         [-r __node:=NAME] [-r __ns:=/NS] [-r FROM:=TO]... [--log-level LEVEL]]\n\n\
         {about}\n\n\
         Environment: ROS_DOMAIN_ID (0-232), ROS_AUTOMATIC_DISCOVERY_RANGE / \
         ROS_LOCALHOST_ONLY, RUST_LOG.\n\
         Exit status: 0 after a clean stop (SIGINT/SIGTERM) or --help, 2 on a bad command \
         line or parameter, 1 when DDS cannot be set up or a thread died.\n\n\
         Parameters (NAME (type) = default unit, range; \"settable while running\": \
         ros2 param set takes effect at the next tick):\n{table}",
        name = help.name,
        about = help.about,
        table = help_table(help.parameters),
    )
}

/// The process's `--ros-args`; `None` after printing `help` for `-h`/`--help` (outside
/// `--ros-args`); any other argument is a usage failure.
pub fn ros_args<D: AsRef<ParamDecl>>(help: &Help<'_, D>) -> Result<Option<RosArgs>, Failure> {
    let args = RosArgs::parse(std::env::args().skip(1)).map_err(Failure::usage)?;
    if args.other.iter().any(|a| a == "--help" || a == "-h") {
        print!("{}", help_text(help));
        return Ok(None);
    }
    if let Some(extra) = args.other.first() {
        return Err(Failure::usage(ExeError::UnexpectedArgument(extra.clone())));
    }
    Ok(Some(args))
}

/// A flag that SIGINT, SIGTERM and SIGHUP set (ctrlc with its `termination` feature).
pub fn shutdown_on_signal() -> Result<Arc<AtomicBool>, Failure> {
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .map_err(|e| Failure::runtime(ExeError::SignalHandler(e)))?;
    Ok(shutdown)
}

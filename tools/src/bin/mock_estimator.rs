//! `mock_estimator`: the mock CoM estimator node (see `dcm_walking_tools::mock`).
//!
//! ```text
//! mock_estimator [--help] [--ros-args -p NAME:=VALUE ... --params-file FILE -r __node:=NAME -r FROM:=TO]
//! ```
//!
//! Parameters as declared in `MOCK_PARAMETERS` (`--help` prints them; unknown names are
//! refused); `__node`,
//! `__ns` and remaps of `/dcm/contact_wrench` and `/dcm/com_state` apply. `ROS_DOMAIN_ID`
//! selects the domain and `ROS_AUTOMATIC_DISCOVERY_RANGE` / `ROS_LOCALHOST_ONLY` how far it
//! discovers (default `SUBNET`; see `dcm_walking::ros::context`). SIGINT/SIGTERM stop it cleanly (the
//! node and the context are dropped, so peers see it leave at once). Exit status: 0 after a
//! clean stop, 2 on a bad command line or parameter, 1 when DDS cannot be set up or a DDS thread
//! ended (`dcm_walking::ros::watchdog`).

use std::process::ExitCode;

use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::exe::{self, Failure};
use dcm_walking::ros::param_decl::Param;
use dcm_walking::ros::topics;
use dcm_walking_tools::mock::{
    run_with, MockConfig, MockEndpoints, MockError, DEFAULT_NODE_NAME, MOCK_PARAMETERS,
};

const HELP: exe::Help<'static, Param<MockConfig>> = exe::Help {
    name: "mock_estimator",
    about: "The mock CoM estimator: simulates the CoM under the contact force commanded on \
            /dcm/contact_wrench (plus gravity and the disturbances below) and publishes its \
            state on /dcm/com_state at a fixed rate. It serves the ROS 2 parameter services \
            (every parameter is read-only while it runs).",
    parameters: MOCK_PARAMETERS,
};

fn main() -> ExitCode {
    exe::main_with("mock_estimator", run)
}

fn run() -> Result<(), Failure> {
    let Some(args) = exe::ros_args(&HELP)? else {
        return Ok(());
    };
    let node_name = args.node_name_or(DEFAULT_NODE_NAME).to_owned();
    let params = args
        .load_parameters(&args.fully_qualified_name(DEFAULT_NODE_NAME))
        .map_err(Failure::usage)?;
    let config = MockConfig::from_parameters(&params).map_err(Failure::usage)?;
    let dds = DdsConfig::from_env().map_err(Failure::usage)?;
    let endpoints = MockEndpoints {
        namespace: args.namespace().to_owned(),
        command_topic: args.resolve_topic(&node_name, topics::CONTACT_WRENCH),
        state_topic: args.resolve_topic(&node_name, topics::COM_STATE),
        node_name,
    };

    let shutdown = exe::shutdown_on_signal()?;

    match run_with(&dds, &config, &endpoints, &shutdown) {
        Ok(report) => {
            log::info!(
                "stopped after {} steps: {} commands ({} rejected), {} overruns ({} ticks missed), {} sends dropped, {} failed",
                report.steps,
                report.commands_received,
                report.commands_rejected,
                report.overruns,
                report.missed_ticks,
                report.dropped_sends,
                report.failed_sends
            );
            Ok(())
        }
        Err(
            e @ (MockError::Context(_)
            | MockError::Endpoint(_)
            | MockError::Services(_)
            | MockError::Spinner(_)
            | MockError::ThreadSpawn(_)
            | MockError::DdsThreadEnded(_)
            | MockError::WatchdogPanicked),
        ) => Err(Failure::runtime(e)),
        Err(e) => Err(Failure::usage(e)),
    }
}

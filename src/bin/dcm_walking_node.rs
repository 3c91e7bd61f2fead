//! `dcm_walking_node`: the DCM walking controller node (see `dcm_walking::ros::node`).
//!
//! ```text
//! dcm_walking_node [--help] [--ros-args -p NAME:=VALUE ... --params-file FILE -r __node:=NAME -r FROM:=TO]
//! ```
//!
//! Parameters as declared in `NODE_PARAMETERS` (`--help` prints them; unknown names are
//! refused); `__node`,
//! `__ns` and remaps of every `/dcm/...` topic apply. `ROS_DOMAIN_ID` selects the domain and
//! `ROS_AUTOMATIC_DISCOVERY_RANGE` / `ROS_LOCALHOST_ONLY` how far it discovers (default
//! `SUBNET`; see `dcm_walking::ros::context`). SIGINT/SIGTERM set the shutdown flag: the loop ends, the node
//! and the context are dropped (peers see it leave at once) and the node's counters are logged.
//! Exit status: 0 after a clean stop, 2 on a bad command line or parameter, 1 when DDS cannot
//! be set up, the loop died or a DDS thread ended (`dcm_walking::ros::watchdog`).

use std::process::ExitCode;

use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::exe::{self, Failure};
use dcm_walking::ros::node::{run, NodeConfig, NodeError, NODE_PARAMETERS};
use dcm_walking::ros::param_decl::Param;

const HELP: exe::Help<'static, Param<NodeConfig>> = exe::Help {
    name: "dcm_walking_node",
    about: "The DCM walking controller: plans the DCM of each footstep plan on \
            /dcm/footstep_plan, tracks it from the CoM estimates on /dcm/com_state at a fixed \
            rate and publishes the CoM, DCM, VRP and contact-wrench setpoints. It serves the \
            ROS 2 parameter services (ros2 param list/describe/get/set) and logs plan and \
            state changes to /rosout.",
    parameters: NODE_PARAMETERS,
};

fn main() -> ExitCode {
    exe::main_with("dcm_walking_node", start)
}

fn start() -> Result<(), Failure> {
    let Some(args) = exe::ros_args(&HELP)? else {
        return Ok(());
    };
    let config = NodeConfig::from_ros_args(&args).map_err(Failure::usage)?;
    let dds = DdsConfig::from_env().map_err(Failure::usage)?;
    let shutdown = exe::shutdown_on_signal()?;
    match run(&dds, config, &shutdown) {
        Ok(report) => {
            log::info!("stopped: {}", report.to_string().trim_end());
            Ok(())
        }
        Err(
            e @ (NodeError::Args(_)
            | NodeError::Controller(_)
            | NodeError::Rate(_)
            | NodeError::Robot(_)
            | NodeError::SimTime),
        ) => Err(Failure::usage(e)),
        Err(e) => Err(Failure::runtime(e)),
    }
}

//! The seed corpora: inputs made from the repository's own files (example plans, the shipped
//! parameter file) and from the messages the tools send, one list per target. They are
//! committed under `fuzz/seeds/<target>/` (`scripts/fuzz --write-seeds` rewrites them) and
//! run by `tests/fuzz.rs` straight from here as well.

use std::path::{Path, PathBuf};

use dcm_walking::core::plan::{Plan, StanceForm};
use dcm_walking::core::yaml;
use dcm_walking::ros::msg::{ComState, Header, Point, Time, Vector3};
use dcm_walking::ros::node::NODE_PARAMETERS;
use dcm_walking::ros::param_server::{CycloneHeader, Framed};
use dcm_walking::ros::plan_msg::plan_to_msg;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, GetParameterTypesRequest, GetParametersRequest,
    ListParametersRequest, SetParametersRequest,
};
use ros2_client::ParameterValue as P;
use rustdds::RepresentationIdentifier as Rep;
use serde::Serialize;

use super::cdr::encode;
use super::messages::{raw_parameter, CLOCK_OFFSET};
use super::replace::{example_walks, WALKED_ID};
use super::twin::{DT, WORLD};

/// One seed input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Seed {
    /// File name under `fuzz/seeds/<target>/`.
    pub name: String,
    /// The input.
    pub bytes: Vec<u8>,
}

fn seed(name: impl Into<String>, bytes: impl Into<Vec<u8>>) -> Seed {
    Seed {
        name: name.into(),
        bytes: bytes.into(),
    }
}

/// The repository's root (the `dcm_walking` package; the cargo-fuzz crate is `fuzz/` in it).
pub fn repo_root() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    if dir.join("config").is_dir() {
        dir.to_path_buf()
    } else {
        dir.parent().unwrap_or(dir).to_path_buf()
    }
}

/// The files of `dir` (relative to the root) ending in `.yaml`, sorted, as (name, text).
fn yaml_files(dir: &str) -> Vec<(String, String)> {
    let path = repo_root().join(dir);
    let mut files: Vec<(String, String)> = std::fs::read_dir(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .map(|entry| entry.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .map(|p| {
            let text =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let name = p.file_name().expect("a file name").to_string_lossy();
            (format!("{}_{name}", dir.replace('/', "_")), text)
        })
        .collect();
    files.sort();
    files
}

/// `plan_yaml`: every plan file of `config/plans/` and `core/tests/data/plans/` (valid and
/// invalid ones).
pub fn plan_yaml() -> Vec<Seed> {
    ["config/plans", "core/tests/data/plans"]
        .iter()
        .flat_map(|dir| yaml_files(dir))
        .map(|(name, text)| seed(name, text))
        .collect()
}

fn argv(args: &[&str]) -> Vec<u8> {
    args.join("\0").into_bytes()
}

/// `ros_args`: the command line `launch_ros` gives, every flag, relative remaps, and every
/// parameter of the node at its default as `-p`.
pub fn ros_args() -> Vec<Seed> {
    let mut defaults = vec!["--ros-args".to_owned()];
    for d in NODE_PARAMETERS {
        defaults.push("-p".to_owned());
        defaults.push(format!("{}:={}", d.name, d.default_text()));
    }
    let defaults: Vec<&str> = defaults.iter().map(String::as_str).collect();
    vec![
        seed(
            "launch_ros",
            argv(&[
                "extra",
                "--ros-args",
                "-r",
                "__node:=walker",
                "-r",
                "__ns:=/robot",
                "--params-file",
                "config/dcm_walking.yaml",
                "-p",
                "rate:=500",
                "--param",
                "world_frame:=odom",
                "-r",
                "/dcm/vrp:=/vrp_cmd",
                "-r",
                "other_node:/dcm/com:=/x",
                "--log-level",
                "debug",
                "--disable-rosout-logs",
                "--",
                "tail",
            ]),
        ),
        seed(
            "typed_values",
            argv(&[
                "--ros-args",
                "-p",
                "k_xi:=3.5",
                "-p",
                "initial_left_foot:=[0.0, 0.12, 0.0, 0.0]",
                "-p",
                "lock_memory:=true",
                "-p",
                "loop_priority:=10",
                "-p",
                "world_frame:='odom'",
                "-p",
                "mass:=40",
            ]),
        ),
        seed(
            "relative_remaps",
            argv(&[
                "--ros-args",
                "-r",
                "__ns:=/r",
                "-r",
                "dcm/vrp:=vrp",
                "-r",
                "__name:=n2",
                "-r",
                "n2:dcm/com:=/com",
            ]),
        ),
        seed(
            "flags",
            argv(&[
                "a",
                "--ros-args",
                "-e",
                "/enclave",
                "--enable-stdout-logs",
                "--log-level",
                "dcm_walking:=warn",
                "--",
                "b",
                "--ros-args",
                "--disable-external-lib-logs",
            ]),
        ),
        seed("defaults", argv(&defaults)),
    ]
}

/// The example parameter file of `src/ros/args.rs`'s tests: wildcards, nesting, namespaces.
const SECTIONS: &str = r#"
/**:
  ros__parameters:
    world_frame: world
    rate: 1000
dcm_walking:
  ros__parameters:
    rate: 500.0
    k_xi: 3.0
    initial_left_foot: [0.0, 0.1, 0.0, 0]
robot:
  walker:
    ros__parameters:
      rate: 250
/other:
  ros__parameters:
    rate: 1
/**/mock_estimator:
  ros__parameters:
    push_forces: [10.0, 0.0, 0.0]
    push_starts: [1.0]
    push_durations: [0.1]
"#;

/// `params_file`: the shipped `config/dcm_walking.yaml` and a file with every kind of
/// section.
pub fn params_file() -> Vec<Seed> {
    let mut seeds: Vec<Seed> = yaml_files("config")
        .into_iter()
        .map(|(name, text)| seed(name, text))
        .collect();
    seeds.push(seed("sections.yaml", SECTIONS));
    seeds
}

/// Every plan file that parses into a plan (valid or not), as (name, plan).
fn parsed_plans() -> Vec<(String, Plan)> {
    ["config/plans", "core/tests/data/plans"]
        .iter()
        .flat_map(|dir| yaml_files(dir))
        .filter_map(|(name, text)| yaml::from_str::<Plan>(&text).ok().map(|p| (name, p)))
        .collect()
}

/// `footstep_plan_cdr`: the message of every plan file that parses (little-endian, as
/// RustDDS sends), one big-endian, and one in another frame.
pub fn footstep_plan_cdr() -> Vec<Seed> {
    let mut seeds = Vec::new();
    for (i, (name, plan)) in parsed_plans().into_iter().enumerate() {
        let id = u32::try_from(i + 1).unwrap_or(u32::MAX);
        let stamp = Time {
            sec: 1_700_000_000,
            nanosec: 0,
        };
        let message = plan_to_msg(&plan, id, WORLD, stamp);
        let stem = name.trim_end_matches(".yaml");
        seeds.push(seed(
            format!("{stem}.cdr_le"),
            encode(&message, Rep::CDR_LE),
        ));
        if name == "config_plans_walk.yaml" {
            seeds.push(seed(
                format!("{stem}.cdr_be"),
                encode(&message, Rep::CDR_BE),
            ));
            let odom = plan_to_msg(&plan, id, "odom", stamp);
            seeds.push(seed(
                format!("{stem}_odom.cdr_le"),
                encode(&odom, Rep::CDR_LE),
            ));
        }
    }
    // Replacements (`replace::check_replacement`): the steps after the stance of each example
    // walk, as a `stance: current` plan whose id picks that walk, at several instants of it; an
    // update of the walk (its own id) and a stop (no steps).
    let walks = example_walks();
    for (which, id) in [(0, 3), (1, 4), (2, 5), (1, WALKED_ID)] {
        let (name, mut plan) = walks[which].clone();
        plan.stance = StanceForm::Current;
        plan.footsteps.drain(..3.min(plan.footsteps.len()));
        for nanosec in [150_000_000, 400_000_000, 700_000_000] {
            let stamp = Time {
                sec: 1_700_000_000,
                nanosec,
            };
            let message = plan_to_msg(&plan, id, WORLD, stamp);
            seeds.push(seed(
                format!("replace_{name}_{id}_{}.cdr_le", nanosec / 1_000_000),
                encode(&message, Rep::CDR_LE),
            ));
        }
        plan.footsteps.clear();
        let stop = plan_to_msg(
            &plan,
            id,
            WORLD,
            Time {
                sec: 1_700_000_000,
                nanosec: 300_000_000,
            },
        );
        seeds.push(seed(
            format!("stop_{name}_{id}.cdr_le"),
            encode(&stop, Rep::CDR_LE),
        ));
    }
    seeds
}

fn com_state(t: f64, frame: &str, position: [f64; 3], velocity: [f64; 3]) -> ComState {
    ComState {
        header: Header {
            stamp: Time::from_secs_f64(CLOCK_OFFSET + t),
            frame_id: frame.to_owned(),
        },
        position: Point {
            x: position[0],
            y: position[1],
            z: position[2],
        },
        velocity: Vector3 {
            x: velocity[0],
            y: velocity[1],
            z: velocity[2],
        },
    }
}

/// `com_state_cdr`: estimates at the first tick after the standing one: at rest, moving,
/// pushed far, from the future, non-finite, in another frame; both byte orders.
pub fn com_state_cdr() -> Vec<Seed> {
    let rest = [0.0, 0.0, 0.8];
    let cases = [
        ("rest", com_state(DT, WORLD, rest, [0.0; 3])),
        (
            "moving",
            com_state(DT, WORLD, [0.01, -0.005, 0.8], [0.1, 0.05, 0.0]),
        ),
        ("far", com_state(DT, WORLD, [0.4, 0.0, 0.8], [0.0; 3])),
        ("fast", com_state(DT, WORLD, rest, [3.0, 0.0, 0.0])),
        ("future", com_state(1.0, WORLD, rest, [0.0; 3])),
        ("old", com_state(-1.0, WORLD, rest, [0.0; 3])),
        ("nan", com_state(DT, WORLD, [0.0, f64::NAN, 0.8], [0.0; 3])),
        ("odom", com_state(DT, "odom", rest, [0.0; 3])),
    ];
    let mut seeds: Vec<Seed> = cases
        .iter()
        .map(|(name, state)| seed(format!("{name}.cdr_le"), encode(state, Rep::CDR_LE)))
        .collect();
    seeds.push(seed("rest.cdr_be", encode(&cases[0].1, Rep::CDR_BE)));
    seeds
}

/// The Cyclone header of the seeds (a client id whose low word is above
/// `MAX_ENHANCED_COUNT`).
const CYCLONE: CycloneHeader = CycloneHeader {
    guid_words: [0x9e37_79b9, 0x7f4a_7c15],
    seq: 7,
};

/// A `param_request_cdr` input: the service selector, then the payload of `body` in both
/// request forms.
fn requests<T: Serialize + Clone>(name: &str, selector: u8, body: &T) -> [Seed; 2] {
    let form = |header| {
        let mut bytes = vec![selector];
        bytes.extend(encode(
            &Framed {
                header,
                body: body.clone(),
            },
            Rep::CDR_LE,
        ));
        bytes
    };
    [
        seed(format!("{name}.fastrtps"), form(None)),
        seed(format!("{name}.cyclone"), form(Some(CYCLONE))),
    ]
}

/// `param_request_cdr`: each of the six services, in both request forms, with declared,
/// read-only and undeclared names, and values in and out of range.
pub fn param_request_cdr() -> Vec<Seed> {
    let names = vec![
        "k_xi".to_owned(),
        "mass".to_owned(),
        "rate".to_owned(),
        "no_such_parameter".to_owned(),
    ];
    let set = SetParametersRequest {
        parameter: vec![
            raw_parameter("k_xi", P::Double(3.0)),
            raw_parameter("mass", P::Integer(40)),
            raw_parameter("rate", P::Double(500.0)),
            raw_parameter("stance_position_tolerance", P::Double(0.03)),
            raw_parameter("max_estimate_age", P::Double(-1.0)),
            raw_parameter("no_such_parameter", P::Boolean(true)),
            raw_parameter("k_xi", P::String("fast".into())),
        ],
    };
    let atomic = SetParametersRequest {
        parameter: vec![
            raw_parameter("mass", P::Double(38.0)),
            raw_parameter("k_xi", P::Double(5.0)),
            raw_parameter("stance_yaw_tolerance", P::Double(0.1)),
        ],
    };
    let mut seeds = Vec::new();
    seeds.extend(requests(
        "list_all",
        0,
        &ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        },
    ));
    seeds.extend(requests(
        "list_prefixed",
        0,
        &ListParametersRequest {
            prefixes: vec!["initial_left_foot".into(), "stance".into()],
            depth: 1,
        },
    ));
    seeds.extend(requests(
        "describe",
        1,
        &DescribeParametersRequest {
            names: names.clone(),
        },
    ));
    seeds.extend(requests(
        "get",
        2,
        &GetParametersRequest {
            names: names.clone(),
        },
    ));
    seeds.extend(requests("types", 3, &GetParameterTypesRequest { names }));
    seeds.extend(requests("set", 4, &set));
    seeds.extend(requests("set_atomically", 5, &atomic));
    seeds.extend(requests("set_atomically_refused", 5, &set));
    seeds
}

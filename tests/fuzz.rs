//! The short, stable run of the fuzzing harnesses of `tests/fuzz_support/` (docs/fuzzing.md):
//! every target on its seed corpus (generated and committed), on the crash files cargo-fuzz
//! left in `fuzz/artifacts/`, on the fixed reproducers of `fuzz/regressions/`, and on
//! `DCM_WALKING_FUZZ_CASES` (default 1000) proptest inputs each of random bytes, mutated
//! seeds and structured inputs (plans, command lines, parameter files and messages built
//! field by field, near valid and not). The long runs are `scripts/fuzz` (cargo-fuzz,
//! nightly).

mod fuzz_support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dcm_walking::core::plan::Plan;
use dcm_walking::core::yaml;
use dcm_walking::ros::msg::{self, ComState, FootstepPlan, Quaternion, Time};
use dcm_walking::ros::node::NODE_PARAMETERS;
use dcm_walking::ros::param_server::{CycloneHeader, Framed};
use dcm_walking::ros::plan_msg::plan_to_msg;
use proptest::prelude::*;
use proptest::sample::{select, Index};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, GetParameterTypesRequest, GetParametersRequest,
    ListParametersRequest, SetParametersRequest,
};
use ros2_client::ParameterValue as P;
use rustdds::RepresentationIdentifier as Rep;
use serde::Serialize;

use fuzz_support::seeds::{repo_root, Seed};
use fuzz_support::{cdr, messages, target, twin, Target, TARGETS};

/// Default number of proptest inputs per target and kind (random, mutated, structured).
const DEFAULT_CASES: u32 = 1000;

/// `DCM_WALKING_FUZZ_CASES`, or [`DEFAULT_CASES`].
fn cases() -> u32 {
    match std::env::var("DCM_WALKING_FUZZ_CASES") {
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("DCM_WALKING_FUZZ_CASES={v:?} is not a count")),
        Err(_) => DEFAULT_CASES,
    }
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: cases(),
        // A failing input is shrunk, but not for ever.
        max_shrink_iters: 2048,
        ..ProptestConfig::default()
    }
}

fn fuzz_dir() -> PathBuf {
    repo_root().join("fuzz")
}

/// Runs `target` on `bytes`; a failure names the input (`what`) after the harness's message.
fn run(target: &Target, what: &str, bytes: &[u8]) {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (target.run)(bytes)));
    if outcome.is_err() {
        panic!(
            "target {} fails on {what} ({} bytes: {:?})",
            target.name,
            bytes.len(),
            String::from_utf8_lossy(&bytes[..bytes.len().min(400)])
        );
    }
}

/// The files of `dir` whose names start with `prefix`, sorted (none if `dir` is absent).
fn files(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
        })
        .collect();
    files.sort();
    files
}

fn run_files(target: &Target, paths: &[PathBuf]) {
    for path in paths {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        run(target, &path.display().to_string(), &bytes);
    }
}

fn by_name(name: &str) -> &'static Target {
    target(name).unwrap_or_else(|| panic!("no target {name}"))
}

#[test]
fn every_target_has_a_cargo_fuzz_binary_and_committed_seeds() {
    let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).expect("fuzz/Cargo.toml");
    let binaries = files(&fuzz_dir().join("fuzz_targets"), "");
    for t in TARGETS {
        let file = fuzz_dir()
            .join("fuzz_targets")
            .join(format!("{}.rs", t.name));
        let source = std::fs::read_to_string(&file)
            .unwrap_or_else(|e| panic!("{}: {e} (every target needs one)", file.display()));
        assert!(
            source.contains(&format!("fuzz_support::run(\"{}\", data)", t.name)),
            "{} does not run the harness {}",
            file.display(),
            t.name
        );
        assert!(
            manifest.contains(&format!("name = \"{}\"", t.name)),
            "fuzz/Cargo.toml has no [[bin]] {}",
            t.name
        );
        assert!(
            !files(&fuzz_dir().join("seeds").join(t.name), "").is_empty(),
            "fuzz/seeds/{} is empty: scripts/fuzz --write-seeds",
            t.name
        );
    }
    for b in &binaries {
        let stem = b.file_stem().expect("a file name").to_string_lossy();
        assert!(
            target(&stem).is_some(),
            "fuzz/fuzz_targets/{stem}.rs is not in fuzz_support::TARGETS"
        );
    }
}

#[test]
fn every_target_passes_its_seed_corpus() {
    for t in TARGETS {
        let generated = (t.seeds)();
        assert!(!generated.is_empty(), "{}: no seeds", t.name);
        for s in &generated {
            run(t, &format!("generated seed {}", s.name), &s.bytes);
        }
        run_files(t, &files(&fuzz_dir().join("seeds").join(t.name), ""));
    }
}

/// Crash files cargo-fuzz left (`fuzz/artifacts/<target>/crash-*`, not committed: a local
/// crash fails the test suite until fixed) and the committed reproducers of fixed bugs.
#[test]
fn crash_files_and_fixed_reproducers_pass() {
    for t in TARGETS {
        run_files(
            t,
            &files(&fuzz_dir().join("artifacts").join(t.name), "crash-"),
        );
        run_files(t, &files(&fuzz_dir().join("regressions").join(t.name), ""));
    }
}

/// Writes the seed corpora to `fuzz/seeds/<target>/` (`scripts/fuzz --write-seeds`); each
/// directory then holds exactly the generated seeds.
#[test]
#[ignore = "writes fuzz/seeds; run by scripts/fuzz --write-seeds"]
fn write_seed_corpora() {
    for t in TARGETS {
        let dir = fuzz_dir().join("seeds").join(t.name);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).expect("remove the old seeds");
        }
        std::fs::create_dir_all(&dir).expect("create the seed directory");
        for Seed { name, bytes } in (t.seeds)() {
            std::fs::write(dir.join(&name), bytes).expect("write a seed");
        }
        assert!(!files(&dir, "").is_empty());
    }
}

// ---------------------------------------------------------------------------------------------
// Inputs

/// Each target's name and seed inputs.
type SeedInputs = Vec<(&'static str, Vec<Vec<u8>>)>;

/// The seeds of `name`, generated once.
fn seed_bytes(name: &'static str) -> &'static [Vec<u8>] {
    static ALL: OnceLock<SeedInputs> = OnceLock::new();
    let all = ALL.get_or_init(|| {
        TARGETS
            .iter()
            .map(|t| (t.name, (t.seeds)().into_iter().map(|s| s.bytes).collect()))
            .collect()
    });
    all.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| s.as_slice())
        .unwrap_or_else(|| panic!("no target {name}"))
}

/// One edit of a byte string, as libFuzzer's mutators make them.
#[derive(Clone, Debug)]
enum Edit {
    Flip(Index, u8),
    Set(Index, u8),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
    Truncate(Index),
    Duplicate(Index, usize),
    Splice(Index, Index, Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    let special = select(vec![
        0u8, 0xff, 0x7f, 0x80, b'\n', b':', b'[', b'-', b'.', b'0',
    ]);
    prop_oneof![
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, 1 << b)),
        (any::<Index>(), prop_oneof![any::<u8>(), special]).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<Index>(), 1usize..16).prop_map(|(i, n)| Edit::Delete(i, n)),
        any::<Index>().prop_map(Edit::Truncate),
        (any::<Index>(), 1usize..32).prop_map(|(i, n)| Edit::Duplicate(i, n)),
        (any::<Index>(), any::<Index>(), any::<Index>())
            .prop_map(|(a, b, c)| Edit::Splice(a, b, c)),
    ]
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit, others: &[Vec<u8>]) {
    let at = |i: &Index, len: usize| if len == 0 { 0 } else { i.index(len) };
    match edit {
        Edit::Flip(i, mask) => {
            if !bytes.is_empty() {
                let k = at(i, bytes.len());
                bytes[k] ^= mask;
            }
        }
        Edit::Set(i, b) => {
            if !bytes.is_empty() {
                let k = at(i, bytes.len());
                bytes[k] = *b;
            }
        }
        Edit::Insert(i, new) => {
            let k = at(i, bytes.len() + 1);
            bytes.splice(k..k, new.iter().copied());
        }
        Edit::Delete(i, n) => {
            if !bytes.is_empty() {
                let k = at(i, bytes.len());
                let end = (k + n).min(bytes.len());
                bytes.drain(k..end);
            }
        }
        Edit::Truncate(i) => {
            let k = at(i, bytes.len() + 1);
            bytes.truncate(k);
        }
        Edit::Duplicate(i, n) => {
            if !bytes.is_empty() {
                let k = at(i, bytes.len());
                let end = (k + n).min(bytes.len());
                let chunk: Vec<u8> = bytes[k..end].to_vec();
                bytes.splice(k..k, chunk);
            }
        }
        Edit::Splice(which, from, into) => {
            if let Some(other) = others.get(at(which, others.len())) {
                let k = at(from, other.len() + 1);
                let j = at(into, bytes.len() + 1);
                bytes.truncate(j);
                bytes.extend_from_slice(&other[k..]);
            }
        }
    }
}

/// A seed of `name` with 1 to 6 edits.
fn mutated(name: &'static str) -> impl Strategy<Value = Vec<u8>> {
    (any::<Index>(), proptest::collection::vec(edit(), 1..6)).prop_map(move |(i, edits)| {
        let seeds = seed_bytes(name);
        let mut bytes = seeds[i.index(seeds.len())].clone();
        for e in &edits {
            apply(&mut bytes, e, seeds);
        }
        bytes
    })
}

fn random_bytes() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(any::<u8>(), 0..600)
}

/// Values YAML may hold where a plan file wants a number.
const YAML_SPECIALS: [&str; 14] = [
    ".nan", ".inf", "-.inf", "1e300", "-1e300", "-0.0", "0", "1e-320", "0x10", "~", "'0.5'",
    "1_000", "true", "[]",
];

/// Values a message's number field may hold that no plan wants.
const F64_SPECIALS: [f64; 9] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    1e300,
    -1e300,
    f64::MIN_POSITIVE,
    5e-324,
];

/// A number field: exactly its usual value, near it, or (rarely) a special value. Most
/// generated plans and messages are then valid or nearly so, which is where the controller's
/// rules are; the specials reach the parsers' and validators' edges.
#[derive(Clone, Copy, Debug)]
enum Num {
    Exact,
    Near(f64),
    Special(Index),
}

fn num() -> impl Strategy<Value = Num> {
    prop_oneof![
        16 => Just(Num::Exact),
        12 => (-1.0..1.0f64).prop_map(Num::Near),
        1 => any::<Index>().prop_map(Num::Special),
    ]
}

impl Num {
    /// As YAML: `center` exactly, `center ± spread`, or a special.
    fn yaml(self, center: f64, spread: f64) -> String {
        match self {
            Num::Exact => format!("{center:?}"),
            Num::Near(u) => format!("{:?}", center + spread * u),
            Num::Special(i) => YAML_SPECIALS[i.index(YAML_SPECIALS.len())].to_owned(),
        }
    }

    /// As a message field: `center` exactly, `center ± spread`, or a special.
    fn value(self, center: f64, spread: f64) -> f64 {
        match self {
            Num::Exact => center,
            Num::Near(u) => center + spread * u,
            Num::Special(i) => F64_SPECIALS[i.index(F64_SPECIALS.len())],
        }
    }
}

/// Which foot a generated footstep is on: mostly alternating from the left, sometimes the
/// other foot or (YAML) no foot at all.
fn side_override() -> impl Strategy<Value = Option<u8>> {
    prop_oneof![12 => Just(None), 1 => (0u8..3).prop_map(Some)]
}

fn side_of(i: usize, side: Option<u8>) -> u8 {
    side.unwrap_or(u8::from(i % 2 == 1))
}

/// Position x, y \[m\] and yaw \[rad\] of footstep `k` of a walk like `config/plans/walk.yaml`
/// (0.25 m steps, feet 0.2 m apart) with the noise `d` (stance feet: small noise).
fn foothold(k: usize, side: u8, d: [Num; 3]) -> [f64; 3] {
    let stance = k < 2;
    let spread = if stance {
        [0.015, 0.015, 0.04]
    } else {
        [0.1, 0.05, 0.4]
    };
    [
        d[0].value(0.25 * (k.saturating_sub(1) as f64), spread[0]),
        d[1].value(if side == 1 { -0.1 } else { 0.1 }, spread[1]),
        d[2].value(0.0, spread[2]),
    ]
}

/// Plan files near the example walk: every optional field present or defaulted, values
/// exact, near or special, feet alternating or not, sometimes an unknown key or word.
fn plan_text() -> impl Strategy<Value = String> {
    let word = |words: Vec<&'static str>| select(words).prop_map(str::to_owned);
    let step = (side_override(), [num(), num(), num()], num(), num());
    let header = (
        word(vec![
            "single",
            "double",
            "heel_to_toe",
            "single",
            "double",
            "triple",
        ]),
        word(vec!["rest", "rest", "rest", "seed"]),
        word(vec!["between_feet", "last_foot"]),
        proptest::option::of(word(vec!["included", "current", "included", "maybe"])),
        num(),
    );
    (
        header,
        proptest::collection::vec(proptest::option::of(num()), 5),
        num(),
        proptest::collection::vec(step, 0..9),
        prop_oneof![12 => Just(None), 1 => word(vec!["color: red", "support: single"]).prop_map(Some)],
    )
        .prop_map(
            |((support, start, ending, stance, vrp), optional, com_x, steps, extra)| {
                let mut text = format!("support: {support}\nstart: {start}\nending: {ending}\n");
                if let Some(s) = &stance {
                    text.push_str(&format!("stance: {s}\n"));
                }
                text.push_str(&format!("vrp_height: {}\n", vrp.yaml(0.8, 1e-3)));
                let fields = [
                    ("double_support_duration", 0.2, 0.15),
                    ("double_support_ratio", 0.5, 0.5),
                    ("heel_to_toe_ratio", 0.5, 0.5),
                    ("heel_offset", 0.06, 0.06),
                    ("toe_offset", 0.08, 0.06),
                ];
                for ((name, center, spread), value) in fields.iter().zip(&optional) {
                    if let Some(v) = value {
                        text.push_str(&format!("{name}: {}\n", v.yaml(*center, *spread)));
                    }
                }
                let com_x = com_x.yaml(0.0, 0.05);
                text.push_str(&format!("initial_com: [{com_x}, 0.0, 0.8]\nfootsteps:\n"));
                let offset = if stance.as_deref() == Some("current") { 2 } else { 0 };
                for (i, (side, d, dz, duration)) in steps.iter().enumerate() {
                    let s = side_of(i, *side);
                    let [x, y, yaw] = foothold(i + offset, s, *d);
                    let name = ["left", "right", "middle"][usize::from(s.min(2))];
                    let (dz, duration) = (dz.yaml(0.0, 0.03), duration.yaml(0.7, 0.3));
                    text.push_str(&format!(
                        "  - {{side: {name}, position: [{x:?}, {y:?}, {dz}], yaw: {yaw:?}, duration: {duration}}}\n"
                    ));
                }
                if let Some(e) = extra {
                    text.push_str(&format!("{e}\n"));
                }
                text
            },
        )
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn plan_yaml_random(data in random_bytes()) {
        run(by_name("plan_yaml"), "random bytes", &data);
    }

    #[test]
    fn plan_yaml_mutated(data in mutated("plan_yaml")) {
        run(by_name("plan_yaml"), "a mutated seed", &data);
    }

    #[test]
    fn plan_yaml_structured(text in plan_text()) {
        run(by_name("plan_yaml"), "a generated plan file", text.as_bytes());
    }
}

// ---------------------------------------------------------------------------------------------
// Command lines and parameter files

fn token() -> impl Strategy<Value = String> {
    let flags = select(vec![
        "--ros-args",
        "-p",
        "--param",
        "--params-file",
        "-r",
        "--remap",
        "--log-level",
        "-e",
        "--enclave",
        "--",
        "--enable-rosout-logs",
        "--disable-stdout-logs",
        "--frobnicate",
        "",
    ]);
    prop_oneof![
        3 => flags.prop_map(str::to_owned),
        3 => (param_name(), param_value()).prop_map(|(n, v)| format!("{n}:={v}")),
        3 => (proptest::option::of(name_word()), remap_name(), remap_name())
            .prop_map(|(node, from, to)| match node {
                Some(n) => format!("{n}:{from}:={to}"),
                None => format!("{from}:={to}"),
            }),
        1 => "[a-z/_:=.\\[\\]{}~ 0-9-]{0,12}",
    ]
}

fn name_word() -> impl Strategy<Value = String> {
    select(vec![
        "walker",
        "dcm_walking",
        "n2",
        "9bad",
        "a__b",
        "_x",
        "x_",
        "",
    ])
    .prop_map(str::to_owned)
}

fn param_name() -> impl Strategy<Value = String> {
    let declared: Vec<&'static str> = NODE_PARAMETERS.iter().map(|d| d.name).collect();
    prop_oneof![
        4 => select(declared).prop_map(str::to_owned),
        1 => select(vec!["gains.k_xi", "a..b", "", "9x", "use_sim_time", "x.y.z", "é"])
            .prop_map(str::to_owned),
    ]
}

fn param_value() -> impl Strategy<Value = String> {
    select(vec![
        "1",
        "2.5",
        "-3",
        "0",
        "1000.0",
        "true",
        "false",
        "True",
        "yes",
        "[1, 2]",
        "[1, 2.5]",
        "[a, b]",
        "[]",
        "{a: 1}",
        "'7'",
        "",
        ".nan",
        ".inf",
        "1e999",
        "~",
        "odom",
        "world",
        "[0.0, 0.1, 0.0, 0.0]",
        "[0.0, -0.1, 0.0]",
        "[true, 1]",
        "- 1",
        "9223372036854775808",
        "-0.0",
        "0.5e-3",
        "\"quoted\"",
    ])
    .prop_map(str::to_owned)
}

fn remap_name() -> impl Strategy<Value = String> {
    select(vec![
        "__node",
        "__ns",
        "__name",
        "/dcm/vrp",
        "dcm/com",
        "/dcm/footstep_plan",
        "a//b",
        "/",
        "~/x",
        "{x}",
        "walker",
        "9bad",
        "/robot",
        "relative",
        "/a/b_c",
        "/a/",
        "/diagnostics",
    ])
    .prop_map(str::to_owned)
}

fn argv_bytes() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(token(), 0..14).prop_map(|args| args.join("\0").into_bytes())
}

/// A YAML value for a parameter file: scalars, lists and (for nesting) maps.
fn file_value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => param_value(),
        1 => (param_name(), param_value()).prop_map(|(n, v)| format!("{{{n}: {v}}}")),
    ]
}

/// A ROS 2 parameter file: sections for the node, the mock, wildcards and other nodes, some
/// nested, some malformed.
fn params_text() -> impl Strategy<Value = String> {
    let key = select(vec![
        "/**",
        "dcm_walking",
        "/dcm_walking",
        "/*",
        "/**/dcm_walking",
        "mock_estimator",
        "/mock_estimator",
        "other",
        "'1'",
        "/**/**",
        "ns",
    ]);
    let params = proptest::collection::vec((param_name(), file_value()), 0..7);
    let section = (key, 0u8..4, params).prop_map(|(key, form, params)| {
        let body: String = params
            .iter()
            .map(|(n, v)| format!("      {n}: {v}\n"))
            .collect();
        match form {
            0 => format!(
                "{key}:\n  ros__parameters:\n{}",
                body.replace("      ", "    ")
            ),
            1 => format!("{key}:\n  dcm_walking:\n    ros__parameters:\n{body}"),
            2 => format!("{key}:\n  ros__parameters: 3\n"),
            _ => format!("{key}: {{ros__parameters: {{rate: 500.0}}}}\n"),
        }
    });
    proptest::collection::vec(section, 0..5).prop_map(|s| s.concat())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn ros_args_random(data in random_bytes()) {
        run(by_name("ros_args"), "random bytes", &data);
    }

    #[test]
    fn ros_args_mutated(data in mutated("ros_args")) {
        run(by_name("ros_args"), "a mutated seed", &data);
    }

    #[test]
    fn ros_args_structured(data in argv_bytes()) {
        run(by_name("ros_args"), "a generated command line", &data);
    }

    #[test]
    fn params_file_random(data in random_bytes()) {
        run(by_name("params_file"), "random bytes", &data);
    }

    #[test]
    fn params_file_mutated(data in mutated("params_file")) {
        run(by_name("params_file"), "a mutated seed", &data);
    }

    #[test]
    fn params_file_structured(text in params_text()) {
        run(by_name("params_file"), "a generated parameter file", text.as_bytes());
    }
}

// ---------------------------------------------------------------------------------------------
// Messages

/// A representation identifier: mostly the ones the readers take.
fn representation() -> impl Strategy<Value = Rep> {
    prop_oneof![
        4 => Just(Rep::CDR_LE),
        2 => Just(Rep::CDR_BE),
        1 => Just(Rep::PL_CDR_LE),
        1 => any::<[u8; 2]>().prop_map(|bytes| Rep::from_bytes(&bytes).expect("two bytes")),
    ]
}

/// The walk of `config/plans/walk.yaml`.
fn walk() -> &'static Plan {
    static WALK: OnceLock<Plan> = OnceLock::new();
    WALK.get_or_init(|| {
        let path = repo_root().join("config/plans/walk.yaml");
        let text = std::fs::read_to_string(&path).expect("config/plans/walk.yaml");
        Plan::from_yaml_str(&text).expect("the walk is valid")
    })
}

/// `FootstepPlan` messages (stamped anywhere in a second: the instant a replacement is
/// offered at): the walk's, with enumerations mostly valid but anywhere in
/// `u8`, numbers exact, near or special, footsteps near a walk (alternating or not, some
/// orientations tilted or not of unit norm), and the frame sometimes wrong.
fn footstep_plan() -> impl Strategy<Value = FootstepPlan> {
    let enumeration = || prop_oneof![12 => Just(0u8), 4 => 0u8..3, 1 => any::<u8>()];
    let enums = [enumeration(), enumeration(), enumeration(), enumeration()];
    let step = (
        side_override(),
        [num(), num(), num()],
        prop_oneof![12 => Just(Num::Exact), 1 => num()],
        num(),
    );
    let steps = proptest::option::of(proptest::collection::vec(step, 0..10));
    let frame = select(vec!["world", "world", "world", "world", "odom", ""]);
    (
        (any::<u32>(), 0u32..1_000_000_000),
        prop_oneof![2 => Just(1u8), 1 => enums[0].clone()],
        enums,
        proptest::collection::vec(num(), 7),
        steps,
        frame,
    )
        .prop_map(|((id, nanosec), support, enums, n, steps, frame)| {
            let stamp = Time { sec: 0, nanosec };
            let mut m = plan_to_msg(walk(), id, frame, stamp);
            m.support = support;
            m.start = enums[1];
            m.ending = enums[2];
            m.stance = enums[3];
            m.vrp_height = n[0].value(0.8, 1e-3);
            m.double_support_duration = n[1].value(0.2, 0.15);
            m.double_support_ratio = n[2].value(0.5, 0.5);
            m.heel_to_toe_ratio = n[3].value(0.5, 0.5);
            m.heel_offset = n[4].value(0.06, 0.06);
            m.toe_offset = n[5].value(0.08, 0.06);
            m.initial_com.x = n[6].value(0.0, 0.05);
            if let Some(steps) = steps {
                let offset = if m.stance == FootstepPlan::STANCE_INCLUDED {
                    0
                } else {
                    2
                };
                m.footsteps = steps
                    .iter()
                    .enumerate()
                    .map(|(i, &(side, d, tilt, duration))| {
                        let side = side_of(i, side);
                        let [x, y, yaw] = foothold(i + offset, side, d);
                        let mut q = Quaternion::from_yaw(yaw);
                        q.x = tilt.value(0.0, 0.01);
                        msg::Footstep {
                            side,
                            pose: msg::Pose {
                                position: msg::Point { x, y, z: 0.0 },
                                orientation: q,
                            },
                            duration: duration.value(0.7, 0.3),
                            swing_height: 0.0,
                        }
                    })
                    .collect();
            }
            m
        })
}

fn encoded<T: Serialize + 'static>(value: T) -> impl Strategy<Value = Vec<u8>> {
    let bytes = |rep: Rep| {
        let mut out = Vec::from(rep.to_bytes());
        out.extend_from_slice(&[0, 0]);
        out
    };
    let le = cdr::encode_body(&value, Rep::CDR_LE);
    let be = cdr::encode_body(&value, Rep::CDR_BE);
    representation().prop_map(move |rep| {
        let mut out = bytes(rep);
        out.extend(if rep == Rep::CDR_BE { &be } else { &le });
        out
    })
}

fn footstep_plan_bytes() -> impl Strategy<Value = Vec<u8>> {
    footstep_plan().prop_flat_map(encoded)
}

/// `ComState` samples: stamped at the tick or around it, positions and velocities at rest,
/// near it or far (specials included), the frame sometimes wrong.
fn com_state_bytes() -> impl Strategy<Value = Vec<u8>> {
    let scale = select(vec![0.01, 0.01, 0.3, 1e3]);
    let frame = select(vec!["world", "world", "world", "world", "odom", ""]);
    (num(), scale, proptest::collection::vec(num(), 6), frame)
        .prop_map(|(t, scale, n, frame)| {
            let mut s = ComState::default();
            let t = t.value(twin::DT, 0.01 * scale);
            s.header.stamp = Time::from_secs_f64(messages::CLOCK_OFFSET + t);
            s.header.frame_id = frame.to_owned();
            s.position = msg::Point {
                x: n[0].value(0.0, scale),
                y: n[1].value(0.0, scale),
                z: n[2].value(0.8, scale),
            };
            s.velocity = msg::Vector3 {
                x: n[3].value(0.0, 10.0 * scale),
                y: n[4].value(0.0, 10.0 * scale),
                z: n[5].value(0.0, 10.0 * scale),
            };
            s
        })
        .prop_flat_map(encoded)
}

fn parameter_value() -> impl Strategy<Value = raw::ParameterValue> {
    let value = prop_oneof![
        Just(P::NotSet),
        any::<bool>().prop_map(P::Boolean),
        prop_oneof![-5i64..5000, any::<i64>()].prop_map(P::Integer),
        num().prop_map(|n| P::Double(n.value(1.0, 50.0))),
        param_value().prop_map(P::String),
        proptest::collection::vec(any::<u8>(), 0..4).prop_map(P::ByteArray),
        proptest::collection::vec(any::<bool>(), 0..4).prop_map(P::BooleanArray),
        proptest::collection::vec(-3i64..3, 0..5).prop_map(P::IntegerArray),
        proptest::collection::vec(num().prop_map(|n| n.value(0.0, 0.2)), 0..5)
            .prop_map(P::DoubleArray),
        proptest::collection::vec(param_value(), 0..3).prop_map(P::StringArray),
    ];
    (
        value,
        prop_oneof![9 => Just(None), 1 => any::<u8>().prop_map(Some)],
    )
        .prop_map(|(v, ptype)| {
            let mut raw: raw::ParameterValue = v.into();
            if let Some(t) = ptype {
                raw.ptype = t;
            }
            raw
        })
}

/// A parameter service input: selector, then a request of that service in either form (a
/// Cyclone client id whose low word may be small enough to be misread).
fn param_request_bytes() -> impl Strategy<Value = Vec<u8>> {
    let names = proptest::collection::vec(param_name(), 0..6);
    let parameters = proptest::collection::vec(
        (param_name(), parameter_value()).prop_map(|(name, value)| raw::Parameter { name, value }),
        0..10,
    );
    let header = proptest::option::of(
        (
            prop_oneof![4097u32.., any::<u32>()],
            any::<u32>(),
            any::<i64>(),
        )
            .prop_map(|(a, b, seq)| CycloneHeader {
                guid_words: [a, b],
                seq,
            }),
    );
    (0u8..6, names, parameters, 0u64..4, header).prop_flat_map(
        |(selector, names, parameters, depth, header)| {
            fn framed<T: Serialize + 'static>(
                selector: u8,
                header: Option<CycloneHeader>,
                body: T,
            ) -> BoxedStrategy<Vec<u8>> {
                encoded(Framed { header, body })
                    .prop_map(move |b| [vec![selector], b].concat())
                    .boxed()
            }
            match selector {
                0 => framed(
                    selector,
                    header,
                    ListParametersRequest {
                        prefixes: names,
                        depth,
                    },
                ),
                1 => framed(selector, header, DescribeParametersRequest { names }),
                2 => framed(selector, header, GetParametersRequest { names }),
                3 => framed(selector, header, GetParameterTypesRequest { names }),
                _ => framed(
                    selector,
                    header,
                    SetParametersRequest {
                        parameter: parameters,
                    },
                ),
            }
        },
    )
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn footstep_plan_cdr_random(data in random_bytes()) {
        run(by_name("footstep_plan_cdr"), "random bytes", &data);
    }

    #[test]
    fn footstep_plan_cdr_mutated(data in mutated("footstep_plan_cdr")) {
        run(by_name("footstep_plan_cdr"), "a mutated seed", &data);
    }

    #[test]
    fn footstep_plan_cdr_structured(data in footstep_plan_bytes()) {
        run(by_name("footstep_plan_cdr"), "a generated FootstepPlan", &data);
    }

    #[test]
    fn com_state_cdr_random(data in random_bytes()) {
        run(by_name("com_state_cdr"), "random bytes", &data);
    }

    #[test]
    fn com_state_cdr_mutated(data in mutated("com_state_cdr")) {
        run(by_name("com_state_cdr"), "a mutated seed", &data);
    }

    #[test]
    fn com_state_cdr_structured(data in com_state_bytes()) {
        run(by_name("com_state_cdr"), "a generated ComState", &data);
    }

    #[test]
    fn param_request_cdr_random(data in random_bytes()) {
        run(by_name("param_request_cdr"), "random bytes", &data);
    }

    #[test]
    fn param_request_cdr_mutated(data in mutated("param_request_cdr")) {
        run(by_name("param_request_cdr"), "a mutated seed", &data);
    }

    #[test]
    fn param_request_cdr_structured(data in param_request_bytes()) {
        run(by_name("param_request_cdr"), "a generated service request", &data);
    }
}

// ---------------------------------------------------------------------------------------------
// Bugs found by fuzzing, fixed: one test each (their reproducers are in fuzz/regressions/).

/// Found by `plan_yaml` (proptest inputs): `Plan::validate` measured the turn between
/// footholds as `wrap_angle(b.yaw - a.yaw)`; for a yaw of 1e300 rad that said the turn to a
/// foot at yaw 0 was within π/2, while the headings the feet get (sin/cos of the yaw: the
/// message's quaternion, the planner, the markers) are 2.18 rad apart. A plan file passed a
/// turn limit its feet broke, and the same plan as a message was refused. Turns are now
/// measured between the headings (`core::heading_difference`), in the plan and in the
/// controller's stance check.
#[test]
fn regression_a_huge_yaw_passes_the_turn_limit() {
    let plan_text = |left: f64, right: f64| {
        format!(
            "support: single\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
             initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n\
             \x20 - {{side: left, position: [0.0, 0.1, 0.0], yaw: {left:e}, duration: 0.7}}\n\
             \x20 - {{side: right, position: [0.0, -0.1, 0.0], yaw: {right:e}, duration: 0.7}}\n"
        )
    };
    let heading = |yaw: f64| {
        let q = Quaternion::from_yaw(yaw);
        2.0 * q.z.atan2(q.w)
    };
    let limit = dcm_walking::core::plan::PlanLimits::default().max_step_turn;
    // 1e300 rad: the feet turn by 2.18 rad, beyond the limit, in the file as in the message.
    let turn = dcm_walking::core::wrap_angle(heading(0.0) - heading(1e300));
    assert!(
        turn.abs() > limit,
        "the reproducer no longer turns beyond the limit: {turn}"
    );
    let refused = Plan::from_yaml_str(&plan_text(1e300, 0.0));
    assert!(
        matches!(
            refused,
            Err(dcm_walking::core::plan::PlanError::TurnTooLarge { footstep: 1, turn: t, .. })
                if (t - turn).abs() < 1e-9
        ),
        "{refused:?}"
    );
    // A huge yaw whose heading is within the limit of the next foot's is a valid plan, and its
    // message is too: the file and the message agree.
    let right = dcm_walking::core::wrap_angle(heading(1e300) + 0.5);
    let plan = Plan::from_yaml_str(&plan_text(1e300, right))
        .unwrap_or_else(|e| panic!("yaw 1e300 and a foot 0.5 rad from its heading refused: {e}"));
    let message = plan_to_msg(&plan, 1, twin::WORLD, Time::default());
    let from_message = dcm_walking::ros::plan_msg::plan_from_msg(&message, twin::WORLD, 1000)
        .expect("converted")
        .validate(&dcm_walking::core::plan::PlanLimits::default());
    assert!(from_message.is_ok(), "{from_message:?}");
}

/// The replacement harness is not vacuous: at 100 instants spread over each example walk, the
/// walk's own continuation (its steps after those the walk keeps at that instant, as a
/// `stance: current` plan) is joined at most instants, and refused with a reason at the others
/// (before the walk, in its last transfer, after it, too near the end of a step).
#[test]
fn the_replacement_harness_joins_the_example_walks_at_most_instants() {
    use dcm_walking::core::plan::StanceForm;
    for (which, (name, walk)) in fuzz_support::replace::example_walks().iter().enumerate() {
        let mut joined = 0;
        for k in 0..100 {
            let at = f64::from(k) / 100.0;
            joined += usize::from((2..walk.footsteps.len()).any(|from| {
                let mut plan = walk.clone();
                plan.stance = StanceForm::Current;
                plan.footsteps.drain(..from);
                fuzz_support::replace::check_replacement(&plan, 9, which as u32, at).is_ok()
            }));
        }
        assert!(joined >= 60, "{name}: joined at {joined} of 100 instants");
    }
}

/// The harnesses check what they claim: inputs that break each property make them panic.
#[test]
fn the_harnesses_fail_on_broken_properties() {
    // A decoder that loses a field is caught by the round trip.
    let walk_msg = plan_to_msg(walk(), 1, twin::WORLD, Time::default());
    cdr::assert_round_trip(&walk_msg, Rep::CDR_LE, cdr::decode_topic::<FootstepPlan>);
    let lossy = std::panic::catch_unwind(|| {
        cdr::assert_round_trip(&walk_msg, Rep::CDR_LE, |bytes| {
            cdr::decode_topic::<FootstepPlan>(bytes).map(|(mut m, rep)| {
                m.footsteps.pop();
                (m, rep)
            })
        });
    });
    assert!(
        lossy.is_err(),
        "a decoder that drops a footstep passes the round trip"
    );
    // A controller that took a plan is told apart from its twin.
    let mut twins = twin::Twins::standing();
    let now = twins.now;
    twins
        .subject
        .submit_plan(walk(), 3, now)
        .expect("the walk is accepted");
    let differs = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        twins.assert_unchanged(&"nothing");
    }));
    assert!(
        differs.is_err(),
        "the twin comparison misses an accepted plan"
    );
    let mut twins = twin::Twins::standing();
    assert!(twins.submit(walk(), 3), "the walk is accepted and walked");
    // The plan checks see a plan the controller walks.
    let text = yaml::to_string(walk()).expect("the walk writes");
    run(by_name("plan_yaml"), "the walk", text.as_bytes());
}

//! The parameter declarations are the one source of the parameter file, the parameter tables
//! of `docs/interfaces.md` and `--help`: `config/dcm_walking.yaml` and the sections of
//! `docs/interfaces.md` between the `<!-- parameters:... -->` markers must equal what the
//! tables generate (`DCM_WALKING_BLESS=1 cargo test --test ros_params` rewrites both), the
//! shipped parameter file is what the nodes run with by default, and `--help` prints the table
//! and exits 0.

mod exe_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use dcm_walking::ros::args::Parameters;
use dcm_walking::ros::node::{NodeConfig, NODE_PARAMETERS};
use dcm_walking::ros::param_decl::{self, ParamDecl};
use dcm_walking_tools::mock::{MockConfig, MOCK_PARAMETERS};

fn crate_path(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn params(node: &str) -> Parameters {
    let text = std::fs::read_to_string(crate_path("config/dcm_walking.yaml")).unwrap();
    Parameters::from_params_yaml(&text, node, "config/dcm_walking.yaml").unwrap()
}

fn bless() -> bool {
    std::env::var_os("DCM_WALKING_BLESS").is_some_and(|v| v == "1")
}

/// The declarations of both tables, by node name.
fn tables() -> [(&'static str, Vec<ParamDecl>); 2] {
    [
        ("dcm_walking", param_decl::decls(NODE_PARAMETERS)),
        ("mock_estimator", param_decl::decls(MOCK_PARAMETERS)),
    ]
}

#[test]
fn the_params_file_is_generated_from_the_declarations() {
    let path = crate_path("config/dcm_walking.yaml");
    let tables = tables();
    let sections: Vec<(&str, &[ParamDecl])> =
        tables.iter().map(|(n, d)| (*n, d.as_slice())).collect();
    let expected = param_decl::params_file(&sections);
    let actual = std::fs::read_to_string(&path).unwrap();
    if bless() && actual != expected {
        std::fs::write(&path, &expected).unwrap();
        return;
    }
    assert_eq!(
        actual, expected,
        "config/dcm_walking.yaml differs from the declarations; \
         DCM_WALKING_BLESS=1 cargo test --test ros_params rewrites it"
    );
}

/// The document that holds the generated parameter tables.
const PARAMETER_DOC: &str = "docs/interfaces.md";

#[test]
fn the_doc_tables_are_generated_from_the_declarations() {
    let path = crate_path(PARAMETER_DOC);
    let mut doc = std::fs::read_to_string(&path).unwrap();
    let mut stale = Vec::new();
    for (node, decls) in tables() {
        let marker = format!("parameters:{node}");
        let expected = param_decl::markdown_table(&decls);
        let actual = param_decl::between_markers(&doc, &marker)
            .unwrap_or_else(|| {
                panic!("{PARAMETER_DOC} lacks the <!-- {marker}:begin/end --> markers")
            })
            .to_owned();
        if actual != expected {
            stale.push(node);
            let block =
                |body: &str| format!("<!-- {marker}:begin -->\n{body}<!-- {marker}:end -->");
            doc = doc.replacen(&block(&actual), &block(&expected), 1);
        }
    }
    if bless() && !stale.is_empty() {
        std::fs::write(&path, &doc).unwrap();
        return;
    }
    assert!(
        stale.is_empty(),
        "the parameter tables of {stale:?} in {PARAMETER_DOC} differ from the declarations; \
         DCM_WALKING_BLESS=1 cargo test --test ros_params rewrites them"
    );
}

#[test]
fn every_declared_default_passes_its_own_check_and_the_file_holds_every_parameter() {
    for (node, decls) in tables() {
        let p = params(&format!("/{node}"));
        let names: Vec<&str> = p.names().collect();
        let mut declared = param_decl::names(&decls);
        declared.sort_unstable();
        assert_eq!(names, declared, "{node}");
        for d in &decls {
            assert_eq!(
                d.check(&d.default.value()).unwrap(),
                d.default.value(),
                "{}",
                d.name
            );
            let descriptor = d.descriptor();
            assert_eq!(descriptor.read_only, d.read_only);
            assert!(descriptor.description.starts_with(d.description));
        }
    }
}

#[test]
fn the_params_file_states_the_node_defaults() {
    let from_file = NodeConfig::from_parameters(&params("/dcm_walking")).unwrap();
    let default = NodeConfig::default();
    assert_eq!(from_file.rate, default.rate);
    assert_eq!(from_file.world_frame, default.world_frame);
    assert_eq!(from_file.loop_priority, default.loop_priority);
    assert_eq!(
        format!("{:?}", from_file.controller),
        format!("{:?}", default.controller)
    );
}

#[test]
fn the_params_file_states_the_mock_defaults() {
    let from_file = MockConfig::from_parameters(&params("/mock_estimator")).unwrap();
    let default = MockConfig::default();
    assert_eq!(format!("{from_file:?}"), format!("{default:?}"));
}

#[test]
fn help_prints_usage_and_every_parameter_and_exits_0() {
    let [(_, node), (_, mock)] = tables();
    for (exe, decls) in [
        (env!("CARGO_BIN_EXE_dcm_walking_node"), node),
        (exe_support::tools_exe("mock_estimator"), mock),
    ] {
        for flag in ["--help", "-h"] {
            let out = Command::new(exe)
                .arg(flag)
                .env("RUST_LOG", "off")
                .stdin(Stdio::null())
                .output()
                .unwrap();
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert_eq!(out.status.code(), Some(0), "{exe} {flag}: {stdout}");
            assert!(stdout.starts_with("usage: "), "{exe} {flag}: {stdout}");
            assert!(stdout.contains("--ros-args"), "{stdout}");
            for d in &decls {
                assert!(
                    stdout.contains(&format!(
                        "  {} ({}) = {}",
                        d.name,
                        d.kind.type_name(),
                        d.default_text()
                    )),
                    "{exe}: {} missing from:\n{stdout}",
                    d.name
                );
            }
        }
    }
}

//! Tests of `--ros-args` parsing and of parameter files.

use super::*;

#[test]
fn launch_ros_command_line() {
    let a = RosArgs::parse([
        "extra",
        "--ros-args",
        "-r",
        "__node:=walker",
        "-r",
        "__ns:=/robot",
        "--params-file",
        "/tmp/p.yaml",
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
    ])
    .unwrap();
    assert_eq!(a.node_name.as_deref(), Some("walker"));
    assert_eq!(a.namespace(), "/robot");
    assert_eq!(a.fully_qualified_name("dcm_walking"), "/robot/walker");
    assert_eq!(a.other, vec!["extra", "tail"]);
    assert_eq!(a.log_levels, vec!["debug"]);
    assert_eq!(
        a.param_sources,
        vec![
            ParamSource::File("/tmp/p.yaml".into()),
            ParamSource::Override("rate".into(), ParamValue::Integer(500)),
            ParamSource::Override("world_frame".into(), ParamValue::String("odom".into())),
        ]
    );
    assert_eq!(a.resolve_topic("walker", "/dcm/vrp"), "/vrp_cmd");
    // A rule for another node does not apply; unmatched names stay.
    assert_eq!(a.resolve_topic("walker", "/dcm/com"), "/dcm/com");
    assert_eq!(a.resolve_topic("other_node", "/dcm/com"), "/x");
}

#[test]
fn relative_remaps_resolve_in_the_namespace() {
    let a = RosArgs::parse(["--ros-args", "-r", "__ns:=/r", "-r", "dcm/vrp:=vrp"]).unwrap();
    assert_eq!(a.resolve_topic("n", "/r/dcm/vrp"), "/r/vrp");
    assert_eq!(a.resolve_topic("n", "/dcm/vrp"), "/dcm/vrp");
}

#[test]
fn parameter_values_are_typed_like_yaml() {
    let cases = [
        ("a:=true", ParamValue::Bool(true)),
        ("a:=3", ParamValue::Integer(3)),
        ("a:=-2.5", ParamValue::Double(-2.5)),
        ("a:=hello", ParamValue::String("hello".into())),
        ("a:='7'", ParamValue::String("7".into())),
        ("a:=[1, 2]", ParamValue::IntegerArray(vec![1, 2])),
        ("a:=[1, 2.5]", ParamValue::DoubleArray(vec![1.0, 2.5])),
        (
            "a:=[x, y]",
            ParamValue::StringArray(vec!["x".into(), "y".into()]),
        ),
    ];
    for (arg, want) in cases {
        let (_, v) = parse_param_override(arg).unwrap();
        assert_eq!(v, want, "{arg}");
    }
    assert!(matches!(
        parse_param_override("a:=[1, x]"),
        Err(ArgsError::BadParamValue { .. })
    ));
    assert!(matches!(
        parse_param_override("a:={b: 1}"),
        Err(ArgsError::BadParamValue { .. })
    ));
}

#[test]
fn malformed_command_lines_are_typed_errors() {
    let err = |args: &[&str]| RosArgs::parse(args.iter().copied()).unwrap_err();
    assert_eq!(
        err(&["--ros-args", "-p"]),
        ArgsError::MissingValue { flag: "-p".into() }
    );
    assert!(matches!(
        err(&["--ros-args", "-p", "rate"]),
        ArgsError::ParamSyntax { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-r", "a"]),
        ArgsError::RemapSyntax { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-r", "__node:=9bad"]),
        ArgsError::BadName {
            what: "node name",
            ..
        }
    ));
    assert!(matches!(
        err(&["--ros-args", "-r", "__ns:=relative"]),
        ArgsError::BadName {
            what: "namespace",
            ..
        }
    ));
    assert!(matches!(
        err(&["--ros-args", "-r", "/a//b:=/c"]),
        ArgsError::BadName {
            what: "topic name",
            ..
        }
    ));
    assert!(matches!(
        err(&["--ros-args", "--frobnicate"]),
        ArgsError::UnknownFlag { .. }
    ));
    // Outside --ros-args anything goes.
    assert_eq!(
        RosArgs::parse(["--frobnicate"]).unwrap().other,
        vec!["--frobnicate"]
    );
}

const FILE: &str = r#"
/**:
  ros__parameters:
    world_frame: world
    rate: 1000
dcm_walking:
  ros__parameters:
    rate: 500.0
    gains:
      k_dcm: 3.0
      enabled: true
robot:
  walker:
    ros__parameters:
      rate: 250
/other:
  ros__parameters:
    rate: 1
"#;

#[test]
fn params_file_sections_match_the_node() {
    let p = Parameters::from_params_yaml(FILE, "/dcm_walking", "f.yaml").unwrap();
    assert_eq!(p.f64_or("rate", 0.0).unwrap(), 500.0);
    assert_eq!(p.f64_or("gains.k_dcm", 0.0).unwrap(), 3.0);
    assert!(p.bool_or("gains.enabled", false).unwrap());
    assert_eq!(p.string_or("world_frame", "x").unwrap(), "world");
    let r = Parameters::from_params_yaml(FILE, "/robot/walker", "f.yaml").unwrap();
    assert_eq!(r.i64_or("rate", 0).unwrap(), 250);
    let o = Parameters::from_params_yaml(FILE, "/ns/unrelated", "f.yaml").unwrap();
    assert_eq!(o.i64_or("rate", 0).unwrap(), 1000);
    assert_eq!(o.get("gains.k_dcm"), None);
}

#[test]
fn typed_getters_refuse_wrong_types_and_unknown_names() {
    let p = Parameters::from_params_yaml(FILE, "/dcm_walking", "f.yaml").unwrap();
    assert!(matches!(
        p.i64_or("rate", 0),
        Err(ArgsError::ParamType {
            expected: "integer",
            found: "double",
            ..
        })
    ));
    assert!(matches!(
        p.string_or("rate", ""),
        Err(ArgsError::ParamType { .. })
    ));
    assert!(p
        .refuse_unknown(&["rate", "world_frame", "gains.k_dcm", "gains.enabled"])
        .is_ok());
    assert!(matches!(
        p.refuse_unknown(&["rate", "world_frame"]),
        Err(ArgsError::UnknownParam { .. })
    ));
    assert!(matches!(
        p.f64_in("rate", 1000.0, 1.0, 100.0),
        Err(ArgsError::ParamRange { .. })
    ));
}

#[test]
fn bad_params_files_are_errors() {
    for bad in [
        "[1, 2]",
        "n:\n  ros__parameters: 3\n",
        "n: 4\n",
        "n:\n  ros__parameters:\n    a: null\n",
    ] {
        assert!(
            Parameters::from_params_yaml(bad, "/n", "bad.yaml").is_err(),
            "{bad}"
        );
    }
}

#[test]
fn overrides_and_files_apply_in_order() {
    let dir = std::env::temp_dir().join(format!("dcm_walking_args_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("p.yaml");
    std::fs::write(
        &file,
        "/**:\n  ros__parameters:\n    rate: 200\n    world_frame: w\n",
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let a = RosArgs::parse([
        "--ros-args",
        "-p",
        "rate:=100",
        "--params-file",
        f,
        "-p",
        "world_frame:=odom",
    ])
    .unwrap();
    let p = a.load_parameters("/dcm_walking").unwrap();
    assert_eq!(p.i64_or("rate", 0).unwrap(), 200);
    assert_eq!(p.string_or("world_frame", "").unwrap(), "odom");
    let missing = RosArgs::parse(["--ros-args", "--params-file", "/nonexistent/x.yaml"]).unwrap();
    assert!(matches!(
        missing.load_parameters("/n"),
        Err(ArgsError::ParamsFile { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn node_patterns() {
    assert!(node_pattern_matches("/**", "/a/b"));
    assert!(node_pattern_matches("b", "/b"));
    assert!(!node_pattern_matches("b", "/a/b"));
    assert!(node_pattern_matches("/a/*", "/a/b"));
    assert!(node_pattern_matches("/**/b", "/x/y/b"));
    assert!(!node_pattern_matches("/**/b", "/x/y/c"));
}

//! `--ros-args` parsing and parameter files (`ros2-client` parses neither; `launch_ros` starts a
//! node as `EXE --ros-args -r __node:=NAME --params-file FILE ...`).
//!
//! Supported inside `--ros-args` (until `--` or the end; `--ros-args` may appear again):
//! `-p`/`--param NAME:=VALUE` (VALUE read as YAML: bool, integer, double, string or a
//! homogeneous list of those), `--params-file FILE` (ROS 2 YAML, `NODE: ros__parameters:`),
//! `-r`/`--remap [NODE:]FROM:=TO` including `__node:=` (alias `__name:=`) and `__ns:=`,
//! `--log-level [LOGGER:=]LEVEL`, `-e`/`--enclave VALUE` (accepted, unused) and the
//! `--enable-*`/`--disable-*` logging flags (accepted, unused). Anything else inside
//! `--ros-args` is an error; arguments outside it are kept in [`RosArgs::other`].
//!
//! Parameter precedence: parameter files and `-p` overrides are applied in the order they
//! appear on the command line, later ones winning (as `rcl` does).

use std::collections::BTreeMap;
use std::path::PathBuf;

/// A parameter value, with the ROS 2 parameter types.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `bool`.
    Bool(bool),
    /// `integer` (64-bit).
    Integer(i64),
    /// `double`.
    Double(f64),
    /// `string`.
    String(String),
    /// `bool[]`.
    BoolArray(Vec<bool>),
    /// `integer[]`.
    IntegerArray(Vec<i64>),
    /// `double[]`.
    DoubleArray(Vec<f64>),
    /// `string[]`.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The ROS 2 type name of the value (`bool`, `integer`, `double[]`, ...).
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool[]",
            ParamValue::IntegerArray(_) => "integer[]",
            ParamValue::DoubleArray(_) => "double[]",
            ParamValue::StringArray(_) => "string[]",
        }
    }

    /// Converts a YAML value; `None` for what no ROS 2 parameter type holds (null, maps,
    /// nested or mixed lists). Integers mixed with doubles in a list make a `double[]`.
    pub fn from_yaml(value: &Yaml) -> Option<ParamValue> {
        match value {
            Yaml::Bool(b) => Some(ParamValue::Bool(*b)),
            Yaml::Integer(i) => Some(ParamValue::Integer(*i)),
            Yaml::Double(x) => Some(ParamValue::Double(*x)),
            Yaml::String(s) => Some(ParamValue::String(s.clone())),
            Yaml::Sequence(items) => array_from_yaml(items),
            Yaml::Null | Yaml::Mapping(_) => None,
        }
    }
}

/// An untyped YAML value, as a ROS 2 parameter file or a `-p name:=value` holds it. Mappings
/// keep their file order (later sections of a params file win).
#[derive(Debug, Clone, PartialEq)]
pub enum Yaml {
    /// `~`, `null` or nothing.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// An integer that fits `i64`.
    Integer(i64),
    /// Any other number.
    Double(f64),
    /// A string.
    String(String),
    /// A list.
    Sequence(Vec<Yaml>),
    /// A mapping, in file order.
    Mapping(Vec<(Yaml, Yaml)>),
}

impl Yaml {
    fn as_str(&self) -> Option<&str> {
        match self {
            Yaml::String(s) => Some(s),
            _ => None,
        }
    }

    fn as_mapping(&self) -> Option<&[(Yaml, Yaml)]> {
        match self {
            Yaml::Mapping(m) => Some(m),
            _ => None,
        }
    }

    /// Parses YAML text (the rules of [`crate::core::yaml`]).
    pub fn parse(text: &str) -> Result<Yaml, crate::core::yaml::YamlError> {
        crate::core::yaml::from_str(text)
    }
}

impl<'de> serde::Deserialize<'de> for Yaml {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Yaml, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Yaml;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a YAML value")
            }
            fn visit_unit<E>(self) -> Result<Yaml, E> {
                Ok(Yaml::Null)
            }
            fn visit_none<E>(self) -> Result<Yaml, E> {
                Ok(Yaml::Null)
            }
            fn visit_some<D: serde::Deserializer<'de>>(self, d: D) -> Result<Yaml, D::Error> {
                serde::Deserialize::deserialize(d)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Yaml, E> {
                Ok(Yaml::Bool(b))
            }
            fn visit_i64<E>(self, i: i64) -> Result<Yaml, E> {
                Ok(Yaml::Integer(i))
            }
            fn visit_u64<E>(self, u: u64) -> Result<Yaml, E> {
                Ok(i64::try_from(u).map_or(Yaml::Double(u as f64), Yaml::Integer))
            }
            fn visit_f64<E>(self, x: f64) -> Result<Yaml, E> {
                Ok(Yaml::Double(x))
            }
            fn visit_str<E>(self, s: &str) -> Result<Yaml, E> {
                Ok(Yaml::String(s.to_owned()))
            }
            fn visit_string<E>(self, s: String) -> Result<Yaml, E> {
                Ok(Yaml::String(s))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Yaml, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element()? {
                    items.push(item);
                }
                Ok(Yaml::Sequence(items))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Yaml, A::Error> {
                let mut entries = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    entries.push(entry);
                }
                Ok(Yaml::Mapping(entries))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

fn array_from_yaml(items: &[Yaml]) -> Option<ParamValue> {
    if items.is_empty() {
        // YAML cannot tell the element type of an empty list: read as string[].
        return Some(ParamValue::StringArray(Vec::new()));
    }
    if let Some(b) = items
        .iter()
        .map(|v| match v {
            Yaml::Bool(b) => Some(*b),
            _ => None,
        })
        .collect()
    {
        return Some(ParamValue::BoolArray(b));
    }
    if let Some(i) = items
        .iter()
        .map(|v| match v {
            Yaml::Integer(i) => Some(*i),
            _ => None,
        })
        .collect()
    {
        return Some(ParamValue::IntegerArray(i));
    }
    if let Some(x) = items
        .iter()
        .map(|v| match v {
            Yaml::Integer(i) => Some(*i as f64),
            Yaml::Double(x) => Some(*x),
            _ => None,
        })
        .collect()
    {
        return Some(ParamValue::DoubleArray(x));
    }
    if let Some(s) = items
        .iter()
        .map(|v| v.as_str().map(str::to_owned))
        .collect()
    {
        return Some(ParamValue::StringArray(s));
    }
    None
}

/// A malformed command line or parameter file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// A flag inside `--ros-args` that this node does not know.
    #[error("unknown argument {flag:?} inside --ros-args")]
    UnknownFlag {
        /// The argument.
        flag: String,
    },
    /// A flag that needs a value was last.
    #[error("{flag} needs a value")]
    MissingValue {
        /// The flag.
        flag: String,
    },
    /// `-p` argument not of the form `NAME:=VALUE`.
    #[error("-p {arg:?}: expected NAME:=VALUE")]
    ParamSyntax {
        /// The argument.
        arg: String,
    },
    /// `-r` argument not of the form `[NODE:]FROM:=TO`.
    #[error("-r {arg:?}: expected [NODE:]FROM:=TO")]
    RemapSyntax {
        /// The argument.
        arg: String,
    },
    /// An invalid node name, namespace, parameter name or topic name.
    #[error("invalid {what} {value:?}: {reason}")]
    BadName {
        /// "node name", "namespace", "parameter name" or "topic name".
        what: &'static str,
        /// The value.
        value: String,
        /// Why.
        reason: &'static str,
    },
    /// A parameter value of no ROS 2 type (null, map, nested or mixed list).
    #[error("parameter {name}: value {value} has no ROS 2 parameter type")]
    BadParamValue {
        /// Parameter name.
        name: String,
        /// The value, printed.
        value: String,
    },
    /// A parameter file that cannot be read or is not ROS 2 parameter YAML.
    #[error("parameter file {path}: {message}")]
    ParamsFile {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A parameter has another type than the node expects.
    #[error("parameter {name}: expected {expected}, got {found} ({value})")]
    ParamType {
        /// Parameter name.
        name: String,
        /// The expected type.
        expected: &'static str,
        /// The type given.
        found: &'static str,
        /// The value, printed.
        value: String,
    },
    /// A parameter the node does not declare.
    #[error("unknown parameter {name:?} (known: {known})")]
    UnknownParam {
        /// Parameter name.
        name: String,
        /// The declared names, comma separated.
        known: String,
    },
    /// A declared parameter without a value where every declared one must have one (a table
    /// applied to values checked against another).
    #[error("parameter {name} has no value")]
    MissingParam {
        /// Parameter name.
        name: String,
    },
    /// A parameter outside its allowed range.
    #[error("parameter {name} = {value} is out of range: {reason}")]
    ParamRange {
        /// Parameter name.
        name: String,
        /// The value, printed.
        value: String,
        /// The allowed range, in words.
        reason: String,
    },
}

/// One `-r [NODE:]FROM:=TO` topic remapping.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node (base name), or every node when `None`.
    pub node: Option<String>,
    /// Name to replace (absolute, or relative to the node's namespace).
    pub from: String,
    /// Replacement (absolute, or relative to the node's namespace).
    pub to: String,
}

/// One parameter source, in command-line order.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamSource {
    /// `--params-file FILE`.
    File(PathBuf),
    /// `-p NAME:=VALUE`.
    Override(String, ParamValue),
}

/// The parsed ROS arguments of a node's command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME` (last one wins).
    pub node_name: Option<String>,
    /// `-r __ns:=/NS` (last one wins).
    pub namespace: Option<String>,
    /// Topic remappings, in order (the first matching rule applies).
    pub remaps: Vec<Remap>,
    /// Parameter files and overrides, in order.
    pub param_sources: Vec<ParamSource>,
    /// `--log-level` values, as given.
    pub log_levels: Vec<String>,
    /// Arguments outside `--ros-args`, in order.
    pub other: Vec<String>,
}

/// Flags inside `--ros-args` that are accepted and have no effect here.
const IGNORED_FLAGS: [&str; 6] = [
    "--enable-rosout-logs",
    "--disable-rosout-logs",
    "--enable-stdout-logs",
    "--disable-stdout-logs",
    "--enable-external-lib-logs",
    "--disable-external-lib-logs",
];

impl RosArgs {
    /// Parses the command line without the program name.
    pub fn parse<I, S>(args: I) -> Result<RosArgs, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let args: Vec<String> = args.into_iter().map(|s| s.as_ref().to_owned()).collect();
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut i = 0;
        while let Some(arg) = args.get(i) {
            i += 1;
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.other.push(arg.clone());
                continue;
            }
            if arg == "--" {
                in_ros = false;
                continue;
            }
            let mut value = |flag: &str| -> Result<String, ArgsError> {
                let v = args
                    .get(i)
                    .cloned()
                    .ok_or_else(|| ArgsError::MissingValue {
                        flag: flag.to_owned(),
                    })?;
                i += 1;
                Ok(v)
            };
            match arg.as_str() {
                "-p" | "--param" => {
                    let v = value(arg)?;
                    let (name, value) = parse_param_override(&v)?;
                    out.param_sources.push(ParamSource::Override(name, value));
                }
                "--params-file" => {
                    let v = value(arg)?;
                    out.param_sources.push(ParamSource::File(PathBuf::from(v)));
                }
                "-r" | "--remap" => {
                    let v = value(arg)?;
                    out.add_remap(&v)?;
                }
                "--log-level" => {
                    let v = value(arg)?;
                    out.log_levels.push(v);
                }
                "-e" | "--enclave" => {
                    value(arg)?;
                }
                flag if IGNORED_FLAGS.contains(&flag) => {}
                _ => {
                    return Err(ArgsError::UnknownFlag { flag: arg.clone() });
                }
            }
        }
        Ok(out)
    }

    fn add_remap(&mut self, arg: &str) -> Result<(), ArgsError> {
        let syntax = || ArgsError::RemapSyntax {
            arg: arg.to_owned(),
        };
        let (lhs, to) = arg.split_once(":=").ok_or_else(syntax)?;
        let (node, from) = match lhs.split_once(':') {
            Some((node, from)) => (Some(node), from),
            None => (None, lhs),
        };
        if from.is_empty() || to.is_empty() || node == Some("") {
            return Err(syntax());
        }
        match from {
            "__node" | "__name" => {
                validate_node_name(to)?;
                if node.is_none() {
                    self.node_name = Some(to.to_owned());
                }
            }
            "__ns" => {
                validate_namespace(to)?;
                if node.is_none() {
                    self.namespace = Some(to.to_owned());
                }
            }
            _ => {
                validate_topic_name(from)?;
                validate_topic_name(to)?;
                self.remaps.push(Remap {
                    node: node.map(str::to_owned),
                    from: from.to_owned(),
                    to: to.to_owned(),
                });
            }
        }
        Ok(())
    }

    /// The node's base name: `__node:=` if given, else `default`.
    pub fn node_name_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.node_name.as_deref().unwrap_or(default)
    }

    /// The node's namespace: `__ns:=` if given, else `/`.
    pub fn namespace(&self) -> &str {
        self.namespace.as_deref().unwrap_or("/")
    }

    /// The fully qualified node name, e.g. `/robot/dcm_walking`.
    pub fn fully_qualified_name(&self, default_node: &str) -> String {
        join_name(self.namespace(), self.node_name_or(default_node))
    }

    /// The topic `name` (absolute, as the code uses it) after remapping for the node
    /// `node_base_name`: the first rule whose `FROM` (relative ones resolved in the node's
    /// namespace) equals `name` gives `TO` (resolved likewise). Absolute names are not moved by
    /// `__ns`.
    pub fn resolve_topic(&self, node_base_name: &str, name: &str) -> String {
        let ns = self.namespace();
        for rule in &self.remaps {
            if rule.node.as_deref().is_some_and(|n| n != node_base_name) {
                continue;
            }
            if resolve_in(ns, &rule.from) == name {
                return resolve_in(ns, &rule.to);
            }
        }
        name.to_owned()
    }

    /// Reads every parameter file and applies every override, in command-line order, for the
    /// node `fully_qualified_name`.
    pub fn load_parameters(&self, fully_qualified_name: &str) -> Result<Parameters, ArgsError> {
        let mut params = Parameters::default();
        for source in &self.param_sources {
            match source {
                ParamSource::File(path) => {
                    let text =
                        std::fs::read_to_string(path).map_err(|e| ArgsError::ParamsFile {
                            path: path.display().to_string(),
                            message: e.to_string(),
                        })?;
                    let from_file = Parameters::from_params_yaml(
                        &text,
                        fully_qualified_name,
                        &path.display().to_string(),
                    )?;
                    params.values.extend(from_file.values);
                }
                ParamSource::Override(name, value) => {
                    params.values.insert(name.clone(), value.clone());
                }
            }
        }
        Ok(params)
    }
}

fn join_name(namespace: &str, base: &str) -> String {
    if namespace.ends_with('/') {
        format!("{namespace}{base}")
    } else {
        format!("{namespace}/{base}")
    }
}

fn resolve_in(namespace: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_owned()
    } else {
        join_name(namespace, name)
    }
}

fn parse_param_override(arg: &str) -> Result<(String, ParamValue), ArgsError> {
    let (name, text) = arg.split_once(":=").ok_or_else(|| ArgsError::ParamSyntax {
        arg: arg.to_owned(),
    })?;
    validate_param_name(name)?;
    let yaml = Yaml::parse(text).unwrap_or_else(|_| Yaml::String(text.to_owned()));
    let value = ParamValue::from_yaml(&yaml).ok_or_else(|| ArgsError::BadParamValue {
        name: name.to_owned(),
        value: text.to_owned(),
    })?;
    Ok((name.to_owned(), value))
}

fn is_token(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && !s.contains("__")
}

fn validate_node_name(name: &str) -> Result<(), ArgsError> {
    if is_token(name) {
        Ok(())
    } else {
        Err(ArgsError::BadName {
            what: "node name",
            value: name.to_owned(),
            reason: "letters, digits and single underscores, not starting with a digit",
        })
    }
}

fn validate_namespace(ns: &str) -> Result<(), ArgsError> {
    let ok = ns == "/"
        || (ns.starts_with('/') && !ns.ends_with('/') && ns[1..].split('/').all(is_token));
    if ok {
        Ok(())
    } else {
        Err(ArgsError::BadName {
            what: "namespace",
            value: ns.to_owned(),
            reason: "absolute, slash-separated tokens (e.g. /robot)",
        })
    }
}

fn validate_topic_name(name: &str) -> Result<(), ArgsError> {
    let body = name.strip_prefix('/').unwrap_or(name);
    if !body.is_empty() && body.split('/').all(is_token) {
        Ok(())
    } else {
        Err(ArgsError::BadName {
            what: "topic name",
            value: name.to_owned(),
            reason: "slash-separated tokens, no empty or repeated slashes",
        })
    }
}

fn validate_param_name(name: &str) -> Result<(), ArgsError> {
    if !name.is_empty() && name.split('.').all(is_token) {
        Ok(())
    } else {
        Err(ArgsError::BadName {
            what: "parameter name",
            value: name.to_owned(),
            reason: "dot-separated tokens of letters, digits and underscores",
        })
    }
}

/// True when the node-name pattern of a parameter file (`/**`, `name`, `/ns/name`, with `*`
/// for one segment and `**` for any number) matches the fully qualified node name.
fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    let pattern = pattern.strip_prefix('/').unwrap_or(pattern);
    let p: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    let n: Vec<&str> = fqn.split('/').filter(|s| !s.is_empty()).collect();
    fn go(p: &[&str], n: &[&str]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((&"**", rest)) => (0..=n.len()).any(|k| go(rest, &n[k..])),
            Some((seg, rest)) => match n.split_first() {
                Some((first, n_rest)) => (*seg == "*" || seg == first) && go(rest, n_rest),
                None => false,
            },
        }
    }
    go(&p, &n)
}

/// The parameters of one node: name → value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parameters {
    values: BTreeMap<String, ParamValue>,
}

impl Parameters {
    /// The parameters for node `fqn` in a ROS 2 parameter file (`source` names it in errors).
    /// Node keys may be nested (`ns: {node: {ros__parameters: ...}}`) and use wildcards;
    /// nested parameter maps become dotted names (`gains.k_dcm`). Sections are applied in file
    /// order, later ones winning.
    pub fn from_params_yaml(text: &str, fqn: &str, source: &str) -> Result<Parameters, ArgsError> {
        let file_error = |message: String| ArgsError::ParamsFile {
            path: source.to_owned(),
            message,
        };
        let doc = Yaml::parse(text).map_err(|e| file_error(e.message))?;
        let root = doc
            .as_mapping()
            .ok_or_else(|| file_error("top level is not a mapping of node names".to_owned()))?;
        let mut params = Parameters::default();
        collect_nodes(root, "", fqn, &mut params, source)?;
        Ok(params)
    }

    /// Sets `name` to `value` (programmatic defaults or tests).
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.values.insert(name.to_owned(), value);
    }

    /// The value of `name`, if given.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// Every given parameter name, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }

    /// Errors on the first parameter not in `known` (typos must not pass silently).
    pub fn refuse_unknown(&self, known: &[&str]) -> Result<(), ArgsError> {
        match self.names().find(|n| !known.contains(n)) {
            None => Ok(()),
            Some(name) => Err(ArgsError::UnknownParam {
                name: name.to_owned(),
                known: known.join(", "),
            }),
        }
    }

    fn type_error(name: &str, expected: &'static str, v: &ParamValue) -> ArgsError {
        ArgsError::ParamType {
            name: name.to_owned(),
            expected,
            found: v.type_name(),
            value: format!("{v:?}"),
        }
    }

    /// A `double` parameter (an `integer` is accepted and converted), or `default`.
    pub fn f64_or(&self, name: &str, default: f64) -> Result<f64, ArgsError> {
        match self.get(name) {
            None => Ok(default),
            Some(ParamValue::Double(x)) => Ok(*x),
            Some(ParamValue::Integer(i)) => Ok(*i as f64),
            Some(v) => Err(Self::type_error(name, "double", v)),
        }
    }

    /// An `integer` parameter, or `default`.
    pub fn i64_or(&self, name: &str, default: i64) -> Result<i64, ArgsError> {
        match self.get(name) {
            None => Ok(default),
            Some(ParamValue::Integer(i)) => Ok(*i),
            Some(v) => Err(Self::type_error(name, "integer", v)),
        }
    }

    /// A `bool` parameter, or `default`.
    pub fn bool_or(&self, name: &str, default: bool) -> Result<bool, ArgsError> {
        match self.get(name) {
            None => Ok(default),
            Some(ParamValue::Bool(b)) => Ok(*b),
            Some(v) => Err(Self::type_error(name, "bool", v)),
        }
    }

    /// A `string` parameter, or `default`.
    pub fn string_or(&self, name: &str, default: &str) -> Result<String, ArgsError> {
        match self.get(name) {
            None => Ok(default.to_owned()),
            Some(ParamValue::String(s)) => Ok(s.clone()),
            Some(v) => Err(Self::type_error(name, "string", v)),
        }
    }

    /// A `double[]` parameter (an `integer[]` is accepted and converted), or `default`.
    pub fn f64_array_or(&self, name: &str, default: &[f64]) -> Result<Vec<f64>, ArgsError> {
        match self.get(name) {
            None => Ok(default.to_vec()),
            Some(ParamValue::DoubleArray(x)) => Ok(x.clone()),
            Some(ParamValue::IntegerArray(x)) => Ok(x.iter().map(|i| *i as f64).collect()),
            Some(v) => Err(Self::type_error(name, "double[]", v)),
        }
    }

    /// A `double` parameter or `default`, which must lie in `[min, max]`.
    pub fn f64_in(&self, name: &str, default: f64, min: f64, max: f64) -> Result<f64, ArgsError> {
        let x = self.f64_or(name, default)?;
        if x.is_finite() && x >= min && x <= max {
            Ok(x)
        } else {
            Err(ArgsError::ParamRange {
                name: name.to_owned(),
                value: x.to_string(),
                reason: format!("expected a finite value in [{min}, {max}]"),
            })
        }
    }
}

fn collect_nodes(
    map: &[(Yaml, Yaml)],
    prefix: &str,
    fqn: &str,
    out: &mut Parameters,
    source: &str,
) -> Result<(), ArgsError> {
    let file_error = |message: String| ArgsError::ParamsFile {
        path: source.to_owned(),
        message,
    };
    for (key, value) in map {
        let key = key
            .as_str()
            .ok_or_else(|| file_error(format!("node key {key:?} is not a string")))?;
        if key == "ros__parameters" {
            let node_pattern = if prefix.is_empty() { "/" } else { prefix };
            let params = value.as_mapping().ok_or_else(|| {
                file_error(format!("{node_pattern}: ros__parameters is not a mapping"))
            })?;
            if node_pattern_matches(node_pattern, fqn) {
                flatten_params(params, "", out, source)?;
            }
            continue;
        }
        let child = value
            .as_mapping()
            .ok_or_else(|| file_error(format!("{key}: expected a mapping with ros__parameters")))?;
        let path = if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}/{}", prefix, key.trim_start_matches('/'))
        };
        collect_nodes(child, &path, fqn, out, source)?;
    }
    Ok(())
}

fn flatten_params(
    map: &[(Yaml, Yaml)],
    prefix: &str,
    out: &mut Parameters,
    source: &str,
) -> Result<(), ArgsError> {
    for (key, value) in map {
        let key = key.as_str().ok_or_else(|| ArgsError::ParamsFile {
            path: source.to_owned(),
            message: format!("parameter name {key:?} is not a string"),
        })?;
        let name = if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{prefix}.{key}")
        };
        validate_param_name(&name)?;
        if let Some(inner) = value.as_mapping() {
            flatten_params(inner, &name, out, source)?;
            continue;
        }
        let v = ParamValue::from_yaml(value).ok_or_else(|| ArgsError::BadParamValue {
            name: name.clone(),
            value: format!("{value:?}"),
        })?;
        out.values.insert(name, v);
    }
    Ok(())
}

#[cfg(test)]
mod tests;

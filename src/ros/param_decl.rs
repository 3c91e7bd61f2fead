//! Parameter declarations: one [`Param`] row per parameter — its [`ParamDecl`] (name, type,
//! unit, default, range, description, whether it may change while the node runs, whether a
//! robot description sets it) and its [`Access`] (how the value is read from and written to
//! the executable's configuration struct) — in one table per executable (`NODE_PARAMETERS`
//! in [`crate::ros::node::params`], `MOCK_PARAMETERS` in the tools' `mock`). A parameter's
//! name and default are written in its row only; the configuration is read and written
//! through the rows, never by looking a name up.
//!
//! The table is the single source of
//! * the configuration's defaults ([`apply_defaults`]), its values from parameters
//!   ([`Checked::apply`]) and the values it reports ([`values_of`]),
//! * the checks of `from_parameters` ([`check_all`]: unknown names, types, ranges, lengths),
//! * the descriptors of `ros2 param describe` ([`ParamDecl::descriptor`]) and the checks of a
//!   `ros2 param set` ([`ParamDecl::check`]),
//! * the `--help` text ([`help_table`]),
//! * the parameter tables of docs/interfaces.md ([`markdown_table`]) and `config/dcm_walking.yaml`
//!   ([`params_file`]); `tests/ros_params.rs` checks that both equal what the tables generate.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use ros2_client::parameters::raw;

use super::args::{ArgsError, ParamValue, Parameters};

/// The ROS 2 type of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// `bool`.
    Bool,
    /// `integer` (64-bit).
    Integer,
    /// `double` (an `integer` value is accepted and converted).
    Double,
    /// `string`.
    String,
    /// `double[]` (an `integer[]`, and the empty list, are accepted).
    DoubleArray,
}

impl ParamKind {
    /// The ROS 2 type name (`double`, `double[]`, ...).
    pub fn type_name(self) -> &'static str {
        match self {
            ParamKind::Bool => "bool",
            ParamKind::Integer => "integer",
            ParamKind::Double => "double",
            ParamKind::String => "string",
            ParamKind::DoubleArray => "double[]",
        }
    }

    /// The `rcl_interfaces/ParameterType` code.
    pub fn ros_type(self) -> u8 {
        match self {
            ParamKind::Bool => raw::ParameterType::BOOL,
            ParamKind::Integer => raw::ParameterType::INTEGER,
            ParamKind::Double => raw::ParameterType::DOUBLE,
            ParamKind::String => raw::ParameterType::STRING,
            ParamKind::DoubleArray => raw::ParameterType::DOUBLE_ARRAY,
        }
    }
}

/// A parameter's default value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DefaultValue {
    /// A `bool`.
    Bool(bool),
    /// An `integer`.
    Integer(i64),
    /// A `double`.
    Double(f64),
    /// A `string`.
    String(&'static str),
    /// A `double[]`.
    DoubleArray(&'static [f64]),
}

impl DefaultValue {
    /// The default as a parameter value.
    pub fn value(self) -> ParamValue {
        match self {
            DefaultValue::Bool(b) => ParamValue::Bool(b),
            DefaultValue::Integer(i) => ParamValue::Integer(i),
            DefaultValue::Double(x) => ParamValue::Double(x),
            DefaultValue::String(s) => ParamValue::String(s.to_owned()),
            DefaultValue::DoubleArray(v) => ParamValue::DoubleArray(v.to_vec()),
        }
    }
}

/// What values a parameter accepts besides its type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any value of the type (doubles and array elements must still be finite).
    Any,
    /// A finite double (for `double[]`: every element) in `[min, max]`.
    Double {
        /// Least value.
        min: f64,
        /// Largest value.
        max: f64,
    },
    /// An integer in `[min, max]`.
    Integer {
        /// Least value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// A string that is not empty (nor only blanks).
    NonEmpty,
    /// This one boolean value only.
    Only(bool),
}

/// How many elements a `double[]` parameter has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Length {
    /// Any number (also for scalars).
    Any,
    /// Exactly this many.
    Exactly(usize),
    /// A multiple of this many (0 included).
    MultipleOf(usize),
}

/// The declaration of one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDecl {
    /// Name.
    pub name: &'static str,
    /// Type.
    pub kind: ParamKind,
    /// Unit (SI), empty when it has none.
    pub unit: &'static str,
    /// Default value.
    pub default: DefaultValue,
    /// Accepted values.
    pub range: Range,
    /// Number of elements of a `double[]`.
    pub length: Length,
    /// What it does, one sentence.
    pub description: &'static str,
    /// False when a change through the parameter services takes effect while the node runs
    /// (at the next tick); true when it can only be set at start.
    pub read_only: bool,
    /// True when a robot description sets its value unless it is given explicitly.
    pub from_robot: bool,
}

fn fmt_f64(x: f64) -> String {
    format!("{x:?}")
}

fn fmt_list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| fmt_f64(*x)).collect();
    format!("[{}]", items.join(", "))
}

impl ParamDecl {
    /// The default, printed as in a parameter file (`1000.0`, `world`, `[0.0, 0.1]`, `''`).
    pub fn default_text(&self) -> String {
        match self.default {
            DefaultValue::Bool(b) => b.to_string(),
            DefaultValue::Integer(i) => i.to_string(),
            DefaultValue::Double(x) => fmt_f64(x),
            DefaultValue::String("") => "''".to_owned(),
            DefaultValue::String(s) => s.to_owned(),
            DefaultValue::DoubleArray(v) => fmt_list(v),
        }
    }

    /// The accepted values in words, e.g. `[1.0, 10000.0]`, `4 values in [-1000.0, 1000.0]`,
    /// `not empty`; empty when any value of the type is accepted.
    pub fn range_text(&self) -> String {
        let range = match self.range {
            Range::Any => String::new(),
            Range::Double { min, max } => format!("[{}, {}]", fmt_f64(min), fmt_f64(max)),
            Range::Integer { min, max } => format!("[{min}, {max}]"),
            Range::NonEmpty => "not empty".to_owned(),
            Range::Only(b) => format!("{b} only"),
        };
        let count = match self.length {
            Length::Any => String::new(),
            Length::Exactly(n) => format!("{n} values"),
            Length::MultipleOf(n) => format!("{n} values per item"),
        };
        match (count.is_empty(), range.is_empty()) {
            (true, _) => range,
            (false, true) => count,
            (false, false) => format!("{count} in {range}"),
        }
    }

    fn range_error(&self, value: String) -> ArgsError {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", self.unit)
        };
        ArgsError::ParamRange {
            name: self.name.to_owned(),
            value,
            reason: format!("expected {}{unit}", self.range_text()),
        }
    }

    fn in_range(&self, x: f64) -> bool {
        match self.range {
            Range::Double { min, max } => x.is_finite() && x >= min && x <= max,
            _ => x.is_finite(),
        }
    }

    /// Checks a value against the declaration and returns it in the declared type (an
    /// `integer` given for a `double` becomes a `double`, an `integer[]` or an empty list a
    /// `double[]`). The error says what is accepted.
    pub fn check(&self, value: &ParamValue) -> Result<ParamValue, ArgsError> {
        let type_error = || ArgsError::ParamType {
            name: self.name.to_owned(),
            expected: self.kind.type_name(),
            found: value.type_name(),
            value: format!("{value:?}"),
        };
        match self.kind {
            ParamKind::Bool => {
                let ParamValue::Bool(b) = value else {
                    return Err(type_error());
                };
                match self.range {
                    Range::Only(only) if *b != only => Err(self.range_error(b.to_string())),
                    _ => Ok(ParamValue::Bool(*b)),
                }
            }
            ParamKind::Integer => {
                let ParamValue::Integer(i) = value else {
                    return Err(type_error());
                };
                match self.range {
                    Range::Integer { min, max } if *i < min || *i > max => {
                        Err(self.range_error(i.to_string()))
                    }
                    _ => Ok(ParamValue::Integer(*i)),
                }
            }
            ParamKind::Double => {
                let x = match value {
                    ParamValue::Double(x) => *x,
                    ParamValue::Integer(i) => *i as f64,
                    _ => return Err(type_error()),
                };
                if self.in_range(x) {
                    Ok(ParamValue::Double(x))
                } else {
                    Err(self.range_error(x.to_string()))
                }
            }
            ParamKind::String => {
                let ParamValue::String(s) = value else {
                    return Err(type_error());
                };
                if self.range == Range::NonEmpty && s.trim().is_empty() {
                    return Err(self.range_error(format!("{s:?}")));
                }
                Ok(ParamValue::String(s.clone()))
            }
            ParamKind::DoubleArray => {
                let v: Vec<f64> = match value {
                    ParamValue::DoubleArray(v) => v.clone(),
                    ParamValue::IntegerArray(v) => v.iter().map(|i| *i as f64).collect(),
                    // YAML cannot type an empty list; the parser reads it as string[].
                    ParamValue::StringArray(v) if v.is_empty() => Vec::new(),
                    _ => return Err(type_error()),
                };
                let length_ok = match self.length {
                    Length::Any => true,
                    Length::Exactly(n) => v.len() == n,
                    Length::MultipleOf(n) => n == 0 || v.len().is_multiple_of(n),
                };
                if !length_ok || !v.iter().all(|x| self.in_range(*x)) {
                    return Err(self.range_error(fmt_list(&v)));
                }
                Ok(ParamValue::DoubleArray(v))
            }
        }
    }

    /// The description with unit, range and default, as `ros2 param describe` shows it.
    pub fn full_description(&self) -> String {
        let mut text = self.description.to_owned();
        if !self.unit.is_empty() {
            let _ = write!(text, " [{}]", self.unit);
        }
        let range = self.range_text();
        if !range.is_empty() {
            let _ = write!(text, "; range {range}");
        }
        let _ = write!(text, "; default {}", self.default_text());
        if self.read_only {
            text.push_str("; read-only: set it at start (-p or a parameter file)");
        } else {
            text.push_str("; may be set while the node runs (takes effect at the next tick)");
        }
        text
    }

    /// The `rcl_interfaces/ParameterDescriptor` of this parameter.
    pub fn descriptor(&self) -> raw::ParameterDescriptor {
        let floating_point_range = match (self.kind, self.range) {
            (ParamKind::Double, Range::Double { min, max }) => vec![raw::FloatingPointRange {
                from_value: min,
                to_value: max,
                step: 0.0,
            }],
            _ => Vec::new(),
        };
        let integer_range = match (self.kind, self.range) {
            (ParamKind::Integer, Range::Integer { min, max }) => vec![raw::IntegerRange {
                from_value: min,
                to_value: max,
                step: 0,
            }],
            _ => Vec::new(),
        };
        raw::ParameterDescriptor {
            name: self.name.to_owned(),
            r#type: self.kind.ros_type(),
            description: self.full_description(),
            additional_constraints: self.range_text(),
            read_only: self.read_only,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }
}

/// How a parameter's value is read from and written to the configuration `C` it sets: one
/// pair of functions of the declared type. The setter is given values that passed
/// [`ParamDecl::check`] (the declared type, range and length).
pub enum Access<C: 'static> {
    /// A `bool`.
    Bool {
        /// The value in `C`.
        get: fn(&C) -> bool,
        /// Sets it.
        set: fn(&mut C, bool),
    },
    /// An `integer`.
    Integer {
        /// The value in `C`.
        get: fn(&C) -> i64,
        /// Sets it.
        set: fn(&mut C, i64),
    },
    /// A `double`.
    Double {
        /// The value in `C`.
        get: fn(&C) -> f64,
        /// Sets it.
        set: fn(&mut C, f64),
    },
    /// A `string`.
    String {
        /// The value in `C`.
        get: fn(&C) -> &str,
        /// Sets it.
        set: fn(&mut C, &str),
    },
    /// A `double[]`.
    DoubleArray {
        /// The value in `C`.
        get: fn(&C) -> Vec<f64>,
        /// Sets it.
        set: fn(&mut C, &[f64]),
    },
}

impl<C> Clone for Access<C> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<C> Copy for Access<C> {}

impl<C> std::fmt::Debug for Access<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Access::{:?}", self.kind())
    }
}

impl<C> Access<C> {
    /// The type the accessors read and write.
    pub fn kind(&self) -> ParamKind {
        match self {
            Access::Bool { .. } => ParamKind::Bool,
            Access::Integer { .. } => ParamKind::Integer,
            Access::Double { .. } => ParamKind::Double,
            Access::String { .. } => ParamKind::String,
            Access::DoubleArray { .. } => ParamKind::DoubleArray,
        }
    }

    /// The value in `config`.
    pub fn get(&self, config: &C) -> ParamValue {
        match self {
            Access::Bool { get, .. } => ParamValue::Bool(get(config)),
            Access::Integer { get, .. } => ParamValue::Integer(get(config)),
            Access::Double { get, .. } => ParamValue::Double(get(config)),
            Access::String { get, .. } => ParamValue::String(get(config).to_owned()),
            Access::DoubleArray { get, .. } => ParamValue::DoubleArray(get(config)),
        }
    }

    /// Sets `value`, of the accessors' type, in `config`; a value of another type is refused
    /// (nothing changes).
    pub fn set(&self, name: &str, config: &mut C, value: &ParamValue) -> Result<(), ArgsError> {
        match (self, value) {
            (Access::Bool { set, .. }, ParamValue::Bool(b)) => set(config, *b),
            (Access::Integer { set, .. }, ParamValue::Integer(i)) => set(config, *i),
            (Access::Double { set, .. }, ParamValue::Double(x)) => set(config, *x),
            (Access::String { set, .. }, ParamValue::String(s)) => set(config, s),
            (Access::DoubleArray { set, .. }, ParamValue::DoubleArray(v)) => set(config, v),
            _ => {
                return Err(ArgsError::ParamType {
                    name: name.to_owned(),
                    expected: self.kind().type_name(),
                    found: value.type_name(),
                    value: format!("{value:?}"),
                })
            }
        }
        Ok(())
    }

    /// Copies the value from `from` into `to`.
    pub fn copy(&self, from: &C, to: &mut C) {
        match self {
            Access::Bool { get, set } => set(to, get(from)),
            Access::Integer { get, set } => set(to, get(from)),
            Access::Double { get, set } => set(to, get(from)),
            Access::String { get, set } => set(to, get(from)),
            Access::DoubleArray { get, set } => set(to, &get(from)),
        }
    }
}

/// One row of an executable's parameter table: the declaration and how the value is read
/// from and written to its configuration `C`. Dereferences to the [`ParamDecl`].
pub struct Param<C: 'static> {
    /// Name, type, unit, default, range, description, when it may change, where it comes from.
    pub decl: ParamDecl,
    /// The value in the configuration.
    pub access: Access<C>,
}

impl<C> Clone for Param<C> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<C> Copy for Param<C> {}

impl<C> std::fmt::Debug for Param<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Param")
            .field("decl", &self.decl)
            .field("access", &self.access)
            .finish()
    }
}

impl<C> std::ops::Deref for Param<C> {
    type Target = ParamDecl;

    fn deref(&self) -> &ParamDecl {
        &self.decl
    }
}

impl<C> AsRef<ParamDecl> for Param<C> {
    fn as_ref(&self) -> &ParamDecl {
        &self.decl
    }
}

impl AsRef<ParamDecl> for ParamDecl {
    fn as_ref(&self) -> &ParamDecl {
        self
    }
}

impl<C> Param<C> {
    /// The value of this parameter in `config`.
    pub fn get(&self, config: &C) -> ParamValue {
        self.access.get(config)
    }

    /// Sets `value` (checked against the declaration) in `config`.
    pub fn set(&self, config: &mut C, value: &ParamValue) -> Result<(), ArgsError> {
        let value = self.decl.check(value)?;
        self.access.set(self.decl.name, config, &value)
    }
}

fn system_clock<C>(_: &C) -> bool {
    false
}

fn refuse_sim_time<C>(_: &mut C, _: bool) {}

/// A read-only `double` parameter: `name`, `unit`, `default`, range `(min, max)`,
/// `description` and how it reads and writes its value in the configuration `C`.
#[allow(clippy::type_complexity)]
pub const fn read_only_double<C>(
    name: &'static str,
    unit: &'static str,
    default: f64,
    (min, max): (f64, f64),
    description: &'static str,
    (get, set): (fn(&C) -> f64, fn(&mut C, f64)),
) -> Param<C> {
    Param {
        decl: ParamDecl {
            name,
            kind: ParamKind::Double,
            unit,
            default: DefaultValue::Double(default),
            range: Range::Double { min, max },
            length: Length::Any,
            description,
            read_only: true,
            from_robot: false,
        },
        access: Access::Double { get, set },
    }
}
/// The `use_sim_time` row of an executable that runs on the system clock: accepted for
/// launch files, `false` only (the executable refuses `true` first), not stored in `C`.
pub const fn use_sim_time<C>(description: &'static str) -> Param<C> {
    Param {
        decl: ParamDecl {
            name: "use_sim_time",
            kind: ParamKind::Bool,
            unit: "",
            default: DefaultValue::Bool(false),
            range: Range::Only(false),
            length: Length::Any,
            description,
            read_only: true,
            from_robot: false,
        },
        access: Access::Bool {
            get: system_clock::<C>,
            set: refuse_sim_time::<C>,
        },
    }
}

/// The `world_frame` row: the `frame_id` of what the executable publishes (`description`
/// says what), not empty, `world` by default, set at start.
pub const fn world_frame<C>(
    description: &'static str,
    get: fn(&C) -> &str,
    set: fn(&mut C, &str),
) -> Param<C> {
    Param {
        decl: ParamDecl {
            name: "world_frame",
            kind: ParamKind::String,
            unit: "",
            default: DefaultValue::String("world"),
            range: Range::NonEmpty,
            length: Length::Any,
            description,
            read_only: true,
            from_robot: false,
        },
        access: Access::String { get, set },
    }
}

/// The value of every parameter of `table` in `config`, in table order.
pub fn values_of<C>(table: &[Param<C>], config: &C) -> Vec<(&'static str, ParamValue)> {
    table.iter().map(|p| (p.name, p.get(config))).collect()
}

/// Sets every parameter of `table` in `config` to its declared default.
pub fn apply_defaults<C>(table: &[Param<C>], config: &mut C) -> Result<(), ArgsError> {
    for p in table {
        p.access.set(p.name, config, &p.default.value())?;
    }
    Ok(())
}

/// Sets every parameter of `table` in `config` to its value in `values` (by the table's
/// names, as a [`ParamStore`](crate::ros::param_server::ParamStore) or [`Checked`] holds
/// them); a parameter missing from `values` is an error naming it.
pub fn apply_values<C>(
    table: &[Param<C>],
    values: &BTreeMap<&'static str, ParamValue>,
    config: &mut C,
) -> Result<(), ArgsError> {
    for p in table {
        let value = values.get(p.name).ok_or_else(|| ArgsError::MissingParam {
            name: p.name.to_owned(),
        })?;
        p.access.set(p.name, config, value)?;
    }
    Ok(())
}

/// The declarations of `table`, without the accessors.
pub fn decls<D: AsRef<ParamDecl>>(table: &[D]) -> Vec<ParamDecl> {
    table.iter().map(|d| *d.as_ref()).collect()
}

/// The declaration (or table row) named `name` in `decls`.
pub fn find<'a, D: AsRef<ParamDecl>>(decls: &'a [D], name: &str) -> Option<&'a D> {
    decls.iter().find(|d| d.as_ref().name == name)
}

/// Every declared name, in table order.
pub fn names<D: AsRef<ParamDecl>>(decls: &[D]) -> Vec<&'static str> {
    decls.iter().map(|d| d.as_ref().name).collect()
}

/// The parameters given to a node, checked against its declarations and completed with the
/// defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    values: BTreeMap<&'static str, ParamValue>,
    given: BTreeSet<&'static str>,
}

/// Refuses names not in `decls`, checks every given value ([`ParamDecl::check`]) and fills in
/// the defaults of the others.
pub fn check_all<D: AsRef<ParamDecl>>(
    decls: &[D],
    params: &Parameters,
) -> Result<Checked, ArgsError> {
    params.refuse_unknown(&names(decls))?;
    let mut values = BTreeMap::new();
    let mut given = BTreeSet::new();
    for decl in decls.iter().map(AsRef::as_ref) {
        let value = match params.get(decl.name) {
            Some(v) => {
                given.insert(decl.name);
                decl.check(v)?
            }
            None => decl.default.value(),
        };
        values.insert(decl.name, value);
    }
    Ok(Checked { values, given })
}

impl Checked {
    /// The names given (not defaulted).
    pub fn given_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.given.iter().copied()
    }

    /// Every value, by name.
    pub fn values(&self) -> &BTreeMap<&'static str, ParamValue> {
        &self.values
    }

    /// Writes every value into `config` through the accessors of `table` (the table these
    /// values were checked against).
    pub fn apply<C>(&self, table: &[Param<C>], config: &mut C) -> Result<(), ArgsError> {
        apply_values(table, &self.values, config)
    }
}

fn escape_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The docs/interfaces.md table of `decls`: name, type, unit, default, range, whether it may change at
/// run time, description.
pub fn markdown_table<D: AsRef<ParamDecl>>(decls: &[D]) -> String {
    let mut out = String::from(
        "| parameter | type | unit | default | range | set while running | description |\n\
         | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for d in decls.iter().map(AsRef::as_ref) {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | `{}` | {} | {} | {} |",
            d.name,
            d.kind.type_name(),
            if d.unit.is_empty() { "–" } else { d.unit },
            d.default_text(),
            escape_cell(&d.range_text()),
            if d.read_only { "no" } else { "**yes**" },
            escape_cell(d.description),
        );
    }
    out
}

/// The `ros__parameters` section of node `node` in a ROS 2 parameter file: every parameter
/// at its default, each with a comment of unit and description.
pub fn params_section<D: AsRef<ParamDecl>>(node: &str, decls: &[D]) -> String {
    let mut out = format!("{node}:\n  ros__parameters:\n");
    for d in decls.iter().map(AsRef::as_ref) {
        let entry = format!("    {}: {}", d.name, d.default_text());
        let unit = if d.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", d.unit)
        };
        let _ = writeln!(out, "{entry:<44} # {}{unit}", d.description);
    }
    out
}

/// The header of `config/dcm_walking.yaml`.
pub const PARAMS_FILE_HEADER: &str = "\
# Parameters of the dcm_walking node and the mock estimator (ROS 2 parameter file), at their
# defaults. Generated from the declarations in src/ros/node/params.rs and tools/src/mock.rs
# (tests/ros_params.rs checks it; DCM_WALKING_BLESS=1 cargo test --test ros_params rewrites it).
# Units: SI. Unknown names are refused by the nodes.
";

/// The whole parameter file: [`PARAMS_FILE_HEADER`] then one section per `(node, decls)`.
pub fn params_file(sections: &[(&str, &[ParamDecl])]) -> String {
    let mut out = PARAMS_FILE_HEADER.to_owned();
    for (node, decls) in sections {
        out.push_str(&params_section(node, decls));
    }
    out
}

/// The parameter table of `--help`: one line per parameter (name, type, default, unit,
/// range, `runtime` when it may be set while running) and the description below it.
pub fn help_table<D: AsRef<ParamDecl>>(decls: &[D]) -> String {
    let mut out = String::new();
    for d in decls.iter().map(AsRef::as_ref) {
        let unit = if d.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", d.unit)
        };
        let range = d.range_text();
        let range = if range.is_empty() {
            String::new()
        } else {
            format!("  range {range}")
        };
        let runtime = if d.read_only {
            ""
        } else {
            "  (settable while running)"
        };
        let _ = writeln!(
            out,
            "  {} ({}) = {}{unit}{range}{runtime}\n      {}",
            d.name,
            d.kind.type_name(),
            d.default_text(),
            d.description
        );
    }
    out
}

/// The text between `<!-- {marker}:begin -->` and `<!-- {marker}:end -->` in `text`
/// (without the marker lines), or `None` when the markers are missing.
pub fn between_markers<'a>(text: &'a str, marker: &str) -> Option<&'a str> {
    let begin = format!("<!-- {marker}:begin -->\n");
    let end = format!("<!-- {marker}:end -->");
    let start = text.find(&begin)? + begin.len();
    let stop = start + text[start..].find(&end)?;
    Some(&text[start..stop])
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: ParamDecl = ParamDecl {
        name: "rate",
        kind: ParamKind::Double,
        unit: "Hz",
        default: DefaultValue::Double(1000.0),
        range: Range::Double {
            min: 1.0,
            max: 10000.0,
        },
        length: Length::Any,
        description: "loop rate",
        read_only: true,
        from_robot: false,
    };

    const POSE: ParamDecl = ParamDecl {
        name: "pose",
        kind: ParamKind::DoubleArray,
        unit: "m",
        default: DefaultValue::DoubleArray(&[0.0, 0.0]),
        range: Range::Double {
            min: -1.0,
            max: 1.0,
        },
        length: Length::Exactly(2),
        description: "a pose",
        read_only: false,
        from_robot: false,
    };

    #[test]
    fn values_are_checked_and_converted() {
        assert_eq!(
            D.check(&ParamValue::Integer(500)).unwrap(),
            ParamValue::Double(500.0)
        );
        assert!(matches!(
            D.check(&ParamValue::Double(0.5)),
            Err(ArgsError::ParamRange { .. })
        ));
        assert!(matches!(
            D.check(&ParamValue::Double(f64::NAN)),
            Err(ArgsError::ParamRange { .. })
        ));
        assert!(matches!(
            D.check(&ParamValue::String("fast".into())),
            Err(ArgsError::ParamType { .. })
        ));
        assert_eq!(
            POSE.check(&ParamValue::IntegerArray(vec![1, 0])).unwrap(),
            ParamValue::DoubleArray(vec![1.0, 0.0])
        );
        assert!(POSE.check(&ParamValue::DoubleArray(vec![0.0])).is_err());
        assert!(POSE
            .check(&ParamValue::DoubleArray(vec![0.0, 2.0]))
            .is_err());
        let e = D.check(&ParamValue::Double(0.5)).unwrap_err().to_string();
        assert!(e.contains("[1.0, 10000.0] [Hz]"), "{e}");
    }

    #[test]
    fn descriptors_carry_type_unit_range_and_read_only() {
        let d = D.descriptor();
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(d.read_only);
        assert!(d.description.contains("[Hz]") && d.description.contains("[1.0, 10000.0]"));
        assert_eq!(d.floating_point_range.len(), 1);
        assert_eq!(d.floating_point_range[0].to_value, 10000.0);
        let p = POSE.descriptor();
        assert!(!p.read_only && p.floating_point_range.is_empty());
        assert_eq!(p.additional_constraints, "2 values in [-1.0, 1.0]");
    }

    #[test]
    fn generated_texts() {
        let table = markdown_table(&[D, POSE]);
        assert!(
            table.contains("| `rate` | double | Hz | `1000.0` | [1.0, 10000.0] | no | loop rate |")
        );
        let section = params_section("n", &[D, POSE]);
        let p = Parameters::from_params_yaml(&section, "/n", "x").unwrap();
        assert_eq!(p.get("rate"), Some(&ParamValue::Double(1000.0)));
        assert_eq!(
            p.get("pose"),
            Some(&ParamValue::DoubleArray(vec![0.0, 0.0]))
        );
        assert_eq!(
            between_markers("a\n<!-- x:begin -->\nbody\n<!-- x:end -->\n", "x"),
            Some("body\n")
        );
    }
}

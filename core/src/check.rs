//! Checks of numeric parameters and inputs, shared by the core's modules.
//!
//! Each check returns the value when it passes and otherwise an [`InvalidValue`] that names the
//! field, the value and the [`Rule`] it breaks, e.g. "`mass` must be > 0, got 0". The modules'
//! error types wrap [`InvalidValue`] (`#[error(transparent)]`), so every such message reads
//! the same. A NaN or infinite value always breaks [`Rule::Finite`], whatever else is asked.

use std::fmt;
use std::ops::RangeInclusive;

use thiserror::Error;

use crate::types::Vec3;

/// The rule a value breaks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// It must be finite (not NaN, not ±∞).
    Finite,
    /// It must be > 0.
    Positive,
    /// It must be ≥ 0.
    NonNegative,
    /// It must be ≥ `min`.
    AtLeast {
        /// Smallest accepted value.
        min: f64,
    },
    /// It must be ≤ `max`.
    AtMost {
        /// Largest accepted value.
        max: f64,
    },
    /// It must lie in [`min`, `max`].
    InRange {
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// It must lie in (`min`, `max`), bounds excluded.
    Between {
        /// The lower bound, itself refused.
        min: f64,
        /// The upper bound, itself refused.
        max: f64,
    },
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rule::Finite => f.write_str("finite"),
            Rule::Positive => f.write_str("> 0"),
            Rule::NonNegative => f.write_str(">= 0"),
            Rule::AtLeast { min } => write!(f, ">= {min}"),
            Rule::AtMost { max } => write!(f, "<= {max}"),
            Rule::InRange { min, max } => write!(f, "in [{min}, {max}]"),
            Rule::Between { min, max } => write!(f, "in ({min}, {max})"),
        }
    }
}

/// A number that breaks its rule: the field, its value and the rule.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
#[error("`{field}` must be {rule}, got {value}")]
pub struct InvalidValue {
    /// Name of the parameter or input (a vector's name for any of its components).
    pub field: &'static str,
    /// The offending value (for a vector, its first offending component).
    pub value: f64,
    /// The rule it breaks.
    pub rule: Rule,
}

/// `value` if it is finite and `holds` for it; else the error names [`Rule::Finite`] or `rule`.
fn check(
    field: &'static str,
    value: f64,
    rule: Rule,
    holds: impl FnOnce(f64) -> bool,
) -> Result<f64, InvalidValue> {
    if !value.is_finite() {
        Err(InvalidValue {
            field,
            value,
            rule: Rule::Finite,
        })
    } else if holds(value) {
        Ok(value)
    } else {
        Err(InvalidValue { field, value, rule })
    }
}

/// `value` if it is finite.
pub fn finite(field: &'static str, value: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::Finite, |_| true)
}

/// `value` if every component is finite; else the error carries the first non-finite one.
pub fn finite_vec(field: &'static str, value: &Vec3) -> Result<Vec3, InvalidValue> {
    value.iter().try_for_each(|&c| finite(field, c).map(drop))?;
    Ok(*value)
}

/// `value` if it is finite and > 0.
pub fn positive(field: &'static str, value: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::Positive, |v| v > 0.0)
}

/// `value` if it is finite and ≥ 0.
pub fn non_negative(field: &'static str, value: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::NonNegative, |v| v >= 0.0)
}

/// `value` if it is finite and in `range` (bounds included).
pub fn in_range(
    field: &'static str,
    value: f64,
    range: RangeInclusive<f64>,
) -> Result<f64, InvalidValue> {
    let rule = Rule::InRange {
        min: *range.start(),
        max: *range.end(),
    };
    check(field, value, rule, |v| range.contains(&v))
}

/// `value` if it is finite and ≥ `min`.
pub fn at_least(field: &'static str, value: f64, min: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::AtLeast { min }, |v| v >= min)
}

/// `value` if it is finite and ≤ `max`.
pub fn at_most(field: &'static str, value: f64, max: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::AtMost { max }, |v| v <= max)
}

/// `value` if it is finite and strictly between `min` and `max`.
pub fn between(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, InvalidValue> {
    check(field, value, Rule::Between { min, max }, |v| {
        v > min && v < max
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_field_value_and_rule() {
        assert_eq!(positive("mass", 2.0), Ok(2.0));
        assert_eq!(
            positive("mass", 0.0),
            Err(InvalidValue {
                field: "mass",
                value: 0.0,
                rule: Rule::Positive
            })
        );
        assert_eq!(non_negative("delay", 0.0), Ok(0.0));
        assert_eq!(
            non_negative("delay", -1.0).map_err(|e| e.rule),
            Err(Rule::NonNegative)
        );
        assert_eq!(in_range("share", 1.0, 0.0..=1.0), Ok(1.0));
        let e = in_range("share", 1.5, 0.0..=1.0).unwrap_err();
        assert_eq!(e.rule, Rule::InRange { min: 0.0, max: 1.0 });
        assert_eq!(e.to_string(), "`share` must be in [0, 1], got 1.5");
        assert_eq!(
            positive("k", -3.0).unwrap_err().to_string(),
            "`k` must be > 0, got -3"
        );
        assert_eq!(at_least("dt", 1e-3, 1e-3), Ok(1e-3));
        assert_eq!(
            at_least("dt", 0.0, 1e-3).unwrap_err().to_string(),
            "`dt` must be >= 0.001, got 0"
        );
        assert_eq!(
            at_most("offset", 0.3, 0.2).unwrap_err().to_string(),
            "`offset` must be <= 0.2, got 0.3"
        );
        assert_eq!(between("ratio", 0.5, 0.0, 1.0), Ok(0.5));
        for v in [0.0, 1.0, 2.0] {
            assert_eq!(
                between("ratio", v, 0.0, 1.0).unwrap_err().rule,
                Rule::Between { min: 0.0, max: 1.0 }
            );
        }
        assert_eq!(
            between("ratio", 1.0, 0.0, 1.0).unwrap_err().to_string(),
            "`ratio` must be in (0, 1), got 1"
        );
    }

    #[test]
    fn non_finite_values_break_the_finite_rule_first() {
        for check in [
            finite,
            positive,
            non_negative,
            |f: &'static str, v: f64| in_range(f, v, 0.0..=1.0),
            |f: &'static str, v: f64| at_least(f, v, 1.0),
            |f: &'static str, v: f64| at_most(f, v, 1.0),
            |f: &'static str, v: f64| between(f, v, 0.0, 1.0),
        ] {
            for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let e = check("x", v).unwrap_err();
                assert_eq!((e.field, e.rule), ("x", Rule::Finite));
            }
        }
        let e = finite_vec("force", &Vec3::new(1.0, f64::NAN, f64::INFINITY)).unwrap_err();
        assert_eq!((e.field, e.rule), ("force", Rule::Finite));
        assert!(e.value.is_nan());
        assert_eq!(finite_vec("force", &Vec3::x()), Ok(Vec3::x()));
    }
}

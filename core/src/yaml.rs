//! YAML text → typed values, the one way the project reads YAML (plan files, robot
//! configurations, ROS 2 parameter files): YAML 1.2 core-schema booleans only (`true` /
//! `false`; `yes`, `on`, `y` stay strings, as in ROS 2 parameter values), duplicate keys
//! refused, unknown keys refused wherever the target type says `deny_unknown_fields`, and
//! one-line errors. Parsing never panics (serde-saphyr is panic-free on any input).

use serde::de::DeserializeOwned;

/// A YAML text that does not parse into the requested type: the one-line message names the
/// offending key or value and its line and column where known.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct YamlError {
    /// The parser's message, on one line.
    pub message: String,
}

/// Parses `text` into a `T` (see the module documentation for the rules). The error names
/// the key path of the offending value (`footsteps[2].duration`), the value as written, and
/// its line and column.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, YamlError> {
    let options = serde_saphyr::options! {
        strict_booleans: true,
        duplicate_keys: serde_saphyr::DuplicateKeyPolicy::Error,
        with_snippet: false,
    };
    let mut path = None;
    serde_saphyr::with_deserializer_from_str_with_options(text, options, |de| {
        serde_path_to_error::deserialize(de).map_err(|e| {
            path = Some(e.path().to_string());
            e.into_inner()
        })
    })
    .map_err(|e| {
        let mut message = one_line(&e.to_string());
        if let Some(token) = e
            .location()
            .and_then(|l| token_at(text, l.line(), l.column()))
        {
            if !message.contains(&format!("`{token}`")) {
                message = format!("{message} (found `{token}`)");
            }
        }
        // The path names keys as written, which may hold line breaks (a key spanning lines
        // in a flow mapping): escaped, so the message stays on one line.
        match path.filter(|p| p != ".") {
            Some(p) => YamlError {
                message: format!("{}: {message}", escape_controls(&p)),
            },
            _ => YamlError { message },
        }
    })
}

/// `text` with every control character (line breaks, tabs, ...) written as its escape.
fn escape_controls(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The scalar written at 1-based `line` and `column` of `text`: up to the next flow
/// indicator, comment, key separator or end of line.
fn token_at(text: &str, line: u64, column: u64) -> Option<&str> {
    let l = text
        .lines()
        .nth(usize::try_from(line.checked_sub(1)?).ok()?)?;
    let start = l
        .char_indices()
        .nth(usize::try_from(column.checked_sub(1)?).ok()?)
        .map(|(i, _)| i)?;
    let rest = l.get(start..)?;
    let end = rest
        .find([',', ']', '}', '#'])
        .unwrap_or(rest.len())
        .min(rest.find(": ").unwrap_or(rest.len()));
    let token = rest.get(..end)?.trim();
    (!token.is_empty()).then_some(token)
}

/// Writes `value` as YAML text (plan files written by the tools).
pub fn to_string<T: serde::Serialize>(value: &T) -> Result<String, YamlError> {
    serde_saphyr::to_string(value).map_err(|e| YamlError {
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct S {
        a: f64,
        b: Option<String>,
    }

    #[test]
    fn parses_and_refuses_what_it_should() {
        assert_eq!(
            from_str::<S>("a: 1.5\nb: yes").unwrap(),
            S {
                a: 1.5,
                b: Some("yes".into())
            }
        );
        let wrong = from_str::<S>("b: x\na: high").unwrap_err();
        assert!(wrong.message.starts_with("a: "), "{wrong}");
        assert!(wrong.message.contains("`high`"), "{wrong}");
        assert!(wrong.message.contains("line 2"), "{wrong}");
        let unknown = from_str::<S>("a: 1\nc: 2").unwrap_err();
        assert!(unknown.message.contains('c'), "{unknown}");
        assert!(!unknown.message.contains('\n'));
        // A key spanning lines (found by fuzzing: fuzz/regressions/plan_yaml/multi_line_key.yaml).
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Outer {
            s: S,
        }
        let spanning = from_str::<Outer>("s: {a: 1, b\n\n  c: 2}").unwrap_err();
        assert!(!spanning.message.contains('\n'), "{spanning:?}");
        assert!(from_str::<S>("a: 1\na: 2").is_err(), "duplicate key");
        assert!(from_str::<S>("a: [").is_err());
        assert!(from_str::<bool>("on").is_err(), "YAML 1.1 boolean");
    }
}

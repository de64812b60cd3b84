//! State files: JSON holding the coordinates `q` and speeds `u` of a model, optionally the
//! generalised forces `tau` and the accelerations `udot`.
//!
//! A file holds one state, `{"q": [...], "u": [...]}`, or an array of them; the arrays are in
//! the model's coordinate order (`nmsim list` shows it). Every problem is reported with the
//! file's path, the state's index in an array, the key and what was expected.

use runtime::system::System;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// One state as written in a file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct State {
    /// Coordinates, one per model coordinate.
    pub q: Vec<f64>,
    /// Generalised speeds, one per coordinate.
    pub u: Vec<f64>,
    /// Generalised forces, one per coordinate (zero when absent).
    #[serde(default)]
    pub tau: Option<Vec<f64>>,
    /// Accelerations `u'`, one per coordinate (needed by inverse dynamics).
    #[serde(default)]
    pub udot: Option<Vec<f64>>,
}

/// The contents of a state file: one state, or an array of them.
#[derive(Clone, Debug, PartialEq)]
pub enum States {
    One(State),
    Many(Vec<State>),
}

impl States {
    /// The states, in file order.
    pub fn as_slice(&self) -> &[State] {
        match self {
            States::One(state) => std::slice::from_ref(state),
            States::Many(states) => states,
        }
    }
}

/// Why a state file was refused.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("cannot read state file `{}`: {error}", .path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("state file `{}` is not valid JSON: {error}", .path.display())]
    Json {
        path: PathBuf,
        error: serde_json::Error,
    },
    #[error("state file `{}`{place}: {message}", .path.display())]
    Content {
        path: PathBuf,
        /// `""` for a single state, `" state [i]"` in an array.
        place: String,
        message: String,
    },
}

/// What the caller needs besides `q` and `u`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// Only `q` and `u` (with `tau` allowed).
    State,
    /// `udot` too.
    Accelerations,
}

/// The expected shape, for error messages.
const EXPECTED: &str =
    r#"expected an object {"q": [...], "u": [...]} (optionally "tau", "udot") or an array of them"#;

/// Read and check the state file at `path` against `sys`.
pub fn read(path: &Path, sys: &dyn System, need: Need) -> Result<States, StateError> {
    let text = std::fs::read_to_string(path).map_err(|error| StateError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    parse(&text, path, sys, need)
}

/// Parse and check the text of a state file; `path` names it in errors.
pub fn parse(text: &str, path: &Path, sys: &dyn System, need: Need) -> Result<States, StateError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|error| StateError::Json {
            path: path.to_path_buf(),
            error,
        })?;
    let content = |place: String, message: String| StateError::Content {
        path: path.to_path_buf(),
        place,
        message,
    };
    match value {
        serde_json::Value::Array(items) => {
            if items.is_empty() {
                return Err(content(
                    String::new(),
                    format!("the array is empty; {EXPECTED}"),
                ));
            }
            let mut states = Vec::with_capacity(items.len());
            for (i, item) in items.into_iter().enumerate() {
                let place = format!(" state [{i}]");
                states.push(decode(item, sys, need).map_err(|m| content(place, m))?);
            }
            Ok(States::Many(states))
        }
        value @ serde_json::Value::Object(_) => decode(value, sys, need)
            .map(States::One)
            .map_err(|m| content(String::new(), m)),
        other => Err(content(
            String::new(),
            format!("found {}; {EXPECTED}", kind(&other)),
        )),
    }
}

fn kind(value: &serde_json::Value) -> &'static str {
    match value {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

fn decode(value: serde_json::Value, sys: &dyn System, need: Need) -> Result<State, String> {
    if !value.is_object() {
        return Err(format!("found {}; {EXPECTED}", kind(&value)));
    }
    let state: State = serde_json::from_value(value).map_err(|e| format!("{e}; {EXPECTED}"))?;
    let n = sys.n_q();
    let names = sys.coordinate_names().join(", ");
    let check = |key: &str, values: &[f64]| -> Result<(), String> {
        if values.len() != n {
            return Err(format!(
                "`{key}` has {} value{} but model `{}` has {n} coordinate{} ({names})",
                values.len(),
                if values.len() == 1 { "" } else { "s" },
                sys.name(),
                if n == 1 { "" } else { "s" },
            ));
        }
        Ok(())
    };
    check("q", &state.q)?;
    check("u", &state.u)?;
    if let Some(tau) = &state.tau {
        check("tau", tau)?;
    }
    match (&state.udot, need) {
        (Some(udot), _) => check("udot", udot)?,
        (None, Need::Accelerations) => {
            return Err(format!(
                "missing `udot`: inverse dynamics needs the accelerations, {n} value{} ({names})",
                if n == 1 { "" } else { "s" }
            ))
        }
        (None, Need::State) => {}
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Pendulum;

    fn parse_str(text: &str, need: Need) -> Result<States, StateError> {
        parse(text, Path::new("s.json"), &Pendulum::default(), need)
    }

    #[test]
    fn one_state_and_an_array_of_states() {
        let one = parse_str(r#"{"q": [0.5], "u": [-1]}"#, Need::State).unwrap();
        assert_eq!(one.as_slice().len(), 1);
        assert_eq!(one.as_slice()[0].q, [0.5]);
        assert_eq!(one.as_slice()[0].u, [-1.0]);
        let many = parse_str(
            r#"[{"q": [0.5], "u": [1], "udot": [2]}, {"q": [1], "u": [0], "udot": [0], "tau": [3]}]"#,
            Need::Accelerations,
        )
        .unwrap();
        assert_eq!(many.as_slice().len(), 2);
        assert_eq!(many.as_slice()[1].tau, Some(vec![3.0]));
    }

    #[test]
    fn wrong_lengths_name_the_key_the_model_and_its_coordinates() {
        let err = parse_str(r#"{"q": [0.5, 1], "u": [0]}"#, Need::State).unwrap_err();
        assert_eq!(
            err.to_string(),
            "state file `s.json`: `q` has 2 values but model `test_pendulum` has 1 coordinate (theta)"
        );
        let err = parse_str(
            r#"[{"q": [0], "u": [0]}, {"q": [0], "u": []}]"#,
            Need::State,
        )
        .unwrap_err();
        assert!(err
            .to_string()
            .starts_with("state file `s.json` state [1]: `u` has 0 values"));
    }

    #[test]
    fn missing_keys_unknown_keys_and_bad_json_are_explained() {
        let err = parse_str(r#"{"q": [0]}"#, Need::State)
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing field `u`"), "{err}");
        let err = parse_str(r#"{"q": [0], "u": [0], "qd": [1]}"#, Need::State)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `qd`"), "{err}");
        let err = parse_str(r#"{"q": [0], "u": [0]}"#, Need::Accelerations)
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing `udot`"), "{err}");
        let err = parse_str(r#"{"q": [0], "u": ["x"]}"#, Need::State)
            .unwrap_err()
            .to_string();
        assert!(err.contains("invalid type: string"), "{err}");
        let err = parse_str("{\"q\": [0],\n \"u\": [0", Need::State)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("state file `s.json` is not valid JSON"),
            "{err}"
        );
        assert!(err.contains("line 2"), "{err}");
        let err = parse_str("[1, 2]", Need::State).unwrap_err().to_string();
        assert!(err.contains("state [0]: found a number"), "{err}");
    }

    #[test]
    fn a_missing_file_names_the_path() {
        let err = read(
            Path::new("/nonexistent/s.json"),
            &Pendulum::default(),
            Need::State,
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.starts_with("cannot read state file `/nonexistent/s.json`"),
            "{err}"
        );
    }
}

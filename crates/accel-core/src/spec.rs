//! Structure specs `NAME[:key=value,...]` and typed parameter sets: what every structure's
//! parameters are parsed with. The table of structures that uses them is [`crate::registry`].

use crate::accel::BuildError;
use serde::Serialize;

/// Error in a structure spec: unknown name, unknown key, bad value. Messages list the valid choices.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The text is not `NAME[:key=value,...]`.
    #[error("malformed structure spec {spec:?}: {reason} (expected NAME[:key=value,...])")]
    Malformed {
        /// The spec.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// No structure of that name.
    #[error("unknown structure {name:?}; valid structures: {valid}")]
    UnknownStructure {
        /// The name given.
        name: String,
        /// Comma-separated valid names.
        valid: String,
    },
    /// The structure has no such parameter.
    #[error("{structure}: unknown parameter {key:?}; valid parameters: {valid}")]
    UnknownKey {
        /// Structure name.
        structure: String,
        /// The key given.
        key: String,
        /// Valid keys with their value types.
        valid: String,
    },
    /// The value does not parse or is out of range.
    #[error("{structure}: bad value {value:?} for {key}: {reason}")]
    BadValue {
        /// Structure name.
        structure: String,
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// A registry already holds a structure of that name.
    #[error("structure {name:?} is registered twice")]
    Duplicate {
        /// The name.
        name: String,
    },
    /// The build itself failed.
    #[error("{structure}: {error}")]
    Build {
        /// Structure name.
        structure: String,
        /// The build error.
        error: BuildError,
    },
}

/// A parsed `NAME[:key=value,...]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AccelSpec {
    /// Structure name.
    pub name: String,
    /// Key/value pairs in the order given.
    pub params: Vec<(String, String)>,
}

impl std::str::FromStr for AccelSpec {
    type Err = SpecError;
    fn from_str(s: &str) -> Result<Self, SpecError> {
        let bad = |reason: &str| SpecError::Malformed {
            spec: s.to_string(),
            reason: reason.to_string(),
        };
        let (name, rest) = match s.split_once(':') {
            Some((n, r)) => (n.trim(), Some(r)),
            None => (s.trim(), None),
        };
        if name.is_empty() {
            return Err(bad("empty structure name"));
        }
        let mut params = Vec::new();
        if let Some(rest) = rest {
            for kv in rest.split(',') {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| bad(&format!("{kv:?} is not key=value")))?;
                let (k, v) = (k.trim(), v.trim());
                if k.is_empty() || v.is_empty() {
                    return Err(bad(&format!("{kv:?} has an empty key or value")));
                }
                if params.iter().any(|(pk, _): &(String, String)| pk == k) {
                    return Err(bad(&format!("key {k:?} given twice")));
                }
                params.push((k.to_string(), v.to_string()));
            }
        }
        Ok(AccelSpec {
            name: name.to_string(),
            params,
        })
    }
}

impl std::fmt::Display for AccelSpec {
    /// `NAME` or `NAME:key=value,...`, the form it was parsed from (pairs in order): the one
    /// canonical name of structure specs, procedural scenes and stress cases.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)?;
        for (i, (k, v)) in self.params.iter().enumerate() {
            write!(f, "{}{k}={v}", if i == 0 { ':' } else { ',' })?;
        }
        Ok(())
    }
}

/// A parameter set settable from `key=value` strings.
pub trait ParamSet: Clone + Default + Serialize {
    /// Valid keys with a short description of their values.
    const KEYS: &'static [(&'static str, &'static str)];
    /// Set one key; `Err` describes the allowed values.
    fn set(&mut self, key: &str, value: &str) -> Result<(), String>;

    /// Start from `base` and apply every pair, with errors that name the structure and list valid keys.
    fn from_pairs(
        structure: &str,
        base: Self,
        pairs: &[(String, String)],
    ) -> Result<Self, SpecError> {
        let mut p = base;
        for (k, v) in pairs {
            if !Self::KEYS.iter().any(|(key, _)| key == k) {
                return Err(SpecError::UnknownKey {
                    structure: structure.to_string(),
                    key: k.clone(),
                    valid: Self::KEYS
                        .iter()
                        .map(|(k, d)| format!("{k}={d}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            p.set(k, v).map_err(|reason| SpecError::BadValue {
                structure: structure.to_string(),
                key: k.clone(),
                value: v.clone(),
                reason,
            })?;
        }
        Ok(p)
    }
}

/// Parse a value of type `T`, with an error naming the expected type.
pub fn parse_value<T: std::str::FromStr>(v: &str, what: &str) -> Result<T, String> {
    v.parse::<T>().map_err(|_| format!("expected {what}"))
}

/// Parse a boolean (`true|1|on|yes`, `false|0|off|no`).
pub fn parse_bool(v: &str) -> Result<bool, String> {
    match v {
        "true" | "1" | "on" | "yes" => Ok(true),
        "false" | "0" | "off" | "no" => Ok(false),
        _ => Err("expected true|false".into()),
    }
}

/// Parse a kernel name (`mt|watertight`).
pub fn parse_kernel(v: &str) -> Result<crate::kernel::KernelKind, String> {
    use crate::kernel::KernelKind;
    parse_choice(
        v,
        &[
            ("mt", KernelKind::MollerTrumbore),
            ("watertight", KernelKind::Watertight),
        ],
    )
}

/// Parse a memory budget in MiB (integer ≥ 1), the `mem_limit=` of the structures that have it.
pub fn parse_mem_limit(v: &str) -> Result<u64, String> {
    let m: u64 = parse_value(v, "integer >= 1 (MiB)")?;
    if m == 0 {
        return Err("expected integer >= 1 (MiB)".into());
    }
    Ok(m)
}

/// Parse a choice among `names`.
pub fn parse_choice<T: Copy>(v: &str, choices: &[(&str, T)]) -> Result<T, String> {
    choices
        .iter()
        .find(|(n, _)| *n == v)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            format!(
                "expected one of {}",
                choices
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join("|")
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_specs() {
        let s: AccelSpec = "kdtree:split=median, axis=longest".parse().unwrap();
        assert_eq!(s.name, "kdtree");
        assert_eq!(
            s.params,
            vec![
                ("split".into(), "median".into()),
                ("axis".into(), "longest".into())
            ]
        );
        let s: AccelSpec = "bruteforce".parse().unwrap();
        assert!(s.params.is_empty());
        assert!("kdtree:split".parse::<AccelSpec>().is_err());
        assert!("kdtree:a=1,a=2".parse::<AccelSpec>().is_err());
        assert!(":a=1".parse::<AccelSpec>().is_err());
    }
}

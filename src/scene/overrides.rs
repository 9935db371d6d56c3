//! Keys set from the command line (`run --set servo.law=pbvs`), on top of a scene file: the
//! file is read and checked as it is, then each key is set in it and the result checked again,
//! so an error names either the file's line or the `--set` that caused it.

use std::fmt;
use std::str::FromStr;

/// One `KEY=VALUE` of `--set`: a dotted key into the scene's tables and a TOML value (a bare
/// word that is not one is taken as a string: `servo.law=2.5d`; anything else that is not TOML
/// is refused).
#[derive(Debug, Clone, PartialEq)]
pub struct KeyOverride {
    /// The dotted key, `ibvs.k_v`.
    pub key: String,
    /// Its value.
    pub value: toml::Value,
}

/// A `--set` argument that is not `KEY=VALUE`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{0}` is not KEY=VALUE (a dotted scene key, e.g. servo.law=pbvs or ibvs.k_v=12)")]
pub struct BadOverride(String);

impl FromStr for KeyOverride {
    type Err = BadOverride;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || BadOverride(text.to_owned());
        let (key, value) = text.split_once('=').ok_or_else(bad)?;
        let key = key.trim();
        let well_formed = !key.is_empty()
            && key.split('.').all(|part| {
                !part.is_empty()
                    && part
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            });
        if !well_formed {
            return Err(bad());
        }
        let value = value.trim();
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut table| table.remove("v"));
        let bare_word = !value.is_empty()
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "._-+".contains(c));
        let value = match parsed {
            Some(value) => value,
            None if bare_word => toml::Value::String(value.to_owned()),
            None => return Err(bad()),
        };
        Ok(Self {
            key: key.to_owned(),
            value,
        })
    }
}

impl fmt::Display for KeyOverride {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--set {}={}", self.key, self.value)
    }
}

/// Set `key` to `value` in `table`, making the tables on its path; the key's first part that
/// is not a table is refused with what it is.
pub(super) fn set(table: &mut toml::Table, over: &KeyOverride) -> Result<(), String> {
    let mut parts: Vec<&str> = over.key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut at = table;
    let mut path = String::new();
    for part in parts {
        path = if path.is_empty() {
            part.to_owned()
        } else {
            format!("{path}.{part}")
        };
        let entry = at
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = match entry {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(format!(
                    "`{path}` is not a table (its value is of type {})",
                    other.type_str()
                ));
            }
        };
    }
    at.insert(last.to_owned(), over.value.clone());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_override_parses_a_toml_value_or_a_bare_word_and_refuses_what_is_not_key_value() {
        let k_v: KeyOverride = "ibvs.k_v=12".parse().expect("valid");
        assert_eq!(
            (k_v.key.as_str(), k_v.value.as_integer()),
            ("ibvs.k_v", Some(12))
        );
        let law: KeyOverride = "servo.law=2.5d".parse().expect("valid");
        assert_eq!(law.value.as_str(), Some("2.5d"));
        let q: KeyOverride = "robot.initial_q=[0.1, 0.2]".parse().expect("valid");
        assert_eq!(q.value.as_array().map(Vec::len), Some(2));
        for bad in [
            "servo.law",
            "=3",
            "servo..law=1",
            "a b=1",
            "robot.initial_q=[0.1, 0.2",
        ] {
            assert!(bad.parse::<KeyOverride>().is_err(), "{bad}");
        }
        let mut table: toml::Table = "[ibvs]\nk_p = 5\nname = 3".parse().expect("toml");
        set(&mut table, &k_v).expect("settable");
        assert_eq!(table["ibvs"]["k_v"].as_integer(), Some(12));
        let into_number: KeyOverride = "ibvs.k_p.x=1".parse().expect("valid");
        let refused = set(&mut table, &into_number).expect_err("k_p is a number");
        assert!(refused.contains("`ibvs.k_p` is not a table"), "{refused}");
    }
}

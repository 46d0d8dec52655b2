//! Checks of config values, shared by every section's owner: each section (`[ddpg]` in
//! `agent::ddpg`, `[planner]` in `map::config`, `[her]` in `replay`, ...) validates its own
//! fields with these, and the experiment config adds the checks across sections. A rejected
//! value is an [`Invalid`]: the keys it is under and a message naming them, which the config
//! loader prefixes with the file and the `--set` that set the key.
use crate::error::Error;

/// A rejected value: the dotted keys it is under and the whole message (which names them).
#[derive(Debug)]
pub struct Invalid {
    /// The key, or for a check across fields every key involved.
    pub keys: Vec<String>,
    /// What is wrong, naming the keys.
    pub message: String,
}

/// The result of a check.
pub type Check = std::result::Result<(), Invalid>;

impl Invalid {
    /// A rejected value of `key`.
    pub fn new(key: &str, message: impl Into<String>) -> Self {
        Invalid { keys: vec![key.to_string()], message: message.into() }
    }

    /// A rejected combination of the values under `keys`.
    pub fn across(keys: &[&str], message: impl Into<String>) -> Self {
        Invalid { keys: keys.iter().map(|k| k.to_string()).collect(), message: message.into() }
    }
}

impl From<Invalid> for Error {
    fn from(invalid: Invalid) -> Error {
        Error::Input(invalid.message)
    }
}

/// The allowed ranges of real-valued fields.
#[derive(Clone, Copy, Debug)]
pub enum Interval {
    /// (0, 1): γ.
    Discount,
    /// (0, 1]: learning rates.
    LearningRate,
    /// [0, 1): target tracking.
    Polyak,
    /// [0, 1]: probabilities.
    Probability,
    /// [0, ∞), finite.
    NonNegative,
    /// (0, ∞), finite.
    Positive,
}

impl Interval {
    /// Whether `v` lies in the interval (NaN never does).
    pub fn contains(self, v: f64) -> bool {
        match self {
            Interval::Discount => v > 0.0 && v < 1.0,
            Interval::LearningRate => v > 0.0 && v <= 1.0,
            Interval::Polyak => (0.0..1.0).contains(&v),
            Interval::Probability => (0.0..=1.0).contains(&v),
            Interval::NonNegative => v.is_finite() && v >= 0.0,
            Interval::Positive => v.is_finite() && v > 0.0,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Interval::Discount => "(0, 1)",
            Interval::LearningRate => "(0, 1]",
            Interval::Polyak => "[0, 1)",
            Interval::Probability => "[0, 1]",
            Interval::NonNegative => "[0, ∞)",
            Interval::Positive => "(0, ∞)",
        }
    }
}

/// `key`'s real `value` lies in `interval`.
pub fn in_range(key: &str, value: f64, interval: Interval) -> Check {
    if interval.contains(value) {
        return Ok(());
    }
    Err(Invalid::new(key, format!("`{key}` = {value:?} is out of range {}", interval.label())))
}

/// `key`'s count `value` is at least `min`.
pub fn at_least(key: &str, value: u64, min: u64) -> Check {
    if value >= min {
        return Ok(());
    }
    Err(Invalid::new(key, format!("`{key}` = {value} is out of range; it must be at least {min}")))
}

/// `key` lists hidden-layer widths: at least one, each at least 1.
pub fn hidden_widths(key: &str, hidden: &[i64]) -> Check {
    if hidden.is_empty() {
        return Err(Invalid::new(key, format!("`{key}` is empty; give at least one layer width")));
    }
    if let Some(w) = hidden.iter().find(|&&w| w < 1) {
        return Err(Invalid::new(
            key,
            format!("`{key}` = {hidden:?} holds width {w}, which is out of range; widths must be at least 1"),
        ));
    }
    Ok(())
}

/// The dotted keys whose values differ between two TOML tables (a key absent on one side
/// counts), sorted: what a refused resume names, and where the report finds seeds of one
/// experiment trained with different configs.
pub fn differing_keys(a: &toml::Table, b: &toml::Table) -> Vec<String> {
    fn walk(prefix: &str, a: Option<&toml::Value>, b: Option<&toml::Value>, out: &mut Vec<String>) {
        match (a, b) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&key, x.get(k), y.get(k), out);
                }
            }
            (a, b) if a != b => out.push(prefix.to_string()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    for k in a.keys().chain(b.keys()).collect::<std::collections::BTreeSet<_>>() {
        walk(k, a.get(k), b.get(k), &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differing_keys_walk_nested_tables() {
        let a: toml::Table = "x = 1\n[t]\ny = 2\nz = [1, 2]\n".parse().unwrap();
        let b: toml::Table = "x = 1\n[t]\ny = 3\nz = [1, 2]\nw = true\n".parse().unwrap();
        assert_eq!(differing_keys(&a, &b), ["t.w", "t.y"]);
        assert!(differing_keys(&a, &a).is_empty());
    }

    #[test]
    fn intervals_take_their_ends_as_labelled() {
        let cases = [
            (Interval::Discount, [0.0, 1.0], [0.5, 0.999]),
            (Interval::LearningRate, [0.0, 1.5], [1.0, 1e-4]),
            (Interval::Polyak, [1.0, -0.1], [0.0, 0.95]),
            (Interval::Probability, [-0.1, 1.1], [0.0, 1.0]),
            (Interval::NonNegative, [-1.0, f64::INFINITY], [0.0, 3.0]),
            (Interval::Positive, [0.0, f64::INFINITY], [1e-9, 7.0]),
        ];
        for (interval, outside, inside) in cases {
            for v in outside.into_iter().chain([f64::NAN]) {
                assert!(!interval.contains(v), "{interval:?} holds {v}");
                let err = in_range("a.b", v, interval).unwrap_err();
                assert_eq!(err.keys, ["a.b"]);
                assert!(err.message.contains(interval.label()), "{}", err.message);
            }
            for v in inside {
                assert!(in_range("a.b", v, interval).is_ok(), "{interval:?} misses {v}");
            }
        }
    }

    #[test]
    fn counts_and_widths() {
        assert!(at_least("k", 2, 2).is_ok());
        assert!(at_least("k", 1, 2).unwrap_err().message.contains("at least 2"));
        assert!(hidden_widths("h", &[64, 64]).is_ok());
        assert!(hidden_widths("h", &[]).unwrap_err().message.contains("is empty"));
        assert!(hidden_widths("h", &[64, 0]).unwrap_err().message.contains("width 0"));
        let across = Invalid::across(&["a", "b"], "a exceeds b");
        assert_eq!(across.keys, ["a", "b"]);
        assert!(matches!(Error::from(across), Error::Input(m) if m == "a exceeds b"));
    }
}

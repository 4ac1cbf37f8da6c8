//! Are two runs runs of the same experiment? The differences of their resolved configurations
//! (the manifests' `config`, defaults filled in), key by key.
//!
//! Statistical compare is for two runs of one experiment that differ in their seeds or in the
//! code: the keys in [`SEED_KEYS`] may differ (and the code version, which is not part of the
//! configuration); any other difference makes them different experiments, which `compare`
//! refuses unless `--allow-different-config`. Keys are dotted paths (`imu.rate_hz`); a table in
//! an array is `axis[0].values`; an array of values is compared whole.

use serde::Serialize;
use serde_json::Value;

/// The keys in which two runs of the same experiment may differ.
pub const SEED_KEYS: [&str; 2] = ["noise.seeds", "noise.master_seed"];

/// One key whose value differs between the two configurations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConfigDifference {
    /// Its dotted path, e.g. `noise.sigma_rad_s`.
    pub key: String,
    /// The baseline's value (JSON), `null` when the key is absent.
    pub baseline: Value,
    /// The candidate's value (JSON), `null` when the key is absent.
    pub candidate: Value,
}

impl ConfigDifference {
    /// `key: baseline B, candidate C`, the values in compact JSON (absent: `(absent)`).
    pub fn line(&self) -> String {
        let show = |v: &Value| match v {
            Value::Null => "(absent)".to_string(),
            v => v.to_string(),
        };
        format!(
            "{}: baseline {}, candidate {}",
            self.key,
            show(&self.baseline),
            show(&self.candidate)
        )
    }
}

/// Every difference between the configurations `b` and `c`, but those of [`SEED_KEYS`], in
/// key order.
pub fn differences(b: &Value, c: &Value) -> Vec<ConfigDifference> {
    let mut out = Vec::new();
    walk("", b, c, &mut out);
    out.retain(|d| !SEED_KEYS.contains(&d.key.as_str()));
    out.sort_by(|x, y| x.key.cmp(&y.key));
    out
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn walk(prefix: &str, b: &Value, c: &Value, out: &mut Vec<ConfigDifference>) {
    match (b, c) {
        (Value::Object(bo), Value::Object(co)) => {
            let keys: std::collections::BTreeSet<&String> = bo.keys().chain(co.keys()).collect();
            for k in keys {
                let (bv, cv) = (
                    bo.get(k).unwrap_or(&Value::Null),
                    co.get(k).unwrap_or(&Value::Null),
                );
                walk(&join(prefix, k), bv, cv, out);
            }
        }
        // Arrays of tables of the same length (the `[[axis]]` blocks): key by key.
        (Value::Array(ba), Value::Array(ca))
            if ba.len() == ca.len() && ba.iter().chain(ca).all(Value::is_object) =>
        {
            for (i, (bv, cv)) in ba.iter().zip(ca).enumerate() {
                walk(&format!("{prefix}[{i}]"), bv, cv, out);
            }
        }
        _ if b == c => {}
        _ => out.push(ConfigDifference {
            key: prefix.to_string(),
            baseline: b.clone(),
            candidate: c.clone(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn every_key_but_the_seeds_is_a_difference() {
        let b = json!({
            "name": "smoke",
            "imu": {"rate_hz": 50.0},
            "noise": {"sigma_rad_s": [1e-8, 1e-7], "seeds": 4, "master_seed": 7},
            "axis": [{"key": "run.autonomous_s", "values": [60.0, 120.0]}],
        });
        let c = json!({
            "name": "smoke",
            "imu": {"rate_hz": 100.0, "extra": true},
            "noise": {"sigma_rad_s": [1e-7], "seeds": 100, "master_seed": 8},
            "axis": [{"key": "run.autonomous_s", "values": [60.0]}],
        });
        let d = differences(&b, &c);
        let keys: Vec<&str> = d.iter().map(|d| d.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "axis[0].values",
                "imu.extra",
                "imu.rate_hz",
                "noise.sigma_rad_s"
            ]
        );
        assert_eq!(d[1].line(), "imu.extra: baseline (absent), candidate true");
        assert_eq!(d[2].line(), "imu.rate_hz: baseline 50.0, candidate 100.0");
        // Seeds alone: the same experiment.
        let mut reseeded = b.clone();
        reseeded["noise"]["master_seed"] = json!(1);
        reseeded["noise"]["seeds"] = json!(192);
        assert!(differences(&b, &reseeded).is_empty());
        assert!(differences(&b, &b).is_empty());
    }
}

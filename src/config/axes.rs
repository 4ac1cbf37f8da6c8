//! Sweep axes beyond sigma (`[[axis]]`): each sets one or more keys of the sweep file to each of
//! its steps in turn; the grid is the product of the sigma grid and the axes.
//!
//! An axis names keys by their dotted path in the file (`site.latitude_deg`,
//! `truth.scale_factor.0`, `run.alignment`, `table.orientations`, `noise.quantization_arcsec`,
//! array elements by index). A step is one value for every key of the axis, or a tuple of one
//! value per key; a value has the key's own type (a number, a whole number for an integer key, a
//! boolean, a string). The file's own value of a swept key is replaced, so the file must give it
//! (an optional key the axis sets must be written). A grid point is the file with its axes'
//! values set: it is parsed and validated as a file of its own (`raw_at`), and an error names
//! the axes' values and keys of the point (`at_point`).
//!
//! The table column `axis_<name>` holds, per grid point, the step's value of the axis's first
//! key ([`Axis::value`]), in the type of that value (Float64, Boolean or String).

use super::error::{ConfigError, err};
use super::raw::{AxisValue, RawAxis, RawConfig, RawStep};

/// A validated sweep axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Names the table column `axis_<name>`.
    pub name: String,
    /// The dotted keys it sets.
    pub keys: Vec<String>,
    /// Its steps, in order: one value per key.
    pub steps: Vec<Vec<AxisValue>>,
}

impl Axis {
    /// The table column of this axis.
    pub fn column(&self) -> String {
        format!("axis_{}", self.name)
    }

    /// The value of step `step` in the tables: that of the first key.
    pub fn value(&self, step: usize) -> &AxisValue {
        &self.steps[step][0]
    }

    /// The values of the tables, one per step.
    pub fn values(&self) -> impl Iterator<Item = &AxisValue> + '_ {
        (0..self.steps.len()).map(|s| self.value(s))
    }
}

/// Keys no axis may set, and why: the sigma grid is the sigma axis, and seeds, names and the
/// methods are not parameters of an experiment.
const NOT_SWEEPABLE: [(&str, &str); 10] = [
    ("name", "the sweep's name names its folder"),
    ("noise.sigma_rad_s", "the white noise is the sigma grid"),
    ("noise.arw_rad_sqrt_s", "the white noise is the sigma grid"),
    ("noise.arw_deg_sqrt_h", "the white noise is the sigma grid"),
    (
        "noise.seeds",
        "seeds are not a parameter: every grid point runs them all",
    ),
    (
        "noise.master_seed",
        "the master seed is not a parameter of the experiment",
    ),
    (
        "noise.common_random_numbers",
        "common random numbers are a property of the whole sweep",
    ),
    (
        "identification.methods",
        "every grid point runs every configured method",
    ),
    (
        "table.sets",
        "sweep table.orientations over the names of the sets",
    ),
    ("axis", "an axis cannot set another axis"),
];

/// The key of axis `i`'s field `field` in messages.
fn axis_key(i: usize, field: &str) -> String {
    format!("axis[{i}].{field}")
}

/// Checks the axes of `raw`: names, keys (present in the file, sweepable, none twice) and the
/// shape and types of the steps. The values themselves are checked per grid point.
pub(crate) fn validate_axes(raw: &RawConfig) -> Result<Vec<Axis>, ConfigError> {
    if raw.axis.is_empty() {
        return Ok(Vec::new());
    }
    let file = file_value(raw);
    let mut out: Vec<Axis> = Vec::with_capacity(raw.axis.len());
    for (i, a) in raw.axis.iter().enumerate() {
        check_name(i, a, &out)?;
        if a.keys.is_empty() {
            return Err(err(
                &axis_key(i, "keys"),
                "[]",
                format!("axis `{}`: name at least one key", a.name),
            ));
        }
        for (j, k) in a.keys.iter().enumerate() {
            check_key(i, a, k, &file)?;
            let twice =
                a.keys[..j].iter().any(|o| o == k) || out.iter().any(|b| b.keys.contains(k));
            if twice {
                return Err(err(
                    &axis_key(i, "keys"),
                    k,
                    format!(
                        "axis `{}`: the key `{k}` is set twice (by this or another axis); a key belongs to one axis",
                        a.name
                    ),
                ));
            }
        }
        let steps = steps(i, a, &file)?;
        out.push(Axis {
            name: a.name.clone(),
            keys: a.keys.clone(),
            steps,
        });
    }
    Ok(out)
}

fn check_name(i: usize, a: &RawAxis, earlier: &[Axis]) -> Result<(), ConfigError> {
    let valid = !a.name.is_empty()
        && a.name.len() <= 40
        && a.name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if !valid {
        return Err(err(
            &axis_key(i, "name"),
            format!("{:?}", a.name),
            "must be 1 to 40 characters of a-z, 0-9, '_' (it names the column axis_<name>)",
        ));
    }
    if earlier.iter().any(|b| b.name == a.name) {
        return Err(err(
            &axis_key(i, "name"),
            &a.name,
            "two axes have this name",
        ));
    }
    Ok(())
}

/// The file as a TOML value (defaults filled in, the axes removed).
fn file_value(raw: &RawConfig) -> toml::Value {
    let mut bare = raw.clone();
    bare.axis.clear();
    toml::Value::try_from(&bare).expect("the configuration serialises")
}

/// A key an axis may set: present in the file and sweepable.
fn check_key(i: usize, a: &RawAxis, k: &str, file: &toml::Value) -> Result<(), ConfigError> {
    let fail = |reason: String| {
        Err(err(
            &axis_key(i, "keys"),
            k,
            format!("axis `{}`: {reason}", a.name),
        ))
    };
    if let Some((_, why)) = NOT_SWEEPABLE
        .iter()
        .find(|(n, _)| k == *n || k.starts_with(&format!("{n}.")))
    {
        return fail(format!("`{k}` cannot be swept: {why}"));
    }
    let Some(node) = lookup(file, k) else {
        let hint = leaves(file, "")
            .into_iter()
            .map(|leaf| (strsim::levenshtein(k, &leaf), leaf))
            .min()
            .filter(|(d, _)| *d <= 2.max(k.len() / 4))
            .map(|(_, leaf)| format!("; did you mean `{leaf}`?"))
            .unwrap_or_default();
        return fail(format!(
            "the file has no key `{k}` (a key is a dotted path of the file, array elements by index such as truth.scale_factor.0; an optional key the axis sets must be written in the file){hint}"
        ));
    };
    let whole_set = k == "table.orientations";
    if !whole_set && matches!(node, toml::Value::Array(_) | toml::Value::Table(_)) {
        return fail(format!(
            "`{k}` is not a single value: name an element, e.g. {}",
            leaves(node, k).first().map_or(k, String::as_str)
        ));
    }
    Ok(())
}

/// The steps of axis `i`, each one value per key, of the keys' types.
fn steps(i: usize, a: &RawAxis, file: &toml::Value) -> Result<Vec<Vec<AxisValue>>, ConfigError> {
    if a.values.is_empty() {
        return Err(err(
            &axis_key(i, "values"),
            "[]",
            format!("axis `{}`: the list must not be empty", a.name),
        ));
    }
    let mut out: Vec<Vec<AxisValue>> = Vec::with_capacity(a.values.len());
    for (j, step) in a.values.iter().enumerate() {
        let key = format!("axis[{i}].values[{j}]");
        let values = match step {
            RawStep::One(v) => vec![v.clone(); a.keys.len()],
            RawStep::Tuple(t) if t.len() == a.keys.len() => t.clone(),
            RawStep::Tuple(t) => {
                return Err(err(
                    &key,
                    format!("a tuple of {}", t.len()),
                    format!(
                        "axis `{}` sets {} keys ({}): each step is one value or a tuple of {} values",
                        a.name,
                        a.keys.len(),
                        a.keys.join(", "),
                        a.keys.len()
                    ),
                ));
            }
        };
        for (k, v) in a.keys.iter().zip(&values) {
            let node = lookup(file, k).expect("checked by check_key");
            typed(k, v, node).map_err(|reason| {
                err(&key, v, format!("axis `{}`, key `{k}`: {reason}", a.name))
            })?;
        }
        if out.iter().any(|s| s[0] == values[0]) {
            return Err(err(
                &key,
                &values[0],
                format!(
                    "axis `{}`: two steps give `{}` this value; the column axis_{} must tell the grid points apart",
                    a.name, a.keys[0], a.name
                ),
            ));
        }
        out.push(values);
    }
    Ok(out)
}

/// `v` as the TOML value of the key `k` whose value in the file is `node`, or why it cannot be.
fn typed(k: &str, v: &AxisValue, node: &toml::Value) -> Result<toml::Value, String> {
    use toml::Value as T;
    match (v, node) {
        (AxisValue::Number(x), _) if !x.is_finite() => Err("must be a finite number".into()),
        (AxisValue::Number(x), T::Float(_)) => Ok(T::Float(*x)),
        (AxisValue::Number(x), T::Integer(_)) => {
            if x.fract() == 0.0 && x.abs() < 9.0e15 {
                Ok(T::Integer(*x as i64))
            } else {
                Err("the key takes a whole number".into())
            }
        }
        (AxisValue::Bool(b), T::Boolean(_)) => Ok(T::Boolean(*b)),
        (AxisValue::Text(s), T::String(_)) => Ok(T::String(s.clone())),
        (AxisValue::Text(s), T::Array(_)) if k == "table.orientations" => Ok(T::String(s.clone())),
        (_, node) => Err(format!(
            "the key takes {}, the axis gives {}",
            type_name_of(node),
            match v {
                AxisValue::Bool(_) => "a boolean",
                AxisValue::Number(_) => "a number",
                AxisValue::Text(_) => "a string",
            }
        )),
    }
}

fn type_name_of(node: &toml::Value) -> &'static str {
    match node {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "a whole number",
        toml::Value::Boolean(_) => "a boolean (true or false)",
        toml::Value::String(_) => "a string",
        _ => "a list or a table",
    }
}

/// The node at the dotted path `key` (array elements by index).
fn lookup<'v>(value: &'v toml::Value, key: &str) -> Option<&'v toml::Value> {
    key.split('.').try_fold(value, |node, part| match node {
        toml::Value::Table(t) => t.get(part),
        toml::Value::Array(xs) => part.parse::<usize>().ok().and_then(|i| xs.get(i)),
        _ => None,
    })
}

fn lookup_mut<'v>(value: &'v mut toml::Value, key: &str) -> Option<&'v mut toml::Value> {
    key.split('.').try_fold(value, |node, part| match node {
        toml::Value::Table(t) => t.get_mut(part),
        toml::Value::Array(xs) => part.parse::<usize>().ok().and_then(|i| xs.get_mut(i)),
        _ => None,
    })
}

/// The dotted paths of every single value under `value` (prefixed by `prefix`).
fn leaves(value: &toml::Value, prefix: &str) -> Vec<String> {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match value {
        toml::Value::Table(t) => t.iter().flat_map(|(k, v)| leaves(v, &join(k))).collect(),
        toml::Value::Array(xs) => xs
            .iter()
            .enumerate()
            .flat_map(|(i, v)| leaves(v, &join(&i.to_string())))
            .collect(),
        _ => vec![prefix.to_string()],
    }
}

/// Every combination of the axes' steps (indices), the first axis slowest (one empty one
/// without axes).
pub(crate) fn axis_combinations(axes: &[Axis]) -> Vec<Vec<usize>> {
    let mut combos = vec![Vec::new()];
    for a in axes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (0..a.steps.len()).map(move |s| {
                    let mut c = c.clone();
                    c.push(s);
                    c
                })
            })
            .collect();
    }
    combos
}

/// The file of one grid point: `raw` with every axis's key set to its value at step
/// `combo[axis]`, parsed back (the axes kept, so that nothing else differs).
pub(crate) fn raw_at(
    raw: &RawConfig,
    axes: &[Axis],
    combo: &[usize],
) -> Result<RawConfig, ConfigError> {
    if axes.is_empty() {
        return Ok(raw.clone());
    }
    let mut file = file_value(raw);
    for (a, &s) in axes.iter().zip(combo) {
        for (k, v) in a.keys.iter().zip(&a.steps[s]) {
            let node = lookup_mut(&mut file, k).expect("checked by validate_axes");
            *node = typed(k, v, node).expect("checked by validate_axes");
        }
    }
    let mut point: RawConfig = file.try_into().map_err(|e: toml::de::Error| {
        err(
            "axis",
            describe(axes, combo),
            format!("the grid point does not parse: {}", e.message()),
        )
    })?;
    point.axis = raw.axis.clone();
    Ok(point)
}

/// The axes' values of a grid point: "axis `lat` = 45 (site.latitude_deg), ...".
pub(crate) fn describe(axes: &[Axis], combo: &[usize]) -> String {
    axes.iter()
        .zip(combo)
        .map(|(a, &s)| {
            let values = &a.steps[s];
            if a.keys.len() == 1 || values.iter().all(|v| *v == values[0]) {
                format!("axis `{}` = {} ({})", a.name, values[0], a.keys.join(", "))
            } else {
                let set = a
                    .keys
                    .iter()
                    .zip(values)
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!("axis `{}` step {s} ({set})", a.name)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// An error of the file of a grid point, told with the point and its axes' values.
pub(crate) fn at_point(
    e: ConfigError,
    point: usize,
    axes: &[Axis],
    combo: &[usize],
) -> ConfigError {
    if axes.is_empty() {
        return e;
    }
    match e {
        ConfigError::Invalid { key, value, reason } => ConfigError::Invalid {
            key,
            value,
            reason: format!(
                "{reason} (at grid point {point}: {})",
                describe(axes, combo)
            ),
        },
        other => other,
    }
}

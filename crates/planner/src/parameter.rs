//! A right-hand side that a trade-off study varies or [`crate::Task::set`] moves: a cost budget or a spec's
//! probability bound, named as in the experiment file.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A right-hand side, by name: `bound.<cost>` (the `max` of the bound on that cost) or
/// `spec.<name>.min_probability` (the probability bound of that spec).
///
/// Names may contain dots: [`Parameter::resolve`] matches the name as written first, and only then without
/// a trailing `.max` or `.min_probability`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "snake_case", tag = "kind", content = "name")]
pub enum Parameter {
    /// `bound.<cost>`: the `max` of the bound on that cost.
    Bound(String),
    /// `spec.<name>.min_probability`: the probability bound of that spec.
    Spec(String),
}

/// A resolved [`Parameter`]: the index of the bound or the spec, in the experiment's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// The `i`-th `[[bound]]`.
    Bound(usize),
    /// The `j`-th spec.
    Spec(usize),
}

impl Slot {
    /// Larger values are feasible for more problems (a budget), or for fewer (a probability).
    pub fn feasible_above(self) -> bool {
        matches!(self, Slot::Bound(_))
    }
}

/// The names a [`Parameter`] resolves against: the bounded costs and the specs, each in the experiment's
/// order.
#[derive(Debug, Clone, Copy)]
pub struct Names<'a> {
    /// The cost of each `[[bound]]`.
    pub bounds: &'a [&'a str],
    /// The name of each spec.
    pub specs: &'a [&'a str],
}

impl Parameter {
    /// Reads `bound.<cost>` (or `bound.<cost>.max`) and `spec.<name>.min_probability` (or `spec.<name>`).
    /// The name is kept as written; [`Parameter::resolve`] decides which suffix is part of it.
    ///
    /// # Errors
    /// A one-line message saying what was expected.
    pub fn parse(s: &str) -> Result<Parameter, String> {
        let bad = || format!("'{s}': expected bound.<cost> or spec.<name>.min_probability");
        let (make, rest): (fn(String) -> Parameter, &str) = if let Some(rest) = s.strip_prefix("bound.") {
            (Parameter::Bound, rest)
        } else if let Some(rest) = s.strip_prefix("spec.") {
            (Parameter::Spec, rest)
        } else {
            return Err(bad());
        };
        let suffix = match make(String::new()) {
            Parameter::Bound(_) => ".max",
            Parameter::Spec(_) => ".min_probability",
        };
        if rest.is_empty() || rest == &suffix[1..] || rest.strip_suffix(suffix).is_some_and(str::is_empty) {
            return Err(bad());
        }
        Ok(make(rest.to_string()))
    }

    /// Its key: `bound.<cost>` or `spec.<name>.min_probability` (a name as written that already ends in
    /// `.min_probability` gets no second one). [`Parameter::parse`] of the key resolves to the same slot.
    pub fn key(&self) -> String {
        match self {
            Parameter::Bound(c) => format!("bound.{c}"),
            Parameter::Spec(n) if n.ends_with(".min_probability") => format!("spec.{n}"),
            Parameter::Spec(n) => format!("spec.{n}.min_probability"),
        }
    }

    /// The name as written (after `bound.` or `spec.`).
    pub fn name(&self) -> &str {
        match self {
            Parameter::Bound(n) | Parameter::Spec(n) => n,
        }
    }

    /// Which bound or spec of `names` it is: the name as written, else without the key's suffix (`.max`,
    /// `.min_probability`).
    ///
    /// # Errors
    /// A one-line message naming what there is instead, e.g. `no bound on cost 'foo' (bounded: length)`.
    pub fn resolve(&self, names: Names<'_>) -> Result<Slot, String> {
        let find = |list: &[&str], name: &str, suffix: &str| {
            list.iter().position(|n| *n == name).or_else(|| {
                let stem = name.strip_suffix(suffix)?;
                list.iter().position(|n| *n == stem)
            })
        };
        let listed = |list: &[&str]| if list.is_empty() { "none".to_string() } else { list.join(", ") };
        match self {
            Parameter::Bound(c) => find(names.bounds, c, ".max")
                .map(Slot::Bound)
                .ok_or_else(|| format!("no bound on cost '{c}' (bounded: {})", listed(names.bounds))),
            Parameter::Spec(n) => find(names.specs, n, ".min_probability")
                .map(Slot::Spec)
                .ok_or_else(|| format!("no spec named '{n}' (specs: {})", listed(names.specs))),
        }
    }

    /// The parameter of `slot` in `names`, with the name exactly as there (the canonical form).
    pub fn of(slot: Slot, names: Names<'_>) -> Parameter {
        match slot {
            Slot::Bound(i) => Parameter::Bound(names.bounds[i].to_string()),
            Slot::Spec(j) => Parameter::Spec(names.specs[j].to_string()),
        }
    }

    /// The values it may take: any finite number for a budget, `[0, 1]` for a probability.
    pub fn domain(&self) -> (f64, f64) {
        match self {
            Parameter::Bound(_) => (f64::MIN, f64::MAX),
            Parameter::Spec(_) => (0.0, 1.0),
        }
    }

    /// Whether it is a probability bound.
    pub fn is_probability(&self) -> bool {
        matches!(self, Parameter::Spec(_))
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.key())
    }
}

impl std::str::FromStr for Parameter {
    type Err = String;

    fn from_str(s: &str) -> Result<Parameter, String> {
        Parameter::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_parse() {
        assert_eq!(Parameter::parse("bound.length"), Ok(Parameter::Bound("length".into())));
        assert_eq!(Parameter::parse("bound.length.max"), Ok(Parameter::Bound("length.max".into())));
        assert_eq!(Parameter::parse("spec.task.min_probability"), Ok(Parameter::Spec("task.min_probability".into())));
        assert_eq!(Parameter::parse("spec.task"), Ok(Parameter::Spec("task".into())));
        assert!(Parameter::parse("length").unwrap_err().contains("expected bound.<cost>"));
        assert!(Parameter::parse("bound.").is_err());
        assert!(Parameter::parse("bound..max").is_err());
        assert!(Parameter::parse("spec.min_probability").is_err());
        assert_eq!(Parameter::Spec("t".into()).key(), "spec.t.min_probability");
    }

    /// A name as written wins over the same name without the suffix; dots inside names work.
    #[test]
    fn names_with_dots_resolve() {
        let bounds = ["length", "e.max", "e"];
        let specs = ["task", "a.b"];
        let names = Names { bounds: &bounds, specs: &specs };
        let r = |s: &str| Parameter::parse(s).unwrap().resolve(names);
        assert_eq!(r("bound.length"), Ok(Slot::Bound(0)));
        assert_eq!(r("bound.length.max"), Ok(Slot::Bound(0)));
        assert_eq!(r("bound.e.max"), Ok(Slot::Bound(1)));
        assert_eq!(r("bound.e.max.max"), Ok(Slot::Bound(1)));
        assert_eq!(r("bound.e"), Ok(Slot::Bound(2)));
        assert_eq!(r("spec.a.b"), Ok(Slot::Spec(1)));
        assert_eq!(r("spec.a.b.min_probability"), Ok(Slot::Spec(1)));
        assert_eq!(r("bound.foo").unwrap_err(), "no bound on cost 'foo' (bounded: length, e.max, e)");
        assert_eq!(r("spec.nope").unwrap_err(), "no spec named 'nope' (specs: task, a.b)");
        assert_eq!(Parameter::of(Slot::Bound(1), names).key(), "bound.e.max");
    }
}

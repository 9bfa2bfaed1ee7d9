//! A JSON Schema validator for the part of draft 2020-12 that schemars writes for the planner's files
//! (report.json, tradeoff.json): `$defs`/`$ref`, `type` (one or several), `properties`, `required`,
//! `additionalProperties`, `items`, `minItems`, `maxItems`, `enum`, `const`, `oneOf`, `anyOf`, `minimum`, and
//! the `format`s `uint32`, `uint64` and `double`. A keyword outside that part is reported as an error, so that a
//! schema that needs more than this validator knows fails the tests instead of passing unchecked.
//!
//! ```
//! let schema = serde_json::json!({"type": "object", "properties": {"n": {"type": "integer", "minimum": 0}},
//!     "required": ["n"], "additionalProperties": false});
//! assert!(testkit::schema::validate(&schema, &serde_json::json!({"n": 3})).is_empty());
//! let errors = testkit::schema::validate(&schema, &serde_json::json!({"n": -1, "m": 1}));
//! assert_eq!(errors.len(), 2, "{errors:?}");
//! ```

use serde_json::Value;

/// Every way `instance` breaks `schema`, as `path: what` lines (empty when it is valid).
pub fn validate(schema: &Value, instance: &Value) -> Vec<String> {
    let mut errors = Vec::new();
    check(schema, schema, instance, "", &mut errors);
    errors
}

/// The keywords this validator understands (annotations included).
const KNOWN: &[&str] = &[
    "$schema",
    "$defs",
    "$ref",
    "title",
    "description",
    "type",
    "properties",
    "required",
    "additionalProperties",
    "items",
    "minItems",
    "maxItems",
    "enum",
    "const",
    "oneOf",
    "anyOf",
    "minimum",
    "format",
    "default",
];

fn check(root: &Value, schema: &Value, x: &Value, path: &str, errors: &mut Vec<String>) {
    let at = if path.is_empty() { "/" } else { path };
    let s = match schema {
        Value::Bool(true) => return,
        Value::Bool(false) => return errors.push(format!("{at}: no value is allowed here")),
        Value::Object(s) => s,
        _ => return errors.push(format!("{at}: the schema is not an object")),
    };
    for k in s.keys() {
        if !KNOWN.contains(&k.as_str()) {
            errors.push(format!("{at}: schema keyword `{k}` is not supported by this validator"));
        }
    }
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        match r.strip_prefix("#/$defs/").and_then(|name| root.get("$defs")?.get(name)) {
            Some(target) => check(root, target, x, path, errors),
            None => errors.push(format!("{at}: unresolved $ref {r}")),
        }
    }
    if let Some(t) = s.get("type") {
        let types: Vec<&str> = match t {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
            _ => vec![],
        };
        if !types.iter().any(|t| has_type(x, t)) {
            errors.push(format!("{at}: {} is not of type {}", short(x), types.join(" or ")));
            return;
        }
    }
    if let Some(c) = s.get("const")
        && c != x
    {
        errors.push(format!("{at}: {} is not {c}", short(x)));
    }
    if let Some(Value::Array(values)) = s.get("enum")
        && !values.contains(x)
    {
        errors.push(format!("{at}: {} is not one of {}", short(x), Value::Array(values.clone())));
    }
    if let (Some(m), Some(v)) = (s.get("minimum").and_then(Value::as_f64), x.as_f64())
        && v < m
    {
        errors.push(format!("{at}: {v} is less than the minimum {m}"));
    }
    if let Some(f) = s.get("format").and_then(Value::as_str) {
        let ok = match f {
            "uint64" => x.as_u64().is_some(),
            "uint32" => x.as_u64().is_some_and(|v| v <= u64::from(u32::MAX)),
            "double" | "float" => x.is_number(),
            _ => {
                errors.push(format!("{at}: format `{f}` is not supported by this validator"));
                true
            }
        };
        if !ok && x.is_number() {
            errors.push(format!("{at}: {x} is not a {f}"));
        }
    }
    for (key, combine) in [("oneOf", true), ("anyOf", false)] {
        if let Some(Value::Array(options)) = s.get(key) {
            let matching = options.iter().filter(|o| validate_in(root, o, x, path).is_empty()).count();
            if (combine && matching != 1) || (!combine && matching == 0) {
                errors.push(format!("{at}: {} matches {matching} of the {} options of {key}", short(x), options.len()));
            }
        }
    }
    if let Value::Object(obj) = x {
        let props = s.get("properties").and_then(Value::as_object);
        if let Some(Value::Array(required)) = s.get("required") {
            for r in required.iter().filter_map(Value::as_str) {
                if !obj.contains_key(r) {
                    errors.push(format!("{at}: the key `{r}` is missing"));
                }
            }
        }
        for (k, v) in obj {
            let child = format!("{path}/{k}");
            match (props.and_then(|p| p.get(k)), s.get("additionalProperties")) {
                (Some(p), _) => check(root, p, v, &child, errors),
                (None, Some(extra)) => check(root, extra, v, &child, errors),
                (None, None) => {}
            }
        }
    }
    if let Value::Array(items) = x {
        if let Some(min) = s.get("minItems").and_then(Value::as_u64)
            && (items.len() as u64) < min
        {
            errors.push(format!("{at}: {} items, fewer than {min}", items.len()));
        }
        if let Some(max) = s.get("maxItems").and_then(Value::as_u64)
            && (items.len() as u64) > max
        {
            errors.push(format!("{at}: {} items, more than {max}", items.len()));
        }
        if let Some(item) = s.get("items") {
            for (i, v) in items.iter().enumerate() {
                check(root, item, v, &format!("{path}/{i}"), errors);
            }
        }
    }
}

fn validate_in(root: &Value, schema: &Value, x: &Value, path: &str) -> Vec<String> {
    let mut errors = Vec::new();
    check(root, schema, x, path, &mut errors);
    errors
}

fn has_type(x: &Value, t: &str) -> bool {
    match t {
        "null" => x.is_null(),
        "boolean" => x.is_boolean(),
        "object" => x.is_object(),
        "array" => x.is_array(),
        "string" => x.is_string(),
        "number" => x.is_number(),
        "integer" => x.is_i64() || x.is_u64() || x.as_f64().is_some_and(|v| v.fract() == 0.0),
        _ => false,
    }
}

fn short(x: &Value) -> String {
    let s = x.to_string();
    if s.len() > 60 { format!("{}...", &s[..s.char_indices().nth(57).map_or(s.len(), |(i, _)| i)]) } else { s }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::validate;

    /// Each keyword on a valid and an invalid instance (by hand).
    #[test]
    fn each_keyword_accepts_and_refuses() {
        let schema = json!({
            "$defs": {"Kind": {"type": "string", "enum": ["a", "b"]}, "Pair": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}},
            "type": "object",
            "properties": {
                "kind": {"$ref": "#/$defs/Kind"},
                "n": {"type": "integer", "format": "uint32", "minimum": 0},
                "x": {"type": ["number", "null"], "format": "double"},
                "ci": {"$ref": "#/$defs/Pair"},
                "map": {"type": "object", "additionalProperties": {"type": "boolean"}},
                "v": {"const": 1},
                "either": {"oneOf": [{"type": "string"}, {"type": "integer"}]},
                "any": {"anyOf": [{"type": "null"}, {"$ref": "#/$defs/Kind"}]}
            },
            "required": ["kind", "n"],
            "additionalProperties": false
        });
        let good = json!({"kind": "a", "n": 3, "x": null, "ci": [1.0, 2.5], "map": {"p": true}, "v": 1, "either": "s", "any": "b"});
        assert!(validate(&schema, &good).is_empty(), "{:?}", validate(&schema, &good));
        for (bad, what) in [
            (json!({"n": 3}), "`kind` is missing"),
            (json!({"kind": "c", "n": 3}), "is not one of"),
            (json!({"kind": "a", "n": -1}), "less than the minimum"),
            (json!({"kind": "a", "n": 5000000000u64}), "is not a uint32"),
            (json!({"kind": "a", "n": 1.5}), "is not of type integer"),
            (json!({"kind": "a", "n": 1, "x": "s"}), "is not of type number or null"),
            (json!({"kind": "a", "n": 1, "ci": [1.0]}), "fewer than 2"),
            (json!({"kind": "a", "n": 1, "ci": [1.0, 2.0, 3.0]}), "more than 2"),
            (json!({"kind": "a", "n": 1, "map": {"p": 1}}), "/map/p"),
            (json!({"kind": "a", "n": 1, "v": 2}), "is not 1"),
            (json!({"kind": "a", "n": 1, "either": 1.5}), "matches 0 of the 2 options of oneOf"),
            (json!({"kind": "a", "n": 1, "any": "z"}), "matches 0 of the 2 options of anyOf"),
            (json!({"kind": "a", "n": 1, "extra": 0}), "no value is allowed here"),
        ] {
            let errors = validate(&schema, &bad);
            assert!(errors.iter().any(|e| e.contains(what)), "{bad}: {errors:?}");
        }
    }

    /// A keyword the validator does not know is an error, not a pass.
    #[test]
    fn unknown_keywords_fail() {
        let errors = validate(&json!({"type": "string", "pattern": "^a"}), &json!("b"));
        assert_eq!(errors, vec!["/: schema keyword `pattern` is not supported by this validator"]);
    }
}

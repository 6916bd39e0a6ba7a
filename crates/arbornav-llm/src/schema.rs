//! Validation of answers against the JSON Schema subset our prompts use, and JSON extraction from text.
//!
//! Supported keywords: `type` (one or a list), `enum`, `const`, `properties`, `required`,
//! `additionalProperties` (bool or schema), `items`, `minItems`, `maxItems`, `minLength`, `maxLength`,
//! `minimum`, `maximum`, `exclusiveMinimum`, `exclusiveMaximum`, `anyOf`, `oneOf`, `allOf`, `not`, and local
//! `$ref` (`#/$defs/...`, `#/definitions/...`, any JSON pointer into the root). Annotation keywords
//! (`title`, `description`, `default`, ...) are ignored, and so are keywords outside this subset: a schema
//! that relies on them is validated less strictly, never rejected. This module never panics on any input;
//! recursion is bounded.

use serde_json::Value;

/// Deepest schema/instance nesting followed (serde_json's own parser stops at 128).
const MAX_DEPTH: usize = 128;
/// Most `$ref` hops followed along one path (stops reference cycles).
const MAX_REFS: usize = 64;
/// Most starting positions tried by [`extract_json`].
const MAX_EXTRACT_TRIES: usize = 256;

/// Checks `instance` against `schema`. The error names the JSON path of the first violation,
/// e.g. `$.primitives[2].skill: "jump" is not one of ["walk_to","push_to","climb_onto"]`.
pub fn validate(schema: &Value, instance: &Value) -> Result<(), String> {
    let mut v = Validator { root: schema };
    v.check(schema, instance, "$", 0, 0)
}

struct Validator<'a> {
    root: &'a Value,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_i64() || n.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

fn has_type(v: &Value, ty: &str) -> bool {
    match ty {
        "integer" => match v {
            Value::Number(n) => {
                n.is_i64() || n.is_u64() || n.as_f64().is_some_and(|f| f.fract() == 0.0)
            }
            _ => false,
        },
        "number" => v.is_number(),
        other => type_name(v) == other,
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}

impl<'a> Validator<'a> {
    fn resolve(&self, reference: &str) -> Option<&'a Value> {
        let pointer = reference.strip_prefix('#')?;
        if pointer.is_empty() {
            Some(self.root)
        } else {
            self.root.pointer(pointer)
        }
    }

    fn check(
        &mut self,
        schema: &'a Value,
        inst: &Value,
        path: &str,
        depth: usize,
        refs: usize,
    ) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("{path}: nesting deeper than {MAX_DEPTH}"));
        }
        let obj = match schema {
            Value::Bool(true) => return Ok(()),
            Value::Bool(false) => return Err(format!("{path}: no value is allowed here")),
            Value::Object(o) => o,
            _ => return Ok(()),
        };
        if let Some(Value::String(r)) = obj.get("$ref") {
            if refs >= MAX_REFS {
                return Err(format!("{path}: more than {MAX_REFS} nested $ref"));
            }
            let target = self
                .resolve(r)
                .ok_or_else(|| format!("{path}: unresolvable $ref {r:?} in the schema"))?;
            self.check(target, inst, path, depth + 1, refs + 1)?;
        }
        match obj.get("type") {
            Some(Value::String(t)) if !has_type(inst, t) => {
                return Err(format!(
                    "{path}: expected {t}, got {} {}",
                    type_name(inst),
                    short(inst)
                ));
            }
            Some(Value::Array(ts))
                if !ts
                    .iter()
                    .any(|t| t.as_str().is_some_and(|t| has_type(inst, t))) =>
            {
                return Err(format!(
                    "{path}: expected one of {}, got {}",
                    short(&Value::Array(ts.clone())),
                    type_name(inst)
                ));
            }
            _ => {}
        }
        if let Some(Value::Array(options)) = obj.get("enum")
            && !options.iter().any(|o| o == inst)
        {
            return Err(format!(
                "{path}: {} is not one of {}",
                short(inst),
                short(&Value::Array(options.clone()))
            ));
        }
        if let Some(c) = obj.get("const")
            && c != inst
        {
            return Err(format!(
                "{path}: expected {}, got {}",
                short(c),
                short(inst)
            ));
        }
        self.check_number(obj, inst, path)?;
        self.check_string(obj, inst, path)?;
        if let Value::Array(items) = inst {
            if let Some(n) = obj.get("minItems").and_then(Value::as_u64)
                && (items.len() as u64) < n
            {
                return Err(format!(
                    "{path}: {} item(s), at least {n} required",
                    items.len()
                ));
            }
            if let Some(n) = obj.get("maxItems").and_then(Value::as_u64)
                && (items.len() as u64) > n
            {
                return Err(format!(
                    "{path}: {} item(s), at most {n} allowed",
                    items.len()
                ));
            }
            if let Some(item_schema) = obj.get("items") {
                for (i, item) in items.iter().enumerate() {
                    self.check(item_schema, item, &format!("{path}[{i}]"), depth + 1, refs)?;
                }
            }
        }
        if let Value::Object(map) = inst {
            if let Some(Value::Array(required)) = obj.get("required") {
                for name in required.iter().filter_map(Value::as_str) {
                    if !map.contains_key(name) {
                        return Err(format!("{path}: missing required property {name:?}"));
                    }
                }
            }
            let props = obj.get("properties").and_then(Value::as_object);
            for (key, value) in map {
                let child = format!("{path}.{key}");
                match props.and_then(|p| p.get(key)) {
                    Some(prop_schema) => self.check(prop_schema, value, &child, depth + 1, refs)?,
                    None => match obj.get("additionalProperties") {
                        Some(Value::Bool(false)) => {
                            return Err(format!("{path}: unexpected property {key:?}"));
                        }
                        Some(extra @ Value::Object(_)) => {
                            self.check(extra, value, &child, depth + 1, refs)?
                        }
                        _ => {}
                    },
                }
            }
        }
        if let Some(Value::Array(all)) = obj.get("allOf") {
            for s in all {
                self.check(s, inst, path, depth + 1, refs)?;
            }
        }
        if let Some(Value::Array(any)) = obj.get("anyOf") {
            let mut first_err = None;
            let mut ok = false;
            for s in any {
                match self.check(s, inst, path, depth + 1, refs) {
                    Ok(()) => {
                        ok = true;
                        break;
                    }
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            }
            if !ok {
                return Err(format!(
                    "{path}: matches none of anyOf ({})",
                    first_err.unwrap_or_default()
                ));
            }
        }
        if let Some(Value::Array(one)) = obj.get("oneOf") {
            let mut matched = 0usize;
            let mut first_err = None;
            for s in one {
                match self.check(s, inst, path, depth + 1, refs) {
                    Ok(()) => matched += 1,
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            }
            if matched != 1 {
                return Err(match matched {
                    0 => format!(
                        "{path}: matches none of oneOf ({})",
                        first_err.unwrap_or_default()
                    ),
                    n => format!("{path}: matches {n} of oneOf, exactly 1 required"),
                });
            }
        }
        if let Some(not) = obj.get("not")
            && self.check(not, inst, path, depth + 1, refs).is_ok()
        {
            return Err(format!("{path}: must not match {}", short(not)));
        }
        Ok(())
    }

    fn check_number(
        &self,
        obj: &serde_json::Map<String, Value>,
        inst: &Value,
        path: &str,
    ) -> Result<(), String> {
        let Some(x) = inst.as_f64() else {
            return Ok(());
        };
        let bound = |k: &str| obj.get(k).and_then(Value::as_f64);
        if let Some(m) = bound("minimum")
            && x < m
        {
            return Err(format!(
                "{path}: {} is below the minimum {}",
                short_number(x),
                short_number(m)
            ));
        }
        if let Some(m) = bound("maximum")
            && x > m
        {
            return Err(format!(
                "{path}: {} is above the maximum {}",
                short_number(x),
                short_number(m)
            ));
        }
        if let Some(m) = bound("exclusiveMinimum")
            && x <= m
        {
            return Err(format!(
                "{path}: {} must be greater than {}",
                short_number(x),
                short_number(m)
            ));
        }
        if let Some(m) = bound("exclusiveMaximum")
            && x >= m
        {
            return Err(format!(
                "{path}: {} must be less than {}",
                short_number(x),
                short_number(m)
            ));
        }
        Ok(())
    }

    fn check_string(
        &self,
        obj: &serde_json::Map<String, Value>,
        inst: &Value,
        path: &str,
    ) -> Result<(), String> {
        let Value::String(s) = inst else {
            return Ok(());
        };
        let len = s.chars().count() as u64;
        if let Some(n) = obj.get("minLength").and_then(Value::as_u64)
            && len < n
        {
            return Err(format!(
                "{path}: string of {len} character(s), at least {n} required"
            ));
        }
        if let Some(n) = obj.get("maxLength").and_then(Value::as_u64)
            && len > n
        {
            return Err(format!(
                "{path}: string of {len} character(s), at most {n} allowed"
            ));
        }
        Ok(())
    }
}

/// Parses `text` as JSON, or else returns the first JSON object or array embedded in it (inside a Markdown
/// code fence, after a preamble, ...). `None` when there is none.
pub fn extract_json(text: &str) -> Option<Value> {
    if let Ok(v) = serde_json::from_str::<Value>(text.trim()) {
        return Some(v);
    }
    let starts = text
        .char_indices()
        .filter(|(_, c)| *c == '{' || *c == '[')
        .map(|(i, _)| i);
    for start in starts.take(MAX_EXTRACT_TRIES) {
        let Some(rest) = text.get(start..) else {
            continue;
        };
        let mut stream = serde_json::Deserializer::from_str(rest).into_iter::<Value>();
        if let Some(Ok(v)) = stream.next() {
            return Some(v);
        }
    }
    None
}

/// Nesting the JSON parser accepts (serde_json's own recursion limit).
#[cfg_attr(not(feature = "http"), allow(dead_code))]
const PARSER_MAX_DEPTH: usize = 128;

/// Why [`extract_json`] found nothing in `text`: its brackets nest deeper than the parser allows, or
/// it holds no JSON value at all.
#[cfg_attr(not(feature = "http"), allow(dead_code))]
pub(crate) fn no_json_reason(text: &str) -> String {
    let depth = bracket_depth(text);
    if depth > PARSER_MAX_DEPTH {
        let shown = if depth > 1_000_000 {
            "over 1000000".to_owned()
        } else {
            depth.to_string()
        };
        format!(
            "the answer's JSON is nested too deeply ({shown} levels; at most {PARSER_MAX_DEPTH} are read)"
        )
    } else {
        "the answer contains no JSON value".to_owned()
    }
}

/// The deepest nesting of `[`/`{` outside JSON strings (unbalanced brackets count as opened).
#[cfg_attr(not(feature = "http"), allow(dead_code))]
fn bracket_depth(text: &str) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    let (mut in_string, mut escaped) = (false, false);
    for c in text.chars() {
        if in_string {
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '[' | '{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// A number for a message: as JSON writes it when that is short, else in scientific notation, so that
/// a hostile `1e308` is not spelled out in 309 digits.
pub(crate) fn short_number(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() <= 24 {
        plain
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn plan_schema() -> Value {
        json!({
            "type": "object",
            "properties": {
                "primitives": {
                    "type": "array", "minItems": 1, "maxItems": 10,
                    "items": { "$ref": "#/$defs/primitive" }
                },
                "score": { "type": "number", "minimum": 0, "maximum": 10 }
            },
            "required": ["primitives"],
            "additionalProperties": false,
            "$defs": {
                "primitive": {
                    "type": "object",
                    "properties": {
                        "skill": { "enum": ["walk_to", "push_to", "climb_onto"] },
                        "object": { "type": ["string", "null"], "minLength": 1 }
                    },
                    "required": ["skill"]
                }
            }
        })
    }

    #[test]
    fn accepts_valid_and_names_the_first_violation() {
        let s = plan_schema();
        assert!(
            validate(
                &s,
                &json!({"primitives": [{"skill": "walk_to"}], "score": 3})
            )
            .is_ok()
        );
        let e = validate(
            &s,
            &json!({"primitives": [{"skill": "walk_to"}, {"skill": "jump"}]}),
        )
        .unwrap_err();
        assert!(
            e.starts_with("$.primitives[1].skill: \"jump\" is not one of"),
            "{e}"
        );
        let e = validate(&s, &json!({"primitives": []})).unwrap_err();
        assert!(e.contains("at least 1"), "{e}");
        let e = validate(
            &s,
            &json!({"primitives": [{"skill": "walk_to"}], "extra": 1}),
        )
        .unwrap_err();
        assert!(e.contains("unexpected property \"extra\""), "{e}");
        let e = validate(
            &s,
            &json!({"primitives": [{"skill": "walk_to"}], "score": 11}),
        )
        .unwrap_err();
        assert!(e.contains("above the maximum"), "{e}");
        let e = validate(&s, &json!({"score": 1})).unwrap_err();
        assert!(
            e.contains("missing required property \"primitives\""),
            "{e}"
        );
        let e = validate(&s, &json!("text")).unwrap_err();
        assert!(e.contains("expected object, got string"), "{e}");
    }

    #[test]
    fn combinators_and_integers() {
        let s = json!({"oneOf": [{"type": "integer"}, {"type": "string"}]});
        assert!(validate(&s, &json!(3)).is_ok());
        assert!(validate(&s, &json!(3.0)).is_ok());
        assert!(validate(&s, &json!(3.5)).is_err());
        let s = json!({"anyOf": [{"const": 1}, {"const": 2}]});
        assert!(validate(&s, &json!(2)).is_ok());
        assert!(validate(&s, &json!(5)).is_err());
    }

    #[test]
    fn reference_cycles_and_deep_instances_do_not_overflow() {
        let cyclic = json!({"$ref": "#"});
        assert!(validate(&cyclic, &json!(1)).is_err());
        let mut deep = json!(0);
        for _ in 0..100 {
            deep = json!([deep]);
        }
        let nested = json!({"type": "array", "items": {"$ref": "#"}});
        // Not a panic: either accepted or a depth error.
        let _outcome = validate(&nested, &deep);
    }

    #[test]
    fn extracts_the_first_json_value() {
        assert_eq!(extract_json(" {\"a\":1} "), Some(json!({"a": 1})));
        assert_eq!(
            extract_json("Sure! ```json\n{\"a\": [1, 2]}\n``` done"),
            Some(json!({"a": [1, 2]}))
        );
        assert_eq!(
            extract_json("first {broken then [1,2]"),
            Some(json!([1, 2]))
        );
        assert_eq!(extract_json("no json here"), None);
    }
}

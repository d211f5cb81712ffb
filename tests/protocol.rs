//! `docs/protocol.schema.json` against real traffic: every request of the
//! paper's scenario (and of the session's other requests) and every
//! response the session gives to them must validate, and the checker must
//! refuse what the schema forbids. The checker is a small structural subset
//! of JSON Schema (`$ref`, `type`, `enum`, `properties`, `required`,
//! `additionalProperties: false`, `items`, `oneOf`, `minLength`, `minimum`,
//! `maximum`), the keywords the schema uses.

use serde_json::{Value, json};
use std::path::Path;
use wasn::engine::{Config, Engine};
use wasn::session::Session;
use wasn::store::Store;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

fn schema() -> Result<Value> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/protocol.schema.json");
    Ok(serde_json::from_str(&std::fs::read_to_string(path)?)?)
}

fn type_matches(name: &str, v: &Value) -> bool {
    match name {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "null" => v.is_null(),
        _ => false,
    }
}

/// Where `v` breaks `s` (a schema or sub-schema of `root`), as JSON paths.
fn check(root: &Value, s: &Value, v: &Value, at: &str, wrong: &mut Vec<String>) {
    if let Some(r) = s["$ref"].as_str() {
        let target = r
            .strip_prefix("#/$defs/")
            .map_or(&Value::Null, |name| &root["$defs"][name]);
        if target.is_null() {
            wrong.push(format!("{at}: unresolved $ref {r}"));
        } else {
            check(root, target, v, at, wrong);
        }
    }
    let types: Vec<&str> = match &s["type"] {
        Value::String(t) => vec![t],
        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    if !types.is_empty() && !types.iter().any(|t| type_matches(t, v)) {
        wrong.push(format!("{at}: {v} is not of type {types:?}"));
        return;
    }
    if let Some(options) = s["enum"].as_array() {
        if !options.contains(v) {
            wrong.push(format!("{at}: {v} is not one of {options:?}"));
        }
    }
    if let Some(branches) = s["oneOf"].as_array() {
        let passing = branches
            .iter()
            .filter(|b| {
                let mut w = Vec::new();
                check(root, b, v, at, &mut w);
                w.is_empty()
            })
            .count();
        if passing != 1 {
            wrong.push(format!("{at}: {passing} branches of oneOf match {v}"));
        }
    }
    if let (Some(min), Some(text)) = (s["minLength"].as_u64(), v.as_str()) {
        if (text.chars().count() as u64) < min {
            wrong.push(format!("{at}: shorter than {min}"));
        }
    }
    if let (Some(n), Some(min)) = (v.as_f64(), s["minimum"].as_f64()) {
        if n < min {
            wrong.push(format!("{at}: {n} < {min}"));
        }
    }
    if let (Some(n), Some(max)) = (v.as_f64(), s["maximum"].as_f64()) {
        if n > max {
            wrong.push(format!("{at}: {n} > {max}"));
        }
    }
    if let (Some(items), Some(values)) = (s.get("items"), v.as_array()) {
        for (i, item) in values.iter().enumerate() {
            check(root, items, item, &format!("{at}[{i}]"), wrong);
        }
    }
    if let Some(object) = v.as_object() {
        check_object(root, s, object, at, wrong);
    }
}

fn check_object(
    root: &Value,
    s: &Value,
    object: &serde_json::Map<String, Value>,
    at: &str,
    wrong: &mut Vec<String>,
) {
    let properties = s["properties"].as_object();
    for key in s["required"].as_array().into_iter().flatten() {
        if let Some(key) = key.as_str().filter(|k| !object.contains_key(*k)) {
            wrong.push(format!("{at}: missing {key}"));
        }
    }
    for (key, value) in object {
        match properties.and_then(|p| p.get(key)) {
            Some(sub) => check(root, sub, value, &format!("{at}.{key}"), wrong),
            None if s["additionalProperties"] == false => {
                wrong.push(format!("{at}: {key} is not in the schema"));
            }
            None => {}
        }
    }
}

fn validate(root: &Value, def: &str, v: &Value) -> Vec<String> {
    let mut wrong = Vec::new();
    check(root, &root["$defs"][def], v, "$", &mut wrong);
    wrong
}

fn scenario() -> Result<Vec<Value>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk");
    let text = std::fs::read_to_string(root.join("scenario.jsonl"))?;
    let mut lines: Vec<Value> = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("//"))
        .map(serde_json::from_str)
        .collect::<std::result::Result<_, _>>()?;
    let h = |l: &str| format!("http://example.org/home#{l}");
    lines.insert(1, json!({"op":"status","request_id":"s1"}));
    lines.push(json!({"op":"outcome","success":true,"request_id":"o1"}));
    lines.push(json!({"op":"outcome","success":true,"request_id":"o1"}));
    lines.push(json!({"op":"status"}));
    lines.push(json!({"op":"observe","at":h("Node_1")}));
    lines.push(json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1"),
        "features":[{"elements":["white","carton"]}]}));
    lines.push(json!({"op":"outcome","success":false}));
    // The same scenario as a detector reports it, with every field.
    let text = std::fs::read_to_string(root.join("detections.jsonl"))?;
    for l in text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("//"))
    {
        lines.push(serde_json::from_str(l)?);
    }
    lines.push(json!({"op":"goal","target":h("Milk_1"),"at":h("Node_2")}));
    lines.push(json!({"op":"observe","at":h("Node_2"),"detections":[{
        "hypotheses":[{"class":h("Milk"),"score":0.3},{"class":h("Coffee"),"score":0.2}],
        "individual":h("Milk_1"),"position":{"x":1.5,"y":-0.25,"z":0.8},
        "features":["white","carton"]}]}));
    Ok(lines)
}

#[test]
fn real_requests_and_responses_follow_the_schema() -> Result {
    let root = schema()?;
    let store = Store::in_memory()?;
    for f in ["kb.ttl", "classes.ttl"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples/milk")
            .join(f);
        store.load_turtle(f, &std::fs::read_to_string(path)?)?;
    }
    let mut session = Session::new(
        Engine::new(
            &store,
            Config {
                policy: wasn::engine::Policy::Paper,
                ..Config::default()
            },
        )?,
        true,
    )?;
    let mut statuses = Vec::new();
    for request in scenario()? {
        let wrong = validate(&root, "request", &request);
        assert!(wrong.is_empty(), "request {request}: {wrong:?}");
        let response = serde_json::to_value(session.handle_line(&request.to_string()))?;
        let wrong = validate(&root, "response", &response);
        assert!(wrong.is_empty(), "response {response}: {wrong:?}");
        statuses.push(response["status"].as_str().unwrap_or_default().to_owned());
    }
    // A resumed session's first response, with its notice.
    drop(session);
    let mut resumed = Session::new(
        Engine::new(
            &store,
            Config {
                policy: wasn::engine::Policy::Paper,
                ..Config::default()
            },
        )?,
        true,
    )?;
    let response = serde_json::to_value(resumed.handle_line("{\"op\":\"status\"}"))?;
    assert!(response["notice"].is_string(), "{response}");
    assert_eq!(validate(&root, "response", &response), Vec::<String>::new());
    for s in ["searching", "goal_reached", "finished", "error", "idle"] {
        assert!(
            statuses.iter().any(|x| x == s),
            "no {s} response in {statuses:?}"
        );
    }
    Ok(())
}

#[test]
fn the_checker_refuses_what_the_schema_forbids() -> Result {
    let root = schema()?;
    let bad_responses = [
        json!({"status":"searching","status_code":1}),
        json!({"status":"lost"}),
        json!({"episode":"urn:x"}),
        json!({"status":"finished","acquisition":{"success":true,"changes":[{"edge":"e","before":0.5,"after":1.5}],"inferred":[]}}),
        json!({"status":"idle","session":{"active":"no"}}),
    ];
    for r in bad_responses {
        assert!(!validate(&root, "response", &r).is_empty(), "accepted {r}");
    }
    let bad_requests = [
        json!({"op":"goal"}),
        json!({"op":"fly"}),
        json!({"op":"outcome","success":"yes"}),
        json!({"op":"status","request_id":7}),
        json!({"op":"observe","features":[{"colour":"white"}]}),
    ];
    for r in bad_requests {
        assert!(!validate(&root, "request", &r).is_empty(), "accepted {r}");
    }
    Ok(())
}

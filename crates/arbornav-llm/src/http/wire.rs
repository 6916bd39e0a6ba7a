//! The chat-completions wire format: request bodies for each structured-output mode, and tolerant,
//! bounded parsing of responses and error bodies.

use super::config::StructuredMode;
use crate::model::{ChatRequest, JsonSchema, Message, Role};
use serde::Deserialize;
use serde_json::{Value, json};

/// The instruction that carries the schema in the prompt (modes without native schema support).
pub(crate) fn schema_instruction(schema: &JsonSchema) -> String {
    format!(
        "Answer with a single JSON value and nothing else. It must satisfy this JSON Schema (named {:?}):\n{}",
        schema.name, schema.schema
    )
}

/// The body of one `POST /chat/completions`: `messages` (the request's, plus any repair turn) with the
/// request's schema, temperature, seed and token limit.
pub(crate) fn request_body(
    model: &str,
    messages: &[Message],
    request: &ChatRequest,
    mode: StructuredMode,
    strict: bool,
) -> Value {
    let (schema, temperature, seed, max_tokens) = (
        request.schema.as_ref(),
        request.temperature,
        request.seed,
        request.max_tokens,
    );
    let mut wire_messages: Vec<Value> = Vec::with_capacity(messages.len() + 1);
    let instruction = match (schema, mode) {
        (Some(s), StructuredMode::JsonObject | StructuredMode::Text) => Some(schema_instruction(s)),
        _ => None,
    };
    let mut instruction_placed = instruction.is_none();
    for m in messages {
        let role = match m.role {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        };
        let content = match (&instruction, m.role) {
            // Appended to the first system message, so that the conversation keeps its shape.
            (Some(text), Role::System) if !instruction_placed => {
                instruction_placed = true;
                format!("{}\n\n{text}", m.content)
            }
            _ => m.content.clone(),
        };
        wire_messages.push(json!({"role": role, "content": content}));
    }
    if let (Some(text), false) = (&instruction, instruction_placed) {
        wire_messages.insert(0, json!({"role": "system", "content": text}));
    }
    let mut body = json!({"model": model, "messages": wire_messages, "stream": false});
    let Some(obj) = body.as_object_mut() else {
        return body;
    };
    if let Some(t) = temperature {
        // Through the shortest decimal text, so that 0.2f32 is sent as 0.2, not 0.20000000298.
        let t: f64 = t.to_string().parse().unwrap_or(f64::from(t));
        obj.insert("temperature".into(), json!(t));
    }
    if let Some(s) = seed {
        // A seed set directly on the field (not through `with_seed`) is masked here too.
        obj.insert("seed".into(), json!(s & crate::MAX_SEED));
    }
    if let Some(n) = max_tokens {
        obj.insert("max_tokens".into(), json!(n));
    }
    if let Some(s) = schema {
        match mode {
            StructuredMode::JsonSchema => {
                obj.insert(
                    "response_format".into(),
                    json!({"type": "json_schema", "json_schema": {"name": s.name, "schema": s.schema, "strict": strict}}),
                );
            }
            StructuredMode::JsonObject => {
                obj.insert(
                    "response_format".into(),
                    json!({"type": "json_object", "schema": s.schema}),
                );
            }
            StructuredMode::Text => {}
        }
    }
    body
}

#[derive(Debug, Deserialize)]
pub(crate) struct WireResponse {
    #[serde(default)]
    pub model: Option<String>,
    pub choices: Vec<WireChoice>,
    #[serde(default)]
    pub usage: Option<WireUsage>,
}

#[derive(Debug, Deserialize)]
pub(crate) struct WireChoice {
    pub message: WireMessage,
    #[serde(default)]
    pub finish_reason: Option<String>,
}

#[derive(Debug, Deserialize)]
pub(crate) struct WireMessage {
    #[serde(default)]
    pub content: Option<String>,
    #[serde(default)]
    pub refusal: Option<String>,
}

#[derive(Debug, Deserialize)]
pub(crate) struct WireUsage {
    #[serde(default)]
    pub prompt_tokens: Option<u64>,
    #[serde(default)]
    pub completion_tokens: Option<u64>,
    #[serde(default)]
    pub prompt_tokens_details: Option<WirePromptDetails>,
}

#[derive(Debug, Deserialize)]
pub(crate) struct WirePromptDetails {
    #[serde(default)]
    pub cached_tokens: Option<u64>,
}

/// `error.code` (or `error.type`) of an error body, if it is an OpenAI-style error object.
pub(crate) fn error_code(body: &[u8]) -> Option<String> {
    let v: Value = serde_json::from_slice(body).ok()?;
    let err = v.get("error")?;
    err.get("code")
        .and_then(Value::as_str)
        .or_else(|| err.get("type").and_then(Value::as_str))
        .map(str::to_owned)
}

/// Whether an error response is the server refusing the `response_format` we sent (rather than anything
/// else wrong with the request).
pub(crate) fn is_response_format_refusal(status: u16, body: &[u8]) -> bool {
    if !matches!(status, 400 | 404 | 415 | 422 | 500 | 501) {
        return false;
    }
    let text = String::from_utf8_lossy(body).to_ascii_lowercase();
    [
        "response_format",
        "json_schema",
        "response format",
        "json_object",
    ]
    .iter()
    .any(|needle| text.contains(needle))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema() -> JsonSchema {
        JsonSchema {
            name: "plan".into(),
            schema: json!({"type": "object"}),
        }
    }

    /// vLLM validates `seed` as a signed 64-bit integer: a seed set past `with_seed` is masked on the wire.
    #[test]
    fn the_seed_sent_fits_a_signed_64_bit_integer() {
        let msgs = [Message::user("go")];
        let req = ChatRequest {
            seed: Some(u64::MAX),
            ..ChatRequest::new(msgs.to_vec())
        };
        let b = request_body("m", &msgs, &req, StructuredMode::Text, true);
        assert!(b["seed"].as_i64().is_some(), "{}", b["seed"]);
        assert_eq!(
            ChatRequest::new(vec![]).with_seed(u64::MAX).seed,
            Some(crate::MAX_SEED)
        );
    }

    #[test]
    fn bodies_per_mode() {
        let msgs = [Message::system("You plan."), Message::user("go")];
        let req = |msgs: &[Message]| ChatRequest {
            schema: Some(schema()),
            ..ChatRequest::new(msgs.to_vec())
        };
        let full = req(&msgs)
            .with_temperature(0.2)
            .with_seed(3)
            .with_max_tokens(50);
        let b = request_body("m", &msgs, &full, StructuredMode::JsonSchema, true);
        assert_eq!(b["response_format"]["type"], "json_schema");
        assert_eq!(b["response_format"]["json_schema"]["name"], "plan");
        assert_eq!(b["temperature"], json!(0.2));
        assert_eq!(b["seed"], 3);
        assert_eq!(b["max_tokens"], 50);
        assert_eq!(b["messages"][0]["content"], "You plan.");
        let b = request_body("m", &msgs, &req(&msgs), StructuredMode::JsonObject, true);
        assert_eq!(
            b["response_format"],
            json!({"type": "json_object", "schema": {"type": "object"}})
        );
        let system = b["messages"][0]["content"].as_str().unwrap();
        assert!(system.starts_with("You plan.") && system.contains("JSON Schema"));
        assert!(b.get("temperature").is_none());
        let only_user = [Message::user("go")];
        let b = request_body(
            "m",
            &only_user,
            &req(&only_user),
            StructuredMode::Text,
            true,
        );
        assert!(b.get("response_format").is_none());
        assert_eq!(b["messages"][0]["role"], "system");
        assert_eq!(b["messages"][1]["content"], "go");
    }

    #[test]
    fn error_bodies() {
        assert_eq!(
            error_code(br#"{"error":{"code":"insufficient_quota","message":"x"}}"#).as_deref(),
            Some("insufficient_quota")
        );
        assert_eq!(error_code(b"<html>"), None);
        assert!(is_response_format_refusal(
            422,
            br#"{"detail":[{"loc":["body","response_format","type"]}]}"#
        ));
        assert!(!is_response_format_refusal(401, b"response_format"));
        assert!(!is_response_format_refusal(400, b"context length exceeded"));
    }
}

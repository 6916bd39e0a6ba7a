//! Local token counting with tiktoken, used when a server reports no usage and by offline backends.
//!
//! The tokenizer is chosen from the model id as tiktoken does (`o200k_base` for GPT-4o, GPT-4.1, o1/o3/o4,
//! GPT-5; `cl100k_base` for GPT-4 and GPT-3.5). Any other model (Gemma, Llama, Qwen behind a local server)
//! falls back to `o200k_base`: the count is then an estimate of that model's own tokenizer, typically within
//! ±20 % for English prose and JSON. The vocabularies are embedded in tiktoken-rs: this works offline.

use crate::model::{ChatRequest, Message, Usage, UsageSource};
use tiktoken_rs::CoreBPE;
use tiktoken_rs::tokenizer::{Tokenizer, get_tokenizer};

/// Framing tokens per chat message (`<|start|>role<|message|>…<|end|>`), as in OpenAI's cookbook for
/// current chat models.
const TOKENS_PER_MESSAGE: u32 = 3;
/// Tokens that prime the assistant's reply, added once per request.
const REPLY_PRIMING_TOKENS: u32 = 3;

/// The tokenizer used to count tokens for `model`, by name: "o200k_base", "cl100k_base", ...
pub fn tokenizer_name(model: &str) -> &'static str {
    tokenizer_label(tokenizer_for(model).0)
}

fn tokenizer_label(tokenizer: Tokenizer) -> &'static str {
    match tokenizer {
        Tokenizer::O200kHarmony => "o200k_harmony",
        Tokenizer::Cl100kBase => "cl100k_base",
        Tokenizer::P50kBase => "p50k_base",
        Tokenizer::R50kBase => "r50k_base",
        Tokenizer::P50kEdit => "p50k_edit",
        Tokenizer::Gpt2 => "gpt2",
        Tokenizer::O200kBase => "o200k_base",
    }
}

fn tokenizer_for(model: &str) -> (Tokenizer, &'static CoreBPE) {
    let tokenizer = get_tokenizer(model).unwrap_or(Tokenizer::O200kBase);
    let bpe = match tokenizer {
        Tokenizer::O200kHarmony => tiktoken_rs::o200k_harmony_singleton(),
        Tokenizer::Cl100kBase => tiktoken_rs::cl100k_base_singleton(),
        Tokenizer::P50kBase => tiktoken_rs::p50k_base_singleton(),
        Tokenizer::R50kBase | Tokenizer::Gpt2 => tiktoken_rs::r50k_base_singleton(),
        Tokenizer::P50kEdit => tiktoken_rs::p50k_edit_singleton(),
        Tokenizer::O200kBase => tiktoken_rs::o200k_base_singleton(),
    };
    (tokenizer, bpe)
}

fn saturating_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Tokens of `text` for `model` (special-token text such as `<|endoftext|>` counted as ordinary text,
/// as a server would see it in a message).
pub fn count_tokens(model: &str, text: &str) -> u32 {
    let (tokenizer, bpe) = tokenizer_for(model);
    count_with(tokenizer, bpe, text)
}

/// Texts at least this long are counted once and remembered: the system prompt and the answer schema of a
/// role are the same in every request, and encoding them was a fifth of an offline benchmark's time.
const MEMO_MIN_BYTES: usize = 512;
/// Most texts remembered; the memo starts afresh beyond that (it only ever saves time).
const MEMO_ENTRIES: usize = 256;

/// Counts by tokenizer name, then by text.
type Memo = std::collections::HashMap<&'static str, std::collections::HashMap<String, u32>>;

fn count_with(tokenizer: Tokenizer, bpe: &CoreBPE, text: &str) -> u32 {
    let count = || saturating_u32(bpe.encode_ordinary(text).len());
    if text.len() < MEMO_MIN_BYTES {
        return count();
    }
    static MEMO: std::sync::OnceLock<std::sync::Mutex<Memo>> = std::sync::OnceLock::new();
    let memo = MEMO.get_or_init(Default::default);
    let name = tokenizer_label(tokenizer);
    // A poisoned lock only means another thread panicked while holding it: the map is still plain data.
    let lock = || {
        memo.lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    };
    if let Some(&n) = lock().get(name).and_then(|m| m.get(text)) {
        return n;
    }
    let n = count();
    let mut m = lock();
    let counts = m.entry(name).or_default();
    if counts.len() >= MEMO_ENTRIES {
        counts.clear();
    }
    counts.insert(text.to_owned(), n);
    n
}

/// Prompt tokens of a chat request for `model`: the messages' contents and roles plus the framing overhead
/// of the chat format (3 per message, 3 to prime the reply), as OpenAI counts `prompt_tokens`.
pub fn count_chat_tokens(model: &str, messages: &[Message]) -> u32 {
    let (tokenizer, bpe) = tokenizer_for(model);
    let mut total = REPLY_PRIMING_TOKENS;
    for message in messages {
        let role = match message.role {
            crate::model::Role::System => "system",
            crate::model::Role::User => "user",
            crate::model::Role::Assistant => "assistant",
        };
        total = total
            .saturating_add(TOKENS_PER_MESSAGE)
            .saturating_add(saturating_u32(bpe.encode_ordinary(role).len()))
            .saturating_add(count_with(tokenizer, bpe, &message.content));
    }
    total
}

/// The usage of an answer counted locally (for backends that get no count from a server): the request's
/// messages, plus its answer schema when `with_schema` (a server with structured output bills the schema
/// as prompt), and the answer's text.
pub fn counted_usage(model: &str, request: &ChatRequest, answer: &str, with_schema: bool) -> Usage {
    let mut prompt_tokens = count_chat_tokens(model, &request.messages);
    if with_schema && let Some(schema) = &request.schema {
        let schema_text = serde_json::to_string(&schema.schema).unwrap_or_default();
        prompt_tokens = prompt_tokens.saturating_add(count_tokens(model, &schema_text));
    }
    Usage {
        prompt_tokens,
        cached_prompt_tokens: 0,
        completion_tokens: count_tokens(model, answer),
        source: UsageSource::Counted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpt4o_uses_o200k_and_counts_known_strings() {
        assert_eq!(tokenizer_name("gpt-4o-2024-05-13"), "o200k_base");
        assert_eq!(tokenizer_name("gpt-4"), "cl100k_base");
        assert_eq!(tokenizer_name("gemma-3-270m"), "o200k_base");
        // "hello world" is two tokens in both o200k_base and cl100k_base.
        assert_eq!(count_tokens("gpt-4o", "hello world"), 2);
        assert_eq!(count_tokens("gpt-4o", ""), 0);
    }

    #[test]
    fn remembered_counts_are_the_counts_of_the_same_text() {
        let long = "The robot climbs at most 0.25 m. ".repeat(40);
        let direct = |t: &str| tiktoken_rs::o200k_base_singleton().encode_ordinary(t).len() as u32;
        assert!(long.len() >= MEMO_MIN_BYTES);
        assert_eq!(count_tokens("gpt-4o", &long), direct(&long));
        assert_eq!(count_tokens("gpt-4o", &long), direct(&long));
        // A text that differs in one character is counted, not taken from the memo.
        let other = format!("{long}x");
        assert_eq!(count_tokens("gpt-4o", &other), direct(&other));
        // Another tokenizer does not share the memo's entry.
        let cl = tiktoken_rs::cl100k_base_singleton()
            .encode_ordinary(&long)
            .len() as u32;
        assert_eq!(count_tokens("gpt-4", &long), cl);
    }

    #[test]
    fn chat_count_matches_the_cookbook_formula() {
        let messages = [
            Message::system("You are a planner."),
            Message::user("hello world"),
        ];
        let content: u32 = messages
            .iter()
            .map(|m| count_tokens("gpt-4o", &m.content))
            .sum();
        // 2 messages × (3 framing + 1 role token) + 3 priming.
        assert_eq!(count_chat_tokens("gpt-4o", &messages), content + 2 * 4 + 3);
        assert_eq!(count_chat_tokens("gpt-4o", &[]), 3);
    }
}

//! A thread-safe cost ledger: tokens, USD and latency per call, per role label, and in total.
//!
//! One ledger per episode gives per-episode totals; [`CostLedger::take`] empties a ledger and returns what
//! it held, for callers that reuse one across episodes.

use crate::error::LlmError;
use crate::model::{ChatResponse, Usage, UsageSource};
use crate::pricing::Pricing;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

/// One priced call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LedgerEntry {
    pub label: String,
    /// The model id the call was priced as.
    pub pricing_model: String,
    /// The model id that answered.
    pub model: String,
    pub usage: Usage,
    pub cost_usd: f64,
    pub latency_ms: f64,
    pub attempts: u32,
}

/// Sums over a set of calls.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct LedgerTotals {
    pub calls: u64,
    pub prompt_tokens: u64,
    pub cached_prompt_tokens: u64,
    pub completion_tokens: u64,
    /// Calls whose usage was counted locally because the server reported none.
    pub counted_usage_calls: u64,
    pub cost_usd: f64,
    pub latency_ms: f64,
    pub attempts: u64,
}

impl LedgerTotals {
    fn add(&mut self, e: &LedgerEntry) {
        self.calls += 1;
        self.prompt_tokens += u64::from(e.usage.prompt_tokens);
        self.cached_prompt_tokens += u64::from(e.usage.cached_prompt_tokens);
        self.completion_tokens += u64::from(e.usage.completion_tokens);
        if e.usage.source == UsageSource::Counted {
            self.counted_usage_calls += 1;
        }
        self.cost_usd += e.cost_usd;
        self.latency_ms += e.latency_ms;
        self.attempts += u64::from(e.attempts);
    }
}

/// A thread-safe ledger of priced calls. Cloning shares the same ledger.
#[derive(Clone, Debug)]
pub struct CostLedger {
    pricing: Arc<Pricing>,
    entries: Arc<Mutex<Vec<LedgerEntry>>>,
}

impl CostLedger {
    pub fn new(pricing: Pricing) -> Self {
        Self {
            pricing: Arc::new(pricing),
            entries: Arc::new(Mutex::new(Vec::new())),
        }
    }

    /// The pricing table in use.
    pub fn pricing(&self) -> &Pricing {
        &self.pricing
    }

    /// Records a response under `label`, priced as `pricing_model`; returns its cost in USD.
    pub fn record(
        &self,
        label: &str,
        response: &ChatResponse,
        pricing_model: &str,
    ) -> Result<f64, LlmError> {
        self.record_usage(
            label,
            &response.model,
            &response.usage,
            response.latency,
            response.attempts,
            pricing_model,
        )
    }

    /// Records a failed call under `label` with what the server billed for it ([`LlmError::billed_usage`]:
    /// a rejected answer is paid for like an accepted one); returns its cost in USD, 0 (and no entry) for
    /// a failure that was not billed.
    pub fn record_failed(
        &self,
        label: &str,
        error: &LlmError,
        pricing_model: &str,
    ) -> Result<f64, LlmError> {
        let Some(usage) = error.billed_usage() else {
            return Ok(0.0);
        };
        let attempts = match error {
            LlmError::InvalidAnswer { attempts, .. } => *attempts,
            _ => 1,
        };
        self.record_usage(label, "", usage, Duration::ZERO, attempts, pricing_model)
    }

    /// Records raw usage (for callers without a [`ChatResponse`]); returns its cost in USD.
    pub fn record_usage(
        &self,
        label: &str,
        model: &str,
        usage: &Usage,
        latency: Duration,
        attempts: u32,
        pricing_model: &str,
    ) -> Result<f64, LlmError> {
        let cost_usd = self.pricing.cost_usd(pricing_model, usage)?;
        let entry = LedgerEntry {
            label: label.to_owned(),
            pricing_model: pricing_model.to_owned(),
            model: model.to_owned(),
            usage: *usage,
            cost_usd,
            latency_ms: latency.as_secs_f64() * 1e3,
            attempts,
        };
        self.lock().push(entry);
        Ok(cost_usd)
    }

    /// Every call so far, in recording order.
    pub fn entries(&self) -> Vec<LedgerEntry> {
        self.lock().clone()
    }

    /// Totals per label, sorted by label.
    pub fn by_label(&self) -> BTreeMap<String, LedgerTotals> {
        let mut out: BTreeMap<String, LedgerTotals> = BTreeMap::new();
        for e in self.lock().iter() {
            out.entry(e.label.clone()).or_default().add(e);
        }
        out
    }

    /// Totals over every call.
    pub fn total(&self) -> LedgerTotals {
        let mut t = LedgerTotals::default();
        for e in self.lock().iter() {
            t.add(e);
        }
        t
    }

    /// Empties the ledger and returns what it held (e.g. at the end of an episode).
    pub fn take(&self) -> Vec<LedgerEntry> {
        std::mem::take(&mut *self.lock())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<LedgerEntry>> {
        // A panic while holding the lock cannot leave the Vec half-updated (push is the only mutation).
        self.entries.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn response(prompt: u32, completion: u32) -> ChatResponse {
        ChatResponse {
            text: "{}".into(),
            json: None,
            usage: Usage {
                prompt_tokens: prompt,
                cached_prompt_tokens: 0,
                completion_tokens: completion,
                source: UsageSource::Reported,
            },
            model: "gpt-4o-2024-05-13".into(),
            latency: Duration::from_millis(250),
            attempts: 1,
        }
    }

    #[test]
    fn totals_per_label_and_overall() {
        let ledger = CostLedger::new(Pricing::embedded().unwrap());
        let c1 = ledger
            .record("proposer", &response(1200, 300), "gpt-4o-2024-05-13")
            .unwrap();
        let c2 = ledger
            .record("advisor", &response(800, 50), "gpt-4o-2024-05-13")
            .unwrap();
        ledger
            .record("proposer", &response(1000, 100), "gpt-4o-2024-05-13")
            .unwrap();
        // Hand computation: (1200 × 5 + 300 × 15) / 1e6 = 0.0105; (800 × 5 + 50 × 15) / 1e6 = 0.00475.
        assert!((c1 - 0.0105).abs() < 1e-12);
        assert!((c2 - 0.00475).abs() < 1e-12);
        let by = ledger.by_label();
        assert_eq!(by.keys().collect::<Vec<_>>(), ["advisor", "proposer"]);
        assert_eq!(by["proposer"].calls, 2);
        assert_eq!(by["proposer"].prompt_tokens, 2200);
        let total = ledger.total();
        assert!((total.cost_usd - (0.0105 + 0.00475 + 0.0065)).abs() < 1e-12);
        assert!((total.latency_ms - 750.0).abs() < 1e-9);
        assert_eq!(ledger.take().len(), 3);
        assert_eq!(ledger.total().calls, 0);
    }

    #[test]
    fn unknown_pricing_model_is_an_error_and_records_nothing() {
        let ledger = CostLedger::new(Pricing::embedded().unwrap());
        assert!(
            ledger
                .record("x", &response(1, 1), "no-such-model")
                .is_err()
        );
        assert!(ledger.entries().is_empty());
    }

    #[test]
    fn shared_across_threads() {
        let ledger = CostLedger::new(Pricing::embedded().unwrap());
        std::thread::scope(|s| {
            for _ in 0..4 {
                let l = ledger.clone();
                s.spawn(move || {
                    for _ in 0..25 {
                        l.record("p", &response(10, 1), "local").unwrap();
                    }
                });
            }
        });
        assert_eq!(ledger.total().calls, 100);
    }
}

//! Model prices (USD per million tokens), loaded from a TOML table.
//!
//! The default table is `assets/pricing.toml`, embedded at compile time; a user can point at another file.
//! The format and the choice of price list that reproduces the paper are documented in that file.

use crate::error::LlmError;
use crate::model::Usage;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The embedded default pricing table (`assets/pricing.toml`).
pub const DEFAULT_PRICING_TOML: &str = include_str!("../../../assets/pricing.toml");

/// The model id the benchmark prices calls as, unless told otherwise (the paper's GPT-4o at launch prices).
pub const DEFAULT_PRICING_MODEL: &str = "gpt-4o-2024-05-13";

/// Price of one model, USD per million tokens.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelPrice {
    pub input_usd_per_mtok: f64,
    /// Price of prompt tokens served from the prompt cache; defaults to the input price when the model
    /// had no cache discount.
    #[serde(default)]
    pub cached_input_usd_per_mtok: Option<f64>,
    pub output_usd_per_mtok: f64,
    /// Where the numbers come from.
    #[serde(default)]
    pub source: Option<String>,
}

impl ModelPrice {
    /// Cost in USD of `usage` at this price.
    pub fn cost_usd(&self, usage: &Usage) -> f64 {
        let cached = usage.cached_prompt_tokens.min(usage.prompt_tokens);
        let uncached = usage.prompt_tokens - cached;
        let cached_price = self
            .cached_input_usd_per_mtok
            .unwrap_or(self.input_usd_per_mtok);
        (f64::from(uncached) * self.input_usd_per_mtok
            + f64::from(cached) * cached_price
            + f64::from(usage.completion_tokens) * self.output_usd_per_mtok)
            / 1e6
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PricingFile {
    /// Which model id reproduces the paper's cost figures.
    paper_pricing_model: Option<String>,
    #[serde(default)]
    models: BTreeMap<String, ModelPrice>,
    /// Aliases: model id → priced model id (e.g. "gpt-4o" → "gpt-4o-2024-08-06").
    #[serde(default)]
    aliases: BTreeMap<String, String>,
}

/// A pricing table: model id → price, with aliases.
#[derive(Clone, Debug, PartialEq)]
pub struct Pricing {
    models: BTreeMap<String, ModelPrice>,
    aliases: BTreeMap<String, String>,
    paper_pricing_model: Option<String>,
}

impl Pricing {
    /// The embedded default table (`assets/pricing.toml`).
    pub fn embedded() -> Result<Self, LlmError> {
        Self::from_toml_str(DEFAULT_PRICING_TOML, None)
    }

    /// Loads a table from a TOML file.
    pub fn from_file(path: &Path) -> Result<Self, LlmError> {
        let text = std::fs::read_to_string(path).map_err(|e| LlmError::Pricing {
            path: Some(path.to_owned()),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, Some(path))
    }

    /// Parses a table; `path` only labels errors.
    pub fn from_toml_str(text: &str, path: Option<&Path>) -> Result<Self, LlmError> {
        let err = |reason: String| LlmError::Pricing {
            path: path.map(Path::to_owned),
            reason,
        };
        let file: PricingFile = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        for (id, price) in &file.models {
            let all = [
                Some(price.input_usd_per_mtok),
                price.cached_input_usd_per_mtok,
                Some(price.output_usd_per_mtok),
            ];
            if all.iter().flatten().any(|p| !p.is_finite() || *p < 0.0) {
                return Err(err(format!("model {id:?}: prices must be finite and ≥ 0")));
            }
        }
        for (alias, target) in &file.aliases {
            if !file.models.contains_key(target) {
                return Err(err(format!(
                    "alias {alias:?} points at unknown model {target:?}"
                )));
            }
        }
        if let Some(paper) = &file.paper_pricing_model
            && !file.models.contains_key(paper)
        {
            return Err(err(format!(
                "paper_pricing_model {paper:?} is not in [models]"
            )));
        }
        Ok(Self {
            models: file.models,
            aliases: file.aliases,
            paper_pricing_model: file.paper_pricing_model,
        })
    }

    /// The price of `model` (following an alias), if listed.
    pub fn price(&self, model: &str) -> Option<&ModelPrice> {
        self.models
            .get(model)
            .or_else(|| self.aliases.get(model).and_then(|t| self.models.get(t)))
    }

    /// Cost in USD of `usage` priced as `model`.
    pub fn cost_usd(&self, model: &str, usage: &Usage) -> Result<f64, LlmError> {
        self.price(model)
            .map(|p| p.cost_usd(usage))
            .ok_or_else(|| LlmError::UnknownPrice {
                model: model.to_owned(),
            })
    }

    /// The model id whose prices reproduce the paper's cost figures, as the table states.
    pub fn paper_pricing_model(&self) -> Option<&str> {
        self.paper_pricing_model.as_deref()
    }

    /// Listed model ids, sorted.
    pub fn models(&self) -> impl Iterator<Item = (&str, &ModelPrice)> {
        self.models.iter().map(|(k, v)| (k.as_str(), v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::UsageSource;

    #[test]
    fn embedded_table_has_both_gpt4o_price_lists() {
        let p = Pricing::embedded().unwrap();
        let may = p.price("gpt-4o-2024-05-13").unwrap();
        assert_eq!(
            (may.input_usd_per_mtok, may.output_usd_per_mtok),
            (5.0, 15.0)
        );
        let aug = p.price("gpt-4o-2024-08-06").unwrap();
        assert_eq!(
            (
                aug.input_usd_per_mtok,
                aug.cached_input_usd_per_mtok,
                aug.output_usd_per_mtok
            ),
            (2.5, Some(1.25), 10.0)
        );
        assert_eq!(p.paper_pricing_model(), Some(DEFAULT_PRICING_MODEL));
        assert!(p.price(DEFAULT_PRICING_MODEL).is_some());
    }

    #[test]
    fn cost_matches_hand_computation() {
        let p = Pricing::embedded().unwrap();
        let usage = Usage {
            prompt_tokens: 1_000,
            cached_prompt_tokens: 400,
            completion_tokens: 200,
            source: UsageSource::Reported,
        };
        // August 2024: 600 × 2.50 + 400 × 1.25 + 200 × 10.00 = 1500 + 500 + 2000 = 4000 µUSD.
        let aug = p.cost_usd("gpt-4o-2024-08-06", &usage).unwrap();
        assert!((aug - 0.004).abs() < 1e-12, "{aug}");
        // May 2024 has no cache discount: 1000 × 5 + 200 × 15 = 8000 µUSD.
        let may = p.cost_usd("gpt-4o-2024-05-13", &usage).unwrap();
        assert!((may - 0.008).abs() < 1e-12, "{may}");
        assert!(matches!(
            p.cost_usd("nope", &usage),
            Err(LlmError::UnknownPrice { .. })
        ));
    }

    #[test]
    fn rejects_bad_tables() {
        let bad = "[models.x]\ninput_usd_per_mtok = -1.0\noutput_usd_per_mtok = 1.0\n";
        assert!(Pricing::from_toml_str(bad, None).is_err());
        let bad_alias = "[aliases]\na = \"missing\"\n";
        assert!(Pricing::from_toml_str(bad_alias, None).is_err());
        assert!(Pricing::from_toml_str("models = 3", None).is_err());
    }
}

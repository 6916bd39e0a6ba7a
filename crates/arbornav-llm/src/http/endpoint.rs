//! State shared by every client of one endpoint in the process: the concurrency limit, the
//! requests/tokens-per-minute window, and the structured-output mode learned from the server.

use super::config::{EndpointLimits, StructuredMode};
use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, LazyLock, Mutex, PoisonError};
use std::time::Duration;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::time::Instant;

const WINDOW: Duration = Duration::from_secs(60);

#[derive(Debug)]
pub(crate) struct EndpointState {
    pub(crate) limits: EndpointLimits,
    semaphore: Arc<Semaphore>,
    window: Mutex<VecDeque<(Instant, u64)>>,
    learned_mode: Mutex<Option<StructuredMode>>,
}

static REGISTRY: LazyLock<Mutex<BTreeMap<String, Arc<EndpointState>>>> =
    LazyLock::new(|| Mutex::new(BTreeMap::new()));

/// The state of `base_url`, created with `limits` by its first client (later clients share it).
pub(crate) fn endpoint_state(base_url: &str, limits: &EndpointLimits) -> Arc<EndpointState> {
    let mut registry = REGISTRY.lock().unwrap_or_else(PoisonError::into_inner);
    registry
        .entry(base_url.to_owned())
        .or_insert_with(|| {
            Arc::new(EndpointState {
                limits: limits.clone(),
                semaphore: Arc::new(Semaphore::new(
                    limits.max_concurrency.clamp(1, Semaphore::MAX_PERMITS),
                )),
                window: Mutex::new(VecDeque::new()),
                learned_mode: Mutex::new(None),
            })
        })
        .clone()
}

impl EndpointState {
    pub(crate) fn learned_mode(&self) -> Option<StructuredMode> {
        *self
            .learned_mode
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Remembers the weakest mode learned so far (two concurrent refusals cannot upgrade it again).
    pub(crate) fn learn_mode(&self, mode: StructuredMode) {
        let mut learned = self
            .learned_mode
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        *learned = Some(learned.map_or(mode, |m| m.max(mode)));
    }

    /// Waits for a concurrency slot and for room in the per-minute window, then reserves `tokens`.
    pub(crate) async fn acquire(
        &self,
        tokens: u64,
    ) -> Result<OwnedSemaphorePermit, tokio::sync::AcquireError> {
        let permit = self.semaphore.clone().acquire_owned().await?;
        self.wait_for_window(tokens).await;
        Ok(permit)
    }

    async fn wait_for_window(&self, tokens: u64) {
        let (rpm, tpm) = (
            self.limits.requests_per_minute,
            self.limits.tokens_per_minute,
        );
        if rpm.is_none() && tpm.is_none() {
            return;
        }
        loop {
            let wait = {
                let mut window = self.window.lock().unwrap_or_else(PoisonError::into_inner);
                let now = Instant::now();
                while window
                    .front()
                    .is_some_and(|(t, _)| now.duration_since(*t) >= WINDOW)
                {
                    window.pop_front();
                }
                let used_tokens: u64 = window.iter().map(|(_, n)| *n).sum();
                let requests_ok = rpm.is_none_or(|r| (window.len() as u64) < u64::from(r));
                // A request larger than the whole budget is let through alone rather than never.
                let tokens_ok =
                    tpm.is_none_or(|t| window.is_empty() || used_tokens + tokens <= u64::from(t));
                if requests_ok && tokens_ok {
                    window.push_back((now, tokens));
                    return;
                }
                window.front().map_or(Duration::from_millis(10), |(t, _)| {
                    (*t + WINDOW).saturating_duration_since(now)
                })
            };
            tokio::time::sleep(wait.max(Duration::from_millis(1))).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(start_paused = true)]
    async fn requests_per_minute_window_delays_the_excess() {
        let limits = EndpointLimits {
            max_concurrency: 4,
            requests_per_minute: Some(2),
            tokens_per_minute: None,
        };
        let state = endpoint_state("test://rpm", &limits);
        let start = Instant::now();
        for _ in 0..3 {
            drop(state.acquire(1).await.unwrap());
        }
        // The third request waits for the first to leave the 60 s window.
        assert!(start.elapsed() >= WINDOW, "{:?}", start.elapsed());
    }

    #[tokio::test(start_paused = true)]
    async fn tokens_per_minute_window() {
        let limits = EndpointLimits {
            max_concurrency: 4,
            requests_per_minute: None,
            tokens_per_minute: Some(100),
        };
        let state = endpoint_state("test://tpm", &limits);
        let start = Instant::now();
        drop(state.acquire(60).await.unwrap());
        drop(state.acquire(40).await.unwrap());
        assert!(start.elapsed() < Duration::from_secs(1));
        drop(state.acquire(1).await.unwrap());
        assert!(start.elapsed() >= WINDOW);
        // Larger than the whole budget: goes through once the window is empty.
        drop(state.acquire(1_000).await.unwrap());
    }

    #[test]
    fn learned_mode_only_weakens() {
        let state = endpoint_state("test://learn", &EndpointLimits::default());
        state.learn_mode(StructuredMode::Text);
        state.learn_mode(StructuredMode::JsonObject);
        assert_eq!(state.learned_mode(), Some(StructuredMode::Text));
    }
}

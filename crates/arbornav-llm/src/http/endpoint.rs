//! State shared by every client of one endpoint in the process: the concurrency limit, the request
//! pacing (requests per minute, spread evenly), the tokens-per-minute window, and the structured-output
//! mode learned from the server.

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
    window: Mutex<Window>,
    learned_mode: Mutex<Option<StructuredMode>>,
}

/// What the rate limits have let through.
#[derive(Debug, Default)]
struct Window {
    /// Requests of the last 60 s with their token reservations (for the tokens-per-minute limit).
    recent: VecDeque<(Instant, u64)>,
    /// When the next request may start (GCRA's theoretical arrival time): requests are spaced
    /// `60 s / rpm` apart, because providers enforce a per-minute limit in per-second quanta and answer
    /// a minute's budget sent at once with 429.
    next_request_at: Option<Instant>,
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
                window: Mutex::new(Window::default()),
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

    /// Waits for a concurrency slot, for the request's turn in the pacing and for room in the tokens
    /// window, then reserves `tokens`.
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
                let mut guard = self.window.lock().unwrap_or_else(PoisonError::into_inner);
                let window = &mut *guard;
                let now = Instant::now();
                while window
                    .recent
                    .front()
                    .is_some_and(|(t, _)| now.duration_since(*t) >= WINDOW)
                {
                    window.recent.pop_front();
                }
                let used_tokens: u64 = window.recent.iter().map(|(_, n)| *n).sum();
                let request_wait = match (rpm, window.next_request_at) {
                    (Some(_), Some(at)) => at.saturating_duration_since(now),
                    _ => Duration::ZERO,
                };
                // A request larger than the whole budget is let through alone rather than never.
                let tokens_ok = tpm.is_none_or(|t| {
                    window.recent.is_empty() || used_tokens + tokens <= u64::from(t)
                });
                if request_wait.is_zero() && tokens_ok {
                    window.recent.push_back((now, tokens));
                    if let Some(r) = rpm {
                        // An idle endpoint earns no burst: the next slot is one interval from now.
                        window.next_request_at = Some(now + request_interval(r));
                    }
                    return;
                }
                if !request_wait.is_zero() {
                    request_wait
                } else {
                    window
                        .recent
                        .front()
                        .map_or(Duration::from_millis(10), |(t, _)| {
                            (*t + WINDOW).saturating_duration_since(now)
                        })
                }
            };
            tokio::time::sleep(wait.max(Duration::from_millis(1))).await;
        }
    }
}

/// The spacing of requests under a requests-per-minute limit: 60 s / rpm (a limit of 0 is taken as 1).
fn request_interval(rpm: u32) -> Duration {
    WINDOW / rpm.max(1)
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
    async fn requests_per_minute_are_spread_evenly_not_burst() {
        let limits = EndpointLimits {
            max_concurrency: 8,
            requests_per_minute: Some(60),
            tokens_per_minute: None,
        };
        let state = endpoint_state("test://rpm-even", &limits);
        let start = Instant::now();
        // Eight concurrent callers: each gets its own one-second slot, none two at once.
        let calls: Vec<_> = (0..8)
            .map(|_| {
                let state = state.clone();
                tokio::spawn(async move {
                    drop(state.acquire(1).await.unwrap());
                    Instant::now()
                })
            })
            .collect();
        let mut times = Vec::new();
        for c in calls {
            times.push(c.await.unwrap().duration_since(start));
        }
        times.sort();
        for pair in times.windows(2) {
            assert!(
                pair[1] - pair[0] >= Duration::from_millis(999),
                "requests {:?} apart: {times:?}",
                pair[1] - pair[0]
            );
        }
        assert!(times[7] < Duration::from_secs(8), "{times:?}");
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

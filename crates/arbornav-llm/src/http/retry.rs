//! Which failures are retried, and how long to wait before the next attempt.

use super::config::RetryPolicy;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::sync::Mutex;
use std::sync::PoisonError;
use std::time::{Duration, SystemTime};

/// Whether an HTTP status is worth retrying (before looking at the body): 408, 409, 429, 5xx.
pub(crate) fn is_retryable_status(status: u16) -> bool {
    matches!(status, 408 | 409 | 429) || (500..=599).contains(&status)
}

/// Parses a `Retry-After` value: delay-seconds (`"2"`, also fractional `"0.5"` as some proxies send) or
/// an HTTP date (RFC 9110). A date in the past means no wait.
pub(crate) fn parse_retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let value = value.trim();
    if let Ok(secs) = value.parse::<u64>() {
        return Some(Duration::from_secs(secs));
    }
    if let Ok(secs) = value.parse::<f64>()
        && secs.is_finite()
        && secs >= 0.0
    {
        return Some(Duration::from_secs_f64(secs.min(1e9)));
    }
    let when = httpdate::parse_http_date(value).ok()?;
    Some(when.duration_since(now).unwrap_or(Duration::ZERO))
}

/// Full-jitter exponential backoff with a seeded generator (deterministic runs).
#[derive(Debug)]
pub(crate) struct Backoff {
    rng: Mutex<ChaCha8Rng>,
}

impl Backoff {
    pub(crate) fn new(seed: u64) -> Self {
        Self {
            rng: Mutex::new(ChaCha8Rng::seed_from_u64(seed)),
        }
    }

    /// The wait before retry number `retry` (1-based): uniform in [0, min(max, base × 2^(retry-1))].
    pub(crate) fn delay(&self, policy: &RetryPolicy, retry: u32) -> Duration {
        let exp = 2f64.powi(i32::try_from(retry.saturating_sub(1).min(62)).unwrap_or(62));
        let ceiling =
            (policy.backoff_base.as_secs_f64() * exp).min(policy.backoff_max.as_secs_f64());
        let unit = {
            let mut rng = self.rng.lock().unwrap_or_else(PoisonError::into_inner);
            // 53 random bits → uniform in [0, 1).
            (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        };
        Duration::from_secs_f64((ceiling * unit).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retry_after_seconds_and_dates() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(1_000_000_000);
        assert_eq!(parse_retry_after("3", now), Some(Duration::from_secs(3)));
        assert_eq!(
            parse_retry_after(" 0.5 ", now),
            Some(Duration::from_millis(500))
        );
        let later = httpdate::fmt_http_date(now + Duration::from_secs(7));
        assert_eq!(parse_retry_after(&later, now), Some(Duration::from_secs(7)));
        let earlier = httpdate::fmt_http_date(now - Duration::from_secs(7));
        assert_eq!(parse_retry_after(&earlier, now), Some(Duration::ZERO));
        assert_eq!(parse_retry_after("soon", now), None);
        assert_eq!(parse_retry_after("-1", now), None);
    }

    #[test]
    fn full_jitter_stays_under_the_exponential_ceiling() {
        let policy = RetryPolicy {
            backoff_base: Duration::from_millis(100),
            backoff_max: Duration::from_millis(350),
            ..RetryPolicy::default()
        };
        let b = Backoff::new(1);
        for retry in 1..=10 {
            let ceiling = (100.0 * 2f64.powi(retry as i32 - 1)).min(350.0);
            for _ in 0..50 {
                assert!(b.delay(&policy, retry).as_secs_f64() * 1e3 <= ceiling + 1e-9);
            }
        }
        // Deterministic for a seed.
        let (a, c) = (Backoff::new(9), Backoff::new(9));
        assert_eq!(a.delay(&policy, 3), c.delay(&policy, 3));
        assert!(is_retryable_status(503) && is_retryable_status(429) && !is_retryable_status(400));
    }
}

//! One readable line per event: the recorder's `/log` timeline and `arbornav replay`'s printout.

use arbornav_trace::{Cognition, EpisodeEvent, LogLevel, TimedEvent};

/// How important a timeline line is.
pub(crate) fn level_of(event: &EpisodeEvent) -> LogLevel {
    match event {
        EpisodeEvent::LlmCall(c) if c.error.is_some() => LogLevel::Warning,
        EpisodeEvent::Executed { outcome, .. } if !outcome.is_success() => LogLevel::Warning,
        EpisodeEvent::Log { level, .. } => *level,
        _ => LogLevel::Info,
    }
}

fn ids<T: std::fmt::Display>(v: &[T]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A one-line description of an event, without its time.
pub fn describe_event(event: &EpisodeEvent) -> String {
    match event {
        EpisodeEvent::Started {
            task,
            method,
            seed,
            backend,
        } => format!(
            "started {} with {method} (seed {seed}, {} / {}): {}",
            task.name, backend.backend, backend.model, task.instruction
        ),
        EpisodeEvent::Observed { observation: o, .. } => {
            let mut s = format!(
                "observed step {}: {} object(s) known",
                o.step,
                o.objects.len()
            );
            if !o.new_objects.is_empty() {
                s.push_str(&format!(", new: {}", ids(&o.new_objects)));
            }
            if !o.revised_objects.is_empty() {
                s.push_str(&format!(", revised: {}", ids(&o.revised_objects)));
            }
            s
        }
        EpisodeEvent::LlmCall(c) => match (&c.response, &c.error) {
            (Some(r), _) => format!(
                "llm {}: {}+{} tokens, {:.2} s, ${:.4}",
                c.role,
                r.usage.prompt_tokens,
                r.usage.completion_tokens,
                r.latency.as_secs_f64(),
                c.cost_usd
            ),
            (None, Some(e)) => format!("llm {} failed: {e}", c.role),
            (None, None) => format!("llm {} gave no answer", c.role),
        },
        EpisodeEvent::Tree(t) => {
            format!(
                "tree ({}): {} node(s), selected [{}]",
                t.reason,
                t.nodes.len(),
                ids(&t.selected)
            )
        }
        EpisodeEvent::Advice(a) => format!(
            "advisor after step {}: {} → {}{}",
            a.step,
            cognition_name(a.cognition),
            if a.replan { "replan" } else { "continue" },
            if a.suggestion.is_empty() {
                String::new()
            } else {
                format!(" ({})", a.suggestion)
            }
        ),
        EpisodeEvent::Arborist(e) => format!(
            "arborist: pruned [{}], added {} branch(es), rejected {}",
            ids(&e.prune),
            e.add.len(),
            e.rejected.len()
        ),
        EpisodeEvent::Replanned { step, reason } => {
            format!("replanned after step {step}: {reason}")
        }
        EpisodeEvent::Executed {
            step,
            primitive,
            outcome,
            ..
        } => match outcome.failure {
            None => format!("step {step} {primitive}: ok, {}", outcome.detail),
            Some(f) => format!("step {step} {primitive}: FAILED ({f}), {}", outcome.detail),
        },
        EpisodeEvent::Motion { step, frames } => {
            let span = match (frames.first(), frames.last()) {
                (Some(a), Some(b)) => b.time_s - a.time_s,
                _ => 0.0,
            };
            if frames.len() > 1 && span > 0.0 {
                format!(
                    "motion of step {step}: {} frame(s) over {span:.2} s ({:.0} Hz)",
                    frames.len(),
                    (frames.len() - 1) as f64 / span
                )
            } else {
                format!("motion of step {step}: {} frame(s)", frames.len())
            }
        }
        EpisodeEvent::Log { level, message } => format!("[{}] {message}", level_name(*level)),
        EpisodeEvent::Finished(s) => format!(
            "finished: {} after {} primitive(s), {} replan(s), ${:.4}: {}",
            if s.success { "SUCCESS" } else { "failure" },
            s.plan_length,
            s.replans,
            s.cost_usd,
            s.end_reason
        ),
    }
}

fn cognition_name(c: Cognition) -> &'static str {
    match c {
        Cognition::Failure => "failure",
        Cognition::NewObject => "new object",
        Cognition::Revaluation => "revaluation",
        Cognition::None => "nothing new",
    }
}

pub(crate) fn level_name(level: LogLevel) -> &'static str {
    match level {
        LogLevel::Debug => "debug",
        LogLevel::Info => "info",
        LogLevel::Warning => "warning",
        LogLevel::Error => "error",
    }
}

/// `describe_event` with the simulated time in front.
pub fn timeline_line(event: &TimedEvent) -> String {
    format!("{:>8.2} s  {}", event.time_s, describe_event(&event.event))
}

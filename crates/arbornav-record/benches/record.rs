//! Recording overhead per episode: the synthetic 43-event trace of the tests, written to a new MCAP file
//! (create + every event + finish), and read back.
//!
//! `cargo bench -p arbornav-record --bench record` (or `--profile dev` for a quick number).

#![allow(clippy::unwrap_used)] // a benchmark, not library code

#[path = "../tests/common/mod.rs"]
mod common;

use arbornav_record::{McapRecorder, read_episode};
use arbornav_trace::{EpisodeEvent, EventSink};
use criterion::{Criterion, criterion_group, criterion_main};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let trace = common::trace();
    let meta = common::meta();
    let path = common::scratch("bench");
    let mut g = c.benchmark_group(format!("episode of {} events", trace.len()));
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    g.bench_function("record", |b| {
        b.iter(|| {
            let _ = std::fs::remove_file(&path);
            let mut rec = McapRecorder::create(&path, &meta).unwrap();
            for e in &trace {
                rec.on_event(e);
            }
            rec.finish().unwrap()
        })
    });
    g.bench_function("create + finish, no events", |b| {
        b.iter(|| {
            let _ = std::fs::remove_file(&path);
            McapRecorder::create(&path, &meta)
                .unwrap()
                .finish()
                .unwrap()
        })
    });
    g.bench_function("events only, no flush (recorder kept open)", |b| {
        let _ = std::fs::remove_file(&path);
        let mut rec = McapRecorder::create(&path, &meta).unwrap();
        let no_flush: Vec<_> = trace
            .iter()
            .filter(|e| {
                !matches!(
                    e.event,
                    EpisodeEvent::Started { .. }
                        | EpisodeEvent::LlmCall(_)
                        | EpisodeEvent::Executed { .. }
                        | EpisodeEvent::Finished(_)
                )
            })
            .cloned()
            .collect();
        b.iter(|| {
            for e in &no_flush {
                rec.on_event(e);
            }
        });
        rec.finish().unwrap();
    });
    // Leave a complete file for the read benchmark.
    let _ = std::fs::remove_file(&path);
    let mut rec = McapRecorder::create(&path, &meta).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    rec.finish().unwrap();
    g.bench_function("read_episode", |b| b.iter(|| read_episode(&path).unwrap()));
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);

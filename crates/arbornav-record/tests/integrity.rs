//! What a damaged recording is: complete, only its index cut (every message there), truncated inside
//! its data, or corrupt. Files are cut and damaged by hand at the places MCAP's layout defines.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_record::{Integrity, McapRecorder, RecordError, read_episode, read_episode_bytes};
use arbornav_trace::{EventSink, TimedEvent};
use common::*;

const MAGIC_LEN: usize = 8;
/// opcode (1) + length (8) + summary_start (8) + summary_offset_start (8) + summary_crc (4).
const FOOTER_LEN: usize = 29;

fn recorded_bytes(name: &str) -> (Vec<u8>, Vec<TimedEvent>) {
    let path = scratch(name);
    let trace = trace();
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    (bytes, trace)
}

/// Where the summary section starts (from the footer), i.e. just after the data end record.
fn summary_start(bytes: &[u8]) -> usize {
    let footer = bytes.len() - MAGIC_LEN - FOOTER_LEN;
    assert_eq!(bytes[footer], 0x02, "footer opcode");
    u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize
}

/// (offset, opcode, record length) of every record of the data section.
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut at = MAGIC_LEN;
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, opcode, len));
        if opcode == 0x0F {
            break; // data end
        }
        at += 9 + len;
    }
    out
}

#[test]
fn a_complete_file_is_complete() {
    let (bytes, trace) = recorded_bytes("integrity-complete");
    let ep = read_episode_bytes(&bytes, "x.mcap").unwrap();
    assert_eq!(ep.integrity, Integrity::Complete);
    assert!(!ep.truncated);
    assert_eq!(ep.events, trace);
}

#[test]
fn a_file_cut_inside_its_index_or_footer_has_every_message() {
    let (bytes, trace) = recorded_bytes("integrity-index");
    let start = summary_start(&bytes);
    assert!(start > 0 && start < bytes.len());
    // Missing only the last byte of the closing magic; inside the footer; inside the summary.
    for cut in [bytes.len() - 1, bytes.len() - MAGIC_LEN - 5, start + 7] {
        let ep = read_episode_bytes(&bytes[..cut], "x.mcap").unwrap();
        assert_eq!(
            ep.integrity,
            Integrity::IndexIncomplete,
            "cut at {cut} of {}: {:?}",
            bytes.len(),
            ep.notes
        );
        assert!(!ep.truncated, "every message is there");
        assert_eq!(ep.events, trace);
        assert!(ep.summary.is_some());
        let timeline = ep.timeline().join("\n");
        assert!(!timeline.contains("truncated"), "{timeline}");
        assert!(timeline.contains("index is incomplete"), "{timeline}");
    }
}

#[test]
fn a_file_cut_inside_its_data_is_truncated() {
    let (bytes, trace) = recorded_bytes("integrity-cut");
    let data_end = records(&bytes).last().unwrap().0;
    for cut in [bytes.len() / 2, data_end + 3] {
        let ep = read_episode_bytes(&bytes[..cut], "x.mcap").unwrap();
        assert_eq!(
            ep.integrity,
            Integrity::Truncated,
            "cut at {cut}: {:?}",
            ep.notes
        );
        assert!(ep.truncated);
        assert!(ep.events.len() <= trace.len());
        assert!(ep.timeline().join("\n").contains("truncated"));
    }
}

#[test]
fn a_damaged_chunk_in_a_complete_file_is_corrupt_not_truncated() {
    let (bytes, _) = recorded_bytes("integrity-corrupt");
    let chunks: Vec<_> = records(&bytes)
        .into_iter()
        .filter(|(_, opcode, _)| *opcode == 0x06)
        .collect();
    assert!(chunks.len() > 2);
    // The last byte of a chunk in the middle lies in its compressed records.
    let (at, _, len) = chunks[chunks.len() / 2];
    let mut damaged = bytes.clone();
    damaged[at + 9 + len - 1] ^= 0x5a;
    let ep = read_episode_bytes(&damaged, "x.mcap").unwrap();
    assert_eq!(ep.integrity, Integrity::Corrupt, "{:?}", ep.notes);
    assert!(ep.truncated, "the events after the damage are missing");
    let timeline = ep.timeline().join("\n");
    assert!(timeline.contains("corrupt"), "{timeline}");
    assert!(!timeline.contains("truncated"), "{timeline}");
}

#[test]
fn a_folder_is_reported_once_with_its_os_reason() {
    let dir = std::env::temp_dir();
    let e = read_episode(&dir).unwrap_err();
    assert!(matches!(e, RecordError::Io { .. }), "{e}");
    let text = e.to_string();
    assert_eq!(text.matches("os error").count(), 1, "{text}");
    // The reason is in the message, not again in a source that a context chain would print.
    assert!(std::error::Error::source(&e).is_none(), "{text}");
}

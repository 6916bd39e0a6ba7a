//! Inputs that the fuzz targets (`fuzz/`, run by `scripts/fuzz.sh`) found to break a reader, kept as
//! tests in the shape of their cause.

#![allow(clippy::unwrap_used)]

use arbornav_record::{read_episode_bytes, read_messages};
use mcap::records::MessageHeader;
use std::collections::BTreeMap;

/// One schema, channel and message in an uncompressed chunk without CRCs (both allowed by MCAP).
fn plain_file() -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
    let channel = w
        .add_channel(schema, "/t", "json", &BTreeMap::new())
        .unwrap();
    let header = MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 1,
        publish_time: 1,
    };
    w.write_to_known_channel(&header, b"{}").unwrap();
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// `mcap_reader` (after 4262 runs): a record in an uncompressed chunk claiming more bytes than the chunk
/// holds. mcap 0.26's reader subtracted its length from the chunk's remaining size unchecked: an overflow
/// panic in a debug build. The chunk is now refused as damaged, and nothing in it is read.
#[test]
fn a_record_longer_than_its_uncompressed_chunk_is_damage_not_a_panic() {
    let good = plain_file();
    assert_eq!(read_messages(&good, "plain.mcap").unwrap().len(), 1);

    // The schema record (opcode 0x03; body: id 2 + name 4+1 + encoding 4+10 + data 4+2 = 27 bytes) first
    // appears inside the chunk; it then claims every byte to the end of the file: more than the chunk
    // holds, but there to be read.
    let needle: Vec<u8> = [&[0x03u8][..], &27u64.to_le_bytes()].concat();
    let at = good
        .windows(needle.len())
        .position(|w| w == needle)
        .unwrap();
    let mut bad = good.clone();
    let to_end = (good.len() - at - needle.len()) as u64;
    bad[at + 1..at + 9].copy_from_slice(&to_end.to_le_bytes());

    let messages = read_messages(&bad, "bad.mcap").unwrap();
    assert!(messages.is_empty(), "{messages:?}");
    // No arbornav metadata in this file: an error, which says where reading stopped and why.
    let err = read_episode_bytes(&bad, "bad.mcap")
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.mcap"), "{err}");
}

/// `mcap_reader`, against a first version of the fix that read compressed chunks with mcap's own chunk
/// reader: a record in a zstd chunk claims a length far beyond the chunk, and that reader reserved it
/// (the process aborted out of memory). Chunks are now decompressed into at most their header's size.
#[test]
fn a_compressed_chunk_is_read_within_its_stated_size() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/fuzz-zstd-chunk-record-claims-too-much.mcap"
    );
    let bytes = std::fs::read(path).unwrap();
    let _ = read_messages(&bytes, path);
    match read_episode_bytes(&bytes, path) {
        Ok(episode) => assert!(!episode.integrity.data_complete(), "{:?}", episode.notes),
        Err(e) => assert!(e.to_string().contains(path), "{e}"),
    }
}

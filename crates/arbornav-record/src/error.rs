//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong recording or reading an episode file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// Recordings are never overwritten: an existing file is someone's data.
    #[error("recording file {path} already exists (recordings are never overwritten)")]
    FileExists { path: PathBuf },
    /// The file (or its folder) could not be created or read. The OS error is part of the message,
    /// not a separate source, so that a chain of contexts prints it once.
    #[error("cannot {action} {path}: {error}")]
    Io {
        action: &'static str,
        path: PathBuf,
        error: std::io::Error,
    },
    /// The MCAP writer failed (writing metadata, an attachment, flushing, closing).
    #[error("MCAP writer failed to {action} {path}: {error}")]
    Writer {
        action: &'static str,
        path: PathBuf,
        error: foxglove::FoxgloveError,
    },
    /// A message could not be turned into JSON.
    #[error("cannot encode a message for topic {topic}: {error}")]
    Encode {
        topic: &'static str,
        error: serde_json::Error,
    },
    /// Errors happened while events were being recorded; the file may lack some messages.
    #[error("{count} error(s) while recording {path}; the first: {first}")]
    Recording {
        path: PathBuf,
        count: usize,
        first: String,
    },
    /// `finish` was called again after it had failed.
    #[error("recording {path} already finished with an error: {message}")]
    AlreadyFailed { path: PathBuf, message: String },
    /// The bytes are not an MCAP file at all.
    #[error("{path} is not an MCAP file: {reason}")]
    NotMcap { path: PathBuf, reason: String },
    /// An MCAP file, but not an arbornav episode (no `arbornav` metadata, or unreadable metadata).
    #[error("{path} is not an arbornav episode recording: {reason}")]
    NotAnEpisode { path: PathBuf, reason: String },
}

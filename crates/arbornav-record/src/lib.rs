//! arbornav-record (in progress)

//! arbornav-sim (in progress)

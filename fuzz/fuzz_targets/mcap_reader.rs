#![no_main]
//! See `arbornav_fuzz::mcap_reader`.

libfuzzer_sys::fuzz_target!(
    init: arbornav_fuzz::init(),
    |data: &[u8]| arbornav_fuzz::mcap_reader(data)
);

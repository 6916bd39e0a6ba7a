#![no_main]
//! See `arbornav_fuzz::scenario`.

libfuzzer_sys::fuzz_target!(
    init: arbornav_fuzz::init(),
    |data: &[u8]| arbornav_fuzz::scenario(data)
);

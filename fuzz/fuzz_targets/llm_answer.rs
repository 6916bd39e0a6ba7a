#![no_main]
//! See `arbornav_fuzz::llm_answer`.

libfuzzer_sys::fuzz_target!(
    init: arbornav_fuzz::init(),
    |data: &[u8]| arbornav_fuzz::llm_answer(data)
);

#![no_main]
//! See `arbornav_fuzz::planner_answers`.

libfuzzer_sys::fuzz_target!(
    init: arbornav_fuzz::init(),
    |data: &[u8]| arbornav_fuzz::planner_answers(data)
);

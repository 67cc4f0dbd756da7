//! A checkpoint or shard of arbitrary bytes: parsing it returns a film or an error, never
//! panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = wavepath::film::file::FilmState::from_exr_bytes(data);
});

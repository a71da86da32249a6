//! The PLY reader must return a cloud or an error for any bytes, never panic or hang.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = imlove::io::ply::read_ply_from(std::io::Cursor::new(data), std::path::Path::new("fuzz.ply"));
});

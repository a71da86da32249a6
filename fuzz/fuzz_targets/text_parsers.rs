//! The sequence readers' text parsers (pose/gt 4x4 files, TUM ground truth, .npy headers) must
//! return a value or an error for any input.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = imlove::io::npy::decode::<f32>(data);
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(m) = imlove::io::matrix::parse_matrix4(text) {
            let _ = imlove::geometry::se3::rigid_from_matrix(&m, 1e-2);
        }
        let _ = imlove::io::sequence::tum::parse_groundtruth(text, std::path::Path::new("groundtruth.txt"));
        let _ = imlove::io::sequence::parse_intrinsics(text);
    }
});

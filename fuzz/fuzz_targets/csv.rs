//! The photon CSV reader: any bytes give photons or an error naming the file, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.csv");
    match vbspc::io::table::parse_photons(path, data) {
        Ok(p) => assert!(!p.is_empty() && p.t.iter().chain(&p.range).all(|x| x.is_finite())),
        Err(e) => assert!(e.to_string().contains("fuzz.csv"), "{e}"),
    }
});

//! The study spec (TOML) reader: any text gives a spec or an error naming the file, quickly.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.toml");
    match vbspc::jobs::study::Spec::parse(path, text) {
        Ok(spec) => assert!(spec.points() >= 1),
        Err(e) => assert!(e.to_string().contains("fuzz.toml"), "{e}"),
    }
});

//! The CRD reader: any bytes parse or give an error naming the file; streaming agrees with the
//! whole read; rewriting the flags changes exactly the flags.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use vbspc::io::crd;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.frd");
    let text = String::from_utf8_lossy(data);
    for lenient in [false, true] {
        let whole = crd::parse(path, &text, lenient);
        let mut passes = Vec::new();
        let streamed = crd::stream(path, data, lenient, |p, _| {
            passes.push(p);
            Ok(())
        });
        match (&whole, streamed) {
            (Ok((file, w)), Ok(ws)) => assert_eq!((&file.passes, *w), (&passes, ws)),
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string());
                assert!(a.to_string().contains("fuzz.frd"), "{a}");
            }
            (a, b) => panic!("whole read {a:?}, streamed {b:?}"),
        }
        if lenient {
            continue;
        }
        let Ok((file, _)) = whole else { continue };
        let flags: Vec<u8> = file
            .passes
            .iter()
            .flat_map(|p| p.flag.iter().map(|f| 3 - f.min(&2).max(&1)))
            .collect();
        let out =
            crd::rewrite_flags(path, &text, &flags).expect("a strict parse's records rewrite");
        assert_eq!(out.len(), text.len());
        let (again, _) = crd::parse(path, &out, false).expect("a rewritten file parses");
        let got: Vec<u8> = again.passes.iter().flat_map(|p| p.flag.clone()).collect();
        assert_eq!(got, flags);
    }
});

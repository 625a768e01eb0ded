use super::*;
use proptest::prelude::*;

fn short_table1(seed: u64) -> vbspc::sim::Simulation {
    simulate(&Scenario {
        seed,
        duration: 6.0,
        ..Scenario::preset("table1").unwrap()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn labels_do_not_depend_on_row_order(seed in 0u64..1000, shuffle in any::<u64>()) {
        let sim = short_table1(seed);
        let n = sim.photons.len();
        let mut next = lcg(shuffle);
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            order.swap(i, next(i as u64 + 1) as usize);
        }
        let permuted = Photons {
            t: order.iter().map(|&i| sim.photons.t[i]).collect(),
            range: order.iter().map(|&i| sim.photons.range[i]).collect(),
        };
        let cfg = Config::default();
        let a = extract(&sim.photons, &cfg, &CpuVote).unwrap().labels;
        let b = extract(&permuted, &cfg, &CpuVote).unwrap().labels;
        for (k, &i) in order.iter().enumerate() {
            prop_assert_eq!(b[k], a[i]);
        }
    }

    #[test]
    #[ignore = "needs a GPU adapter; scripts/test includes it where a Vulkan driver is"]
    fn gpu_votes_equal_cpu_votes_on_random_photon_sets(seed in any::<u64>(), n in 2usize..600) {
        let gpu = gpu();
        let (params, input) = random_input(seed, n);
        prop_assert_eq!(gpu.vote(&params, &input).unwrap(), CpuVote.vote(&params, &input).unwrap());
    }

    #[test]
    fn crd_flags_written_are_the_flags_read(flags in proptest::collection::vec(1u8..=2, 728)) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/7080_lageos1_crd_20071202_16_00.frd");
        let text = std::fs::read_to_string(&path).unwrap();
        let (before, _) = vbspc::io::crd::parse(&path, &text, false).unwrap();
        let out = vbspc::io::crd::rewrite_flags(&path, &text, &flags).unwrap();
        let (after, _) = vbspc::io::crd::parse(&path, &out, false).unwrap();
        let p = &after.passes[0];
        prop_assert_eq!(&p.flag, &flags);
        prop_assert_eq!(&p.t, &before.passes[0].t);
        prop_assert_eq!(&p.range, &before.passes[0].range);
    }
}

proptest! {
    // Parsing is cheap: many cases, as a stand-in for a fuzzer (see docs/reliability.md).
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn parsers_never_panic_on_mutated_or_arbitrary_input(
        junk in proptest::collection::vec(any::<u8>(), 0..300),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..12),
    ) {
        let crd = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/crd/beaconc_20070511.frd");
        let mut real = std::fs::read(&crd).unwrap()[..3000].to_vec();
        for (at, b) in &edits {
            let n = real.len();
            real[at % n] = *b;
        }
        let csv = b"t,range,truth\n0.02,12.5,0\n0.04,13.25,1\n".to_vec();
        let d = scratch("parsers");
        for bytes in [&junk, &real, &[csv, junk.clone()].concat()] {
            let text = String::from_utf8_lossy(bytes);
            for lenient in [false, true] {
                let _ = vbspc::io::crd::parse(&crd, &text, lenient);
            }
            let _ = Scenario::from_toml(Path::new("fuzz.toml"), &text);
            let file = d.join("in.csv");
            std::fs::write(&file, bytes).unwrap();
            let _ = vbspc::io::table::read_photons(&file);
            let _ = vbspc::io::table::read_targets(&file, "truth");
        }
    }

}

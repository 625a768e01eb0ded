//! An input longer than one pass can be, cut into passes at its longest gaps.
//!
//! A window quantises a pass's epochs in 2048 steps a window, as 32-bit integers, so a pass
//! can last at most `MAX_WINDOWS` of its first windows (70 minutes at 2 kHz). A longer input
//! (a station's hours on a GNSS target, a whole night in one table) is cut at its longest gap
//! between epochs, and each side again until every part fits; a part with no gap left is cut
//! in halves of time. No track is followed across a cut: each part is searched on its own.

/// The longest pass, in first windows, that a window's time quantisation holds (2^30 of its
/// 2048 steps a window).
pub(crate) const MAX_WINDOWS: f64 = (1u64 << 19) as f64;

/// The parts of the sorted epochs `t` (as index ranges) that each last at most `longest`
/// seconds: cut at the longest gap, recursively; without a gap, at the middle epoch.
pub(crate) fn parts(t: &[f64], longest: f64) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut todo: Vec<std::ops::Range<usize>> = Vec::new();
    todo.push(0..t.len());
    while let Some(r) = todo.pop() {
        if r.len() < 2 || t[r.end - 1] - t[r.start] <= longest {
            out.push(r);
            continue;
        }
        // The longest gap (the first of equals); where epochs are evenly spaced it is as good
        // a place as any, and the middle is better.
        let (k, gap) = (r.start..r.end - 1).map(|i| (i + 1, t[i + 1] - t[i])).fold(
            (r.start + 1, f64::MIN),
            |b, c| if c.1 > b.1 { c } else { b },
        );
        let typical = (t[r.end - 1] - t[r.start]) / (r.len() - 1) as f64;
        let cut = if gap > 2.0 * typical {
            k
        } else {
            let mid = 0.5 * (t[r.start] + t[r.end - 1]);
            r.start + t[r.clone()].partition_point(|&x| x < mid).max(1)
        };
        todo.push(cut..r.end);
        todo.push(r.start..cut);
    }
    out.sort_by_key(|r| r.start);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_input_is_cut_at_its_gaps_until_every_part_fits() {
        // Three bursts of 100 s, 1000 s apart.
        let t: Vec<f64> = [0.0, 1100.0, 2200.0]
            .iter()
            .flat_map(|&a| (0..100).map(move |k| a + k as f64))
            .collect();
        let whole = parts(&t, 5000.0);
        assert_eq!((whole.len(), whole[0].clone()), (1, 0..300));
        // The gaps are equal: the first is cut, and the rest fits.
        assert_eq!(parts(&t, 1500.0), vec![0..100, 100..300]);
        assert_eq!(parts(&t, 500.0), vec![0..100, 100..200, 200..300]);
        // No gap: halves of time.
        let even: Vec<f64> = (0..1000).map(f64::from).collect();
        let p = parts(&even, 300.0);
        assert!(p.iter().all(|r| even[r.end - 1] - even[r.start] <= 300.0));
        assert_eq!(p.iter().map(|r| r.len()).sum::<usize>(), 1000);
    }
}

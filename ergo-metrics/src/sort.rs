//! Sorting finite `f64` values fast: an LSD radix sort on the order-preserving bit pattern
//! (11-bit digits, passes whose digit is constant skipped), the comparison sort for short data.

/// Below this length the standard unstable sort is faster.
const RADIX_MIN_LEN: usize = 512;
const BITS: u32 = 11;
const BUCKETS: usize = 1 << BITS;
const MASK: u64 = (BUCKETS as u64) - 1;

/// Maps a float to a `u64` whose unsigned order is the float's total order.
fn key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

fn unkey(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// A sorted copy of `values` (ordered as `f64::total_cmp`).
pub(crate) fn sorted(values: &[f64]) -> Vec<f64> {
    if values.len() < RADIX_MIN_LEN {
        let mut s = values.to_vec();
        s.sort_unstable_by(f64::total_cmp);
        return s;
    }
    let mut a: Vec<u64> = values.iter().map(|&v| key(v)).collect();
    let mut b = vec![0u64; a.len()];
    let passes = 64u32.div_ceil(BITS);
    // All digit histograms in one read of the data.
    let mut hist = vec![[0usize; BUCKETS]; passes as usize];
    for &k in &a {
        for (p, h) in hist.iter_mut().enumerate() {
            h[((k >> (p as u32 * BITS)) & MASK) as usize] += 1;
        }
    }
    for (p, h) in hist.iter_mut().enumerate() {
        if h.contains(&a.len()) {
            continue; // every key has the same digit here
        }
        let mut sum = 0;
        for c in h.iter_mut() {
            let n = *c;
            *c = sum;
            sum += n;
        }
        let shift = p as u32 * BITS;
        for &k in &a {
            let d = ((k >> shift) & MASK) as usize;
            b[h[d]] = k;
            h[d] += 1;
        }
        std::mem::swap(&mut a, &mut b);
    }
    a.into_iter().map(unkey).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn radix_sort_equals_comparison_sort(v in prop::collection::vec(
            prop_oneof![any::<f64>().prop_filter("finite", |x| x.is_finite()), -3.0f64..3.0, Just(0.0), Just(-0.0)],
            0..3000,
        )) {
            let mut want = v.clone();
            want.sort_by(f64::total_cmp);
            let got = sorted(&v);
            prop_assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                prop_assert_eq!(g.to_bits(), w.to_bits());
            }
        }
    }
}

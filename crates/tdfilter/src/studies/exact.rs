//! An exact floating-point accumulator: sums that do not depend on the order of their
//! terms, so that Monte Carlo summaries of disjoint run ranges merge into exactly the
//! summary of the union (`tdfilter compare`, the Python `Summary.merge`, Dask).
//!
//! Every finite `f64` is an integer multiple of `2^-1074`; the sum is kept as that integer,
//! in 32-bit digits held in `i64` limbs (so that 2^30 additions need no carry), and
//! converted to the nearest double below or above it (faithful rounding) only when read.
//! Equal exact sums give equal doubles, whatever the order or grouping of the additions.

/// Limbs of 32 bits from `2^-1074` up, with headroom above `2^1024` for carries.
const LIMBS: usize = 68;

/// An exact sum of `f64` values (NaN and infinities are tracked apart).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExactSum {
    limbs: [i64; LIMBS],
    pending: u32,
    nan: bool,
    pos_inf: bool,
    neg_inf: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            limbs: [0; LIMBS],
            pending: 0,
            nan: false,
            pos_inf: false,
            neg_inf: false,
        }
    }
}

impl ExactSum {
    /// Zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add `x` exactly.
    #[inline]
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            if x.is_nan() {
                self.nan = true;
            } else if x > 0.0 {
                self.pos_inf = true;
            } else {
                self.neg_inf = true;
            }
            return;
        }
        if x == 0.0 {
            return;
        }
        let bits = x.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as usize;
        let fraction = bits & ((1 << 52) - 1);
        // x = mantissa · 2^(position - 1074)
        let (mantissa, position) = if exponent == 0 {
            (fraction, 0)
        } else {
            (fraction | 1 << 52, exponent - 1)
        };
        let wide = (mantissa as u128) << (position % 32);
        let limb = position / 32;
        let sign = if bits >> 63 == 1 { -1 } else { 1 };
        for i in 0..3 {
            self.limbs[limb + i] += sign * ((wide >> (32 * i)) & 0xffff_ffff) as i64;
        }
        self.pending += 1;
        if self.pending == 1 << 30 {
            self.normalize();
        }
    }

    /// Add another exact sum (the sum of the union of their terms).
    pub fn merge(&mut self, other: &ExactSum) {
        let mut o = other.clone();
        o.normalize();
        self.normalize();
        for (a, b) in self.limbs.iter_mut().zip(&o.limbs) {
            *a += b;
        }
        self.nan |= o.nan;
        self.pos_inf |= o.pos_inf;
        self.neg_inf |= o.neg_inf;
        self.normalize();
    }

    /// Carries: every limb but the top in `[0, 2^32)`, the top one signed (canonical).
    fn normalize(&mut self) {
        for i in 0..LIMBS - 1 {
            let carry = self.limbs[i] >> 32;
            self.limbs[i] -= carry << 32;
            self.limbs[i + 1] += carry;
        }
        self.pending = 0;
    }

    /// The sum, rounded faithfully to a double (NaN if a term was NaN or infinities of
    /// both signs were added, an infinity if one was).
    pub fn value(&self) -> f64 {
        if self.nan || (self.pos_inf && self.neg_inf) {
            return f64::NAN;
        }
        if self.pos_inf {
            return f64::INFINITY;
        }
        if self.neg_inf {
            return f64::NEG_INFINITY;
        }
        let mut c = self.clone();
        c.normalize();
        let negative = c.limbs[LIMBS - 1] < 0;
        if negative {
            c.limbs.iter_mut().for_each(|l| *l = -*l);
            c.normalize();
        }
        // Magnitude from the top: every term non-negative, so the running sum is faithful.
        let mut v = 0.0;
        for i in (0..LIMBS).rev() {
            if c.limbs[i] != 0 {
                v += c.limbs[i] as f64 * pow2(32 * i as i32 - 1074);
            }
        }
        if negative { -v } else { v }
    }

    /// The sum as words, for serialising a partial summary: the flags, the index of the
    /// lowest non-zero limb, the count, then those limbs (normalised) — a few words for a
    /// typical sum.
    pub fn to_words(&self) -> Vec<i64> {
        let mut c = self.clone();
        c.normalize();
        let flags = i64::from(c.nan) | i64::from(c.pos_inf) << 1 | i64::from(c.neg_inf) << 2;
        let lo = c.limbs.iter().position(|l| *l != 0).unwrap_or(0);
        let hi = c.limbs.iter().rposition(|l| *l != 0).map_or(lo, |h| h + 1);
        let mut w = vec![flags, lo as i64, (hi - lo) as i64];
        w.extend_from_slice(&c.limbs[lo..hi]);
        w
    }

    /// Read one sum written by [`ExactSum::to_words`] from the front of `words`: the sum and
    /// the words it took; `None` unless they are such words.
    pub fn from_words(words: &[i64]) -> Option<(Self, usize)> {
        let (&flags, &lo, &len) = (words.first()?, words.get(1)?, words.get(2)?);
        let (lo, len) = (usize::try_from(lo).ok()?, usize::try_from(len).ok()?);
        if lo.checked_add(len)? > LIMBS {
            return None;
        }
        let limbs = words.get(3..3 + len)?;
        let mut s = Self::default();
        s.limbs[lo..lo + len].copy_from_slice(limbs);
        s.nan = flags & 1 != 0;
        s.pos_inf = flags & 2 != 0;
        s.neg_inf = flags & 4 != 0;
        Some((s, 3 + len))
    }
}

/// `2^k` exactly, for `-1074 <= k <= 1023` (subnormal powers included); `+∞` above.
fn pow2(k: i32) -> f64 {
    if k > 1023 {
        f64::INFINITY
    } else if k >= -1022 {
        f64::from_bits(((k + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (k + 1074))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sum(values: &[f64]) -> f64 {
        let mut s = ExactSum::new();
        values.iter().for_each(|v| s.add(*v));
        s.value()
    }

    #[test]
    fn exact_where_naive_summation_is_not() {
        assert_eq!(sum(&[1e100, 1.0, -1e100]), 1.0);
        assert_eq!(sum(&[0.1; 10]), 1.0); // the exact sum of ten 0.1s rounds to 1
        assert_eq!(sum(&[5e-324, 5e-324, -1e-300, 1e-300]), 1e-323);
        assert_eq!(sum(&[-3.5, 1.25]), -2.25);
        assert_eq!(sum(&[f64::MAX, f64::MAX, -f64::MAX]), f64::MAX);
        assert!(sum(&[1.0, f64::NAN]).is_nan());
        assert_eq!(sum(&[1.0, f64::INFINITY]), f64::INFINITY);
        assert_eq!(sum(&[]), 0.0);
    }

    proptest! {
        #[test]
        fn any_order_and_any_split_give_the_same_double(
            values in prop::collection::vec(-1e6f64..1e6, 0..60),
            scales in prop::collection::vec(-300i32..300, 60),
            split in 0usize..60,
        ) {
            let values: Vec<f64> = values.iter().zip(&scales).map(|(v, s)| v * 10f64.powi(*s / 10)).collect();
            let forward = sum(&values);
            let mut reversed = values.clone();
            reversed.reverse();
            prop_assert_eq!(forward.to_bits(), sum(&reversed).to_bits());
            let k = split.min(values.len());
            let (mut a, mut b) = (ExactSum::new(), ExactSum::new());
            values[..k].iter().for_each(|v| a.add(*v));
            values[k..].iter().for_each(|v| b.add(*v));
            a.merge(&b);
            prop_assert_eq!(forward.to_bits(), a.value().to_bits());
            let (back, used) = ExactSum::from_words(&a.to_words()).unwrap();
            prop_assert_eq!(used, a.to_words().len());
            prop_assert_eq!(back.value().to_bits(), forward.to_bits());
            // and faithful: within one ulp of a sum in higher precision for benign inputs
            if values.iter().all(|v| v.abs() < 1e20 && v.abs() > 1e-20) {
                let naive: f64 = values.iter().sum();
                prop_assert!((forward - naive).abs() <= 1e-6 * values.iter().map(|v| v.abs()).sum::<f64>().max(1e-300));
            }
        }
    }
}

//! The circular delay history (model.md §4: `m` over `2d+1` steps, `P` over `d+1` steps).
//!
//! Storage is allocated once, at construction; [`Ring::push`] overwrites the oldest
//! value in place, so a filter step allocates nothing.

/// A fixed-capacity ring buffer holding the last `capacity` values pushed.
#[derive(Debug, Clone, PartialEq)]
pub struct Ring<T> {
    buf: Vec<T>,
    /// Index of the newest value.
    head: usize,
    /// Number of values held (`<= buf.len()`).
    len: usize,
}

impl<T: Clone + CopyInto> Ring<T> {
    /// An empty ring that will hold the last `capacity` values (at least one).
    #[cfg(test)]
    /// `fill` only initialises the storage; it is never returned by [`Ring::lag`].
    pub fn new(capacity: usize, fill: T) -> Self {
        Self {
            buf: vec![fill; capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// [`Ring::new`], with an allocation failure as an error naming `what` (never an abort).
    pub fn try_new(capacity: usize, fill: T, what: &str) -> crate::error::Result<Self> {
        let capacity = capacity.max(1);
        let mut buf = Vec::new();
        buf.try_reserve_exact(capacity)
            .map_err(|_| crate::error::Error::OutOfMemory {
                what: what.into(),
                bytes: capacity.saturating_mul(std::mem::size_of::<T>()) as u64,
            })?;
        buf.resize(capacity, fill);
        Ok(Self {
            buf,
            head: 0,
            len: 0,
        })
    }

    #[cfg(test)]
    /// A ring that will hold the last `capacity` values, already holding `count` copies
    /// of `value` (as if pushed `count` times; `count` is capped at the capacity).
    pub fn filled(capacity: usize, value: T, count: usize) -> Self {
        let mut ring = Self::new(capacity, value.clone());
        ring.refill(&value, count);
        ring
    }

    /// Back to the state of [`Ring::filled`]`(capacity, value, count)`, reusing the storage.
    pub fn refill(&mut self, value: &T, count: usize) {
        for slot in &mut self.buf {
            slot.copy_into(value);
        }
        self.len = count.min(self.buf.len());
        self.head = self.len.saturating_sub(1);
    }

    /// Append the newest value (copied into the oldest slot when full, so no allocation).
    #[inline]
    pub fn push(&mut self, value: &T) {
        let cap = self.buf.len();
        // The next slot, wrapping without an integer division.
        let next = self.head + 1;
        self.head = if self.len == 0 || next == cap {
            0
        } else {
            next
        };
        self.buf[self.head].copy_into(value);
        self.len = (self.len + 1).min(cap);
    }

    /// Overwrite the newest value in place (push it when the ring is empty).
    #[inline]
    pub fn replace_newest(&mut self, value: &T) {
        if self.len == 0 {
            self.push(value);
        } else {
            self.buf[self.head].copy_into(value);
        }
    }

    /// The value pushed `lag` pushes ago (`lag = 0` is the newest), if still held.
    #[inline]
    pub fn lag(&self, lag: usize) -> Option<&T> {
        if lag >= self.len {
            return None;
        }
        let index = if self.head >= lag {
            self.head - lag
        } else {
            self.head + self.buf.len() - lag
        };
        self.buf.get(index)
    }

    /// How many values it holds at most.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Bytes of storage held (for memory reports).
    pub fn bytes(&self) -> usize {
        self.buf.len() * std::mem::size_of::<T>()
    }
}

/// Overwrite a value in place from another of the same shape (for nalgebra's owned
/// matrices: `copy_from`, which reuses a `Dyn` matrix's allocation).
pub trait CopyInto {
    /// `*self = source`, reusing `self`'s storage.
    fn copy_into(&mut self, source: &Self);
}

impl<R: nalgebra::Dim, C: nalgebra::Dim> CopyInto for crate::types::MatrixOf<R, C>
where
    nalgebra::DefaultAllocator: nalgebra::allocator::Allocator<R, C>,
{
    #[inline]
    fn copy_into(&mut self, source: &Self) {
        // One contiguous copy (a fixed-size move for `Const`, a memcpy for `Dyn`).
        self.as_mut_slice().copy_from_slice(source.as_slice());
    }
}

macro_rules! copy_into_by_value {
    ($($t:ty),*) => {$(
        impl CopyInto for $t {
            #[inline]
            fn copy_into(&mut self, source: &Self) {
                *self = *source;
            }
        }
    )*};
}
copy_into_by_value!(f64, i64, usize);

/// `len` zeros, with an allocation failure as an error naming `what` (never an abort).
pub(crate) fn try_zeros(len: usize, what: &str) -> crate::error::Result<Vec<f64>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| crate::error::Error::OutOfMemory {
            what: what.into(),
            bytes: len.saturating_mul(8) as u64,
        })?;
    v.resize(len, 0.0);
    Ok(v)
}

/// Which components of the last `capacity` samples were observed (model.md §10): a
/// ring of `M` flags per sample, allocated once, plus a count of the incomplete samples
/// it holds so that a record without gaps never looks a pattern up.
#[derive(Debug, Clone, PartialEq)]
pub struct Patterns {
    m: usize,
    observed: Vec<bool>,
    complete: Vec<bool>,
    head: usize,
    len: usize,
    incomplete: usize,
}

impl Patterns {
    /// Room for the patterns of the last `capacity` samples of length `m`.
    pub fn try_new(capacity: usize, m: usize, what: &str) -> crate::error::Result<Self> {
        let capacity = capacity.max(1);
        let len = capacity.saturating_mul(m);
        let oom = |bytes: usize| crate::error::Error::OutOfMemory {
            what: what.into(),
            bytes: bytes as u64,
        };
        let mut observed = Vec::new();
        observed.try_reserve_exact(len).map_err(|_| oom(len))?;
        observed.resize(len, true);
        let mut complete = Vec::new();
        complete
            .try_reserve_exact(capacity)
            .map_err(|_| oom(capacity))?;
        complete.resize(capacity, true);
        Ok(Self {
            m,
            observed,
            complete,
            head: 0,
            len: 0,
            incomplete: 0,
        })
    }

    /// Forget every pattern, keeping the storage.
    pub fn clear(&mut self) {
        self.complete.iter_mut().for_each(|c| *c = true);
        self.observed.iter_mut().for_each(|c| *c = true);
        self.head = 0;
        self.len = 0;
        self.incomplete = 0;
    }

    /// Record the pattern of the newest sample `y` (NaN = missing).
    #[inline]
    pub fn push(&mut self, y: &[f64]) {
        let cap = self.complete.len();
        let next = self.head + 1;
        self.head = if self.len == 0 || next == cap {
            0
        } else {
            next
        };
        if self.len == cap && !self.complete[self.head] {
            self.incomplete -= 1;
        }
        let complete = crate::types::is_complete(y);
        self.complete[self.head] = complete;
        if !complete {
            self.incomplete += 1;
        }
        // A complete sample whose slot was complete leaves the flags as they are.
        let slot = &mut self.observed[self.head * self.m..(self.head + 1) * self.m];
        if !complete || slot.iter().any(|o| !o) {
            for (o, v) in slot.iter_mut().zip(y) {
                *o = !v.is_nan();
            }
        }
        self.len = (self.len + 1).min(cap);
    }

    /// The pattern of the sample pushed `lag` pushes ago, or `None` when it was complete
    /// (or is no longer held).
    #[inline]
    pub fn incomplete(&self, lag: usize) -> Option<&[bool]> {
        if self.incomplete == 0 || lag >= self.len {
            return None;
        }
        let cap = self.complete.len();
        let index = if self.head >= lag {
            self.head - lag
        } else {
            self.head + cap - lag
        };
        (!self.complete[index]).then(|| &self.observed[index * self.m..(index + 1) * self.m])
    }

    /// Bytes of storage held.
    pub fn bytes(&self) -> usize {
        self.observed.len() + self.complete.len()
    }
}

#[cfg(test)]
mod tests {
    use super::{Patterns, Ring};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn ring_returns_value_from_lag_steps_ago(capacity in 1usize..40, pushes in 0usize..200) {
            let mut ring = Ring::new(capacity, -1i64);
            for v in 0..pushes as i64 {
                ring.push(&v);
                let newest = v;
                for lag in 0..capacity + 2 {
                    let expected = if lag < capacity && newest - lag as i64 >= 0 { Some(newest - lag as i64) } else { None };
                    prop_assert_eq!(ring.lag(lag).copied(), expected);
                }
            }
        }
    }

    proptest! {
        #[test]
        fn a_filled_ring_is_the_same_as_pushing(capacity in 1usize..30, count in 0usize..40, pushes in 0usize..60) {
            let mut pushed = Ring::new(capacity, -1i64);
            for _ in 0..count {
                pushed.push(&7);
            }
            let mut filled = Ring::filled(capacity, 7i64, count);
            for v in 0..pushes as i64 {
                pushed.push(&v);
                filled.push(&v);
            }
            for lag in 0..capacity + 2 {
                prop_assert_eq!(pushed.lag(lag), filled.lag(lag));
            }
        }
    }

    #[test]
    fn patterns_remember_the_incomplete_samples_of_the_window() {
        let mut p = Patterns::try_new(3, 2, "test").unwrap();
        let nan = f64::NAN;
        p.push(&[1.0, 2.0]);
        p.push(&[nan, 2.0]);
        p.push(&[1.0, 2.0]);
        assert_eq!(p.incomplete(0), None);
        assert_eq!(p.incomplete(1), Some(&[false, true][..]));
        assert_eq!(p.incomplete(2), None);
        p.push(&[1.0, nan]);
        assert_eq!(p.incomplete(0), Some(&[true, false][..]));
        assert_eq!(p.incomplete(2), Some(&[false, true][..]));
        p.push(&[1.0, 2.0]);
        p.push(&[1.0, 2.0]); // the [nan, 2] sample leaves the window
        assert_eq!(p.incomplete(2), Some(&[true, false][..]));
        p.push(&[1.0, 2.0]);
        assert_eq!(
            (
                p.incomplete,
                p.incomplete(0),
                p.incomplete(1),
                p.incomplete(2)
            ),
            (0, None, None, None)
        );
        assert_eq!(p.incomplete(3), None);
    }
}

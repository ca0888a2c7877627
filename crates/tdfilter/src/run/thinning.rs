//! Thinning a run to the rows a plot or a curve keeps.

/// Which rows of `0..=last` to keep for a plot or a curve: every `stride`-th, the last,
/// and (optionally) every row from a time on (the paper's zoomed-in tail panel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thinning {
    stride: usize,
    last: usize,
    tail_from: f64,
}

impl Thinning {
    /// About `max_points` evenly spaced rows of `0..=last` (at least 2), the last included.
    pub fn new(last: usize, max_points: usize) -> Self {
        Self {
            stride: last.div_ceil(max_points.max(2)).max(1),
            last,
            tail_from: f64::INFINITY,
        }
    }

    /// Also keep every row at `t >= tail_from`.
    pub fn with_tail(self, tail_from: f64) -> Self {
        Self { tail_from, ..self }
    }

    /// Whether row `k` at time `t` is kept.
    #[inline]
    pub fn keep(&self, k: usize, t: f64) -> bool {
        k.is_multiple_of(self.stride) || k == self.last || t >= self.tail_from
    }

    /// The kept rows when no tail is set.
    pub fn points(&self) -> Vec<usize> {
        (0..=self.last)
            .filter(|&k| self.keep(k, f64::NEG_INFINITY))
            .collect()
    }
}

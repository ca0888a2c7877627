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

/// A thinned copy of a run, kept while it streams: at the rows a [`Thinning`] keeps, the
/// time, the true state (when the source has it) and every estimator's `m` and variances
/// (NaN once it has failed); and each estimator's exact values at the run's last row. The
/// command line's figures (`simulate --plot`) and the page's curves are these.
///
/// ```
/// use tdfilter::run::{Thinning, Tracks};
/// let tracks = Tracks::new(2, 3, Thinning::new(1000, 100));
/// assert!(tracks.t.is_empty() && tracks.tracks.len() == 2);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Tracks {
    thinning: Thinning,
    n: usize,
    /// The kept rows' times.
    pub t: Vec<f64>,
    /// The true state at the kept rows, `[row][component]` flat (empty without a truth).
    pub z: Vec<f64>,
    /// The known input `u_k` at the kept rows, `[row][input]` flat (empty without an
    /// input, model.md §12).
    pub u: Vec<f64>,
    /// Per estimator, in the run's order.
    pub tracks: Vec<Track>,
}

/// One estimator's thinned output in [`Tracks`].
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The estimates at the kept rows, `[row][component]` flat.
    pub m: Vec<f64>,
    /// The variances (the diagonal of `P`) at the kept rows, flat.
    pub var: Vec<f64>,
    /// The estimate at the run's last row (exact, not thinned; NaN if it failed before).
    pub final_m: Vec<f64>,
    /// Its variances.
    pub final_var: Vec<f64>,
}

impl Tracks {
    /// For a run of `estimators` estimators of a state of length `n`, keeping the rows
    /// `thinning` keeps (its last row is the run's last).
    pub fn new(estimators: usize, n: usize, thinning: Thinning) -> Self {
        let track = Track {
            m: Vec::new(),
            var: Vec::new(),
            final_m: vec![f64::NAN; n],
            final_var: vec![f64::NAN; n],
        };
        Self {
            thinning,
            n,
            t: Vec::new(),
            z: Vec::new(),
            u: Vec::new(),
            tracks: vec![track; estimators],
        }
    }
}

impl super::Sink for Tracks {
    type Error = crate::error::Error;
    fn row(&mut self, row: &super::Row<'_>) -> crate::error::Result<()> {
        let n = self.n;
        let keep = self.thinning.keep(row.k, row.t);
        if keep {
            self.t.push(row.t);
            self.z.extend_from_slice(row.truth.unwrap_or(&[]));
            self.u.extend_from_slice(row.u.unwrap_or(&[]));
        }
        let last = row.k == self.thinning.last;
        for (j, track) in self.tracks.iter_mut().enumerate() {
            let f = row.estimate(j);
            if keep {
                match f {
                    Some(f) => {
                        track.m.extend_from_slice(f.m());
                        track.var.extend((0..n).map(|i| f.p()[i * n + i]));
                    }
                    None => {
                        track.m.extend(std::iter::repeat_n(f64::NAN, n));
                        track.var.extend(std::iter::repeat_n(f64::NAN, n));
                    }
                }
            }
            if let (Some(f), true) = (f, last) {
                track.final_m.copy_from_slice(f.m());
                for (i, v) in track.final_var.iter_mut().enumerate() {
                    *v = f.p()[i * n + i];
                }
            }
        }
        Ok(())
    }

    /// The truth goes on to the end after every estimator has failed.
    fn to_the_end(&self) -> bool {
        true
    }
}

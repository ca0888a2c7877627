//! The prior: the initial data of the filter (paper, after (3)-(5); model.md §2).

use crate::error::{Error, Result};
use crate::model::{MatrixOf, VectorOf};
use nalgebra::{DefaultAllocator, Dim, U1, allocator::Allocator};

/// The law of the initial data (model.md §2, "The start"): which prior the filter starts
/// from. `[filter] start` in a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[non_exhaustive]
pub enum Start {
    /// `z(t0) ~ N(m0, P0)` and the initial function constant, `z(t0) + (m_hist − m0)`
    /// (fully correlated with `z(t0)`); the Theorem 1 filters read `Rtd` as given. The
    /// default, and the paper's.
    #[default]
    Constant,
    /// The stationary law of a stable, time-invariant linear model (nothing unknown in
    /// the state): the mean and the covariance of the augmented state `[z_k, w_{k-1}, ..,
    /// w_{k-d}]` that the discretised system keeps (a discrete Lyapunov equation). The
    /// `ekf` only; an unstable model is refused.
    Stationary,
    /// A flat prior on `x(t0)` (variance [`DIFFUSE_VARIANCE`], the initial function
    /// constant as in `Constant`), the log-density of the first samples left out until
    /// `n` components have been observed (statsmodels' approximate diffuse start and its
    /// burn-in). The `ekf` only.
    Diffuse,
    /// `z(t0) ~ N(m0, P0)` and the initial function constant, `N(m_hist, P0)`, its
    /// covariance with `z(t0)` the given `Rtd` (`cross_covariance0`, zero when not given:
    /// independent of `z(t0)`). The joint covariance `[[P0, Rtd], [Rtdᵀ, P0]]` must be
    /// positive semi-definite. Every estimator.
    Independent,
}

crate::names::named!(Start, "start" {
    Constant => "constant", "x(t0) ~ N(m0, P0), the initial function constant and equal to x(t0) plus the offset history - m0 (the paper's)";
    Stationary => "stationary", "the stationary law of a stable time-invariant model (ekf; a discrete Lyapunov equation on the augmented state)";
    Diffuse => "diffuse", "a flat prior on x(t0); the first samples' log-density left out until n components are observed (ekf)";
    Independent => "independent", "the initial function constant, N(history, P0), its covariance with x(t0) cross_covariance0 (default 0: independent)";
});

/// The variance of the diffuse start's `x(t0)` ([`Start::Diffuse`]): statsmodels'
/// `approximate_diffuse` variance.
pub const DIFFUSE_VARIANCE: f64 = 1e6;

/// The prior: initial data of the filter (paper, after (3)-(5); model.md §2), validated
/// when built: every number finite, `P0` symmetric positive semi-definite, every part of
/// the same dimension. The fields are private, so a `Prior` is always valid.
///
/// ```
/// use tdfilter::{Prior, Matrix, Vector};
/// let p0 = Matrix::<2, 2>::new(1.0, 0.1, 0.1, 2.0);
/// let prior = Prior::gaussian(Vector::<2>::new(0.0, 1.0), p0)?   // m(s) = m0, P(s,s-h) = P0
///     .history(Vector::<2>::new(0.0, 0.5))?                        // m(s) on [t0-h, t0)
///     .cross_covariance(p0 * 0.5)?;                                // P(s,s-h) on [t0, t0+h]
/// assert_eq!(prior.m0()[1], 1.0);
/// assert!(Prior::gaussian(Vector::<2>::zeros(), -p0).is_err());  // not PSD
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Prior<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    pub(crate) m0: VectorOf<D>,
    pub(crate) m_hist: VectorOf<D>,
    pub(crate) p0: MatrixOf<D, D>,
    pub(crate) rtd: MatrixOf<D, D>,
    pub(crate) start: Start,
}

impl<D: Dim> Prior<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// `z(t0) ~ N(m0, P0)`, with the prior mean of the initial function `m(s) = m0` on
    /// `[t0-h, t0)` and the given cross-covariance `P(s, s-h) = P0` on `[t0, t0+h]` (the
    /// paper's example, model.md §5); change either with [`Prior::history`] and
    /// [`Prior::cross_covariance`].
    pub fn gaussian(m0: VectorOf<D>, p0: MatrixOf<D, D>) -> Result<Self> {
        let n = m0.len();
        crate::validate::finite("m0", m0.as_slice(), n)?;
        check_square("p0", &p0, n)?;
        crate::validate::symmetric_psd(
            "p0",
            &nalgebra::DMatrix::from_column_slice(n, n, p0.as_slice()),
        )?;
        Ok(Self {
            m_hist: m0.clone(),
            rtd: p0.clone(),
            m0,
            p0,
            start: Start::Constant,
        })
    }

    /// The same data with the law `start` (model.md §2, "The start"): what the estimator
    /// takes from `m0`, `P0` and the history depends on it.
    pub fn with_start(self, start: Start) -> Self {
        Self { start, ..self }
    }

    /// The law of the initial data.
    pub fn start(&self) -> Start {
        self.start
    }

    /// The prior mean `m(s)` of the initial function on `[t0-h, t0)` (constant).
    pub fn history(self, m_hist: VectorOf<D>) -> Result<Self> {
        let n = self.m0.len();
        if m_hist.len() != n {
            return Err(Error::Length {
                what: "history".into(),
                expected: n,
                found: m_hist.len(),
            });
        }
        crate::validate::finite("history", m_hist.as_slice(), n)?;
        Ok(Self { m_hist, ..self })
    }

    /// The given cross-covariance `P(s, s-h) = Rtd` for `s ∈ [t0, t0+h]` (constant).
    pub fn cross_covariance(self, rtd: MatrixOf<D, D>) -> Result<Self> {
        let n = self.m0.len();
        check_square("cross_covariance0", &rtd, n)?;
        crate::validate::finite("cross_covariance0", rtd.as_slice(), n)?;
        Ok(Self { rtd, ..self })
    }

    /// `m(t0)`.
    pub fn m0(&self) -> &VectorOf<D> {
        &self.m0
    }

    /// The prior mean `m(s)` on `[t0-h, t0)`.
    pub fn m_hist(&self) -> &VectorOf<D> {
        &self.m_hist
    }

    /// `P(t0)`.
    pub fn p0(&self) -> &MatrixOf<D, D> {
        &self.p0
    }

    /// `P(s, s-h)` on `[t0, t0+h]`.
    pub fn rtd(&self) -> &MatrixOf<D, D> {
        &self.rtd
    }

    /// The prior covariance of the initial data at two places (model.md §2, "The start"):
    /// `(false, i)` is the component `i` of `z(t0)`, `(true, i)` that of the initial
    /// function. The initial function is constant, with the variance `P0`; its covariance
    /// with `z(t0)` is `P0` (one shared offset) unless the start is
    /// [`Start::Independent`], where it is `Rtd`.
    pub fn initial_covariance(&self, (i_lag, i): (bool, usize), (j_lag, j): (bool, usize)) -> f64 {
        match (self.start, i_lag, j_lag) {
            (Start::Independent, false, true) => self.rtd[(i, j)],
            (Start::Independent, true, false) => self.rtd[(j, i)],
            _ => self.p0[(i, j)],
        }
    }

    /// The joint covariance of `(z(t0), φ)`, `2N x 2N`, from [`Prior::initial_covariance`]:
    /// an error naming `filter.cross_covariance0` unless it is positive semi-definite.
    pub fn initial_law(&self) -> Result<nalgebra::DMatrix<f64>> {
        let n = self.dim();
        let joint = nalgebra::DMatrix::from_fn(2 * n, 2 * n, |i, j| {
            self.initial_covariance((i >= n, i % n), (j >= n, j % n))
        });
        if self.start == Start::Independent {
            crate::validate::symmetric_psd(
                "filter.cross_covariance0 (with P0, the joint covariance of x(t0) and the initial function)",
                &joint,
            )?;
        }
        Ok(joint)
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.m0.len()
    }

    /// An error unless the prior is of dimension `n` (a model's `N`).
    pub fn check_dim(&self, n: usize) -> Result<()> {
        if self.dim() == n {
            Ok(())
        } else {
            Err(Error::Length {
                what: "prior (its dimension against the model's N)".into(),
                expected: n,
                found: self.dim(),
            })
        }
    }

    /// The same prior in dimension `E` (`Const<N>` or `Dyn`): a change of storage, not of
    /// values, so nothing is checked again but the dimension.
    pub fn to_dim<E: Dim>(&self, e: E) -> Result<Prior<E>>
    where
        DefaultAllocator: Allocator<E> + Allocator<E, E>,
    {
        let n = self.dim();
        if e.value() != n {
            return Err(Error::Length {
                what: "filter.m0 (the prior's dimension)".into(),
                expected: e.value(),
                found: n,
            });
        }
        let vector =
            |v: &VectorOf<D>| VectorOf::<E>::from_column_slice_generic(e, U1, v.as_slice());
        let matrix =
            |m: &MatrixOf<D, D>| MatrixOf::<E, E>::from_column_slice_generic(e, e, m.as_slice());
        Ok(Prior {
            m0: vector(&self.m0),
            m_hist: vector(&self.m_hist),
            p0: matrix(&self.p0),
            rtd: matrix(&self.rtd),
            start: self.start,
        })
    }

    /// The prior the diffuse start means for a state whose first `n` components are `x`
    /// ([`Start::Diffuse`]): `P0` with the `x` block [`DIFFUSE_VARIANCE`]` · I` and no
    /// covariance between `x` and the parameters; other starts unchanged.
    pub fn resolved(&self, n: usize) -> Self {
        let mut out = self.clone();
        if self.start == Start::Diffuse {
            let big_n = self.dim();
            for i in 0..big_n {
                for j in 0..big_n {
                    if i < n || j < n {
                        out.p0[(i, j)] = if i == j { DIFFUSE_VARIANCE } else { 0.0 };
                    }
                }
            }
        }
        out
    }
}

fn check_square<D: Dim>(what: &str, m: &MatrixOf<D, D>, n: usize) -> Result<()>
where
    DefaultAllocator: Allocator<D, D>,
{
    crate::validate::shape(what, m, n, n)
}

impl Prior<nalgebra::Dyn> {
    /// The prior of the components `keep` (in that order): the marginal of the Gaussian,
    /// its means and the rows and columns of `P0` and `Rtd` at `keep` (model.md §2). A
    /// principal submatrix of a positive semi-definite `P0` is one, so it stays valid.
    /// An index past the dimension is left out.
    pub fn marginal(&self, keep: &[usize]) -> Self {
        let n = self.m0.len();
        let keep: Vec<usize> = keep.iter().copied().filter(|&i| i < n).collect();
        let k = keep.len();
        let vector = |v: &VectorOf<nalgebra::Dyn>| nalgebra::DVector::from_fn(k, |i, _| v[keep[i]]);
        let matrix = |m: &MatrixOf<nalgebra::Dyn, nalgebra::Dyn>| {
            nalgebra::DMatrix::from_fn(k, k, |i, j| m[(keep[i], keep[j])])
        };
        Self {
            m0: vector(&self.m0),
            m_hist: vector(&self.m_hist),
            p0: matrix(&self.p0),
            rtd: matrix(&self.rtd),
            start: self.start,
        }
    }
}

//! Shared fixtures: the paper's example (model.md §3 end, §5).
#![allow(dead_code)]

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};
use tdfilter::model::{
    Entry, ExtendedModel, LinearDelaySystem, ObservationEquation, ParameterModel, StateEquation,
    extend,
};
use tdfilter::{Const, DelayModel, Grid, Matrix, Prior, Truth, Vector};

/// The grid `t_k = k dt`.
pub fn grid(dt: f64) -> Grid {
    Grid::new(0.0, dt).expect("a valid grid")
}

/// The paper's example (24)-(26) as a linear delay system with unknown θ.
pub fn paper_system(delay: f64) -> LinearDelaySystem {
    LinearDelaySystem::paper_example(delay)
}

pub fn paper_extended(delay: f64) -> ExtendedModel {
    extend(&paper_system(delay)).expect("the paper's example is valid")
}

pub fn paper_model(delay: f64) -> DelayModel<Const<3>, Const<1>> {
    paper_extended(delay)
        .to_model::<3, 1>(0.0)
        .expect("fixed-size model")
}

/// The paper's prior: m10 = 0.1, m2(s) = 0.1, m30 = 0, P0 = R(s) = [[100,10,0],[10,100,0],[0,0,100]].
pub fn paper_prior() -> Prior<Const<3>> {
    let p0 = Matrix::<3, 3>::new(100.0, 10.0, 0.0, 10.0, 100.0, 0.0, 0.0, 0.0, 100.0);
    Prior::gaussian(Vector::<3>::new(0.1, 0.1, 0.0), p0).expect("valid prior")
}

/// The paper's simulation (Section 5, `examples/paper-fig1.toml`): x(s) = (1000, 1000) on
/// [t0-h, t0], θ = 0.1 held constant, over the extended state z = (x, θ).
pub fn paper_truth(ext: &ExtendedModel) -> Truth<Const<3>> {
    let rows = ext.noise_rows(ParameterModel::Constant);
    Truth::new(
        Vector::<3>::new(1000.0, 1000.0, 0.1),
        Vector::<3>::new(1000.0, 1000.0, 0.1),
        Vector::<3>::from_column_slice(rows.as_slice()),
    )
    .expect("a valid truth")
}

/// A chain of `n` states with two unknown delayed couplings (`N = n + 2`) and three
/// sensors, the shape of `tests/data/fifteen-states.toml` (`n = 13`: `N = 15`, `M = 3`).
pub fn chain_extended(n: usize, delay: f64) -> ExtendedModel {
    use tdfilter::model::Entry::{Known as K, Unknown as U};
    let a = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    K(if i == j {
                        -1.0
                    } else if j == i + 1 {
                        0.5
                    } else {
                        0.0
                    })
                })
                .collect()
        })
        .collect();
    let mut a_delay: Vec<Vec<_>> = (0..n).map(|_| (0..n).map(|_| K(0.0)).collect()).collect();
    a_delay[0][n - 1] = U("alpha".into());
    a_delay[n / 2][0] = U("beta".into());
    let unit = |r: usize, c: usize| -> Vec<Vec<f64>> {
        (0..r)
            .map(|i| (0..c).map(|j| f64::from(u8::from(i == j))).collect())
            .collect()
    };
    let sensors = [0, n / 2, n - 1];
    let sys = LinearDelaySystem {
        intensities: [("alpha".to_string(), 0.01), ("beta".to_string(), 0.01)].into(),
        ..system(
            StateEquation {
                delay: Some(delay),
                a0: (0..n).map(|_| K(0.0)).collect(),
                a,
                a_delay,
                b: Entry::known_rows(unit(n, n)),
                bu: vec![],
                bu_delay: vec![],
                input_delay: None,
                delayed: vec![],
            },
            Entry::known(vec![0.0; 3]),
            Entry::known_rows(
                sensors
                    .iter()
                    .map(|&s| (0..n).map(|j| f64::from(u8::from(j == s))).collect()),
            ),
            Entry::known_rows(unit(3, 3)),
        )
    };
    extend(&sys).expect("the chain is valid")
}

/// The system of `state` observed as `dy = (a0 + a x) dt + b dW2` (`b` given, no noise
/// per sample, the default sampling, no input in the observation), with no intensities,
/// values or sample step given.
pub fn system(
    state: StateEquation,
    a0: Vec<Entry>,
    a: Vec<Vec<Entry>>,
    b: Vec<Vec<Entry>>,
) -> LinearDelaySystem {
    LinearDelaySystem {
        state,
        observation: ObservationEquation {
            a0,
            a,
            b,
            noise_std: vec![],
            samples: Default::default(),
            du: vec![],
        },
        intensities: Default::default(),
        values: Default::default(),
        sample_dt: None,
        substeps: 1,
    }
}

/// The measurement update of a dense Kalman filter `(x, s)` with one output `y0 = H x +
/// noise of variance r`, by its innovation `nu`: `loglik` gains
/// `log N(nu; 0, S) − log N(y0; 0, r)` (model.md §9).
pub fn dense_update(
    x: &mut DVector<f64>,
    s: &mut DMatrix<f64>,
    h: &DMatrix<f64>,
    r: f64,
    y0: f64,
    nu: f64,
    loglik: &mut f64,
) {
    let sk = (h * &*s * h.transpose())[(0, 0)] + r;
    let gain = &*s * h.transpose() / sk;
    *loglik += -0.5 * (nu * nu / sk + sk.ln()) + 0.5 * (y0 * y0 / r + r.ln());
    *x += &gain * nu;
    *s = &*s - &gain * h * &*s;
}

/// An independent dense Kalman filter of `X_k = [z_k, z_{k-1}, .., z_{k-D}]` (`N = 2`,
/// `M = 1`), `D` the longest of the delayed `terms` `(d_i, a1d_i)` in steps of `dt`, the
/// transition written out block by block: `z_{k+1} = (I + a1 dt) z_k + c0 dt + Σ_i a1d_i dt
/// z_{k-d_i}`, the rest a shift. `Σ_0` is `P0` in every block (the constant start: `z(t0)`
/// and the initial function share one random offset, model.md §2), or, for the independent
/// start, `Rtd` between `z(t0)` and the lags. A missing sample (NaN) predicts only.
pub fn dense_delay_kf(
    c: &tdfilter::ConstantCoefficients<Const<2>, Const<1>>,
    terms: &[(usize, DMatrix<f64>)],
    dt: f64,
    ys: &[Vector<1>],
    p: &Prior<Const<2>>,
) -> Vec<(DVector<f64>, DMatrix<f64>, f64)> {
    let n = 2;
    let longest = terms.iter().map(|t| t.0).max().unwrap_or(0);
    let nl = n * (longest + 1);
    let mut phi = DMatrix::zeros(nl, nl);
    let a1 = DMatrix::from_column_slice(2, 2, c.a1.as_slice());
    phi.view_mut((0, 0), (n, n))
        .copy_from(&(DMatrix::identity(n, n) + &a1 * dt));
    for (d, a1d) in terms {
        let block = phi.view((0, d * n), (n, n)) + a1d * dt;
        phi.view_mut((0, d * n), (n, n)).copy_from(&block);
    }
    for i in 1..=longest {
        phi.view_mut((i * n, (i - 1) * n), (n, n))
            .copy_from(&DMatrix::identity(n, n));
    }
    let g = DMatrix::from_column_slice(2, 2, c.g.as_slice());
    let mut q = DMatrix::zeros(nl, nl);
    q.view_mut((0, 0), (n, n))
        .copy_from(&(&g * g.transpose() * dt));
    let mut cc = DVector::zeros(nl);
    cc.rows_mut(0, n)
        .copy_from(&(DVector::from_column_slice(c.c0.as_slice()) * dt));
    let mut h = DMatrix::zeros(1, nl);
    h[(0, 0)] = 1.0;
    let r = (c.obs_b * c.obs_b.transpose())[(0, 0)] / dt;
    let independent = p.start() == tdfilter::model::Start::Independent;
    let mut x = DVector::from_fn(nl, |i, _| if i < n { p.m0()[i] } else { p.m_hist()[i % n] });
    let mut s = DMatrix::from_fn(nl, nl, |i, j| match (i < n, j < n) {
        (true, false) if independent => p.rtd()[(i, j % n)],
        (false, true) if independent => p.rtd()[(j, i % n)],
        _ => p.p0()[(i % n, j % n)],
    });
    let mut out = vec![];
    // log N(y; H x, S) − log N(y; 0, R/dt), summed (model.md §9)
    let mut loglik = 0.0;
    for y in ys {
        if !y[0].is_nan() {
            let nu = y[0] - (&h * &x)[(0, 0)];
            dense_update(&mut x, &mut s, &h, r, y[0], nu, &mut loglik);
        }
        x = &phi * &x + &cc;
        s = &phi * &s * phi.transpose() + &q;
        out.push(marginal(&x, &s, n, loglik));
    }
    out
}

/// The prior of the two-state linear fixtures: `m0 = m_hist = (0.5, −0.5)`, `P0 = Rtd =
/// [[1, 0.2], [0.2, 2]]`.
pub fn two_state_prior() -> Prior<Const<2>> {
    let p0 = Matrix::<2, 2>::new(1.0, 0.2, 0.2, 2.0);
    Prior::gaussian(Vector::<2>::new(0.5, -0.5), p0)
        .unwrap()
        .history(Vector::<2>::new(0.5, -0.5))
        .unwrap()
        .cross_covariance(p0)
        .unwrap()
}

/// A dense filter's `z_k` (the first `n` states) marginal and its log-likelihood: a step of
/// a reference.
pub fn marginal(
    x: &DVector<f64>,
    s: &DMatrix<f64>,
    n: usize,
    loglik: f64,
) -> (DVector<f64>, DMatrix<f64>, f64) {
    (
        x.rows(0, n).into_owned(),
        s.view((0, 0), (n, n)).into_owned(),
        loglik,
    )
}

/// `(epsilon, max_relative)` of an `assert_relative_eq!`.
pub type Tolerance = (f64, f64);

/// Which entries of a covariance a comparison reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entries {
    All,
    Diagonal,
}

/// A comparison with a dense reference: the log-likelihood to `loglik`, the mean and the
/// covariance's `entries` to `moments`.
#[derive(Debug, Clone, Copy)]
pub struct Tolerances {
    pub loglik: Tolerance,
    pub moments: Tolerance,
    pub entries: Entries,
}

/// Everything to 1e-12, the whole covariance.
pub const TO_1E_12: Tolerances = Tolerances {
    loglik: (1e-12, 1e-12),
    moments: (1e-12, 1e-12),
    entries: Entries::All,
};

/// One step of a filter of two states against a dense reference's `(x, s, loglik)` at
/// that step: its log-likelihood `loglik`, then, state by state, its `mean` and the
/// covariance's entries (`cov(i, j)`), each to its tolerance in `tol`.
#[track_caller]
pub fn assert_step_matches(
    loglik: f64,
    mean: &[f64],
    cov: impl Fn(usize, usize) -> f64,
    (x, s, reference_loglik): &(DVector<f64>, DMatrix<f64>, f64),
    tol: Tolerances,
) {
    let ((le, lr), (e, r)) = (tol.loglik, tol.moments);
    assert_relative_eq!(loglik, *reference_loglik, epsilon = le, max_relative = lr);
    for i in 0..2 {
        assert_relative_eq!(mean[i], x[i], epsilon = e, max_relative = r);
        let columns = match tol.entries {
            Entries::All => 0..2,
            Entries::Diagonal => i..i + 1,
        };
        for j in columns {
            assert_relative_eq!(cov(i, j), s[(i, j)], epsilon = e, max_relative = r);
        }
    }
}

/// The `[truth]` and `[filter]` tables of a scalar scenario: a zero start and history, the
/// stationary start, the `ekf`. A literal, for `concat!` (`#[macro_use] mod common;`).
#[allow(unused_macros)]
macro_rules! scalar_stationary_ekf {
    () => {
        "[truth]\nx0      = [0.0]\nhistory = [0.0]\n\n[filter]\nstart   = \"stationary\"\nvariant = \"ekf\"\n"
    };
}

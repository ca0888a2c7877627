//! Shared fixtures: the paper's example (model.md §3 end, §5).
#![allow(dead_code)]

use tdfilter::model::{ExtendedModel, LinearDelaySystem, ParameterModel, extend};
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
        state: tdfilter::model::StateEquation {
            delay,
            a0: (0..n).map(|_| K(0.0)).collect(),
            a,
            a_delay,
            b: tdfilter::model::Entry::known_rows(unit(n, n)),
            bu: vec![],
            bu_delay: vec![],
            input_delay: None,
        },
        observation: tdfilter::model::ObservationEquation {
            a0: tdfilter::model::Entry::known(vec![0.0; 3]),
            a: tdfilter::model::Entry::known_rows(
                sensors
                    .iter()
                    .map(|&s| (0..n).map(|j| f64::from(u8::from(j == s))).collect()),
            ),
            b: tdfilter::model::Entry::known_rows(unit(3, 3)),
            noise_std: vec![],
            samples: Default::default(),
            du: vec![],
        },
        intensities: [("alpha".to_string(), 0.01), ("beta".to_string(), 0.01)].into(),
        values: Default::default(),
        sample_dt: None,
    };
    extend(&sys).expect("the chain is valid")
}

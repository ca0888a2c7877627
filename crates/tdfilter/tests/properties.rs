//! Invariants: P stays symmetric, the ring buffer returns the value from d steps ago
//! across wrap-around, a seed reproduces a simulation bit for bit, and the
//! runtime-dimension path computes exactly what the fixed-size path does.

mod common;

use proptest::prelude::*;
use tdfilter::estimators::{runtime_estimator, runtime_simulator};
use tdfilter::model::ParameterModel;
use tdfilter::{Const, Dyn, Grid};
use tdfilter::{Estimator, EstimatorSpec};
use tdfilter::{Filter, Simulator, Truth, Vector};

fn paper_truth(theta: f64, model: ParameterModel) -> Truth<Const<3>> {
    let rows = common::paper_extended(1.0).noise_rows(model);
    Truth::new(
        Vector::<3>::new(1000.0, 1000.0, theta),
        Vector::<3>::new(1000.0, 1000.0, theta),
        Vector::<3>::from_column_slice(rows.as_slice()),
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn same_seed_same_simulation(seed in any::<u64>(), wiener in any::<bool>()) {
        let pm = if wiener { ParameterModel::Wiener } else { ParameterModel::Constant };
        let run = |seed| {
            let mut sim = Simulator::new(common::paper_model(0.05), &paper_truth(0.1, pm), Grid::new(0.0, 0.01).unwrap(), seed).unwrap();
            (0..300).map(|_| sim.step().unwrap()).collect::<Vec<_>>()
        };
        let (a, b) = (run(seed), run(seed));
        // bit-identity is the point here
        prop_assert!(a.iter().zip(&b).all(|(x, y)| x.z == y.z && x.y == y.y));
        let c = run(seed.wrapping_add(1));
        prop_assert!(a.iter().zip(&c).any(|(x, y)| x.y != y.y));
    }
}

#[test]
fn finiteness_check_is_exact() {
    // The filter's divergence check: every kind of infinite value is caught, no finite one is.
    use tdfilter::Vector;
    let fresh = || {
        tdfilter::Filter::new(
            common::paper_model(0.003),
            &common::paper_prior(),
            Grid::new(0.0, 0.001).unwrap(),
        )
        .unwrap()
    };
    let mut f = fresh();
    assert!(
        f.step(&Vector::<1>::new(f64::MAX)).is_ok(),
        "finite input, finite step"
    );
    // NaN is a missing sample (model.md §10), not a divergence: the step is a prediction.
    assert!(
        fresh().step(&Vector::<1>::new(f64::NAN)).is_ok(),
        "NaN = missing"
    );
    for bad in [f64::INFINITY, f64::NEG_INFINITY] {
        let mut g = fresh();
        assert!(
            matches!(
                g.step(&Vector::<1>::new(bad)),
                Err(tdfilter::Error::Diverged {
                    quantity: "m is not finite",
                    ..
                })
            ),
            "{bad}"
        );
    }
}

#[test]
fn delay_history_lags_through_wraparound() {
    // In the filter: md is m from exactly d steps ago; with d = 3, after 20 steps.
    let dt = 0.001;
    let model = common::paper_model(3.0 * dt);
    let mut f = Filter::new(model, &common::paper_prior(), Grid::new(0.0, dt).unwrap()).unwrap();
    let mut ms = vec![];
    for k in 0..20 {
        ms.push(f.state().m);
        f.step(&Vector::<1>::new(k as f64)).unwrap();
    }
    ms.push(f.state().m);
    let h = f.history();
    assert_eq!(h.m(0), Some(&ms[20]));
    assert_eq!(h.m(3), Some(&ms[17]));
    assert_eq!(h.m(6), Some(&ms[14]));
    assert_eq!(h.m(7), None);
}

#[test]
fn constant_parameter_truth_holds_theta() {
    let mut sim = Simulator::new(
        common::paper_model(0.05),
        &paper_truth(-0.1, ParameterModel::Constant),
        Grid::new(0.0, 0.01).unwrap(),
        3,
    )
    .unwrap();
    for _ in 0..500 {
        assert_eq!(sim.step().unwrap().z[2], -0.1);
    }
    let mut sim = Simulator::new(
        common::paper_model(0.05),
        &paper_truth(-0.1, ParameterModel::Wiener),
        Grid::new(0.0, 0.01).unwrap(),
        3,
    )
    .unwrap();
    let last = (0..500).map(|_| sim.step().unwrap()).last().unwrap();
    assert_ne!(last.z[2], -0.1);
}

#[test]
fn runtime_path_is_bit_identical_to_fixed_size() {
    let ext = common::paper_extended(0.25);
    let prior = common::paper_prior();
    let truth = paper_truth(0.1, ParameterModel::Constant);
    let dt = 0.001;
    let grid = Grid::new(0.0, dt).unwrap();
    let (dyn_prior, dyn_truth) = (prior.to_dim(Dyn(3)).unwrap(), truth.to_dim(Dyn(3)).unwrap());
    let spec = EstimatorSpec::new(Estimator::Paper, 0);
    let mut rf = runtime_estimator(&ext, &dyn_prior, grid, spec).unwrap();
    let mut rs = runtime_simulator(&ext, &dyn_truth, grid, 9, None).unwrap();
    let model = ext.to_model::<3, 1>(0.0).unwrap();
    let mut f = Filter::new(model.clone(), &prior, grid).unwrap();
    let mut s = Simulator::new(model, &truth, grid, 9).unwrap();
    // The same equations on runtime-size (heap) storage: one implementation, every size.
    let dyn_model = ext.to_model_in(Dyn(3), Dyn(1), 0.0).unwrap();
    let mut fd = Filter::new(dyn_model.clone(), &dyn_prior, grid).unwrap();
    let mut sd = Simulator::new(dyn_model, &dyn_truth, grid, 9).unwrap();
    let (mut z, mut y) = ([0.0; 3], [0.0; 1]);
    for _ in 0..1000 {
        rs.step(&mut z, &mut y).unwrap();
        let sample = s.step().unwrap();
        let dyn_sample = sd.step().unwrap();
        assert_eq!(sample.z.as_slice(), &z);
        assert_eq!(sample.y.as_slice(), &y);
        assert_eq!(dyn_sample.z.as_slice(), &z);
        assert_eq!(dyn_sample.y.as_slice(), &y);
        rf.step(&y).unwrap();
        f.step(&sample.y).unwrap();
        fd.step(&dyn_sample.y).unwrap();
        assert_eq!(rf.m(), f.state().m.as_slice());
        assert_eq!(rf.p(), f.state().p.as_slice());
        assert_eq!(rf.ptd(), Some(f.state().ptd.as_slice()));
        assert_eq!(fd.state().m.as_slice(), f.state().m.as_slice());
        assert_eq!(fd.state().p.as_slice(), f.state().p.as_slice());
        assert_eq!(fd.state().ptd.as_slice(), f.state().ptd.as_slice());
    }
    assert!(matches!(
        rf.step(&[1.0, 2.0]),
        Err(tdfilter::Error::ObservationLength {
            expected: 1,
            found: 2,
            ..
        })
    ));
}

#[test]
fn fixed_sizes_up_to_six_then_runtime_sizes_for_any_n_and_m() {
    for n in 1..=6 {
        for m in 1..=n {
            assert!(tdfilter::estimators::is_fixed(n, m), "{n} x {m}");
        }
        assert!(!tdfilter::estimators::is_fixed(n, n + 1), "M > N is Dyn");
    }
    assert!(!tdfilter::estimators::is_fixed(7, 1));
    assert!(!tdfilter::estimators::is_fixed(15, 15));
}

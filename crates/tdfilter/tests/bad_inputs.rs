//! Bad inputs to the public constructors each return their own error.

mod common;

use tdfilter::model::{Entry::Known as K, extend};
use tdfilter::{
    Bilinear, Const, ConstantCoefficients, DelayModel, Error, Filter, Grid, Matrix, Prior,
    Simulator, Truth, Vector,
};

#[test]
fn wrong_dimensions() {
    let mut sys = common::paper_system(1.0);
    sys.state.a_delay = vec![vec![K(0.0), K(0.0)]];
    assert!(
        matches!(extend(&sys), Err(Error::Shape { what, expected_rows: 2, found_rows: 1, .. }) if what == "model.a_delay")
    );
    let mut sys = common::paper_system(1.0);
    sys.observation.a = tdfilter::model::Entry::known_rows([vec![1.0, 0.0, 0.0]]);
    assert!(
        matches!(extend(&sys), Err(Error::Shape { what, expected_cols: 2, found_cols: 3, .. }) if what == "observation.a")
    );
    let mut sys = common::paper_system(1.0);
    sys.state.b = tdfilter::model::Entry::known_rows([vec![0.0], vec![1.0, 2.0]]);
    // rows of different lengths: which row has which (issue 40: was "found 2x2")
    assert!(
        matches!(extend(&sys), Err(Error::RaggedRows { what, rows, .. }) if what == "model.b" && rows == "row 1 has 2")
    );
    // fixed-size conversion with the wrong N
    assert!(matches!(
        common::paper_extended(1.0).to_model::<2, 1>(0.0),
        Err(Error::DimensionMismatch {
            n: 3,
            m: 1,
            expected_n: 2,
            expected_m: 1
        })
    ));
}

#[test]
fn observation_noise_not_positive_definite() {
    let mut sys = common::paper_system(1.0);
    sys.observation.b = tdfilter::model::Entry::known_rows([vec![0.0]]);
    assert!(matches!(
        extend(&sys),
        Err(Error::NotPositiveDefinite { .. })
    ));
    let mut c = common::paper_model(1.0).coefficients().clone();
    c.obs_b = Matrix::<1, 1>::new(0.0);
    assert!(matches!(
        DelayModel::new(c, Bilinear::new(vec![], 3).unwrap(), 1.0, 0.0),
        Err(Error::NotPositiveDefinite { .. })
    ));
}

#[test]
fn delay_not_whole_number_of_steps() {
    let model = common::paper_model(1.0);
    let r = Filter::new(model.clone(), &common::paper_prior(), common::grid(0.3));
    assert!(
        matches!(r, Err(Error::DelayNotWholeSteps { delay, dt, .. }) if delay == 1.0 && dt == 0.3)
    );
    // a hair inside the 1e-9 relative tolerance is accepted
    let grid = common::grid(0.1 * (1.0 + 1e-12));
    assert!(Filter::new(model, &common::paper_prior(), grid).is_ok());
}

#[test]
fn non_positive_dt_and_delay() {
    let model = common::paper_model(1.0);
    for dt in [0.0, -0.1, f64::NAN] {
        assert!(matches!(Grid::new(0.0, dt), Err(Error::NotPositive { what, .. }) if what == "dt"));
    }
    assert!(
        matches!(Grid::new(f64::INFINITY, 0.1), Err(Error::NonFinite { what, .. }) if what == "t0")
    );
    let c = model.coefficients().clone();
    assert!(
        matches!(DelayModel::new(c, Bilinear::new(vec![], 3).unwrap(), 0.0, 0.0), Err(Error::NotPositive { what, .. }) if what == "delay")
    );
    let mut sys = common::paper_system(-1.0);
    assert!(matches!(extend(&sys), Err(Error::NotPositive { what, .. }) if what == "model.delay"));
    sys.state.delay = Some(1.0);
    assert!(extend(&sys).is_ok());
}

#[test]
fn non_finite_numbers() {
    let mut sys = common::paper_system(1.0);
    sys.state.a[0][1] = K(f64::NAN);
    assert!(
        matches!(extend(&sys), Err(Error::NonFinite { what, index, .. }) if what == "model.a" && index == "[0][1]")
    );
    let mut sys = common::paper_system(1.0);
    sys.observation.a0 = tdfilter::model::Entry::known([f64::INFINITY]);
    assert!(matches!(extend(&sys), Err(Error::NonFinite { what, .. }) if what == "observation.a0"));
    let mut c: ConstantCoefficients<Const<3>, Const<1>> =
        common::paper_model(1.0).coefficients().clone();
    c.a1[(2, 2)] = f64::INFINITY;
    assert!(
        matches!(DelayModel::new(c, Bilinear::new(vec![], 3).unwrap(), 1.0, 0.0), Err(Error::NonFinite { what, .. }) if what == "model.a (a1)")
    );
    let p = common::paper_prior();
    let mut m0 = *p.m0();
    m0[1] = f64::NAN;
    assert!(
        matches!(Prior::gaussian(m0, *p.p0()), Err(Error::NonFinite { what, .. }) if what == "m0")
    );
    let mut history = *p.m_hist();
    history[0] = f64::INFINITY;
    assert!(
        matches!(p.clone().history(history), Err(Error::NonFinite { what, .. }) if what == "history")
    );
    let truth = Truth::new(
        Vector::<3>::new(f64::NAN, 0.0, 0.0),
        Vector::zeros(),
        Vector::zeros(),
    );
    assert!(matches!(truth, Err(Error::NonFinite { .. })));
    // a truth of another dimension than the model's
    let short = Truth::new(Vector::<2>::zeros(), Vector::zeros(), Vector::zeros()).unwrap();
    assert!(matches!(
        Simulator::new(common::paper_model(1.0), &short, common::grid(0.1), 1),
        Err(Error::Length {
            expected: 3,
            found: 2,
            ..
        })
    ));
    let bad_term = tdfilter::A2Term {
        i: 0,
        j: 0,
        k: 0,
        c: f64::NAN,
    };
    assert!(matches!(
        Bilinear::new(vec![bad_term], 3),
        Err(Error::NonFinite { .. })
    ));
}

#[test]
fn covariance_not_psd_or_term_out_of_range() {
    let p = common::paper_prior();
    let mut p0 = *p.p0();
    p0[(0, 1)] = 200.0; // not symmetric
    assert!(matches!(
        Prior::gaussian(*p.m0(), p0),
        Err(Error::NotPositiveSemiDefinite { .. })
    ));
    p0[(1, 0)] = 200.0; // symmetric, indefinite
    assert!(
        matches!(Prior::gaussian(*p.m0(), p0), Err(Error::NotPositiveSemiDefinite { reason, .. }) if reason.contains("negative eigenvalue"))
    );
    let t = tdfilter::A2Term {
        i: 0,
        j: 3,
        k: 0,
        c: 1.0,
    };
    assert!(matches!(
        Bilinear::new(vec![t], 3),
        Err(Error::TermOutOfRange { j: 3, n: 3, .. })
    ));
}

#[test]
fn divergence_is_an_error_naming_step_time_and_quantity() {
    let dt = 0.1;
    let mut f = Filter::new(
        common::paper_model(1.0),
        &common::paper_prior(),
        common::grid(dt),
    )
    .unwrap();
    let mut err = None;
    for _ in 0..100_000 {
        if let Err(e) = f.step(&Vector::<1>::new(1e300)) {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(Error::Diverged {
            step,
            time,
            quantity,
        }) => {
            assert_eq!(f.state().k, step, "the filter stays at the last good step");
            assert!((time - step as f64 * dt).abs() < 1e-9);
            assert!(
                ["m ", "P ", "P(t,t-h) "]
                    .iter()
                    .any(|q| quantity.starts_with(q)),
                "{quantity}"
            );
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn a_negative_variance_is_divergence_not_a_number() {
    // dt · λmax(P0 S) = 0.01 · 1e4 = 100 > 1: the explicit step of (4) overshoots below zero.
    let p0 = Matrix::<3, 3>::from_diagonal(&Vector::<3>::new(1e4, 1.0, 1.0));
    let prior = Prior::gaussian(Vector::<3>::zeros(), p0).unwrap();
    let mut f = Filter::new(common::paper_model(1.0), &prior, common::grid(0.01)).unwrap();
    match f.step(&Vector::<1>::new(0.0)) {
        Err(Error::Diverged { step, quantity, .. }) => {
            assert_eq!(step, 0);
            assert!(quantity.contains("negative variance"), "{quantity}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert_eq!(f.state().k, 0, "the filter stays at the last good step");
}

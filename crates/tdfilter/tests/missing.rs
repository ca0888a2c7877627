//! Missing samples (model.md §10): a sample with nothing observed is a prediction step.

mod common;

use approx::assert_relative_eq;
use tdfilter::estimators::{DelayEkf, ParticleFilter};
use tdfilter::{Const, DelayModel, Filter, Matrix, Theorem1Variant, Vector};

const DT: f64 = 0.01;
const STEPS: usize = 400;

/// The paper's model (delay 0.05, d = 5) with an observation that carries no information:
/// `A0 = 0`, `A = 0`. Its filters are the open-loop predictions.
fn uninformative(model: &DelayModel<Const<3>, Const<1>>) -> DelayModel<Const<3>, Const<1>> {
    let mut c = model.coefficients().clone();
    c.obs_a0 = Vector::<1>::zeros();
    c.obs_a = Matrix::<1, 3>::zeros();
    DelayModel::new(c, model.a2().clone(), model.delay(), 0.0).unwrap()
}

fn close(a: &[f64], b: &[f64], what: &str, k: usize) {
    for (x, y) in a.iter().zip(b) {
        assert_relative_eq!(*x, *y, epsilon = 1e-12, max_relative = 1e-12);
    }
    assert_eq!(a.len(), b.len(), "{what} at step {k}");
}

#[test]
fn a_record_with_every_sample_missing_is_the_open_loop_prediction() {
    let model = common::paper_model(0.05);
    let open = uninformative(&model);
    let grid = common::grid(DT);
    let prior = common::paper_prior();
    let nan = Vector::<1>::new(f64::NAN);
    // Any finite samples will do for the uninformative model: they are ignored.
    let ys: Vec<Vector<1>> = (0..STEPS)
        .map(|k| Vector::<1>::new((k as f64).sin()))
        .collect();
    for variant in Theorem1Variant::ALL.iter().copied() {
        let mut missing = Filter::with_variant(model.clone(), &prior, grid, variant).unwrap();
        let mut reference = Filter::with_variant(open.clone(), &prior, grid, variant).unwrap();
        for (k, y) in ys.iter().enumerate() {
            let a = *missing.step(&nan).unwrap();
            let b = reference.step(y).unwrap();
            close(a.m.as_slice(), b.m.as_slice(), "m", k);
            close(a.p.as_slice(), b.p.as_slice(), "P", k);
            close(a.ptd.as_slice(), b.ptd.as_slice(), "P(t,t-h)", k);
            // nothing observed contributes nothing to the likelihood, exactly
            assert_eq!((a.loglik, b.loglik), (0.0, 0.0), "{variant:?} step {k}");
        }
    }
    let mut missing = DelayEkf::new(model.clone(), &prior, grid).unwrap();
    let mut reference = DelayEkf::new(open.clone(), &prior, grid).unwrap();
    for (k, y) in ys.iter().enumerate() {
        missing.step(&nan).unwrap();
        reference.step(y).unwrap();
        close(
            missing.mean().as_slice(),
            reference.mean().as_slice(),
            "ekf m",
            k,
        );
        close(
            missing.cov().as_slice(),
            reference.cov().as_slice(),
            "ekf P",
            k,
        );
        assert_eq!(missing.loglik(), 0.0);
        assert_relative_eq!(reference.loglik(), 0.0, epsilon = 1e-9);
    }
    let mut missing = ParticleFilter::new(model, &prior, grid, 200, 3).unwrap();
    let mut reference = ParticleFilter::new(open, &prior, grid, 200, 3).unwrap();
    for (k, y) in ys.iter().enumerate().take(100) {
        missing.step(&nan).unwrap();
        reference.step(y).unwrap();
        close(
            missing.mean().as_slice(),
            reference.mean().as_slice(),
            "pf m",
            k,
        );
        assert_eq!(missing.loglik(), 0.0);
        assert_eq!(missing.resamplings(), 0);
    }
}

#[test]
fn a_complete_record_is_unchanged_by_the_missing_sample_path() {
    // The restricted frame with every component observed is the frame itself: a record
    // with one gap equals the complete one up to the gap, bit for bit.
    let model = common::paper_model(0.005);
    let grid = common::grid(0.001);
    let prior = common::paper_prior();
    let ext = common::paper_extended(0.005);
    let mut sim =
        tdfilter::Simulator::new(model.clone(), &common::paper_truth(&ext), grid, 4).unwrap();
    let ys: Vec<Vector<1>> = (0..STEPS).map(|_| sim.step().unwrap().y).collect();
    for variant in Theorem1Variant::ALL.iter().copied() {
        let mut full = Filter::with_variant(model.clone(), &prior, grid, variant).unwrap();
        let mut gap = Filter::with_variant(model.clone(), &prior, grid, variant).unwrap();
        let mut diverged = false;
        for (k, y) in ys.iter().enumerate() {
            // (the paper's equations overshoot on this example after ~100 steps: stop there)
            let Ok(&a) = full.step(y) else { break };
            let b = gap.step(&if k == 50 {
                Vector::<1>::new(f64::NAN)
            } else {
                *y
            });
            if k < 50 {
                assert_eq!(a, *b.unwrap(), "{variant:?} step {k}");
            } else if let Ok(b) = b {
                diverged |= a.m != b.m;
            }
        }
        assert!(diverged, "{variant:?}: the gap changed nothing");
    }
}

//! Several state delays (model.md §3, "Several delays"): the `ekf` with two delayed terms
//! against an independent dense Kalman filter of the augmented system, the reductions
//! to one delay, and the estimators that take one delay refusing by name.

mod common;

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};
use tdfilter::estimators::DelayEkf;
use tdfilter::model::{Entry, ExtraDelay, LinearDelaySystem, extend};
use tdfilter::{
    Bilinear, ConstantCoefficients, DelayModel, Grid, Matrix, Prior, Simulator, Truth, Vector,
};
use tdfilter::{Const, Dyn};

const DT: f64 = 0.01;

/// dx1 = x2 dt, dx2 = (-0.3 x1 - 0.2 x2 - 0.6 x2(t - h1) + 0.25 x1(t - h2)) dt + dW: a
/// stable oscillator with a fast and a slow delayed feedback, its position observed.
fn two_delays(h1: f64, h2: f64) -> DelayModel<Const<2>, Const<1>> {
    let c = ConstantCoefficients {
        c0: Vector::<2>::new(0.1, 0.0),
        a1: Matrix::<2, 2>::new(0.0, 1.0, -0.3, -0.2),
        a1d: Matrix::<2, 2>::new(0.0, 0.0, 0.0, -0.6),
        g: Matrix::<2, 2>::new(0.2, 0.0, 0.0, 1.0),
        obs_a0: Vector::<1>::new(0.0),
        obs_a: Matrix::<1, 2>::new(1.0, 0.0),
        obs_b: Matrix::<1, 1>::new(0.5),
    };
    DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), h1, 0.0)
        .unwrap()
        .with_extra_delays(vec![ExtraDelay {
            delay: h2,
            a1d: Matrix::<2, 2>::new(0.0, 0.0, 0.25, 0.0),
            a2: Bilinear::new(vec![], 2).unwrap(),
        }])
        .unwrap()
}

fn prior() -> Prior<Const<2>> {
    common::two_state_prior()
}

/// A record of the model from our simulator, every `gap`-th sample left out (none for 0).
fn record(model: &DelayModel<Const<2>, Const<1>>, steps: usize, gap: usize) -> Vec<Vector<1>> {
    let truth = Truth::new(
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::repeat(1.0),
    )
    .unwrap();
    let mut sim = Simulator::new(model.clone(), &truth, Grid::new(0.0, DT).unwrap(), 11).unwrap();
    (0..steps)
        .map(|k| {
            let y = sim.step().unwrap().y;
            if gap > 0 && k % gap == gap - 1 {
                Vector::<1>::new(f64::NAN)
            } else {
                y
            }
        })
        .collect()
}

/// The dense reference ([`common::dense_delay_kf`]) of [`two_delays`]'s terms.
fn dense_kf(
    terms: &[(usize, DMatrix<f64>)],
    model: &DelayModel<Const<2>, Const<1>>,
    ys: &[Vector<1>],
) -> Vec<(DVector<f64>, DMatrix<f64>, f64)> {
    common::dense_delay_kf(model.coefficients(), terms, DT, ys, &prior())
}

/// The two delayed terms of [`two_delays`], in steps, for the dense filter.
fn dense_terms(d1: usize, d2: usize) -> Vec<(usize, DMatrix<f64>)> {
    vec![
        (d1, DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -0.6])),
        (d2, DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.25, 0.0])),
    ]
}

/// The `ekf` of two delays follows the dense filter to 1e-9 (log-likelihood) and 1e-10
/// (moments), with its fast phases (Chandrasekhar, steady state) and without, on a full
/// record and on one with every seventh sample missing; the delays either way round.
#[test]
fn the_ekf_of_two_delays_is_the_dense_augmented_kalman_filter() {
    for (d1, d2) in [(3usize, 11usize), (9, 4), (5, 5)] {
        let model = two_delays(d1 as f64 * DT, d2 as f64 * DT);
        for gap in [0usize, 7] {
            let ys = record(&model, 600, gap);
            let reference = dense_kf(&dense_terms(d1, d2), &model, &ys);
            for fast in [true, false] {
                let mut ekf = DelayEkf::new(model.clone(), &prior(), Grid::new(0.0, DT).unwrap())
                    .unwrap()
                    .with_steady_state(fast);
                for (k, (y, (x, s, ll))) in ys.iter().zip(&reference).enumerate() {
                    ekf.step(y).unwrap();
                    let what = format!("d = ({d1}, {d2}), gap {gap}, fast {fast}, step {k}");
                    assert_relative_eq!(ekf.loglik(), *ll, epsilon = 1e-9, max_relative = 1e-9);
                    for i in 0..2 {
                        let m = ekf.mean()[i];
                        assert!((m - x[i]).abs() <= 1e-10 + 1e-9 * x[i].abs(), "{what}: m");
                        for j in 0..2 {
                            let p = ekf.cov()[(i, j)];
                            assert!(
                                (p - s[(i, j)]).abs() <= 1e-10 + 1e-9 * s[(i, j)].abs(),
                                "{what}: P[{i}][{j}] {p} against {}",
                                s[(i, j)]
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Reductions: a second term of zero changes nothing but the ring's length, and two
/// terms at the same delay are one term with their sum.
#[test]
fn several_delays_reduce_to_one() {
    let grid = Grid::new(0.0, DT).unwrap();
    let one = |a1d: Matrix<2, 2>, h: f64| {
        let c = ConstantCoefficients {
            a1d,
            ..two_delays(h, h).coefficients().clone()
        };
        DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), h, 0.0).unwrap()
    };
    let model = two_delays(0.05, 0.05);
    let ys = record(&model, 400, 0);
    let run = |m: DelayModel<Const<2>, Const<1>>| {
        let mut f = DelayEkf::new(m, &prior(), grid).unwrap();
        ys.iter()
            .map(|y| {
                f.step(y).unwrap();
                (f.loglik(), f.mean()[0], f.cov()[(1, 1)])
            })
            .collect::<Vec<_>>()
    };
    let summed = run(one(Matrix::<2, 2>::new(0.0, 0.0, 0.25, -0.6), 0.05));
    for (a, b) in run(model).iter().zip(&summed) {
        assert_relative_eq!(a.0, b.0, epsilon = 1e-10, max_relative = 1e-10);
        assert_relative_eq!(a.1, b.1, epsilon = 1e-10, max_relative = 1e-10);
        assert_relative_eq!(a.2, b.2, epsilon = 1e-10, max_relative = 1e-10);
    }
    let first = two_delays(0.05, 0.2)
        .with_extra_delays(vec![ExtraDelay {
            delay: 0.2,
            a1d: Matrix::zeros(),
            a2: Bilinear::new(vec![], 2).unwrap(),
        }])
        .unwrap();
    let alone = run(one(Matrix::<2, 2>::new(0.0, 0.0, 0.0, -0.6), 0.05));
    for (a, b) in run(first).iter().zip(&alone) {
        assert_relative_eq!(a.0, b.0, epsilon = 1e-10, max_relative = 1e-10);
        assert_relative_eq!(a.1, b.1, epsilon = 1e-10, max_relative = 1e-10);
        assert_relative_eq!(a.2, b.2, epsilon = 1e-10, max_relative = 1e-10);
    }
}

/// The user's system: `[[model.delayed]]` terms become the extended model's further
/// delays, a name in one an unknown parameter of the extended state (numbered after
/// those of `a_delay`), read through a bilinear term at its own delay.
#[test]
fn a_further_delayed_term_is_extended_with_its_own_parameters() {
    use Entry::{Known as K, Unknown as U};
    let mut sys = LinearDelaySystem::paper_example(1.0);
    sys.state.delayed = vec![tdfilter::model::DelayedTerm {
        delay: 2.5,
        a_delay: vec![vec![K(0.0), K(0.0)], vec![U("gamma".into()), K(-0.1)]],
    }];
    let e = extend(&sys).unwrap();
    assert_eq!(e.parameters, ["theta", "gamma"]);
    assert_eq!(e.state_delays(), [1.0, 2.5]);
    assert_eq!(e.extra_delays.len(), 1);
    let extra = &e.extra_delays[0];
    assert_eq!(extra.a1d[(1, 1)], -0.1);
    assert_eq!(extra.a1d[(1, 0)], 0.0);
    let terms = extra.a2.terms();
    assert_eq!(terms.len(), 1);
    assert_eq!((terms[0].i, terms[0].j, terms[0].k), (1, 3, 0));
    assert_eq!(e.delayed_components(), 2); // x2 (a_delay, θ) and x1 (γ), x2 (−0.1)
    let model = e.dyn_model().unwrap();
    assert_eq!(model.extra_delays().len(), 1);
    // the ekf takes it (a bilinear model: the full recursion)
    let p = Prior::<Dyn>::gaussian(DVector::zeros(4), DMatrix::identity(4, 4)).unwrap();
    let mut ekf = DelayEkf::new(model, &p, Grid::new(0.0, 0.1).unwrap()).unwrap();
    for _ in 0..40 {
        ekf.step(&DVector::from_element(1, 0.3)).unwrap();
    }
    assert!(ekf.mean().iter().all(|v| v.is_finite()));
    // a further term without the first is refused by name
    sys.state.a_delay.clear();
    let err = extend(&sys).unwrap_err().to_string();
    assert!(err.contains("model.delayed"), "{err}");
}

/// The Theorem 1 filters take one delay: they refuse two by name rather than ignore one.
#[test]
fn the_theorem1_filters_refuse_two_delays_by_name() {
    let model = two_delays(0.05, 0.2);
    let grid = Grid::new(0.0, DT).unwrap();
    let err = tdfilter::Filter::new(model, &prior(), grid)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("Theorem 1") && err.contains("P(t, t - h)"),
        "{err}"
    );
}

/// The chain has a chain of stages per delayed term: with `k = d` stages of one step each
/// (rate `1/dt`), Euler's stages are a shift register and the chain of two equal delays
/// is the exact filter; with two different delays it approaches the exact filter as its
/// stages grow.
#[test]
fn the_chain_of_two_delays_approaches_the_exact_filter() {
    use tdfilter::estimators::ErlangChain;
    let grid = Grid::new(0.0, DT).unwrap();
    let gap = |model: &DelayModel<Const<2>, Const<1>>, stages: usize| {
        let ys = record(model, 600, 0);
        let mut exact = DelayEkf::new(model.clone(), &prior(), grid).unwrap();
        let mut chain = ErlangChain::new(model.clone(), &prior(), grid, stages).unwrap();
        let mut worst: f64 = 0.0;
        for y in &ys {
            exact.step(y).unwrap();
            chain.step(y).unwrap();
            for i in 0..2 {
                worst = worst.max((chain.mean()[i] - exact.mean()[i]).abs());
            }
        }
        (worst, (chain.loglik() - exact.loglik()).abs())
    };
    let equal = gap(&two_delays(0.1, 0.1), 10);
    assert!(equal.0 < 1e-8 && equal.1 < 1e-7, "{equal:?}");
    // (Euler's stages are stable for k/h dt <= 1: at most the shorter delay's 10 steps)
    let model = two_delays(0.1, 0.3);
    let (coarse, fine) = (gap(&model, 2), gap(&model, 10));
    assert!(
        fine.0 < coarse.0 && fine.1 < coarse.1,
        "{coarse:?} vs {fine:?}"
    );
}

/// The particle filter reads each delayed term's own lag of its particles' histories:
/// with many particles its mean follows the exact filter's, within a few of its Monte
/// Carlo standard errors, with the delays either way round.
#[test]
fn the_particle_filter_of_two_delays_follows_the_exact_filter() {
    use tdfilter::estimators::ParticleFilter;
    let grid = Grid::new(0.0, DT).unwrap();
    for (h1, h2) in [(0.05, 0.2), (0.2, 0.05)] {
        let model = two_delays(h1, h2);
        let ys = record(&model, 400, 0);
        let particles = 4000;
        let mut pf = ParticleFilter::new(model.clone(), &prior(), grid, particles, 7).unwrap();
        let mut ekf = DelayEkf::new(model, &prior(), grid).unwrap();
        let mut worst: f64 = 0.0;
        for y in &ys {
            pf.step(y).unwrap();
            ekf.step(y).unwrap();
            for i in 0..2 {
                // the Monte Carlo error of a weighted mean, an effective sample size of a
                // third of the particles
                let se = (3.0 * ekf.cov()[(i, i)] / particles as f64).sqrt();
                worst = worst.max((pf.mean()[i] - ekf.mean()[i]).abs() / se);
            }
        }
        assert!(
            worst < 5.0,
            "({h1}, {h2}): the worst step is {worst:.2} standard errors off"
        );
    }
}

/// A scalar delayed system with a fast and a slow delayed feedback, sampled every 0.05
/// and integrated on the record's grid (`substeps = 1`: the test's cost):
/// `dx = (-x - 0.8 x(t - 0.4) + 0.5 x(t - 1.5)) dt + s dW`, `y_k = x(t_k) + v_k`.
const TWO_DELAYS: &str = r#"
[model]
delay   = 0.4
a0      = [0.0]
a       = [["a"]]
a_delay = [["b"]]
b       = [["s"]]

[[model.delayed]]
delay   = 1.5
a_delay = [["c"]]

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = ["sigma_v"]
samples   = "point"

[parameters.a]
value = -1.0
[parameters.b]
value = -0.8
[parameters.c]
value = 0.5
[parameters.s]
value = 1.0
[parameters.sigma_v]
value = 0.3

[truth]
x0      = [0.0]
history = [0.0]

[filter]
start   = "stationary"
variant = "ekf"

[run]
horizon  = 99.95
dt       = 0.05
substeps = 1
seed     = 3
"#;

/// `fit` profiles two state delays jointly (`--delay h=.. --delay h2=..`): the grid over
/// the pair, each delay's interval with the other maximised out, the pair's χ²₂ region;
/// and at the best pair the constants' optimum is the brute-force one — no point of a
/// grid around it over the three constants is more likely.
#[test]
fn the_joint_profile_of_two_delays_and_its_brute_force_optimum() {
    use tdfilter::io::scenario::Scenario;
    use tdfilter::run::Record;
    use tdfilter::studies::fit::{DelayKind, FitRequest, Fitted, candidates};
    use tdfilter::{Estimator, EstimatorSpec};
    let v = Scenario::from_toml(TWO_DELAYS).unwrap().validate().unwrap();
    let record = Record::simulated(&v, 3).unwrap();
    let request = FitRequest {
        constants: ["b", "c", "s"].iter().map(|c| c.parse().unwrap()).collect(),
        delays: vec![
            (
                DelayKind::Further(0),
                candidates(1.1, 1.9, 0.2, 0.05).unwrap(),
            ),
            (DelayKind::State, candidates(0.2, 0.6, 0.1, 0.05).unwrap()),
        ],
        ..FitRequest::default()
    };
    let fit = request
        .prepare(&v, record, EstimatorSpec::new(Estimator::Ekf, 0))
        .unwrap();
    assert_eq!(fit.kind(), DelayKind::State, "h is the grid's columns");
    let fitted = fit.run().unwrap();
    let Fitted::Joint(joint) = &fitted else {
        panic!("two delays profile jointly")
    };
    assert_eq!(joint.second, DelayKind::Further(0));
    assert_eq!(joint.loglik.len(), 5);
    assert_eq!(joint.loglik[0].len(), 5);
    assert_eq!(
        joint.in_region(0.4, 1.5),
        Some(true),
        "the truth is in the region"
    );
    let h = joint.report.delay.as_ref().unwrap();
    let h2 = joint.second_delay.as_ref().unwrap();
    for (d, truth) in [(h, 0.4), (h2, 1.5)] {
        // an open end reaches beyond the grid: it excludes nothing there
        let (lo, hi) = d.ci95;
        assert!(
            lo.is_none_or(|lo| lo < truth) && hi.is_none_or(|hi| truth < hi),
            "{truth} in {:?}",
            d.ci95
        );
    }
    // every cell's ℓ is at most the peak, and the peak is the best pair's
    let peak = joint.peak();
    assert_eq!(peak, joint.report.mle.evaluation.loglik);
    let json = fitted.to_json(0, 0.0);
    assert_eq!(json["profiled"], "delay,delay2");
    assert!(json["delay2"]["ci95"][0].is_number(), "{}", json["delay2"]);
    assert_eq!(json["joint"]["delay2s"].as_array().unwrap().len(), 5);
    assert!(
        (json["joint"]["region95"].as_f64().unwrap() - (peak - 2.995_732_273_553_991)).abs() < 1e-9
    );
    // the brute-force optimum over the constants at the best pair
    let mle = &joint.report.mle;
    let (hb, h2b) = (h.grid_best.0, h2.grid_best.0);
    let at = fit.problem().at_delay(DelayKind::Further(0), h2b).unwrap();
    let se: Vec<f64> = mle.se.iter().map(|s| s.unwrap()).collect();
    let steps = [-1.0, -0.3, 0.0, 0.3, 1.0];
    let mut best = f64::NEG_INFINITY;
    for &i in &steps {
        for &j in &steps {
            for &k in &steps {
                let values = [
                    mle.values[0] + i * se[0],
                    mle.values[1] + j * se[1],
                    mle.values[2] * (k * se[2]).exp(),
                ];
                best = best.max(at.loglik(hb, &values).unwrap().loglik);
            }
        }
    }
    assert!(
        best <= mle.evaluation.loglik + 1e-6,
        "a grid point beats the optimum: {best} against {}",
        mle.evaluation.loglik
    );
    assert_eq!(
        at.loglik(hb, &mle.values).unwrap().loglik,
        mle.evaluation.loglik
    );
}

/// The fast phases hold with several delays: the linear `ekf` of two delays reaches its
/// steady state on a full record, as the one-delay filter does.
#[test]
fn the_ekf_of_two_delays_reaches_its_steady_state() {
    let model = two_delays(0.05, 0.2);
    let ys = record(&model, 3000, 0);
    let mut ekf = DelayEkf::new(model, &prior(), Grid::new(0.0, DT).unwrap()).unwrap();
    for y in &ys {
        ekf.step(y).unwrap();
    }
    let since = ekf.steady_since();
    assert!(since.is_some_and(|k| k < 2000), "steady since {since:?}");
}

/// ... and on an integration grid (samples every 9 steps, nothing observed between, model.md
/// §4), where the steady state is periodic.
#[test]
fn the_ekf_of_two_delays_reaches_its_periodic_steady_state() {
    let model = two_delays(0.09, 0.36);
    let ys: Vec<Vector<1>> = record(&model, 3000 * 9, 0)
        .into_iter()
        .enumerate()
        .map(|(k, y)| {
            if k % 9 == 0 {
                y
            } else {
                Vector::<1>::new(f64::NAN)
            }
        })
        .collect();
    for (label, m) in [
        ("one", {
            let c = model.coefficients().clone();
            DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), 0.09, 0.0).unwrap()
        }),
        ("two", model.clone()),
    ] {
        let mut ekf = DelayEkf::new(m, &prior(), Grid::new(0.0, DT).unwrap())
            .unwrap()
            .sampled_every(9);
        for y in &ys {
            ekf.step(y).unwrap();
        }
        let since = ekf.steady_since();
        assert!(
            since.is_some_and(|k| k < 20_000),
            "{label}: steady since {since:?}"
        );
    }
}

/// The test of a joint profile's first delayed term when the second delay is held at one
/// candidate: the null is the model without the term, maximised at the second delay's
/// candidate (not at the first's best value), and the χ² law is approximate since the
/// removed term's delay was profiled. A fit's saved model holds that candidate too.
#[test]
fn the_test_of_a_joint_profiles_term_and_its_saved_model_hold_the_second_delays_candidate() {
    use tdfilter::io::scenario::Scenario;
    use tdfilter::run::Record;
    use tdfilter::studies::fit::{DelayKind, FitRequest, Fitted, candidates};
    use tdfilter::{Estimator, EstimatorSpec};
    let text = TWO_DELAYS.replace("horizon  = 99.95", "horizon  = 49.95");
    let v = Scenario::from_toml(&text).unwrap().validate().unwrap();
    let record = Record::simulated(&v, 5).unwrap();
    let request = FitRequest {
        constants: ["b", "c"].iter().map(|c| c.parse().unwrap()).collect(),
        delays: vec![
            (DelayKind::State, candidates(0.3, 0.5, 0.1, 0.05).unwrap()),
            (DelayKind::Further(0), vec![1.6]),
        ],
        without_delay: Some(DelayKind::State),
        ..FitRequest::default()
    };
    let fit = request
        .prepare(&v, record, EstimatorSpec::new(Estimator::Ekf, 0))
        .unwrap();
    let fitted = fit.run().unwrap();
    let Fitted::Joint(joint) = &fitted else {
        panic!("two delays profile jointly")
    };
    let test = joint.without_delay.as_ref().unwrap();
    let null = fit
        .problem()
        .without_delayed_term(DelayKind::State)
        .unwrap()
        .profiling(DelayKind::Further(0))
        .unwrap()
        .maximise(1.6)
        .unwrap();
    assert_eq!(test.loglik, null.evaluation.loglik);
    assert!(test.approximate);
    let model = fit.model(&fitted);
    assert_eq!(model.further_delays, [(0, 1.6)]);
}

/// A further delay that is not a whole number of steps is refused when the scenario is
/// read, naming where it stands.
#[test]
fn a_further_delay_between_grid_points_is_refused_by_its_field() {
    use tdfilter::io::scenario::Scenario;
    let text = TWO_DELAYS.replace("delay   = 1.5", "delay   = 1.53");
    let err = Scenario::from_toml(&text)
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(err.contains("model.delayed[0].delay"), "{err}");
}

/// A joint profile computed in blocks of rows (as Dask's workers do) and assembled: each
/// block's text carries its cells bit for bit; the assembled profile is the one computed
/// whole but for the cells of a block's first row (started afresh, not from the row
/// before), which agree to the optimisers' tolerance; blocks of another grid, missing or
/// repeated rows are refused.
#[test]
fn a_joint_profile_assembled_from_blocks_of_rows_is_the_whole_one() {
    use tdfilter::io::scenario::Scenario;
    use tdfilter::run::Record;
    use tdfilter::studies::fit::{DelayKind, FitRequest, Fitted, JointRows, candidates};
    use tdfilter::{Estimator, EstimatorSpec};
    let v = Scenario::from_toml(TWO_DELAYS).unwrap().validate().unwrap();
    let record = Record::simulated(&v, 4).unwrap();
    let request = FitRequest {
        constants: ["b", "c", "s"].iter().map(|c| c.parse().unwrap()).collect(),
        delays: vec![
            (DelayKind::State, candidates(0.2, 0.6, 0.1, 0.05).unwrap()),
            (
                DelayKind::Further(0),
                candidates(1.1, 1.9, 0.2, 0.05).unwrap(),
            ),
        ],
        ..FitRequest::default()
    };
    let fit = request
        .prepare(&v, record, EstimatorSpec::new(Estimator::Ekf, 0))
        .unwrap();
    let Fitted::Joint(whole) = fit.run().unwrap() else {
        panic!("a joint profile")
    };
    // blocks of 2, 2 and 1 rows, through their text, given out of order
    let blocks: Vec<JointRows> = [0..2, 2..4, 4..5]
        .into_iter()
        .map(|b| {
            let block = fit.run_rows(b).unwrap();
            let back = JointRows::from_text(&block.to_text()).unwrap();
            assert_eq!(back, block, "the text is the block bit for bit");
            back
        })
        .rev()
        .collect();
    let Fitted::Joint(assembled) = fit.run_from_rows(blocks.clone()).unwrap() else {
        panic!("a joint profile")
    };
    for (i, (a, w)) in assembled.loglik.iter().zip(&whole.loglik).enumerate() {
        for (x, y) in a.iter().zip(w) {
            if i < 2 {
                assert_eq!(
                    x, y,
                    "row {i}: the first block is the whole profile's first rows"
                );
            } else {
                assert!((x - y).abs() < 1e-5, "row {i}: {x} against {y}");
            }
        }
    }
    assert_eq!(
        assembled.report.delay.as_ref().map(|d| d.grid_best.0),
        whole.report.delay.as_ref().map(|d| d.grid_best.0)
    );
    for (a, w) in assembled
        .report
        .mle
        .values
        .iter()
        .zip(&whole.report.mle.values)
    {
        assert!((a - w).abs() < 1e-4, "{a} against {w}");
    }
    // a missing block, a repeated one, another grid's
    assert!(fit.run_from_rows(blocks[..2].to_vec()).is_err());
    let mut repeated = blocks.clone();
    repeated.push(blocks[0].clone());
    assert!(fit.run_from_rows(repeated).is_err());
    let mut other = blocks.clone();
    other[0].second[0] += 0.05;
    assert!(fit.run_from_rows(other).is_err());
    assert!(fit.run_rows(4..6).is_err(), "rows beyond the grid");
}

/// Every cell of a joint profile is at least the optimum a cold start finds there (the
/// profile is the maximum over the constants, model.md §9 "The profile over several
/// modes"): on the ENSO record with five constants, where a cell started from the row
/// before's optimum can climb to a lower mode (0.06–0.57 below, at h = 1 and h2 = 3..8, the
/// grid's column pass and each row's fresh first cell lift it).
#[test]
fn every_cell_of_a_joint_profile_is_at_least_its_cold_optimum() {
    use tdfilter::io::scenario::Scenario;
    use tdfilter::studies::fit::{DelayKind, FittedConstant, Problem};
    use tdfilter::{Estimator, EstimatorSpec};
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/");
    let text = std::fs::read_to_string(format!("{root}elnino-two-delays.toml")).unwrap();
    let v = Scenario::from_toml(&text).unwrap().validate().unwrap();
    let csv = std::fs::read(format!("{root}records/elnino-nino12.csv")).unwrap();
    let record =
        tdfilter::io::csv::read_record(csv.as_slice(), "elnino-nino12.csv", 1, 0, 1.0).unwrap();
    let constants: Vec<FittedConstant> = ["a", "b", "c", "s", "sigma_v"]
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    let p =
        Problem::from_case(&v, record, EstimatorSpec::new(Estimator::Ekf, 0), constants).unwrap();
    let (h, h2) = ([1.0, 2.0], [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let joint = p.joint_profile(&h, DelayKind::Further(0), &h2).unwrap();
    for (i, &b) in h2.iter().enumerate() {
        let at = p.at_delay(DelayKind::Further(0), b).unwrap();
        for (j, &a) in h.iter().enumerate() {
            let cold = at.maximise(a).unwrap().evaluation.loglik;
            assert!(
                // within the profile's mode tolerance (1e-3, far below what moves an
                // interval): a simplex's optimum is not exact either
                joint.loglik[i][j] >= cold - 1e-3,
                "(h, h2) = ({a}, {b}): {} below the cold optimum {cold}",
                joint.loglik[i][j]
            );
        }
    }
}

//! The model class a real record needs (model.md §2 "The start", §3 "Names", §4 "Noise
//! per sample"): a name in any coefficient, the noise per sample, the stationary and the
//! diffuse starts — each checked against what it must equal.
#![cfg(feature = "optimise")]

#[macro_use]
mod common;

use approx::assert_relative_eq;
use tdfilter::io::scenario::Scenario;
use tdfilter::model::{Entry, NameRole};
use tdfilter::run::Record;
use tdfilter::studies::fit::{DelayKind, FittedConstant, Problem};
use tdfilter::{Error, Estimator, EstimatorSpec};

/// A scalar delayed oscillator sampled coarsely: `dx = (a x + b x(t-h)) dt + s dW`,
/// `y_k = x_k + v_k`, `sd v_k = sigma_v` — every coefficient a name with a value.
const OSCILLATOR: &str = concat!(
    r#"
[model]
delay   = 0.6
a0      = [0.0]
a       = [["a"]]
a_delay = [["b"]]
b       = [["s"]]

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = ["sigma_v"]

[parameters.a]
value = -0.8
[parameters.b]
value = -0.5
[parameters.s]
value = 0.7
[parameters.sigma_v]
value = 0.2

"#,
    scalar_stationary_ekf!(),
    r#"
[run]
horizon = 400.0
dt      = 0.2
seed    = 11
"#
);

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text).expect("a valid scenario")
}

fn ekf() -> EstimatorSpec {
    EstimatorSpec::new(Estimator::Ekf, 0)
}

#[test]
fn a_name_with_a_value_is_that_constant_everywhere() {
    let named = scenario(OSCILLATOR).validate().unwrap().model;
    let numbers = OSCILLATOR
        .replace(r#"[["a"]]"#, "[[-0.8]]")
        .replace(r#"[["b"]]"#, "[[-0.5]]")
        .replace(r#"[["s"]]"#, "[[0.7]]")
        .replace(r#"["sigma_v"]"#, "[0.2]")
        .replace("[parameters.a]\nvalue = -0.8\n", "")
        .replace("[parameters.b]\nvalue = -0.5\n", "")
        .replace("[parameters.s]\nvalue = 0.7\n", "")
        .replace("[parameters.sigma_v]\nvalue = 0.2\n", "");
    let known = scenario(&numbers).validate().unwrap().model;
    // bit for bit: the same numbers reach the same places
    assert_eq!(named, known);
    assert!(named.parameters.is_empty());
}

#[test]
fn the_noise_per_sample_is_the_factor_sigma_sqrt_dt() {
    let v = scenario(OSCILLATOR).validate().unwrap();
    // model.md §4: B = sigma_v sqrt(dt), so that a sample's noise variance R/dt is sigma_v²
    assert_relative_eq!(
        v.model.obs_b[(0, 0)],
        0.2 * 0.2_f64.sqrt(),
        max_relative = 1e-15
    );
    let r_dt = v.model.obs_b[(0, 0)].powi(2) / v.run.dt;
    assert_relative_eq!(r_dt, 0.04, max_relative = 1e-14);
    let both = OSCILLATOR.replace(
        "noise_std = [\"sigma_v\"]",
        "noise_std = [\"sigma_v\"]\nb = [[0.1]]",
    );
    let err = scenario(&both).validate().unwrap_err().to_string();
    assert!(err.contains("not both"), "{err}");
}

#[test]
fn a_name_where_only_a_constant_can_stand_needs_a_value_and_says_so() {
    let text = OSCILLATOR.replace("a         = [[1.0]]", "a         = [[\"gain\"]]");
    match scenario(&text).validate() {
        Err(Error::ConstantOnly { name, position }) => {
            assert_eq!(
                (name.as_str(), position.as_str()),
                ("gain", "observation.a[0][0]")
            );
        }
        other => panic!("expected ConstantOnly, got {other:?}"),
    }
    // in a_delay a name without a value is a parameter of the extended state
    let text = OSCILLATOR
        .replace("[parameters.b]\nvalue = -0.5\n", "")
        .replace(
            "start   = \"stationary\"\n",
            "m0 = [0.0, 0.0]\np0 = [[1.0, 0.0], [0.0, 1.0]]\n",
        )
        .replace("[truth]\n", "[truth]\nparameters = { b = -0.5 }\n");
    let v = scenario(&text).validate().unwrap();
    assert_eq!(v.model.parameters, vec!["b".to_string()]);
    let roles = scenario(&text).system().names();
    assert!(roles.contains(&("a".into(), NameRole::Parameter)));
    assert!(roles.contains(&("s".into(), NameRole::NoiseFactor)));
    assert!(roles.contains(&("b".into(), NameRole::Parameter)));
}

#[test]
fn a_value_and_an_intensity_together_are_refused() {
    let text = OSCILLATOR.replace(
        "[parameters.a]\nvalue = -0.8\n",
        "[parameters.a]\nvalue = -0.8\nintensity = 0.1\n",
    );
    let err = scenario(&text).validate().unwrap_err().to_string();
    assert!(
        err.contains("parameters.a") && err.contains("intensity"),
        "{err}"
    );
}

#[test]
fn the_truth_may_give_a_constant_another_value_than_the_filter() {
    let v = scenario(OSCILLATOR).validate().unwrap();
    let other = scenario(&OSCILLATOR.replace(
        "[truth]\nx0      = [0.0]\n",
        "[truth]\nparameters = { a = -2.0 }\nx0      = [0.0]\n",
    ))
    .validate()
    .unwrap();
    let (r1, r2) = (
        Record::simulated(&v, 3).unwrap(),
        Record::simulated(&other, 3).unwrap(),
    );
    let (y1, y2): (Vec<&[f64]>, Vec<&[f64]>) = (r1.samples().collect(), r2.samples().collect());
    assert_eq!(y1[0], y2[0], "the same noise at the first sample");
    assert_ne!(y1[5], y2[5], "the truth's own drift afterwards");
    // the filter's model is the scenario's value either way
    assert_eq!(v.model, other.model);
}

/// The stationary law solves `Σ = F Σ Fᵀ + Q̃`: from it a step with no sample (a pure
/// prediction) returns the same mean and covariance of `x`.
#[test]
fn the_stationary_start_is_invariant_under_the_prediction() {
    let v = scenario(OSCILLATOR).validate().unwrap();
    let mut est = v.estimator(ekf()).unwrap();
    let (m0, p0) = (est.m().to_vec(), est.p().to_vec());
    for _ in 0..50 {
        est.step(&[f64::NAN]).unwrap();
        assert_relative_eq!(est.m()[0], m0[0], epsilon = 1e-12);
        assert_relative_eq!(est.p()[0], p0[0], max_relative = 1e-10);
    }
}

/// The stationary variance against the long-run variance of a simulation: within
/// sampling error (here ≈ 1.5 % relative for 10⁶ steps whose correlation time is ≈ 10
/// steps; the tolerance is 6 %, four of those).
#[test]
fn the_stationary_start_is_the_long_run_variance_of_a_simulation() {
    let text = OSCILLATOR.replace("horizon = 400.0", "horizon = 200000.0");
    let v = scenario(&text).validate().unwrap();
    let est = v.estimator(ekf()).unwrap();
    let stationary = est.p()[0];
    let record = Record::simulated(&v, 5).unwrap();
    // x is not in the record: y = x + v, Var y = Var x + sigma_v²
    let y: Vec<f64> = record.samples().map(|y| y[0]).collect();
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let var_y = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (y.len() - 1) as f64;
    let var_x = var_y - 0.2 * 0.2;
    assert!(mean.abs() < 0.05, "the stationary mean is 0: {mean}");
    assert_relative_eq!(var_x, stationary, max_relative = 0.06);
}

#[test]
fn an_unstable_model_has_no_stationary_start() {
    let text = OSCILLATOR.replace("value = -0.8", "value = 0.8");
    let v = scenario(&text).validate().unwrap();
    let err = v.estimator(ekf()).err().expect("refused").to_string();
    assert!(
        err.contains("not stable") && err.contains("stationary"),
        "{err}"
    );
}

#[test]
fn the_other_starts_are_the_ekfs_only() {
    let v = scenario(OSCILLATOR).validate().unwrap();
    let err = v
        .estimator(EstimatorSpec::new(Estimator::GaussianClosure, 0))
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("filter.start") && err.contains("ekf"), "{err}");
}

/// A number the start does not read is refused, naming it (it was silently replaced: the
/// stationary start with `m0 = [5.0]` gave the same likelihood as without it).
#[test]
fn a_start_refuses_the_numbers_it_does_not_read() {
    for (start, line, field) in [
        ("stationary", "m0 = [5.0]", "filter.m0"),
        ("stationary", "p0 = [[1e3]]", "filter.p0"),
        ("stationary", "history = [1.0]", "filter.history"),
        (
            "stationary",
            "cross_covariance0 = [[1.0]]",
            "filter.cross_covariance0",
        ),
        (
            "diffuse",
            "cross_covariance0 = [[1.0]]",
            "filter.cross_covariance0",
        ),
        ("diffuse", "p0 = [[1.0]]", "filter.p0"),
    ] {
        let text = OSCILLATOR.replace(
            "start   = \"stationary\"",
            &format!("start   = \"{start}\"\n{line}"),
        );
        let err = scenario(&text).validate().unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{field}: the {start} start")) && err.contains("leave it out"),
            "{start}, {line}: {err}"
        );
    }
    // what a start reads is taken: the diffuse start's m0 and history
    let text = OSCILLATOR.replace(
        "start   = \"stationary\"",
        "start   = \"diffuse\"\nm0 = [1.0]\nhistory = [0.5]",
    );
    scenario(&text).validate().unwrap();
}

/// The diffuse start leaves out the first samples until `n` components are observed
/// (here `n = 1`: the first sample), and `fit` counts what is left.
#[test]
fn the_diffuse_start_leaves_out_its_burn_in() {
    let text = OSCILLATOR.replace("start   = \"stationary\"", "start   = \"diffuse\"");
    let s = scenario(&text);
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 2).unwrap();
    let problem =
        Problem::from_case(&s.validate().unwrap(), record.clone(), ekf(), vec![]).unwrap();
    let points = problem.profile(&[0.6]).unwrap();
    let report = problem.report(&[0.6], &points).unwrap();
    assert_eq!(report.burn_in, 1);
    assert_eq!(report.nobs, record.samples().count() - 1);
    // the samples after the burn-in: the same as the stationary start's, up to the
    // start's influence, which a long record forgets (a loose check of the sign and scale)
    let stationary = Problem::from_case(
        &scenario(OSCILLATOR).validate().unwrap(),
        record,
        ekf(),
        vec![],
    )
    .unwrap()
    .profile(&[0.6])
    .unwrap();
    let (l_diffuse, l_stationary) = (
        points[0].1.as_ref().unwrap().evaluation.loglik,
        stationary[0].1.as_ref().unwrap().evaluation.loglik,
    );
    assert!(
        (l_diffuse - l_stationary).abs() < 5.0,
        "{l_diffuse} vs {l_stationary}"
    );
}

/// A free undelayed coefficient and a noise per sample fitted together: each estimate
/// inside its own interval, the truth inside at this seed, the criteria counted.
#[test]
fn any_coefficient_is_fitted_by_maximum_likelihood() {
    let s = scenario(OSCILLATOR);
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 4).unwrap();
    let names = ["a", "sigma_v"].map(|n| n.parse::<FittedConstant>().unwrap());
    // start away from the truth
    let s = scenario(
        &OSCILLATOR
            .replace("value = -0.8", "value = -0.3")
            .replace("value = 0.2", "value = 0.5"),
    );
    let problem =
        Problem::from_case(&s.validate().unwrap(), record, ekf(), names.to_vec()).unwrap();
    let points = problem.profile(&[0.6]).unwrap();
    let report = problem.report(&[0.6], &points).unwrap();
    for (i, truth) in [-0.8, 0.2].into_iter().enumerate() {
        let (lo, hi) = report.mle.ci95[i].expect("an interior optimum");
        let x = report.mle.values[i];
        assert!(
            lo < x && x < hi,
            "{} = {x} outside [{lo}, {hi}]",
            report.names[i]
        );
        assert!(
            lo < truth && truth < hi,
            "{} truth {truth} outside [{lo}, {hi}]",
            report.names[i]
        );
    }
    assert!(
        report.mle.values[1] > 0.0,
        "a noise factor is fitted positive"
    );
    assert_eq!(report.fitted, 2);
    assert_relative_eq!(
        report.aic(),
        4.0 - 2.0 * report.mle.evaluation.loglik,
        max_relative = 1e-15
    );
    let json = report.to_json(0, 0.0);
    assert_eq!(json["start"], "stationary");
    assert!(json["bic"].as_f64().unwrap() > json["aic"].as_f64().unwrap());
}

#[test]
fn the_fittable_names_are_listed_with_where_they_stand() {
    let list = tdfilter::studies::fit::fittable(&scenario(OSCILLATOR).system()).unwrap();
    let names: Vec<&str> = list.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["b", "a", "s", "sigma_v"]);
    // the common scales are offered only where the factors hold no names
    let text = OSCILLATOR
        .replace(r#"b       = [["s"]]"#, "b       = [[0.7]]")
        .replace("[parameters.s]\nvalue = 0.7\n", "");
    let list = tdfilter::studies::fit::fittable(&scenario(&text).system()).unwrap();
    assert!(list.iter().any(|(n, _)| n == "model.b"));
    assert!(!list.iter().any(|(n, _)| n == "observation.b"));
    let _ = Entry::known([1.0]);
}

/// Forecasts over many seeds: the ±2σ band of a sample `j` steps past the record holds
/// it in ≈ 95.4 % of records (Gaussian; the binomial standard error over 900 cases is
/// 0.7 %, the accepted range [93 %, 97.5 %] about three of those).
#[test]
fn forecasts_have_their_stated_coverage() {
    let (record_len, ahead) = (400usize, 20usize);
    let text = OSCILLATOR.replace("horizon = 400.0", "horizon = 84.0"); // 420 steps of 0.2
    let s = scenario(&text);
    let v = s.validate().unwrap();
    let (mut inside, mut cases) = (0usize, 0usize);
    for seed in 1..=300u64 {
        let full = Record::simulated(&v, seed).unwrap();
        let y: Vec<f64> = full.samples().map(|y| y[0]).collect();
        let past = Record::new(full.t0(), full.dt(), 1, y[..record_len].to_vec()).unwrap();
        let problem = Problem::from_case(&s.validate().unwrap(), past, ekf(), vec![]).unwrap();
        let forecast = problem.forecast(0.6, &[], ahead).unwrap();
        assert_eq!(forecast.rows.len(), ahead + 1);
        for j in [0usize, 4, 19] {
            let p = &forecast.rows[j];
            let truth = y[record_len + j];
            cases += 1;
            inside += usize::from((truth - p.mean_y[0]).abs() <= 2.0 * p.var_y[0].sqrt());
        }
    }
    let coverage = inside as f64 / cases as f64;
    eprintln!("forecast ±2σ coverage {coverage} over {cases} cases");
    assert!((0.93..=0.975).contains(&coverage), "coverage {coverage}");
}

/// The forecast's first row is the filter's state after the record's last sample, bit for
/// bit (the same run), and far ahead it tends to the stationary law.
#[test]
fn a_forecast_continues_the_filter_and_forgets_the_record() {
    let s = scenario(OSCILLATOR);
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 8).unwrap();
    let mut est = v.estimator(ekf().horizon(record.steps())).unwrap();
    for y in record.samples() {
        est.step(y).unwrap();
    }
    let problem = Problem::from_case(&s.validate().unwrap(), record, ekf(), vec![]).unwrap();
    let forecast = problem.forecast(0.6, &[], 500).unwrap();
    assert_eq!(forecast.rows[0].mean_z, est.m().to_vec());
    assert_eq!(forecast.rows[0].var_z[0], est.p()[0]);
    let stationary = v.estimator(ekf()).unwrap().p()[0];
    let last = forecast.rows.last().unwrap();
    assert!(last.mean_z[0].abs() < 1e-6, "{}", last.mean_z[0]);
    assert_relative_eq!(last.var_z[0], stationary, max_relative = 1e-6);
    assert_relative_eq!(last.var_y[0], stationary + 0.04, max_relative = 1e-6);
}

/// The normalised innovations of the true model are white with unit variance; a model
/// with the wrong delay leaves structure the Ljung–Box test finds.
#[test]
fn residual_checks_pass_the_true_model_and_reject_a_wrong_delay() {
    let text = OSCILLATOR.replace("horizon = 400.0", "horizon = 1000.0");
    let s = scenario(&text);
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 6).unwrap();
    let problem = Problem::from_case(&s.validate().unwrap(), record, ekf(), vec![]).unwrap();
    let good = problem.residuals(0.6, &[], None).unwrap();
    let c = good.components[0];
    assert_eq!(c.n, 5001);
    assert_eq!(good.lags, 10);
    assert!(c.mean.abs() < 3.0 / (c.n as f64).sqrt(), "{c:?}");
    assert!(
        (c.variance - 1.0).abs() < 3.0 * (2.0 / c.n as f64).sqrt(),
        "{c:?}"
    );
    assert!(c.p_value > 0.001, "{c:?}");
    let wrong = problem.residuals(3.0, &[], None).unwrap();
    assert!(
        wrong.components[0].p_value < 1e-6,
        "{:?}",
        wrong.components[0]
    );
}

/// The model without the delayed term: the names only `a_delay` held leave it, and the
/// likelihood-ratio statistic is large where the truth has the delayed feedback and small
/// where it has none.
#[test]
fn the_delayed_term_is_tested_against_the_model_without_it() {
    let names = ["a", "b", "s"].map(|n| n.parse::<FittedConstant>().unwrap());
    let delays = [0.4, 0.6, 0.8];
    let lr = |truth_b: f64, seed: u64| {
        let text = OSCILLATOR.replace(
            "[truth]\nx0      = [0.0]\n",
            &format!("[truth]\nparameters = {{ b = {truth_b:?} }}\nx0      = [0.0]\n"),
        );
        let s = scenario(&text);
        let record = Record::simulated(&s.validate().unwrap(), seed).unwrap();
        let problem =
            Problem::from_case(&s.validate().unwrap(), record, ekf(), names.to_vec()).unwrap();
        let points = problem.profile(&delays).unwrap();
        let report = problem.report(&delays, &points).unwrap();
        let without = problem.without_delayed_term(DelayKind::State).unwrap();
        let kept: Vec<String> = without.constants().iter().map(|c| c.to_string()).collect();
        assert_eq!(kept, ["a", "s"]);
        let test = report.test_delay(&without, DelayKind::State).unwrap();
        assert_eq!((report.fitted, test.fitted, test.df), (4, 2, 2));
        assert!(test.loglik <= report.mle.evaluation.loglik + 1e-9);
        test
    };
    let delayed = lr(-0.5, 9);
    assert!(delayed.p_value < 1e-6, "{delayed:?}");
    assert!(delayed.aic > 0.0);
    let none = lr(0.0, 9);
    assert!(none.p_value > 0.01, "{none:?}");
}

/// A name without a value in the undelayed `a` (model.md §3, rule 3): the truth's drift
/// `θ x(t)` is that of the known constant (the same path), the `ekf`, the `erlang-chain`
/// and the `pf` estimate θ online (the EKF and the chain linearise `θ x`, model.md §8), and
/// the Theorem 1 filters refuse it, naming `model.a`.
#[test]
fn a_name_without_a_value_in_a_is_estimated_online_by_the_ekf_the_chain_and_the_pf() {
    let text = OSCILLATOR
        .replace(
            "[parameters.a]\nvalue = -0.8\n",
            "[parameters.a]\nintensity = 1e-8\n",
        )
        .replace(
            "start   = \"stationary\"\n",
            "m0 = [0.0, -0.3]\np0 = [[1.0, 0.0], [0.0, 1.0]]\n",
        )
        .replace("[truth]\n", "[truth]\nparameters = { a = -0.8 }\n");
    let v = scenario(&text).validate().unwrap();
    assert_eq!(v.model.parameters, vec!["a".to_string()]);
    let record = Record::simulated(&v, 21).unwrap();
    let known = Record::simulated(&scenario(OSCILLATOR).validate().unwrap(), 21).unwrap();
    for (y, yk) in record.samples().zip(known.samples()) {
        assert_relative_eq!(y[0], yk[0], epsilon = 1e-9, max_relative = 1e-9);
    }
    let estimate = |spec: EstimatorSpec| {
        let mut est = v.estimator(spec).unwrap();
        for y in record.samples() {
            est.step(y).unwrap();
        }
        (est.m()[1], est.p()[3].sqrt())
    };
    let (ekf_a, ekf_sd) = estimate(ekf());
    assert!(ekf_sd < 0.2, "the record informs a: sd {ekf_sd}");
    assert!(
        (ekf_a + 0.8).abs() < 3.0 * ekf_sd,
        "ekf: {ekf_a} ± {ekf_sd}"
    );
    // one stage a step (h = 3 dt): the chain is then a shift register, the delay exact
    // (with the default 10 stages of 0.06 its Euler step of 0.2 is no delay at all)
    let chain = EstimatorSpec::new(Estimator::ErlangChain, 0).options(
        tdfilter::estimators::EstimatorOptions::default()
            .with("stages".parse().unwrap(), 3)
            .unwrap(),
    );
    let (chain_a, chain_sd) = estimate(chain);
    assert!(
        (chain_a + 0.8).abs() < 3.0 * chain_sd,
        "chain: {chain_a} ± {chain_sd}"
    );
    let pf = EstimatorSpec::new(Estimator::Pf, 5).options(
        tdfilter::estimators::EstimatorOptions::default()
            .with("particles".parse().unwrap(), 4000)
            .unwrap(),
    );
    let (pf_a, _) = estimate(pf);
    assert!(
        (pf_a - ekf_a).abs() < ekf_sd,
        "pf {pf_a} vs ekf {ekf_a} ± {ekf_sd}"
    );
    let err = v
        .estimator(EstimatorSpec::new(Estimator::GaussianClosure, 0))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("model.a") && err.contains("fit --fit"),
        "{err}"
    );
}

/// With a known input read by the observation (`du`, model.md §12) the residual checks
/// and the forecast use `A0 + du u_k`: at the truth the normalised innovations are
/// standard normal, and the forecast's sample mean is `A0 + du u_last + A m` (the last
/// input held).
#[test]
fn residuals_and_forecasts_read_the_input_the_observation_reads() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/dead-time.toml"
    ))
    .unwrap()
    .replace(
        "noise_std = [\"sigma_v\"]",
        "noise_std = [\"sigma_v\"]\ndu        = [[0.5]]",
    );
    let s = scenario(&text);
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 12).unwrap();
    let last = record.input(record.steps() - 1).unwrap()[0];
    let problem = Problem::from_case(&s.validate().unwrap(), record, ekf(), vec![]).unwrap();
    let r = problem.residuals(0.1, &[], None).unwrap();
    let c = r.components[0];
    assert!(c.mean.abs() < 3.0 / (c.n as f64).sqrt(), "{c:?}");
    assert!(
        (c.variance - 1.0).abs() < 3.0 * (2.0 / c.n as f64).sqrt(),
        "{c:?}"
    );
    let f = problem.forecast(0.1, &[], 5).unwrap();
    for row in &f.rows {
        assert_relative_eq!(
            row.mean_y[0],
            row.mean_z[0] + 0.5 * last,
            max_relative = 1e-12
        );
    }
}

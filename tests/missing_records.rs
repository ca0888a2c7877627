//! Missing samples over many seeds (model.md §10): with 20 % of the samples missing, the
//! error of the online θ estimate lies between that of the full record and that of no
//! record at all.

use rand::{RngExt, SeedableRng};
use tdfilter::io::scenario::Scenario;
use tdfilter::run::{Record, run};
use tdfilter::{Estimator, EstimatorSpec};

const SEEDS: u64 = 100;

/// θ RMSE at T over the seeds for each missing fraction, with the gaussian-closure on the
/// consistent example (h = 1, θ = -0.5), shortened to T = 10.
fn theta_rmse(fractions: &[f64]) -> Vec<f64> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/consistent-h1.toml"
    ))
    .unwrap()
    .replace("horizon = 20.0", "horizon = 10.0");
    let v = Scenario::from_toml(&text).unwrap().validate().unwrap();
    let theta = 2; // z = (x1, x2, theta)
    let mut sq = vec![0.0; fractions.len()];
    for seed in 0..SEEDS {
        let mut record = Record::recording(v.grid(), v.model.dim(), v.model.obs_dim(), true);
        let mut source = v.simulation(seed).unwrap();
        run::<_, _, tdfilter::Error>(&mut source, &mut [], v.run.steps.unwrap(), &mut record)
            .unwrap();
        let truth = record.truth(v.run.steps.unwrap()).unwrap()[theta];
        for (f, fraction) in fractions.iter().enumerate() {
            let mut mask = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + seed);
            let mut est = v
                .estimator(EstimatorSpec::new(Estimator::GaussianClosure, seed))
                .unwrap();
            let mut y = vec![0.0; v.model.obs_dim()];
            for k in 0..v.run.steps.unwrap() {
                y.copy_from_slice(record.sample(k).unwrap());
                if mask.random::<f64>() < *fraction {
                    y.fill(f64::NAN);
                }
                est.step(&y).unwrap();
            }
            sq[f] += (est.m()[theta] - truth).powi(2);
        }
    }
    sq.iter().map(|s| (s / SEEDS as f64).sqrt()).collect()
}

#[test]
fn with_a_fifth_of_the_samples_missing_the_theta_error_lies_between_full_and_none() {
    let rmse = theta_rmse(&[0.0, 0.2, 1.0]);
    let (full, fifth, none) = (rmse[0], rmse[1], rmse[2]);
    eprintln!(
        "theta RMSE at T over {SEEDS} seeds: full {full:.4}, 20 % missing {fifth:.4}, none {none:.4}"
    );
    // With nothing observed θ keeps its prior mean 0: the RMSE is |θ| = 0.5.
    approx::assert_relative_eq!(none, 0.5, max_relative = 1e-12);
    assert!(full < fifth && fifth < none, "{full} < {fifth} < {none}");
}

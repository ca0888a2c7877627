//! `RuntimeFilter::restart` and `boxed_clone` (what the Python package's reused estimator
//! rests on): a restarted estimator, or a copy made when it was new, is bit for bit the one
//! `runtime_estimator` builds anew, on every example scenario, for every estimator.
#![cfg(feature = "scenario")]

use tdfilter::estimators::{EstimatorOption, EstimatorOptions, RuntimeFilter};
use tdfilter::io::scenario::{Scenario, Validated};
use tdfilter::run::{Row, Sink, TableLayout, run};
use tdfilter::{Estimator, EstimatorSpec};

/// Every row of a run in the simulation's layout.
struct Rows {
    layout: TableLayout,
    values: Vec<f64>,
}

impl Sink for Rows {
    type Error = tdfilter::Error;
    fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
        self.layout.push(row, 0, &mut self.values);
        Ok(())
    }
}

/// The rows of `estimator` over the simulation of `seed`, and whether it failed.
fn rows(v: &Validated, estimator: &mut Box<dyn RuntimeFilter>, seed: u64) -> (Vec<u64>, bool) {
    let mut sink = Rows {
        layout: TableLayout::simulation_of(&v.model),
        values: Vec::new(),
    };
    let mut source = v.simulation(seed).unwrap();
    let outcome = run::<_, _, tdfilter::Error>(
        &mut source,
        std::slice::from_mut(estimator),
        v.run.steps.unwrap(),
        &mut sink,
    )
    .unwrap();
    let failed = outcome.failures.iter().any(Option::is_some);
    (sink.values.iter().map(|x| x.to_bits()).collect(), failed)
}

#[test]
fn a_restarted_estimator_is_the_one_built_anew_bit_for_bit() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples");
    let (mut restarted, mut copied) = (0, 0);
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let mut toml = Scenario::from_toml(&text).unwrap();
        toml.run.horizon = toml.run.horizon.map(|h| h.min(400.0 * toml.run.dt));
        let v = toml.validate().unwrap();
        for &e in Estimator::ALL {
            // a small particle filter: the point is the copy, not the estimate
            let options = match e {
                Estimator::Pf => EstimatorOptions::default()
                    .with(EstimatorOption::Particles, 50)
                    .unwrap(),
                _ => EstimatorOptions::default(),
            };
            let spec = EstimatorSpec::new(e, 5)
                .options(options)
                .horizon(v.run.steps.unwrap());
            let m = &v.model;
            let work = spec.work_per_step(m.dim(), v.run.delays.state, m.delayed_components());
            if work * v.run.steps.unwrap() as f64 > 2e8 {
                continue; // the EKF of the paper's d = 5000: the same code on a smaller d
            }
            let Ok(mut used) = v.estimator(spec) else {
                continue; // an estimator the scenario refuses
            };
            let copy = used.boxed_clone();
            // a first run on another record (to its end or its divergence)
            rows(&v, &mut used, 1);
            match used.restart(&v.prior) {
                Ok(()) => {
                    let mut fresh = v.estimator(spec).unwrap();
                    let name = format!("{} with {e}", path.display());
                    let (again, failed) = rows(&v, &mut used, 2);
                    let (expected, fresh_failed) = rows(&v, &mut fresh, 2);
                    assert_eq!(failed, fresh_failed, "{name}");
                    assert!(again == expected, "{name}: the restarted run differs");
                    restarted += 1;
                }
                Err(err) => {
                    assert!(
                        err.to_string().contains("built anew"),
                        "{}: {err}",
                        path.display()
                    );
                    // it is copied instead: the copy made when it was new runs as a new one
                    let name = format!("{} with {e}", path.display());
                    let mut copy =
                        copy.unwrap_or_else(|| panic!("{name}: neither restarts nor copies"));
                    let mut fresh = v.estimator(spec).unwrap();
                    let (again, failed) = rows(&v, &mut copy, 2);
                    let (expected, fresh_failed) = rows(&v, &mut fresh, 2);
                    assert_eq!(failed, fresh_failed, "{name}");
                    assert!(again == expected, "{name}: the copy's run differs");
                    copied += 1;
                }
            }
        }
    }
    // the Theorem 1 filters of every example restart, the others are copied (not a test
    // that skips everything)
    assert!(restarted >= 20, "only {restarted} estimators restarted");
    assert!(copied >= 10, "only {copied} estimators copied");
}

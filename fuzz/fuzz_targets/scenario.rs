//! The scenario loader: any bytes as a scenario file. Parse, validate, and for a valid
//! scenario build its estimator and simulator and take a few steps. Errors are fine;
//! panics and aborts are findings.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdfilter::run::{Record, run};
use tdfilter::io::scenario::Scenario;
use tdfilter::{Estimator, EstimatorSpec};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scenario) = Scenario::from_toml(text) else { return };
    let Ok(v) = scenario.validate() else { return };
    // Keep each input cheap: only small problems are run.
    if v.model.dim() > 8 || v.run.delays.state > 2_000 {
        return;
    }
    let spec = EstimatorSpec::new(Estimator::GaussianClosure, v.run.seed);
    let Ok(filter) = v.estimator(spec) else { return };
    let Ok(mut source) = v.simulation(v.run.seed) else { return };
    let Ok(steps) = v.run.horizon_steps() else { return };
    let mut record = Record::recording(v.grid(), v.model.dim(), v.model.obs_dim(), true);
    let _ = run::<_, _, tdfilter::Error>(&mut source, &mut [filter], steps.min(50), &mut record);
});

//! The `[input]` generators (model.md §12, "Generated inputs"): any bytes as TOML with an
//! `[input]` and a `[run]` table (a scenario's; other tables ignored), its input generated
//! for a bounded number of rows and 1-3 columns. Errors are fine; a panic, a non-finite value, a value other than
//! the kind's levels, or a switch of a PRBS or of pulses off its hold grid are findings.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdfilter::io::scenario::RunSection;
use tdfilter::model::{Grid, InputKind, InputSignal};

/// The tables read, as the scenario's.
#[derive(serde::Deserialize)]
struct Tables {
    input: InputSignal,
    run: RunSection,
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scenario) = toml::from_str::<Tables>(text) else { return };
    let signal = scenario.input;
    let Ok(grid) = Grid::new(scenario.run.t0, scenario.run.dt) else { return };
    let steps = scenario.run.horizon.unwrap_or(0.0) / scenario.run.dt;
    let rows = if steps.is_finite() && steps >= 0.0 {
        (steps.round() as usize).saturating_add(1).min(4000)
    } else {
        1
    };
    let l = 1 + (scenario.run.seed % 3) as usize;
    let checked = signal.check(&grid, rows);
    let u = match signal.series(&grid, rows, l) {
        Ok(u) => u,
        Err(e) => {
            assert_eq!(checked, Err(e), "check and series disagree");
            return;
        }
    };
    assert!(checked.is_ok(), "check refused what series generated");
    assert_eq!(u.len(), rows * l);
    assert!(u.iter().all(|v| v.is_finite()), "a non-finite input value");
    // the oracle's own reading of the times in steps
    let dt = grid.dt();
    let k_s = signal
        .start
        .map_or(0, |s| ((s - grid.t0()) / dt).round() as i64);
    let period = (signal.period.unwrap_or(1.0) / dt).round() as i64;
    let width = signal
        .width
        .map_or(period / 2, |w| (w / dt).round() as i64);
    let (a, o) = (signal.amplitude, signal.offset);
    for j in 0..l {
        let column: Vec<f64> = (0..rows).map(|k| u[k * l + j]).collect();
        for (k, &v) in column.iter().enumerate() {
            let since = k as i64 - k_s;
            match signal.kind {
                InputKind::Step => assert_eq!(v, if since >= 0 { o + a } else { o }),
                InputKind::Pulses => {
                    let on = since >= 0 && since.rem_euclid(period) < width;
                    assert_eq!(v, if on { o + a } else { o }, "pulses at step {k}");
                }
                InputKind::Prbs => {
                    if since < 0 {
                        assert_eq!(v, o);
                    } else {
                        assert!(v == o + a || v == o - a, "a PRBS level {v} at step {k}");
                        // a switch only where a hold starts
                        if k > 0 && since > 0 && column[k - 1] != v {
                            assert_eq!(since % period, 0, "a PRBS switch off its holds at step {k}");
                        }
                    }
                }
                _ => {}
            }
        }
    }
});

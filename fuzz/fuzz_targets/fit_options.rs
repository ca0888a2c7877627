//! `fit`'s options and its delay report: any bytes as the `--delay` text (a range or a
//! list), the `--fit` names, and a profile (candidates and log-likelihoods) for the delay
//! estimate. Errors are fine; panics are findings, and so is an estimate outside its own
//! interval (the report's invariant).
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdfilter::studies::fit::{
    DelayKind, FittedConstant, candidate_list, delay_estimate, parse_delays,
};

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(8));
    let mut dt_bytes = [0u8; 8];
    dt_bytes[..head.len()].copy_from_slice(head);
    let dt = f64::from_le_bytes(dt_bytes);
    let text = String::from_utf8_lossy(rest);
    // the option parsers: never a panic, whatever dt and text
    if let Ok(delays) = parse_delays(&text, dt, DelayKind::State) {
        assert!(delays.windows(2).all(|w| w[0] < w[1]), "{delays:?}");
        assert!(!delays.is_empty());
    }
    for name in text.split(',') {
        if let Ok(c) = name.parse::<FittedConstant>() {
            assert_eq!(c.to_string(), name, "names round-trip");
        }
    }
    // the numbers of the bytes as a list of candidates and as a profile
    let values: Vec<f64> = rest
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    let _ = candidate_list(&values, dt);
    let half = values.len() / 2;
    let (grid, loglik) = values.split_at(half);
    let mut grid: Vec<f64> = grid.iter().copied().filter(|h| h.is_finite()).collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let loglik = &loglik[..grid.len().min(loglik.len())];
    let grid = &grid[..loglik.len()];
    if let Some(e) = delay_estimate(grid, loglik) {
        let lo = e.ci95.0.unwrap_or(grid[0]);
        let hi = e.ci95.1.unwrap_or(grid[grid.len() - 1]);
        assert!(
            lo <= e.estimate && e.estimate <= hi,
            "{} outside [{lo}, {hi}] for {grid:?} {loglik:?}",
            e.estimate
        );
    }
});

//! `fit`'s joint grid over the state delay and the input's dead time: any bytes as the two
//! candidate texts (`--delay`, `--input-delay`, split at the first `|`) and a grid of
//! log-likelihoods. Errors are fine; panics are findings, and so are a joint grid past
//! the cap that is accepted, and a delay estimate outside its own interval.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tdfilter::studies::fit::{
    DelayKind, MAX_CANDIDATES, check_joint_grid, dead_time_estimate, delay_estimate,
    joint_profiles, parse_delays,
};

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(8));
    let mut dt_bytes = [0u8; 8];
    dt_bytes[..head.len()].copy_from_slice(head);
    let dt = f64::from_le_bytes(dt_bytes);
    let (text, numbers) = match rest.iter().position(|&b| b == 0) {
        Some(i) => (&rest[..i], &rest[i + 1..]),
        None => (rest, &[][..]),
    };
    let text = String::from_utf8_lossy(text);
    let (h_text, tau_text) = text.split_once('|').unwrap_or((&text, "0"));
    let (Ok(hs), Ok(taus)) = (
        parse_delays(h_text, dt, DelayKind::State),
        parse_delays(tau_text, dt, DelayKind::Input),
    ) else {
        return;
    };
    assert!(hs.windows(2).all(|w| w[0] < w[1]), "{hs:?}");
    assert!(taus.windows(2).all(|w| w[0] < w[1]), "{taus:?}");
    match check_joint_grid(hs.len(), taus.len()) {
        Ok(cells) => assert!(cells <= MAX_CANDIDATES && cells == hs.len() * taus.len()),
        Err(_) => {
            assert!(hs.len().checked_mul(taus.len()).is_none_or(|c| c > MAX_CANDIDATES));
            return;
        }
    }
    // a grid of log-likelihoods from the remaining bytes (−∞ where they run out: holes),
    // for grids small enough to fill
    if hs.len() * taus.len() > 4096 {
        return;
    }
    let mut values = numbers
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let loglik: Vec<Vec<f64>> = (0..taus.len())
        .map(|_| {
            (0..hs.len())
                .map(|_| values.next().filter(|v| !v.is_nan()).unwrap_or(f64::NEG_INFINITY))
                .collect()
        })
        .collect();
    let (h_profile, tau_profile) = joint_profiles(&loglik, hs.len());
    assert_eq!((h_profile.len(), tau_profile.len()), (hs.len(), taus.len()));
    let within = |e: &tdfilter::studies::fit::DelayEstimate, grid: &[f64]| {
        let lo = e.ci95.0.unwrap_or(grid[0]);
        let hi = e.ci95.1.unwrap_or(grid[grid.len() - 1]);
        assert!(
            lo <= e.estimate && e.estimate <= hi,
            "{} outside [{lo}, {hi}] for {grid:?}",
            e.estimate
        );
    };
    if let Some(e) = delay_estimate(&hs, &h_profile) {
        within(&e, &hs);
    }
    if let Some(e) = dead_time_estimate(&taus, &tau_profile) {
        within(&e, &taus);
    }
});

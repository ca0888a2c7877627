use super::*;

#[test]
fn a_dead_time_grid_may_fall_between_samples_a_state_delay_grid_may_not() {
    let dt = 0.1;
    // whole steps: the state delay's candidates exactly (multiples of dt)
    let whole = parse_delays("0.5:1.0:0.1", dt, DelayKind::Input).unwrap();
    assert_eq!(
        whole,
        parse_delays("0.5:1.0:0.1", dt, DelayKind::State).unwrap()
    );
    assert!(whole.iter().zip(5..).all(|(&h, k)| h == k as f64 * dt));
    // between samples: lo + i step, hi included, zero allowed
    let fine = parse_delays("1.3:1.4:0.02", dt, DelayKind::Input).unwrap();
    assert_eq!(
        fine,
        vec![1.3, 1.32, 1.34, 1.36, 1.38, 1.4],
        "the decimals as typed"
    );
    assert_eq!(
        parse_delays("1.4:1.6:0.05", dt, DelayKind::Input).unwrap()[3],
        1.55
    );
    assert_eq!(
        parse_delays("0:0.2:0.05", dt, DelayKind::Input)
            .unwrap()
            .len(),
        5
    );
    assert!(parse_delays("1.3:1.4:0.02", dt, DelayKind::State).is_err());
    // a list: sorted, whole steps snapped to the grid, a repeat refused
    let list = parse_delays("1.55,0.3,0", dt, DelayKind::Input).unwrap();
    assert_eq!(list, vec![0.0, 3.0 * dt, 1.55]);
    assert!(parse_delays("1.55,1.55", dt, DelayKind::Input).is_err());
    assert!(parse_delays("-0.1,1", dt, DelayKind::Input).is_err());
    assert!(parse_delays("1.0:0.5:0.1", dt, DelayKind::Input).is_err());
    assert!(parse_delays("0:1e9:1e-9", dt, DelayKind::Input).is_err());
}

#[test]
fn a_quadratic_profile_gives_its_vertex_and_its_lr_interval() {
    // ℓ(h) = -(h - 1.234)² / (2 · 0.1²): ĥ = 1.234, interval ±1.96 · 0.1.
    let delays: Vec<f64> = (0..41).map(|i| 0.5 + i as f64 * 0.05).collect();
    let l: Vec<f64> = delays
        .iter()
        .map(|h| -(h - 1.234f64).powi(2) / 0.02)
        .collect();
    let e = delay_estimate(&delays, &l).unwrap();
    approx::assert_relative_eq!(e.estimate, 1.234, max_relative = 1e-12);
    let (lo, hi) = (e.ci95.0.unwrap(), e.ci95.1.unwrap());
    assert!(
        (lo - (1.234 - 0.196)).abs() < 2e-3 && (hi - (1.234 + 0.196)).abs() < 2e-3,
        "{lo} {hi}"
    );
    assert!(!e.flat);
    // cut at the range: open-ended, and a flat profile is flat
    let e = delay_estimate(&delays[..16], &l[..16]).unwrap();
    assert_eq!(e.ci95.1, None);
    let e = delay_estimate(&delays, &vec![3.0; delays.len()]).unwrap();
    assert!(e.flat && e.ci95 == (None, None));
}

#[test]
fn constants_are_named_like_the_scenario() {
    for s in ["theta", "model.b", "observation.b", "theta.intensity"] {
        assert_eq!(s.parse::<FittedConstant>().unwrap().to_string(), s);
    }
}

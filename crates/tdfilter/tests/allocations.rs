//! A counting global allocator shows that the hot loop allocates nothing:
//! 10,000 filter steps (and simulator steps) after construction, zero allocations;
//! and that restarting a filter or a simulator (for Monte Carlo) allocates nothing and
//! gives exactly the run a freshly built one gives.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use tdfilter::model::ParameterModel;
use tdfilter::{Const, Grid};
use tdfilter::{Filter, Matrix, Prior, Simulator, Theorem1Variant, Truth, Vector};

struct Counting;
thread_local! {
    // Per thread, so that tests running in parallel do not see each other's allocations.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn bump() {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ten_thousand_steps_allocate_nothing() {
    let ext = common::paper_extended(5.0);
    let model = ext.to_model::<3, 1>(0.0).unwrap();
    let mut sim = Simulator::new(
        model.clone(),
        &common::paper_truth(&ext),
        Grid::new(0.0, 0.001).unwrap(),
        1,
    )
    .unwrap();
    let mut filter = Filter::new(
        model,
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    // Also through the runtime-dimension path.
    let mut boxed: Box<dyn tdfilter::estimators::RuntimeFilter> = Box::new(
        Filter::new(
            ext.to_model::<3, 1>(0.0).unwrap(),
            &common::paper_prior(),
            Grid::new(0.0, 0.001).unwrap(),
        )
        .unwrap(),
    );

    let before = count();
    let mut sum = 0.0;
    for _ in 0..10_000 {
        let sample = sim.step().unwrap();
        sum += filter.step(&sample.y).unwrap().m[2];
        boxed.step(sample.y.as_slice()).unwrap();
    }
    let after = count();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations in 10,000 steps");
}

/// A truth unlike the paper's (x1 jumps at t0), with the given θ.
fn restart_truth(theta: f64) -> Truth<Const<3>> {
    let rows = common::paper_extended(0.05).noise_rows(ParameterModel::Constant);
    Truth::new(
        Vector::<3>::new(1000.0, 1000.0, theta),
        Vector::<3>::new(990.0, 1000.0, theta),
        Vector::<3>::from_column_slice(rows.as_slice()),
    )
    .unwrap()
}

#[test]
fn restart_allocates_nothing_and_equals_a_fresh_run() {
    let (dt, steps) = (0.001, 300); // d = 50, so both k < d and k >= d are covered
    let model = common::paper_model(0.05);
    let other_prior = Prior::gaussian(
        Vector::<3>::new(0.5, -0.2, 0.3),
        Matrix::<3, 3>::new(50.0, 5.0, 1.0, 5.0, 60.0, 0.0, 1.0, 0.0, 70.0),
    )
    .unwrap()
    .history(Vector::<3>::new(0.4, 0.0, 0.3))
    .unwrap()
    .cross_covariance(Matrix::<3, 3>::new(
        5.0, 1.0, 0.0, 2.0, 3.0, 0.0, 0.0, 0.0, 2.0,
    ))
    .unwrap();
    for variant in Theorem1Variant::ALL.iter().copied() {
        let mut sim = Simulator::new(
            model.clone(),
            &restart_truth(0.1),
            Grid::new(0.0, dt).unwrap(),
            1,
        )
        .unwrap();
        let mut filter = Filter::with_variant(
            model.clone(),
            &common::paper_prior(),
            Grid::new(0.0, dt).unwrap(),
            variant,
        )
        .unwrap();
        // A first run, to the end or until the paper's filter diverges (restart must
        // recover from either).
        for _ in 0..steps {
            if filter.step(&sim.step().unwrap().y).is_err() {
                break;
            }
        }
        // Everything the second run needs is built before counting.
        let (truth, mut restarted) = (restart_truth(-0.1), Vec::with_capacity(steps));
        let before = count();
        sim.restart(&truth, 7).unwrap();
        filter.restart(&other_prior).unwrap();
        // To the end, or to the step where the variant diverges (the same step in both runs).
        for _ in 0..steps {
            let sample = sim.step().unwrap();
            let next = filter.step(&sample.y).copied();
            let stop = next.is_err();
            restarted.push((sample, next));
            if stop {
                break;
            }
        }
        let allocated = count() - before;
        assert_eq!(
            allocated, 0,
            "{variant:?}: allocations in restart + {steps} steps"
        );

        let mut fresh_sim =
            Simulator::new(model.clone(), &truth, Grid::new(0.0, dt).unwrap(), 7).unwrap();
        let mut fresh = Filter::with_variant(
            model.clone(),
            &other_prior,
            Grid::new(0.0, dt).unwrap(),
            variant,
        )
        .unwrap();
        let mut fresh_run = Vec::new();
        for _ in 0..steps {
            let sample = fresh_sim.step().unwrap();
            let next = fresh.step(&sample.y).copied();
            let stop = next.is_err();
            fresh_run.push((sample, next));
            if stop {
                break;
            }
        }
        // bit-identity is the point: a restart must be indistinguishable from a new run
        assert!(restarted == fresh_run, "{variant:?}: restarted run differs");
    }
}

#[test]
fn the_counter_counts() {
    // The test above can fail: an allocation in the loop is seen.
    let before = count();
    let v: Vec<u8> = std::hint::black_box(Vec::with_capacity(16));
    drop(v);
    assert!(count() > before);
}

#[test]
fn a_delay_profile_candidate_restarts_without_allocating() {
    // `fit --delay`: one filter built for the longest candidate, restarted for each.
    let grid = Grid::new(0.0, 0.001).unwrap();
    let prior = common::paper_prior();
    let mut filter = Filter::with_variant(
        common::paper_model(0.05),
        &prior,
        grid,
        Theorem1Variant::GaussianClosure,
    )
    .unwrap();
    let y = Vector::<1>::new(1.0);
    let before = count();
    for d in [50, 20, 35, 1] {
        filter.restart_with_delay(&prior, d).unwrap();
        for _ in 0..200 {
            filter.step(&y).unwrap();
        }
    }
    assert_eq!(count() - before, 0, "allocations across four candidates");
    assert!(
        filter.restart_with_delay(&prior, 51).is_err(),
        "longer than built for"
    );
    // and a restarted candidate is the filter built for that delay, bit for bit
    let mut fresh = Filter::with_variant(
        common::paper_model(0.02),
        &prior,
        grid,
        Theorem1Variant::GaussianClosure,
    )
    .unwrap();
    filter.restart_with_delay(&prior, 20).unwrap();
    for _ in 0..200 {
        assert_eq!(filter.step(&y).unwrap(), fresh.step(&y).unwrap());
    }
}

#[test]
fn the_linear_ekf_allocates_nothing_in_any_phase() {
    // dx1 = x2 dt, dx2 = (−x1 − 0.8 x2 − 0.3 x2(t−h)) dt + dW, y = x1 + noise, d = 20:
    // the Chandrasekhar phase, the steady state, and a missing sample's full steps
    use tdfilter::estimators::DelayEkf;
    use tdfilter::{Bilinear, ConstantCoefficients, DelayModel};
    let c = ConstantCoefficients {
        c0: Vector::<2>::zeros(),
        a1: Matrix::<2, 2>::new(0.0, 1.0, -1.0, -0.8),
        a1d: Matrix::<2, 2>::new(0.0, 0.0, 0.0, -0.3),
        g: Matrix::<2, 2>::new(0.0, 0.0, 0.0, 1.0),
        obs_a0: Vector::<1>::zeros(),
        obs_a: Matrix::<1, 2>::new(1.0, 0.0),
        obs_b: Matrix::<1, 1>::new(0.3),
    };
    let model = DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), 0.2, 0.0).unwrap();
    let prior = Prior::gaussian(Vector::<2>::zeros(), Matrix::<2, 2>::identity()).unwrap();
    let mut ekf = DelayEkf::new(model, &prior, Grid::new(0.0, 0.01).unwrap()).unwrap();
    let ys: Vec<Vector<1>> = (0..10_000)
        .map(|k| {
            Vector::<1>::new(if k == 6000 {
                f64::NAN
            } else {
                (k as f64 * 0.01).sin()
            })
        })
        .collect();
    let mut phases = 0;
    let before = count();
    let mut last = None;
    for y in &ys {
        ekf.step(y).unwrap();
        if ekf.steady_since() != last {
            phases += 1;
            last = ekf.steady_since();
        }
    }
    let after = count();
    assert!(phases >= 3, "steady, left, steady again: {phases} changes");
    assert_eq!(after - before, 0, "allocations in 10,000 steps");
}

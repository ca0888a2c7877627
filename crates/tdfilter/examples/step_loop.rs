//! A plain timing loop of the paper's filter step (no criterion): 10,000 steps from a clone,
//! timed with `Instant`, repeated; prints the median and minimum ns per step and a hash of
//! the final state (the same hash means bit-identical results). `PAIR=1` interleaves two
//! filters in one loop (throughput- vs latency-bound); `RT=1` uses the runtime-dimension path;
//! `SIZE=15` times the 15-state chain on `Dyn` and on `Const<15>`.
//!
//! Run: `cargo run --release -p tdfilter --example step_loop [paper|gaussian-closure|paper-held-ptd] [reps]`
//! and, built with `--profile profiling` (line tables),
//! `valgrind --tool=callgrind target/profiling/examples/step_loop paper 10` for the
//! instruction count.

use std::hint::black_box;
use std::time::Instant;
use tdfilter::Grid;
use tdfilter::estimators::runtime_estimator;
use tdfilter::{Estimator, EstimatorSpec};
use tdfilter::{Filter, Simulator};

/// The paper's model, prior and truth, shared with the tests.
#[path = "../tests/common/mod.rs"]
mod common;

const STEPS: usize = 10_000;
const DT: f64 = 0.001;

/// `SIZE=15`: the 15-state chain (`tests/data/fifteen-states.toml`'s shape) on runtime
/// sizes (`Dyn`, what `N > 6` runs on) and on fixed sizes (`Const<15>`), in one run.
fn chain(reps: usize) -> Result<(), Box<dyn std::error::Error>> {
    use tdfilter::{Const, DelayModel, Dyn, Estimator, Prior, Truth};
    let ext = common::chain_extended(13, 0.1);
    let grid = Grid::new(0.0, 0.01)?;
    let n = ext.dim();
    let ones = tdfilter::nalgebra::DVector::from_element(n, 1.0);
    let truth = Truth::new(ones.clone(), ones, ext.noise_rows(Default::default()))?;
    let mut sim = Simulator::new(ext.dyn_model()?, &truth, grid, 1)?;
    let ys: Vec<_> = (0..2000)
        .map(|_| sim.step().map(|s| s.y))
        .collect::<Result<_, _>>()?;
    let prior = Prior::gaussian(
        tdfilter::nalgebra::DVector::zeros(n),
        tdfilter::nalgebra::DMatrix::identity(n, n),
    )?;
    let variant = Estimator::GaussianClosure.variant().ok_or("a variant")?;
    let dynamic = Filter::with_variant(ext.dyn_model()?, &prior, grid, variant)?;
    let fixed = Filter::with_variant(
        DelayModel::<Const<15>, Const<3>>::try_from(&ext)?,
        &prior.to_dim(Const::<15>)?,
        grid,
        variant,
    )?;
    let (mut td, mut tf) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let mut f = dynamic.clone();
        let start = Instant::now();
        for y in &ys {
            black_box(f.step_slice(black_box(y.as_slice()))?);
        }
        td.push(start.elapsed().as_secs_f64() / ys.len() as f64);
        let mut g = fixed.clone();
        let start = Instant::now();
        for y in &ys {
            black_box(g.step_slice(black_box(y.as_slice()))?);
        }
        tf.push(start.elapsed().as_secs_f64() / ys.len() as f64);
        assert_eq!(
            f.state().m.as_slice(),
            g.state().m.as_slice(),
            "Dyn = Const bit for bit"
        );
    }
    td.sort_by(f64::total_cmp);
    tf.sort_by(f64::total_cmp);
    let _: Option<Dyn> = None;
    println!(
        "chain N = 15, M = 3 (gaussian-closure): Dyn median {:.0} ns/step, min {:.0}; Const<15> median {:.0}, min {:.0}",
        td[reps / 2] * 1e9,
        td[0] * 1e9,
        tf[reps / 2] * 1e9,
        tf[0] * 1e9
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    if std::env::var("SIZE").as_deref() == Ok("15") {
        let reps = args.nth(1).map(|s| s.parse()).transpose()?.unwrap_or(30);
        return chain(reps);
    }
    let variant = match args.next() {
        Some(name) => name.parse::<Estimator>()?,
        None => Estimator::Paper,
    };
    let reps: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(300);
    let ext = common::paper_extended(5.0);
    let model = common::paper_model(5.0);
    let prior = common::paper_prior();
    let truth = common::paper_truth(&ext);
    let mut sim = Simulator::new(model.clone(), &truth, Grid::new(0.0, DT).unwrap(), 1)?;
    let ys = (0..STEPS)
        .map(|_| sim.step().map(|s| s.y))
        .collect::<Result<Vec<_>, _>>()?;
    let variant = variant
        .variant()
        .ok_or("step_loop times the Theorem 1 filters only")?;
    let filter = Filter::with_variant(model, &prior, Grid::new(0.0, DT).unwrap(), variant)?;
    let mut times = Vec::with_capacity(reps);
    let mut hash = 0u64;
    for _ in 0..reps {
        if std::env::var_os("RT").is_some() {
            let dyn_prior = prior.to_dim(tdfilter::Dyn(3))?;
            let mut f = runtime_estimator(
                &ext,
                &dyn_prior,
                Grid::new(0.0, DT)?,
                EstimatorSpec::new(variant.into(), 0),
            )?;
            let start = Instant::now();
            for y in &ys {
                f.step(black_box(y.as_slice()))?;
                black_box(f.m());
            }
            times.push(start.elapsed().as_secs_f64() / STEPS as f64);
        } else if std::env::var_os("PAIR").is_some() {
            let (mut f, mut g) = (filter.clone(), filter.clone());
            let start = Instant::now();
            for y in &ys {
                black_box(f.step(black_box(y))?);
                black_box(g.step(black_box(y))?);
            }
            times.push(start.elapsed().as_secs_f64() / (2 * STEPS) as f64);
        } else {
            let mut f = filter.clone();
            let start = Instant::now();
            for y in &ys {
                black_box(f.step(black_box(y))?);
            }
            times.push(start.elapsed().as_secs_f64() / STEPS as f64);
            let s = f.state();
            hash =
                s.m.iter()
                    .chain(&s.p)
                    .chain(&s.ptd)
                    .fold(0, |h, v| h.rotate_left(7) ^ v.to_bits());
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{}: median {:.1} ns/step, min {:.1} ns/step over {reps} x {STEPS} steps; state hash {hash:016x}",
        variant.name(),
        times[reps / 2] * 1e9,
        times[0] * 1e9
    );
    Ok(())
}

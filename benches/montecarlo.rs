//! Monte Carlo throughput: R runs of the paper example (simulate + filter, 10,000 steps
//! each, fixed size), parallel over runs with rayon, on 1 and on 2 threads; with one
//! simulator and filter per worker restarted per run (`restart`, no allocation), and
//! with new ones built per run.
//! Plain timing harness (each measurement takes seconds): median of 3 repetitions.
//! Run: `cargo bench --bench montecarlo` (RUNS=10000 by default).

use rayon::prelude::*;
use std::time::Instant;
use tdfilter::{Const, Grid};
use tdfilter::{Filter, Simulator};

mod common;
use common::{DT, PaperExample, STEPS};

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let steps = STEPS;
    let PaperExample {
        model,
        truth,
        prior,
        ..
    } = PaperExample::new();
    // Each run: simulate with seed r and filter, 10,000 steps; the result is m3(T).
    let run =
        |sim: &mut Simulator<Const<3>, Const<1>>, f: &mut Filter<Const<3>, Const<1>>| -> f64 {
            for _ in 0..steps {
                let s = sim.step().expect("finite");
                f.step(&s.y).expect("finite");
            }
            f.state().m[2]
        };
    let build = |seed: u64| {
        let sim =
            Simulator::new(model.clone(), &truth, Grid::new(0.0, DT).unwrap(), seed).expect("sim");
        let f = Filter::new(model.clone(), &prior, Grid::new(0.0, DT).unwrap()).expect("filter");
        (sim, f)
    };
    // Two ways to write the loop: a new simulator and filter per run (allocating their
    // delay histories each time), or one pair per worker thread, restarted per run.
    let per_run = |r: usize| {
        let (mut sim, mut f) = build(r as u64);
        run(&mut sim, &mut f)
    };
    let restarted = |pair: &mut (Simulator<Const<3>, Const<1>>, Filter<Const<3>, Const<1>>),
                     r: usize| {
        pair.0.restart(&truth, r as u64).expect("truth");
        pair.1.restart(&prior).expect("same dimension");
        run(&mut pair.0, &mut pair.1)
    };
    println!("Monte Carlo: {runs} runs x {steps} steps of the paper example (simulate + filter)");
    for (mode, restart) in [("restart per run", true), ("new filter per run", false)] {
        let mut medians = Vec::new();
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut times: Vec<f64> = (0..3)
                .map(|_| {
                    let start = Instant::now();
                    let sum: f64 = pool.install(|| {
                        if restart {
                            (0..runs)
                                .into_par_iter()
                                .map_init(|| build(0), restarted)
                                .sum()
                        } else {
                            (0..runs).into_par_iter().map(per_run).sum()
                        }
                    });
                    assert!(sum.is_finite());
                    start.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let median = times[1];
            medians.push(median);
            println!(
                "  {mode}, {threads} thread(s): median {median:.3} s (of {:.3?}) = {:.0} runs/s, {:.1} ns per simulate+filter step",
                times,
                runs as f64 / median,
                median * 1e9 / (runs * steps) as f64 * threads as f64
            );
        }
        println!(
            "  {mode}: speed-up 1 -> 2 threads: {:.2}x",
            medians[0] / medians[1]
        );
    }
}

//! The paper's example (Section 5) as the benches set it up: the extended model
//! (N = 3, M = 1, h = 5), the filter's prior of `examples/paper-fig1.toml`, the truth
//! `x0 = (1000, 1000)`, `θ = 0.1`, and `dt = 0.001` (d = 5000).

use criterion::measurement::WallTime;
use criterion::{BatchSize, BenchmarkGroup};
use std::hint::black_box;
use tdfilter::{Const, DelayModel, ExtendedModel, Filter, Prior, Simulator, Truth, Vector};

/// The core crate's test fixtures: the paper's model, prior and truth, written once.
#[path = "../../crates/tdfilter/tests/common/mod.rs"]
mod fixtures;

/// The step of every bench.
pub const DT: f64 = 0.001;
/// Steps per timed run: the paper's horizon of 10 at `DT`.
pub const STEPS: usize = 10_000;

/// The paper example's model, prior and truth.
#[allow(dead_code)] // each bench reads a different part
pub struct PaperExample {
    pub ext: ExtendedModel,
    pub model: DelayModel<Const<3>, Const<1>>,
    pub prior: Prior<Const<3>>,
    pub truth: Truth<Const<3>>,
}

impl PaperExample {
    pub fn new() -> Self {
        let ext = fixtures::paper_extended(5.0);
        Self {
            model: fixtures::paper_model(5.0),
            prior: fixtures::paper_prior(),
            truth: fixtures::paper_truth(&ext),
            ext,
        }
    }

    /// The simulator of the truth with this seed.
    pub fn simulator(&self, seed: u64) -> Simulator<Const<3>, Const<1>> {
        Simulator::new(self.model.clone(), &self.truth, fixtures::grid(DT), seed).expect("sim")
    }

    /// `STEPS` observation samples simulated with seed 1.
    #[allow(dead_code)] // the Monte Carlo bench simulates its own
    pub fn observations(&self) -> Vec<Vector<1>> {
        let mut s = self.simulator(1);
        (0..STEPS).map(|_| s.step().expect("finite").y).collect()
    }
}

/// Time `filter.step` over `ys` in `group` as `name`: one clone per iteration
/// (`BatchSize::PerIteration`, so the delay history is in L2 as in a running filter).
#[allow(dead_code)] // the Monte Carlo bench has its own harness
pub fn bench_filter_steps(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    filter: &Filter<Const<3>, Const<1>>,
    ys: &[Vector<1>],
) {
    group.bench_function(name, |b| {
        b.iter_batched(
            || filter.clone(),
            |mut f| {
                for y in ys {
                    black_box(f.step(black_box(y)).expect("finite"));
                }
                f
            },
            BatchSize::PerIteration,
        )
    });
}

//! Nelder–Mead against L-BFGS (central finite-difference gradients, More–Thuente line
//! search) for `fit --fit theta,model.b,observation.b` on three records of
//! examples/delayed-feedback.toml: the evaluations each needs to the same optimum
//! (docs/identification.md). Run: `cargo run --release -p tdfilter --features optimise --example optimisers`
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use std::time::Instant;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem};
use tdfilter::{Estimator, EstimatorSpec};

struct F<'a> {
    p: &'a Problem,
    h: f64,
    positive: Vec<bool>,
}
impl F<'_> {
    fn values(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(&self.positive)
            .map(|(v, p)| if *p { v.exp() } else { *v })
            .collect()
    }
    fn f(&self, u: &[f64]) -> f64 {
        self.p
            .loglik(self.h, &self.values(u))
            .map_or(1e300, |e| -e.loglik)
    }
}
impl CostFunction for F<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.f(u))
    }
}
impl Gradient for F<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, u: &Vec<f64>) -> Result<Vec<f64>, argmin::core::Error> {
        Ok((0..u.len())
            .map(|i| {
                let h = 1e-5 * u[i].abs().max(1.0);
                let (mut a, mut b) = (u.clone(), u.clone());
                a[i] += h;
                b[i] -= h;
                (self.f(&a) - self.f(&b)) / (2.0 * h)
            })
            .collect())
    }
}

fn main() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/delayed-feedback.toml"
    ))
    .unwrap();
    let scenario = tdfilter::io::scenario::Scenario::from_toml(&text).unwrap();
    let v = scenario.validate().unwrap();
    for seed in [7u64, 8, 9] {
        let record = Record::simulated(&v, seed).unwrap();
        let names = ["theta", "model.b", "observation.b"];
        let constants: Vec<FittedConstant> = names.iter().map(|s| s.parse().unwrap()).collect();
        let make = || {
            Problem::from_case(
                &scenario.validate().unwrap(),
                record.clone(),
                EstimatorSpec::new(Estimator::GaussianClosure, 0),
                constants.clone(),
            )
            .unwrap()
        };
        let p = make();
        let t = Instant::now();
        let nm = p.maximise(v.model.delays.state).unwrap();
        let (nm_s, nm_evals) = (t.elapsed().as_secs_f64(), p.evaluations());
        let p = make();
        let f = F {
            p: &p,
            h: v.model.delays.state,
            positive: vec![false, true, true],
        };
        let t = Instant::now();
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), 5)
            .with_tolerance_grad(1e-6)
            .unwrap();
        let res = Executor::new(f, solver)
            .configure(|s| s.param(vec![-0.5, 0.0, 0.0]).max_iters(100))
            .run()
            .unwrap();
        let best = res.state().get_best_param().unwrap().clone();
        let lb_vals: Vec<f64> = best
            .iter()
            .zip([false, true, true])
            .map(|(v, p)| if p { v.exp() } else { *v })
            .collect();
        let (lb_s, lb_evals) = (t.elapsed().as_secs_f64(), p.evaluations());
        let lb_l = p.loglik(v.model.delays.state, &lb_vals).unwrap().loglik;
        println!(
            "seed {seed}: NM  {:?} l = {:.4} ({} evaluations incl. Hessian, {:.3} s)",
            nm.values
                .iter()
                .map(|x| (x * 1e4).round() / 1e4)
                .collect::<Vec<_>>(),
            nm.evaluation.loglik,
            nm_evals,
            nm_s
        );
        println!(
            "        L-BFGS {:?} l = {:.4} ({} evaluations, {:.3} s)",
            lb_vals
                .iter()
                .map(|x| (x * 1e4).round() / 1e4)
                .collect::<Vec<_>>(),
            lb_l,
            lb_evals,
            lb_s
        );
    }
}

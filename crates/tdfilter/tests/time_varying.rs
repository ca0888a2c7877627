//! Coefficients as functions of time (the `Coefficients` trait): the per-step frame path
//! agrees bit for bit with the constant fast path when the functions are constant, a
//! real time dependence changes the estimate, and an R(t) that becomes singular is an
//! error naming the step.

mod common;

use tdfilter::{
    Coefficients, ConstantCoefficients, DelayModel, Error, Filter, Matrix, Simulator, Truth, Vector,
};
use tdfilter::{Const, Grid};

/// The paper's coefficients, through the trait's general path; `b(t)` and `c0(t)` may vary.
struct Varying {
    base: ConstantCoefficients<Const<3>, Const<1>>,
    b: fn(f64) -> f64,
    c0: fn(f64) -> f64,
}

impl Coefficients<Const<3>, Const<1>> for Varying {
    fn dims(&self) -> (Const<3>, Const<1>) {
        (Const, Const)
    }
    fn c0(&self, t: f64) -> Vector<3> {
        Vector::<3>::new(0.0, (self.c0)(t), 0.0)
    }
    fn a1(&self, _: f64) -> Matrix<3, 3> {
        self.base.a1
    }
    fn a1d(&self, _: f64) -> Matrix<3, 3> {
        self.base.a1d
    }
    fn g(&self, _: f64) -> Matrix<3, 3> {
        self.base.g
    }
    fn obs_a0(&self, _: f64) -> Vector<1> {
        self.base.obs_a0
    }
    fn obs_a(&self, _: f64) -> Matrix<1, 3> {
        self.base.obs_a
    }
    fn obs_b(&self, t: f64) -> Matrix<1, 1> {
        Matrix::<1, 1>::new((self.b)(t))
    }
}

fn model(b: fn(f64) -> f64, c0: fn(f64) -> f64) -> DelayModel<Const<3>, Const<1>, Varying> {
    let paper = common::paper_model(0.05);
    let v = Varying {
        base: paper.coefficients().clone(),
        b,
        c0,
    };
    DelayModel::new(v, paper.a2().clone(), 0.05, 0.0).unwrap()
}

fn observations() -> Vec<Vector<1>> {
    let ext = common::paper_extended(0.05);
    let rows = ext.noise_rows(tdfilter::model::ParameterModel::Constant);
    let truth = Truth::new(
        Vector::<3>::new(1.0, 0.5, -0.5),
        Vector::<3>::new(1.0, 0.5, -0.5),
        Vector::<3>::from_column_slice(rows.as_slice()),
    )
    .unwrap();
    let mut sim = Simulator::new(
        common::paper_model(0.05),
        &truth,
        Grid::new(0.0, 0.001).unwrap(),
        4,
    )
    .unwrap();
    (0..500).map(|_| sim.step().unwrap().y).collect()
}

#[test]
fn constant_functions_through_the_general_path_match_the_fast_path() {
    let ys = observations();
    let mut fast = Filter::new(
        common::paper_model(0.05),
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    let mut general = Filter::new(
        model(|_| 1.0, |_| 0.0),
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    for y in &ys {
        let a = *fast.step(y).unwrap();
        let b = *general.step(y).unwrap();
        assert_eq!(a, b); // bit for bit: the same arithmetic, frame computed per step
    }
}

#[test]
fn a_time_dependence_is_used() {
    let ys = observations();
    let mut still = Filter::new(
        model(|_| 1.0, |_| 0.0),
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    let mut moving = Filter::new(
        model(|_| 1.0, |t| (3.0 * t).sin()),
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    for y in &ys {
        still.step(y).unwrap();
        moving.step(y).unwrap();
    }
    let diff = (still.state().m - moving.state().m).norm();
    assert!(diff > 1e-3, "c0(t) had no effect: {diff}");
}

#[test]
fn observation_noise_becoming_singular_is_an_error_naming_the_step() {
    // B(t) = 1 until t = 0.3, then 0: R(t) is checked at every step's frame.
    let ys = observations();
    let mut f = Filter::new(
        model(|t| if t < 0.3 { 1.0 } else { 0.0 }, |_| 0.0),
        &common::paper_prior(),
        Grid::new(0.0, 0.001).unwrap(),
    )
    .unwrap();
    let err = ys
        .iter()
        .find_map(|y| f.step(y).err())
        .expect("an error before t = 0.5");
    match err {
        Error::ObservationNoiseSingular { step, time } => {
            assert_eq!(step, 300, "the first step with t >= 0.3");
            assert!((time - step as f64 * 0.001).abs() < 1e-12);
        }
        other => panic!("unexpected {other:?}"),
    }
}

//! The general filter, specialised to the paper's example, reduces to the printed
//! equations (27)-(29) term by term (model.md §3 end). The two misprints model.md §3 lists are
//! tested in their corrected form and marked so below.

mod common;

use approx::assert_relative_eq;
use proptest::prelude::*;
use tdfilter::Grid;
use tdfilter::estimators::DelayHistory;
use tdfilter::{FilterState, Stepper};
use tdfilter::{Matrix, Prior, Theorem1Variant, Vector};

/// Step size of the single Euler step used to read off the right-hand sides.
const DT: f64 = 1e-3;

/// A variance: symmetric positive semi-definite (`L Lᵀ`), as the filter's `P` always is.
fn sym3() -> impl Strategy<Value = Matrix<3, 3>> {
    prop::array::uniform9(-2.3..2.3f64).prop_map(|v| {
        let l = Matrix::<3, 3>::from_row_slice(&v);
        l * l.transpose()
    })
}
fn mat3() -> impl Strategy<Value = Matrix<3, 3>> {
    prop::array::uniform9(-5.0..5.0f64).prop_map(|v| Matrix::<3, 3>::from_row_slice(&v))
}
fn vec3() -> impl Strategy<Value = Vector<3>> {
    prop::array::uniform3(-5.0..5.0f64).prop_map(|v| Vector::<3>::from_row_slice(&v))
}

/// Everything one step reads: current (m, P, Ptd), delayed md = m(t-h), mdd = m(t-2h),
/// Pd = P(t-h), and the observation sample y.
#[derive(Debug, Clone)]
struct Case {
    m: Vector<3>,
    p: Matrix<3, 3>,
    ptd: Matrix<3, 3>,
    md: Vector<3>,
    mdd: Vector<3>,
    pd: Matrix<3, 3>,
    y: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (vec3(), sym3(), mat3(), vec3(), vec3(), sym3(), -5.0..5.0f64).prop_map(
        |(m, p, ptd, md, mdd, pd, y)| Case {
            m,
            p,
            ptd,
            md,
            mdd,
            pd,
            y,
        },
    )
}

/// Rates (m', P', Ptd') from one step of the general code at step k = d = 1.
fn general_rates(c: &Case) -> (Vector<3>, Matrix<3, 3>, Matrix<3, 3>) {
    general_rates_observed(c, true, true)
}

/// [`general_rates`] with `y_k` (`now`) and `y_{k-d}` (`delayed`) observed or missing.
fn general_rates_observed(
    c: &Case,
    now: bool,
    delayed: bool,
) -> (Vector<3>, Matrix<3, 3>, Matrix<3, 3>) {
    let sample = |observed: bool| if observed { c.y } else { f64::NAN };
    // delay = dt: d = 1. History: m_{-1} = mdd, m_0 = md, P_0 = Pd, then push (m, P) as step 1.
    let model = common::paper_model(DT);
    let prior = Prior::gaussian(c.md, c.pd)
        .unwrap()
        .history(c.mdd)
        .unwrap()
        .cross_covariance(c.ptd)
        .unwrap();
    let stepper = Stepper::new(
        model,
        c.ptd,
        Grid::new(0.0, DT).unwrap(),
        Theorem1Variant::Paper,
    )
    .unwrap();
    let mut history = DelayHistory::new(1, 1, &prior, None).unwrap();
    history.push(&c.m, &c.p, &[sample(delayed)]);
    let state = FilterState {
        k: 1,
        t: DT,
        m: c.m,
        p: c.p,
        ptd: c.ptd,
        loglik: 0.0,
    };
    let next = stepper
        .step(&state, &history, &Vector::<1>::new(sample(now)))
        .unwrap();
    (
        (next.m - c.m) / DT,
        (next.p - c.p) / DT,
        (next.ptd - c.ptd) / DT,
    )
}

/// Paper (27)-(29), 1-based names as printed; `P(i,j)` = P_ij(t), `D(i,j)` = P_ij(t-h),
/// `X(i,j)` = P_ij(t,t-h).
fn printed_rates(c: &Case) -> (Vector<3>, Matrix<3, 3>, Matrix<3, 3>) {
    printed_rates_observed(c, 1.0, 1.0)
}

/// (27)-(29) with the rule of model.md §10 for missing samples: `now = 0` when `y(t)` is
/// missing (the innovation and the `P S P` terms vanish), `both = 0` when `y(t)` or `y(t-h)`
/// is (the `P K Pd` brackets of (29), which pair the observation at `t` with that at
/// `t-h`, vanish).
fn printed_rates_observed(
    c: &Case,
    now: f64,
    both: f64,
) -> (Vector<3>, Matrix<3, 3>, Matrix<3, 3>) {
    let p = |i: usize, j: usize| c.p[(i - 1, j - 1)];
    let d = |i: usize, j: usize| c.pd[(i - 1, j - 1)];
    let x = |i: usize, j: usize| c.ptd[(i - 1, j - 1)];
    let (m1, m2, m3) = (c.m[0], c.m[1], c.m[2]);
    let m2d = c.md[1]; // m2(t-h)
    let m2dd = c.mdd[1]; // m2(t-2h)
    let innov = (c.y - m1) * now; // y(t) - m1(t)

    // (27)
    let dm = Vector::<3>::new(
        m2 + p(1, 1) * innov,
        m2d * m3 + x(3, 2) + p(1, 2) * innov,
        p(1, 3) * innov,
    );

    // (28)
    let p11 = 2.0 * p(1, 2) - now * p(1, 1).powi(2);
    let p12 = p(2, 2) + 2.0 * p(1, 3) * m2d - now * p(1, 1) * p(1, 2);
    let p13 = p(2, 3) - now * p(1, 1) * p(1, 3);
    let p22 = 1.0 + 4.0 * p(2, 3) * m2d - now * p(1, 2).powi(2);
    let p23 = 2.0 * p(3, 3) * m2d - now * p(1, 2) * p(1, 3);
    let p33 = 1.0 - now * p(1, 3).powi(2);
    let dp = Matrix::<3, 3>::new(p11, p12, p13, p12, p22, p23, p13, p23, p33);

    // (29)
    let x11 = (x(1, 2) + x(2, 1)) - both * p(1, 1) * d(1, 1);
    let x21 = x(2, 2) + 2.0 * x(3, 1) * m2d - both * 0.5 * (p(1, 1) * d(2, 1) + d(1, 1) * p(1, 2));
    let x31 = x(3, 2) - both * 0.5 * (p(1, 1) * d(3, 1) + d(1, 1) * p(1, 3));
    let x12 = x(2, 2) + 2.0 * x(1, 3) * m2dd - both * 0.5 * (d(1, 1) * p(1, 2) + p(1, 1) * d(1, 2));
    // MISPRINT (model.md §3), corrected: printed `1 + 2 P32(t,t-h) m2(t-2h) - ...`; the general
    // equation gives 1 + 2 P32(t,t-h) m2(t-h) + 2 P23(t,t-h) m2(t-2h) - (1/2)[...].
    let x22 = 1.0 + 2.0 * x(3, 2) * m2d + 2.0 * x(2, 3) * m2dd
        - both * 0.5 * (p(1, 2) * d(1, 2) + p(1, 2) * d(2, 1));
    let x32 = 2.0 * x(3, 3) * m2dd - both * 0.5 * (d(1, 2) * p(1, 3) + p(1, 2) * d(3, 1));
    // MISPRINT (model.md §3), corrected: the bracket is printed `P11(t-h) P13(t) + P12(t) P31(t-h)`;
    // it reads `P11(t-h) P13(t) + P11(t) P13(t-h)`.
    let x13 = x(2, 3) - both * 0.5 * (d(1, 1) * p(1, 3) + p(1, 1) * d(1, 3));
    let x23 = 2.0 * x(3, 3) * m2d - both * 0.5 * (p(1, 2) * d(1, 3) + d(2, 1) * p(1, 3));
    // (The last line is printed twice in the paper; it is tested once.)
    let x33 = 1.0 - both * 0.5 * (p(1, 3) * d(1, 3) + p(1, 3) * d(3, 1));
    let dptd = Matrix::<3, 3>::new(x11, x12, x13, x21, x22, x23, x31, x32, x33);
    (dm, dp, dptd)
}

/// The rates `(dm, dP, dP(t,t-h))` of the general filter against the printed ones, entry by
/// entry. Rates are recovered as (next - current) / dt: rounding of O(|value| eps / dt).
fn assert_rates_agree(
    (gm, gp, gx): &(Vector<3>, Matrix<3, 3>, Matrix<3, 3>),
    (pm, pp, px): &(Vector<3>, Matrix<3, 3>, Matrix<3, 3>),
) {
    let eps = 1e-9;
    for i in 0..3 {
        assert_relative_eq!(gm[i], pm[i], epsilon = eps * 1e3, max_relative = eps);
        for j in 0..3 {
            assert_relative_eq!(
                gp[(i, j)],
                pp[(i, j)],
                epsilon = eps * 1e3,
                max_relative = eps
            );
            assert_relative_eq!(
                gx[(i, j)],
                px[(i, j)],
                epsilon = eps * 1e3,
                max_relative = eps
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn general_filter_reduces_to_printed_27_to_29(c in case()) {
        assert_rates_agree(&general_rates(&c), &printed_rates(&c));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn missing_samples_drop_their_terms_of_27_to_29(c in case()) {
        for (now, delayed) in [(false, true), (true, false), (false, false)] {
            let general = general_rates_observed(&c, now, delayed);
            let flag = |b: bool| f64::from(u8::from(b));
            let printed = printed_rates_observed(&c, flag(now), flag(now && delayed));
            assert_rates_agree(&general, &printed);
        }
    }
}

#[test]
fn printed_misprint_would_be_detected() {
    // A test that can fail: the printed (uncorrected) P22(t,t-h) line differs from the
    // general equation whenever P32(t,t-h) m2(t-h) != 0.
    let c = Case {
        m: Vector::<3>::new(1.0, 2.0, 3.0),
        p: Matrix::<3, 3>::identity(),
        ptd: Matrix::<3, 3>::from_row_slice(&[1.0, 0.5, 0.2, 0.3, 1.0, 0.4, 0.1, 0.7, 1.0]),
        md: Vector::<3>::new(0.5, 1.5, 0.0),
        mdd: Vector::<3>::new(0.2, 0.8, 0.0),
        pd: Matrix::<3, 3>::identity(),
        y: 0.3,
    };
    let (_, _, gx) = general_rates(&c);
    let printed_x22 = 1.0 + 2.0 * c.ptd[(2, 1)] * c.mdd[1]
        - 0.5 * (c.p[(0, 1)] * c.pd[(0, 1)] + c.p[(0, 1)] * c.pd[(1, 0)]);
    assert!((gx[(1, 1)] - printed_x22).abs() > 0.1);
}

#[test]
fn cross_covariance_is_given_on_the_first_delay_interval() {
    // model.md §2/§4: Ptd_k = Rtd for k <= d, integrated from k = d on.
    let model = common::paper_model(0.01); // d = 10 at dt = 0.001
    let prior = common::paper_prior();
    let mut f = tdfilter::Filter::new(model, &prior, Grid::new(0.0, 0.001).unwrap()).unwrap();
    for _ in 0..10 {
        let s = f.step(&Vector::<1>::new(1.0)).unwrap();
        assert_eq!(s.ptd, *prior.rtd(), "k = {}", s.k);
    }
    let s = f.step(&Vector::<1>::new(1.0)).unwrap();
    assert_eq!(s.k, 11);
    assert_ne!(s.ptd, *prior.rtd());
}

//! With no unknown parameters and no delayed or bilinear terms the filter is the
//! Kalman–Bucy filter (Euler-discretised as model.md §4). Compared against an independent,
//! plain dynamic-size implementation written here, and against a discrete-time
//! Kalman filter of the sampled system (which agrees to O(dt)).

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use tdfilter::Grid;
use tdfilter::{
    Bilinear, ConstantCoefficients, DelayModel, Filter, Matrix, Prior, Theorem1Variant, Vector,
};

/// Independent Euler–Kalman–Bucy: m += (c0 + F m) dt + P Hᵀ R⁻¹ (y dt - (h0 + H m) dt);
/// P += (F P + P Fᵀ + Q - P Hᵀ R⁻¹ H P) dt.
#[allow(clippy::too_many_arguments)]
fn euler_kalman_bucy(
    c0: &DVector<f64>,
    f: &DMatrix<f64>,
    q: &DMatrix<f64>,
    h0: &DVector<f64>,
    h: &DMatrix<f64>,
    r: &DMatrix<f64>,
    m: &mut DVector<f64>,
    p: &mut DMatrix<f64>,
    y: &DVector<f64>,
    dt: f64,
) {
    let r_inv = r.clone().try_inverse().unwrap();
    let gain = &*p * h.transpose() * &r_inv;
    let innovation = (y - h0 - h * &*m) * dt;
    let m_new = &*m + (c0 + f * &*m) * dt + &gain * innovation;
    let p_new = &*p + (f * &*p + &*p * f.transpose() + q - &gain * h * &*p) * dt;
    *m = m_new;
    *p = p_new;
}

fn run_case(seed: u64, variant: Theorem1Variant) {
    const N: usize = 3;
    const M: usize = 2;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut u = |s: f64| s * (rng.random::<f64>() * 2.0 - 1.0);
    let f = Matrix::<N, N>::from_fn(|i, j| if i == j { -1.0 + u(0.5) } else { u(1.0) });
    let g = Matrix::<N, N>::from_fn(|_, _| u(1.0));
    let a = Matrix::<M, N>::from_fn(|_, _| u(1.0));
    let b = Matrix::<M, M>::from_fn(|i, j| if i == j { 1.0 + u(0.3) } else { u(0.2) });
    let c0 = Vector::<N>::from_fn(|_, _| u(1.0));
    let h0 = Vector::<M>::from_fn(|_, _| u(1.0));
    let p0 = {
        let l = Matrix::<N, N>::from_fn(|_, _| u(1.0));
        l * l.transpose() + Matrix::<N, N>::identity()
    };
    let m0 = Vector::<N>::from_fn(|_, _| u(2.0));
    let coefficients = ConstantCoefficients {
        c0,
        a1: f,
        a1d: Matrix::zeros(),
        g,
        obs_a0: h0,
        obs_a: a,
        obs_b: b,
    };
    let dt = 1e-3;
    let model =
        DelayModel::new(coefficients, Bilinear::new(vec![], N).unwrap(), 0.05, 0.0).unwrap();
    let prior = Prior::gaussian(m0, p0)
        .unwrap()
        .history(m0)
        .unwrap()
        .cross_covariance(p0 * 0.3)
        .unwrap();
    let mut filter =
        Filter::with_variant(model, &prior, Grid::new(0.0, dt).unwrap(), variant).unwrap();

    let dyn_ = |x: &[f64], r, c| DMatrix::from_column_slice(r, c, x);
    let (fd, qd, hd) = (
        dyn_(f.as_slice(), N, N),
        dyn_((g * g.transpose()).as_slice(), N, N),
        dyn_(a.as_slice(), M, N),
    );
    let rd = dyn_((b * b.transpose()).as_slice(), M, M);
    let (c0d, h0d) = (
        DVector::from_column_slice(c0.as_slice()),
        DVector::from_column_slice(h0.as_slice()),
    );
    let mut m = DVector::from_column_slice(m0.as_slice());
    let mut p = dyn_(p0.as_slice(), N, N);

    // Discrete-time Kalman filter of the sampled system: x+ = (I + F dt) x + c0 dt,
    // Qd = Q dt, z_k = y_k dt = (h0 + H x) dt + noise of covariance R dt.
    let phi = DMatrix::identity(N, N) + &fd * dt;
    let mut md = m.clone();
    let mut pdk = p.clone();
    // The log-likelihood against the no-signal model (model.md §9): the Girsanov sum from
    // the independent Kalman–Bucy estimates.
    let r_inv = rd.clone().try_inverse().unwrap();
    let mut girsanov = 0.0;

    for k in 0..2000 {
        let y = Vector::<M>::from_fn(|_, _| u(3.0));
        let yd = DVector::from_column_slice(y.as_slice());
        let h = &h0d + &hd * &m;
        girsanov += dt * (h.transpose() * &r_inv * (&yd - &h * 0.5))[(0, 0)];
        filter.step(&y).unwrap();
        euler_kalman_bucy(&c0d, &fd, &qd, &h0d, &hd, &rd, &mut m, &mut p, &yd, dt);

        // discrete KF: update with z_k at x_k, then predict
        let hdt = &hd * dt;
        let s = &hdt * &pdk * hdt.transpose() + &rd * dt;
        let kgain = &pdk * hdt.transpose() * s.clone().try_inverse().unwrap();
        let innov = &yd * dt - (&h0d + &hd * &md) * dt;

        md = &md + &kgain * innov;
        pdk = (DMatrix::identity(N, N) - &kgain * &hdt) * &pdk;
        md = &phi * &md + &c0d * dt;
        pdk = &phi * &pdk * phi.transpose() + &qd * dt;

        let s = filter.state();
        assert_relative_eq!(s.loglik, girsanov, epsilon = 1e-9, max_relative = 1e-9);

        for i in 0..N {
            assert_relative_eq!(s.m[i], m[i], epsilon = 1e-11, max_relative = 1e-11);
            assert_relative_eq!(s.m[i], md[i], epsilon = 0.05, max_relative = 0.05);
            for j in 0..N {
                assert_relative_eq!(
                    s.p[(i, j)],
                    p[(i, j)],
                    epsilon = 1e-11,
                    max_relative = 1e-11
                );
                assert_relative_eq!(
                    s.p[(i, j)],
                    pdk[(i, j)],
                    epsilon = 0.02,
                    max_relative = 0.02
                );
            }
        }
        let _ = k;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn no_delay_no_bilinear_is_kalman_bucy(seed in any::<u64>()) {
        run_case(seed, Theorem1Variant::Paper);
    }

    #[test]
    fn gaussian_closure_also_reduces_to_kalman_bucy(seed in any::<u64>()) {
        run_case(seed, Theorem1Variant::GaussianClosure);
    }
}

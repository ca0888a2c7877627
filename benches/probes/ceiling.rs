//! How much of the flop-count gap a hand-laid-out kernel closes: the paper's step for the
//! paper's example (N = 3, M = 1, d = 5000), written out once more with every column
//! padded to four lanes and every `a * b + c` fused, compiled for AVX2 + FMA, timed in the
//! same run as the library's `Filter::step` (docs/benchmarks.md, "the flop-count limit").
//!
//! This is a **measuring probe, not a second filter**: it lives in a bench, handles only the
//! paper example's shape (constant coefficients, one observation, one `a2` term) and is
//! checked against the library on the whole 10,000-step run before anything is timed — the
//! bench stops if any entry of `m`, `P`, `P(t,t-h)` differs by more than 1e-12 relative to
//! the largest entry of its quantity. The fused multiply-adds round differently, so the
//! agreement is close, not bit-for-bit (the figure is printed).
//!
//! Run: `cargo bench --bench ceiling` (on a CPU without AVX2 + FMA it says so and stops).

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../common/mod.rs"]
mod common;

/// The probe is x86-64 only (AVX2 + FMA).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::common::{DT, STEPS, bench_filter_steps};
    use criterion::{BatchSize, Criterion, Throughput};
    use std::hint::black_box;
    use std::time::Instant;
    use tdfilter::model::{ConstantCoefficients, DelayModel};
    use tdfilter::{Const, Filter, Grid, Matrix, Prior};

    /// A padded column: three entries and a zero.
    type Col = [f64; 4];
    /// A 3 x 3 matrix as three padded columns.
    type Mat = [Col; 3];

    /// The constant coefficients of the paper example, padded ([`Frame`] of the library).
    #[derive(Clone, Copy)]
    #[repr(C, align(64))]
    struct Coeffs {
        c0: Col,
        a1: Mat,
        a1d: Mat,
        q: Mat,
        q_cross: Mat,
        /// Row `A` (M = 1) as a column.
        obs_a: Col,
        obs_a_delayed: Col,
        /// The unit column `e_i` of the one `a2` term's output row `i`.
        e_i: Col,
        obs_a0: f64,
        r_inv: f64,
        r_cross: f64,
        dt: f64,
        /// The `a2` term `c · z_j(t) · z_k(t-h)` in row `i` (`e_i`).
        j: usize,
        k: usize,
        c: f64,
    }

    /// A history entry, aligned so that no column straddles a cache line.
    #[derive(Clone, Copy)]
    #[repr(C, align(32))]
    struct Aligned<T>(T);

    /// State, delay history and its read cursors.
    #[derive(Clone)]
    struct Probe {
        m: Col,
        p: Mat,
        ptd: Mat,
        rtd: Mat,
        k: usize,
        d: usize,
        hist_m: Vec<Aligned<Col>>,
        hist_p: Vec<Aligned<Mat>>,
        /// Slots of `m_k`, `m_{k-d}`, `m_{k-2d}`, `P_k`, `P_{k-d}`.
        at_m: usize,
        at_md: usize,
        at_mdd: usize,
        at_p: usize,
        at_pd: usize,
    }

    fn col(v: &[f64]) -> Col {
        [v[0], v[1], v[2], 0.0]
    }

    fn mat(x: &Matrix<3, 3>) -> Mat {
        let s = x.as_slice();
        [col(&s[0..3]), col(&s[3..6]), col(&s[6..9])]
    }

    /// `a s + c`, fused.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn fma(a: Col, s: f64, c: Col) -> Col {
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = a[i].mul_add(s, c[i]);
        }
        out
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn scale(a: Col, s: f64) -> Col {
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = a[i] * s;
        }
        out
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn add(a: Col, b: Col) -> Col {
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = a[i] + b[i];
        }
        out
    }

    /// `a x` for a padded column `x`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn mat_col(a: &Mat, x: Col) -> Col {
        fma(a[2], x[2], fma(a[1], x[1], scale(a[0], x[0])))
    }

    /// `a b`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn mul(a: &Mat, b: &Mat) -> Mat {
        [mat_col(a, b[0]), mat_col(a, b[1]), mat_col(a, b[2])]
    }

    /// `a bᵀ`.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn mul_tr(a: &Mat, b: &Mat) -> Mat {
        let t = transpose(b);
        mul(a, &t)
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn transpose(a: &Mat) -> Mat {
        let mut t = [[0.0; 4]; 3];
        for (c, column) in t.iter_mut().enumerate() {
            for (r, x) in column.iter_mut().take(3).enumerate() {
                *x = a[r][c];
            }
        }
        t
    }

    #[inline]
    fn advance(slot: usize, len: usize) -> usize {
        if slot + 1 == len { 0 } else { slot + 1 }
    }

    /// One step of the paper's (3)-(5), model.md §4: the library's operations, with each
    /// `a * b + c` fused.
    /// Returns `false` if a value became non-finite (the state is then left unchanged).
    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    fn step(f: &Coeffs, s: &mut Probe, y: f64) -> bool {
        let (m, p, ptd, dt) = (s.m, s.p, s.ptd, f.dt);
        let md = s.hist_m[s.at_md].0;
        let l = mat_col(&p, f.obs_a); //                 P Aᵀ
        let w = scale(l, f.r_inv); //                     P Aᵀ R⁻¹
        let a_m = f.obs_a[0] * m[0] + f.obs_a[1] * m[1] + f.obs_a[2] * m[2];
        let innovation = (y - f.obs_a0 - a_m) * dt;
        // a2 ⊗ (m, md) + a2 : Ptd, and J = a1 + 2 (a2 · md).
        let bilinear = scale(f.e_i, f.c * m[f.j] * md[f.k] + f.c * ptd[f.k][f.j]);
        let drift = add(
            add(add(f.c0, mat_col(&f.a1, m)), mat_col(&f.a1d, md)),
            bilinear,
        );
        let m_next = fma(w, innovation, fma(drift, dt, m));
        let mut j = f.a1;
        j[f.j] = fma(f.e_i, 2.0 * f.c * md[f.k], j[f.j]);
        let jp = mul(&j, &p);
        let jpt = transpose(&jp);
        let mut x = [[0.0; 4]; 3]; // P + dP dt, dP = J P + (J P)ᵀ + Q - w lᵀ
        for c in 0..3 {
            let dp = add(add(jp[c], jpt[c]), fma(w, -l[c], f.q[c]));
            x[c] = fma(dp, dt, p[c]);
        }
        let xt = transpose(&x);
        let mut p_next = [[0.0; 4]; 3];
        for c in 0..3 {
            p_next[c] = scale(add(x[c], xt[c]), 0.5);
        }
        let ptd_next = if s.k >= s.d {
            let mdd = s.hist_m[s.at_mdd].0;
            let pd = s.hist_p[s.at_pd].0;
            let mut jdd = f.a1;
            jdd[f.j] = fma(f.e_i, 2.0 * f.c * mdd[f.k], jdd[f.j]);
            let ld = mat_col(&pd, f.obs_a_delayed); //    Pd A(t-h)ᵀ
            let lr = scale(l, f.r_cross);
            let u = [scale(lr, ld[0]), scale(lr, ld[1]), scale(lr, ld[2])]; // P K Pd
            let ut = transpose(&u);
            let jx = mul(&j, &ptd);
            let xj = mul_tr(&ptd, &jdd);
            let mut next = [[0.0; 4]; 3];
            for c in 0..3 {
                let rate = fma(add(u[c], ut[c]), -0.5, add(add(jx[c], xj[c]), f.q_cross[c]));
                next[c] = fma(rate, dt, ptd[c]);
            }
            next
        } else {
            s.rtd
        };
        let all = [
            m_next,
            p_next[0],
            p_next[1],
            p_next[2],
            ptd_next[0],
            ptd_next[1],
            ptd_next[2],
        ];
        let mut carries = [0u64; 4];
        for v in &all {
            for i in 0..4 {
                carries[i] |= (v[i].to_bits() & 0x7ff0_0000_0000_0000) + 0x0010_0000_0000_0000;
            }
        }
        if (carries[0] | carries[1] | carries[2] | carries[3]) >> 63 != 0 {
            return false;
        }
        let (nm, np) = (s.hist_m.len(), s.hist_p.len());
        s.at_m = advance(s.at_m, nm);
        s.at_md = advance(s.at_md, nm);
        s.at_mdd = advance(s.at_mdd, nm);
        s.at_p = advance(s.at_p, np);
        s.at_pd = advance(s.at_pd, np);
        s.hist_m[s.at_m] = Aligned(m_next);
        s.hist_p[s.at_p] = Aligned(p_next);
        s.m = m_next;
        s.p = p_next;
        s.ptd = ptd_next;
        s.k += 1;
        true
    }

    /// The largest `|exact - probed|` relative to the largest `|exact|`.
    fn relative_gap(exact: &[f64], probed: &[f64]) -> f64 {
        let size = exact.iter().fold(f64::MIN_POSITIVE, |a, v| a.max(v.abs()));
        exact
            .iter()
            .zip(probed)
            .fold(0.0, |g, (e, q)| g.max((e - q).abs() / size))
    }

    /// The probe's coefficients and initial state for `model` and `prior`; panics unless
    /// `a2` has exactly one term (the paper example's shape).
    fn probe(
        model: &DelayModel<Const<3>, Const<1>, ConstantCoefficients<Const<3>, Const<1>>>,
        prior: &Prior<Const<3>>,
    ) -> (Coeffs, Probe) {
        // The frame of constant coefficients, as the library computes it (model.md §2).
        let c = model.coefficients();
        let q = c.g * c.g.transpose();
        let r_inv = (c.obs_b * c.obs_b.transpose())
            .cholesky()
            .expect("R positive definite")
            .inverse();
        let r_cross = r_inv * (c.obs_b * c.obs_b.transpose()) * r_inv;
        let [t] = model.a2().terms() else {
            panic!("the probe takes exactly one a2 term")
        };
        let d = tdfilter::model::delay_steps(model.delay(), DT).expect("whole steps");
        let coeffs = Coeffs {
            c0: col(c.c0.as_slice()),
            a1: mat(&c.a1),
            a1d: mat(&c.a1d),
            q: mat(&q),
            q_cross: mat(&((q + q) * 0.5)),
            obs_a: col(c.obs_a.as_slice()),
            obs_a_delayed: col(c.obs_a.as_slice()),
            e_i: std::array::from_fn(|r| if r == t.i { 1.0 } else { 0.0 }),
            obs_a0: c.obs_a0[0],
            r_inv: r_inv[(0, 0)],
            r_cross: r_cross[(0, 0)],
            dt: DT,
            j: t.j,
            k: t.k,
            c: t.c,
        };
        // m: slot 0 holds m_0, the other 2d slots the prior history m_{-2d} .. m_{-1} (the
        // cursors read m_{k-d} from slot d+1 and m_{k-2d} from slot 1); P: slot 0 holds P_0,
        // and P_{k-d} is read only once k >= d, by which time its slot has been written.
        let mut hist_m = vec![Aligned(col(prior.m_hist().as_slice())); 2 * d + 1];
        hist_m[0] = Aligned(col(prior.m0().as_slice()));
        let state = Probe {
            m: col(prior.m0().as_slice()),
            p: mat(prior.p0()),
            ptd: mat(prior.rtd()),
            rtd: mat(prior.rtd()),
            k: 0,
            d,
            hist_m,
            hist_p: vec![Aligned(mat(prior.p0())); d + 1],
            at_m: 0,
            at_md: d + 1,
            at_mdd: 1,
            at_p: 0,
            at_pd: 1,
        };
        (coeffs, state)
    }

    pub fn bench(c: &mut Criterion) {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            println!("ceiling: this CPU has no AVX2 + FMA; nothing measured");
            return;
        }
        let paper = super::common::PaperExample::new();
        let (model, prior) = (paper.model.clone(), &paper.prior);
        let ys = paper.observations();
        let (coeffs, start) = probe(&model, prior);
        let filter = Filter::new(model, prior, Grid::new(0.0, DT).unwrap()).expect("filter");

        // The probe must compute the library's filter before its time means anything.
        let (mut lib, mut s) = (filter.clone(), start.clone());
        let mut worst = 0.0_f64;
        let unpadded = |x: &Mat| -> [f64; 9] { std::array::from_fn(|i| x[i / 3][i % 3]) };
        for y in &ys {
            let st = lib.step(y).expect("finite");
            // SAFETY: AVX2 and FMA were detected above.
            assert!(unsafe { step(&coeffs, &mut s, y[0]) }, "probe diverged");
            worst = worst
                .max(relative_gap(st.m.as_slice(), &s.m[..3]))
                .max(relative_gap(st.p.as_slice(), &unpadded(&s.p)))
                .max(relative_gap(st.ptd.as_slice(), &unpadded(&s.ptd)));
        }
        println!(
            "ceiling: probe vs library over {STEPS} steps: largest difference {worst:.2e} of the largest entry (limit 1e-12)"
        );
        assert!(
            worst <= 1e-12,
            "the probe does not compute the library's filter"
        );

        let mut g = c.benchmark_group("ceiling_N3_M1_d5000");
        g.throughput(Throughput::Elements(STEPS as u64));
        bench_filter_steps(&mut g, "library_filter_step", &filter, &ys);
        g.bench_function("probe_avx2_fma", |b| {
            b.iter_batched(
                || start.clone(),
                |mut s| {
                    for y in &ys {
                        // SAFETY: AVX2 and FMA were detected above.
                        black_box(unsafe { step(&coeffs, &mut s, black_box(y[0])) });
                    }
                    s
                },
                BatchSize::PerIteration,
            )
        });
        g.finish();

        // The machine is noisy: the same two runs again, interleaved, so that each pair of
        // timings shares its conditions; the ratio of each pair, and each side's best.
        let reps = 100;
        let (mut lib_ns, mut probe_ns, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..reps {
            let (mut f, mut s) = (filter.clone(), start.clone());
            let t = Instant::now();
            for y in &ys {
                black_box(f.step(black_box(y)).expect("finite"));
            }
            let lib = t.elapsed().as_secs_f64() * 1e9 / STEPS as f64;
            let t = Instant::now();
            for y in &ys {
                // SAFETY: AVX2 and FMA were detected above.
                black_box(unsafe { step(&coeffs, &mut s, black_box(y[0])) });
            }
            let probe = t.elapsed().as_secs_f64() * 1e9 / STEPS as f64;
            black_box((&f, &s));
            lib_ns.push(lib);
            probe_ns.push(probe);
            ratios.push(probe / lib);
        }
        for v in [&mut lib_ns, &mut probe_ns, &mut ratios] {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "ceiling: interleaved, {reps} x {STEPS} steps each: library min {:.1} ns/step, probe min {:.1} ns/step; probe / library median {:.2}",
            lib_ns[0],
            probe_ns[0],
            ratios[reps / 2]
        );
    }
}

fn bench(c: &mut Criterion) {
    #[cfg(target_arch = "x86_64")]
    x86::bench(c);
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = c;
        println!("ceiling: the probe is x86-64 only; nothing measured");
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);

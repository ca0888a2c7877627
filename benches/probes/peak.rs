//! This core's arithmetic limits, measured in the same run as the filter benchmarks:
//! the clock, the double-precision flop peak that docs/benchmarks.md's flop-count bound is
//! taken against, and the latencies of the additions and multiplications that make up
//! the filter step's critical path.
//!
//! Each figure is the best of fifteen timed loops of hand-written instructions (`asm!`, so
//! the compiler can neither drop nor reorder them): independent accumulators for
//! throughput, one dependent chain for latency. The clock is read off a chain of 64-bit
//! integer multiplications, whose latency is 3 cycles on every x86-64 core of the last
//! fifteen years (Intel since Nehalem, AMD since Zen).
//!
//! Run: `cargo bench --bench peak` (about two seconds). Prints nothing but a note on
//! other architectures.

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::asm;
    use std::time::Instant;

    const ITERS: u64 = 20_000_000;

    /// Best (shortest) of fifteen timings of `f`, in seconds.
    fn best(mut f: impl FnMut()) -> f64 {
        (0..15)
            .map(|_| {
                let start = Instant::now();
                f();
                start.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// `ITERS * 4` dependent `imul`s.
    fn imul_chain() {
        let mut x: u64 = 3;
        // SAFETY: integer register arithmetic only.
        unsafe {
            asm!(
                "2:",
                "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}",
                "dec {n}", "jnz 2b",
                x = inout(reg) x, n = inout(reg) ITERS => _,
                options(nomem, nostack),
            );
        }
        std::hint::black_box(x);
    }

    /// `ITERS * 12` independent two-lane operations on twelve accumulators, `$even` on
    /// the even ones and `$odd` on the odd ones.
    macro_rules! sse2_throughput {
        ($name:ident, $even:literal, $odd:literal) => {
            fn $name() {
                let one = 1.0f64;
                // SAFETY: SSE2 is part of x86-64; registers only, besides reading `one`.
                unsafe {
                    asm!(
                        "movsd xmm12, [{one}]", "unpcklpd xmm12, xmm12",
                        "movapd xmm0, xmm12", "movapd xmm1, xmm12", "movapd xmm2, xmm12",
                        "movapd xmm3, xmm12", "movapd xmm4, xmm12", "movapd xmm5, xmm12",
                        "movapd xmm6, xmm12", "movapd xmm7, xmm12", "movapd xmm8, xmm12",
                        "movapd xmm9, xmm12", "movapd xmm10, xmm12", "movapd xmm11, xmm12",
                        "2:",
                        concat!($even, " xmm0, xmm12"), concat!($odd, " xmm1, xmm12"),
                        concat!($even, " xmm2, xmm12"), concat!($odd, " xmm3, xmm12"),
                        concat!($even, " xmm4, xmm12"), concat!($odd, " xmm5, xmm12"),
                        concat!($even, " xmm6, xmm12"), concat!($odd, " xmm7, xmm12"),
                        concat!($even, " xmm8, xmm12"), concat!($odd, " xmm9, xmm12"),
                        concat!($even, " xmm10, xmm12"), concat!($odd, " xmm11, xmm12"),
                        "dec {n}", "jnz 2b",
                        one = in(reg) &one, n = inout(reg) ITERS => _,
                        out("xmm0") _, out("xmm1") _, out("xmm2") _, out("xmm3") _,
                        out("xmm4") _, out("xmm5") _, out("xmm6") _, out("xmm7") _,
                        out("xmm8") _, out("xmm9") _, out("xmm10") _, out("xmm11") _,
                        out("xmm12") _, options(nostack, readonly),
                    );
                }
            }
        };
    }
    sse2_throughput!(addpd_throughput, "addpd", "addpd");
    sse2_throughput!(mulpd_throughput, "mulpd", "mulpd");
    sse2_throughput!(mixed_throughput, "addpd", "mulpd");

    /// `ITERS * 4` dependent scalar `op`s.
    macro_rules! sse2_latency {
        ($name:ident, $op:literal) => {
            fn $name() {
                let one = 1.0f64;
                // SAFETY: as above.
                unsafe {
                    asm!(
                        "movsd xmm0, [{one}]", "movsd xmm1, [{one}]",
                        "2:",
                        concat!($op, " xmm0, xmm1"), concat!($op, " xmm0, xmm1"),
                        concat!($op, " xmm0, xmm1"), concat!($op, " xmm0, xmm1"),
                        "dec {n}", "jnz 2b",
                        one = in(reg) &one, n = inout(reg) ITERS => _,
                        out("xmm0") _, out("xmm1") _, options(nostack, readonly),
                    );
                }
            }
        };
    }
    sse2_latency!(addsd_latency, "addsd");
    sse2_latency!(mulsd_latency, "mulsd");

    /// `ITERS * 12` independent `vfmadd231pd` on twelve accumulators of `$r` registers
    /// (`"zmm"` or `"ymm"`), compiled with `$feature`.
    macro_rules! fma_throughput {
        ($name:ident, $feature:literal, $r:literal, [$($clobber:tt),*]) => {
            #[target_feature(enable = $feature)]
            fn $name() {
                let (one, small) = (1.0f64, 1e-9f64);
                // SAFETY: the caller checked the target feature; registers only, besides
                // reading `one` and `small`.
                unsafe {
                    asm!(
                        concat!("vbroadcastsd ", $r, "12, [{one}]"),
                        concat!("vbroadcastsd ", $r, "13, [{small}]"),
                        concat!("vmovapd ", $r, "0, ", $r, "12"), concat!("vmovapd ", $r, "1, ", $r, "12"),
                        concat!("vmovapd ", $r, "2, ", $r, "12"), concat!("vmovapd ", $r, "3, ", $r, "12"),
                        concat!("vmovapd ", $r, "4, ", $r, "12"), concat!("vmovapd ", $r, "5, ", $r, "12"),
                        concat!("vmovapd ", $r, "6, ", $r, "12"), concat!("vmovapd ", $r, "7, ", $r, "12"),
                        concat!("vmovapd ", $r, "8, ", $r, "12"), concat!("vmovapd ", $r, "9, ", $r, "12"),
                        concat!("vmovapd ", $r, "10, ", $r, "12"), concat!("vmovapd ", $r, "11, ", $r, "12"),
                        "2:",
                        concat!("vfmadd231pd ", $r, "0, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "1, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "2, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "3, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "4, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "5, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "6, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "7, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "8, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "9, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "10, ", $r, "12, ", $r, "13"),
                        concat!("vfmadd231pd ", $r, "11, ", $r, "12, ", $r, "13"),
                        "dec {n}", "jnz 2b",
                        "vzeroupper",
                        one = in(reg) &one, small = in(reg) &small, n = inout(reg) ITERS => _,
                        $(out($clobber) _,)* options(nostack, readonly),
                    );
                }
            }
        };
    }
    fma_throughput!(
        fma_zmm_throughput,
        "avx512f",
        "zmm",
        [
            "zmm0", "zmm1", "zmm2", "zmm3", "zmm4", "zmm5", "zmm6", "zmm7", "zmm8", "zmm9",
            "zmm10", "zmm11", "zmm12", "zmm13"
        ]
    );
    fma_throughput!(
        fma_ymm_throughput,
        "avx2,fma",
        "ymm",
        [
            "ymm0", "ymm1", "ymm2", "ymm3", "ymm4", "ymm5", "ymm6", "ymm7", "ymm8", "ymm9",
            "ymm10", "ymm11", "ymm12", "ymm13"
        ]
    );

    pub fn run() {
        let cycles_per_s = (ITERS * 4 * 3) as f64 / best(imul_chain);
        let ghz = cycles_per_s * 1e-9;
        println!("clock (64-bit imul chain, 3-cycle latency): {ghz:.2} GHz");
        let nominal = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("cpu MHz"))
                .and_then(|l| l.split(':').nth(1))
                .and_then(|v| v.trim().parse::<f64>().ok())
        });
        if let Some(mhz) = nominal {
            println!("clock in /proc/cpuinfo: {:.2} GHz", mhz * 1e-3);
        }
        // Every throughput loop runs `ITERS * 12` instructions.
        let report = |what: &str, lanes: u64, flops_per_lane: u64, secs: f64| {
            let ops = (ITERS * 12) as f64;
            let rate = ops / secs / cycles_per_s;
            let gflops = ops * (lanes * flops_per_lane) as f64 / secs * 1e-9;
            println!("{what}: {rate:.2} per cycle, {gflops:.1} GFLOP/s");
        };
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the feature was just detected.
            let secs = best(|| unsafe { fma_zmm_throughput() });
            report("vfmadd231pd zmm (8 lanes, 2 flops)", 8, 2, secs);
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the features were just detected.
            let secs = best(|| unsafe { fma_ymm_throughput() });
            report("vfmadd231pd ymm (4 lanes, 2 flops)", 4, 2, secs);
        }
        for (what, f) in [
            ("addpd xmm (SSE2, 2 lanes)", addpd_throughput as fn()),
            ("mulpd xmm (SSE2, 2 lanes)", mulpd_throughput),
            (
                "addpd + mulpd xmm, half each (SSE2, 2 lanes)",
                mixed_throughput,
            ),
        ] {
            report(what, 2, 1, best(f));
        }
        for (what, f) in [
            ("addsd", addsd_latency as fn()),
            ("mulsd", mulsd_latency as fn()),
        ] {
            let cycles = best(f) * cycles_per_s / (ITERS * 4) as f64;
            println!("{what} latency: {cycles:.2} cycles");
        }
    }
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    x86::run();
    #[cfg(not(target_arch = "x86_64"))]
    println!("peak: x86-64 only");
}

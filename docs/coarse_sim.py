#!/usr/bin/env python3
"""An independent simulator of coarse records (issue 42): numpy only, no tdfilter code.

Two record kinds, each written as the CSV that `tdfilter fit --observations` reads:

* ``fopdt`` -- a first-order plant with a dead time between samples, simulated *exactly*
  (zero-order hold of the input, the Ornstein-Uhlenbeck transition in closed form):

      dx = (a x(t) + g u(t - tau)) dt + s dW,    y_k = x(t_k) + v_k,   sd v_k = sigma_v,

  a = -0.5, g = 0.5, s = 0.2, tau = 2.5, sigma_v = 0.1, t_k = k (dt = 1), 2001 samples
  (t = 0..2000), x(0) = 0, u = 0 before t = 0. The input is a PRBS held over whole samples:
  u_k = +-1 (a fair coin), a new coin every `period` = 5 samples; u(t) = u_k on [t_k, t_{k+1}).
  Columns t,u1,y1.

* ``two-delays`` -- a fast and a slow delayed feedback (issue 43, docs/identification.md
  "Several delays"), dx = (a x(t) + b x(t - h) + c x(t - h2)) dt + s dW, y_k = x(t_k) + v_k,
  a = -1, b = -0.8, h = 0.4, c = 0.5, h2 = 1.5, s = 1, sigma_v = 0.3, dt = 0.05, 2000
  samples, Euler-Maruyama on 50 sub-steps a sample, x(s) = 0 for s <= 0. Columns t,y1.

* ``oscillator`` -- the delayed oscillator sampled yearly,

      dx = (a x(t) + b x(t - h)) dt + dW,        y_k = x(t_k) + v_k,   sd v_k = sigma_v,

  a = -0.5, b = -0.3, h = 2, sigma_v = 0.5, t_k = k (dt = 1), 2000 samples, the initial
  function x(s) = 0 for s <= 0. Euler-Maruyama on 1000 sub-steps a year (h = 2000
  sub-steps), sqrt(delta) N(0,1) per sub-step. Columns t,y1.

The exact FOPDT step (any tau, any dt). Write tau = (d_u + f) dt, d_u whole, 0 <= f < 1.
Over [t_k, t_{k+1}) the delayed input u(t - tau) is piecewise constant:

  * t in [t_k, t_k + f dt):       t - tau in [t_{k-d_u} - f dt, t_{k-d_u})       -> u_{k-d_u-1}
  * t in [t_k + f dt, t_{k+1}):   t - tau in [t_{k-d_u}, t_{k-d_u+1} - f dt)     -> u_{k-d_u}

(u_j = 0 for j < 0). Variation of constants, with r = t_{k+1} - t the time left:

  x_{k+1} = e^{a dt} x_k + g [ w_old u_{k-d_u-1} + w_new u_{k-d_u} ] + e_k,
  w_old   = int_{(1-f) dt}^{dt} e^{a r} dr = (e^{a dt} - e^{a (1-f) dt}) / a,
  w_new   = int_0^{(1-f) dt}    e^{a r} dr = (e^{a (1-f) dt} - 1) / a,
  Var e_k = s^2 int_0^{dt} e^{2 a r} dr = s^2 (e^{2 a dt} - 1) / (2 a).

For tau = 2.5, dt = 1: d_u = 2, f = 0.5, u_old = u_{k-3}, u_new = u_{k-2},
w_old = (e^a - e^{a/2}) / a, w_new = (e^{a/2} - 1) / a.

    python docs/coarse_sim.py fopdt --seed S -o FILE.csv
    python docs/coarse_sim.py oscillator --seed S -o FILE.csv
    python docs/coarse_sim.py two-delays --seed S -o FILE.csv
    python docs/coarse_sim.py --selftest
"""
import argparse
import math
import sys

import numpy as np

FOPDT = {"a": -0.5, "g": 0.5, "s": 0.2, "tau": 2.5, "sigma_v": 0.1,
         "dt": 1.0, "samples": 2001, "period": 5}
OSCILLATOR = {"a": -0.5, "b": -0.3, "s": 1.0, "h": 2.0, "sigma_v": 0.5,
              "dt": 1.0, "samples": 2000, "substeps": 1000}
TWO_DELAYS = {"a": -1.0, "b": -0.8, "h": 0.4, "c": 0.5, "h2": 1.5, "s": 1.0, "sigma_v": 0.3,
              "dt": 0.05, "samples": 2000, "substeps": 50}


def _streams(seed, n):
    """`n` independent generators from one seed (input, process noise, observation noise)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def split_delay(tau, dt):
    """tau = (d_u + f) dt, d_u whole, 0 <= f < 1 (f = 0 within 1e-9 of a whole number)."""
    steps = tau / dt
    d_u = round(steps)
    if abs(steps - d_u) <= 1e-9 * max(1.0, abs(steps)):
        return d_u, 0.0
    d_u = math.floor(steps)
    return d_u, steps - d_u


def zoh_weights(a, dt, tau):
    """(e^{a dt}, w_old, w_new, d_u, noise variance per unit s^2) of the exact step."""
    d_u, f = split_delay(tau, dt)
    phi = math.exp(a * dt)
    mid = math.exp(a * (1.0 - f) * dt)
    w_old = (phi - mid) / a          # u_{k-d_u-1}, over [t_k, t_k + f dt)
    w_new = (mid - 1.0) / a          # u_{k-d_u},   over [t_k + f dt, t_{k+1})
    q1 = (math.exp(2.0 * a * dt) - 1.0) / (2.0 * a)
    return phi, w_old, w_new, d_u, q1


def prbs(rng, samples, period):
    """u_k = +-1, a fair coin for each hold of `period` samples."""
    holds = -(-samples // period)
    coins = np.where(rng.integers(0, 2, size=holds) == 1, 1.0, -1.0)
    return np.repeat(coins, period)[:samples]


def fopdt_states(u, x0, a, g, s, tau, dt, noise):
    """The exact states x_0..x_{R-1} for the held input u_0..u_{R-1}; `noise` N(0,1) of R-1."""
    phi, w_old, w_new, d_u, q1 = zoh_weights(a, dt, tau)
    sd = s * math.sqrt(q1)
    R = len(u)
    up = np.concatenate([np.zeros(d_u + 1), u])   # up[j + d_u + 1] = u_j, zero for j < 0
    x = np.empty(R)
    x[0] = x0
    for k in range(R - 1):
        u_old = up[k - d_u - 1 + d_u + 1]         # u_{k-d_u-1}
        u_new = up[k - d_u + d_u + 1]             # u_{k-d_u}
        x[k + 1] = phi * x[k] + g * (w_old * u_old + w_new * u_new) + sd * noise[k]
    return x


def simulate_fopdt(seed, p=FOPDT):
    r_u, r_w, r_v = _streams(seed, 3)
    R = p["samples"]
    u = prbs(r_u, R, p["period"])
    x = fopdt_states(u, 0.0, p["a"], p["g"], p["s"], p["tau"], p["dt"], r_w.standard_normal(R - 1))
    y = x + p["sigma_v"] * r_v.standard_normal(R)
    t = p["dt"] * np.arange(R)
    return {"t": t, "u1": u, "y1": y, "x": x}


def simulate_oscillator(seed, p=OSCILLATOR):
    r_w, r_v = _streams(seed, 2)
    R, n = p["samples"], p["substeps"]
    delta = p["dt"] / n
    d = round(p["h"] / delta)
    N = (R - 1) * n
    xi = r_w.standard_normal(N) * (p["s"] * math.sqrt(delta))
    a, b = p["a"], p["b"]
    x = np.zeros(N + 1)            # x(0) = 0; x(s) = 0 for s < 0 (the lag below d)
    ad = 1.0 + a * delta
    bd = b * delta
    # x_{i+1} = x_i + (a x_i + b x_{i-d}) delta + s sqrt(delta) xi_i, x_{i-d} = 0 for i < d
    xl = x.tolist()
    xil = xi.tolist()
    for i in range(N):
        lag = xl[i - d] if i >= d else 0.0
        xl[i + 1] = ad * xl[i] + bd * lag + xil[i]
    x = np.asarray(xl)[::n]
    y = x + p["sigma_v"] * r_v.standard_normal(R)
    t = p["dt"] * np.arange(R)
    return {"t": t, "y1": y, "x": x}


def simulate_two_delays(seed, p=TWO_DELAYS):
    """dx = (a x(t) + b x(t - h) + c x(t - h2)) dt + s dW, y_k = x(t_k) + v_k (issue 43):
    Euler-Maruyama on `substeps` sub-steps a sample, x(s) = 0 for s <= 0."""
    r_w, r_v = _streams(seed, 2)
    R, n = p["samples"], p["substeps"]
    delta = p["dt"] / n
    d1, d2 = round(p["h"] / delta), round(p["h2"] / delta)
    N = (R - 1) * n
    xil = (r_w.standard_normal(N) * (p["s"] * math.sqrt(delta))).tolist()
    ad, bd, cd = 1.0 + p["a"] * delta, p["b"] * delta, p["c"] * delta
    xl = [0.0] * (N + 1)
    for i in range(N):
        l1 = xl[i - d1] if i >= d1 else 0.0
        l2 = xl[i - d2] if i >= d2 else 0.0
        xl[i + 1] = ad * xl[i] + bd * l1 + cd * l2 + xil[i]
    x = np.asarray(xl)[::n]
    y = x + p["sigma_v"] * r_v.standard_normal(R)
    t = p["dt"] * np.arange(R)
    return {"t": t, "y1": y, "x": x}


def write_csv(path, rec, columns):
    with open(path, "w") as f:
        f.write(",".join(columns) + "\n")
        for row in zip(*(rec[c] for c in columns)):
            f.write(",".join(repr(float(v)) for v in row) + "\n")


KINDS = {
    "fopdt": (simulate_fopdt, ["t", "u1", "y1"]),
    "oscillator": (simulate_oscillator, ["t", "y1"]),
    "two-delays": (simulate_two_delays, ["t", "y1"]),
}


def simulate(kind, seed, path):
    fn, cols = KINDS[kind]
    rec = fn(seed)
    write_csv(path, rec, cols)
    return rec


# ---------------------------------------------------------------------------------------
def _euler_fopdt(u, a, g, tau, dt, samples, sub):
    """Brute force: noise-free Euler on `sub` sub-steps a sample, the input read directly
    as the held u(t - tau) = u_{floor((t - tau)/dt)} (zero before 0) at each sub-step's middle."""
    delta = dt / sub
    x = 0.0
    out = [0.0]
    ul = list(u)
    for k in range(samples - 1):
        for i in range(sub):
            t = k * dt + (i + 0.5) * delta - tau
            j = math.floor(t / dt)
            uv = ul[j] if j >= 0 else 0.0
            x += (a * x + g * uv) * delta
        out.append(x)
    return np.array(out)


def selftest():
    ok = True
    rng = np.random.default_rng(12345)
    # 1. The exact step against a fine Euler (10^5 sub-steps a sample), noise free.
    samples, sub = 14, 100_000
    for tau, dt, a in [(2.5, 1.0, -0.5), (0.3, 1.0, -0.5), (3.0, 1.0, -0.5),
                       (1.75, 0.5, -1.3), (0.0, 1.0, -0.5)]:
        u = np.where(rng.integers(0, 2, size=samples) == 1, 1.0, -1.0)
        exact = fopdt_states(u, 0.0, a, 0.5, 0.0, tau, dt, np.zeros(samples - 1))
        fine = _euler_fopdt(u, a, 0.5, tau, dt, samples, sub)
        err = np.max(np.abs(exact - fine))
        scale = np.max(np.abs(exact))
        good = err <= 1e-4 * max(scale, 1e-3) + 1e-9
        ok &= good
        print(f"fopdt exact step vs Euler 1e5/sample: tau={tau} dt={dt} a={a}: "
              f"max |diff| = {err:.3e} (max |x| = {scale:.3f}) {'ok' if good else 'FAIL'}")
    # 2. The weights of tau = 2.5, dt = 1, written out as in the brief.
    a = -0.5
    phi, w_old, w_new, d_u, q1 = zoh_weights(a, 1.0, 2.5)
    want = ((math.exp(a) - math.exp(a * 0.5)) / a, (math.exp(a * 0.5) - 1) / a,
            (math.exp(2 * a) - 1) / (2 * a))
    good = d_u == 2 and np.allclose([w_old, w_new, q1], want, rtol=1e-15, atol=0)
    ok &= good
    print(f"tau=2.5: d_u={d_u}, w_old={w_old:.12f}, w_new={w_new:.12f}, q1={q1:.12f} "
          f"{'ok' if good else 'FAIL'}")
    # the static gain: w_old + w_new = (e^a - 1)/a, so x -> -g/a u = u
    good = abs((w_old + w_new) - (math.exp(a) - 1) / a) < 1e-15
    ok &= good
    # 3. The noise variance by Monte Carlo of the OU without input: the stationary variance
    #    s^2 q1 / (1 - e^{2a}) = s^2 / (-2a).
    s = 0.2
    xs = fopdt_states(np.zeros(200_001), 0.0, a, 0.5, s, 2.5, 1.0,
                      np.random.default_rng(7).standard_normal(200_000))
    v = np.var(xs[1000:])
    want = s * s / (-2 * a)
    good = abs(v / want - 1) < 0.03
    ok &= good
    print(f"OU stationary variance (200k samples): {v:.5f} vs {want:.5f} {'ok' if good else 'FAIL'}")
    # 4. The oscillator: the same seed gives the same record; the stationary variance of
    #    the sampled states is finite and of the right order (a smoke check).
    r1, r2 = simulate_oscillator(3), simulate_oscillator(3)
    good = np.array_equal(r1["y1"], r2["y1"]) and r1["x"][0] == 0.0 and len(r1["t"]) == OSCILLATOR["samples"]
    ok &= good
    print(f"oscillator: reproducible, x(0) = 0, {OSCILLATOR['samples']} samples {'ok' if good else 'FAIL'}; "
          f"var x = {np.var(r1['x']):.3f}")
    r = simulate_fopdt(3)
    good = len(r["t"]) == 2001 and r["t"][-1] == 2000.0 and set(np.unique(r["u1"])) <= {-1.0, 1.0}
    holds = r["u1"].reshape(-1)[:2000].reshape(400, 5)
    good &= bool(np.all(holds == holds[:, :1]))
    ok &= good
    print(f"fopdt: 2001 samples to t = 2000, u = +-1 held 5 samples {'ok' if good else 'FAIL'}")
    print("selftest", "passed" if ok else "FAILED")
    return ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("kind", nargs="?", choices=sorted(KINDS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output")
    ap.add_argument("--selftest", action="store_true")
    args = ap.parse_args(argv)
    if args.selftest:
        return 0 if selftest() else 1
    if args.kind is None or args.output is None:
        ap.error("KIND and -o FILE are needed (or --selftest)")
    simulate(args.kind, args.seed, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())

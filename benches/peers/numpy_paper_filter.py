#!/usr/bin/env python3
"""What a user would otherwise write: the paper's filter step (model.md §2/§4, eqs (20)-(22)
for the paper's example, N = 3, M = 1) in NumPy, and filterpy's KalmanFilter
predict+update at the same N on a linear problem. Prints nanoseconds per step.

Independent of the Rust code: written from docs/model.md, dense matrices, the same Euler step.
Run through benches/peers/run.sh (which makes the venv and runs the Rust step beside it).
"""
import json
import sys
import time

import numpy as np


def paper_filter(ys, dt=0.001, d=5000, trace=None):
    """The paper's filter on samples `ys`; returns (ns per step, final m). With a list
    `trace`, appends (m_k, diag P_k) for k = 0 .. len(ys) (the rows `tdfilter` writes)."""
    # extended paper example: z = [x1, x2, theta]; a1[0][1] = 1; a2 term (i=1, j=2, k=1)
    a1 = np.zeros((3, 3)); a1[0, 1] = 1.0
    q = np.diag([0.0, 1.0, 1.0])
    A = np.array([[1.0, 0.0, 0.0]]); r_inv = np.array([[1.0]])
    p0 = np.array([[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]])
    m = np.array([0.1, 0.1, 0.0]); p = p0.copy(); ptd = p0.copy()
    m_hist = [np.array([0.1, 0.1, 0.0])] * d + [m.copy()]  # m_{-d} .. m_0
    p_hist = [p.copy()]
    def a2_dot(v):  # (a2 · v)_ij = sum_k a2[i][j][k] v_k
        out = np.zeros((3, 3)); out[1, 2] = v[1]; return out
    def a2_apply(u, v):
        out = np.zeros(3); out[1] = u[2] * v[1]; return out
    def a2_contract(x):
        out = np.zeros(3); out[1] = x[2, 1]; return out
    start = time.perf_counter()
    if trace is not None:
        trace.append((m.copy(), np.diag(p).copy()))
    for k, y in enumerate(ys):
        md = m_hist[-1 - d]
        l = p @ A.T; w = l @ r_inv
        innov = (np.array([y]) - A @ m) * dt
        drift = a1 @ m + a2_apply(m, md) + a2_contract(ptd)
        m_next = m + drift * dt + w @ innov
        j = a1 + 2.0 * a2_dot(md)
        jp = j @ p
        p_next = p + (jp + jp.T + q - w @ l.T) * dt
        p_next = 0.5 * (p_next + p_next.T)
        if k >= d:
            mdd = m_hist[-1 - 2 * d]; pd = p_hist[-1 - d]
            jdd = a1 + 2.0 * a2_dot(mdd)
            u = l @ r_inv @ (pd @ A.T).T
            ptd = ptd + (j @ ptd + ptd @ jdd.T + q - 0.5 * (u + u.T)) * dt
        m, p = m_next, p_next
        if trace is not None:
            trace.append((m.copy(), np.diag(p).copy()))
        m_hist.append(m); p_hist.append(p)
        if len(m_hist) > 2 * d + 1: m_hist.pop(0)
        if len(p_hist) > d + 1: p_hist.pop(0)
    elapsed = time.perf_counter() - start
    return elapsed / len(ys) * 1e9, m


def filterpy_kf(ys):
    from filterpy.kalman import KalmanFilter
    kf = KalmanFilter(dim_x=3, dim_z=1)
    dt = 0.001
    kf.F = np.eye(3) + dt * np.array([[0.0, 1.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, 0.0]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.Q = np.diag([0.0, 1.0, 1.0]) * dt
    kf.R = np.array([[1.0 / dt]])
    kf.x = np.array([[0.1], [0.1], [0.0]])
    kf.P = np.eye(3) * 100.0
    start = time.perf_counter()
    for y in ys:
        kf.predict()
        kf.update(y)
    return (time.perf_counter() - start) / len(ys) * 1e9


if __name__ == "__main__":
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    rng = np.random.default_rng(1)
    ys = 1000.0 + rng.standard_normal(steps) * 30.0
    # two passes, keep the faster (warm caches)
    np_ns = min(paper_filter(ys)[0] for _ in range(2))
    fp_ns = min(filterpy_kf(ys) for _ in range(2))
    import filterpy
    print(json.dumps({"numpy_paper_filter_ns_per_step": np_ns, "filterpy_kf_ns_per_step": fp_ns,
                      "numpy": np.__version__, "filterpy": filterpy.__version__, "python": sys.version.split()[0]}))

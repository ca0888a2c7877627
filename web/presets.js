// The page's presets and the scenario the sliders describe, in the CLI's TOML schema.

export const PRESETS = {
  fig1: { theta: 0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  fig2: { theta: -0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  consistent: { theta: -0.5, delay: 1, bnoise: 1, obsnoise: 1, prior: 1, seed: 11, x0: [1, -0.5], m0: 0, horizon: 20, dt: 0.005, q: 0.01, paperPrior: false },
};

// A number in TOML: always with a decimal point or exponent (shortest round-trip otherwise).
const num = (x) => (Number.isInteger(x) ? x.toFixed(1) : String(x));
const vec = (v) => `[${v.map(num).join(', ')}]`;
const mat = (m) => `[${m.map(vec).join(', ')}]`;

/** The scenario the sliders describe, in the CLI's schema. */
export function scenarioToml(s) {
  const p = s.prior;
  const p0 = s.paperPrior ? [[p, p / 10, 0], [p / 10, p, 0], [0, 0, p]] : [[p, 0, 0], [0, p, 0], [0, 0, p / 4]];
  return `# dx1 = x2 dt, dx2 = theta x2(t-h) dt + b dW1, dy = x1 dt + B dW2, dtheta = sqrt(q) dW3
[model]
delay   = ${num(s.delay)}
a0      = [0.0, 0.0]
a       = [[0.0, 1.0], [0.0, 0.0]]
a_delay = [[0.0, 0.0], [0.0, "theta"]]
b       = [[0.0], [${num(s.bnoise)}]]

[observation]
a0 = [0.0]
a  = [[1.0, 0.0]]
b  = [[${num(s.obsnoise)}]]

[parameters.theta]
intensity = ${num(s.q)}

[truth]
x0         = ${vec(s.x0)}
history    = ${vec(s.x0)}
parameters = { theta = ${num(s.theta)} }

[filter]
m0                = ${vec([s.m0, s.m0, 0])}
history           = ${vec([s.m0, s.m0, 0])}
p0                = ${mat(p0)}
cross_covariance0 = ${mat(p0)}

[run]
t0      = 0.0
horizon = ${num(s.horizon)}
dt      = ${num(s.dt)}
seed    = ${s.seed}
`;
}

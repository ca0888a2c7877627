// The page's presets are the files examples/paper-fig1.toml, paper-fig2.toml,
// consistent-h1.toml and dead-time.toml (embedded by web/build.sh as pkg/presets.js); the
// sliders of a preset edit the lines they control and leave every other byte of the file
// as it is.
import { PRESET_TEXT } from './pkg/presets.js';

// A number in TOML: always with a decimal point or exponent (shortest round-trip otherwise).
const num = (x) => (Number.isInteger(x) ? x.toFixed(1) : String(x));
const vec = (v) => `[${v.map(num).join(', ')}]`;
const mat = (m) => `[${m.map(vec).join(', ')}]`;

/** The line of a TOML key in the table `table` (`[model]`, ...): its index in `lines`. */
function lineOf(lines, table, key) {
  let inTable = false;
  for (let i = 0; i < lines.length; i++) {
    const l = lines[i].trim();
    if (l.startsWith('[')) inTable = l.startsWith(`[${table}]`);
    else if (inTable && new RegExp(`^${key}\\s*=`).test(l)) return i;
  }
  throw new Error(`the preset has no ${table}.${key}`);
}

/** The value of `table.key` (a number or an array, as JSON reads it) and its line. */
function read(lines, table, key) {
  const i = lineOf(lines, table, key);
  const value = lines[i].split('=').slice(1).join('=').replace(/#.*$/, '').trim();
  return { i, value };
}

const SLIDER_FIELDS = {
  theta: ['truth', 'parameters', (v) => Number(v.match(/theta\s*=\s*([^\s,}]+)/)[1]), (x) => `{ theta = ${num(x)} }`],
  delay: ['model', 'delay', Number, num],
  bnoise: ['model', 'b', (v) => JSON.parse(v)[1][0], (x) => `[[0.0], [${num(x)}]]`],
  obsnoise: ['observation', 'b', (v) => JSON.parse(v)[0][0], (x) => `[[${num(x)}]]`],
  prior: ['filter', 'p0', (v) => JSON.parse(v)[0][0], null],
  seed: ['run', 'seed', Number, (x) => String(x)],
  tau: ['model', 'input_delay', Number, num],
  sigmav: ['parameters.sigma_v', 'value', Number, num],
};

/** The sliders of each preset: the paper's model has θ, h, b, B and P₀; the dead-time plant τ and σ_v. */
export const PRESET_SLIDERS = {
  fig1: ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'],
  fig2: ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'],
  consistent: ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'],
  deadtime: ['tau', 'sigmav', 'seed'],
};

/** Each preset's slider values, as its file has them. */
export const PRESETS = Object.fromEntries(Object.entries(PRESET_TEXT).map(([name, text]) => {
  const lines = text.split('\n');
  const values = {};
  for (const id of PRESET_SLIDERS[name]) {
    const [table, key, parse] = SLIDER_FIELDS[id];
    values[id] = parse(read(lines, table, key).value);
  }
  return [name, values];
}));

/** Replace the value on line `i`, keeping the key's spacing and a trailing comment. */
function setValue(lines, i, value) {
  const m = lines[i].match(/^(\s*[^=]+=\s*)([^#]*?)(\s*#.*)?$/);
  lines[i] = `${m[1]}${value}${m[3] ?? ''}`;
}

/** The scenario the sliders describe: preset `s.preset`'s file with the lines of the
 *  sliders that moved rewritten (the prior scales `P0` and `P(s,s-h)` together). */
export function scenarioToml(s) {
  const preset = PRESETS[s.preset];
  const lines = PRESET_TEXT[s.preset].split('\n');
  for (const id of PRESET_SLIDERS[s.preset]) {
    const [table, key, , write] = SLIDER_FIELDS[id];
    if (s[id] === preset[id]) continue;
    if (id === 'prior') {
      for (const k of ['p0', 'cross_covariance0']) {
        const { i, value } = read(lines, 'filter', k);
        // p / (p0 / x): the entries in proportion to P0's first, as p / 10 and p / 4 are
        const scaled = JSON.parse(value).map((row) => row.map((x) => (x === 0 ? 0 : s.prior / (preset.prior / x))));
        setValue(lines, i, mat(scaled));
      }
    } else {
      setValue(lines, read(lines, table, key).i, write(s[id]));
    }
  }
  return lines.join('\n');
}

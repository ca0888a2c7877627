//! The table layout of a run, owned here for the CLI, Python and the page.

use super::Row;

/// The estimate columns of a run's table (the command-line tool's CSV, the Python
/// package's `Run`): `m_<name>..`, `var_<name>..` (the diagonal of `P`), `loglik`
/// (cumulative, model.md §9).
pub fn estimate_columns(names: &[String]) -> Vec<String> {
    let m = names.iter().map(|s| format!("m_{s}"));
    let var = names.iter().map(|s| format!("var_{s}"));
    m.chain(var).chain(["loglik".to_string()]).collect()
}

/// The columns of a simulated record with one estimator (`tdfilter simulate`'s CSV and the
/// page's "Download CSV"): `t`, the true `names..`, `y1..y<obs_dim>`, then
/// [`estimate_columns`].
pub fn simulate_columns(names: &[String], obs_dim: usize) -> Vec<String> {
    let mut h = vec!["t".to_string()];
    h.extend(names.iter().cloned());
    h.extend((1..=obs_dim).map(|i| format!("y{i}")));
    h.extend(estimate_columns(names));
    h
}

/// Append `row` in the order of [`simulate_columns`] with estimator `j` (state dimension
/// `n`): time, truth, sample, then [`push_estimate`].
pub fn push_simulated(row: &Row<'_>, j: usize, n: usize, out: &mut Vec<f64>) {
    out.push(row.t);
    out.extend_from_slice(row.truth.unwrap_or(&[]));
    out.extend_from_slice(row.y);
    push_estimate(row, j, n, out);
}

/// Append estimator `j`'s values at `row` in the order of [`estimate_columns`] for a state
/// of dimension `n` (NaN once it has failed).
pub fn push_estimate(row: &Row<'_>, j: usize, n: usize, out: &mut Vec<f64>) {
    match row.estimate(j) {
        Some(f) => {
            out.extend_from_slice(f.m());
            out.extend((0..n).map(|i| f.p()[i * n + i]));
            out.push(f.loglik());
        }
        None => out.extend(std::iter::repeat_n(f64::NAN, 2 * n + 1)),
    }
}

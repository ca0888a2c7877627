//! `tdfilter plot`: the paper's figure layout from a CSV that `simulate` wrote.

use crate::args::PlotArgs;
use crate::csv::read_table;
use crate::figure::{MAX_POINTS, PlotData, TAIL, draw};
use crate::output::{Target, check_distinct};
use anyhow::{Result, anyhow, bail};
use tdfilter::run::{TableLayout, Thinning};

/// `tdfilter plot`.
pub fn run(args: &PlotArgs) -> Result<()> {
    let target = Target::plan(Some(&args.output))?;
    check_distinct(&[("run", &args.run)], &[("-o", &target)])?;
    let file = args.run.display();
    // The layout `simulate` wrote, read back by the library (its truth, m_ and var_
    // columns); only those columns are read (a diagnostics column may hold NaN, a text
    // column anything).
    let mut read = None;
    let table = read_table(&args.run, |header| match TableLayout::from_header(header) {
        Ok(r) => {
            // what the figure draws: t, the truth, m_ and var_ (a missing one is an error
            // below, naming it)
            let layout = &r.layout;
            let drawn = std::iter::once(0)
                .chain(layout.truth().unwrap_or(0..0))
                .chain(layout.means())
                .chain(layout.variances());
            let all = layout.header();
            let wanted = drawn.map(|i| all[i].clone()).collect();
            read = Some(Ok(r.layout));
            wanted
        }
        Err(e) => {
            read = Some(Err(e));
            Vec::new()
        }
    })?;
    let layout = match read {
        Some(Ok(layout)) => layout,
        Some(Err(e)) => bail!("{file}: {e}"),
        None => bail!("{file}: no header"),
    };
    let Some(truth) = layout.truth() else {
        bail!("{file}: no truth columns: expected the CSV written by `tdfilter simulate`");
    };
    if table.rows.is_empty() {
        bail!("{file}: no rows to plot (only a header)");
    }
    let header = layout.header();
    let col = |i: usize| {
        table
            .column(&header[i])
            .ok_or_else(|| anyhow!("{file}: missing column `{}`", header[i]))
    };
    let t_col = col(0)?;
    let z_cols = truth.map(col).collect::<Result<Vec<_>>>()?;
    let m_cols = layout.means().map(col).collect::<Result<Vec<_>>>()?;
    let v_cols = layout.variances().map(col).collect::<Result<Vec<_>>>()?;
    let (names, n) = (layout.names().to_vec(), layout.states());
    let pick = |row: &Vec<f64>, cols: &[usize]| cols.iter().map(|&c| row[c]).collect::<Vec<f64>>();
    let mut data = PlotData {
        names,
        n,
        ..Default::default()
    };
    let end = table.rows.last().map_or(0.0, |r| r[t_col]);
    let thinning = Thinning::new(table.rows.len().saturating_sub(1), MAX_POINTS)
        .with_tail(end - TAIL - 1e-12 * end.abs().max(1.0));
    for (k, row) in table.rows.iter().enumerate() {
        let t = row[t_col];
        if thinning.keep(k, t) {
            data.t.push(t);
            data.z.push(pick(row, &z_cols));
            data.m.push(pick(row, &m_cols));
            data.var.push(pick(row, &v_cols));
        }
    }
    draw(&data, &target)
}

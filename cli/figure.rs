//! The figures of the command-line tool, via plotters: the paper's layout (Figs. 1 and 2)
//! for `simulate --plot` and `plot`, the delay profile of `fit --plot`, the curves of
//! `compare --plot`.
//!
//! Panels, top to bottom: the estimation error `x_i - m_i` of every state (with the
//! filter's own ±2σ), then for every parameter its estimate with ±2σ against the true
//! value on the whole horizon, and the estimate on the last 0.01 time units.

use crate::output::{Output, Target};
use anyhow::{Context, Result, anyhow, bail};
use plotters::prelude::*;
use tdfilter::io::scenario::RunConfig;
use tdfilter::run::{Row, Sink, Thinning, Tracks};

/// The series' labels of a chart, in the one style every figure uses, at `position`.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
}

/// The length of the paper's zoomed-in last panel.
pub const TAIL: f64 = 0.01;
/// Points kept per whole-horizon panel (rows are decimated beyond this).
pub const MAX_POINTS: usize = 2000;

/// What a figure shows: sampled rows of `t`, truth `z`, estimate `m` and variance diagonal.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Names of the components of `z`.
    pub names: Vec<String>,
    /// Number of states `n` (the rest are parameters).
    pub n: usize,
    /// Times.
    pub t: Vec<f64>,
    /// True `z` per time.
    pub z: Vec<Vec<f64>>,
    /// Estimate per time.
    pub m: Vec<Vec<f64>>,
    /// Variance diagonal per time.
    pub var: Vec<Vec<f64>>,
}

/// Collects a decimated copy of a run while it streams (all rows of the last 0.01): the
/// library's [`Tracks`] of the run's first estimator, as the figure's data.
pub struct Collector {
    tracks: Tracks,
    names: Vec<String>,
    n: usize,
}

impl Collector {
    /// For a run of `steps` steps on `run`'s grid.
    pub fn new(names: Vec<String>, n: usize, run: &RunConfig, steps: usize) -> Self {
        let end = run.t0 + steps as f64 * run.dt;
        let thinning = Thinning::new(steps, MAX_POINTS).with_tail(end - TAIL - run.dt);
        Self {
            tracks: Tracks::new(1, names.len(), thinning),
            names,
            n,
        }
    }

    /// Offer a row.
    pub fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
        self.tracks.row(row)
    }

    /// The data.
    pub fn finish(self) -> PlotData {
        let dim = self.names.len().max(1);
        let rows = |flat: &[f64]| flat.chunks(dim).map(<[f64]>::to_vec).collect();
        let track = self.tracks.tracks.first();
        PlotData {
            z: rows(&self.tracks.z),
            m: track.map_or_else(Vec::new, |t| rows(&t.m)),
            var: track.map_or_else(Vec::new, |t| rows(&t.var)),
            t: self.tracks.t,
            names: self.names,
            n: self.n,
        }
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

const BAND: RGBColor = RGBColor(120, 160, 230);
const ESTIMATE: RGBColor = RGBColor(20, 70, 170);
const TRUTH: RGBColor = RGBColor(200, 40, 40);

struct Panel<'a> {
    title: String,
    y_label: String,
    t: Vec<f64>,
    line: Vec<f64>,
    line_label: &'a str,
    band: Option<Vec<f64>>,
    truth: Option<Vec<f64>>,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the figure: {e:?}");
    let (t0, t1) = (
        p.t.first().copied().unwrap_or(0.0),
        p.t.last().copied().unwrap_or(1.0),
    );
    let mut all: Vec<f64> = p.line.clone();
    if let Some(b) = &p.band {
        all.extend(p.line.iter().zip(b).flat_map(|(v, s)| [v - s, v + s]));
    }
    if let Some(tr) = &p.truth {
        all.extend(tr.iter().copied());
    }
    let (y0, y1) = range(all.into_iter());
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(72)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-12), y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t")
        .y_desc(p.y_label.as_str())
        .x_labels(8)
        .y_labels(6)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    if let Some(b) = &p.band {
        let upper =
            p.t.iter()
                .zip(p.line.iter().zip(b))
                .map(|(&t, (v, s))| (t, v + s));
        let lower =
            p.t.iter()
                .zip(p.line.iter().zip(b))
                .rev()
                .map(|(&t, (v, s))| (t, v - s));
        let poly: Vec<(f64, f64)> = upper.chain(lower).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(poly, BAND.mix(0.35).filled())))
            .map_err(err)?
            .label("±2σ (filter's P)")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], BAND.mix(0.35).filled())
            });
    }
    if let Some(tr) = &p.truth {
        chart
            .draw_series(LineSeries::new(
                p.t.iter().copied().zip(tr.iter().copied()),
                TRUTH.stroke_width(2),
            ))
            .map_err(err)?
            .label("true value")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], TRUTH.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            p.t.iter().copied().zip(p.line.iter().copied()),
            ESTIMATE.stroke_width(2),
        ))
        .map_err(err)?
        .label(p.line_label)
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], ESTIMATE.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(err)?;
    Ok(())
}

/// Draw `data` to `path` (written atomically).
pub fn draw(data: &PlotData, target: &Target) -> Result<()> {
    let n = data.n;
    let params = data.names.len() - n;
    let mut panels = Vec::new();
    let two_sd = |i: usize, rows: &[Vec<f64>]| {
        rows.iter()
            .map(|v| 2.0 * v[i].max(0.0).sqrt())
            .collect::<Vec<f64>>()
    };
    for i in 0..n {
        let name = &data.names[i];
        panels.push(Panel {
            title: format!("estimation error {name} - m_{name}"),
            y_label: format!("{name} - m_{name}"),
            t: data.t.clone(),
            line: data
                .z
                .iter()
                .zip(&data.m)
                .map(|(z, m)| z[i] - m[i])
                .collect(),
            line_label: "error",
            band: Some(two_sd(i, &data.var)),
            truth: None,
        });
    }
    let end = data.t.last().copied().unwrap_or(0.0);
    for j in 0..params {
        let i = n + j;
        let name = &data.names[i];
        let est: Vec<f64> = data.m.iter().map(|m| m[i]).collect();
        let tru: Vec<f64> = data.z.iter().map(|z| z[i]).collect();
        panels.push(Panel {
            title: format!("estimate m_{name} of {name}"),
            y_label: format!("m_{name}"),
            t: data.t.clone(),
            line: est.clone(),
            line_label: "estimate",
            band: Some(two_sd(i, &data.var)),
            truth: Some(tru.clone()),
        });
        let tail: Vec<usize> = (0..data.t.len())
            .filter(|&k| data.t[k] >= end - TAIL - 1e-12)
            .collect();
        panels.push(Panel {
            title: format!("estimate m_{name} on [{:.2}, {:.2}]", end - TAIL, end),
            y_label: format!("m_{name}"),
            t: tail.iter().map(|&k| data.t[k]).collect(),
            line: tail.iter().map(|&k| est[k]).collect(),
            line_label: "estimate",
            band: None,
            truth: Some(tail.iter().map(|&k| tru[k]).collect()),
        });
    }
    if panels.is_empty() {
        bail!("nothing to plot");
    }
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (960, 250 * panels.len() as u32)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| anyhow!("drawing the figure: {e:?}"))?;
        let areas = root.split_evenly((panels.len(), 1));
        for (area, panel) in areas.iter().zip(&panels) {
            draw_panel(area, panel)?;
        }
        root.present()
            .map_err(|e| anyhow!("drawing the figure: {e:?}"))?;
    }
    write_svg(&svg, target)
}

/// The delay profile `ℓ(h) − ℓ(ĥ)` with the LR threshold and the interval (for `fit --plot`).
pub fn draw_profile(
    target: &Target,
    title: &str,
    kind: tdfilter::studies::fit::DelayKind,
    delays: &[f64],
    loglik: &[f64],
    d: &tdfilter::studies::fit::DelayEstimate,
) -> Result<()> {
    let (top, estimate, ci) = (d.loglik, d.estimate, d.ci95);
    let threshold = tdfilter::studies::fit::HALF_CHI2_95;
    let err = |e: String| anyhow!("drawing the figure: {e}");
    let rel: Vec<(f64, f64)> = delays
        .iter()
        .zip(loglik)
        .filter(|(_, l)| l.is_finite())
        .map(|(&h, &l)| (h, l - top))
        .collect();
    let (h0, h1) = (
        delays.first().copied().unwrap_or(0.0),
        delays.last().copied().unwrap_or(1.0),
    );
    let lo = rel
        .iter()
        .map(|p| p.1)
        .fold(-3.0 * threshold, f64::min)
        .max(-50.0 * threshold);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(format!("{e:?}")))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(h0..h1.max(h0 + 1e-12), lo..(0.1 * threshold).max(0.1))
            .map_err(|e| err(format!("{e:?}")))?;
        chart
            .configure_mesh()
            .x_desc(kind.noun().trim_start_matches("the "))
            .y_desc("log-likelihood - max")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(format!("{e:?}")))?;
        let (a, b) = (ci.0.unwrap_or(h0), ci.1.unwrap_or(h1));
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, lo), (b, 0.1 * threshold)],
                ESTIMATE.mix(0.12).filled(),
            )))
            .map_err(|e| err(format!("{e:?}")))?
            .label("95 % likelihood-ratio interval")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], ESTIMATE.mix(0.12).filled())
            });
        chart
            .draw_series(LineSeries::new(
                [(h0, -threshold), (h1, -threshold)],
                TRUTH.stroke_width(1),
            ))
            .map_err(|e| err(format!("{e:?}")))?
            .label("threshold -3.84/2")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], TRUTH.stroke_width(1)));
        chart
            .draw_series(LineSeries::new(
                rel.iter().map(|&(h, l)| (h, l.max(lo))),
                ESTIMATE.stroke_width(2),
            ))
            .map_err(|e| err(format!("{e:?}")))?
            .label("profile log-likelihood")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], ESTIMATE.stroke_width(2)));
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(estimate, lo), (estimate, 0.0)],
                BLACK.stroke_width(1),
            )))
            .map_err(|e| err(format!("{e:?}")))?
            .label("estimate")
            .legend(|(x, y)| {
                PathElement::new(vec![(x + 9, y - 6), (x + 9, y + 6)], BLACK.stroke_width(1))
            });
        legend(&mut chart, SeriesLabelPosition::LowerRight).map_err(|e| err(format!("{e:?}")))?;
        root.present().map_err(|e| err(format!("{e:?}")))?;
    }
    write_svg(&svg, target)
}

/// Write a finished figure to its (planned) target.
fn write_svg(svg: &str, target: &Target) -> Result<()> {
    let mut out = Output::open(target)?;
    out.writer()
        .write_all(svg.as_bytes())
        .with_context(|| format!("{}: cannot write", target.name()))?;
    out.finish()
}

/// Curves on one log-scale panel (RMSE(t) of several estimators), written atomically.
pub fn draw_curves(
    target: &Target,
    title: &str,
    y_label: &str,
    t: &[f64],
    curves: &[(String, Vec<f64>)],
) -> Result<()> {
    let palette = [
        ESTIMATE,
        TRUTH,
        RGBColor(30, 140, 60),
        RGBColor(150, 80, 180),
        RGBColor(220, 140, 20),
    ];
    let positive = curves
        .iter()
        .flat_map(|(_, c)| c.iter().copied())
        .filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo / 1.5, hi * 1.5)
    } else {
        (1e-3, 1.0)
    };
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    let err = |e: String| anyhow!("drawing the figure: {e}");
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(format!("{e:?}")))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1.max(t0 + 1e-12), (lo..hi).log_scale())
            .map_err(|e| err(format!("{e:?}")))?;
        chart
            .configure_mesh()
            .x_desc("t")
            .y_desc(y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(format!("{e:?}")))?;
        for (i, (name, c)) in curves.iter().enumerate() {
            let color = palette[i % palette.len()];
            let pts = t
                .iter()
                .copied()
                .zip(c.iter().copied())
                .filter(|(_, v)| v.is_finite() && *v > 0.0);
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| err(format!("{e:?}")))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(|e| err(format!("{e:?}")))?;
        root.present().map_err(|e| err(format!("{e:?}")))?;
    }
    write_svg(&svg, target)
}

/// The record's samples and the forecast of each component past it, the mean with its ±2σ
/// band (`tdfilter forecast --plot`): one panel per component of `y`, the record's last
/// four horizons' worth of samples before the forecast.
pub fn draw_forecast(
    target: &Target,
    title: &str,
    record: &tdfilter::run::Record,
    forecast: &tdfilter::studies::predictive::Forecast,
) -> Result<()> {
    let err = |e: String| anyhow!("drawing the figure: {e}");
    let m = record.obs_dim();
    let grid = record.grid();
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (960, 300 * m as u32 + 40)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(format!("{e:?}")))?;
        let root = root
            .titled(title, ("sans-serif", 17))
            .map_err(|e| err(format!("{e:?}")))?;
        let t_r = grid.time(record.steps());
        let t_end = forecast.rows.last().map_or(t_r, |p| p.t);
        let from = (t_r - 4.0 * (t_end - t_r)).max(grid.t0());
        for (c, area) in root.split_evenly((m, 1)).iter().enumerate() {
            let samples: Vec<(f64, f64)> = record
                .samples()
                .enumerate()
                .filter(|(k, y)| !y[c].is_nan() && grid.time(*k) >= from)
                .map(|(k, y)| (grid.time(k), y[c]))
                .collect();
            let band: Vec<(f64, f64, f64)> = forecast
                .rows
                .iter()
                .map(|p| {
                    let sd = p.var_y[c].max(0.0).sqrt();
                    (p.t, p.mean_y[c] - 2.0 * sd, p.mean_y[c] + 2.0 * sd)
                })
                .collect();
            let (t0, t1) = (grid.t0(), band.last().map_or(grid.t0() + 1.0, |b| b.0));
            let (lo, hi) = range(
                samples
                    .iter()
                    .map(|p| p.1)
                    .chain(band.iter().flat_map(|b| [b.1, b.2])),
            );
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1.max(t0 + 1e-12), lo..hi)
                .map_err(|e| err(format!("{e:?}")))?;
            chart
                .configure_mesh()
                .x_desc("t")
                .y_desc(format!("y{}", c + 1))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| err(format!("{e:?}")))?;
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band.iter()
                        .map(|b| (b.0, b.2))
                        .chain(band.iter().rev().map(|b| (b.0, b.1)))
                        .collect::<Vec<_>>(),
                    ESTIMATE.mix(0.18).filled(),
                )))
                .map_err(|e| err(format!("{e:?}")))?
                .label("forecast ±2σ (a sample's noise included)")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], ESTIMATE.mix(0.18).filled())
                });
            chart
                .draw_series(LineSeries::new(
                    samples.iter().copied(),
                    TRUTH.stroke_width(1),
                ))
                .map_err(|e| err(format!("{e:?}")))?
                .label("record")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], TRUTH.stroke_width(1))
                });
            chart
                .draw_series(LineSeries::new(
                    forecast.rows.iter().map(|p| (p.t, p.mean_y[c])),
                    ESTIMATE.stroke_width(2),
                ))
                .map_err(|e| err(format!("{e:?}")))?
                .label("forecast mean")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], ESTIMATE.stroke_width(2))
                });
            legend(&mut chart, SeriesLabelPosition::UpperLeft)
                .map_err(|e| err(format!("{e:?}")))?;
        }
        root.present().map_err(|e| err(format!("{e:?}")))?;
    }
    write_svg(&svg, target)
}

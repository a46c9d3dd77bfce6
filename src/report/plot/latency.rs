//! The latency picture: each histogram of one or more JSON reports as a percentile plot in the
//! HdrHistogram convention, latency against percentile on a `1/(1-p)` log axis (ticks 90%, 99%,
//! 99.9%, ...), one panel per histogram, the reports overlaid and named by file stem.

use super::style::{self, anchored, bold, text, INK, MUTED, TICK};
use super::{DrawResult, Picture, PlotError};
use crate::latency::{HistogramReport, QuantileValue};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::path::Path;

/// The histograms of one JSON report, in the report's order.
#[derive(Clone, Debug, PartialEq)]
pub struct LatencyReport {
    /// The legend label (the file stem).
    pub label: String,
    /// `(name, histogram)`, e.g. `("solve_ns", ..)`.
    pub histograms: Vec<(String, HistogramReport)>,
}

const EXPECTED: &str = "expected a controller report with `histograms: {solve_ns: {count, p50, p90, p99, p999, max, distribution: [[quantile, ns], ...]}, ...}` or a plan report with a top-level `solve_ns: {count, p50, ...}`";

impl LatencyReport {
    /// Parses report JSON: the `histograms` object of a controller report, or else every
    /// top-level `*_ns` summary (as in a plan report). `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &str, label: &str) -> Result<LatencyReport, PlotError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| PlotError::Input(format!("{origin}: not valid JSON ({e}); {EXPECTED}")))?;
        let object = value.as_object().ok_or_else(|| {
            PlotError::Input(format!("{origin}: the JSON is not an object; {EXPECTED}"))
        })?;
        let mut histograms = Vec::new();
        if let Some(h) = object.get("histograms") {
            let map = h.as_object().ok_or_else(|| {
                PlotError::Input(format!(
                    "{origin}: `histograms` is not an object; {EXPECTED}"
                ))
            })?;
            for (name, v) in map {
                let report: HistogramReport = serde_json::from_value(v.clone()).map_err(|e| {
                    PlotError::Input(format!("{origin}: histograms.{name}: {e}; {EXPECTED}"))
                })?;
                check_distribution(&report.distribution).map_err(|m| {
                    PlotError::Input(format!("{origin}: histograms.{name}.distribution: {m}"))
                })?;
                histograms.push((name.clone(), report));
            }
        } else {
            for (name, v) in object {
                if !name.ends_with("_ns") || !v.is_object() {
                    continue;
                }
                if let Ok(report) = serde_json::from_value::<HistogramReport>(v.clone()) {
                    histograms.push((name.clone(), report));
                }
            }
        }
        if histograms.is_empty() {
            return Err(PlotError::Input(format!(
                "{origin}: no latency histograms found; {EXPECTED}"
            )));
        }
        histograms.sort_by_key(|(name, _)| order(name));
        Ok(LatencyReport {
            label: label.to_string(),
            histograms,
        })
    }

    /// Reads a report file; the label is the file stem.
    pub fn read(path: &Path) -> Result<LatencyReport, PlotError> {
        let origin = path.display().to_string();
        let text = if crate::report::mcap::is_mcap(path) {
            // A recording's report: the one written at its end (`/deburr/report`).
            let recording = crate::report::mcap::read_recording(path)
                .map_err(|e| PlotError::Input(e.to_string()))?;
            let report = recording.report.ok_or_else(|| {
                PlotError::Input(format!(
                    "{origin}: the recording has no report (the run did not reach its end)"
                ))
            })?;
            report.to_string()
        } else {
            std::fs::read_to_string(path)
                .map_err(|e| PlotError::Input(format!("{origin}: cannot read the report: {e}")))?
        };
        let label = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| origin.clone());
        LatencyReport::from_json(&text, &origin, &label)
    }
}

fn check_distribution(d: &[QuantileValue]) -> Result<(), String> {
    let mut last = 0.0f64;
    for (i, &(q, _)) in d.iter().enumerate() {
        if !(0.0..=1.0).contains(&q) || q < last {
            return Err(format!(
                "point {i} has quantile {q}; quantiles must rise within 0..=1"
            ));
        }
        last = q;
    }
    Ok(())
}

/// Panel order: the controller's three histograms first, then the rest by name.
fn order(name: &str) -> (usize, String) {
    let rank = ["solve_ns", "tick_lateness_ns", "age_ns"]
        .iter()
        .position(|n| *n == name)
        .unwrap_or(3);
    (rank, name.to_string())
}

/// What a histogram measures, for the panel caption.
fn describe(name: &str) -> String {
    match name {
        "solve_ns" => "reach solve time".into(),
        "tick_lateness_ns" => "tick lateness".into(),
        "age_ns" => "setpoint age".into(),
        other => other.trim_end_matches("_ns").replace('_', " "),
    }
}

/// Percentile plots of several reports.
pub struct LatencyPlot {
    /// The reports, overlaid in every panel.
    pub reports: Vec<LatencyReport>,
    /// The histograms to plot, one panel each (empty: every histogram any report has).
    pub only: Vec<String>,
    /// Latency on a log axis instead of a linear one.
    pub log_y: bool,
}

/// x of a quantile on the `log10(1/(1-q))` axis; q = 1 sits at the data's resolution.
fn x_of(q: f64, count: u64) -> f64 {
    let top = (count.max(10) as f64).log10();
    if q >= 1.0 {
        top
    } else {
        (-(1.0 - q).log10()).min(top)
    }
}

/// The points to draw for a histogram: its distribution, or its summary when it has none.
fn points(h: &HistogramReport) -> (Vec<QuantileValue>, bool) {
    if !h.distribution.is_empty() {
        return (h.distribution.clone(), true);
    }
    let s = &h.summary;
    (
        vec![
            (0.5, s.p50),
            (0.9, s.p90),
            (0.99, s.p99),
            (0.999, s.p999),
            (1.0, s.max),
        ],
        false,
    )
}

/// A percentile tick label: x = 1 is 90%, 2 is 99%, 3 is 99.9%.
fn percentile_label(x: f64) -> String {
    let k = x.round();
    if (x - k).abs() > 1e-6 || k < 0.0 {
        return String::new();
    }
    if k == 0.0 {
        return "0%".into();
    }
    let digits = (k as usize).saturating_sub(2);
    format!("{:.digits$}%", 100.0 * (1.0 - 10f64.powf(-k)))
}

impl LatencyPlot {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 800);

    /// The histogram names to draw, in panel order.
    pub fn panels(&self) -> Result<Vec<String>, PlotError> {
        let mut names: Vec<String> = Vec::new();
        for r in &self.reports {
            for (n, _) in &r.histograms {
                if !names.contains(n) {
                    names.push(n.clone());
                }
            }
        }
        names.sort_by_key(|n| order(n));
        if self.only.is_empty() {
            return Ok(names);
        }
        for o in &self.only {
            if !names.contains(o) {
                return Err(PlotError::Input(format!(
                    "no report has a histogram `{o}`; they have: {}",
                    names.join(", ")
                )));
            }
        }
        Ok(self.only.clone())
    }
}

impl Picture for LatencyPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let names = self.panels()?;
        let (header, body) = root.split_vertically(104);
        let labels: Vec<&str> = self.reports.iter().map(|r| r.label.as_str()).collect();
        header.draw(&Text::new(
            format!("Latency percentiles: {}", labels.join(" vs ")),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        for (i, line) in [
            "HdrHistogram convention: the latency that the given share of the samples stays at or below; x axis 1/(1-p) on a log scale",
            "solve: reach time of each setpoint; lateness: tick wake-up minus its deadline; age: consumed minus published; dots: reports with only p50, p90, p99, p99.9, max",
        ]
        .into_iter()
        .enumerate()
        {
            header.draw(&Text::new(line, (20, 50 + 24 * i as i32), text(17, &MUTED)))?;
        }
        let cols = names.len().clamp(1, 3);
        let grid = names.len().div_ceil(cols);
        let panels = body.split_evenly((grid, cols));
        for (name, panel) in names.iter().zip(&panels) {
            self.draw_panel(panel, name)?;
        }
        Ok(())
    }
}

impl LatencyPlot {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        name: &str,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let series: Vec<(usize, &LatencyReport, &HistogramReport)> = self
            .reports
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                r.histograms
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, h)| (i, r, h))
            })
            .filter(|(_, _, h)| h.summary.count > 0)
            .collect();
        let max_count = series.iter().map(|s| s.2.summary.count).max().unwrap_or(10);
        let max_ns = series
            .iter()
            .flat_map(|s| points(s.2).0.into_iter().map(|p| p.1))
            .max()
            .unwrap_or(1)
            .max(1) as f64;
        let min_ns = series
            .iter()
            .flat_map(|s| points(s.2).0.into_iter().map(|p| p.1))
            .min()
            .unwrap_or(1)
            .max(1) as f64;
        let (div, unit) = style::duration_unit(max_ns);
        let x_top = x_of(1.0, max_count).ceil().max(3.0);
        let area = area.margin(4, 10, 10, 14);
        let caption = format!("{} ({})", describe(name), name);
        let mut builder = ChartBuilder::on(&area);
        builder
            .caption(caption, bold(style::CAPTION, &INK))
            .margin_right(14)
            .x_label_area_size(60)
            .y_label_area_size(84);
        let tick = |x: &f64| percentile_label(*x);
        let value = |v: &f64| style::number(*v);
        let x_desc = "percentile (log 1/(1-p))";
        let y_desc = format!("latency ({unit}{})", if self.log_y { ", log" } else { "" });
        if self.log_y {
            let (a, b) = style::decades(min_ns / div, max_ns * 1.2 / div);
            let mut chart = builder.build_cartesian_2d(0f64..x_top, (a..b).log_scale())?;
            chart
                .configure_mesh()
                .x_labels(x_top as usize + 1)
                .x_label_formatter(&tick)
                .y_label_formatter(&|v| style::power_of_ten(*v))
                .x_desc(x_desc)
                .y_desc(y_desc)
                .light_line_style(WHITE)
                .bold_line_style(RGBColor(230, 230, 230))
                .axis_desc_style(text(style::LABEL, &INK))
                .label_style(text(TICK, &INK))
                .draw()?;
            draw_series(&mut chart, &series, div, unit)?;
            legend(&mut chart)?;
        } else {
            let mut chart = builder.build_cartesian_2d(0f64..x_top, 0f64..max_ns * 1.22 / div)?;
            chart
                .configure_mesh()
                .x_labels(x_top as usize + 1)
                .x_label_formatter(&tick)
                .y_label_formatter(&value)
                .x_desc(x_desc)
                .y_desc(y_desc)
                .light_line_style(WHITE)
                .bold_line_style(RGBColor(230, 230, 230))
                .axis_desc_style(text(style::LABEL, &INK))
                .label_style(text(TICK, &INK))
                .draw()?;
            draw_series(&mut chart, &series, div, unit)?;
            legend(&mut chart)?;
        }
        if series.is_empty() {
            area.draw(&Text::new(
                "no samples",
                (
                    area.dim_in_pixel().0 as i32 / 2,
                    area.dim_in_pixel().1 as i32 / 2,
                ),
                anchored(text(style::LABEL, &MUTED), HPos::Center, VPos::Center),
            ))?;
        }
        Ok(())
    }
}

type Chart<'a, DB, Y> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>;

fn draw_series<DB: DrawingBackend, Y: Ranged<ValueType = f64>>(
    chart: &mut Chart<'_, DB, Y>,
    series: &[(usize, &LatencyReport, &HistogramReport)],
    div: f64,
    unit: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for &(i, report, h) in series {
        let colour = style::series(i);
        let (pts, full) = points(h);
        let count = h.summary.count;
        let xy: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(q, v)| (x_of(q, count), v as f64 / div))
            .collect();
        let s = &h.summary;
        let label = format!(
            "{}: p50 {}, p99 {}, max {} {unit}",
            report.label,
            style::number(s.p50 as f64 / div),
            style::number(s.p99 as f64 / div),
            style::number(s.max as f64 / div),
        );
        chart
            .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(3)))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
            });
        if !full {
            chart.draw_series(xy.iter().map(|&p| Circle::new(p, 5, colour.filled())))?;
        }
    }
    Ok(())
}

fn legend<'a, DB: DrawingBackend + 'a, Y: Ranged<ValueType = f64>>(
    chart: &mut Chart<'a, DB, Y>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .margin(8)
        .legend_area_size(30)
        .label_font(text(TICK, &INK))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(200, 200, 200))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_ticks_follow_the_hdr_convention() {
        assert_eq!(percentile_label(0.0), "0%");
        assert_eq!(percentile_label(1.0), "90%");
        assert_eq!(percentile_label(2.0), "99%");
        assert_eq!(percentile_label(3.0), "99.9%");
        assert_eq!(percentile_label(5.0), "99.999%");
        assert_eq!(percentile_label(2.5), "");
        assert!((x_of(0.999, 1_000_000) - 3.0).abs() < 1e-9);
        assert_eq!(x_of(1.0, 1000), 3.0);
    }
}

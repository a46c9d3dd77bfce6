//! The feed picture of a run's recording: against the commanded motion's clock, the feed the
//! operator aimed at and the time scale the motion ran at (both in % of the plan's speed), the
//! braking reserve in setpoints, and each tick's lateness.

use super::style::{self, bold, text, INK, MUTED, TICK};
use super::{DrawResult, Picture};
use crate::report::mcap::TickSample;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A run's feed, time scale, reserve and tick lateness, tick by tick.
pub struct RunFeedPlot<'a> {
    /// The ticks, in order.
    pub ticks: &'a [TickSample],
    /// The picture title (typically the file name).
    pub title: String,
}

const Y_LABELS: u32 = 96;
const RIGHT: u32 = 24;
const LEFT: u32 = 12;

/// One panel's series: points and colour, with its legend.
type Series = (Vec<(f64, f64)>, RGBColor, String);

impl RunFeedPlot<'_> {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 1100);

    fn panel<DB: DrawingBackend>(
        area: &DrawingArea<DB, Shift>,
        y_desc: &str,
        series: &[Series],
        end: f64,
        last: bool,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let hi = series
            .iter()
            .flat_map(|s| s.0.iter().map(|p| p.1))
            .fold(0.0f64, f64::max);
        let (y0, y1) = style::padded(0.0, hi.max(1e-9), 0.06);
        let mut chart = ChartBuilder::on(area)
            .margin_left(LEFT)
            .margin_right(RIGHT)
            .margin_top(12)
            .y_label_area_size(Y_LABELS)
            .x_label_area_size(if last { 58 } else { 8 })
            .build_cartesian_2d(0f64..end, y0.min(0.0)..y1)?;
        let no_label = |_: &f64| String::new();
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(WHITE)
            .bold_line_style(RGBColor(232, 232, 232))
            .y_desc(y_desc)
            .axis_desc_style(text(style::LABEL, &INK))
            .label_style(text(TICK, &INK))
            .x_labels(17);
        if last {
            mesh.x_desc("motion time (s)");
        } else {
            mesh.x_label_formatter(&no_label);
        }
        mesh.draw()?;
        for (points, colour, legend) in series {
            let colour = *colour;
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(2),
                ))?
                .label(legend.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 24, y)], colour.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(MUTED)
            .label_font(text(TICK, &INK))
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
        Ok(())
    }
}

impl Picture for RunFeedPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let t = self.ticks;
        let end = t.last().map_or(1.0, |s| s.time_s).max(1e-3);
        let lowest_feed = t.iter().map(|s| s.feed_percent).min().unwrap_or(0);
        let late = t.iter().map(|s| s.lateness_ns).max().unwrap_or(0);
        let (header, body) = root.split_vertically(78);
        header.draw(&Text::new(
            format!("Feed, time scale and reserve: {}", self.title),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        header.draw(&Text::new(
            format!(
                "{} ticks over {:.1} s of motion; feed aimed at down to {lowest_feed} %; tick lateness at most {:.3} ms",
                t.len(),
                end,
                late as f64 / 1e6
            ),
            (20, 50),
            text(17, &MUTED),
        ))?;
        let (_, height) = body.dim_in_pixel();
        let third = height.saturating_sub(50) / 3;
        let (top, rest) = body.split_vertically(third);
        let (middle, bottom) = rest.split_vertically(third);
        let feed: Vec<(f64, f64)> = t
            .iter()
            .map(|s| (s.time_s, s.feed_percent as f64))
            .collect();
        let scale: Vec<(f64, f64)> = t
            .iter()
            .filter_map(|s| Some((s.time_s, s.scale? * 100.0)))
            .collect();
        Self::panel(
            &top,
            "% of the plan's speed",
            &[
                (feed, style::series(0), "feed aimed at".into()),
                (scale, style::series(1), "time scale".into()),
            ],
            end,
            false,
        )?;
        let reserve: Vec<(f64, f64)> = t
            .iter()
            .filter_map(|s| Some((s.time_s, s.reserve_setpoints?)))
            .collect();
        Self::panel(
            &middle,
            "reserve (setpoints)",
            &[(reserve, style::series(2), "braking reserve".into())],
            end,
            false,
        )?;
        let lateness: Vec<(f64, f64)> = t
            .iter()
            .map(|s| (s.time_s, s.lateness_ns as f64 / 1e6))
            .collect();
        Self::panel(
            &bottom,
            "tick lateness (ms)",
            &[(lateness, style::series(3), "tick lateness".into())],
            end,
            true,
        )
    }
}

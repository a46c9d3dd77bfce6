//! The feed picture: the tool point's speed over each step against time, by forward kinematics
//! of the rows, with the commanded feed of the feed-timed layout and each stretch below it
//! shaded (the ramps from and to rest at the corners lightly, the slow-downs inside an edge
//! strongly, labelled with the joint and the limit that bound them).

use super::joints::{draw_marks, draw_ribbon};
use super::style::{self, anchored, bold, text, FORBIDDEN, INK, MUTED, TICK};
use super::{DrawResult, Picture};
use crate::job::{feed_report, tool_speeds, BlockPath, FeedReport};
use crate::kinematics::RobotModel;
use crate::trj::Trajectory;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The tool speed of a trajectory against its feed-timed layout.
pub struct FeedPlot<'a> {
    /// The robot the rows are for.
    pub model: &'a RobotModel,
    /// The trajectory.
    pub trajectory: &'a Trajectory,
    /// The feed-timed layout the rows follow.
    pub layout: BlockPath,
    /// The picture title (typically the file name).
    pub title: String,
}

const Y_LABELS: u32 = 96;
const RIGHT: u32 = 24;
const LEFT: u32 = 12;
/// The shade of the ramps at the corners.
const RAMP: RGBColor = RGBColor(255, 196, 120);

impl FeedPlot<'_> {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 900);

    /// The feed report of the rows against the layout (`None`: the layout is not feed-timed).
    pub fn report(&self) -> Option<FeedReport> {
        feed_report(
            self.model,
            &self.trajectory.rows,
            self.trajectory.dt,
            &self.layout,
        )
    }
}

impl Picture for FeedPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let Some(report) = self.report() else {
            return Err("the layout is not feed-timed: pass the plan's --feed-mm-s".into());
        };
        let rows = self.trajectory.rows.len();
        let dt = self.trajectory.dt;
        let end = (rows.max(2) - 1) as f64 * dt;
        let speeds: Vec<f64> = tool_speeds(self.model, &self.trajectory.rows, dt)
            .iter()
            .map(|v| v * 1000.0)
            .collect();
        let feed = report.commanded_mm_s;
        let top = speeds.iter().copied().fold(feed, f64::max) * 1.15;
        let slowed = report
            .stretches
            .iter()
            .filter(|s| !s.kind.starts_with("ramp"))
            .count();

        let (header, body) = root.split_vertically(78);
        header.draw(&Text::new(
            format!("Tool speed: {}", self.title),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        header.draw(&Text::new(
            format!(
                "by FK of the rows, each step ({rows} rows of {} ms); commanded {feed:.1} mm/s (dashed), within 1 % over {:.1} % of each edge or more; shaded: below it (light: ramps at corners; red: {slowed} bound by a limit)",
                dt * 1000.0,
                report.min_within_share * 100.0
            ),
            (20, 50),
            text(17, &MUTED),
        ))?;
        let (ribbon, panel) = body.split_vertically(56);
        draw_ribbon(
            &ribbon,
            &self.layout,
            rows,
            dt,
            end,
            (LEFT + Y_LABELS, RIGHT),
        )?;
        let mut chart = ChartBuilder::on(&panel)
            .margin_left(LEFT)
            .margin_right(RIGHT)
            .margin_bottom(8)
            .y_label_area_size(Y_LABELS)
            .x_label_area_size(58)
            .build_cartesian_2d(0f64..end, 0f64..top)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .disable_x_mesh()
            .bold_line_style(RGBColor(232, 232, 232))
            .y_desc("tool speed (mm/s)")
            .x_desc("time (s)")
            .axis_desc_style(text(style::LABEL, &INK))
            .label_style(text(TICK, &INK))
            .x_labels(17)
            .draw()?;
        for s in &report.stretches {
            let (a, b) = (s.first_row as f64 * dt, s.last_row as f64 * dt);
            let ramp = s.kind.starts_with("ramp");
            let shade = if ramp {
                RAMP.mix(0.35)
            } else {
                FORBIDDEN.mix(0.18)
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, 0.0), (b, top)],
                shade.filled(),
            )))?;
            if !ramp && s.turn == 0 {
                chart.draw_series(std::iter::once(Text::new(
                    format!(
                        "{} {:.1} mm/s: J{} {}",
                        if s.kind == "whole edge" {
                            "at most"
                        } else {
                            "down to"
                        },
                        if s.kind == "whole edge" {
                            s.highest_mm_s
                        } else {
                            s.lowest_mm_s
                        },
                        s.joint + 1,
                        s.limit
                    ),
                    ((a + b) / 2.0, top * 0.97),
                    anchored(bold(TICK, &FORBIDDEN), HPos::Center, VPos::Top),
                )))?;
            }
        }
        draw_marks(&mut chart, &self.layout, rows, dt, 0.0, top)?;
        chart.draw_series(DashedLineSeries::new(
            [(0.0, feed), (end, feed)],
            14,
            7,
            INK.stroke_width(2),
        ))?;
        chart.draw_series(LineSeries::new(
            speeds
                .iter()
                .enumerate()
                .map(|(k, &v)| ((k as f64 + 0.5) * dt, v)),
            style::series(0).stroke_width(2),
        ))?;
        Ok(())
    }
}

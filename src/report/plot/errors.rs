//! The path-error picture: for every row, the tool's position and orientation error by forward
//! kinematics against the row's target on the path, on log axes, with the tolerance lines and the
//! zone beyond them shaded.

use super::joints::{draw_marks, draw_ribbon};
use super::style::{self, anchored, bold, text, FORBIDDEN, INK, MUTED, TICK};
use super::{DrawResult, Picture};
use crate::job::check::{PathCheck, PoseError};
use crate::trj::Trajectory;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The errors of a trajectory against the path it follows.
pub struct ErrorsPlot<'a> {
    /// The trajectory; row i is compared with the layout's row i.
    pub trajectory: &'a Trajectory,
    /// The check of the rows: the path they follow, the task mode the errors are measured in,
    /// the tolerance lines.
    pub check: PathCheck<'a>,
    /// The picture title (typically the file name).
    pub title: String,
}

const Y_LABELS: u32 = 96;
const RIGHT: u32 = 24;
const LEFT: u32 = 12;

/// One error series: the values per row, the tolerance, the names.
struct Series<'s> {
    values: &'s [f64],
    tolerance: f64,
    what: &'s str,
    unit: &'s str,
    colour: RGBColor,
}

impl ErrorsPlot<'_> {
    /// Position (m) and orientation (rad) error of every row against its target.
    pub fn errors(&self) -> (Vec<f64>, Vec<f64>) {
        self.check
            .errors(&self.trajectory.rows)
            .map(|e| (e.position_m, e.orientation_rad))
            .unzip()
    }
}

impl Picture for ErrorsPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = self.trajectory.rows.len();
        let dt = self.trajectory.dt;
        let end = (rows.max(2) - 1) as f64 * dt;
        let (position, orientation) = self.errors();
        let tolerances = self.check.tolerances();
        let layout = self.check.layout();
        let beyond = position
            .iter()
            .zip(&orientation)
            .filter(|&(&position_m, &orientation_rad)| {
                !tolerances.admit(&PoseError {
                    position_m,
                    orientation_rad,
                })
            })
            .count();

        let (header, body) = root.split_vertically(78);
        header.draw(&Text::new(
            format!("Path errors: {}", self.title),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        header.draw(&Text::new(
            format!(
                "tool pose by forward kinematics of each row against the row's target on the path ({} rows, turns of {}, {} task): {} rows beyond tolerance; solid lines: turn starts, dashed: corners",
                rows,
                layout.turn_rows_words(),
                self.check.task(),
                beyond
            ),
            (20, 50),
            text(17, &MUTED),
        ))?;
        let (ribbon, panels) = body.split_vertically(56);
        draw_ribbon(&ribbon, layout, rows, dt, end, (LEFT + Y_LABELS, RIGHT))?;
        let (_, height) = panels.dim_in_pixel();
        let (top, bottom) = panels.split_vertically((height.saturating_sub(52)) / 2);
        self.draw_panel(
            &top,
            &Series {
                values: &position,
                tolerance: tolerances.position_m,
                what: "position error",
                unit: "m",
                colour: style::series(0),
            },
            false,
            end,
        )?;
        self.draw_panel(
            &bottom,
            &Series {
                values: &orientation,
                tolerance: tolerances.orientation_rad,
                what: "orientation error",
                unit: "rad",
                colour: style::series(3),
            },
            true,
            end,
        )
    }
}

impl ErrorsPlot<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        s: &Series<'_>,
        last: bool,
        end: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let dt = self.trajectory.dt;
        let rows = s.values.len();
        let (mut worst, mut worst_row, mut sum, mut min_pos) =
            (0.0f64, 0usize, 0.0f64, f64::INFINITY);
        for (i, &v) in s.values.iter().enumerate() {
            sum += v;
            if v > worst {
                worst = v;
                worst_row = i;
            }
            if v > 0.0 {
                min_pos = min_pos.min(v);
            }
        }
        let mean = if rows > 0 { sum / rows as f64 } else { 0.0 };
        let floor_hint = if min_pos.is_finite() {
            min_pos
        } else {
            s.tolerance * 1e-3
        };
        let (y0, y1) = style::decades(
            (floor_hint / 3.0).min(s.tolerance / 10.0),
            (worst * 1.5).max(s.tolerance * 3.0),
        );
        let (caption, area) = area.split_vertically(34);
        caption.draw(&Text::new(
            format!(
                "{}: max {} {} at row {}, mean {} {}; tolerance {} {} (red dashed line, shaded beyond)",
                s.what,
                style::number(worst),
                s.unit,
                worst_row,
                style::number(mean),
                s.unit,
                style::number(s.tolerance),
                s.unit
            ),
            ((LEFT + Y_LABELS) as i32, 8),
            bold(style::LABEL, &INK),
        ))?;
        let mut chart = ChartBuilder::on(&area)
            .margin_left(LEFT)
            .margin_right(RIGHT)
            .y_label_area_size(Y_LABELS)
            .x_label_area_size(if last { 58 } else { 8 })
            .build_cartesian_2d(0f64..end, (y0 * 0.98..y1 * 1.02).log_scale())?;
        let no_label = |_: &f64| String::new();
        let tick = |v: &f64| style::power_of_ten(*v);
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(WHITE)
            .disable_x_mesh()
            .bold_line_style(RGBColor(232, 232, 232))
            .y_label_formatter(&tick)
            .y_desc(format!("{} ({}, log)", s.what, s.unit))
            .axis_desc_style(text(style::LABEL, &INK))
            .label_style(text(TICK, &INK))
            .x_labels(17);
        if last {
            mesh.x_desc("time (s)");
        } else {
            mesh.x_label_formatter(&no_label);
        }
        mesh.draw()?;

        // Beyond tolerance.
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.0, s.tolerance), (end, y1)],
            FORBIDDEN.mix(0.10).filled(),
        )))?;
        draw_marks(&mut chart, self.check.layout(), rows, dt, y0, y1)?;
        chart.draw_series(LineSeries::new(
            s.values
                .iter()
                .enumerate()
                .map(|(i, &v)| (i as f64 * dt, v.max(y0))),
            s.colour.stroke_width(2),
        ))?;
        chart.draw_series(DashedLineSeries::new(
            [(0.0, s.tolerance), (end, s.tolerance)],
            14,
            7,
            FORBIDDEN.stroke_width(3),
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("tolerance {} {}", style::number(s.tolerance), s.unit),
            (end, s.tolerance),
            anchored(bold(TICK, &FORBIDDEN), HPos::Right, VPos::Bottom),
        )))?;
        Ok(())
    }
}

impl ErrorsPlot<'_> {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 1000);
}

//! The joint-angle picture (the write-up's figures 2 and 3): one strip per joint, angle in degrees
//! against time, turns and corners marked, and beside each strip a gauge of the joint's whole
//! range with the forbidden zones beyond its limits shaded and the range the job uses. With
//! `derivatives`, two strips under the angles: every joint's velocity and acceleration (finite
//! differences at the file's dt) as a percentage of its limit, the limits drawn at +-100 %.

use super::style::{self, anchored, bold, text, FAINT, FORBIDDEN, INK, MUTED, TICK};
use super::{DrawResult, Picture};
use crate::job::{BlockPath, MIN_WRIST_DEG};
use crate::kinematics::{wrist_clearance_rad, RobotModel, JOINTS};
use crate::trj::Trajectory;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The joint angles of a trajectory against time.
pub struct JointsPlot<'a> {
    /// The robot whose limits are drawn.
    pub model: &'a RobotModel,
    /// The trajectory.
    pub trajectory: &'a Trajectory,
    /// The path layout the rows follow, if they do (turns and corners are then marked).
    pub layout: Option<BlockPath>,
    /// The picture title (typically the file name).
    pub title: String,
    /// Also draw the joints' velocity and acceleration under the angles.
    pub derivatives: bool,
}

const Y_LABELS: u32 = 86;
const GAUGE: u32 = 170;
const RIGHT: u32 = 16;
const LEFT: u32 = 12;

impl Picture for JointsPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = &self.trajectory.rows;
        let dt = self.trajectory.dt;
        let end = (rows.len().max(2) - 1) as f64 * dt;
        let (header, body) = root.split_vertically(78);
        let (ribbon, strips) = body.split_vertically(if self.layout.is_some() { 56 } else { 8 });

        // Header: title and how to read the picture.
        header.draw(&Text::new(
            format!("Joint angles: {}", self.title),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        let marks = if self.layout.is_some() {
            "solid lines: turn starts, dashed: corners"
        } else {
            "rows do not follow the 4 x N path layout: turns and corners not marked"
        };
        header.draw(&Text::new(
            format!(
                "{} rows, dt {} s, {:.1} s; robot {}; {marks}; right: each joint's whole range with the band it uses, red beyond the limits",
                rows.len(),
                dt,
                end,
                self.model.name
            ),
            (20, 50),
            text(17, &MUTED),
        ))?;

        if let Some(layout) = &self.layout {
            draw_ribbon(
                &ribbon,
                layout,
                rows.len(),
                dt,
                end,
                (LEFT + Y_LABELS, GAUGE + RIGHT),
            )?;
        }

        // Equal strips; the last one also holds the time axis.
        let count = JOINTS + if self.derivatives { 2 } else { 0 };
        let (_, height) = strips.dim_in_pixel();
        let strip_h = (height.saturating_sub(52) / count as u32) as i32;
        let breaks: Vec<i32> = (1..count as i32).map(|k| k * strip_h).collect();
        let parts = strips.split_by_breakpoints(Vec::<i32>::new(), breaks);
        for (i, strip) in parts.iter().enumerate() {
            let last = i + 1 == count;
            match i.checked_sub(JOINTS) {
                None => self.draw_strip(strip, i, last, end)?,
                Some(order) => self.draw_derivative(strip, order + 1, last, end)?,
            }
        }
        Ok(())
    }
}

/// Each joint's `order`-th backward difference at `dt` as a percentage of its limit, against
/// time (the later row of the difference).
fn derivative_percent(
    rows: &[crate::kinematics::Joints],
    dt: f64,
    order: usize,
    limits: &crate::kinematics::Joints,
    j: usize,
) -> Vec<(f64, f64)> {
    (order..rows.len())
        .map(|i| {
            let d = match order {
                1 => (rows[i][j] - rows[i - 1][j]) / dt,
                _ => (rows[i][j] - 2.0 * rows[i - 1][j] + rows[i - 2][j]) / (dt * dt),
            };
            (i as f64 * dt, 100.0 * d / limits[j])
        })
        .collect()
}

impl JointsPlot<'_> {
    /// The velocity (`order` 1) or acceleration (2) strip: all joints, percent of their limits.
    fn draw_derivative<DB: DrawingBackend>(
        &self,
        strip: &DrawingArea<DB, Shift>,
        order: usize,
        last: bool,
        end: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = &self.trajectory.rows;
        let dt = self.trajectory.dt;
        let (limits, what) = match order {
            1 => (self.model.max_speeds(), "velocity"),
            _ => (self.model.max_accels(), "acceleration"),
        };
        let series: Vec<Vec<(f64, f64)>> = (0..JOINTS)
            .map(|j| derivative_percent(rows, dt, order, &limits, j))
            .collect();
        let peak = series
            .iter()
            .flatten()
            .map(|(_, v)| v.abs())
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        // Symmetric, with room above for the legend; the limits shown once they are near.
        let reach = if peak > 60.0 {
            peak.max(100.0) * 1.15
        } else {
            (peak * 1.15).max(1.0)
        };
        let (y0, y1) = (-reach, reach * 1.6);
        let (width, _) = strip.dim_in_pixel();
        let (main, side) = strip.split_horizontally(width - GAUGE);
        let percent = |v: &f64| format!("{v:.0}%");
        let mut chart = strip_chart(
            &main,
            last,
            end,
            (y0, y1),
            format!("{what} (% of limit)"),
            &percent,
        )?;
        for limit in [-100.0, 100.0] {
            if (y0..=y1).contains(&limit) {
                chart.draw_series(LineSeries::new(
                    [(0.0, limit), (end, limit)],
                    FORBIDDEN.stroke_width(2),
                ))?;
            }
        }
        if let Some(layout) = &self.layout {
            draw_marks(&mut chart, layout, rows.len(), dt, y0, y1)?;
        }
        for (j, points) in series.into_iter().enumerate() {
            let colour = style::series(j);
            let largest = points.iter().map(|(_, v)| v.abs()).fold(0.0f64, f64::max);
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(1)))?
                .label(format!("J{} {largest:.0}%", j + 1))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
                });
        }
        draw_legend(&mut chart)?;
        for (i, line) in [
            format!("{what}:"),
            format!("largest {peak:.0}%"),
            "of a limit; red:".to_string(),
            "the limits".to_string(),
        ]
        .iter()
        .enumerate()
        {
            side.draw(&Text::new(
                line.clone(),
                (12, 14 + 20 * i as i32),
                text(TICK, &MUTED),
            ))?;
        }
        Ok(())
    }

    fn draw_strip<DB: DrawingBackend>(
        &self,
        strip: &DrawingArea<DB, Shift>,
        j: usize,
        last: bool,
        end: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = &self.trajectory.rows;
        let dt = self.trajectory.dt;
        let joint = &self.model.joints[j];
        let (lim_lo, lim_hi) = (joint.min.to_degrees(), joint.max.to_degrees());
        let (lo, hi) = rows
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                let v = q[j].to_degrees();
                (a.min(v), b.max(v))
            });
        // Room above the curve for the legend.
        let (y0, _) = style::padded(lo, hi, 0.08);
        let (_, y1) = style::padded(lo, hi, 0.40);
        let colour = style::series(j);
        let (width, _) = strip.dim_in_pixel();
        let (main, gauge) = strip.split_horizontally(width - GAUGE);

        let deg = |v: &f64| format!("{v:.0}°");
        let mut chart = strip_chart(
            &main,
            last,
            end,
            (y0, y1),
            format!("J{} (deg)", j + 1),
            &deg,
        )?;

        // Forbidden zones, where they fall inside the strip.
        for (a, b) in [(y0, lim_lo.min(y1)), (lim_hi.max(y0), y1)] {
            if a < b {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, a), (end, b)],
                    FORBIDDEN.mix(0.18).filled(),
                )))?;
            }
        }
        // J5 of a spherical wrist: the band the plan's search keeps out of, about the
        // singularity at 0 (joints 4 and 6 on one axis).
        let wrist = j == 4 && self.model.has_spherical_wrist();
        if wrist {
            let (a, b) = ((-MIN_WRIST_DEG).max(y0), MIN_WRIST_DEG.min(y1));
            if a < b {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, a), (end, b)],
                    FORBIDDEN.mix(0.08).filled(),
                )))?;
            }
        }
        let nearest = rows
            .iter()
            .map(|q| wrist_clearance_rad(q).to_degrees())
            .fold(f64::INFINITY, f64::min);
        let singular = if wrist {
            format!(", {nearest:.0}° from the wrist singularity")
        } else {
            String::new()
        };
        if let Some(layout) = &self.layout {
            draw_marks(&mut chart, layout, rows.len(), dt, y0, y1)?;
        }
        chart
            .draw_series(LineSeries::new(
                rows.iter()
                    .enumerate()
                    .map(|(i, q)| (i as f64 * dt, q[j].to_degrees())),
                colour.stroke_width(2),
            ))?
            .label(format!(
                "J{}  {lo:.0}° to {hi:.0}°, limits {lim_lo:.0}° / {lim_hi:.0}°, margin {:.0}°{singular}",
                j + 1,
                (lo - lim_lo).min(lim_hi - hi)
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
            });
        draw_legend(&mut chart)?;

        self.draw_gauge(&gauge, j, (lo, hi), (lim_lo, lim_hi), time_label_area(last))
    }

    /// The joint's whole range: the limits, red zones beyond them and the band the job uses.
    fn draw_gauge<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        j: usize,
        (lo, hi): (f64, f64),
        (lim_lo, lim_hi): (f64, f64),
        x_area: u32,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let span = lim_hi - lim_lo;
        let (y0, y1) = (lim_lo - 0.12 * span, lim_hi + 0.12 * span);
        let mut chart = ChartBuilder::on(area)
            .margin_top(6)
            .margin_right(8)
            .margin_left(12)
            .x_label_area_size(x_area)
            .build_cartesian_2d(0f64..1.0, y0..y1)?;
        let limits = [lim_lo, lim_hi];
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_axes()
            .draw()?;
        // Allowed range, forbidden zones, limit lines.
        chart.draw_series([
            Rectangle::new(
                [(0.0, lim_lo), (0.42, lim_hi)],
                RGBColor(238, 238, 238).filled(),
            ),
            Rectangle::new([(0.0, y0), (0.42, lim_lo)], FORBIDDEN.mix(0.30).filled()),
            Rectangle::new([(0.0, lim_hi), (0.42, y1)], FORBIDDEN.mix(0.30).filled()),
        ])?;
        for l in limits {
            chart.draw_series(LineSeries::new(
                [(0.0, l), (0.46, l)],
                FORBIDDEN.stroke_width(2),
            ))?;
        }
        // The range used by the job.
        chart.draw_series(std::iter::once(Rectangle::new(
            [(0.06, lo), (0.36, hi)],
            style::series(j).filled(),
        )))?;
        let font = |c: &RGBColor| anchored(bold(TICK, c), HPos::Left, VPos::Center);
        chart.draw_series([
            Text::new(format!("{lim_hi:+.0}°"), (0.5, lim_hi), font(&FORBIDDEN)),
            Text::new(format!("{lim_lo:+.0}°"), (0.5, lim_lo), font(&FORBIDDEN)),
            Text::new("0°".to_string(), (0.5, 0.0), font(&MUTED)),
        ])?;
        Ok(())
    }
}

/// A strip's legend: the series' labels in a light box at the upper left.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .margin(6)
        .legend_area_size(26)
        .label_font(text(style::LABEL, &INK))
        .background_style(WHITE.mix(0.85))
        .border_style(FAINT)
        .draw()?;
    Ok(())
}
/// The height of a strip's time-label area: the labels are on the last strip only.
fn time_label_area(last: bool) -> u32 {
    if last {
        58
    } else {
        6
    }
}

/// One strip's chart over time `0..end` and `y0..y1`, its mesh drawn: the frame the joint
/// strips and the derivative strips share (time labels on the last strip only).
fn strip_chart<'a, DB: DrawingBackend>(
    main: &'a DrawingArea<DB, Shift>,
    last: bool,
    end: f64,
    (y0, y1): (f64, f64),
    y_desc: String,
    y_format: &dyn Fn(&f64) -> String,
) -> Result<
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    Box<dyn std::error::Error>,
>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(main)
        .margin_top(6)
        .margin_left(LEFT)
        .margin_right(RIGHT)
        .y_label_area_size(Y_LABELS)
        .x_label_area_size(time_label_area(last))
        .build_cartesian_2d(0f64..end, y0..y1)?;
    let no_label = |_: &f64| String::new();
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(WHITE)
        .disable_x_mesh()
        .bold_line_style(RGBColor(235, 235, 235))
        .y_labels(5)
        .y_label_formatter(y_format)
        .y_desc(y_desc)
        .axis_desc_style(text(style::LABEL, &INK))
        .label_style(text(TICK, &INK))
        .x_labels(17);
    if last {
        mesh.x_desc("time (s)");
    } else {
        mesh.x_label_formatter(&no_label);
    }
    mesh.draw()?;
    Ok(chart)
}

/// The rows at which corners are reached and turns start: `(row, is_turn_start)`.
fn corner_rows(layout: &BlockPath, rows: usize) -> impl Iterator<Item = (usize, bool)> {
    let per_turn = layout.rows_per_turn().max(1) as usize;
    let layout = *layout;
    (1..rows.div_ceil(per_turn) * 4)
        .map(move |c| (c / 4) * per_turn + layout.edge_first_row((c % 4) as u32) as usize)
        .filter(move |&r| r < rows)
        .map(move |r| (r, r % per_turn == 0))
}

pub(super) fn draw_marks<DB: DrawingBackend, Y: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    layout: &BlockPath,
    rows: usize,
    dt: f64,
    y0: f64,
    y1: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (row, turn) in corner_rows(layout, rows) {
        let t = row as f64 * dt;
        if turn {
            chart.draw_series(LineSeries::new([(t, y0), (t, y1)], MUTED.stroke_width(2)))?;
        } else {
            chart.draw_series(DashedLineSeries::new(
                [(t, y0), (t, y1)],
                6,
                5,
                RGBColor(170, 170, 170).stroke_width(1),
            ))?;
        }
    }
    Ok(())
}

/// The band above the strips (left label area `y_labels`, `right` pixels kept free) naming the turns and the edges (corner to corner).
pub(super) fn draw_ribbon<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    layout: &BlockPath,
    rows: usize,
    dt: f64,
    end: f64,
    (y_labels, right): (u32, u32),
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin_right(right)
        .y_label_area_size(y_labels)
        .build_cartesian_2d(0f64..end, 0f64..2.0)?;
    let per_turn = layout.rows_per_turn().max(1) as usize;
    let turns = rows.div_ceil(per_turn);
    for k in 0..turns {
        let a = (k * per_turn) as f64 * dt;
        let b = (((k + 1) * per_turn).min(rows - 1)) as f64 * dt;
        let shade = if k % 2 == 0 {
            RGBColor(232, 238, 247)
        } else {
            RGBColor(244, 247, 252)
        };
        chart.draw_series(std::iter::once(Rectangle::new(
            [(a, 1.0), (b, 2.0)],
            shade.filled(),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("turn {}", k + 1),
            ((a + b) / 2.0, 1.5),
            anchored(bold(TICK, &INK), HPos::Center, VPos::Center),
        )))?;
        for e in 0..4 {
            let s = k * per_turn + layout.edge_first_row(e) as usize;
            if s >= rows {
                break;
            }
            let n = layout.edge_rows(e) as usize;
            let ea = s as f64 * dt;
            let eb = ((s + n).min(rows - 1)) as f64 * dt;
            chart.draw_series(std::iter::once(Text::new(
                format!("C{}→C{}", e + 1, (e + 1) % 4 + 1),
                ((ea + eb) / 2.0, 0.5),
                anchored(text(14, &MUTED), HPos::Center, VPos::Center),
            )))?;
        }
    }
    Ok(())
}

impl JointsPlot<'_> {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 1300);
    /// Default picture size with the derivative strips.
    pub const SIZE_WITH_DERIVATIVES: (u32, u32) = (1600, 1700);
}

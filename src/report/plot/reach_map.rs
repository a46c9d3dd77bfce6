//! The reach map as a picture: one panel per height of the block's centre, a square per grid
//! point seen from above (green where the job plans, darker the more of a limit it asks; red
//! where it does not), the robot's base at the origin.

use super::style::{self, INK, MUTED};
use super::{DrawResult, Picture};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A reach map drawn from above, one panel per z.
pub struct ReachMapPlot {
    /// The robot model's name.
    pub robot: String,
    /// The task's name.
    pub task: String,
    /// Every grid point: its centre (metres) and, where the job plans there, the worst ratio
    /// of a limit it asks.
    pub points: Vec<([f64; 3], Option<f64>)>,
    /// Half the grid's step in x and y, metres (the squares' half sides).
    pub half_step: [f64; 2],
}

/// Green for a plan that asks `ratio` of the limits (light at 0, dark at 1).
fn planned_colour(ratio: f64) -> RGBColor {
    let r = ratio.clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * r) as u8;
    RGBColor(mix(170.0, 20.0), mix(225.0, 110.0), mix(170.0, 40.0))
}

impl Picture for ReachMapPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let planned = self.points.iter().filter(|p| p.1.is_some()).count();
        let title = format!(
            "{} ({} task): {planned} of {} block centres plan (green, darker nearer a limit; red: no)",
            self.robot,
            self.task,
            self.points.len()
        );
        let (top, body) = root.split_vertically(50);
        top.draw(&Text::new(title, (12, 12), style::bold(style::LABEL, &INK)))?;
        let mut zs: Vec<f64> = self.points.iter().map(|p| p.0[2]).collect();
        zs.sort_by(f64::total_cmp);
        zs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let panels = body.split_evenly((1, zs.len().max(1)));
        let [hx, hy] = self.half_step;
        let range = |i: usize, h: f64| {
            let (lo, hi) = self
                .points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.0[i]), hi.max(p.0[i]))
                });
            // Every panel shows the robot's base too.
            ((lo - h).min(-0.2), (hi + h).max(0.2))
        };
        let ((x0, x1), (y0, y1)) = (range(0, hx), range(1, hy));
        for (panel, &z) in panels.iter().zip(&zs) {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("centre z = {z:.3} m"),
                    style::text(style::LABEL, &INK),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("x, m")
                .y_desc("y, m")
                .label_style(style::text(style::TICK, &MUTED))
                .axis_desc_style(style::text(style::LABEL, &INK))
                .light_line_style(WHITE)
                .draw()?;
            for (centre, worst) in self.points.iter().filter(|p| (p.0[2] - z).abs() < 1e-12) {
                let [x, y, _] = *centre;
                let colour = worst.map_or(style::FORBIDDEN, planned_colour);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - hx * 0.9, y - hy * 0.9), (x + hx * 0.9, y + hy * 0.9)],
                    colour.filled(),
                )))?;
            }
            chart.draw_series(std::iter::once(Circle::new((0.0, 0.0), 6, INK.filled())))?;
            chart.draw_series(std::iter::once(Text::new(
                "J1".to_string(),
                (0.02, 0.02),
                style::text(style::TICK, &INK),
            )))?;
        }
        Ok(())
    }
}

//! The collision bodies at one row (`deburr plot robot --shapes`): each body (the arm's hulls or
//! capsules, the tool's cylinders, the block, the obstacles) drawn as the outline of its points
//! projected, in a side view (y-z, looking along -x) and a top view (x-y), the floor as a line,
//! and the closest pair of bodies marked by the line between its closest points with their
//! distance.

use super::style::{self, INK, MUTED};
use super::{DrawResult, Picture};
use plotters::coord::Shift;
use plotters::prelude::*;

/// What a body is, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// A link of the arm.
    Arm,
    /// The tool (spindle, burr).
    Tool,
    /// The block.
    Block,
    /// A cell obstacle.
    Obstacle,
}

/// One body: its name, kind and points in the base frame, metres.
#[derive(Clone, Debug)]
pub struct ShapeOutline {
    /// The body's name.
    pub name: String,
    /// What it is.
    pub kind: ShapeKind,
    /// Its points, base frame.
    pub points: Vec<[f64; 3]>,
}

/// The closest pair: its bodies, their closest points and distance.
#[derive(Clone, Debug)]
pub struct ClosestMark {
    /// One body's name.
    pub a: String,
    /// The other's.
    pub b: String,
    /// The closest point on `a`, base frame.
    pub on_a: [f64; 3],
    /// The closest point on `b`.
    pub on_b: [f64; 3],
    /// Their distance, metres (negative: overlap depth).
    pub distance_m: f64,
}

/// The bodies at one row, two projections.
pub struct ShapesPlot {
    /// The picture's title.
    pub title: String,
    /// The bodies.
    pub bodies: Vec<ShapeOutline>,
    /// The floor's height, metres.
    pub floor_z: f64,
    /// The closest pair, if any pair is checked.
    pub closest: Option<ClosestMark>,
}

impl ShapesPlot {
    /// The default picture size.
    pub const SIZE: (u32, u32) = (1800, 900);
}

/// Andrew's monotone chain: the convex hull of `points`, counter-clockwise.
fn hull_2d(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn colour(kind: ShapeKind) -> RGBColor {
    match kind {
        ShapeKind::Arm => RGBColor(70, 84, 104),
        ShapeKind::Tool => RGBColor(230, 140, 20),
        ShapeKind::Block => RGBColor(150, 150, 150),
        ShapeKind::Obstacle => RGBColor(44, 160, 44),
    }
}

impl Picture for ShapesPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (top, body) = root.split_vertically(50);
        let closest = match &self.closest {
            Some(c) if c.distance_m < 0.0 => format!(
                "; closest: {} / {} overlap by {:.1} mm (red)",
                c.a,
                c.b,
                -c.distance_m * 1e3
            ),
            Some(c) => format!(
                "; closest: {} / {} {:.1} mm (red)",
                c.a,
                c.b,
                c.distance_m * 1e3
            ),
            None => String::new(),
        };
        top.draw(&Text::new(
            format!("{}{closest}", self.title),
            (12, 12),
            style::bold(style::LABEL, &INK),
        ))?;
        let panels = body.split_evenly((1, 2));
        // (panel, caption, horizontal axis, vertical axis)
        let views = [
            (
                &panels[0],
                "side view (y-z, looking along -x)",
                1usize,
                2usize,
            ),
            (&panels[1], "top view (x-y, looking down)", 0, 1),
        ];
        let all = self.bodies.iter().flat_map(|b| b.points.iter());
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in all.chain(std::iter::once(&[0.0, 0.0, self.floor_z])) {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        // One scale for every axis of a view: the larger span, padded.
        let span = (0..3).map(|i| hi[i] - lo[i]).fold(0.1, f64::max) * 1.1;
        for (panel, caption, h, v) in views {
            let centre = |i: usize| (lo[i] + hi[i]) / 2.0;
            let range = |i: usize| (centre(i) - span / 2.0)..(centre(i) + span / 2.0);
            let name = |i: usize| ["x, m", "y, m", "z, m"][i];
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, style::text(style::LABEL, &INK))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(range(h), range(v))?;
            chart
                .configure_mesh()
                .x_desc(name(h))
                .y_desc(name(v))
                .label_style(style::text(style::TICK, &MUTED))
                .axis_desc_style(style::text(style::LABEL, &INK))
                .light_line_style(WHITE)
                .draw()?;
            if v == 2 {
                let r = range(h);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(r.start, self.floor_z), (r.end, self.floor_z)],
                    MUTED.stroke_width(2),
                )))?;
            }
            // The block and the obstacles first, then the arm, the tool on top.
            let mut order: Vec<&ShapeOutline> = self.bodies.iter().collect();
            order.sort_by_key(|b| match b.kind {
                ShapeKind::Block | ShapeKind::Obstacle => 0,
                ShapeKind::Arm => 1,
                ShapeKind::Tool => 2,
            });
            for b in order {
                let flat: Vec<(f64, f64)> = b.points.iter().map(|p| (p[h], p[v])).collect();
                let outline = hull_2d(&flat);
                if outline.len() < 2 {
                    continue;
                }
                let c = colour(b.kind);
                chart.draw_series(std::iter::once(Polygon::new(
                    outline.clone(),
                    c.mix(0.35).filled(),
                )))?;
                let mut closed = outline;
                closed.push(closed[0]);
                chart.draw_series(std::iter::once(PathElement::new(closed, c.stroke_width(1))))?;
            }
            if let Some(m) = &self.closest {
                let (a, b) = ((m.on_a[h], m.on_a[v]), (m.on_b[h], m.on_b[v]));
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![a, b],
                    style::FORBIDDEN.stroke_width(3),
                )))?;
                chart.draw_series([a, b].map(|p| Circle::new(p, 4, style::FORBIDDEN.filled())))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("{:.1} mm", m.distance_m * 1e3),
                    b,
                    style::bold(style::LABEL, &style::FORBIDDEN),
                )))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::hull_2d;

    #[test]
    fn the_outline_is_the_convex_hull_of_the_projected_points() {
        let pts = [
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
            (0.2, 0.8),
        ];
        let h = hull_2d(&pts);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&(0.5, 0.5)));
    }
}

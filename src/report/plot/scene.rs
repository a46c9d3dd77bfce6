//! The small 3-D renderer behind the arm picture: an orthographic camera, drawing primitives in
//! the robot's base coordinates (lines, dots, labels, arrow heads, filled polygons), and their
//! projection into a window of a plotters drawing area, lines clipped to it, drawn in order
//! (the caller sorts back to front). Knows nothing of robots.

use super::DrawResult;
use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;

/// An orthographic camera: screen right, screen up, and the direction towards the viewer.
pub(super) struct Camera {
    right: Vector3<f64>,
    up: Vector3<f64>,
}

impl Camera {
    /// Looking from `azimuth_deg` (about z, from +x) and `elevation_deg` above the floor.
    pub(super) fn new(azimuth_deg: f64, elevation_deg: f64) -> Camera {
        let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        Camera {
            right: Vector3::new(-a.sin(), a.cos(), 0.0),
            up: Vector3::new(-e.sin() * a.cos(), -e.sin() * a.sin(), e.cos()),
        }
    }

    /// Screen coordinates (right, up) of `p`, metres.
    pub(super) fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        (p.dot(&self.right), p.dot(&self.up))
    }
}

/// A drawing primitive in base coordinates (projected and clipped when drawn).
pub(super) enum Prim {
    /// A polyline of `width` pixels, dashed or solid.
    Line(Vec<Vector3<f64>>, RGBColor, u32, bool),
    /// A dot: radius in pixels, fill, outline.
    Dot(Vector3<f64>, i32, RGBColor, Option<RGBColor>),
    /// A label at a point.
    Label(Vector3<f64>, String, Box<TextStyle<'static>>),
    /// An arrow head at the second point, pointing away from the first.
    Arrow(Vector3<f64>, Vector3<f64>, RGBColor),
    /// A filled polygon (drawn only when wholly in view).
    Fill(Vec<Vector3<f64>>, RGBColor),
}

/// A window of the projected scene at one scale: its centre and pixels per metre.
#[derive(Clone, Copy)]
pub(super) struct Window {
    mx: f64,
    my: f64,
    scale: f64,
}

impl Window {
    /// The window that fits the screen box `(x0, x1, y0, y1)` into `w` x `h` pixels.
    pub(super) fn fit(
        (x0, x1, y0, y1): (f64, f64, f64, f64),
        (w, h): (u32, u32),
        pad: f64,
    ) -> Window {
        let scale = ((w as f64 - 2.0 * pad) / (x1 - x0).max(1e-9))
            .min((h as f64 - 2.0 * pad) / (y1 - y0).max(1e-9));
        Window {
            mx: (x0 + x1) / 2.0,
            my: (y0 + y1) / 2.0,
            scale,
        }
    }
}

/// The screen bounding box of some points.
pub(super) fn bounds(points: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
    points.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    )
}

/// Clips segment `a`-`b` to the box (Liang-Barsky); `None` when wholly outside.
fn clip(
    a: (f64, f64),
    b: (f64, f64),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Draws `prims` through `camera` into `area`, showing `window`; lines are clipped to it.
pub(super) fn draw_prims<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    camera: &Camera,
    window: Window,
    prims: &[Prim],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (hw, hh) = (
        w as f64 / (2.0 * window.scale),
        h as f64 / (2.0 * window.scale),
    );
    let bx = (
        window.mx - hw,
        window.mx + hw,
        window.my - hh,
        window.my + hh,
    );
    let mut chart = ChartBuilder::on(area).build_cartesian_2d(bx.0..bx.1, bx.2..bx.3)?;
    let inside = |(x, y): (f64, f64)| x >= bx.0 && x <= bx.1 && y >= bx.2 && y <= bx.3;
    let p = |v: &Vector3<f64>| camera.project(v);
    for prim in prims {
        match prim {
            Prim::Line(points, colour, width, dashed) => {
                // Clip segment by segment, joining runs that stay in view.
                let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
                for pair in points.windows(2) {
                    let Some((a, b)) = clip(p(&pair[0]), p(&pair[1]), bx) else {
                        continue;
                    };
                    match runs.last_mut() {
                        Some(run) if run.last() == Some(&a) => run.push(b),
                        _ => runs.push(vec![a, b]),
                    }
                }
                let style = colour.stroke_width(*width);
                for run in runs {
                    if *dashed {
                        chart.draw_series(DashedLineSeries::new(run, 10, 6, style))?;
                    } else {
                        chart.draw_series(LineSeries::new(run, style))?;
                    }
                }
            }
            Prim::Dot(at, r, fill, outline) => {
                let at = p(at);
                if inside(at) {
                    chart.draw_series([
                        EmptyElement::at(at) + Circle::new((0, 0), *r, fill.filled())
                    ])?;
                    if let Some(o) = outline {
                        chart.draw_series([
                            EmptyElement::at(at) + Circle::new((0, 0), *r, o.stroke_width(2))
                        ])?;
                    }
                }
            }
            Prim::Label(at, label, style) => {
                let at = p(at);
                if inside(at) {
                    chart.draw_series(std::iter::once(Text::new(
                        label.clone(),
                        at,
                        (**style).clone(),
                    )))?;
                }
            }
            Prim::Arrow(from, to, colour) => {
                let to = p(to);
                if inside(to) {
                    chart.draw_series(std::iter::once(arrow_head(
                        p(from),
                        to,
                        1.0 / window.scale,
                        *colour,
                    )))?;
                }
            }
            Prim::Fill(points, colour) => {
                let pts: Vec<(f64, f64)> = points.iter().map(p).collect();
                if pts.iter().all(|&q| inside(q)) {
                    chart.draw_series(std::iter::once(Polygon::new(pts, colour.filled())))?;
                }
            }
        }
    }
    Ok(())
}

/// A filled arrow head at `to`, pointing from `from`; `px` is one pixel in chart units.
fn arrow_head(from: (f64, f64), to: (f64, f64), px: f64, colour: RGBColor) -> Polygon<(f64, f64)> {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let len = (dx * dx + dy * dy).sqrt().max(1e-12);
    let (ux, uy) = (dx / len, dy / len);
    let (l, w) = (18.0 * px, 7.0 * px);
    let back = (to.0 - ux * l, to.1 - uy * l);
    Polygon::new(
        vec![
            to,
            (back.0 - uy * w, back.1 + ux * w),
            (back.0 + uy * w, back.1 - ux * w),
        ],
        colour.filled(),
    )
}

//! The arm picture (the write-up's figures 4 to 8): the robot drawn in 3-D from its DH frames at
//! chosen moments of the job, one panel each, over the spherical block and its edge path, with
//! the tool axis drawn on to the sphere's centre to show that the tool is normal to the surface.
//! A fixed orthographic camera, the same scale in every panel, drawn back to front.

use super::style::{self, anchored, bold, text, FAINT, INK, MUTED, TICK};
use super::{DrawResult, Picture, PlotError};
use crate::job::BlockPath;
use crate::kinematics::{forward, frames, task_errors, Joints, RobotModel, TaskMode, JOINTS};
use crate::trj::Trajectory;
use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The arm at chosen fractions of the job.
pub struct RobotPlot<'a> {
    /// The robot.
    pub model: &'a RobotModel,
    /// The trajectory.
    pub trajectory: &'a Trajectory,
    /// The block's geometry (sphere, square).
    pub block: BlockPath,
    /// Whether the rows follow `block`'s row layout (captions then name turn and edge).
    pub follows_layout: bool,
    /// Fractions of the job, 0 = first row, 1 = last row; one panel each.
    pub at: Vec<f64>,
    /// The picture title (typically the file name).
    pub title: String,
}

/// Default picture size in pixels.
pub const SIZE: (u32, u32) = (1600, 1200);

/// Camera azimuth (from +x about z) and elevation, degrees: looking at the arm's left side with
/// the block behind and to the right.
const AZIMUTH_DEG: f64 = -28.0;
const ELEVATION_DEG: f64 = 22.0;

const LINK: RGBColor = RGBColor(70, 84, 104);
const TOOL: RGBColor = RGBColor(230, 140, 20);
const PATH: RGBColor = RGBColor(31, 119, 180);
const AXIS: RGBColor = RGBColor(200, 30, 60);
const BLOCK: RGBColor = RGBColor(150, 150, 150);
const SPIN: RGBColor = RGBColor(120, 60, 170);

/// An orthographic camera: screen right, screen up, and the direction towards the viewer.
struct Camera {
    right: Vector3<f64>,
    up: Vector3<f64>,
}

impl Camera {
    fn new(azimuth_deg: f64, elevation_deg: f64) -> Camera {
        let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        Camera {
            right: Vector3::new(-a.sin(), a.cos(), 0.0),
            up: Vector3::new(-e.sin() * a.cos(), -e.sin() * a.sin(), e.cos()),
        }
    }

    fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        (p.dot(&self.right), p.dot(&self.up))
    }
}

/// Parses `--at`: comma-separated fractions of the job in `0..=1`.
pub fn parse_fractions(text: &str) -> Result<Vec<f64>, PlotError> {
    let mut out = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let v: f64 = part.parse().map_err(|_| {
            PlotError::Input(format!(
                "--at: `{part}` is not a number; give fractions of the job from 0 (first row) to 1 (last row), e.g. --at 0,0.25,0.5"
            ))
        })?;
        if !(0.0..=1.0).contains(&v) {
            return Err(PlotError::Input(format!(
                "--at: {part} is outside 0..1; give fractions of the job from 0 (first row) to 1 (last row), e.g. --at 0,0.25,0.5"
            )));
        }
        out.push(v);
    }
    if out.is_empty() || out.len() > 9 {
        return Err(PlotError::Input(format!(
            "--at: {} fractions given; give 1 to 9",
            out.len()
        )));
    }
    Ok(out)
}

/// Everything drawn of the arm at one row, in base coordinates.
struct ArmPoints {
    /// Joint i's origin (frame i-1), i = 1..6.
    joints: [Vector3<f64>; JOINTS],
    /// The links as polylines (offset d along z, then a along x).
    links: Vec<[Vector3<f64>; 3]>,
    /// Flange and tool point.
    tool: [Vector3<f64>; 2],
    /// Tool z axis (unit).
    tool_z: Vector3<f64>,
    /// Tool x axis (unit).
    tool_x: Vector3<f64>,
}

fn arm(model: &RobotModel, q: &Joints) -> ArmPoints {
    let f = frames(model, q);
    let o = |i: usize| f.joint_frames[i].position;
    let z = |i: usize| f.joint_frames[i].rotation.column(2).into_owned();
    let links = (0..JOINTS)
        .map(|i| [o(i), o(i) + z(i) * model.joints[i].d, o(i + 1)])
        .collect();
    ArmPoints {
        joints: std::array::from_fn(o),
        links,
        tool: [o(JOINTS), f.tool.position],
        tool_z: f.tool.rotation.column(2).into_owned(),
        tool_x: f.tool.rotation.column(0).into_owned(),
    }
}

impl RobotPlot<'_> {
    fn row_at(&self, fraction: f64) -> usize {
        let rows = self.trajectory.rows.len();
        ((fraction * (rows.max(1) - 1) as f64).round() as usize).min(rows.saturating_sub(1))
    }

    /// Points on the block: the bottom square, corner posts, cap grid, and the edge loop.
    fn block_lines(&self) -> (Vec<Vec<Vector3<f64>>>, Vec<Vector3<f64>>) {
        let b = &self.block;
        let [cx, cy, _] = b.centre;
        let h = b.half_width;
        let mut lines = Vec::new();
        let corners: Vec<[f64; 2]> = (0..4).map(|e| b.corner_xy(e)).collect();
        let floor = |c: [f64; 2]| Vector3::new(c[0], c[1], 0.0);
        let mut bottom: Vec<Vector3<f64>> = corners.iter().map(|&c| floor(c)).collect();
        bottom.push(bottom[0]);
        lines.push(bottom);
        for &c in &corners {
            lines.push(vec![floor(c), b.lift(c[0], c[1])]);
        }
        let steps = 40;
        for k in 1..6 {
            let u = -h + 2.0 * h * k as f64 / 6.0;
            lines.push(
                (0..=steps)
                    .map(|s| b.lift(cx + u, cy - h + 2.0 * h * s as f64 / steps as f64))
                    .collect(),
            );
            lines.push(
                (0..=steps)
                    .map(|s| b.lift(cx - h + 2.0 * h * s as f64 / steps as f64, cy + u))
                    .collect(),
            );
        }
        let mut edge = Vec::new();
        for e in 0..4 {
            let (a, c) = (b.corner_xy(e), b.corner_xy(e + 1));
            for s in 0..steps {
                let f = s as f64 / steps as f64;
                edge.push(b.lift(a[0] + f * (c[0] - a[0]), a[1] + f * (c[1] - a[1])));
            }
        }
        edge.push(edge[0]);
        (lines, edge)
    }

    fn caption(&self, fraction: f64, row: usize) -> (String, String) {
        let t = row as f64 * self.trajectory.dt;
        let head = format!(
            "t = {t:.2} s: row {row} ({:.1}% of the job)",
            fraction * 100.0
        );
        if !self.follows_layout {
            return (head, String::new());
        }
        let place = self.block.place(row as u64);
        let (pe, oe) = task_errors(
            &forward(self.model, &self.trajectory.rows[row]),
            &self.block.target(row as u64),
            TaskMode::Full,
        );
        let at = if place.index_in_edge == 0 {
            format!("at corner C{}", place.edge + 1)
        } else {
            format!(
                "C{}→C{}, {}/{} of the edge",
                place.edge + 1,
                (place.edge + 1) % 4 + 1,
                place.index_in_edge,
                self.block.points_per_edge
            )
        };
        (
            head,
            format!(
                "turn {}, {at}; tool {} mm, {} mrad from target",
                place.turn + 1,
                style::number(pe * 1e3),
                style::number(oe * 1e3)
            ),
        )
    }
}

/// A drawing primitive in base coordinates (projected and clipped when drawn).
enum Prim {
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

/// What the view shows: the whole scene, or a close-up of the block.
#[derive(Clone, Copy, PartialEq)]
enum View {
    Whole,
    CloseUp,
}

impl RobotPlot<'_> {
    /// The scene at one row, back to front: floor, block, path, arm, tool, tool axes.
    fn scene(&self, a: &ArmPoints, floor: &[Vec<Vector3<f64>>], view: View) -> Vec<Prim> {
        let (block, edge) = self.block_lines();
        let centre = Vector3::from(self.block.centre);
        let close = view == View::CloseUp;
        let mut out = Vec::new();
        if !close {
            for line in floor {
                out.push(Prim::Line(line.clone(), FAINT, 1, false));
            }
            for (v, name, colour) in [
                (Vector3::new(0.3, 0.0, 0.0), "x", RGBColor(214, 39, 40)),
                (Vector3::new(0.0, 0.3, 0.0), "y", RGBColor(44, 160, 44)),
                (Vector3::new(0.0, 0.0, 0.3), "z", RGBColor(31, 119, 180)),
            ] {
                out.push(Prim::Line(vec![Vector3::zeros(), v], colour, 2, false));
                out.push(Prim::Label(
                    v,
                    name.into(),
                    Box::new(anchored(bold(TICK, &colour), HPos::Left, VPos::Center)),
                ));
            }
            out.push(Prim::Fill(base_disk(0.16), RGBColor(190, 196, 206)));
        }
        for line in block {
            out.push(Prim::Line(line, BLOCK, 1, false));
        }
        out.push(Prim::Line(edge, PATH, if close { 5 } else { 4 }, false));
        for e in 0..4 {
            let c = self.block.corner_xy(e);
            let at = self.block.lift(c[0], c[1]);
            out.push(Prim::Dot(at, if close { 6 } else { 4 }, PATH, None));
            // The label outside the block, away from the path.
            let out_dir = Vector3::new(
                c[0] - self.block.centre[0],
                c[1] - self.block.centre[1],
                0.0,
            )
            .normalize();
            let label_at = at + out_dir * if close { 0.012 } else { 0.03 };
            let camera = Camera::new(AZIMUTH_DEG, ELEVATION_DEG);
            let h = if camera.project(&label_at).0 >= camera.project(&at).0 {
                HPos::Left
            } else {
                HPos::Right
            };
            out.push(Prim::Label(
                label_at,
                format!("C{}", e + 1),
                Box::new(anchored(
                    bold(if close { style::LABEL } else { TICK }, &PATH),
                    h,
                    VPos::Center,
                )),
            ));
        }
        out.push(Prim::Dot(centre, 6, AXIS, None));
        out.push(Prim::Label(
            centre,
            "  sphere centre".into(),
            Box::new(anchored(text(TICK, &AXIS), HPos::Left, VPos::Center)),
        ));

        // The arm: links, tool, joints.
        for link in &a.links {
            out.push(Prim::Line(
                link.to_vec(),
                LINK,
                if close { 18 } else { 12 },
                false,
            ));
        }
        out.push(Prim::Line(
            a.tool.to_vec(),
            TOOL,
            if close { 10 } else { 7 },
            false,
        ));
        let mut labelled: Vec<(Vector3<f64>, String)> = Vec::new();
        for (i, o) in a.joints.iter().enumerate() {
            match labelled.iter_mut().find(|(q, _)| (q - o).norm() < 1e-6) {
                Some((_, l)) => l.push_str(&format!(",{}", i + 1)),
                None => labelled.push((*o, format!("J{}", i + 1))),
            }
        }
        for (o, label) in labelled {
            out.push(Prim::Dot(o, if close { 11 } else { 8 }, WHITE, Some(INK)));
            out.push(Prim::Label(
                o,
                format!("{label} "),
                Box::new(anchored(bold(TICK, &INK), HPos::Right, VPos::Bottom)),
            ));
        }

        // The tool axis on to the sphere centre (the surface normal at the tool point), and the
        // tool's x axis, which fixes its spin.
        let tip = a.tool[1];
        let reach = (centre - tip).dot(&a.tool_z).max(0.05);
        let end = tip + a.tool_z * reach;
        out.push(Prim::Line(vec![tip, end], AXIS, 3, true));
        out.push(Prim::Arrow(tip, end, AXIS));
        if close {
            let x_end = tip + a.tool_x * 0.06;
            out.push(Prim::Line(vec![tip, x_end], SPIN, 3, false));
            out.push(Prim::Arrow(tip, x_end, SPIN));
            out.push(Prim::Label(
                tip + a.tool_x * 0.07,
                "tool x".into(),
                Box::new(anchored(bold(TICK, &SPIN), HPos::Center, VPos::Center)),
            ));
            out.push(Prim::Label(
                tip + a.tool_z * (reach * 0.5),
                "  tool z".into(),
                Box::new(anchored(bold(TICK, &AXIS), HPos::Left, VPos::Center)),
            ));
        }
        out.push(Prim::Dot(tip, if close { 8 } else { 6 }, TOOL, Some(INK)));
        out
    }
}

/// A window of the projected scene at one scale: its centre and pixels per metre.
#[derive(Clone, Copy)]
struct Window {
    mx: f64,
    my: f64,
    scale: f64,
}

impl Window {
    /// The window that fits the screen box `(x0, x1, y0, y1)` into `w` x `h` pixels.
    fn fit((x0, x1, y0, y1): (f64, f64, f64, f64), (w, h): (u32, u32), pad: f64) -> Window {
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
fn bounds(points: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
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
fn draw_prims<DB: DrawingBackend>(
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

impl Picture for RobotPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        if self.trajectory.rows.is_empty() {
            return Err("the trajectory has no rows".into());
        }
        let camera = Camera::new(AZIMUTH_DEG, ELEVATION_DEG);
        let (header, body) = root.split_vertically(102);
        header.draw(&Text::new(
            format!("The arm over the block: {}", self.title),
            (20, 12),
            bold(style::TITLE, &INK),
        ))?;
        for (i, line) in [
            format!(
                "{}; each panel: the whole arm on a 0.25 m floor grid (left) and a close-up of the block (right)",
                self.model.name
            ),
            "grey: links between the DH frames; white: joints; orange: flange to tool point; blue: the edge path; red: the tool z axis, on to the sphere centre".to_string(),
        ]
        .into_iter()
        .enumerate()
        {
            header.draw(&Text::new(line, (20, 50 + 24 * i as i32), text(17, &MUTED)))?;
        }

        let centre = Vector3::from(self.block.centre);
        let arms: Vec<(f64, usize, ArmPoints)> = self
            .at
            .iter()
            .map(|&f| {
                let row = self.row_at(f);
                (f, row, arm(self.model, &self.trajectory.rows[row]))
            })
            .collect();
        let floor = floor_grid(&arms, &self.block);
        let (block, edge) = self.block_lines();
        // One scale for all whole views: everything drawn at every chosen row.
        let mut whole_pts: Vec<(f64, f64)> =
            floor.iter().flatten().map(|p| camera.project(p)).collect();
        for (_, _, a) in &arms {
            whole_pts.extend(
                a.joints
                    .iter()
                    .chain(a.tool.iter())
                    .map(|p| camera.project(p)),
            );
        }
        let whole_box = bounds(whole_pts.into_iter());
        // And one for all close-ups: the block's top, its centre and the tool tips.
        let mut close_pts: Vec<Vector3<f64>> = edge.clone();
        close_pts.push(centre);
        for line in &block {
            close_pts.extend(line.iter().filter(|p| p.z > centre.z - 0.02));
        }
        close_pts.extend(arms.iter().map(|(_, _, a)| a.tool[1]));
        let close_box = bounds(close_pts.iter().map(|p| camera.project(p)));
        let close_box = {
            let (x0, x1, y0, y1) = close_box;
            let (px, py) = (0.15 * (x1 - x0), 0.15 * (y1 - y0));
            (x0 - px, x1 + px, y0 - py, y1 + py)
        };

        let n = arms.len();
        let cols = (n as f64).sqrt().ceil() as usize;
        let grid_rows = n.div_ceil(cols);
        let panels = body.split_evenly((grid_rows, cols));
        for ((fraction, row, a), panel) in arms.iter().zip(&panels) {
            let panel = panel.margin(4, 8, 8, 8);
            let (top, scenes) = panel.split_vertically(58);
            let (head, sub) = self.caption(*fraction, *row);
            top.draw(&Text::new(head, (6, 4), bold(style::CAPTION, &INK)))?;
            top.draw(&Text::new(sub, (6, 32), text(TICK, &MUTED)))?;
            let (sw, _) = scenes.dim_in_pixel();
            let (whole, close) = scenes.split_horizontally(sw * 52 / 100);
            whole.fill(&RGBColor(251, 251, 251))?;
            close.fill(&RGBColor(246, 248, 252))?;
            let ww = Window::fit(whole_box, whole.dim_in_pixel(), 12.0);
            draw_prims(&whole, &camera, ww, &self.scene(a, &floor, View::Whole))?;
            let cw = Window::fit(close_box, close.dim_in_pixel(), 8.0);
            draw_prims(&close, &camera, cw, &self.scene(a, &floor, View::CloseUp))?;
            // How normal the tool is: the angle between its z axis and the way to the centre.
            let tip = a.tool[1];
            let normal = (centre - tip).normalize();
            let angle = a.tool_z.dot(&normal).clamp(-1.0, 1.0).acos().to_degrees();
            let (cw_px, ch_px) = close.dim_in_pixel();
            close.draw(&Text::new(
                format!("tool z is {}° off the surface normal", style::number(angle)),
                (8, ch_px as i32 - 8),
                anchored(bold(TICK, &AXIS), HPos::Left, VPos::Bottom),
            ))?;
            close.draw(&Text::new(
                "close-up",
                (cw_px as i32 - 8, 6),
                anchored(text(TICK, &MUTED), HPos::Right, VPos::Top),
            ))?;
        }
        Ok(())
    }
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

/// A disk of radius `r` on the floor around the base.
fn base_disk(r: f64) -> Vec<Vector3<f64>> {
    (0..48)
        .map(|k| {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            Vector3::new(r * a.cos(), r * a.sin(), 0.0)
        })
        .collect()
}

/// The floor grid (0.25 m) under the arm and the block.
fn floor_grid(arms: &[(f64, usize, ArmPoints)], block: &BlockPath) -> Vec<Vec<Vector3<f64>>> {
    let step = 0.25;
    let (mut x0, mut x1, mut y0, mut y1) = (-0.2f64, 0.2f64, -0.2f64, 0.2f64);
    let mut grow = |x: f64, y: f64| {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    };
    for (_, _, a) in arms {
        for p in a.joints.iter().chain(a.tool.iter()) {
            grow(p.x, p.y);
        }
    }
    for e in 0..4 {
        let c = block.corner_xy(e);
        grow(c[0], c[1]);
    }
    let snap = |v: f64, up: bool| {
        let k = v / step;
        (if up { k.ceil() } else { k.floor() }) * step
    };
    let (x0, x1, y0, y1) = (
        snap(x0, false),
        snap(x1, true),
        snap(y0, false),
        snap(y1, true),
    );
    let mut lines = Vec::new();
    let mut x = x0;
    while x <= x1 + 1e-9 {
        lines.push(vec![Vector3::new(x, y0, 0.0), Vector3::new(x, y1, 0.0)]);
        x += step;
    }
    let mut y = y0;
    while y <= y1 + 1e-9 {
        lines.push(vec![Vector3::new(x0, y, 0.0), Vector3::new(x1, y, 0.0)]);
        y += step;
    }
    lines
}

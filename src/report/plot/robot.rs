//! The arm picture (the write-up's figures 4 to 8): the robot drawn in 3-D from its DH frames at
//! chosen moments of the job, one panel each, over the spherical block and its edge path, with
//! the tool axis drawn on to the sphere's centre to show that the tool is normal to the surface.
//! A fixed orthographic camera, the same scale in every panel, drawn back to front.

use super::scene::{bounds, draw_prims, Camera, Prim, Window};
use super::style::{self, anchored, bold, text, FAINT, INK, MUTED, TICK};
use super::{DrawResult, Picture};
use crate::job::check::{PathCheck, Tolerances};
use crate::job::BlockPath;
use crate::kinematics::{frames, Joints, RobotModel, TaskMode, JOINTS};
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

/// The moments drawn when none are chosen, as fractions of a job of `rows` rows: the middle of
/// each edge of the first turn where the rows follow `layout`, else quarters of the job.
pub fn default_moments(rows: usize, layout: Option<&BlockPath>) -> Vec<f64> {
    let last = (rows.max(1) - 1).max(1) as f64;
    match layout {
        Some(p) => (0..4u64)
            .map(|e| {
                let middle = p.edge_first_row(e as u32) + p.edge_rows(e as u32) as u64 / 2;
                (middle as f64 / last).min(1.0)
            })
            .collect(),
        None => vec![0.0, 0.25, 0.5, 0.75],
    }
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
        let e = PathCheck::new(
            self.model,
            self.block,
            TaskMode::Full,
            Tolerances::default(),
        )
        .error(row as u64, &self.trajectory.rows[row]);
        let (pe, oe) = (e.position_m, e.orientation_rad);
        let at = if place.index_in_edge == 0 {
            format!("at corner C{}", place.edge + 1)
        } else {
            format!(
                "C{}→C{}, {}/{} of the edge",
                place.edge + 1,
                (place.edge + 1) % 4 + 1,
                place.index_in_edge,
                self.block.edge_rows(place.edge)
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

impl RobotPlot<'_> {
    /// Default picture size in pixels.
    pub const SIZE: (u32, u32) = (1600, 1200);
}

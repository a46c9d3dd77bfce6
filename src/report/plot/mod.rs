//! Pictures of plans and reports, drawn with plotters into PNG or SVG files: the joint angles
//! against time ([`JointsPlot`]), the arm over the block in 3-D ([`RobotPlot`], drawn by the
//! small 3-D renderer in `scene`), the path errors against the tolerances ([`ErrorsPlot`]) and
//! the latency percentile plots of controller reports ([`LatencyPlot`]), where a block can
//! stand ([`ReachMapPlot`]), the tool's speed against the commanded feed ([`FeedPlot`]), a
//! recorded run's feed override, time scale, reserve and tick lateness ([`RunFeedPlot`]); each
//! is a [`Picture`]
//! that [`render`] writes. The text is set in DejaVu Sans compiled into the binary, so no system font is
//! needed.

mod errors;
mod feed;
mod joints;
mod latency;
mod reach_map;
mod robot;
mod run_feed;
mod scene;
mod shapes;
mod style;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub use errors::ErrorsPlot;
pub use feed::FeedPlot;
pub use joints::JointsPlot;
pub use latency::{LatencyPlot, LatencyReport};
pub use reach_map::ReachMapPlot;
pub use robot::{default_moments, RobotPlot};
pub use run_feed::RunFeedPlot;
pub use shapes::{ClosestMark, ShapeKind, ShapeOutline, ShapesPlot};

/// The result of drawing onto a backend (plotters' errors, boxed).
pub type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Why a picture could not be made; the message names the file and what would be accepted.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output name does not say PNG or SVG.
    #[error("{path}: the output must end in .png or .svg (the extension picks the format)")]
    Format {
        /// The output path as given.
        path: PathBuf,
    },
    /// The picture size is too small to lay out.
    #[error("picture size {width}x{height} is too small; use at least {min_width}x{min_height}")]
    Size {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Smallest accepted width.
        min_width: u32,
        /// Smallest accepted height.
        min_height: u32,
    },
    /// The data cannot be drawn (for example no rows, or rows that do not follow the layout).
    #[error("{0}")]
    Input(String),
    /// Drawing or writing the file failed.
    #[error("{path}: cannot draw or write the picture: {message}")]
    Draw {
        /// The output path.
        path: PathBuf,
        /// What plotters or the file system said.
        message: String,
    },
}

/// The image formats, chosen by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// A PNG bitmap (`.png`).
    Png,
    /// An SVG drawing (`.svg`).
    Svg,
}

impl ImageFormat {
    /// The format an output path asks for by its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<ImageFormat, PlotError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(PlotError::Format {
                path: path.to_path_buf(),
            }),
        }
    }

    /// The file extension of the format, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Svg => "svg",
        }
    }
}

/// Smallest picture accepted, in pixels.
pub const MIN_SIZE: (u32, u32) = (600, 400);

/// Something that draws itself onto any plotters backend.
pub trait Picture {
    /// Draws the whole picture onto `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Renders `picture` into `out` (PNG or SVG by the extension) at `size` pixels.
pub fn render(picture: &impl Picture, out: &Path, size: (u32, u32)) -> Result<(), PlotError> {
    let format = ImageFormat::from_path(out)?;
    if size.0 < MIN_SIZE.0 || size.1 < MIN_SIZE.1 {
        return Err(PlotError::Size {
            width: size.0,
            height: size.1,
            min_width: MIN_SIZE.0,
            min_height: MIN_SIZE.1,
        });
    }
    style::register_fonts();
    let draw_err = |message: String| PlotError::Draw {
        path: out.to_path_buf(),
        message,
    };
    // Drawn under a temporary name beside the output and renamed when complete, so a failed
    // drawing never leaves a half-drawn picture under the requested name.
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let partial = out.with_file_name(format!(".{name}.partial.{}", format.extension()));
    let drawn = match format {
        ImageFormat::Png => (|| -> DrawResult {
            let root = BitMapBackend::new(&partial, size).into_drawing_area();
            root.fill(&WHITE)?;
            picture.draw(&root)?;
            root.present()?;
            Ok(())
        })(),
        ImageFormat::Svg => (|| -> DrawResult {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                root.fill(&WHITE)?;
                picture.draw(&root)?;
                root.present()?;
            }
            std::fs::write(&partial, text)?;
            Ok(())
        })(),
    };
    let renamed = drawn.and_then(|()| Ok(std::fs::rename(&partial, out)?));
    if let Err(e) = renamed {
        let _ = std::fs::remove_file(&partial);
        return Err(draw_err(e.to_string()));
    }
    Ok(())
}

//! The look shared by all pictures: the embedded font, the palette, text sizes and small
//! formatting helpers.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};
use std::sync::Once;

/// The font family every picture uses (registered by [`register_fonts`]).
pub const FONT: &str = "sans-serif";

/// Picture title size in pixels.
pub const TITLE: u32 = 30;
/// Panel caption size.
pub const CAPTION: u32 = 21;
/// Axis description size.
pub const LABEL: u32 = 18;
/// Tick label and note size.
pub const TICK: u32 = 16;

/// Registers DejaVu Sans (compiled in) as the `sans-serif` family, once per process.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The fonts are valid TrueType files shipped by the `dejavu` crate.
        let _ = register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
        let _ = register_font(FONT, FontStyle::Oblique, dejavu::sans::oblique());
    });
}

/// Colours of series 1..: the Tableau 10 palette, red left out (red means "forbidden").
pub const SERIES: [RGBColor; 8] = [
    RGBColor(31, 119, 180),  // blue
    RGBColor(255, 127, 14),  // orange
    RGBColor(44, 160, 44),   // green
    RGBColor(148, 103, 189), // purple
    RGBColor(23, 190, 207),  // cyan
    RGBColor(140, 86, 75),   // brown
    RGBColor(227, 119, 194), // pink
    RGBColor(127, 127, 127), // grey
];

/// The colour of series `i` (wrapping).
pub fn series(i: usize) -> RGBColor {
    SERIES[i % SERIES.len()]
}

/// Forbidden zones and tolerance lines.
pub const FORBIDDEN: RGBColor = RGBColor(214, 39, 40);
/// Dark text and outlines.
pub const INK: RGBColor = RGBColor(40, 40, 40);
/// Secondary text.
pub const MUTED: RGBColor = RGBColor(110, 110, 110);
/// Corner and grid lines.
pub const FAINT: RGBColor = RGBColor(200, 200, 200);

/// A text style in the picture font.
pub fn text(size: u32, color: &RGBColor) -> TextStyle<'static> {
    TextStyle {
        color: color.to_backend_color(),
        ..TextStyle::from((FONT, size).into_font())
    }
}

/// A bold text style in the picture font.
pub fn bold(size: u32, color: &RGBColor) -> TextStyle<'static> {
    TextStyle {
        color: color.to_backend_color(),
        ..TextStyle::from((FONT, size, FontStyle::Bold).into_font())
    }
}

/// `style` anchored at its `h`/`v` edges.
pub fn anchored(style: TextStyle<'static>, h: HPos, v: VPos) -> TextStyle<'static> {
    style.pos(Pos::new(h, v))
}

/// A number in engineering-friendly form: plain for 0.01..10000, otherwise `1.2e-5`.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A power of ten as a tick label: `1e-4`, `0.01`, `1`, `100`.
pub fn power_of_ten(v: f64) -> String {
    let e = v.log10().round() as i32;
    if (10f64.powi(e) - v).abs() > v * 1e-3 {
        return String::new();
    }
    match e {
        -2..=-1 => format!("{}", 10f64.powi(e)),
        0..=3 => format!("{}", 10i64.pow(e as u32)),
        _ => format!("1e{e}"),
    }
}

/// The unit latencies up to `max_ns` read best in: (divisor, name).
pub fn duration_unit(max_ns: f64) -> (f64, &'static str) {
    if max_ns >= 2e9 {
        (1e9, "s")
    } else if max_ns >= 2e6 {
        (1e6, "ms")
    } else if max_ns >= 2e3 {
        (1e3, "µs")
    } else {
        (1.0, "ns")
    }
}

/// `lo..hi` widened by `pad` of its span on both sides (a flat range gets a unit span).
pub fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(1.0) {
        return (lo - 0.5, hi + 0.5);
    }
    (lo - pad * span, hi + pad * span)
}

/// The powers of ten around `lo..hi` (both above 0): `(10^floor(log lo), 10^ceil(log hi))`.
pub fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let a = 10f64.powf(lo.log10().floor());
    let mut b = 10f64.powf(hi.log10().ceil());
    if b <= a {
        b = a * 10.0;
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_well() {
        assert_eq!(number(0.0001), "1e-4");
        assert_eq!(number(2.5e-5), "2.5e-5");
        assert_eq!(number(170.0), "170");
        assert_eq!(number(-2.5), "-2.50");
        assert_eq!(power_of_ten(1e-4), "1e-4");
        assert_eq!(power_of_ten(0.01), "0.01");
        assert_eq!(power_of_ten(100.0), "100");
        assert_eq!(power_of_ten(3e-4), "");
        assert_eq!(decades(3e-7, 2e-3), (1e-7, 1e-2));
    }
}

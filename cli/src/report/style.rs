//! The look shared by every figure: the shipped font, colours, canvases and the PNG encoder.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::OnceLock;

pub(crate) use super::backend::Backend;

/// DejaVu Sans, shipped so that rendering needs no system font library (licence beside it).
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family every figure asks for.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the shipped font once per process.
pub(crate) fn fonts() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(anyhow!("the shipped font could not be loaded")) }
}

/// Series colours (a colour-blind-safe qualitative set).
pub(crate) const SERIES: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];
/// The stance leg.
pub(crate) const STANCE: RGBColor = RGBColor(0, 90, 181);
/// The swing leg.
pub(crate) const SWING: RGBColor = RGBColor(220, 50, 32);
/// The torso and other upper bodies.
pub(crate) const UPPER: RGBColor = RGBColor(40, 40, 40);
/// The ground.
pub(crate) const GROUND: RGBColor = RGBColor(120, 100, 80);
/// Reference lines: limits, predictions, the periodic orbit.
pub(crate) const REFERENCE: RGBColor = RGBColor(90, 90, 90);

/// The colour of series `i`.
pub(crate) fn series(i: usize) -> RGBColor {
    SERIES[i % SERIES.len()]
}

/// Blends `a` towards `b` by `t` in [0, 1].
pub(crate) fn blend(a: RGBColor, b: RGBColor, t: f64) -> RGBColor {
    let mix = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * t.clamp(0.0, 1.0)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// An RGB image drawn by plotters, and the same figure as SVG when it is a still figure.
pub(crate) struct Canvas {
    /// Width (px).
    pub(crate) width: u32,
    /// Height (px).
    pub(crate) height: u32,
    /// RGB8 pixels, row-major.
    pub(crate) pixels: Vec<u8>,
    /// The SVG document (empty for animation frames).
    pub(crate) svg: String,
}

/// The drawing area figures draw on: a bitmap or an SVG document ([`Backend`]).
pub(crate) type Area<'a> = DrawingArea<Backend<'a>, Shift>;

impl Canvas {
    /// Draws a `width` x `height` figure on a white background, as a bitmap and as SVG (the
    /// same drawing calls, so the two agree).
    pub(crate) fn draw(width: u32, height: u32, paint: impl Fn(&Area<'_>) -> Result<()>) -> Result<Self> {
        let mut canvas = Self::raster(width, height, true, &paint)?;
        {
            let area = Backend::Svg(SVGBackend::with_string(&mut canvas.svg, (width, height))).into_drawing_area();
            area.fill(&WHITE)?;
            paint(&area)?;
            area.present()?;
        }
        // The shipped font by name, then look-alikes, for viewers without it.
        canvas.svg = canvas.svg.replace(&format!("font-family=\"{FAMILY}\""), "font-family=\"DejaVu Sans, Verdana, sans-serif\"");
        Ok(canvas)
    }

    /// Draws the bitmap alone, without antialiasing (an animation frame: few colours keep the
    /// GIF small and its palette exact).
    pub(crate) fn frame(width: u32, height: u32, paint: impl FnOnce(&Area<'_>) -> Result<()>) -> Result<Self> {
        Self::raster(width, height, false, paint)
    }

    fn raster(width: u32, height: u32, smooth: bool, paint: impl FnOnce(&Area<'_>) -> Result<()>) -> Result<Self> {
        fonts()?;
        let mut pixels = vec![255_u8; 3 * width as usize * height as usize];
        {
            let backend = BitMapBackend::<plotters::backend::RGBPixel>::with_buffer_and_format(&mut pixels, (width, height))?;
            let area = if smooth { Backend::Bitmap(backend) } else { Backend::Pixels(backend) }.into_drawing_area();
            paint(&area)?;
            area.present()?;
        }
        Ok(Self { width, height, pixels, svg: String::new() })
    }

    /// The image as a PNG file.
    pub(crate) fn png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&self.pixels)?;
        writer.finish()?;
        Ok(out)
    }
}

/// A font of `size` px.
pub(crate) fn font(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// `[min, max]` of `values` padded by 5 % (1 either side when flat or empty).
pub(crate) fn padded_range(values: impl IntoIterator<Item = f64>) -> std::ops::Range<f64> {
    range_with_margin(values, 0.05)
}

/// `[min, max]` of `values`, widened by `margin` of the span on each side (by 1, or a tenth
/// of the value, when flat; -1..1 when empty).
pub(crate) fn range_with_margin(values: impl IntoIterator<Item = f64>, margin: f64) -> std::ops::Range<f64> {
    let (lo, hi) =
        values.into_iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = if hi > lo { margin * (hi - lo) } else { 1.0_f64.max(lo.abs() * 0.1) };
    (lo - pad)..(hi + pad)
}

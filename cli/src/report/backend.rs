//! One drawing backend for both outputs of a figure: an RGB bitmap (for PNG), whose strokes
//! and discs are antialiased here (plotters' own rasterizer draws them with pixel steps) and
//! whose polygons are filled here row by row, or
//! an SVG document (vector, for papers and slides). Every figure draws through this, so the
//! two outputs have the same geometry, colours and text.

use plotters::prelude::{BitMapBackend, SVGBackend};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};

/// A bitmap or an SVG document being drawn.
pub(crate) enum Backend<'a> {
    /// RGB8 pixels, strokes and discs antialiased.
    Bitmap(BitMapBackend<'a>),
    /// RGB8 pixels as plotters draws them (animation frames: few colours, a small GIF).
    Pixels(BitMapBackend<'a>),
    /// An SVG document written into a string.
    Svg(SVGBackend<'a>),
}

/// A drawing error of either backend, as text.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub(crate) struct BackendError(String);

type Drawn = Result<(), DrawingErrorKind<BackendError>>;

/// The error of an inner backend, in ours.
fn ours<E: std::error::Error + Send + Sync>(error: DrawingErrorKind<E>) -> DrawingErrorKind<BackendError> {
    match error {
        DrawingErrorKind::DrawingError(e) => DrawingErrorKind::DrawingError(BackendError(e.to_string())),
        DrawingErrorKind::FontError(e) => DrawingErrorKind::FontError(e),
    }
}

/// Applies the same call to whichever backend it is.
macro_rules! either {
    ($self:ident, $b:ident => $call:expr) => {
        match $self {
            Backend::Bitmap($b) | Backend::Pixels($b) => $call.map_err(ours),
            Backend::Svg($b) => $call.map_err(ours),
        }
    };
}

impl DrawingBackend for Backend<'_> {
    type ErrorType = BackendError;

    fn get_size(&self) -> (u32, u32) {
        match self {
            Self::Bitmap(b) | Self::Pixels(b) => b.get_size(),
            Self::Svg(s) => s.get_size(),
        }
    }

    fn ensure_prepared(&mut self) -> Drawn {
        either!(self, b => b.ensure_prepared())
    }

    fn present(&mut self) -> Drawn {
        either!(self, b => b.present())
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Drawn {
        either!(self, b => b.draw_pixel(point, color))
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> Drawn {
        match self {
            // Horizontal and vertical lines (axes, grids, ticks) are crisp as they are.
            Self::Bitmap(b) if from.0 != to.0 && from.1 != to.1 => antialiased_stroke(b, &[from, to], style),
            _ => either!(self, b => b.draw_line(from, to, style)),
        }
    }

    fn draw_rect<S: BackendStyle>(&mut self, upper_left: BackendCoord, bottom_right: BackendCoord, style: &S, fill: bool) -> Drawn {
        either!(self, b => b.draw_rect(upper_left, bottom_right, style, fill))
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, path: I, style: &S) -> Drawn {
        match self {
            Self::Bitmap(b) => antialiased_stroke(b, &path.into_iter().collect::<Vec<_>>(), style),
            _ => either!(self, b => b.draw_path(path, style)),
        }
    }

    fn draw_circle<S: BackendStyle>(&mut self, center: BackendCoord, radius: u32, style: &S, fill: bool) -> Drawn {
        match self {
            Self::Bitmap(b) if fill => antialiased_disc(b, center, radius, style),
            _ => either!(self, b => b.draw_circle(center, radius, style, fill)),
        }
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, vert: I, style: &S) -> Drawn {
        match self {
            Self::Bitmap(b) | Self::Pixels(b) => fill_rows(b, &vert.into_iter().collect::<Vec<_>>(), style),
            Self::Svg(b) => b.fill_polygon(vert, style).map_err(ours),
        }
    }

    fn draw_text<T: BackendTextStyle>(&mut self, text: &str, style: &T, pos: BackendCoord) -> Drawn {
        either!(self, b => b.draw_text(text, style, pos))
    }

    fn estimate_text_size<T: BackendTextStyle>(&self, text: &str, style: &T) -> Result<(u32, u32), DrawingErrorKind<BackendError>> {
        either!(self, b => b.estimate_text_size(text, style))
    }

    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Drawn {
        either!(self, b => b.blit_bitmap(pos, size, src))
    }
}

/// The fraction of each pixel of a box a shape covers, with the pixels touched.
struct Coverage {
    /// The box's top-left pixel and size, clipped to the image.
    origin: (i32, i32),
    width: usize,
    height: usize,
    fraction: Vec<f32>,
    touched: Vec<usize>,
}

impl Coverage {
    /// For shapes within `[x0, x1] x [y0, y1]` on an image of `size`.
    fn new(size: (u32, u32), (x0, x1): (i32, i32), (y0, y1): (i32, i32)) -> Self {
        let (x0, y0) = (x0.max(0), y0.max(0));
        let (x1, y1) = (x1.min(size.0 as i32 - 1), y1.min(size.1 as i32 - 1));
        let (width, height) = ((x1 - x0 + 1).max(0) as usize, (y1 - y0 + 1).max(0) as usize);
        Self { origin: (x0, y0), width, height, fraction: vec![0.0; width * height], touched: Vec::new() }
    }

    /// Covers `(x, y)` by at least `c` (overlapping parts take the larger, so joins do not darken).
    fn cover(&mut self, x: i32, y: i32, c: f64) {
        let (x, y) = (x - self.origin.0, y - self.origin.1);
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height || c <= 0.0 {
            return;
        }
        let k = y as usize * self.width + x as usize;
        if self.fraction[k] == 0.0 {
            self.touched.push(k);
        }
        self.fraction[k] = self.fraction[k].max(c.min(1.0) as f32);
    }

    /// Blends the covered pixels in `color` onto `bitmap`, each once.
    fn blend(self, bitmap: &mut BitMapBackend<'_>, color: BackendColor) -> Drawn {
        for k in self.touched {
            let c = f64::from(self.fraction[k]);
            let at = (self.origin.0 + (k % self.width) as i32, self.origin.1 + (k / self.width) as i32);
            bitmap.draw_pixel(at, BackendColor { alpha: color.alpha * c, rgb: color.rgb }).map_err(ours)?;
        }
        Ok(())
    }
}

/// A polyline of the style's width with round joins and caps, each pixel covered by the
/// fraction of it within half the width of the line (distance to the nearest segment), so that
/// its edges are smooth. Overlapping segments take the larger coverage, so joins do not darken.
fn antialiased_stroke<S: BackendStyle>(bitmap: &mut BitMapBackend<'_>, path: &[BackendCoord], style: &S) -> Drawn {
    let color = style.color();
    if color.alpha == 0.0 || path.is_empty() {
        return Ok(());
    }
    let half = 0.5 * f64::from(style.stroke_width().max(1));
    let points: Vec<(f64, f64)> = path.iter().map(|&(x, y)| (f64::from(x), f64::from(y))).collect();
    let reach = half.ceil() as i32 + 1;
    let xs = path.iter().fold((i32::MAX, i32::MIN), |(lo, hi), p| (lo.min(p.0), hi.max(p.0)));
    let ys = path.iter().fold((i32::MAX, i32::MIN), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let mut coverage = Coverage::new(bitmap.get_size(), (xs.0 - reach, xs.1 + reach), (ys.0 - reach, ys.1 + reach));
    let segments = points.windows(2).map(|w| (w[0], w[1])).chain((points.len() == 1).then(|| (points[0], points[0])));
    for (a, b) in segments {
        let reach = half + 1.0;
        let (x0, x1) = ((a.0.min(b.0) - reach).floor() as i32, (a.0.max(b.0) + reach).ceil() as i32);
        let (y0, y1) = ((a.1.min(b.1) - reach).floor() as i32, (a.1.max(b.1) + reach).ceil() as i32);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let length_sq = dx * dx + dy * dy;
        for x in x0..=x1 {
            for y in y0..=y1 {
                let (px, py) = (f64::from(x), f64::from(y));
                let t = if length_sq > 0.0 { (((px - a.0) * dx + (py - a.1) * dy) / length_sq).clamp(0.0, 1.0) } else { 0.0 };
                let distance = (px - a.0 - t * dx).hypot(py - a.1 - t * dy);
                coverage.cover(x, y, half + 0.5 - distance);
            }
        }
    }
    coverage.blend(bitmap, color)
}

/// Fills a polygon row by row: the pixels whose centres lie inside it (even-odd rule), one
/// span per crossing pair. Plotters' own fill sweeps a polygon wider than tall column by
/// column, a line call and an edge sort per column: the ground's fill under an animation
/// frame took 1.9 M instructions, a sixth of `biped walk`.
fn fill_rows<S: BackendStyle>(bitmap: &mut BitMapBackend<'_>, vertices: &[BackendCoord], style: &S) -> Drawn {
    let (width, height) = bitmap.get_size();
    let Some(top) = vertices.iter().map(|v| v.1).min() else { return Ok(()) };
    let bottom = vertices.iter().map(|v| v.1).max().unwrap_or(top);
    let edges: Vec<((f64, f64), (f64, f64))> = vertices
        .iter()
        .zip(vertices.iter().cycle().skip(1))
        .map(|(a, b)| ((f64::from(a.0), f64::from(a.1)), (f64::from(b.0), f64::from(b.1))))
        .collect();
    let mut crossings = Vec::new();
    for y in top.max(0)..bottom.min(height as i32) {
        let centre = f64::from(y) + 0.5;
        crossings.clear();
        for &(a, b) in &edges {
            // Half-open in y, so that a vertex between two edges counts once.
            if (a.1 <= centre) != (b.1 <= centre) {
                crossings.push(a.0 + (centre - a.1) / (b.1 - a.1) * (b.0 - a.0));
            }
        }
        crossings.sort_by(f64::total_cmp);
        for pair in crossings.chunks_exact(2) {
            // The pixels x with x + 0.5 in [from, to).
            let from = ((pair[0] - 0.5).ceil() as i32).max(0);
            let to = ((pair[1] - 0.5).ceil() as i32).min(width as i32);
            if from < to {
                // A filled rectangle of the bitmap is half-open: columns from..to, row y.
                bitmap.draw_rect((from, y), (to, y + 1), style, true).map_err(ours)?;
            }
        }
    }
    Ok(())
}

/// A filled disc with a smooth edge.
fn antialiased_disc<S: BackendStyle>(bitmap: &mut BitMapBackend<'_>, center: BackendCoord, radius: u32, style: &S) -> Drawn {
    let r = f64::from(radius);
    let reach = radius as i32 + 1;
    let mut coverage = Coverage::new(bitmap.get_size(), (center.0 - reach, center.0 + reach), (center.1 - reach, center.1 + reach));
    for x in center.0 - reach..=center.0 + reach {
        for y in center.1 - reach..=center.1 + reach {
            coverage.cover(x, y, r + 0.5 - f64::from(x - center.0).hypot(f64::from(y - center.1)));
        }
    }
    coverage.blend(bitmap, style.color())
}

#[cfg(test)]
mod tests {
    use super::Backend;
    use plotters::prelude::*;

    /// A 60 x 40 white image with a line of `width` px from (5, 5) to (55, 35).
    fn line(width: u32) -> Vec<u8> {
        let mut pixels = vec![255_u8; 3 * 60 * 40];
        {
            let bitmap = BitMapBackend::with_buffer(&mut pixels, (60, 40));
            let area = Backend::Bitmap(bitmap).into_drawing_area();
            area.draw(&PathElement::new(vec![(5, 5), (55, 35)], BLACK.stroke_width(width))).expect("drawn");
            area.present().expect("presented");
        }
        pixels
    }

    /// Darkness (0 white .. 1 black) of each pixel.
    fn ink(pixels: &[u8]) -> Vec<f64> {
        pixels.chunks(3).map(|p| 1.0 - f64::from(p[0]) / 255.0).collect()
    }

    #[test]
    fn polygons_fill_the_pixels_whose_centres_they_hold() {
        // A rectangle (8 x 5 pixels), a triangle of area 200 (its edge pixels within the
        // perimeter) and ground with a notch: a step up and down, open above.
        let filled = |vertices: Vec<(i32, i32)>| {
            let mut pixels = vec![255_u8; 3 * 60 * 40];
            {
                let area = Backend::Pixels(BitMapBackend::with_buffer(&mut pixels, (60, 40))).into_drawing_area();
                area.draw(&Polygon::new(vertices, BLACK.filled())).expect("drawn");
                area.present().expect("presented");
            }
            pixels.chunks(3).map(|p| p[0] == 0).collect::<Vec<bool>>()
        };
        let rect = filled(vec![(2, 3), (10, 3), (10, 8), (2, 8)]);
        assert_eq!(rect.iter().filter(|&&f| f).count(), 40);
        assert!(rect[3 * 60 + 2] && rect[7 * 60 + 9] && !rect[8 * 60 + 9] && !rect[3 * 60 + 10]);
        let triangle = filled(vec![(0, 0), (40, 0), (0, 10)]);
        let count = triangle.iter().filter(|&&f| f).count();
        assert!(count.abs_diff(200) <= 25, "{count} pixels for area 200");
        let ground = filled(vec![(0, 20), (20, 20), (20, 10), (30, 10), (30, 20), (59, 20), (59, 39), (0, 39)]);
        assert!(ground[15 * 60 + 25] && !ground[15 * 60 + 10] && !ground[15 * 60 + 40] && ground[30 * 60 + 10]);
    }

    #[test]
    fn strokes_are_antialiased_and_keep_their_width() {
        for width in [1, 2, 3] {
            let smooth = ink(&line(width));
            let partial = |v: &[f64]| v.iter().filter(|&&d| d > 0.05 && d < 0.95).count();
            assert!(partial(&smooth) > 40, "width {width}: {} partly covered pixels", partial(&smooth));
            // The ink across the line is its width: summed down a column in the middle, the
            // covered height is width / cos(angle) of a line of slope 30/50.
            let column: f64 = (0..40).map(|y| smooth[y * 60 + 30]).sum();
            let expected = f64::from(width) * (1.0_f64 + 0.6 * 0.6).sqrt();
            assert!((column - expected).abs() < 0.35, "width {width}: {column} against {expected}");
        }
    }
}

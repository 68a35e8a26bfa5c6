//! The animated GIF of the robot walking: frames drawn by plotters, mapped onto one fixed
//! palette (no per-frame quantization), compressed on every core.

use super::chart::{draw_pose, world_view};
use super::record::{Record, Row};
use super::style::{Canvas, GROUND, font};
use anyhow::{Result, bail};
use biped::Skeleton;
use plotters::prelude::*;

/// Frame size (px).
const WIDTH: u32 = 640;
const HEIGHT: u32 = 360;
/// Frames per second (GIF delays are in hundredths of a second: 4 cs = 25 fps).
const DELAY_CS: u16 = 4;

/// The palette: a 6 x 6 x 6 colour cube and 40 greys.
fn palette() -> Vec<u8> {
    let mut out = Vec::with_capacity(3 * 256);
    for r in 0..6_u8 {
        for g in 0..6_u8 {
            for b in 0..6_u8 {
                out.extend([r * 51, g * 51, b * 51]);
            }
        }
    }
    for k in 0..40_u32 {
        let v = (k * 255 / 39) as u8;
        out.extend([v, v, v]);
    }
    out
}

/// The palette index nearest to an RGB pixel (greys to the grey ramp).
fn index(r: u8, g: u8, b: u8) -> u8 {
    let (lo, hi) = (r.min(g).min(b), r.max(g).max(b));
    if hi - lo < 10 {
        let mean = (u32::from(r) + u32::from(g) + u32::from(b)) / 3;
        216 + ((mean * 39 + 127) / 255) as u8
    } else {
        let level = |c: u8| (u32::from(c) + 25) / 51;
        (level(r) * 36 + level(g) * 6 + level(b)) as u8
    }
}

/// The frame's RGB pixels as palette indices. Runs of one colour (the background, mostly) reuse
/// the last index: the same result as [`index`] on every pixel, at a fraction of its cost.
fn indexed(pixels: &[u8]) -> Vec<u8> {
    let mut last = ([255, 255, 255], index(255, 255, 255));
    pixels
        .chunks_exact(3)
        .map(|p| {
            let rgb = [p[0], p[1], p[2]];
            if rgb != last.0 {
                last = (rgb, index(rgb[0], rgb[1], rgb[2]));
            }
            last.1
        })
        .collect()
}

/// Draws one frame: the robot at `row`, the camera following its hip.
fn frame(record: &Record, skeleton: &Skeleton, row: &Row, footprints: &[(f64, f64)], ground: &[(f64, f64)]) -> Result<Canvas> {
    let pose = skeleton.pose(&row.q);
    let at = |p: &[f64; 2]| record.placed(row.step, p);
    let (centre, foot_y) = (at(&skeleton.hip(&row.q)).0, at(&[0.0, 0.0]).1);
    let top = pose.iter().flat_map(|l| l.ends.iter().chain(&l.masses).map(|p| at(p).1)).fold(foot_y, f64::max);
    Canvas::frame(WIDTH, HEIGHT, |area| {
        let mut chart = world_view(area, "", (centre - 1.2)..(centre + 1.2), (foot_y - 0.15)..(top + 0.2), false, ground)?;
        chart.draw_series(footprints.iter().map(|&p| Circle::new(p, 3, GROUND.filled())))?;
        draw_pose(&mut chart, &pose, &at, 0.0, 4)?;
        Ok(())
    })
    .and_then(|canvas| {
        let steps = record.steps.len().max(1);
        label(canvas, &format!("{}   t = {:5.2} s   step {}/{steps}", record.model, row.t, (row.step + 1).min(steps)))
    })
}

/// Writes the time label into the frame's top-left corner.
fn label(mut canvas: Canvas, text: &str) -> Result<Canvas> {
    let (w, h) = (canvas.width, canvas.height);
    {
        let backend = BitMapBackend::<plotters::backend::RGBPixel>::with_buffer_and_format(&mut canvas.pixels, (w, h))?;
        let area = backend.into_drawing_area();
        area.draw_text(text, &font(18), (14, 10))?;
        area.present()?;
    }
    Ok(canvas)
}

/// The GIF of the whole run, one frame every 40 ms of simulated time.
pub(crate) fn walking_gif(record: &Record, skeleton: &Skeleton) -> Result<Vec<u8>> {
    let (Some(first), Some(last)) = (record.rows.first(), record.rows.last()) else { bail!("no samples to animate") };
    let interval = f64::from(DELAY_CS) / 100.0;
    let count = ((last.t - first.t) / interval).floor() as usize + 1;
    let mut picks = Vec::with_capacity(count);
    let mut cursor = 0;
    for k in 0..count {
        let t = first.t + k as f64 * interval;
        while cursor + 1 < record.rows.len() && record.rows[cursor + 1].t <= t {
            cursor += 1;
        }
        picks.push(&record.rows[cursor]);
    }
    let footprints: Vec<(f64, f64)> = (0..=record.steps.len()).map(|k| record.placed(k, &[0.0, 0.0])).collect();
    let ground = record.ground_line(-2.0..record.foothold(record.steps.len())[0] + 2.0);
    let threads = std::thread::available_parallelism().map_or(1, usize::from).clamp(1, 8);
    let chunk = picks.len().div_ceil(threads).max(1);
    let frames: Vec<gif::Frame<'static>> = std::thread::scope(|scope| {
        let workers: Vec<_> = picks
            .chunks(chunk)
            .map(|rows| {
                let (footprints, ground) = (&footprints, &ground);
                scope.spawn(move || -> Result<Vec<gif::Frame<'static>>> {
                    rows.iter()
                        .map(|row| {
                            let canvas = frame(record, skeleton, row, footprints, ground)?;
                            let indexed = indexed(&canvas.pixels);
                            let mut frame = gif::Frame::from_indexed_pixels(WIDTH as u16, HEIGHT as u16, indexed, None);
                            frame.delay = DELAY_CS;
                            frame.make_lzw_pre_encoded();
                            Ok(frame)
                        })
                        .collect()
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().map_err(|_| anyhow::anyhow!("a frame-drawing thread panicked"))?).collect::<Result<Vec<_>>>()
    })?
    .into_iter()
    .flatten()
    .collect();
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, WIDTH as u16, HEIGHT as u16, &palette())?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        for frame in &frames {
            encoder.write_lzw_pre_encoded_frame(frame)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexing_a_frame_equals_indexing_each_pixel() {
        let mut state = 7_u32;
        let mut pixels: Vec<u8> = (0..3 * 500)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            })
            .collect();
        // Runs of one colour too, as a frame has.
        pixels.extend(std::iter::repeat_n([10, 200, 30], 40).flatten());
        let each: Vec<u8> = pixels.chunks_exact(3).map(|p| index(p[0], p[1], p[2])).collect();
        assert_eq!(indexed(&pixels), each);
    }

    #[test]
    fn palette_indices_land_on_nearby_colours() {
        let palette = palette();
        assert_eq!(palette.len(), 3 * 256);
        for &(r, g, b) in &[(255, 255, 255), (0, 0, 0), (0, 90, 181), (220, 50, 32), (120, 100, 80), (200, 201, 199)] {
            let i = usize::from(index(r, g, b));
            let p = &palette[3 * i..3 * i + 3];
            for (c, q) in [r, g, b].iter().zip(p) {
                assert!((i32::from(*c) - i32::from(*q)).abs() <= 26, "({r},{g},{b}) -> {p:?}");
            }
        }
    }
}

//! The animated GIF of the robot walking: frames drawn by plotters, mapped onto one fixed
//! palette (no per-frame quantization), each stored as the rectangle that changed since the
//! frame before, compressed on every core.

use super::chart::{draw_pose, world_view};
use super::lzw::LzwEncoder;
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
/// The palette index of "as in the frame before" (transparent), which no colour maps to.
const UNCHANGED: u8 = 255;

/// The palette: a 6 x 6 x 6 colour cube, 39 greys, and the [`UNCHANGED`] slot.
fn palette() -> Vec<u8> {
    let mut out = Vec::with_capacity(3 * 256);
    for r in 0..6_u8 {
        for g in 0..6_u8 {
            for b in 0..6_u8 {
                out.extend([r * 51, g * 51, b * 51]);
            }
        }
    }
    for k in 0..39_u32 {
        let v = (k * 255 / 38) as u8;
        out.extend([v, v, v]);
    }
    out.extend([255, 255, 255]);
    out
}

/// The palette index nearest to an RGB pixel (greys to the grey ramp).
fn index(r: u8, g: u8, b: u8) -> u8 {
    let (lo, hi) = (r.min(g).min(b), r.max(g).max(b));
    if hi - lo < 10 {
        let mean = (u32::from(r) + u32::from(g) + u32::from(b)) / 3;
        216 + ((mean * 38 + 127) / 255) as u8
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

/// The GIF frame that turns `previous` (none: the first frame) into `current`, both
/// `WIDTH x HEIGHT` RGB pixels: the smallest rectangle holding every pixel that changed, the
/// ones in it that did not marked [`UNCHANGED`]. From frame to frame about 1 % of the pixels
/// change (the legs, the label, the footprints sliding by), which halves the file, and only
/// those are mapped onto the palette; an unchanged frame is one unchanged pixel, kept for its
/// delay.
fn gif_frame(previous: Option<&[u8]>, current: &[u8], lzw: &mut LzwEncoder) -> gif::Frame<'static> {
    let row_bytes = 3 * WIDTH as usize;
    let (left, top, pixels, size) = match previous {
        None => (0, 0, indexed(current), (WIDTH as usize, HEIGHT as usize)),
        Some(previous) => {
            // Each row's first and last changed pixel.
            let spans: Vec<Option<(usize, usize)>> = previous
                .chunks_exact(row_bytes)
                .zip(current.chunks_exact(row_bytes))
                .map(|(was, is)| differences(was, is).map(|(first, last)| (first / 3, last / 3)))
                .collect();
            let rows: Vec<usize> = (0..spans.len()).filter(|&y| spans[y].is_some()).collect();
            match (rows.first(), rows.last()) {
                (Some(&y0), Some(&y1)) => {
                    let x0 = spans.iter().flatten().map(|s| s.0).min().unwrap_or(0);
                    let x1 = spans.iter().flatten().map(|s| s.1).max().unwrap_or(0);
                    let width = x1 + 1 - x0;
                    let mut pixels = Vec::with_capacity(width * (y1 + 1 - y0));
                    for (y, span) in spans.iter().enumerate().take(y1 + 1).skip(y0) {
                        let Some(&(first, last)) = span.as_ref() else {
                            pixels.resize(pixels.len() + width, UNCHANGED);
                            continue;
                        };
                        pixels.resize(pixels.len() + first - x0, UNCHANGED);
                        let run = y * row_bytes + 3 * first..y * row_bytes + 3 * (last + 1);
                        let (was, is) = (&previous[run.clone()], &current[run]);
                        let indices = indexed(is);
                        pixels.extend(
                            was.chunks_exact(3)
                                .zip(is.chunks_exact(3))
                                .zip(indices)
                                .map(|((a, b), i)| if (a[0], a[1], a[2]) == (b[0], b[1], b[2]) { UNCHANGED } else { i }),
                        );
                        pixels.resize(pixels.len() + x1 - last, UNCHANGED);
                    }
                    (x0, y0, pixels, (width, y1 + 1 - y0))
                }
                _ => (0, 0, vec![UNCHANGED], (1, 1)),
            }
        }
    };
    // Every size and offset is inside the 640 x 360 frame.
    let narrow = |v: usize| v as u16;
    gif::Frame {
        left: narrow(left),
        top: narrow(top),
        width: narrow(size.0),
        height: narrow(size.1),
        delay: DELAY_CS,
        dispose: gif::DisposalMethod::Keep,
        transparent: previous.map(|_| UNCHANGED),
        buffer: lzw.encode(&pixels).into(),
        ..gif::Frame::default()
    }
}

/// The positions of the first and the last byte where `a` and `b` (of one length) differ,
/// found by comparing 64 bytes at a time.
fn differences(a: &[u8], b: &[u8]) -> Option<(usize, usize)> {
    const CHUNK: usize = 64;
    let range = |c: usize| c * CHUNK..((c + 1) * CHUNK).min(a.len());
    let differs = |c: &usize| a[range(*c)] != b[range(*c)];
    let chunks = a.len().div_ceil(CHUNK);
    let first = range((0..chunks).find(differs)?).find(|&i| a[i] != b[i])?;
    let last = range((0..chunks).rev().find(differs)?).rev().find(|&i| a[i] != b[i])?;
    Some((first, last))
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
    let draw = |row: &Row| -> Result<Vec<u8>> { Ok(frame(record, skeleton, row, &footprints, &ground)?.pixels) };
    let frames: Vec<gif::Frame<'static>> = std::thread::scope(|scope| {
        let workers: Vec<_> = picks
            .chunks(chunk)
            .enumerate()
            .map(|(k, rows)| {
                let (draw, picks) = (&draw, &picks);
                scope.spawn(move || -> Result<Vec<gif::Frame<'static>>> {
                    let mut lzw = LzwEncoder::new();
                    // Each worker draws the frame before its first too, to difference against.
                    let mut previous = match k * chunk {
                        0 => None,
                        start => Some(draw(picks[start - 1])?),
                    };
                    rows.iter()
                        .map(|row| {
                            let current = draw(row)?;
                            let frame = gif_frame(previous.as_deref(), &current, &mut lzw);
                            previous = Some(current);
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

    /// The frames a GIF player shows: each frame's rectangle drawn over the one before, its
    /// transparent pixels left as they were.
    fn composited(file: &[u8]) -> Vec<Vec<u8>> {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(file).expect("a GIF");
        let (w, h) = (decoder.width() as usize, decoder.height() as usize);
        let mut screen = vec![0_u8; w * h];
        let mut shown = Vec::new();
        while let Some(frame) = decoder.read_next_frame().expect("decodes") {
            let (left, top, fw) = (usize::from(frame.left), usize::from(frame.top), usize::from(frame.width));
            for (k, &p) in frame.buffer.iter().enumerate() {
                if Some(p) != frame.transparent {
                    screen[(top + k / fw) * w + left + k % fw] = p;
                }
            }
            shown.push(screen.clone());
        }
        shown
    }

    #[test]
    fn the_differenced_frames_show_every_frame_exactly() {
        // RGB frames: white with a square that moves (its overlap with the last one
        // unchanged, inside the changed span), a corner label that changes, one frame repeated
        // (nothing changed), one changed in a single pixel and one byte.
        let (w, h) = (WIDTH as usize, HEIGHT as usize);
        let paint = |f: &mut Vec<u8>, at: usize, rgb: [u8; 3]| f[3 * at..3 * at + 3].copy_from_slice(&rgb);
        let mut frames = Vec::new();
        for k in 0..6_usize {
            let mut f = vec![255_u8; 3 * w * h];
            for y in 100..140 {
                for x in 50 + 30 * k..90 + 30 * k {
                    paint(&mut f, y * w + x, [0, 90, 181]);
                }
            }
            paint(&mut f, 10 * w + 14 + k, [0, 0, 0]);
            frames.push(f);
        }
        frames.insert(3, frames[2].clone());
        let mut last = frames[6].clone();
        paint(&mut last, h * w - 1, [255, 255, 0]);
        frames.push(last);
        let mut lzw = LzwEncoder::new();
        let mut file = Vec::new();
        {
            let mut encoder = gif::Encoder::new(&mut file, WIDTH as u16, HEIGHT as u16, &palette()).expect("header");
            for (k, f) in frames.iter().enumerate() {
                let frame = gif_frame(k.checked_sub(1).map(|j| frames[j].as_slice()), f, &mut lzw);
                if k > 0 {
                    assert!(usize::from(frame.width) * usize::from(frame.height) < w * h / 4, "frame {k} is stored small");
                }
                encoder.write_lzw_pre_encoded_frame(&frame).expect("frame");
            }
        }
        assert_eq!(composited(&file), frames.iter().map(|f| indexed(f)).collect::<Vec<_>>());
    }

    #[test]
    fn differences_are_found_at_both_ends_and_inside_a_chunk() {
        let a = vec![7_u8; 1920];
        assert_eq!(differences(&a, &a), None);
        for (first, last) in [(0, 0), (0, 1919), (63, 64), (100, 100), (1900, 1919), (5, 1000)] {
            let mut b = a.clone();
            b[first] = 1;
            b[last] = 2;
            assert_eq!(differences(&a, &b), Some((first, last)));
        }
    }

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

//! GIF's LZW compression (variable-width codes packed least significant bit first, GIF89a
//! appendix F), in the form `gif::Encoder::write_lzw_pre_encoded_frame` takes: the minimum
//! code size, then the code stream.
//!
//! Hand-written because it was most of `biped walk`: weezl's encoder (what the gif crate
//! uses) walks its code tree by a function call and a short linear search per pixel, about
//! 20 ns a pixel on the animation's frames, three quarters of the animation's time. Here the
//! child of (code, pixel) is one load from a dense table, which the encoder keeps between
//! frames and clears slot by slot; and a run of one pixel value (most of a frame: the white
//! background, the unchanged pixels) is matched in one step, because the strings of a run,
//! `p`, `pp`, `ppp`, ..., are in the table for every length up to the longest one.
//! The codes are the same as the plain pixel-by-pixel algorithm's (and weezl's; a test checks).

/// GIF codes are at most 12 bits wide.
const MAX_CODES: usize = 1 << 12;

/// An LZW encoder with its code table, to reuse across frames.
pub(crate) struct LzwEncoder {
    /// `children[code << min_code_size | pixel]`: the code of that string extended by that
    /// pixel, 0 for none (0 is a root code, never a child).
    children: Vec<u16>,
    /// The slots set since the last clear.
    used: Vec<usize>,
    /// `run_of[code]`: `(p, n)` when the code's string is `n` pixels `p`, `n = 0` otherwise.
    run_of: Vec<(u8, u16)>,
    /// `runs[p][n - 1]`: the code of the run of `n` pixels `p`.
    runs: Vec<Vec<u16>>,
}

impl LzwEncoder {
    pub(crate) fn new() -> Self {
        Self { children: Vec::new(), used: Vec::with_capacity(MAX_CODES), run_of: vec![(0, 0); MAX_CODES], runs: Vec::new() }
    }

    /// The compressed stream of `pixels`, led by its minimum code size: the number of bits
    /// of the largest pixel value, at least 2 (the same choice as the gif crate's).
    pub(crate) fn encode(&mut self, pixels: &[u8]) -> Vec<u8> {
        let largest = pixels.iter().copied().max().unwrap_or(0);
        let min_code_size = (u32::BITS - u32::from(largest).leading_zeros()).max(2);
        let roots = 1_usize << min_code_size;
        if self.children.len() < MAX_CODES * roots {
            self.children = vec![0; MAX_CODES * roots];
            self.used.clear();
        }
        self.clear(roots);
        let clear_code = roots as u16;
        let end_code = clear_code + 1;
        let mut out = Bits { bytes: Vec::with_capacity(pixels.len() / 8 + 16), pending: 0, count: 0 };
        out.bytes.push(min_code_size as u8);
        let mut width = min_code_size + 1;
        let mut next = end_code + 1;
        out.push(clear_code, width);
        let Some(&first) = pixels.first() else {
            out.push(end_code, width);
            return out.finish();
        };
        let mut string = u16::from(first);
        // `pixels[..run_end]` from where it was last measured are one value.
        let (mut i, mut run_end) = (1, 0);
        while i < pixels.len() {
            let pixel = pixels[i];
            let (run_pixel, length) = self.run_of[usize::from(string)];
            if length > 0 && run_pixel == pixel {
                if i >= run_end {
                    run_end = i + pixels[i..].iter().take_while(|&&p| p == pixel).count();
                }
                let runs = &self.runs[usize::from(pixel)];
                let (length, available) = (usize::from(length), run_end - i);
                if length + available <= runs.len() {
                    string = runs[length + available - 1];
                    i = run_end;
                    continue;
                }
                // The longest run in the table, then the miss below: it grows by one.
                string = runs[runs.len() - 1];
                i += runs.len() - length;
            }
            let pixel = pixels[i];
            let slot = usize::from(string) << min_code_size | usize::from(pixel);
            let child = self.children[slot];
            i += 1;
            if child != 0 {
                string = child;
                continue;
            }
            out.push(string, width);
            if usize::from(next) < MAX_CODES {
                self.children[slot] = next;
                self.used.push(slot);
                let (run_pixel, length) = self.run_of[usize::from(string)];
                if length > 0 && run_pixel == pixel {
                    self.run_of[usize::from(next)] = (pixel, length + 1);
                    self.runs[usize::from(pixel)].push(next);
                }
                // The decoder learns `next` one code later, and the code after this one may be
                // `next` itself: it must fit the width.
                if next == 1 << width {
                    width += 1;
                }
                next += 1;
            } else {
                out.push(clear_code, width);
                self.clear(roots);
                width = min_code_size + 1;
                next = end_code + 1;
            }
            string = u16::from(pixel);
        }
        out.push(string, width);
        // Reading that last code, the decoder adds code `next`, which may widen what it reads.
        if next == 1 << width && width < 12 {
            width += 1;
        }
        out.push(end_code, width);
        out.finish()
    }

    /// Empties the table down to the `roots` single-pixel strings.
    fn clear(&mut self, roots: usize) {
        for slot in self.used.drain(..) {
            self.children[slot] = 0;
        }
        self.run_of.fill((0, 0));
        self.runs.resize_with(roots, Vec::new);
        for (p, runs) in self.runs.iter_mut().enumerate() {
            runs.clear();
            runs.push(p as u16);
            self.run_of[p] = (p as u8, 1);
        }
    }
}

/// Codes packed least significant bit first.
struct Bits {
    bytes: Vec<u8>,
    pending: u64,
    count: u32,
}

impl Bits {
    fn push(&mut self, code: u16, width: u32) {
        self.pending |= u64::from(code) << self.count;
        self.count += width;
        while self.count >= 8 {
            self.bytes.push(self.pending as u8);
            self.pending >>= 8;
            self.count -= 8;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        if self.count > 0 {
            self.bytes.push(self.pending as u8);
        }
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::LzwEncoder;

    /// Writes `frames` (indices into a 256-colour palette) as a GIF and decodes it with the gif
    /// crate's decoder.
    fn round_trip(encoder: &mut LzwEncoder, width: u16, height: u16, frames: &[Vec<u8>]) -> Vec<Vec<u8>> {
        let palette: Vec<u8> = (0..=255_u8).flat_map(|v| [v, v, v]).collect();
        let mut file = Vec::new();
        {
            let mut writer = gif::Encoder::new(&mut file, width, height, &palette).expect("header");
            for pixels in frames {
                let frame = gif::Frame { width, height, buffer: encoder.encode(pixels).into(), ..gif::Frame::default() };
                writer.write_lzw_pre_encoded_frame(&frame).expect("frame");
            }
        }
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(file.as_slice()).expect("a GIF");
        let mut out = Vec::new();
        while let Some(frame) = decoder.read_next_frame().expect("decodes") {
            out.push(frame.buffer.to_vec());
        }
        out
    }

    fn noise(seed: u32, len: usize, levels: u32) -> Vec<u8> {
        let mut state = seed;
        (0..len)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((state >> 16) % levels) as u8
            })
            .collect()
    }

    #[test]
    fn frames_decode_to_their_pixels_through_every_code_width_and_table_reset() {
        let mut encoder = LzwEncoder::new();
        // Full-range noise fills the table (resets) every few thousand pixels; a few levels
        // give long strings, so the widths grow slowly past every boundary; runs and a mix as a
        // frame has. Alphabets of 2..256 values exercise every minimum code size, one encoder
        // throughout (its table reused and resized).
        let (w, h) = (97_u16, 61_u16);
        let n = usize::from(w) * usize::from(h);
        let mut frames = vec![noise(1, n, 256), noise(2, n, 3), vec![255; n], vec![0; n], noise(3, n, 2), noise(4, n, 17)];
        let mut mixed = vec![200_u8; n];
        mixed[n / 3..n / 3 + 500].copy_from_slice(&noise(5, 500, 256));
        frames.push(mixed);
        let mut sparse = vec![255_u8; n];
        for (k, p) in noise(6, 300, 256).into_iter().enumerate() {
            sparse[(k * 7919) % n] = p;
        }
        frames.push(sparse);
        assert_eq!(round_trip(&mut encoder, w, h, &frames), frames);
        for len in [1_usize, 2, 3, 250, 257, 511, 512, 513, 4094, 4095, 4096, 4097] {
            for levels in [2, 5, 256] {
                let frame = noise(len as u32 + levels, len, levels);
                assert_eq!(round_trip(&mut encoder, len as u16, 1, std::slice::from_ref(&frame)), vec![frame], "{len} px, {levels} levels");
            }
        }
    }

    #[test]
    fn the_codes_are_the_gif_crates_bit_for_bit_on_up_to_16_values() {
        // The gif crate's own encoder (weezl 0.1) on the same pixels. Only up to 16 distinct
        // values: when a string gets its 17th extension, weezl numbers a code it never
        // records (its node turns from a short list into a full table without the new
        // entry), which a decoder accepts but which shifts every later code by one.
        // Frame-like pixels (long runs of one value, outgrowing the longest run in the table
        // many times over, with sparse other values), noise that fills the table and resets
        // it, one run, and a few pixels.
        let mut encoder = LzwEncoder::new();
        let mut frame = vec![15_u8; 640 * 360];
        let n = frame.len();
        for (k, p) in noise(11, 3000, 15).into_iter().enumerate() {
            frame[(k * 7919) % n] = p;
        }
        for (w, h, pixels) in [
            (640, 360, frame),
            (500, 100, noise(13, 50_000, 16)),
            (500, 100, noise(14, 50_000, 3)),
            (640, 100, vec![3; 64_000]),
            (9, 1, noise(15, 9, 2)),
        ] {
            let mut theirs = gif::Frame::from_indexed_pixels(w, h, pixels.clone(), None);
            theirs.make_lzw_pre_encoded();
            assert!(encoder.encode(&pixels) == theirs.buffer.to_vec(), "{w} x {h} pixels");
        }
    }

    #[test]
    fn a_short_stream_is_packed_bit_for_bit_as_the_specification_says() {
        // Pixels 0 1 0 1, two bits: codes clear (4), 0, 1, 6 ("0 1"), 3 bits each, then the end
        // code (5) in 4 bits, since reading code 6 the decoder adds code 7 and widens to read 8.
        // Least significant bit first: 001 000 100 011 1010 -> 0x44 0x5c.
        assert_eq!(LzwEncoder::new().encode(&[0, 1, 0, 1]), vec![2, 0x44, 0x5c]);
        // Nothing: clear and end, 3 bits each (100 101 -> 0x2c).
        assert_eq!(LzwEncoder::new().encode(&[]), vec![2, 0x2c]);
    }

    #[test]
    fn a_run_compresses_and_noise_does_not_grow_much() {
        let mut encoder = LzwEncoder::new();
        // A run of n pixels takes about sqrt(2 n) codes.
        assert!(encoder.encode(&vec![7; 100_000]).len() < 1_000);
        let noise = noise(9, 100_000, 256);
        assert!(encoder.encode(&noise).len() < 100_000 * 12 / 8 + 100);
    }
}

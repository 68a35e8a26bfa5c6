//! The figures, the animation and the page of a run, drawn from a robot-independent
//! [`Record`]: what `biped walk` and `biped plot` write.

mod animation;
mod backend;
mod basin_figure;
mod chart;
mod figures;
mod lzw;
mod page;
mod passive_figures;
mod record;
mod robustness_figures;
mod style;

pub(crate) use basin_figure::{MapCell, basin_figure};
pub(crate) use biped::Skeleton;
pub(crate) use figures::{cost_map_figure, sweep_figure};
pub(crate) use passive_figures::{BranchCurve, bifurcation_figure, phase_portrait_figure};
pub(crate) use record::Record;
pub(crate) use robustness_figures::{PassagePoint, PushPoint, mfpt_figure, push_figure};

use anyhow::{Context, Result};
use std::path::Path;
use std::time::Instant;
use style::Canvas;

/// The file formats of the still figures: PNG always (the page shows it), SVG when asked
/// (`--format png,svg`). Flattened into every command that draws figures.
#[derive(clap::Args, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Formats {
    /// Figure formats: `png` (always written) and `svg`, as `png,svg`.
    #[arg(long = "format", value_name = "FORMATS", action = clap::ArgAction::Set, value_parser = wants_svg, default_value = "png")]
    pub(crate) svg: bool,
}

impl Formats {
    /// The files a figure named `<stem>.png` is written as.
    pub(crate) fn files(self, png: &str) -> Vec<String> {
        let mut files = vec![png.to_owned()];
        if self.svg {
            files.push(format!("{}.svg", png.strip_suffix(".png").unwrap_or(png)));
        }
        files
    }
}

/// Whether `png`, `svg` or `png,svg` asks for SVG.
fn wants_svg(text: &str) -> Result<bool, String> {
    let mut svg = false;
    for part in text.split(',').map(str::trim) {
        match part {
            "png" => {}
            "svg" => svg = true,
            other => return Err(format!("`{other}` is not a figure format (png, svg)")),
        }
    }
    Ok(svg)
}

/// Writes `canvas` as `<stem>.png` (and `<stem>.svg` when asked) into `dir`; the names written.
pub(crate) fn save_figure(dir: &Path, stem: &str, canvas: &Canvas, formats: Formats) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write = |name: String, bytes: &[u8]| -> Result<String> {
        let path = dir.join(&name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
        Ok(name)
    };
    let names = formats.files(&format!("{stem}.png"));
    write(names[0].clone(), &canvas.png()?)?;
    if let Some(svg) = names.get(1) {
        write(svg.clone(), canvas.svg.as_bytes())?;
    }
    Ok(names)
}

/// What [`write_figures`] wrote and how long each part took.
pub(crate) struct Written {
    /// File names, in the output folder.
    pub(crate) files: Vec<String>,
    /// Seconds spent on the still figures.
    pub(crate) figures_s: f64,
    /// Seconds spent on the animation, at the same time as the figures.
    pub(crate) animation_s: f64,
    /// Seconds spent on the page and on writing files.
    pub(crate) page_s: f64,
}

/// A figure written elsewhere that the page shows too.
pub(crate) struct PageFigure {
    /// The file, relative to the page's folder.
    pub(crate) file: String,
    /// What it shows.
    pub(crate) caption: String,
    /// The PNG.
    pub(crate) bytes: Vec<u8>,
}

/// Writes every figure as PNG, `walk.gif` and `index.html` (headed by `title`, `verdict` and
/// the `table` rows, the `extra` figures after the run's own) into `dir`.
pub(crate) fn write_figures(
    dir: &Path,
    record: &Record,
    skeleton: &Skeleton,
    (title, verdict, table): (&str, &str, &[(String, String)]),
    extra: &[PageFigure],
    formats: Formats,
) -> Result<Written> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    // The animation is drawn on a thread of its own while the still figures are drawn here:
    // each is about half of the drawing, and they share nothing but the record.
    let (drawn, animated) = std::thread::scope(|scope| {
        let animation = scope.spawn(|| {
            let clock = Instant::now();
            animation::walking_gif(record, skeleton).map(|gif| (gif, clock.elapsed().as_secs_f64()))
        });
        let clock = Instant::now();
        let drawn = figures::all(record, skeleton).and_then(|figures| {
            let pngs: Vec<Vec<u8>> = figures.iter().map(|f| f.canvas.png()).collect::<Result<_>>()?;
            Ok((figures, pngs, clock.elapsed().as_secs_f64()))
        });
        (drawn, animation.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    });
    let (figures, pngs, figures_s) = drawn?;
    let (gif, animation_s) = animated?;
    let clock = Instant::now();
    let mut files = Vec::new();
    let mut images = Vec::new();
    for (figure, png) in figures.iter().zip(&pngs) {
        let names = formats.files(figure.file);
        write(&names[0], png)?;
        if let Some(svg) = names.get(1) {
            write(svg, figure.canvas.svg.as_bytes())?;
        }
        files.extend(names);
        images.push(page::PageImage { file: figure.file, mime: "image/png", caption: &figure.caption, bytes: png });
    }
    write("walk.gif", &gif)?;
    files.push("walk.gif".into());
    let animation_caption = "The robot walking (stance leg blue, swing leg red, torso black), in real time.";
    images.insert(0, page::PageImage { file: "walk.gif", mime: "image/gif", caption: animation_caption, bytes: &gif });
    images.extend(extra.iter().map(|f| page::PageImage { file: &f.file, mime: "image/png", caption: &f.caption, bytes: &f.bytes }));
    write("index.html", page::index_html(title, verdict, table, &images).as_bytes())?;
    files.push("index.html".into());
    Ok(Written { files, figures_s, animation_s, page_s: clock.elapsed().as_secs_f64() })
}

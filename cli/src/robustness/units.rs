//! Result files of independent work units (a basin's cells, a push's phases and directions, a
//! rough-ground walk, a plant): a header line that says which run they belong to, then one JSON
//! line per finished unit, in unit order. A run may be split
//! into shards (`--shard i/n` takes the units `u` with `u % n == i`), resumed after an
//! interruption (`--resume` keeps the finished units and computes the rest), and merged
//! (`biped robustness merge`): the merged file equals the unsplit run's, byte for byte.

use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The part of a run that one process computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Shard {
    pub(crate) index: usize,
    pub(crate) count: usize,
}

impl Shard {
    /// The whole run.
    pub(crate) const WHOLE: Self = Self { index: 0, count: 1 };

    /// Whether unit `unit` is this shard's.
    pub(crate) fn owns(self, unit: usize) -> bool {
        unit % self.count == self.index
    }
}

/// `i/n` with `0 <= i < n`.
pub(crate) fn parse_shard(text: &str) -> Result<Shard, String> {
    let parsed = text.split_once('/').and_then(|(i, n)| Some((i.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
    match parsed {
        Some((index, count)) if index < count => Ok(Shard { index, count }),
        Some((index, count)) => {
            Err(format!("shard index {index} is out of range: a run split in {count} has shards 0 to {}", count.saturating_sub(1)))
        }
        None => Err(format!("a shard is `i/n` (0 <= i < n), got `{text}`")),
    }
}

/// How a run is split and whether it continues an interrupted one (`--shard`, `--resume`).
#[derive(clap::Args, Debug, Clone, Copy)]
pub(crate) struct RunSplit {
    /// Compute only shard `i` of `n` (the work units `u` with `u % n == i`);
    /// `biped robustness merge` joins the shards' result files.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<Shard>,
    /// Keep the finished units of an interrupted run in --out and compute the rest.
    #[arg(long)]
    resume: bool,
}

impl RunSplit {
    /// The shard computed.
    pub(crate) fn shard(&self) -> Shard {
        self.shard.unwrap_or(Shard::WHOLE)
    }
}

/// What one process computed of a run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Computed {
    /// Units computed now.
    pub(crate) units: usize,
    /// Units kept from an interrupted run.
    pub(crate) resumed: usize,
}

/// Units computed between two flushes of the result file, per core.
const CHUNK_PER_CORE: usize = 64;

/// Computes the units of `split`'s shard of a run of `total` units that the result file `path`
/// does not hold yet, in chunks shared among the cores (`compute` returns a chunk's results in
/// its order), each chunk on disk before the next starts: an interruption loses at most one.
pub(crate) fn compute_units(
    path: &Path,
    header: &Value,
    split: RunSplit,
    total: usize,
    (title, unit_name): (&'static str, &str),
    mut compute: impl FnMut(&[usize]) -> Result<Vec<Value>>,
) -> Result<Computed> {
    let shard = split.shard();
    let mut header = header.clone();
    header["units"] = total.into();
    if shard != Shard::WHOLE {
        header["shard"] = serde_json::json!([shard.index, shard.count]);
    }
    let (mut writer, done) = UnitWriter::open(path, &header, split.resume)?;
    let done: std::collections::BTreeSet<usize> = done.into_iter().collect();
    let pending: Vec<usize> = (0..total).filter(|&u| shard.owns(u) && !done.contains(&u)).collect();
    let chunk = CHUNK_PER_CORE * std::thread::available_parallelism().map_or(1, usize::from);
    let mut progress = Progress::new(title);
    let clock = std::time::Instant::now();
    for (k, units) in pending.chunks(chunk).enumerate() {
        progress.count(unit_name, k * chunk, pending.len(), clock.elapsed().as_secs_f64());
        let results = compute(units)?;
        for (&unit, result) in units.iter().zip(&results) {
            writer.write(unit, result)?;
        }
        writer.flush()?;
    }
    progress.finish();
    Ok(Computed { units: pending.len(), resumed: done.len() })
}

/// For a shard, prints what it computed and returns `true`: a shard's run ends there (the
/// merge of every shard writes the run's outputs).
/// `extra` adds keys to the JSON summary.
pub(crate) fn report_shard(
    split: RunSplit,
    computed: Computed,
    path: &Path,
    json: bool,
    extra: Value,
    out: &mut dyn Write,
) -> Result<bool> {
    let shard = split.shard();
    if shard == Shard::WHOLE {
        return Ok(false);
    }
    if json {
        let mut summary = serde_json::json!({
            "shard": [shard.index, shard.count],
            "units": computed.units,
            "resumed_units": computed.resumed,
            "files": [path.file_name().map(|f| f.to_string_lossy()).unwrap_or_default()],
        });
        if let (Value::Object(fields), Value::Object(more)) = (&mut summary, extra) {
            fields.extend(more);
        }
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        writeln!(
            out,
            "shard {}/{}: {} units computed ({} kept from before) into {}; join the shards with `biped robustness merge`",
            shard.index,
            shard.count,
            computed.units,
            computed.resumed,
            path.display()
        )?;
    }
    Ok(true)
}

/// Appends finished units to a result file.
pub(crate) struct UnitWriter {
    file: BufWriter<File>,
}

impl UnitWriter {
    /// Opens `path` for the run described by `header` (its `"shard"` set for a shard). Fresh,
    /// it is created anew; with `resume`, a file of the same run is kept (a last line cut off
    /// by an interruption is dropped) and the numbers of its finished units returned.
    pub(crate) fn open(path: &Path, header: &Value, resume: bool) -> Result<(Self, Vec<usize>)> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut done = Vec::new();
        if resume && path.exists() {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            // Only lines ended by a newline were written whole.
            let complete = text.rfind('\n').map_or(0, |end| end + 1);
            let mut lines = text[..complete].lines();
            let found: Value = lines.next().map(serde_json::from_str).transpose()?.unwrap_or(Value::Null);
            if found != *header {
                bail!("{} holds another run (its first line differs from this run's); remove it or drop --resume", path.display());
            }
            for (k, line) in lines.enumerate() {
                let unit: Value = serde_json::from_str(line).with_context(|| format!("{} line {}", path.display(), k + 2))?;
                done.push(unit_number(&unit).with_context(|| format!("{} line {}", path.display(), k + 2))?);
            }
            let file = OpenOptions::new().write(true).open(path).with_context(|| format!("opening {}", path.display()))?;
            file.set_len(complete as u64)?;
            let mut file = BufWriter::new(file);
            use std::io::Seek;
            file.seek(std::io::SeekFrom::End(0))?;
            return Ok((Self { file }, done));
        }
        let mut file = BufWriter::new(File::create(path).with_context(|| format!("creating {}", path.display()))?);
        writeln!(file, "{}", serde_json::to_string(header)?)?;
        file.flush()?;
        Ok((Self { file }, done))
    }

    /// Appends unit `unit`'s result (an object; `"unit"` is added first).
    pub(crate) fn write(&mut self, unit: usize, result: &Value) -> Result<()> {
        let mut line = serde_json::Map::new();
        line.insert("unit".into(), unit.into());
        if let Value::Object(fields) = result {
            line.extend(fields.clone());
        }
        writeln!(self.file, "{}", serde_json::to_string(&line)?)?;
        Ok(())
    }

    /// Makes what was written durable: a run interrupted after this loses nothing.
    pub(crate) fn flush(&mut self) -> Result<()> {
        self.file.flush()?;
        Ok(())
    }
}

fn unit_number(line: &Value) -> Result<usize> {
    line["unit"].as_u64().map(|u| u as usize).context("a unit line without its `unit` number")
}

/// A run's header without its shard.
pub(crate) fn whole_run(header: &Value) -> Value {
    let mut whole = header.clone();
    if let Value::Object(fields) = &mut whole {
        fields.remove("shard");
    }
    whole
}

/// One result file read line by line.
struct Source {
    path: PathBuf,
    lines: std::io::Lines<std::io::BufReader<File>>,
    line: usize,
    head: Option<(usize, Value)>,
}

impl Source {
    /// Reads the next unit line (each file is in unit order).
    fn advance(&mut self) -> Result<()> {
        let previous = self.head.as_ref().map(|h| h.0);
        self.head = match self.lines.next() {
            None => None,
            Some(text) => {
                self.line += 1;
                let text = text.with_context(|| format!("reading {}", self.path.display()))?;
                let unit: Value = serde_json::from_str(&text).with_context(|| format!("{} line {}", self.path.display(), self.line))?;
                let n = unit_number(&unit).with_context(|| format!("{} line {}", self.path.display(), self.line))?;
                if previous.is_some_and(|p| n <= p) {
                    bail!("{} line {}: unit {n} out of order", self.path.display(), self.line);
                }
                Some((n, unit))
            }
        };
        Ok(())
    }
}

/// The units of a run's result files in unit order, read side by side so that memory does not
/// grow with the run.
pub(crate) struct Units {
    sources: Vec<Source>,
    next: usize,
    total: usize,
}

impl Units {
    /// Opens the result files `paths`: they must be of one run (shards aside). Returns the run's
    /// header and its units.
    pub(crate) fn open(paths: &[PathBuf]) -> Result<(Value, Self)> {
        use std::io::BufRead;
        let mut header: Option<Value> = None;
        let mut sources = Vec::new();
        for path in paths {
            let file = File::open(path).with_context(|| format!("reading {}", path.display()))?;
            let mut lines = std::io::BufReader::new(file).lines();
            let first = lines.next().transpose()?.unwrap_or_default();
            let first: Value = serde_json::from_str(&first).with_context(|| format!("{} has no header line", path.display()))?;
            let run = whole_run(&first);
            match &header {
                None => header = Some(run),
                Some(h) if *h != run => bail!("{} is of another run than {}", path.display(), paths[0].display()),
                Some(_) => {}
            }
            let mut source = Source { path: path.clone(), lines, line: 1, head: None };
            source.advance()?;
            sources.push(source);
        }
        let header = header.context("no result files given")?;
        let total = header["units"].as_u64().context("the header does not say how many units the run has")? as usize;
        Ok((header, Self { sources, next: 0, total }))
    }

    /// The next unit; `None` after the last. Every unit must be there exactly once.
    pub(crate) fn next_unit(&mut self) -> Result<Option<Value>> {
        let expected = self.next;
        let source = self.sources.iter_mut().filter(|s| s.head.is_some()).min_by_key(|s| s.head.as_ref().map(|h| h.0));
        if expected == self.total {
            if let Some(source) = source {
                bail!("{} holds units past the run's {} or twice", source.path.display(), self.total);
            }
            return Ok(None);
        }
        let Some(source) = source else {
            bail!(
                "the files do not hold every unit of the run's {}: unit {expected} is missing; run the missing shard, or --resume it",
                self.total
            )
        };
        let Some((n, unit)) = source.head.take() else { unreachable!("only sources with a head are chosen") };
        if n < expected {
            bail!("unit {n} appears twice (again in {})", source.path.display());
        }
        if n > expected {
            bail!(
                "the files do not hold every unit of the run's {}: unit {expected} is missing; run the missing shard, or --resume it",
                self.total
            );
        }
        source.head = Some((n, Value::Null));
        source.advance()?;
        self.next += 1;
        Ok(Some(unit))
    }
}

/// A whole run's units read from its result files (one, or every shard's) in unit order; when
/// they are shards, copied as they pass into the run's own result file in the output folder.
pub(crate) struct JoinedUnits {
    units: Units,
    copy: Option<(BufWriter<File>, PathBuf, PathBuf)>,
}

impl JoinedUnits {
    /// Opens the result files `files` of an `analysis` run whose result file is called `name`;
    /// returns the run's header (without a shard) and its units.
    pub(crate) fn open(files: &[PathBuf], out: &Path, name: &str, analysis: &str) -> Result<(Value, Self)> {
        let joined = out.join(name);
        let copy = files != [joined.clone()];
        if copy && files.iter().any(|f| same_file(f, &joined)) {
            bail!("write the merged run into a folder that holds none of the shards (--out)");
        }
        let (header, units) = Units::open(files)?;
        if header["analysis"] != analysis {
            bail!("{} is not the result file of a {analysis} run", files[0].display());
        }
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let copy = match copy {
            false => None,
            true => {
                let part = out.join(format!("{name}.part"));
                let mut file = BufWriter::new(File::create(&part).with_context(|| format!("writing {}", part.display()))?);
                writeln!(file, "{}", serde_json::to_string(&header)?)?;
                Some((file, part, joined))
            }
        };
        Ok((header, Self { units, copy }))
    }

    /// The next unit; `None` after the last.
    pub(crate) fn next_unit(&mut self) -> Result<Option<Value>> {
        let unit = self.units.next_unit()?;
        if let (Some(unit), Some((file, _, _))) = (&unit, &mut self.copy) {
            writeln!(file, "{}", serde_json::to_string(unit)?)?;
        }
        Ok(unit)
    }

    /// After the last unit: the joined result file is complete.
    pub(crate) fn close(self) -> Result<()> {
        if let Some((mut file, part, joined)) = self.copy {
            file.flush()?;
            drop(file);
            std::fs::rename(&part, &joined).with_context(|| format!("writing {}", joined.display()))?;
        }
        Ok(())
    }
}

/// Whether two paths name one file (both existing).
fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

/// The `"analysis"` of a result file's header.
pub(crate) fn analysis_of(path: &Path) -> Result<String> {
    use std::io::BufRead;
    let file = File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let first = std::io::BufReader::new(file).lines().next().transpose()?.unwrap_or_default();
    let header: Value = serde_json::from_str(&first).with_context(|| format!("{} has no header line", path.display()))?;
    header["analysis"].as_str().map(str::to_owned).with_context(|| format!("{} does not say which analysis it holds", path.display()))
}

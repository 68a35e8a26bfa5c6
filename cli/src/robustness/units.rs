//! Result files of independent work units (a basin's cells): a header line that says which
//! run they belong to, then one JSON line per finished unit, in unit order. A run may be split
//! into shards (`--shard i/n` takes the units `u` with `u % n == i`), resumed after an
//! interruption (`--resume` keeps the finished units and computes the rest), and merged
//! (`biped robustness merge`): the merged file equals the unsplit run's, byte for byte.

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

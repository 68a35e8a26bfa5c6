//! The robots the server offers: the built-in ones and the model files of `--models`.
//!
//! A request names a robot by its model name, never by a path: the catalogue is read once at
//! start-up from the folder's own `*.toml` files (a symlink is followed only when it stays inside
//! the folder), so no request can reach a file outside it. `NAME.problem.toml` beside a model file
//! is its design problem.

use biped::{Model, Problem};
use biped_model::MODEL_FILES;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One robot on offer.
#[derive(Debug)]
pub struct Entry {
    /// The model.
    pub model: Arc<Model>,
    /// Its design problem: the built-in one, or the folder's `NAME.problem.toml`; `None` when it
    /// has none (it simulates but does not design).
    pub problem: Option<Problem>,
    /// The model file's text.
    pub source: String,
    /// `"built_in"` or `"file"`.
    pub origin: &'static str,
}

/// The robots by model name, and the files of `--models` that were left out, with why.
#[derive(Debug, Default)]
pub struct Catalogue {
    entries: BTreeMap<String, Entry>,
    /// `(file, reason)` for each file of the folder that is not on offer.
    pub skipped: Vec<(PathBuf, String)>,
}

impl Catalogue {
    /// The built-in robots, and those of `folder` when given.
    pub fn load(folder: Option<&Path>) -> std::io::Result<Self> {
        let mut catalogue = Self::default();
        for file in MODEL_FILES {
            match Model::built_in(file.name) {
                Some(Ok(model)) => {
                    let problem = Problem::built_in(model.spec()).ok();
                    catalogue.insert(model, problem, file.source.to_owned(), "built_in");
                }
                Some(Err(e)) => catalogue.skipped.push((PathBuf::from(file.path), e.to_string())),
                None => {}
            }
        }
        if let Some(folder) = folder {
            catalogue.load_folder(folder)?;
        }
        Ok(catalogue)
    }

    fn insert(&mut self, model: Model, problem: Option<Problem>, source: String, origin: &'static str) {
        let name = model.name().to_owned();
        self.entries.insert(name, Entry { model: Arc::new(model), problem, source, origin });
    }

    fn load_folder(&mut self, folder: &Path) -> std::io::Result<()> {
        let root = folder.canonicalize()?;
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&root)?.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for path in paths {
            let Some(file_name) = path.file_name().and_then(|n| n.to_str()) else { continue };
            if !file_name.ends_with(".toml") || file_name.ends_with(".problem.toml") {
                continue;
            }
            if let Err(reason) = self.load_file(&root, &path) {
                self.skipped.push((path, reason));
            }
        }
        Ok(())
    }

    fn load_file(&mut self, root: &Path, path: &Path) -> Result<(), String> {
        let inside = |p: &Path| p.canonicalize().map(|real| real.starts_with(root) && real.is_file()).unwrap_or(false);
        if !inside(path) {
            return Err("it leads outside the models folder, or is not a file".into());
        }
        let source = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
        let model = Model::from_source(&source, &path.display().to_string()).map_err(|e| e.to_string())?;
        if self.entries.contains_key(model.name()) {
            return Err(format!("its model name `{}` is taken by another robot", model.name()));
        }
        let problem_path = path.with_extension("problem.toml");
        let problem = if inside(&problem_path) {
            Some(Problem::read(model.spec(), &problem_path).map_err(|e| e.to_string())?)
        } else {
            Problem::built_in(model.spec()).ok()
        };
        self.insert(model, problem, source, "file");
        Ok(())
    }

    /// The robot named `name`.
    pub fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.get(name)
    }

    /// Every robot, by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Entry)> {
        self.entries.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// The names on offer, for error messages.
    pub fn names(&self) -> String {
        self.entries.keys().map(String::as_str).collect::<Vec<_>>().join(", ")
    }
}

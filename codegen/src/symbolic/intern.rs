//! A hash-consing interner: equal values share one `u32` handle.

use rustc_hash::FxHashMap;
use std::hash::Hash;

/// Stores each distinct value once; handles are indices in insertion order, so the
/// numbering is deterministic for a deterministic sequence of insertions.
#[derive(Debug, Clone)]
pub(crate) struct Interner<T> {
    values: Vec<T>,
    index: FxHashMap<T, u32>,
}

impl<T: Hash + Eq + Clone> Interner<T> {
    pub(crate) fn new() -> Self {
        Self { values: Vec::new(), index: FxHashMap::default() }
    }

    pub(crate) fn intern(&mut self, value: T) -> u32 {
        if let Some(&id) = self.index.get(&value) {
            return id;
        }
        let id = u32::try_from(self.values.len()).expect("more than 2^32 interned values");
        self.values.push(value.clone());
        self.index.insert(value, id);
        id
    }

    pub(crate) fn get(&self, id: u32) -> &T {
        &self.values[id as usize]
    }

    pub(crate) fn len(&self) -> usize {
        self.values.len()
    }
}

//! Errors in model files, located by file, line and column.

use std::fmt;
use std::ops::Range;

/// An error in a model file: where it is and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct SpecError {
    /// The file name as given to the parser.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
    /// What is wrong, in words.
    pub message: String,
}

/// Turns byte offsets of one source text into lines and columns.
#[derive(Debug, Clone)]
pub struct SourceMap {
    file: String,
    text: String,
}

impl SourceMap {
    /// The map of `text`, read from `file`.
    pub fn new(file: &str, text: &str) -> Self {
        Self { file: file.to_owned(), text: text.to_owned() }
    }

    /// The file name errors are reported against.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// An error at byte `offset`.
    pub fn error_at(&self, offset: usize, message: impl fmt::Display) -> SpecError {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        SpecError { file: self.file.clone(), line, column, message: message.to_string() }
    }

    /// An error at the start of `span`.
    pub fn error(&self, span: &Range<usize>, message: impl fmt::Display) -> SpecError {
        self.error_at(span.start, message)
    }
}

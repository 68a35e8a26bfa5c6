//! Model-file names from URDF names: identifiers, unique across the file.

use std::collections::HashSet;

/// Names the model file gives itself or that its expressions reserve.
const TAKEN: &[&str] = &["pi", "PI", "sin", "cos", "sqrt", "ground", "g"];

/// Rust's keywords, which a model file's names cannot be.
const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern", "false", "fn", "for", "gen", "if",
    "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "self", "Self", "static", "struct", "super",
    "trait", "true", "type", "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro", "override", "priv",
    "try", "typeof", "unsized", "virtual", "yield",
];

/// Hands out identifiers, each once.
#[derive(Debug, Default)]
pub(super) struct Names {
    used: HashSet<String>,
}

impl Names {
    /// An identifier like `wanted`: other characters become `_`, a leading digit or a keyword
    /// gains a `_`, and a name already given gains `_2`, `_3`, ...
    pub(super) fn unique(&mut self, wanted: &str) -> String {
        let mut base: String = wanted.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
        if base.is_empty() || base.starts_with(|c: char| c.is_ascii_digit()) {
            base.insert(0, '_');
        }
        if base == "_" || KEYWORDS.contains(&base.as_str()) || TAKEN.contains(&base.as_str()) {
            base.push('_');
        }
        let mut name = base.clone();
        let mut k = 2;
        while !self.used.insert(name.clone()) {
            name = format!("{base}_{k}");
            k += 1;
        }
        name
    }
}

/// A number as a TOML float: rounded to 15 significant digits (which drops the last bits of
/// noise a rotation leaves, and changes a value by at most 5e-16 of itself), zero below 1e-13.
pub(super) fn number(x: f64) -> String {
    if x.abs() < 1e-13 {
        return "0.0".to_owned();
    }
    let rounded: f64 = format!("{x:.14e}").parse().unwrap_or(x);
    format!("{rounded:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_unique_identifiers() {
        let mut names = Names::default();
        assert_eq!(names.unique("left-knee"), "left_knee");
        assert_eq!(names.unique("left_knee"), "left_knee_2");
        assert_eq!(names.unique("2nd"), "_2nd");
        assert_eq!(names.unique("type"), "type_");
        assert_eq!(names.unique("g"), "g_");
        assert_eq!(names.unique(""), "__");
    }

    #[test]
    fn numbers_lose_rotation_noise_only() {
        assert_eq!(number(0.39999999999999997), "0.4");
        assert_eq!(number(6.123233995736766e-17), "0.0");
        assert_eq!(number(-1.0), "-1.0");
        assert_eq!(number(1.0 / 3.0).parse::<f64>().map(|v| (v - 1.0 / 3.0).abs() < 1e-15), Ok(true));
    }
}

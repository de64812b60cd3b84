//! Error reporting: positioned diagnostics, and the collector validation writes into.
//!
//! Validation works on byte spans of the source; [`Report`] collects `(span, message)` pairs and
//! [`Report::into_diagnostics`] turns them into [`Diagnostic`]s with 1-based line and column
//! numbers (columns count characters, not bytes), sorted by position.

use std::fmt;

/// A byte range `start..end` of the model source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }
}

impl From<std::ops::Range<usize>> for Span {
    fn from(range: std::ops::Range<usize>) -> Span {
        Span::new(range.start, range.end)
    }
}

/// One error in a model file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file name given to [`super::parse`] or the path given to [`super::load`].
    pub file: String,
    /// 1-based line; 0 when the error has no position (the file could not be read).
    pub line: usize,
    /// 1-based column in characters; 0 when the error has no position.
    pub column: usize,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: error: {}", self.file, self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: error: {}",
                self.file, self.line, self.column, self.message
            )
        }
    }
}

/// All errors found in a model file, in source order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostics {
    pub errors: Vec<Diagnostic>,
}

impl fmt::Display for Diagnostics {
    /// One `file:line:col: error: message` per line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, error) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{error}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

/// Byte offset to line/column conversion for one source text.
pub struct LineIndex<'a> {
    source: &'a str,
    /// Byte offset of the start of each line.
    line_starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    /// Indexes the line starts of `source`.
    pub fn new(source: &'a str) -> LineIndex<'a> {
        let mut line_starts = vec![0];
        line_starts.extend(source.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex {
            source,
            line_starts,
        }
    }

    /// 1-based line and character column of byte `offset` (clamped to the source).
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.source.len());
        while !self.source.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_starts.partition_point(|&start| start <= offset) - 1;
        let column = self.source[self.line_starts[line]..offset].chars().count();
        (line + 1, column + 1)
    }

    /// 1-based line of byte `offset`.
    pub fn line(&self, offset: usize) -> usize {
        self.line_column(offset).0
    }
}

/// Collector of errors found while validating one source.
#[derive(Default)]
pub struct Report {
    errors: Vec<(Span, String)>,
}

impl Report {
    /// Records an error at `span`.
    pub fn error(&mut self, span: Span, message: impl Into<String>) {
        self.errors.push((span, message.into()));
    }

    /// Whether no error has been recorded.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// Positioned diagnostics in source order (errors at the same place keep their order).
    pub fn into_diagnostics(self, file: &str, lines: &LineIndex) -> Diagnostics {
        let mut errors = self.errors;
        errors.sort_by_key(|(span, _)| span.start);
        Diagnostics {
            errors: errors
                .into_iter()
                .map(|(span, message)| {
                    let (line, column) = lines.line_column(span.start);
                    Diagnostic {
                        file: file.to_string(),
                        line,
                        column,
                        message,
                    }
                })
                .collect(),
        }
    }
}

/// The name in `candidates` closest to `name`, if its edit distance is at most a third of
/// the length of `name` (at least 1), for "did you mean" hints.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|candidate| (edit_distance(name, candidate), candidate))
        .filter(|&(distance, _)| distance <= limit)
        .min_by_key(|&(distance, _)| distance)
        .map(|(_, candidate)| candidate)
}

/// Edit distance between two strings in characters, counting an insertion, a deletion, a
/// substitution or a swap of two adjacent characters as one edit (optimal string alignment).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    // d[i][j]: distance between the first i characters of a and the first j of b.
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    d[0] = (0..=b.len()).collect();
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// "did you mean `x`? " for the closest candidate, or nothing.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    match closest(name, candidates) {
        Some(candidate) => format!("did you mean `{candidate}`? "),
        None => String::new(),
    }
}

/// `a, b, c` with each name in backticks, or `none` for an empty list.
pub fn list<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let names: Vec<String> = names.into_iter().map(|n| format!("`{n}`")).collect();
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based_and_count_characters() {
        let lines = LineIndex::new("ab\nµx = 1\n");
        assert_eq!(lines.line_column(0), (1, 1));
        assert_eq!(lines.line_column(1), (1, 2));
        assert_eq!(lines.line_column(3), (2, 1));
        // `µ` is two bytes: `x` is byte 5 but character column 2.
        assert_eq!(lines.line_column(5), (2, 2));
        assert_eq!(lines.line_column(100), (3, 1));
    }

    #[test]
    fn edit_distance_counts_insertions_deletions_substitutions() {
        assert_eq!(edit_distance("mass", "masss"), 1);
        assert_eq!(edit_distance("thigh", "thign"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("shnak", "shank"), 1);
        assert_eq!(closest("thig", ["pelvis", "thigh", "shank"]), Some("thigh"));
        assert_eq!(closest("foot", ["pelvis", "thigh"]), None);
    }
}

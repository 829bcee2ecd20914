//! Located errors and the helpers that make their messages useful.

use super::ast::Loc;

/// An error in a spec file, at a 1-based line and column.
///
/// Displays as `file:line:col: message`; the message says what was found and
/// what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{col}: {message}")]
pub struct SpecError {
    /// File name as given to [`super::parse`] or [`super::load`].
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub col: usize,
    /// What was found and what was expected.
    pub message: String,
}

impl SpecError {
    /// Creates an error at `loc` in `file`.
    pub fn new(file: &str, loc: Loc, message: impl Into<String>) -> Self {
        SpecError {
            file: file.to_string(),
            line: loc.line,
            col: loc.col,
            message: message.into(),
        }
    }

    /// The location of the error.
    pub fn loc(&self) -> Loc {
        Loc {
            line: self.line,
            col: self.col,
        }
    }
}

/// The source text with a line index, to turn byte offsets into locations.
pub(crate) struct Source<'a> {
    pub text: &'a str,
    pub file: &'a str,
    line_starts: Vec<usize>,
}

impl<'a> Source<'a> {
    pub fn new(text: &'a str, file: &'a str) -> Self {
        let mut line_starts = vec![0];
        for (i, b) in text.bytes().enumerate() {
            if b == b'\n' {
                line_starts.push(i + 1);
            }
        }
        Source {
            text,
            file,
            line_starts,
        }
    }

    /// The location of byte offset `offset` (clamped into the text).
    pub fn loc(&self, offset: usize) -> Loc {
        let mut offset = offset.min(self.text.len());
        while offset > 0 && !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= offset);
        let start = self.line_starts[line.saturating_sub(1)];
        let col = self.text[start..offset].chars().count() + 1;
        Loc {
            line: line.max(1),
            col,
        }
    }

    pub fn err(&self, loc: Loc, message: impl Into<String>) -> SpecError {
        SpecError::new(self.file, loc, message)
    }
}

/// Edit distance (optimal string alignment: insertions, deletions,
/// substitutions and transpositions of neighbours all cost 1).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for j in 0..=m {
        d[0][j] = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[n][m]
}

/// The candidate closest to `word`, if it is close enough to be a likely typo
/// (also trying `word` as a singular: `bodies` -> `body`).
pub(crate) fn closest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    if word.chars().count() > 64 {
        return None;
    }
    let singular = if let Some(stem) = word.strip_suffix("ies") {
        Some(format!("{stem}y"))
    } else {
        word.strip_suffix('s').map(str::to_string)
    };
    let mut best: Option<(usize, &str)> = None;
    for &c in candidates {
        if c == word || c.chars().count() > 64 {
            continue;
        }
        let d = if c.eq_ignore_ascii_case(word)
            || singular
                .as_deref()
                .is_some_and(|s| s.eq_ignore_ascii_case(c))
        {
            0
        } else {
            let len = word.chars().count();
            let limit = if len < 2 { 0 } else { (len / 3).max(1) };
            let d = edit_distance(word, c);
            if d > limit {
                continue;
            }
            d
        };
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `` `a`, `b`, `c` `` with at most `max` names and "and N more".
pub(crate) fn list_names(names: &[&str], max: usize) -> String {
    if names.is_empty() {
        return "none".to_string();
    }
    let mut s = names
        .iter()
        .take(max)
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > max {
        s.push_str(&format!(" and {} more", names.len() - max));
    }
    s
}

/// " (did you mean `x`?)" or " (known WHAT: a, b, ...)".
pub(crate) fn hint(word: &str, what: &str, candidates: &[&str]) -> String {
    match closest(word, candidates) {
        Some(c) => format!(" (did you mean `{c}`?)"),
        None if candidates.is_empty() => format!(" (there are no {what})"),
        None => format!(" (known {what}: {})", list_names(candidates, 10)),
    }
}

/// A short, printable excerpt of user text for messages.
pub(crate) fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    out.escape_debug().to_string()
}

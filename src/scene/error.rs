//! `SceneError`: one error type for everything the scene module can reject.
//!
//! Every error names the file it came from and, where the input gives one, the
//! place in it: a line (and column) for text the parsers saw, or the dotted
//! parameter path (`objects[2].material`) for values that parsed but make no
//! sense. A person reading `scenes/x.toml:12:5: objects[1]: unknown field ...`
//! can jump straight to the typo, which is why positions are carried as data
//! and not baked into free text.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error from loading a scene, a mesh or a material library.
///
/// Displayed as `file[:line[:column]]: [parameter: ]message`.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The file the error is about (as the caller spelled it).
    pub file: PathBuf,
    /// 1-based line in `file`, where known.
    pub line: Option<usize>,
    /// 1-based column (in characters) in `line`, where known.
    pub column: Option<usize>,
    /// The scene parameter at fault, e.g. `width` or `objects[0].mesh`.
    pub parameter: Option<String>,
    /// What is wrong, in words.
    pub message: String,
}

impl SceneError {
    /// An error about a whole file.
    pub fn new(file: impl AsRef<Path>, message: impl Into<String>) -> Self {
        SceneError {
            file: file.as_ref().to_path_buf(),
            line: None,
            column: None,
            parameter: None,
            message: message.into(),
        }
    }

    /// An error at a 1-based line of `file`.
    pub fn at_line(file: impl AsRef<Path>, line: usize, message: impl Into<String>) -> Self {
        SceneError {
            line: Some(line),
            ..SceneError::new(file, message)
        }
    }

    /// An error about a named parameter of a scene file.
    pub fn param(
        file: impl AsRef<Path>,
        parameter: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError {
            parameter: Some(parameter.into()),
            ..SceneError::new(file, message)
        }
    }

    /// Attach the line and column of byte `offset` in `text` (the contents of `file`).
    pub fn with_offset(mut self, text: &str, offset: usize) -> Self {
        let (line, column) = line_column(text, offset);
        self.line = Some(line);
        self.column = Some(column);
        self
    }

    /// Convert a TOML parse or schema error, turning its byte span into line:column.
    /// Where the span is a value (`key = <value>`), the key becomes the parameter, as
    /// serde's messages (`invalid length 4, expected an array of 3 numbers`) do not
    /// name it.
    pub fn from_toml(file: impl AsRef<Path>, text: &str, err: &toml::de::Error) -> Self {
        let mut e = SceneError::new(file, err.message().trim_end().to_string());
        if let Some(span) = err.span() {
            // Not where the message already starts with it ("scale must be ...").
            e.parameter =
                key_before(text, span.start).filter(|k| !e.message.starts_with(k.as_str()));
            e = e.with_offset(text, span.start);
        }
        e
    }
}

/// The key of a `key = value` whose value starts at byte `offset` of `text`, or whose
/// array value holds it (`key = [0, 1, "x"]`), if that is on one line.
fn key_before(text: &str, offset: usize) -> Option<String> {
    let before = text.get(..offset)?;
    let line = &before[before.rfind('\n').map_or(0, |i| i + 1)..];
    let eq = line.rfind('=')?;
    let value = line[eq + 1..].trim_start();
    if !(value.is_empty() || value.starts_with('[')) {
        return None;
    }
    let rest = line[..eq].trim_end();
    let start = rest
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let key = &rest[start..];
    (!key.is_empty()).then(|| key.to_string())
}

/// 1-based (line, column) of byte `offset` in `text`; column counts characters.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(p) = &self.parameter {
            write!(f, "{p}: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for SceneError {}

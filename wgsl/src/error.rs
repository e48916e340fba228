//! Errors, each at its place in the WGSL source where it has one.

use std::fmt;

/// A place in a WGSL source: 1-based line and column (in characters), and the text of
/// that line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: u32,
    /// 1-based column, in characters.
    pub column: u32,
    /// The source line, without its newline.
    pub text: String,
}

impl Location {
    /// The location of a naga span in `source`, `None` for an undefined span.
    pub(crate) fn of(span: naga::Span, source: &str) -> Option<Location> {
        if !span.is_defined() {
            return None;
        }
        let l = span.location(source);
        let text = source.lines().nth(l.line_number as usize - 1).unwrap_or("");
        Some(Location {
            line: l.line_number,
            column: l.line_position,
            text: text.to_string(),
        })
    }
}

/// What went wrong loading or running a WGSL shader.
#[derive(Clone, Debug, PartialEq)]
pub enum WgslError {
    /// The source is not WGSL (naga's parser).
    Parse {
        /// The file name the host gave.
        file: String,
        /// Where, if naga says.
        at: Option<Location>,
        /// naga's message.
        message: String,
    },
    /// The source parses but is not a valid module (naga's validator).
    Validation {
        /// The file name the host gave.
        file: String,
        /// Where, if naga says.
        at: Option<Location>,
        /// naga's message, with its chain of causes.
        message: String,
    },
    /// The shader uses something the executor does not run.
    Unsupported {
        /// The file name the host gave.
        file: String,
        /// Where it is used, if the IR keeps a span.
        at: Option<Location>,
        /// The feature, by name.
        feature: String,
    },
    /// The shader's interface and the host's bindings or options do not fit.
    Interface {
        /// The file name the host gave.
        file: String,
        /// What does not fit.
        message: String,
    },
    /// A loop ran past the iteration budget (an endless loop, or a budget too small).
    IterationBudget {
        /// The file name the host gave.
        file: String,
        /// The loop that was running.
        at: Option<Location>,
        /// The budget, in loop iterations per quad.
        budget: u64,
    },
}

impl WgslError {
    /// The source location the error points at, if any.
    pub fn location(&self) -> Option<&Location> {
        match self {
            WgslError::Parse { at, .. }
            | WgslError::Validation { at, .. }
            | WgslError::Unsupported { at, .. }
            | WgslError::IterationBudget { at, .. } => at.as_ref(),
            WgslError::Interface { .. } => None,
        }
    }
}

fn head(f: &mut fmt::Formatter<'_>, file: &str, at: &Option<Location>) -> fmt::Result {
    match at {
        Some(l) => write!(f, "{file}:{}:{}: ", l.line, l.column),
        None => write!(f, "{file}: "),
    }
}

fn tail(f: &mut fmt::Formatter<'_>, at: &Option<Location>) -> fmt::Result {
    if let Some(l) = at {
        let pad = " ".repeat(l.line.to_string().len());
        let caret = " ".repeat(l.column.saturating_sub(1) as usize);
        write!(f, "\n{} | {}\n{pad} | {caret}^", l.line, l.text)?;
    }
    Ok(())
}

impl fmt::Display for WgslError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WgslError::Parse { file, at, message } => {
                head(f, file, at)?;
                write!(f, "WGSL parse error: {message}")?;
                tail(f, at)
            }
            WgslError::Validation { file, at, message } => {
                head(f, file, at)?;
                write!(f, "WGSL validation error: {message}")?;
                tail(f, at)
            }
            WgslError::Unsupported { file, at, feature } => {
                head(f, file, at)?;
                write!(f, "not supported by the WGSL executor: {feature}")?;
                tail(f, at)
            }
            WgslError::Interface { file, message } => write!(f, "{file}: {message}"),
            WgslError::IterationBudget { file, at, budget } => {
                head(f, file, at)?;
                write!(
                    f,
                    "loop stopped after the iteration budget of {budget} iterations per quad"
                )?;
                tail(f, at)
            }
        }
    }
}

impl std::error::Error for WgslError {}

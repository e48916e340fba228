//! The library's errors. Each message names the file (and line, where there is one) or
//! the parameter at fault, so the CLI can print it as it is.

use std::path::PathBuf;

/// Anything that can go wrong between a scene file and an image on disk.
#[derive(Debug)]
pub enum Error {
    /// A scene or mesh file could not be loaded.
    Scene(crate::scene::SceneError),
    /// A texture could not be loaded.
    Texture(crate::texture::TextureError),
    /// A parameter (CLI option or API argument) is out of range or malformed.
    Parameter {
        /// The option, field or argument at fault.
        name: String,
        /// What is wrong with it.
        message: String,
    },
    /// A draw call was malformed.
    Draw(crate::raster::DrawError),
    /// An output file could not be written.
    Write {
        /// The file that could not be written.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Scene(e) => write!(f, "{e}"),
            Error::Texture(e) => write!(f, "{e}"),
            Error::Parameter { name, message } => write!(f, "{name}: {message}"),
            Error::Draw(e) => write!(f, "draw: {e}"),
            Error::Write { path, message } => {
                write!(f, "{}: cannot write: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for Error {}

impl From<crate::scene::SceneError> for Error {
    fn from(e: crate::scene::SceneError) -> Self {
        Error::Scene(e)
    }
}
impl From<crate::texture::TextureError> for Error {
    fn from(e: crate::texture::TextureError) -> Self {
        Error::Texture(e)
    }
}
impl From<crate::target::SizeError> for Error {
    fn from(e: crate::target::SizeError) -> Self {
        parameter(e.name, e.message)
    }
}

impl From<crate::raster::DrawError> for Error {
    fn from(e: crate::raster::DrawError) -> Self {
        Error::Draw(e)
    }
}

impl Error {
    /// A parameter error: `name` (the option, field or argument at fault) and what is
    /// wrong with it.
    ///
    /// ```
    /// let e = quadraster::Error::parameter("exposure", "must be positive");
    /// assert_eq!(e.to_string(), "exposure: must be positive");
    /// ```
    pub fn parameter(name: &str, message: impl Into<String>) -> Error {
        parameter(name, message)
    }
}

/// Shorthand for a parameter error.
pub(crate) fn parameter(name: &str, message: impl Into<String>) -> Error {
    Error::Parameter {
        name: name.to_string(),
        message: message.into(),
    }
}

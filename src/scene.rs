//! Scene files (`scenes/*.toml`): everything a run needs, read once and validated up front.
//!
//! Unknown keys, missing required keys and out-of-range values are rejected with a
//! [`SceneError`] that names the file, the key and the line. The format is documented in the
//! README ("Scene files").

pub mod chain;
mod keys;
mod overrides;
mod spec;
pub mod urdf_check;
mod validate;

pub use overrides::{BadOverride, KeyOverride};
pub use spec::*;
pub use validate::{ARUCO_DICTIONARIES, Invalid, iota_lower_below_upper, positive};

use std::path::{Path, PathBuf};

/// A scene file (or a sweep file, read the same way) that cannot be used, with where the
/// problem is.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read at all.
    #[error("{file}: cannot read the file")]
    Read {
        /// The scene file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key, lacks a required key or has a value of the
    /// wrong type.
    #[error("{file}:{line}: {}{message}", key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
    Syntax {
        /// The scene file.
        file: PathBuf,
        /// 1-based line of the offending text.
        line: usize,
        /// Dotted path of the key the offending text belongs to, when there is one.
        key: Option<String>,
        /// The parser's explanation.
        message: String,
    },
    /// A key set on the command line (`--set`) cannot be used in the scene.
    #[error("{file} with {set}: {message}")]
    Override {
        /// The scene file.
        file: PathBuf,
        /// The `--set` arguments, as given.
        set: String,
        /// What is wrong, with the key.
        message: String,
    },
    /// A value is well-formed but out of its allowed range.
    #[error("{file}:{line}: key `{key}`: {message}")]
    Invalid {
        /// The scene file.
        file: PathBuf,
        /// Dotted path of the key, e.g. `ibvs.k_p` or `occluders[0].windows`.
        key: String,
        /// 1-based line of the key (0 when the key is absent and was defaulted).
        line: usize,
        /// What is wrong with it.
        message: String,
    },
}

/// Read, parse and validate a scene file. Relative paths inside it (URDF, demonstration) are
/// resolved against the scene file's folder.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// [`load`] with keys set on top of the file (`run --set`): the file is checked as it is, then
/// with the keys set; an error of the second check names the `--set` arguments and the key.
pub fn load_with(path: &Path, overrides: &[KeyOverride]) -> Result<Scene, SceneError> {
    let scene = load(path)?;
    if overrides.is_empty() {
        return Ok(scene);
    }
    let set = overrides
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(" ");
    let refused = |message: String| SceneError::Override {
        file: path.to_path_buf(),
        set: set.clone(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| refused(e.to_string()))?;
    for over in overrides {
        overrides::set(&mut table, over).map_err(&refused)?;
    }
    let scene: Scene = table
        .try_into()
        .map_err(|e: toml::de::Error| refused(e.message().trim().to_owned()))?;
    scene
        .validate()
        .map_err(|invalid| refused(format!("key `{}`: {}", invalid.key, invalid.message)))?;
    checked_against_urdf(scene, path, "")
}

/// Parse and validate scene text; `path` names the file in errors and anchors relative paths.
/// The `[robot]` keys are checked against the URDF they name (its chain to the camera, the
/// joint count and limits of `initial_q`).
pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let scene: Scene = parse_toml(text, path, Scene::validate)?;
    checked_against_urdf(scene, path, text)
}

/// The scene with its relative paths resolved against its file's folder, once its `[robot]`
/// keys agree with the URDF they name (`text` locates the key's line, when there is one).
fn checked_against_urdf(mut scene: Scene, path: &Path, text: &str) -> Result<Scene, SceneError> {
    scene.resolve_paths(path.parent().unwrap_or(Path::new(".")));
    chain::read(&scene.robot).map_err(|error| SceneError::Invalid {
        file: path.to_path_buf(),
        line: keys::line_of_key(text, error.key()),
        key: error.key().to_owned(),
        message: error.to_string(),
    })?;
    Ok(scene)
}

/// Read a TOML file into `T` and check it with `validate`; errors name the file, the key and
/// the line (scene and sweep files).
pub(crate) fn load_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    validate: impl Fn(&T) -> Result<(), Invalid>,
) -> Result<T, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    parse_toml(&text, path, validate)
}

fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    validate: impl Fn(&T) -> Result<(), Invalid>,
) -> Result<T, SceneError> {
    let value: T = toml::from_str(text).map_err(|error| SceneError::Syntax {
        file: path.to_path_buf(),
        line: error
            .span()
            .map_or(0, |span| keys::line_of_offset(text, span.start)),
        key: error
            .span()
            .and_then(|span| keys::key_at_offset(text, span.start)),
        message: error.message().trim().to_owned(),
    })?;
    validate(&value).map_err(|invalid| SceneError::Invalid {
        file: path.to_path_buf(),
        line: keys::line_of_key(text, &invalid.key),
        key: invalid.key,
        message: invalid.message,
    })?;
    Ok(value)
}

#[cfg(test)]
mod tests;

//! What a sweep writes: `runs.csv` (a row per run and contender), `paths.csv` (the camera's
//! path of each), and from those the findings ([`super::findings`]). `sweep-merge` reads the
//! CSVs of several shards back and writes the same outputs. Both files are read and written
//! with the `csv` crate and serde, by their header's column names.

use super::figures;
use super::findings::{recording, summary_markdown};
use super::rows::{
    Layout, Row, line_of, parse_path, path_record, paths_header, row_record, runs_header,
};
use crate::scene::{self, KeyOverride, Scene};
use std::path::{Path, PathBuf};

/// An output that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written or read.
    #[error("{file}: cannot write or read it")]
    Io {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A CSV could not be written or read as CSV.
    #[error("{file}: not CSV")]
    Csv {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: csv::Error,
    },
    /// A CSV of a shard is not what a sweep writes.
    #[error("{file}:{line}: {message}")]
    Format {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A recording could not be written.
    #[error("{file}: cannot write the recording")]
    Recording {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The base scene named in `meta.json` cannot be loaded.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
}

/// Map an I/O error on `file`.
pub fn io(file: &Path) -> impl FnOnce(std::io::Error) -> OutputError + use<> {
    let file = file.to_path_buf();
    move |source| OutputError::Io { file, source }
}

/// Map an error writing the recording `file`.
pub fn recording_error<E: std::error::Error + Send + Sync + 'static>(
    file: &Path,
) -> impl FnOnce(E) -> OutputError + use<E> {
    let file = file.to_path_buf();
    move |e| OutputError::Recording {
        file,
        source: Box::new(e),
    }
}

/// CSV text of `records` after `header` (none when empty).
pub fn csv_text<T: serde::Serialize>(
    header: &[String],
    records: impl IntoIterator<Item = T>,
) -> Result<String, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_writer(Vec::new());
    if !header.is_empty() {
        writer.write_record(header)?;
    }
    for record in records {
        writer.serialize(record)?;
    }
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Write `runs.csv` and `paths.csv`.
pub fn write_rows(
    out: &Path,
    columns: &[String],
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let csv_error = |name: &str| {
        let file = out.join(name);
        move |source| OutputError::Csv { file, source }
    };
    let runs = csv_text(&runs_header(columns), rows.iter().map(row_record))
        .map_err(csv_error("runs.csv"))?;
    let path_text = csv_text(
        &paths_header(),
        rows.iter()
            .zip(paths)
            .map(|(row, path)| path_record(row, path)),
    )
    .map_err(csv_error("paths.csv"))?;
    for (name, text) in [("runs.csv", runs), ("paths.csv", path_text)] {
        write_whole(&out.join(name), &text)?;
    }
    Ok(())
}

/// Write `file` so that a kill leaves either the old file or the whole new one: the text goes
/// to a temporary file beside it, which is then renamed over it.
pub fn write_whole(file: &Path, text: &str) -> Result<(), OutputError> {
    let mut temporary = file.as_os_str().to_owned();
    temporary.push(".partial");
    let temporary = PathBuf::from(temporary);
    std::fs::write(&temporary, text).map_err(io(&temporary))?;
    std::fs::rename(&temporary, file).map_err(io(file))
}

/// A CSV reader of `file`'s text.
fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes())
}

/// Read `runs.csv` and `paths.csv` back from a sweep's (or a shard's) folder: the column names,
/// the rows and their paths.
#[allow(clippy::type_complexity)]
pub fn read_rows(dir: &Path) -> Result<(Vec<String>, Vec<Row>, Vec<Vec<[f32; 3]>>), OutputError> {
    let file = dir.join("runs.csv");
    let text = std::fs::read_to_string(&file).map_err(io(&file))?;
    let bad = |line: usize, message: String| OutputError::Format {
        file: file.clone(),
        line,
        message,
    };
    let mut csv = reader(&text);
    let header = csv
        .headers()
        .map_err(|e| bad(line_of(e.position()), e.to_string()))?
        .clone();
    let layout = Layout::of(&header).map_err(|m| bad(1, m))?;
    let mut rows = Vec::new();
    for record in csv.records() {
        let record = record.map_err(|e| bad(line_of(e.position()), e.to_string()))?;
        let line = line_of(record.position());
        rows.push(layout.row(&record).map_err(|m| bad(line, m))?);
    }
    let paths = read_paths(dir, &rows)?;
    Ok((layout.columns, rows, paths))
}

/// `paths.csv`: one line per row of `runs.csv`, in the same order.
fn read_paths(dir: &Path, rows: &[Row]) -> Result<Vec<Vec<[f32; 3]>>, OutputError> {
    let file = dir.join("paths.csv");
    let text = std::fs::read_to_string(&file).map_err(io(&file))?;
    let bad = |line: usize, message: String| OutputError::Format {
        file: file.clone(),
        line,
        message,
    };
    let mut csv = reader(&text);
    let header = csv
        .headers()
        .map_err(|e| bad(line_of(e.position()), e.to_string()))?
        .clone();
    let records = csv
        .into_records()
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(line_of(e.position()), e.to_string()))?;
    if records.len() != rows.len() {
        return Err(bad(
            1,
            format!(
                "{} paths for the {} rows of runs.csv",
                records.len(),
                rows.len()
            ),
        ));
    }
    records
        .iter()
        .zip(rows)
        .map(|(record, row)| {
            parse_path(record, Some(&header), row).map_err(|m| bad(line_of(record.position()), m))
        })
        .collect()
}

/// Write `summary.md`, the figures and `sweep.rrd` from the folder's `runs.csv` and `paths.csv`.
pub fn finish(out: &Path, base: &Scene) -> Result<(), OutputError> {
    let (columns, rows, paths) = read_rows(out)?;
    write_whole(&out.join("summary.md"), &summary_markdown(&rows))?;
    figures::success(out, &columns, &rows)?;
    figures::paths(out, base, &rows, &paths)?;
    recording(out, base, &rows, &paths)
}

/// The file naming the sweep's base scene, for `sweep-merge`.
const BASE_SCENE: &str = "scene.txt";

/// Remember the sweep's base scene in `out`: its path, then a line per key the sweep sets in it.
pub fn write_base_scene(out: &Path, scene: &Path, set: &[KeyOverride]) -> Result<(), OutputError> {
    let absolute = std::fs::canonicalize(scene).map_err(io(scene))?;
    let mut text = absolute.display().to_string();
    for key in set {
        text.push_str(&format!("\n{}={}", key.key, key.value));
    }
    write_whole(&out.join(BASE_SCENE), &text)
}

/// The base scene `out`'s [`write_base_scene`] named: its path and the keys set in it.
fn read_base_scene(out: &Path) -> Result<(PathBuf, Vec<KeyOverride>), OutputError> {
    let file = out.join(BASE_SCENE);
    let text = std::fs::read_to_string(&file).map_err(io(&file))?;
    let mut lines = text.lines();
    let scene = PathBuf::from(lines.next().unwrap_or_default().trim());
    let set = lines
        .enumerate()
        .map(|(k, line)| {
            line.parse()
                .map_err(|e: scene::BadOverride| OutputError::Format {
                    file: file.clone(),
                    line: k + 2,
                    message: e.to_string(),
                })
        })
        .collect::<Result<_, _>>()?;
    Ok((scene, set))
}

/// `sweep-merge`: concatenate the shards' rows (in run order) into `out` and write the same
/// outputs as an unsharded sweep.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<Row>, OutputError> {
    let Some(first) = dirs.first() else {
        return Ok(Vec::new());
    };
    let (base, set) = read_base_scene(first)?;
    let identity = super::journal::Identity::read(first)?;
    let mut all: Vec<(Row, Vec<[f32; 3]>)> = Vec::new();
    let mut header: Option<Vec<String>> = None;
    for dir in dirs {
        let other = super::journal::Identity::read(dir)?;
        if let Some(difference) = identity.difference(&other, true) {
            return Err(OutputError::Format {
                file: dir.join("sweep.json"),
                line: 1,
                message: format!(
                    "a shard of another sweep than {}'s ({difference})",
                    first.display()
                ),
            });
        }
        let (columns, rows, paths) = read_rows(dir)?;
        if header.as_ref().is_some_and(|h| *h != columns) {
            return Err(OutputError::Format {
                file: dir.join("runs.csv"),
                line: 1,
                message: "its columns differ from the first shard's".into(),
            });
        }
        header = Some(columns);
        all.extend(rows.into_iter().zip(paths));
        let failures = dir.join("failures");
        if let Ok(entries) = std::fs::read_dir(&failures) {
            let target = out.join("failures");
            std::fs::create_dir_all(&target).map_err(io(&target))?;
            for entry in entries.flatten() {
                let to = target.join(entry.file_name());
                std::fs::copy(entry.path(), &to).map_err(io(&to))?;
            }
        }
    }
    // Stable: a run's rows stay in the sweep file's contender order.
    all.sort_by_key(|(r, _)| r.run);
    let (rows, paths): (Vec<Row>, Vec<Vec<[f32; 3]>>) = all.into_iter().unzip();
    std::fs::create_dir_all(out).map_err(io(out))?;
    write_rows(out, &header.unwrap_or_default(), &rows, &paths)?;
    write_base_scene(out, &base, &set)?;
    let scene = scene::load_with(&base, &set)?;
    finish(out, &scene)?;
    Ok(rows)
}

//! The record of a sweep while it runs, so that a killed sweep resumes where it stopped
//! (`sweep --resume`) and shards of different sweeps are not merged: `sweep.json` names the
//! sweep (its file's contents, seed, runs, shard and the code's version), `journal.csv` holds
//! `runs.csv`'s header, then every finished run whole: its rows (`R` and the fields of
//! `runs.csv`), its paths (`P` and those of `paths.csv`), then an end mark (`E` and the run's
//! index). A kill can tear only the last run's block, which a resume drops.

use super::outputs::{self, OutputError, csv_text, io};
use super::rows::{Layout, Row, line_of, parse_path, path_record, row_record};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

const IDENTITY: &str = "sweep.json";
const JOURNAL: &str = "journal.csv";

/// What makes two sweeps the same sweep.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Identity {
    /// The sweep file as given (for messages).
    pub sweep_file: String,
    /// FNV-1a hash of the sweep file's bytes.
    pub sweep_hash: String,
    /// The sampler's seed.
    pub seed: u64,
    /// Runs in the whole sweep.
    pub runs: usize,
    /// `(i, n)`: this folder holds the runs k with k mod n = i.
    pub shard: (usize, usize),
    /// The dmp-ibvs version that ran it.
    pub version: String,
}

fn fnv1a(bytes: &[u8]) -> String {
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{hash:016x}")
}

impl Identity {
    /// The identity of the sweep file at `path` run with `seed`, `runs` and `shard`.
    pub fn new(
        path: &Path,
        seed: u64,
        runs: usize,
        shard: (usize, usize),
    ) -> Result<Self, OutputError> {
        let bytes = std::fs::read(path).map_err(io(path))?;
        Ok(Self {
            sweep_file: path.display().to_string(),
            sweep_hash: fnv1a(&bytes),
            seed,
            runs,
            shard,
            version: env!("CARGO_PKG_VERSION").to_owned(),
        })
    }

    /// Read a folder's identity.
    pub fn read(dir: &Path) -> Result<Self, OutputError> {
        let file = dir.join(IDENTITY);
        let text = std::fs::read_to_string(&file).map_err(io(&file))?;
        serde_json::from_str(&text).map_err(|e| OutputError::Format {
            file,
            line: e.line(),
            message: e.to_string(),
        })
    }

    /// The first field in which `other` is another sweep (the shard index aside when
    /// `any_shard`), as `name: ours against theirs`.
    pub fn difference(&self, other: &Self, any_shard: bool) -> Option<String> {
        let pair =
            |name: &str, a: String, b: String| (a != b).then(|| format!("{name}: {a} against {b}"));
        pair(
            "sweep file contents (FNV-1a)",
            self.sweep_hash.clone(),
            other.sweep_hash.clone(),
        )
        .or_else(|| pair("seed", self.seed.to_string(), other.seed.to_string()))
        .or_else(|| pair("runs", self.runs.to_string(), other.runs.to_string()))
        .or_else(|| {
            pair(
                "shard count",
                self.shard.1.to_string(),
                other.shard.1.to_string(),
            )
        })
        .or_else(|| {
            let (a, b) = (self.shard.0.to_string(), other.shard.0.to_string());
            if any_shard { None } else { pair("shard", a, b) }
        })
        .or_else(|| {
            pair(
                "dmp-ibvs version",
                self.version.clone(),
                other.version.clone(),
            )
        })
    }
}

/// The journal of a running sweep: each finished run is appended whole.
pub struct Journal {
    file: PathBuf,
    writer: Mutex<std::fs::File>,
}

/// A finished run: its rows (one per contender) and their camera paths.
pub type Finished = Vec<(Row, Vec<[f32; 3]>)>;

/// Open the journal in `out` for the sweep `identity` whose `runs.csv` has `header`. With
/// `resume`, the runs an earlier start finished are returned (and must belong to the same
/// sweep); without it the journal starts empty.
pub fn open(
    out: &Path,
    identity: &Identity,
    header: &[String],
    contenders: usize,
    resume: bool,
) -> Result<(Journal, Vec<Finished>), OutputError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let file = out.join(JOURNAL);
    let mut finished = Vec::new();
    if resume && out.join(IDENTITY).is_file() {
        let earlier = Identity::read(out)?;
        if let Some(difference) = identity.difference(&earlier, false) {
            return Err(OutputError::Format {
                file: out.join(IDENTITY),
                line: 1,
                message: format!("--resume: the folder holds another sweep ({difference})"),
            });
        }
        finished = read(&file, header, contenders)?;
    }
    outputs::write_whole(
        &out.join(IDENTITY),
        &serde_json::to_string_pretty(identity).map_err(|e| OutputError::Format {
            file: out.join(IDENTITY),
            line: 0,
            message: e.to_string(),
        })?,
    )?;
    let csv_error = |source| OutputError::Csv {
        file: file.clone(),
        source,
    };
    let mut text = csv_text(header, std::iter::empty::<()>()).map_err(csv_error)?;
    for run in &finished {
        text.push_str(&block(run).map_err(csv_error)?);
    }
    outputs::write_whole(&file, &text)?;
    let writer = std::fs::OpenOptions::new()
        .append(true)
        .open(&file)
        .map_err(io(&file))?;
    Ok((
        Journal {
            file,
            writer: Mutex::new(writer),
        },
        finished,
    ))
}

/// A run's block: `R` + its rows, `P` + its paths, `E` + its index.
fn block(run: &Finished) -> Result<String, csv::Error> {
    let rows = run.iter().map(|(row, _)| ("R", row_record(row)));
    let mut text = csv_text(&[], rows)?;
    let paths = run.iter().map(|(row, path)| ("P", path_record(row, path)));
    text.push_str(&csv_text(&[], paths)?);
    let index = run.first().map_or(0, |(row, _)| row.run);
    text.push_str(&csv_text(&[], [("E", index)])?);
    Ok(text)
}

/// The whole blocks of a journal; a torn last block is dropped.
fn read(file: &Path, header: &[String], contenders: usize) -> Result<Vec<Finished>, OutputError> {
    let Ok(text) = std::fs::read_to_string(file) else {
        return Ok(Vec::new());
    };
    let bad = |line: usize, message: String| OutputError::Format {
        file: file.to_path_buf(),
        line,
        message,
    };
    // A torn last line is not a record: only whole lines are read.
    let whole = &text[..text.rfind('\n').map_or(0, |end| end + 1)];
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(whole.as_bytes());
    let mut records = csv.records();
    let first = match records.next() {
        // Killed while the header was written, or before: nothing had run.
        None => return Ok(Vec::new()),
        Some(first) => first.map_err(|e| bad(line_of(e.position()), e.to_string()))?,
    };
    if first.iter().ne(header.iter().map(String::as_str)) {
        return Err(bad(
            1,
            "its header is another sweep's runs.csv header".into(),
        ));
    }
    let layout = Layout::of(&first).map_err(|m| bad(1, m))?;
    let (mut finished, mut rows, mut paths) = (Vec::new(), Vec::new(), Vec::new());
    for record in records {
        let record = record.map_err(|e| bad(line_of(e.position()), e.to_string()))?;
        let n = line_of(record.position());
        let rest: csv::StringRecord = record.iter().skip(1).collect();
        match record.get(0) {
            Some("R") => rows.push(layout.row(&rest).map_err(|m| bad(n, m))?),
            Some("P") => {
                let row = rows
                    .get(paths.len())
                    .ok_or_else(|| bad(n, "a path before its row".into()))?;
                paths.push(parse_path(&rest, None, row).map_err(|m| bad(n, m))?);
            }
            Some("E") => {
                if rows.len() != contenders || paths.len() != contenders {
                    return Err(bad(
                        n,
                        format!("a run with {} rows and {} paths", rows.len(), paths.len()),
                    ));
                }
                finished.push(
                    std::mem::take(&mut rows)
                        .into_iter()
                        .zip(std::mem::take(&mut paths))
                        .collect(),
                );
            }
            _ => return Err(bad(n, "not a journal line".into())),
        }
    }
    Ok(finished)
}

impl Journal {
    /// Append a finished run, whole, in one write.
    pub fn record(&self, run: &Finished) -> Result<(), OutputError> {
        let text = block(run).map_err(|source| OutputError::Csv {
            file: self.file.clone(),
            source,
        })?;
        let mut writer = self
            .writer
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        writer.write_all(text.as_bytes()).map_err(io(&self.file))
    }
}

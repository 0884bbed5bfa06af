//! Labelled time-series runs laid out like BorealTC: `<dir>/<TERRAIN>/<topic>_XX.csv`.
//!
//! A profile channel's `topic` is the file prefix (`imu` for `imu_00.csv`) and its `field` the
//! column name; the time axis is the `time` column (seconds from the run's start). The terrain
//! label is the folder name. Runs are returned sorted by terrain name, then run number.
//!
//! A bad row (a field that does not parse, NaN/inf, wrong field count, time not strictly
//! increasing) is dropped and counted in [`LabelledRun::dropped`]; a missing file or column
//! for a profile channel is a typed error naming the file and the channel.
//!
//! ```no_run
//! use cotrate_adapters::{csv_runs::read_csv_runs, profile::load_profile};
//! let profile = load_profile("husky-borealtc")?;
//! let runs = read_csv_runs("../shared/data/borealtc".as_ref(), &profile)?;
//! println!("{} {} {} samples of {}", runs[0].terrain, runs[0].run, runs[0].streams[0].len(), profile.channels[0].name);
//! # Ok::<(), cotrate_adapters::AdapterError>(())
//! ```

use std::collections::BTreeSet;
use std::io::Read;
use std::path::{Path, PathBuf};

use cotrate_core::profile::Profile;

use crate::AdapterError;

/// Name of the time column.
pub const TIME_COLUMN: &str = "time";

/// One labelled run.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledRun {
    /// Terrain label: the folder name (`ASPHALT`).
    pub terrain: String,
    /// Run id as in the file names (`00`).
    pub run: String,
    /// The terrain folder holding the run's files.
    pub path: PathBuf,
    /// Per profile channel (profile order): `(time s, value)`, time strictly increasing.
    pub streams: Vec<Vec<(f64, f32)>>,
    /// Rows dropped over all of the run's files.
    pub dropped: usize,
}

/// Columns parsed from one CSV file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CsvStreams {
    /// One stream per requested column, in request order.
    pub streams: Vec<Vec<(f64, f32)>>,
    /// Rows dropped.
    pub dropped: usize,
}

/// Read every run under `dir` for the profile's channels.
pub fn read_csv_runs(dir: &Path, profile: &Profile) -> Result<Vec<LabelledRun>, AdapterError> {
    let topics: Vec<&str> = {
        let mut t: Vec<&str> = Vec::new();
        for c in &profile.channels {
            if !t.contains(&c.topic.as_str()) {
                t.push(&c.topic);
            }
        }
        t
    };
    let mut terrains = Vec::new();
    for entry in read_dir(dir)? {
        if entry.is_dir() {
            if let Some(name) = entry.file_name().and_then(|n| n.to_str()) {
                terrains.push((name.to_string(), entry.clone()));
            }
        }
    }
    terrains.sort();
    let mut runs = Vec::new();
    for (terrain, tdir) in terrains {
        let mut ids: BTreeSet<(u64, String)> = BTreeSet::new();
        for file in read_dir(&tdir)? {
            let Some(name) = file.file_name().and_then(|n| n.to_str()) else {
                continue;
            };
            for topic in &topics {
                if let Some(id) = run_id(name, topic) {
                    ids.insert((id.parse().unwrap_or(u64::MAX), id.to_string()));
                }
            }
        }
        for (_, run) in ids {
            runs.push(read_run(&tdir, &terrain, &run, profile, &topics)?);
        }
    }
    if runs.is_empty() {
        return Err(AdapterError::NoRuns {
            path: dir.to_path_buf(),
            topics: topics.iter().map(|t| t.to_string()).collect(),
        });
    }
    Ok(runs)
}

/// `XX` of `<topic>_XX.csv`, if `name` is such a file (XX all digits).
fn run_id<'a>(name: &'a str, topic: &str) -> Option<&'a str> {
    let id = name
        .strip_prefix(topic)?
        .strip_prefix('_')?
        .strip_suffix(".csv")?;
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then_some(id)
}

fn read_dir(dir: &Path) -> Result<Vec<PathBuf>, AdapterError> {
    let io = |source| AdapterError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        out.push(e.map_err(io)?.path());
    }
    Ok(out)
}

fn read_run(
    tdir: &Path,
    terrain: &str,
    run: &str,
    profile: &Profile,
    topics: &[&str],
) -> Result<LabelledRun, AdapterError> {
    let mut streams = vec![Vec::new(); profile.s()];
    let mut dropped = 0;
    for topic in topics {
        let path = tdir.join(format!("{topic}_{run}.csv"));
        let wanted: Vec<(usize, &str, &str)> = profile
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.topic == *topic)
            .map(|(i, c)| (i, c.name.as_str(), c.field.as_str()))
            .collect();
        let file = std::fs::File::open(&path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => AdapterError::MissingFile {
                path: path.clone(),
                channel: wanted[0].1.to_string(),
            },
            _ => AdapterError::Io {
                path: path.clone(),
                source,
            },
        })?;
        let columns: Vec<(&str, &str)> = wanted
            .iter()
            .map(|&(_, name, field)| (name, field))
            .collect();
        let parsed = parse_csv_streams(std::io::BufReader::new(file), &path, &columns)?;
        dropped += parsed.dropped;
        for ((i, _, _), s) in wanted.iter().zip(parsed.streams) {
            streams[*i] = s;
        }
    }
    Ok(LabelledRun {
        terrain: terrain.to_string(),
        run: run.to_string(),
        path: tdir.to_path_buf(),
        streams,
        dropped,
    })
}

/// Parse one CSV (header row first) into streams for `columns` = `(channel name, column)`.
/// `path` names the source in errors. Never panics; bad rows are counted, not fatal.
pub fn parse_csv_streams<R: Read>(
    reader: R,
    path: &Path,
    columns: &[(&str, &str)],
) -> Result<CsvStreams, AdapterError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(reader);
    let header = rdr
        .byte_headers()
        .map_err(|e| AdapterError::CsvHeader {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?
        .clone();
    if header.is_empty() {
        return Err(AdapterError::CsvHeader {
            path: path.to_path_buf(),
            reason: "empty file".into(),
        });
    }
    let find = |name: &str, channel: &str| {
        header
            .iter()
            .position(|h| h.trim_ascii() == name.as_bytes())
            .ok_or_else(|| AdapterError::MissingColumn {
                path: path.to_path_buf(),
                column: name.to_string(),
                channel: channel.to_string(),
            })
    };
    let time_col = find(
        TIME_COLUMN,
        columns.first().map(|c| c.0).unwrap_or(TIME_COLUMN),
    )?;
    let cols = columns
        .iter()
        .map(|(ch, col)| find(col, ch))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = CsvStreams {
        streams: vec![Vec::new(); columns.len()],
        dropped: 0,
    };
    let mut last_t = f64::NEG_INFINITY;
    let mut row = csv::ByteRecord::new();
    let mut values = vec![0f32; cols.len()];
    loop {
        match rdr.read_byte_record(&mut row) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) if e.is_io_error() => {
                return Err(AdapterError::Io {
                    path: path.to_path_buf(),
                    source: std::io::Error::other(e.to_string()),
                })
            }
            Err(_) => {
                out.dropped += 1;
                continue;
            }
        }
        if row.len() != header.len() {
            out.dropped += 1;
            continue;
        }
        let Some(t) = field(&row, time_col).filter(|&t| t > last_t) else {
            out.dropped += 1;
            continue;
        };
        let mut ok = true;
        for (v, &c) in values.iter_mut().zip(&cols) {
            match field(&row, c).map(|x| x as f32).filter(|x| x.is_finite()) {
                Some(x) => *v = x,
                None => ok = false,
            }
        }
        if !ok {
            out.dropped += 1;
            continue;
        }
        last_t = t;
        for (s, &v) in out.streams.iter_mut().zip(&values) {
            s.push((t, v));
        }
    }
    Ok(out)
}

/// A finite f64 from field `i` of the row.
fn field(row: &csv::ByteRecord, i: usize) -> Option<f64> {
    let s = std::str::from_utf8(row.get(i)?).ok()?;
    s.trim().parse::<f64>().ok().filter(|x| x.is_finite())
}

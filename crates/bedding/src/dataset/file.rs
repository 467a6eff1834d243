//! Collection files on disk (JSON Lines: one [`Header`] line, then [`RolloutRecord`] lines): create, resume,
//! append whole generations, lock, and read (one parser, one torn-line rule, for resume and for every reader).
//!
//! Crash safety: a generation's lines go out in one `write_all` followed by `sync_data`, so after `kill -9` the file
//! ends at a generation boundary, except that a crash inside the write (or a power cut) can leave a torn last line
//! or a partial last generation. [`CollectFile::open`] with resume drops both, with a warning for the caller to
//! show ([`Opened::warnings`]), and the caller replays the rest. The file is locked (`File::try_lock`, an advisory `flock` released by the kernel when
//! the process dies) for as long as the [`CollectFile`] lives.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::records::{COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord};
use anyhow::{Context, Result, bail};

/// An open, locked collection file positioned for appending.
pub struct CollectFile {
    file: File,
    path: PathBuf,
}

/// The records already in a file opened for resume.
pub struct Opened {
    /// The locked file.
    pub file: CollectFile,
    /// Whole generations already stored.
    pub records: Vec<RolloutRecord>,
    /// What the resume repaired (a torn last line, a partial last generation), one line each, for the caller to
    /// show.
    pub warnings: Vec<String>,
}

/// The parsed content of a collection file.
struct Parsed {
    header: Option<Header>,
    records: Vec<RolloutRecord>,
    /// Byte offset just after each record's newline.
    ends: Vec<u64>,
    /// Byte offset just after the header's newline.
    header_end: u64,
    /// Bytes of a torn last line (no newline, or invalid JSON on the last line), 0 if none.
    torn_bytes: u64,
}

/// Parses a file's bytes. `strict`: a torn last line is an error instead of being reported.
fn parse(path: &Path, bytes: &[u8], strict: bool) -> Result<Parsed> {
    let mut p = Parsed {
        header: None,
        records: Vec::new(),
        ends: Vec::new(),
        header_end: 0,
        torn_bytes: 0,
    };
    let mut start = 0usize;
    let mut line_no = 0usize;
    while start < bytes.len() {
        line_no += 1;
        let Some(nl) = bytes[start..].iter().position(|&b| b == b'\n') else {
            p.torn_bytes = (bytes.len() - start) as u64;
            break;
        };
        let end = start + nl + 1;
        let line = &bytes[start..end - 1];
        let is_last = end == bytes.len();
        if line_no == 1 {
            match serde_json::from_slice::<Header>(line) {
                Ok(h) => p.header = Some(h),
                Err(_) if is_last => {
                    p.torn_bytes = (end - start) as u64;
                    break;
                }
                Err(e) => bail!("{}: line 1 is not a collection header: {e}", path.display()),
            }
            p.header_end = end as u64;
        } else {
            match serde_json::from_slice::<RolloutRecord>(line) {
                Ok(r) => {
                    // The header came first (line 1), so its space is known here.
                    let space = p
                        .header
                        .as_ref()
                        .map(|h| h.action_space)
                        .unwrap_or_default();
                    if r.action.len() != space.dim() {
                        bail!(
                            "{}: line {line_no} has an action of {} numbers, the header's action space {space} has {}",
                            path.display(),
                            r.action.len(),
                            space.dim()
                        );
                    }
                    p.records.push(r);
                    p.ends.push(end as u64);
                }
                Err(_) if is_last => {
                    p.torn_bytes = (end - start) as u64;
                    break;
                }
                Err(e) => bail!(
                    "{}: line {line_no} is not a rollout record: {e}",
                    path.display()
                ),
            }
        }
        start = end;
    }
    if strict && p.torn_bytes > 0 {
        bail!(
            "{}: the last line is torn (an interrupted collect); finish it with `bedding collect --resume`",
            path.display()
        );
    }
    Ok(p)
}

/// Takes the exclusive lock or fails with a one-line error.
fn lock(file: &File, path: &Path) -> Result<()> {
    match file.try_lock() {
        Ok(()) => Ok(()),
        Err(TryLockError::WouldBlock) => {
            bail!(
                "{} is locked by another running bedding collect",
                path.display()
            )
        }
        Err(TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("cannot lock {}", path.display()))
        }
    }
}

/// Makes the directory entry of a new file durable.
fn sync_parent(path: &Path) -> Result<()> {
    let dir = crate::io::check_parent_dir(path)?;
    File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("cannot sync directory {}", dir.display()))
}

impl CollectFile {
    /// Opens `path` for collecting `header`'s plan. Without `resume` the file must not exist (collected data is
    /// never overwritten). With `resume` a missing or empty file starts afresh, so one command line serves both
    /// the first run and every requeue of a batch job; otherwise the header must equal `header` and the stored
    /// whole generations are returned, after dropping a torn last line or partial last generation (a line in
    /// [`Opened::warnings`]). `population` is the generation size.
    pub fn open(path: &Path, header: &Header, resume: bool, population: usize) -> Result<Opened> {
        crate::io::check_parent_dir(path)?;
        let existing = path.exists();
        if !existing || !resume {
            let file = OpenOptions::new().read(true).append(true).create_new(true).open(path).map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    anyhow::anyhow!(
                        "{} exists; pass --resume to continue it (collected data is never overwritten)",
                        path.display()
                    )
                } else {
                    anyhow::anyhow!("cannot create {}: {e}", path.display())
                }
            })?;
            lock(&file, path)?;
            let mut out = CollectFile {
                file,
                path: path.to_path_buf(),
            };
            out.write_header(header)?;
            sync_parent(path)?;
            return Ok(Opened {
                file: out,
                records: Vec::new(),
                warnings: Vec::new(),
            });
        }
        let mut warnings = Vec::new();
        let file = OpenOptions::new()
            .read(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        lock(&file, path)?;
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let parsed = parse(path, &bytes, false)?;
        let mut out = CollectFile {
            file,
            path: path.to_path_buf(),
        };
        let Some(stored) = &parsed.header else {
            // Empty, or only a torn header: nothing was collected yet.
            if !bytes.is_empty() {
                warnings.push(format!(
                    "{}: dropped a torn header line ({} bytes)",
                    path.display(),
                    bytes.len()
                ));
            }
            out.truncate(0)?;
            out.write_header(header)?;
            return Ok(Opened {
                file: out,
                records: Vec::new(),
                warnings,
            });
        };
        if let Some(field) = stored.first_difference(header) {
            bail!(
                "{} belongs to another collection plan ({field} differs); use another --out or the same flags and config",
                path.display()
            );
        }
        if parsed.torn_bytes > 0 {
            warnings.push(format!(
                "{}: dropped a torn last line ({} bytes)",
                path.display(),
                parsed.torn_bytes
            ));
        }
        let mut records = parsed.records;
        // Drop a partial last generation: the trailing run of records sharing (pose, generation).
        let keep = match records.last() {
            Some(last) => {
                let key = (last.pose, last.generation);
                let tail = records
                    .iter()
                    .rev()
                    .take_while(|r| (r.pose, r.generation) == key)
                    .count();
                if tail % population != 0 {
                    records.len() - tail
                } else {
                    records.len()
                }
            }
            None => 0,
        };
        if keep < records.len() {
            warnings.push(format!(
                "{}: dropped {} records of an unfinished last generation",
                path.display(),
                records.len() - keep
            ));
            records.truncate(keep);
        }
        let end = if keep == 0 {
            parsed.header_end
        } else {
            parsed.ends[keep - 1]
        };
        if end < bytes.len() as u64 {
            out.truncate(end)?;
        }
        Ok(Opened {
            file: out,
            records,
            warnings,
        })
    }

    fn truncate(&mut self, len: u64) -> Result<()> {
        self.file
            .set_len(len)
            .and_then(|()| self.file.sync_all())
            .with_context(|| format!("cannot truncate {}", self.path.display()))
    }

    fn write_header(&mut self, header: &Header) -> Result<()> {
        let mut line = serde_json::to_string(header).context("serialising the header")?;
        line.push('\n');
        self.write_synced(line.as_bytes())
    }

    /// Appends one generation: all its lines in one write, then `sync_data`.
    pub fn append(&mut self, records: &[RolloutRecord]) -> Result<()> {
        let mut text = String::new();
        for r in records {
            text.push_str(&serde_json::to_string(r).context("serialising a record")?);
            text.push('\n');
        }
        self.write_synced(text.as_bytes())
    }

    fn write_synced(&mut self, bytes: &[u8]) -> Result<()> {
        self.file
            .write_all(bytes)
            .and_then(|()| self.file.flush())
            .and_then(|()| self.file.sync_data())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// A finished collection file read by [`read_complete`].
pub struct Complete {
    /// The parsed header.
    pub header: Header,
    /// The header line as stored, without its newline. Kept verbatim because re-serialising the parsed `config`
    /// could change the last digit of a float (serde_json's default float parsing is not round-trip exact).
    pub header_line: String,
    /// The records.
    pub records: Vec<RolloutRecord>,
}

/// Reads a finished collection file strictly (no torn lines): header, header line and records.
pub fn read_complete(path: &Path) -> Result<Complete> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let parsed = parse(path, &bytes, true)?;
    let header = parsed
        .header
        .with_context(|| format!("{}: empty file, no collection header", path.display()))?;
    // Records of another layout must not be read as this one's.
    if header.format != COLLECT_FORMAT {
        bail!(
            "{}: format {:?}, not a bedding collection ({COLLECT_FORMAT:?})",
            path.display(),
            header.format
        );
    }
    if header.format_version != COLLECT_FORMAT_VERSION {
        bail!(
            "{}: collection format version {}, this bedding reads version {COLLECT_FORMAT_VERSION}: collect it again with this version",
            path.display(),
            header.format_version
        );
    }
    let header_line =
        String::from_utf8_lossy(&bytes[..parsed.header_end as usize - 1]).into_owned();
    Ok(Complete {
        header,
        header_line,
        records: parsed.records,
    })
}

/// Reads a collection file that may still be growing (for plots): the header and every whole record; a torn last
/// line (a collection running or interrupted) is left out, a bad line anywhere else is an error.
pub fn read_partial(path: &Path) -> Result<(Header, Vec<RolloutRecord>)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let parsed = parse(path, &bytes, false)?;
    let header = parsed
        .header
        .with_context(|| format!("{}: empty file, no collection header", path.display()))?;
    Ok((header, parsed.records))
}

/// The bytes of a collection file: `header_line`, a newline, then one line per record.
pub fn to_bytes(header_line: &str, records: &[RolloutRecord]) -> Result<Vec<u8>> {
    let mut out = header_line.as_bytes().to_vec();
    out.push(b'\n');
    for r in records {
        serde_json::to_writer(&mut out, r)?;
        out.push(b'\n');
    }
    Ok(out)
}

//! Output files that never leave half a file behind and never replace what is not a regular file.
//!
//! [`write_file`] decides by what the path is now:
//! - a new path, or a regular file: the bytes go to a temporary file beside it, are synced, and the temporary file
//!   is renamed over the path (a reader sees the old content or the new, never half of it);
//! - a symbolic link is followed: the file it points to is replaced that way (the link itself stays), and a link to
//!   a FIFO or device is written through as below;
//! - an existing file that is not regular (a FIFO, a character device such as `/dev/null` or `/dev/stdout`, a
//!   socket): the bytes are written through it directly, since renaming over it would replace the device node;
//! - a directory: refused with one line.
//!
//! [`write_new_file`] is for outputs that must never replace anything (a merged collection): the bytes go to a
//! synced temporary file beside the path, which is then hard-linked to the path, an atomic step that fails if any
//! entry (a file, a link, a device) already has that name.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// The directory `path` would be written in; an error if it does not exist.
pub fn check_parent_dir(path: &Path) -> Result<&Path> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        anyhow::bail!(
            "cannot write {}: directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    Ok(dir)
}

/// What writing a path would do (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// A new path or a regular file (after following symbolic links): replaced atomically at this path.
    Replace(PathBuf),
    /// An existing FIFO, device or socket: written through.
    WriteThrough,
}

/// How [`write_file`] would write `path`, or the one-line reason it cannot (a directory, a missing parent).
pub fn output_kind(path: &Path) -> Result<OutputKind> {
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => anyhow::bail!("cannot write {}: it is a directory", path.display()),
        Ok(m) if m.is_file() => {
            // Replace the link's target, not the link.
            let target = fs::canonicalize(path)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(OutputKind::Replace(target))
        }
        Ok(_) => Ok(OutputKind::WriteThrough),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            check_parent_dir(path)?;
            Ok(OutputKind::Replace(path.to_path_buf()))
        }
        Err(e) => Err(e).with_context(|| format!("cannot write {}", path.display())),
    }
}

/// Writes `bytes` to `path`: atomically for a new path or regular file, directly through a FIFO or device, never
/// to a directory (module docs).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    match output_kind(path)? {
        OutputKind::WriteThrough => fs::OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
            .with_context(|| format!("cannot write {}", path.display())),
        OutputKind::Replace(target) => replace_atomically(path, &target, bytes),
    }
}

/// Writes `bytes` to the new file `path`, atomically (a reader sees no file or the whole file) and never over an
/// existing entry: an existing path, even a dangling symbolic link, is an error whose source is an
/// [`std::io::Error`] of kind [`std::io::ErrorKind::AlreadyExists`]. On a file system without hard links the file
/// is created exclusively and written in place (still never over an existing entry, but not atomically).
pub fn write_new_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = check_parent_dir(path)?;
    let name = path
        .file_name()
        .with_context(|| format!("cannot write {}: not a file path", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    let linked = written.and_then(|()| fs::hard_link(&tmp, path));
    let _ = fs::remove_file(&tmp);
    let result = match linked {
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::Unsupported | std::io::ErrorKind::PermissionDenied
            ) && !path.exists() =>
        {
            // No hard links here (FAT, some network file systems): exclusive create, then write in place.
            (|| -> std::io::Result<()> {
                let mut f = fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(path)?;
                f.write_all(bytes)?;
                f.sync_all()
            })()
        }
        other => other,
    };
    result.with_context(|| format!("cannot write {}", path.display()))?;
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("cannot sync directory {}", dir.display()))
}

/// Temporary file beside `target`, fsync, rename over `target`; errors name `shown`.
fn replace_atomically(shown: &Path, target: &Path, bytes: &[u8]) -> Result<()> {
    let dir = check_parent_dir(target)?;
    let name = target
        .file_name()
        .with_context(|| format!("cannot write {}: not a file path", shown.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, target)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", shown.display()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("bedding-io-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_new_path_is_created() {
        let p = dir("new").join("out.bin");
        write_file(&p, b"abc").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"abc");
    }

    #[test]
    fn a_regular_file_is_replaced_whole() {
        let p = dir("regular").join("out.bin");
        fs::write(&p, b"a much longer old content").unwrap();
        write_file(&p, b"new").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn a_symlink_to_a_regular_file_keeps_the_link_and_replaces_the_target() {
        let d = dir("symlink");
        let (target, link) = (d.join("target.bin"), d.join("link.bin"));
        fs::write(&target, b"old").unwrap();
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_file(&link, b"new").unwrap();
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_directory_is_refused_in_one_line() {
        let d = dir("directory");
        let e = write_file(&d, b"x").unwrap_err().to_string();
        assert!(e.contains("is a directory") && !e.contains('\n'), "{e}");
        assert!(d.is_dir());
    }

    #[test]
    fn a_missing_directory_is_refused() {
        let p = dir("missing").join("no/such/out.bin");
        let e = write_file(&p, b"x").unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn a_new_file_is_written_whole_and_leaves_no_temporary_file() {
        let d = dir("new-file");
        let p = d.join("merged.jsonl");
        write_new_file(&p, b"all of it").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"all of it");
        let names: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [std::ffi::OsString::from("merged.jsonl")]);
    }

    #[test]
    fn a_new_file_never_replaces_an_existing_entry() {
        let d = dir("new-file-exists");
        let p = d.join("kept.jsonl");
        fs::write(&p, b"old").unwrap();
        let e = write_new_file(&p, b"new").unwrap_err();
        let kind = e
            .chain()
            .find_map(|c| c.downcast_ref::<std::io::Error>())
            .map(std::io::Error::kind);
        assert_eq!(kind, Some(std::io::ErrorKind::AlreadyExists), "{e:#}");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        // A dangling symbolic link is an existing entry too: it is not followed.
        let link = d.join("dangling.jsonl");
        std::os::unix::fs::symlink(d.join("nowhere"), &link).unwrap();
        assert!(write_new_file(&link, b"new").is_err());
        assert!(!d.join("nowhere").exists());
        assert_eq!(
            fs::read_dir(&d).unwrap().count(),
            2,
            "a temporary file was left behind"
        );
    }

    #[test]
    fn a_new_file_in_a_missing_directory_is_refused() {
        let p = dir("new-file-missing").join("no/such/out.jsonl");
        let e = write_new_file(&p, b"x").unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn a_character_device_is_written_through_not_replaced() {
        let p = Path::new("/dev/null");
        assert_eq!(output_kind(p).unwrap(), OutputKind::WriteThrough);
        write_file(p, b"discarded").unwrap();
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::metadata(p).unwrap().file_type().is_char_device());
    }

    #[test]
    fn a_fifo_is_written_through_not_replaced() {
        let p = dir("fifo").join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&p).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo {}", p.display());
        let reader = {
            let p = p.clone();
            std::thread::spawn(move || fs::read(&p).unwrap())
        };
        write_file(&p, b"through the pipe").unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::metadata(&p).unwrap().file_type().is_fifo());
    }
}

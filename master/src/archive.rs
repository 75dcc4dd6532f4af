//! Safe unpacking of FMU and SSP archives.
//!
//! The `fmi` importer's own `import::new` calls `ZipArchive::extract`, which sanitises paths
//! but has no size limit, so a zip bomb fills the disk. We unpack ourselves, entry by entry,
//! and refuse the whole archive (naming it and the entry) when an entry
//! - has a path that is absolute, has a drive letter, a NUL byte or a `..` component, or uses
//!   backslashes (a Windows separator that unix tools would write as one odd name);
//! - is a symbolic link or any other non-regular file (unix mode in the external attributes);
//! - declares, or actually inflates to, more than `max_entry_bytes`, or brings the archive's
//!   total beyond `max_total_bytes`, or the archive has more than `max_entries` entries.
//!
//! Files are created with `create_new` inside a folder we made empty, so nothing can be written
//! outside it and nothing existing is overwritten.

use crate::error::{Error, Result};
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

/// Size limits for unpacking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_entry_bytes: u64,
    pub max_total_bytes: u64,
    pub max_entries: usize,
}

impl Default for Limits {
    /// 1 GiB per entry, 4 GiB per archive, 100 000 entries: far above any FMU we know of, far
    /// below what fills a disk.
    fn default() -> Self {
        Limits {
            max_entry_bytes: 1 << 30,
            max_total_bytes: 4 << 30,
            max_entries: 100_000,
        }
    }
}

const S_IFMT: u32 = 0o170000;
const S_IFREG: u32 = 0o100000;
const S_IFDIR: u32 = 0o040000;
const S_IFLNK: u32 = 0o120000;

/// Checks an entry's name and returns the relative path to write it to.
pub fn checked_entry_path(raw: &[u8]) -> std::result::Result<PathBuf, String> {
    let name = std::str::from_utf8(raw).map_err(|_| "its name is not UTF-8".to_string())?;
    if name.is_empty() {
        return Err("its name is empty".into());
    }
    if name.contains('\0') {
        return Err("its name contains a NUL byte".into());
    }
    if name.contains('\\') {
        return Err("its name contains a backslash".into());
    }
    if name.starts_with('/') {
        return Err("its path is absolute".into());
    }
    if name.len() >= 2 && name.as_bytes()[1] == b':' {
        return Err("its path has a drive letter".into());
    }
    let mut out = PathBuf::new();
    for part in Path::new(name).components() {
        match part {
            Component::Normal(p) => out.push(p),
            Component::CurDir => {}
            Component::ParentDir => return Err("its path contains '..'".into()),
            Component::RootDir | Component::Prefix(_) => return Err("its path is absolute".into()),
        }
    }
    if out.as_os_str().is_empty() {
        return Err("its path names no file".into());
    }
    Ok(out)
}

/// Unpacks `archive` into the existing, empty folder `dest`.
pub fn extract(archive: &Path, dest: &Path, limits: &Limits) -> Result<()> {
    let refuse = |entry: &str, why: &str| {
        Error::new(format!(
            "archive {} refused: entry '{entry}': {why}",
            archive.display()
        ))
        .file(archive)
    };
    let file = std::fs::File::open(archive)
        .map_err(|e| Error::new(format!("cannot open {}: {e}", archive.display())).file(archive))?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| {
        Error::new(format!(
            "{} is not a readable zip archive: {e}",
            archive.display()
        ))
        .file(archive)
    })?;
    if zip.len() > limits.max_entries {
        return Err(Error::new(format!(
            "archive {} refused: {} entries, more than the limit of {}",
            archive.display(),
            zip.len(),
            limits.max_entries
        ))
        .file(archive));
    }
    // First pass over the central directory: names, kinds and declared sizes, so that a bad
    // entry anywhere refuses the archive before anything is written.
    let mut plan = Vec::with_capacity(zip.len());
    let mut declared_total: u64 = 0;
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| {
            Error::new(format!(
                "archive {}: entry #{i} unreadable: {e}",
                archive.display()
            ))
            .file(archive)
        })?;
        let shown = String::from_utf8_lossy(entry.name_raw()).into_owned();
        let rel = checked_entry_path(entry.name_raw()).map_err(|why| refuse(&shown, &why))?;
        let is_dir = entry.is_dir();
        if let Some(mode) = entry.unix_mode() {
            match mode & S_IFMT {
                S_IFLNK => return Err(refuse(&shown, "it is a symbolic link")),
                0 | S_IFREG | S_IFDIR => {}
                _ => return Err(refuse(&shown, "it is not a regular file or folder")),
            }
        }
        if entry.size() > limits.max_entry_bytes {
            return Err(refuse(
                &shown,
                &format!(
                    "it declares {} bytes uncompressed, more than the limit of {}",
                    entry.size(),
                    limits.max_entry_bytes
                ),
            ));
        }
        declared_total = declared_total.saturating_add(entry.size());
        if declared_total > limits.max_total_bytes {
            return Err(refuse(
                &shown,
                &format!(
                    "the archive's entries declare more than the limit of {} bytes in total",
                    limits.max_total_bytes
                ),
            ));
        }
        plan.push((rel, is_dir, shown));
    }
    // Second pass: write, counting the bytes that really come out (a header can lie).
    let mut total: u64 = 0;
    for (i, (rel, is_dir, shown)) in plan.into_iter().enumerate() {
        let target = dest.join(&rel);
        if is_dir {
            std::fs::create_dir_all(&target)?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let mut entry = zip
            .by_index(i)
            .map_err(|e| refuse(&shown, &format!("cannot be read: {e}")))?;
        let mut out = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&target)
            .map_err(|e| refuse(&shown, &format!("cannot be written: {e}")))?;
        let cap = limits
            .max_entry_bytes
            .min(limits.max_total_bytes.saturating_sub(total));
        let mut limited = (&mut entry).take(cap.saturating_add(1));
        let mut buf = vec![0u8; 64 * 1024];
        let mut written: u64 = 0;
        loop {
            let n = limited
                .read(&mut buf)
                .map_err(|e| refuse(&shown, &format!("cannot be inflated: {e}")))?;
            if n == 0 {
                break;
            }
            written += n as u64;
            if written > cap {
                drop(out);
                let _ = std::fs::remove_file(&target);
                return Err(refuse(
                    &shown,
                    &format!(
                        "it inflates to more than {cap} bytes (its header said {}): a zip bomb",
                        entry.size()
                    ),
                ));
            }
            out.write_all(&buf[..n])?;
        }
        total += written;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::checked_entry_path;

    #[test]
    fn entry_names() {
        assert!(checked_entry_path(b"modelDescription.xml").is_ok());
        assert!(checked_entry_path(b"./binaries/linux64/a.so").is_ok());
        for bad in [
            &b"../evil"[..],
            b"a/../../evil",
            b"/etc/passwd",
            b"C:/x",
            b"a\\..\\b",
            b"a\0b",
            b"",
            b".",
            b"\xff",
        ] {
            assert!(checked_entry_path(bad).is_err(), "{bad:?}");
        }
    }
}

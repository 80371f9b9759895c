//! Archives from anyone: an SSP or an FMU is untrusted input. Each is unpacked into a fresh private
//! folder (random name, mode 0700, never reused, removed on every exit path and at SIGINT, SIGTERM and
//! SIGHUP); only plain files and folders are created, never a link or a device, and an entry whose path
//! would leave the folder is refused by name; the entry count and the uncompressed sizes have limits,
//! checked before anything is written and again while writing; XML is read only up to a size.

use std::io::{Read, Seek, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

/// What an archive may hold. The defaults fit any FMU or SSP of this project a thousand times over;
/// `cosim-master --max-unpacked-mib` raises the size limits for a bigger archive of someone else's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_entries: usize,
    /// Uncompressed bytes of one entry.
    pub max_entry_bytes: u64,
    /// Uncompressed bytes of all entries of one archive.
    pub max_total_bytes: u64,
    /// Bytes of an XML file (modelDescription.xml, SystemStructure.ssd, a .ssv) read before parsing.
    pub max_xml_bytes: u64,
}

impl Limits {
    pub const DEFAULT: Limits =
        Limits { max_entries: 10_000, max_entry_bytes: 256 << 20, max_total_bytes: 1 << 30, max_xml_bytes: 16 << 20 };

    /// The default limits with the size limits raised to `mib` MiB.
    pub fn with_total_mib(mib: u64) -> Limits {
        let bytes = mib.saturating_mul(1 << 20);
        Limits { max_entry_bytes: bytes, max_total_bytes: bytes, ..Limits::DEFAULT }
    }
}

impl Default for Limits {
    fn default() -> Limits {
        Limits::DEFAULT
    }
}

/// The folders made by this process and not yet removed: what a signal handler removes before exiting.
static LIVE_FOLDERS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live_folders() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE_FOLDERS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A fresh private folder (tempfile: random name, mode 0700, created, never an existing one), removed
/// with the value, and by [`remove_live_folders`] at a signal.
pub struct TemporaryFolder(tempfile::TempDir);

impl TemporaryFolder {
    pub fn new(purpose: &str) -> Result<TemporaryFolder, String> {
        let folder = tempfile::Builder::new()
            .prefix(&format!("cosim-master-{purpose}-"))
            .tempdir()
            .map_err(|e| format!("cannot make a temporary folder: {e}"))?;
        live_folders().push(folder.path().to_path_buf());
        Ok(TemporaryFolder(folder))
    }

    pub fn path(&self) -> &Path {
        self.0.path()
    }
}

impl Drop for TemporaryFolder {
    fn drop(&mut self) {
        let path = self.0.path().to_path_buf();
        live_folders().retain(|p| *p != path);
        // TempDir removes the folder when it is dropped, right after this.
    }
}

/// Removes every folder this process made and still holds: for a signal handler, before it exits.
pub fn remove_live_folders() {
    for folder in live_folders().drain(..) {
        let _ = std::fs::remove_dir_all(folder);
    }
}

/// Removes the temporary folders and exits with status 130 at SIGINT, SIGTERM or SIGHUP, so that an
/// interrupted run leaves nothing behind; and makes a file-size limit (SIGXFSZ, which would kill the
/// process where it stands) an error of the write that reached it, whose path cleans up. Once per process.
pub fn remove_folders_at_signals() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        #[cfg(unix)]
        // SAFETY: setting a signal's disposition to "ignore" runs no code in a signal context.
        unsafe {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        }
        let _ = ctrlc::set_handler(|| {
            remove_live_folders();
            eprintln!("interrupted: the temporary folders are removed");
            std::process::exit(130);
        });
    });
}

/// A name that may stand as one path component: letters, digits, `_`, `-`, `.`, not `.` or `..`, and not
/// starting with a dot (FMI's modelIdentifier is a C identifier, a stricter rule).
pub fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 200
        && !name.starts_with('.')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// A relative path inside an archive: plain components only, no `..`, no root, no drive.
pub fn is_inside(path: &str) -> bool {
    !path.is_empty() && !path.contains('\\') && Path::new(path).components().all(|c| matches!(c, Component::Normal(_)))
}

/// Each entry's kind, path and size, and the total size (the count and the names' uniqueness are checked
/// from the central directory, by [`open`]).
fn check_entries<R: Read + Seek>(zip: &mut zip::ZipArchive<R>, label: &str, limits: &Limits) -> Result<(), String> {
    let mut total: u64 = 0;
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| format!("{label}: entry {i}: {e}"))?;
        let name = entry.name().to_string();
        if entry.is_symlink() {
            return Err(format!("{label}: the entry '{name}' is a symbolic link, which is never created"));
        }
        if let Some(mode) = entry.unix_mode() {
            let kind = mode & 0o170000;
            if kind != 0 && kind != 0o100000 && kind != 0o040000 {
                return Err(format!("{label}: the entry '{name}' is not a plain file or folder (mode {mode:o})"));
            }
        }
        if !is_inside(name.trim_end_matches('/')) {
            return Err(format!("{label}: the entry '{name}' would leave the archive's folder"));
        }
        if entry.size() > limits.max_entry_bytes {
            return Err(format!(
                "{label}: the entry '{name}' unpacks to {} bytes, more than the limit of {} (--max-unpacked-mib)",
                entry.size(),
                limits.max_entry_bytes
            ));
        }
        total = total.saturating_add(entry.size());
    }
    if total > limits.max_total_bytes {
        return Err(format!(
            "{label}: unpacks to {total} bytes, more than the limit of {} (--max-unpacked-mib)",
            limits.max_total_bytes
        ));
    }
    Ok(())
}

/// The names of the central directory's entries, as written: the zip crate keeps one entry a name (the
/// last), so a name written twice is found here. Stops at `most` names.
fn central_directory_names<R: Read + Seek>(
    reader: &mut R,
    start: u64,
    most: usize,
) -> Result<Vec<Vec<u8>>, std::io::Error> {
    reader.seek(std::io::SeekFrom::Start(start))?;
    let mut names = Vec::new();
    let mut header = [0u8; 46];
    while names.len() <= most {
        if reader.read_exact(&mut header).is_err() || header[..4] != [0x50, 0x4b, 0x01, 0x02] {
            break;
        }
        let length = |at: usize| u16::from_le_bytes([header[at], header[at + 1]]) as usize;
        let mut name = vec![0u8; length(28)];
        reader.read_exact(&mut name)?;
        reader.seek(std::io::SeekFrom::Current((length(30) + length(32)) as i64))?;
        names.push(name);
    }
    Ok(names)
}

/// Opens an archive and checks every entry against the limits and rules, before anything is read.
pub fn open<R: Read + Seek>(reader: R, label: &str, limits: &Limits) -> Result<zip::ZipArchive<R>, String> {
    let not_zip = |e: zip::result::ZipError| format!("{label} is not a zip archive: {e}");
    let zip = zip::ZipArchive::new(reader).map_err(not_zip)?;
    let start = zip.central_directory_start();
    let mut reader = zip.into_inner();
    let names = central_directory_names(&mut reader, start, limits.max_entries)
        .map_err(|e| format!("{label}: its central directory cannot be read: {e}"))?;
    if names.len() > limits.max_entries {
        return Err(format!("{label}: more than the limit of {} entries", limits.max_entries));
    }
    // A folder entry "a/" and a file "a" are one name too.
    let mut seen = std::collections::HashSet::new();
    for name in &names {
        let trimmed = name.strip_suffix(b"/").unwrap_or(name);
        if !seen.insert(trimmed) {
            return Err(format!("{label}: the entry '{}' appears twice", String::from_utf8_lossy(name)));
        }
    }
    let mut zip = zip::ZipArchive::new(reader).map_err(not_zip)?;
    check_entries(&mut zip, label, limits)?;
    Ok(zip)
}

/// Reads one entry, at most `limit` bytes of it (the sizes the headers state are not trusted).
pub fn read_entry<R: Read + Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
    limit: u64,
    label: &str,
) -> Result<Vec<u8>, String> {
    let entry = zip.by_name(name).map_err(|e| format!("no {name} in {label}: {e}"))?;
    let mut bytes = Vec::new();
    entry.take(limit + 1).read_to_end(&mut bytes).map_err(|e| format!("{label}: {name}: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("{label}: {name} is larger than the limit of {limit} bytes"));
    }
    Ok(bytes)
}

/// Unpacks the entries of a checked archive that `wanted` names into `folder`: plain files and folders
/// only, each at most the entry limit and all together at most the total, counted as they are written.
pub fn unpack<R: Read + Seek>(
    zip: &mut zip::ZipArchive<R>,
    folder: &Path,
    label: &str,
    limits: &Limits,
    wanted: impl Fn(&str) -> bool,
) -> Result<(), String> {
    let mut written: u64 = 0;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| format!("{label}: entry {i}: {e}"))?;
        let name = entry.name().to_string();
        if !wanted(&name) {
            continue;
        }
        // check_entries refused every other kind of path; enclosed_name is the zip crate's own guard.
        let relative =
            entry.enclosed_name().ok_or_else(|| format!("{label}: the entry '{name}' would leave the folder"))?;
        let target = folder.join(relative);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| format!("{label}: cannot make {name}: {e}"))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{label}: cannot make the folder of {name}: {e}"))?;
        }
        // create_new: never open what is already there (a link planted by an earlier entry, say).
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&target)
            .map_err(|e| format!("{label}: cannot write {name}: {e}"))?;
        let allowed = limits.max_entry_bytes.min(limits.max_total_bytes - written.min(limits.max_total_bytes));
        let copied = std::io::copy(&mut (&mut entry).take(allowed + 1), &mut file)
            .map_err(|e| format!("{label}: cannot unpack {name}: {e}"))?;
        if copied > allowed {
            return Err(format!("{label}: {name} unpacks to more than its headers say, past the limits"));
        }
        written += copied;
        file.flush().map_err(|e| format!("{label}: {name}: {e}"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_names_and_inside_paths() {
        for name in ["GyroscopePlant", "Feedthrough", "a_b-c.1"] {
            assert!(is_plain_name(name), "{name}");
        }
        for name in ["", ".", "..", "../x", "a/b", "a\\b", ".hidden", "x y", "/abs"] {
            assert!(!is_plain_name(name), "{name}");
        }
        for path in ["resources/GyroscopePlant.fmu", "binaries/linux64/x.so", "a"] {
            assert!(is_inside(path), "{path}");
        }
        for path in ["", "/etc/passwd", "../x", "a/../../b", "a\\..\\b", "./a/.."] {
            assert!(!is_inside(path), "{path}");
        }
    }
}

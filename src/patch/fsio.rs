//! The one way anacomp writes a file, and the one way it reads one.
//!
//! Every file anacomp writes (patches, sheets, CSV, plots, explain handouts,
//! the server's Save) goes through [`replace`]: what it promises is stated in
//! `docs/files.md`, and here:
//!
//! - **Atomic.** The new content goes to a temporary file in the target's
//!   own directory, is flushed to disk, and is renamed over the target:
//!   a reader (or a crash) sees the old file or the new one, never half of
//!   one. The directory is flushed after the rename.
//! - **Symbolic links are followed**, hop by hop (at most [`MAX_LINKS`]), to
//!   the file they name; that file is replaced, in its own directory, and
//!   the link stays a link. A dangling link creates the file it names.
//! - **Only regular files are replaced.** A directory, device (`/dev/full`,
//!   `/dev/stdout`), fifo or socket is refused: renaming over it would put a
//!   regular file where the device was. Standard output is spelt `-` (the
//!   command line handles it; this module never sees it).
//! - **A read-only file is refused** (no write bit in its mode), even where
//!   the directory would allow the rename (and as root, which may write
//!   anything): the user said "do not change this".
//! - **A file with several hard links is refused.** An atomic rename makes a
//!   new file under one name and leaves the other names with the old text,
//!   silently splitting what the user linked; writing in place would keep
//!   the link but lose atomicity. anacomp does neither and says so (git and
//!   most editors' "backup by rename" split links silently; we prefer to
//!   ask).
//! - **Mode and owner are kept**: the replacement gets the old file's
//!   permission bits (and, where the process may, its owner and group); a
//!   new file gets `0666` less the umask, like any ordinary write.
//!
//! Concurrent edits of one file are serialised by [`Locked`]: an advisory
//! lock (`flock`) on the file held for the read-modify-write, and the bytes
//! on disk compared again just before the rename, so that an edit made by
//! another program meanwhile is reported ([`is_conflict`]) and never lost
//! silently.
//!
//! Reading is bounded: [`read_bounded`] refuses a file larger than
//! [`max_file_bytes`] (`/dev/zero` included) before it allocates for it.

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// Symbolic links followed before a path is refused as a loop (Linux's
/// own limit, `MAXSYMLINKS`).
pub const MAX_LINKS: usize = 40;

/// The largest file anacomp reads by default: 64 MiB. A patch or a sheet is
/// a few kilobytes; the limit is there so that a wrong path (`/dev/zero`, a
/// disk image) fails at once instead of filling the memory.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 64 << 20;

/// The environment variable that raises (or lowers) [`DEFAULT_MAX_FILE_BYTES`].
pub const MAX_FILE_BYTES_VAR: &str = "ANACOMP_MAX_FILE_BYTES";

/// The read limit in force: `ANACOMP_MAX_FILE_BYTES` if it is set to a
/// whole number of bytes, else [`DEFAULT_MAX_FILE_BYTES`].
pub fn max_file_bytes() -> u64 {
    limit_from_env(MAX_FILE_BYTES_VAR, DEFAULT_MAX_FILE_BYTES)
}

/// One of anacomp's documented limits: the whole number in the environment
/// variable `var` if it is set to one, else `default` (`docs/files.md`
/// lists every limit and its variable).
pub fn limit_from_env<T: std::str::FromStr>(var: &str, default: T) -> T {
    std::env::var(var)
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(default)
}

/// Read a whole file, refusing one larger than [`max_file_bytes`]. Works on
/// pipes and devices too (it stops reading one byte past the limit).
///
/// # Errors
/// The file cannot be opened or read, or is too large (the message names
/// the limit and `ANACOMP_MAX_FILE_BYTES`).
pub fn read_bounded(path: &Path) -> io::Result<Vec<u8>> {
    read_from(File::open(path)?)
}

fn read_from(mut f: impl Read) -> io::Result<Vec<u8>> {
    let limit = max_file_bytes();
    let mut buf = Vec::new();
    (&mut f)
        .take(limit.saturating_add(1))
        .read_to_end(&mut buf)?;
    if buf.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "the file is larger than the {limit} bytes anacomp reads (set {MAX_FILE_BYTES_VAR} to raise the limit)"
            ),
        ));
    }
    Ok(buf)
}

/// Where a write to `path` lands: the file at the end of its symbolic
/// links, and that file's metadata if it exists.
#[derive(Debug)]
pub struct Target {
    /// The file to replace (or create), after every link.
    pub path: PathBuf,
    /// Its metadata (not following links): `None` for a new file.
    pub existing: Option<Metadata>,
}

impl Target {
    /// The directory the temporary file goes in: the target's own.
    fn dir(&self) -> PathBuf {
        match self.path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

fn refuse(kind: io::ErrorKind, msg: String) -> io::Error {
    io::Error::new(kind, msg)
}

/// Follow `path`'s symbolic links to the file a write should replace, and
/// check that replacing it is allowed.
///
/// # Errors
/// A loop of links; a target that is not a regular file, is read-only or
/// has several hard links (each with a message that says why and what to
/// do); an I/O error looking at it.
pub fn resolve(path: &Path) -> io::Result<Target> {
    let mut p = path.to_path_buf();
    for _ in 0..=MAX_LINKS {
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Ok(Target {
                    path: p,
                    existing: None,
                })
            }
            Err(e) => return Err(e),
        };
        if meta.file_type().is_symlink() {
            let to = std::fs::read_link(&p)?;
            p = match p.parent() {
                Some(dir) if to.is_relative() => dir.join(to),
                _ => to,
            };
            continue;
        }
        check_replaceable(&p, &meta, path != p)?;
        return Ok(Target {
            path: p,
            existing: Some(meta),
        });
    }
    Err(refuse(
        io::ErrorKind::InvalidInput,
        format!("more than {MAX_LINKS} symbolic links (a loop?): nothing written"),
    ))
}

/// What a file that is not regular is, for the message.
fn kind_name(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a fifo (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

fn check_replaceable(p: &Path, meta: &Metadata, linked: bool) -> io::Result<()> {
    let via = if linked {
        format!(" (the link's target {})", p.display())
    } else {
        String::new()
    };
    if !meta.file_type().is_file() {
        return Err(refuse(
            io::ErrorKind::InvalidInput,
            format!(
                "is {}{via}, not a regular file: anacomp replaces only regular files (write `-` for standard output)",
                kind_name(meta)
            ),
        ));
    }
    if meta.permissions().readonly() {
        return Err(refuse(
            io::ErrorKind::PermissionDenied,
            format!(
                "is read-only{via}{}: anacomp does not replace a read-only file (make it writable, `chmod u+w`, to allow it)",
                mode_text(meta)
            ),
        ));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if meta.nlink() > 1 {
            return Err(refuse(
                io::ErrorKind::InvalidInput,
                format!(
                    "has {} hard links{via}: replacing it atomically would leave the other names with the old content; anacomp refuses (give it a file of its own first: `cp F F.new && mv F.new F`)",
                    meta.nlink()
                ),
            ));
        }
    }
    Ok(())
}

fn mode_text(meta: &Metadata) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        format!(" (mode {:04o})", meta.permissions().mode() & 0o7777)
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        String::new()
    }
}

/// Have `render` write a temporary file beside the target of `path` (named
/// with `suffix`, which some renderers need for the format), flush it, and
/// rename it over the target, as the module documentation says.
///
/// # Errors
/// As [`resolve`]; `render`'s error; an I/O error creating, flushing or
/// renaming the file (the temporary file is removed on any failure).
pub fn replace<E>(
    path: &Path,
    suffix: &str,
    render: impl FnOnce(&Path) -> Result<(), E>,
    io: impl Fn(io::Error) -> E,
) -> Result<(), E> {
    let target = resolve(path).map_err(&io)?;
    let tmp = render_temp(&target, suffix, render, &io)?;
    finish(&target, tmp).map_err(io)
}

/// Write `bytes` to `path`, as [`replace`].
///
/// # Errors
/// As [`replace`].
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    replace(path, "", |tmp| std::fs::write(tmp, bytes), |e| e)
}

fn render_temp<E>(
    target: &Target,
    suffix: &str,
    render: impl FnOnce(&Path) -> Result<(), E>,
    io: &impl Fn(io::Error) -> E,
) -> Result<tempfile::TempPath, E> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(".anacomp-").suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    if target.existing.is_none() {
        // `--csv out/osc.csv` in a fresh directory: make `out/`, as a user expects
        std::fs::create_dir_all(target.dir()).map_err(io)?;
    }
    let tmp = builder
        .tempfile_in(target.dir())
        .map_err(io)?
        .into_temp_path();
    render(&tmp)?;
    File::open(&tmp).and_then(|f| f.sync_all()).map_err(io)?;
    if let Some(meta) = &target.existing {
        std::fs::set_permissions(&tmp, meta.permissions()).map_err(io)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            // keeping the owner needs the right to give the file away
            // (root, or the same owner): where it is not granted, the new
            // file is the writer's, as with any editor
            let _ = std::os::unix::fs::chown(&tmp, Some(meta.uid()), Some(meta.gid()));
        }
    }
    Ok(tmp)
}

fn finish(target: &Target, tmp: tempfile::TempPath) -> io::Result<()> {
    tmp.persist(&target.path).map_err(|e| e.error)?;
    // the rename itself reaches the disk only with its directory
    if let Ok(d) = File::open(target.dir()) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Another program changed the file between the read and the write of an
/// edit (see [`Locked::replace`]).
#[derive(Debug, thiserror::Error)]
#[error("changed on disk while the edit was being made (by another program): not overwritten; nothing was lost, run the edit again")]
pub struct Conflict;

/// Whether an error of [`Locked::replace`] is a [`Conflict`].
pub fn is_conflict(e: &io::Error) -> bool {
    e.get_ref().is_some_and(|i| i.is::<Conflict>())
}

/// A file held for a read-modify-write: an exclusive advisory lock
/// (`flock`) on it, so that another anacomp editing it waits, and its bytes
/// as they were read.
#[derive(Debug)]
pub struct Locked {
    target: Target,
    /// Holds the lock until dropped (after the rename).
    _file: File,
    bytes: Vec<u8>,
}

/// Attempts at locking a file another process keeps replacing.
const LOCK_TRIES: usize = 100;

impl Locked {
    /// Lock the file `path` names (after its links) and read it. The lock
    /// is taken on the file itself; if another writer renamed a new file
    /// into place while this one waited, it locks the new one instead.
    ///
    /// # Errors
    /// As [`resolve`] (the file must exist); it cannot be opened, locked
    /// or read; it is larger than [`max_file_bytes`].
    pub fn open(path: &Path) -> io::Result<Locked> {
        for attempt in 0..LOCK_TRIES as u64 {
            if attempt > 0 {
                // the other writer renamed a new file in while this one
                // waited: give its next write room (0.1 ms more each time,
                // half a second over every attempt), or a writer saving in
                // a loop could win every race
                std::thread::sleep(std::time::Duration::from_micros(100 * attempt));
            }
            let target = resolve(path)?;
            let file = File::open(&target.path)?;
            lock_exclusive(&file)?;
            // the lock is on this inode: is it still the one at the path?
            let now = resolve(path)?;
            if !same_file(&file.metadata()?, now.existing.as_ref()) {
                continue;
            }
            let bytes = read_from(&file)?;
            return Ok(Locked {
                target: now,
                _file: file,
                bytes,
            });
        }
        Err(io::Error::other(
            "another program keeps replacing the file: could not lock it",
        ))
    }

    /// The bytes as read under the lock.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Replace the file with `new`, unless its bytes on disk are no longer
    /// those read (a program that does not take the lock wrote it): then
    /// nothing is written and the error is a [`Conflict`]. The lock is
    /// held through the rename and released when `self` is dropped.
    ///
    /// # Errors
    /// A [`Conflict`]; as [`replace`].
    pub fn replace(&self, new: &[u8]) -> io::Result<()> {
        let tmp = render_temp(&self.target, "", |tmp| std::fs::write(tmp, new), &|e| e)?;
        // compared as late as can be: right before the rename
        match read_bounded(&self.target.path) {
            Ok(now) if now == self.bytes => {}
            Ok(_) => return Err(io::Error::other(Conflict)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Err(io::Error::other(Conflict))
            }
            Err(e) => return Err(e),
        }
        finish(&self.target, tmp)
    }
}

#[cfg(unix)]
fn lock_exclusive(f: &File) -> io::Result<()> {
    rustix::fs::flock(f, rustix::fs::FlockOperation::LockExclusive).map_err(io::Error::from)
}

#[cfg(not(unix))]
fn lock_exclusive(_: &File) -> io::Result<()> {
    // no advisory lock here: the compare before the rename still catches
    // most concurrent writes
    Ok(())
}

fn same_file(a: &Metadata, b: Option<&Metadata>) -> bool {
    let Some(b) = b else { return false };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        a.dev() == b.dev() && a.ino() == b.ino()
    }
    #[cfg(not(unix))]
    {
        a.len() == b.len() && a.modified().ok() == b.modified().ok()
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn mode(p: &Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o777
    }

    #[test]
    fn new_files_get_the_mode_of_an_ordinary_write_and_replaced_ones_keep_theirs() {
        let d = tempfile::tempdir().unwrap();
        let plain = d.path().join("plain.txt");
        std::fs::write(&plain, "x").unwrap();
        let atomic = d.path().join("atomic.txt");
        write(&atomic, b"y").unwrap();
        assert_eq!(mode(&atomic), mode(&plain), "not tempfile's 0600");
        std::fs::set_permissions(&atomic, std::fs::Permissions::from_mode(0o640)).unwrap();
        write(&atomic, b"z").unwrap();
        assert_eq!(mode(&atomic), 0o640);
        assert_eq!(std::fs::read_to_string(&atomic).unwrap(), "z");
        // nothing left beside it
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_symlink_is_written_through_and_stays_a_link() {
        let d = tempfile::tempdir().unwrap();
        let sub = d.path().join("real");
        std::fs::create_dir(&sub).unwrap();
        let file = sub.join("p.ron");
        std::fs::write(&file, "old").unwrap();
        let link = d.path().join("link.ron");
        std::os::unix::fs::symlink("real/p.ron", &link).unwrap();
        write(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new");
        // the temporary file was made in the target's directory: none left
        assert_eq!(std::fs::read_dir(&sub).unwrap().count(), 1);
        // a dangling link creates its target
        let dangling = d.path().join("dangling");
        std::os::unix::fs::symlink("real/new.csv", &dangling).unwrap();
        write(&dangling, b"t").unwrap();
        assert_eq!(std::fs::read_to_string(sub.join("new.csv")).unwrap(), "t");
        // a loop is refused
        let (a, b) = (d.path().join("a"), d.path().join("b"));
        std::os::unix::fs::symlink("b", &a).unwrap();
        std::os::unix::fs::symlink("a", &b).unwrap();
        let e = write(&a, b"x").unwrap_err();
        assert!(e.to_string().contains("symbolic links"), "{e}");
    }

    #[test]
    fn read_only_files_devices_directories_and_hard_links_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let ro = d.path().join("ro.ron");
        std::fs::write(&ro, "keep").unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write(&ro, b"x").unwrap_err();
        assert!(e.to_string().contains("read-only (mode 0444)"), "{e}");
        assert_eq!(std::fs::read_to_string(&ro).unwrap(), "keep");

        let e = write(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        {
            use std::os::unix::fs::FileTypeExt;
            let t = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
            assert!(t.is_char_device(), "the device is still a device");
        }

        let e = write(d.path(), b"x").unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");

        let f = d.path().join("f");
        std::fs::write(&f, "one").unwrap();
        std::fs::hard_link(&f, d.path().join("g")).unwrap();
        let e = write(&f, b"two").unwrap_err();
        assert!(e.to_string().contains("2 hard links"), "{e}");
        assert_eq!(std::fs::read_to_string(d.path().join("g")).unwrap(), "one");
    }

    #[test]
    fn reading_is_bounded_even_on_an_endless_device() {
        let e = read_from(std::io::repeat(0)).unwrap_err();
        assert!(e.to_string().contains(MAX_FILE_BYTES_VAR), "{e}");
    }

    #[test]
    fn a_locked_edit_refuses_when_the_file_changed_underneath() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("p.ron");
        std::fs::write(&f, "a").unwrap();
        let held = Locked::open(&f).unwrap();
        assert_eq!(held.bytes(), b"a");
        // a writer that takes no lock
        std::fs::write(&f, "b").unwrap();
        let e = held.replace(b"c").unwrap_err();
        assert!(is_conflict(&e), "{e}");
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "b");
        drop(held);
        let held = Locked::open(&f).unwrap();
        held.replace(b"c").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "c");
    }
}

//! Output directories that appear whole. A command writes into a fresh directory beside
//! its destination (`out/` → `.out.partial-PID-N/`) and, when everything is written,
//! puts it in the destination's place in one rename; so a failed, interrupted or
//! concurrent run never leaves a directory that mixes the files of two runs, and a
//! destination that cannot be written is reported before any work starts.
//!
//! While a command writes, it holds a lock on its destination (`.out.aftc-lock` beside
//! it, released when the process ends however it ends): a second command into the same
//! `--out` is refused at once, naming the first, instead of one result silently replacing
//! the other. Staging directories that a killed run left beside the destination are
//! removed by the next run into it.
//!
//! The previous contents of the destination are replaced as a whole. To keep a mistyped
//! `--out` from deleting unrelated files, only a directory that aftc wrote (it holds
//! [`MARKER`]), an older aftc output (`summary.json`, `campaign.json` or `replay.json` at
//! its top) or an empty directory is replaced, and never one that holds the output of
//! another aftc command below its top (a directory of its own holding [`MARKER`], such as
//! `out/campaign` inside `out`): a command never deletes what another command wrote.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The file that marks a directory as written by aftc.
pub const MARKER: &str = ".aftc-output";

/// Files by which an output of an earlier aftc version is recognised.
const LEGACY: [&str; 3] = ["summary.json", "campaign.json", "replay.json"];

/// Why an output directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// The destination exists and is not a directory.
    #[error("--out `{}` is a file, not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// The destination holds files that aftc did not write.
    #[error(
        "--out `{}` is a directory that aftc did not write (it has no {MARKER}): \
         choose another directory or empty it",
        .0.display()
    )]
    Foreign(PathBuf),
    /// The destination holds the outputs of other aftc commands below its top.
    #[error(
        "--out `{}` holds the output of another aftc command ({}), which replacing it \
         would delete: choose another directory",
        .0.display(),
        .1.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", ")
    )]
    HoldsOthers(PathBuf, Vec<PathBuf>),
    /// Another aftc process is writing the destination.
    #[error(
        "--out `{}` is being written by another aftc ({}): wait for it to finish, or \
         choose another directory",
        .0.display(),
        .1
    )]
    Busy(PathBuf, String),
    /// The destination names no directory that can be replaced (`/`, `..`).
    #[error("--out `{}` cannot be replaced: name a directory", .0.display())]
    NoName(PathBuf),
    /// A file system operation failed.
    #[error("cannot write the output `{}`: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutDirError + '_ {
    move |source| OutDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The staging directories and locks of this process, removed by [`abandon_all`].
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes every staging directory and lock of this process, for a process that quits at
/// once (a second signal): the destinations keep their previous contents.
pub fn abandon_all() {
    for p in live().drain(..) {
        let _ = std::fs::remove_dir_all(&p).or_else(|_| std::fs::remove_file(&p));
    }
}

/// The exclusive right to write a destination, from [`Staged::new`] to its commit or drop.
#[derive(Debug)]
struct Lock {
    path: PathBuf,
    _file: std::fs::File,
}

impl Lock {
    /// Takes the lock of `dest` (`.NAME.aftc-lock` in `parent`).
    fn take(dest: &Path, parent: &Path, name: &str) -> Result<Lock, OutDirError> {
        let path = parent.join(format!(".{name}.aftc-lock"));
        let file = lock_file(&path).map_err(io(&path))?.ok_or_else(|| {
            let holder = std::fs::read_to_string(&path).unwrap_or_default();
            let holder = match holder.trim() {
                "" => format!("its lock is `{}`", path.display()),
                h => format!("{h}; its lock is `{}`", path.display()),
            };
            OutDirError::Busy(dest.into(), holder)
        })?;
        use std::io::Write;
        let mut f = &file;
        let _ = f.set_len(0);
        let _ = writeln!(f, "process {}", std::process::id());
        live().push(path.clone());
        Ok(Lock { path, _file: file })
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Removed while still locked: a run waiting on it retries on the file at the path.
        let _ = std::fs::remove_file(&self.path);
        live().retain(|p| p != &self.path);
    }
}

/// Opens and locks the file at `path` (created): `None` when another process holds it.
/// The lock goes with the file's descriptor, so a killed holder releases it; the file
/// locked must still be the one at the path (a holder that finished removes it).
#[cfg(target_os = "linux")]
fn lock_file(path: &Path) -> std::io::Result<Option<std::fs::File>> {
    use rustix::fs::{FlockOperation, flock, fstat, stat};
    loop {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)?;
        match flock(&file, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(rustix::io::Errno::WOULDBLOCK) => return Ok(None),
            Err(e) => return Err(e.into()),
        }
        let (held, now) = (fstat(&file)?, stat(path));
        if now.is_ok_and(|n| (n.st_dev, n.st_ino) == (held.st_dev, held.st_ino)) {
            return Ok(Some(file));
        }
    }
}

/// Creates the file at `path`: `None` when it exists (a run that was killed leaves it
/// behind; the message names it).
#[cfg(not(target_os = "linux"))]
fn lock_file(path: &Path) -> std::io::Result<Option<std::fs::File>> {
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
    {
        Ok(f) => Ok(Some(f)),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(None),
        Err(e) => Err(e),
    }
}

/// Removes the staging directories of earlier runs into `name` in `parent`: with the lock
/// held, none of them is being written.
fn remove_stale(parent: &Path, name: &str) {
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// A fresh directory that becomes the destination on [`Staged::commit`], and is removed
/// if it is dropped uncommitted.
#[derive(Debug)]
pub struct Staged {
    dir: PathBuf,
    dest: PathBuf,
    committed: bool,
    _lock: Lock,
}

impl Staged {
    /// Checks that `dest` can be replaced and creates the fresh directory beside it
    /// (with its parents), marked as aftc's.
    ///
    /// # Errors
    /// [`OutDirError`] when `dest` is a file, a foreign directory, not writable, or being
    /// written by another process.
    pub fn new(dest: &Path) -> Result<Staged, OutDirError> {
        if dest.exists() && !dest.is_dir() {
            return Err(OutDirError::NotADirectory(dest.into()));
        }
        if dest.is_dir() {
            let others = outputs_below(dest)?;
            if !others.is_empty() {
                return Err(OutDirError::HoldsOthers(dest.into(), others));
            }
            if !replaceable(dest)? {
                return Err(OutDirError::Foreign(dest.into()));
            }
        }
        let name = dest
            .file_name()
            .ok_or_else(|| OutDirError::NoName(dest.into()))?;
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(io(&parent))?;
        let name = name.to_string_lossy();
        let lock = Lock::take(dest, &parent, &name)?;
        remove_stale(&parent, &name);
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, Ordering::Relaxed);
        let dir = parent.join(format!(".{name}.partial-{}-{n}", std::process::id()));
        std::fs::create_dir(&dir).map_err(io(dest))?;
        live().push(dir.clone());
        let staged = Staged {
            dir,
            dest: dest.into(),
            committed: false,
            _lock: lock,
        };
        let marker = staged.dir.join(MARKER);
        std::fs::write(&marker, "written by aftc\n").map_err(io(&marker))?;
        Ok(staged)
    }

    /// Where to write the output.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The destination.
    #[must_use]
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Puts the written directory in the destination's place in one rename and removes
    /// the previous contents; returns the destination.
    ///
    /// # Errors
    /// [`OutDirError::Io`] when the rename fails.
    pub fn commit(mut self) -> Result<PathBuf, OutDirError> {
        if let Some(old) = swap_into_place(&self.dir, &self.dest)? {
            // Whatever the old directory held is gone from the destination already.
            let _ = std::fs::remove_dir_all(old);
        }
        self.committed = true;
        Ok(self.dest.clone())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
        live().retain(|p| p != &self.dir);
    }
}

/// Whether `dir` may be replaced: empty, marked, or an older aftc output.
fn replaceable(dir: &Path) -> Result<bool, OutDirError> {
    let mut entries = std::fs::read_dir(dir).map_err(io(dir))?.peekable();
    if entries.peek().is_none() {
        return Ok(true);
    }
    Ok(std::iter::once(MARKER)
        .chain(LEGACY)
        .any(|f| dir.join(f).is_file()))
}

/// The directories below `dir` (not `dir` itself) that hold [`MARKER`]: outputs of other
/// aftc commands. Symbolic links are not followed.
fn outputs_below(dir: &Path) -> Result<Vec<PathBuf>, OutDirError> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).map_err(io(&d))? {
            let entry = entry.map_err(io(&d))?;
            if entry.file_type().map_err(io(&d))?.is_dir() {
                let sub = entry.path();
                if sub.join(MARKER).is_file() {
                    found.push(sub);
                } else {
                    pending.push(sub);
                }
            }
        }
    }
    found.sort();
    Ok(found)
}

/// Renames `fresh` to `dest` atomically, exchanging the two when `dest` exists; returns
/// where the previous contents are now.
#[cfg(target_os = "linux")]
fn swap_into_place(fresh: &Path, dest: &Path) -> Result<Option<PathBuf>, OutDirError> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    use rustix::io::Errno;
    loop {
        match renameat_with(CWD, fresh, CWD, dest, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(Some(fresh.to_path_buf())),
            Err(Errno::NOENT) => {}
            Err(e) => return Err(io(dest)(e.into())),
        }
        match renameat_with(CWD, fresh, CWD, dest, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(None),
            // Another run put its output there meanwhile: exchange with it.
            Err(Errno::EXIST) => {}
            Err(e) => return Err(io(dest)(e.into())),
        }
    }
}

/// Renames `fresh` to `dest`, moving an existing `dest` aside first (not atomic: the
/// destination is missing for a moment, but never mixed).
#[cfg(not(target_os = "linux"))]
fn swap_into_place(fresh: &Path, dest: &Path) -> Result<Option<PathBuf>, OutDirError> {
    let old = fresh.with_extension("old");
    let moved = match std::fs::rename(dest, &old) {
        Ok(()) => Some(old),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(io(dest)(e)),
    };
    std::fs::rename(fresh, dest).map_err(io(dest))?;
    Ok(moved)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("aftc-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_committed_directory_replaces_the_previous_one_whole() {
        let root = scratch("replace");
        let dest = root.join("out");
        let first = Staged::new(&dest).unwrap();
        std::fs::write(first.path().join("a.txt"), "1").unwrap();
        first.commit().unwrap();
        let second = Staged::new(&dest).unwrap();
        std::fs::write(second.path().join("b.txt"), "2").unwrap();
        assert!(
            dest.join("a.txt").is_file(),
            "the old output stays until the commit"
        );
        second.commit().unwrap();
        assert!(!dest.join("a.txt").exists() && dest.join("b.txt").is_file());
        let left: Vec<_> = std::fs::read_dir(&root).unwrap().collect();
        assert_eq!(
            left.len(),
            1,
            "no partial directory is left beside the output"
        );
        std::fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn an_uncommitted_directory_leaves_the_destination_alone() {
        let root = scratch("drop");
        let dest = root.join("out");
        drop(Staged::new(&dest).unwrap());
        assert!(!dest.exists());
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 0);
        std::fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn files_and_foreign_directories_are_refused_before_any_work() {
        let root = scratch("refuse");
        let file = root.join("a-file");
        std::fs::write(&file, "x").unwrap();
        assert!(matches!(
            Staged::new(&file),
            Err(OutDirError::NotADirectory(_))
        ));
        let foreign = root.join("photos");
        std::fs::create_dir(&foreign).unwrap();
        std::fs::write(foreign.join("holiday.jpg"), "x").unwrap();
        assert!(matches!(
            Staged::new(&foreign),
            Err(OutDirError::Foreign(_))
        ));
        assert!(foreign.join("holiday.jpg").is_file());
        assert!(Staged::new(&file.join("below-a-file")).is_err());
        std::fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn a_second_writer_of_one_destination_is_refused_until_the_first_is_done() {
        let root = scratch("lock");
        let dest = root.join("out");
        let first = Staged::new(&dest).unwrap();
        let e = Staged::new(&dest).unwrap_err();
        let me = format!("process {}", std::process::id());
        assert!(
            matches!(&e, OutDirError::Busy(_, h) if h.contains(&me)),
            "{e}"
        );
        first.commit().unwrap();
        Staged::new(&dest).unwrap().commit().unwrap();
        assert_eq!(names(&root), ["out"], "the lock is gone with its holder");
        // A staging directory of a killed run is removed by the next run.
        std::fs::create_dir(root.join(".out.partial-1-0")).unwrap();
        let next = Staged::new(&dest).unwrap();
        assert!(!root.join(".out.partial-1-0").exists());
        drop(next);
        assert_eq!(names(&root), ["out"]);
        std::fs::remove_dir_all(root).unwrap();
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_directory_holding_another_commands_output_is_refused() {
        let root = scratch("nested");
        let outer = root.join("out");
        let inner = outer.join("campaign");
        Staged::new(&inner).unwrap().commit().unwrap();
        // `out` was created as the parent: it is not aftc's output, but holds one.
        let e = Staged::new(&outer).unwrap_err();
        assert!(
            matches!(&e, OutDirError::HoldsOthers(_, o) if o == std::slice::from_ref(&inner)),
            "{e}"
        );
        // Nor is a marked output replaced that holds another one deeper down.
        std::fs::write(outer.join(MARKER), "written by aftc\n").unwrap();
        std::fs::create_dir_all(outer.join("a/b")).unwrap();
        std::fs::rename(&inner, outer.join("a/b/campaign")).unwrap();
        let e = Staged::new(&outer).unwrap_err();
        assert!(matches!(&e, OutDirError::HoldsOthers(..)), "{e}");
        assert!(outer.join("a/b/campaign").join(MARKER).is_file());
        // Its siblings are untouched by a command writing beside it.
        Staged::new(&root.join("simulate"))
            .unwrap()
            .commit()
            .unwrap();
        assert!(outer.join("a/b/campaign").join(MARKER).is_file());
        std::fs::remove_dir_all(root).unwrap();
    }
}

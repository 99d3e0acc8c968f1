//! Output without half-written files, and nothing left behind by a run that
//! was killed.
//!
//! Everything a command writes goes to a temporary name first, next to its
//! final place (so the rename stays on one file system); only when every file
//! has been written are they all renamed. On any failure — or when the
//! command returns early — the temporaries are removed, and so is an output
//! directory this run created, so nothing is left behind.
//!
//! A process that is killed (SIGKILL, power loss) runs no clean-up, so its
//! temporaries stay. They are recognisable: before it makes any temporary in
//! a directory, a process creates and locks `.orrery-<pid>.lock` there
//! ([`Claim`]) and holds the lock until its temporaries are gone; the lock
//! dies with the process. The next command that writes into the directory
//! [sweeps](sweep) it first: every temporary of another process
//! (`.orrery-staging-<pid>`, `.<name>.orrery-tmp-<pid>`) whose lock it can
//! take — or whose lock file does not exist, as before this scheme — is
//! removed; one whose lock is held belongs to a run that is still going and
//! is never touched. (std's advisory `File::try_lock`, `flock` on Linux; no
//! `unsafe`, no guessing from process ids.)
//!
//! * [`stdout`] prints to standard output, treating a closed pipe as done;
//! * [`write_all_or_nothing`] writes a few single files (`--svg`, `--dot`,
//!   `orrery fmu --out`);
//! * [`Staging`] collects the files of an output directory (`simulate`).
//!
//! `tests/interrupted.rs` kills `simulate` and `fmu` with SIGKILL in the
//! middle of writing and checks what the next run leaves. `orrery sweep`
//! writes its many rows through its own store (`orrery::sweep::store`:
//! atomic Parquet parts, resumed after a kill), not through this module.

use super::CliError;
use std::collections::BTreeSet;
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Prints `text` to stdout. A closed pipe (`orrery … | head`) is not an error.
pub fn stdout(text: &str) -> Result<(), CliError> {
    let mut out = io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::new(format!(
            "cannot write to standard output: {e}"
        ))),
    }
}

/// The suffix of a single file's temporary: `.name.orrery-tmp-<pid>`.
const TMP_MARK: &str = ".orrery-tmp-";
/// The name of an output directory's staging directory, before the pid.
const STAGING_PREFIX: &str = ".orrery-staging-";
/// The lock file of a process in a directory: `.orrery-<pid>.lock`.
const LOCK_PREFIX: &str = ".orrery-";
const LOCK_SUFFIX: &str = ".lock";

/// A unique temporary name in `dir` for `name`: `.name.orrery-tmp-<pid>`.
fn temp_name(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!(".{name}{TMP_MARK}{}", std::process::id()))
}

fn lock_name(pid: u32) -> String {
    format!("{LOCK_PREFIX}{pid}{LOCK_SUFFIX}")
}

/// The process that owns the directory entry `name`, if `name` is one of
/// the temporaries or lock files of this module.
fn owner_of(name: &str) -> Option<u32> {
    let digits = |d: &str| {
        (!d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            .then(|| d.parse().ok())
            .flatten()
    };
    if let Some(pid) = name.strip_prefix(STAGING_PREFIX) {
        return digits(pid);
    }
    if let Some(pid) = name
        .strip_prefix(LOCK_PREFIX)
        .and_then(|r| r.strip_suffix(LOCK_SUFFIX))
    {
        return digits(pid);
    }
    let (stem, pid) = name.rsplit_once(TMP_MARK)?;
    (stem.starts_with('.') && stem.len() > 1)
        .then(|| digits(pid))
        .flatten()
}

/// Whether the open file `file` is still the file at `path` (not removed or
/// replaced since it was opened).
fn same_file(file: &fs::File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), fs::symlink_metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.is_file()
    }
}

/// Removes from `dir` the temporaries of every other process that is no
/// longer running (see the module docs), with their lock files. Best effort
/// and silent: what cannot be read or removed is left for the next sweep.
/// Returns the names removed.
pub fn sweep(dir: &Path) -> Vec<String> {
    let me = std::process::id();
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut owned: Vec<(u32, String, bool)> = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = owner_of(&name)
            && pid != me
        {
            let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
            owned.push((pid, name, is_dir));
        }
    }
    let owners: BTreeSet<u32> = owned.iter().map(|o| o.0).collect();
    let mut removed = Vec::new();
    for pid in owners {
        let lock_path = dir.join(lock_name(pid));
        // Held while we remove: a dead owner's lock is free; if there is no
        // lock file, the owner (which creates it before any temporary and
        // removes it after the last) is gone.
        let _held = match fs::File::open(&lock_path) {
            Ok(f) => match f.try_lock() {
                Ok(()) if same_file(&f, &lock_path) => Some(f),
                // Removed (and maybe re-created) under us: look next time.
                Ok(()) => continue,
                // Held: the owner is running.
                Err(_) => continue,
            },
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(_) => continue,
        };
        let lock = lock_name(pid);
        for (_, name, is_dir) in owned.iter().filter(|o| o.0 == pid && o.1 != lock) {
            let path = dir.join(name);
            let gone = if *is_dir {
                fs::remove_dir_all(&path)
            } else {
                fs::remove_file(&path)
            };
            if gone.is_ok() {
                removed.push(name.clone());
            }
        }
        if owned.iter().any(|o| o.0 == pid && o.1 == lock) && fs::remove_file(&lock_path).is_ok() {
            removed.push(lock);
        }
    }
    removed
}

/// This process's claim on its temporaries in one directory: the file
/// `.orrery-<pid>.lock` there, locked for as long as the claim lives.
/// Made (after a [`sweep`]) before the first temporary, dropped after the
/// last is gone; dropping removes the file, then closing it releases the
/// lock.
pub struct Claim {
    path: PathBuf,
    _file: fs::File,
}

impl Claim {
    /// Sweeps `dir` and claims it for this process.
    pub fn new(dir: &Path) -> io::Result<Claim> {
        sweep(dir);
        let path = dir.join(lock_name(std::process::id()));
        let file = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                return Err(io::Error::other(format!(
                    "`{}` is locked by another process",
                    path.display()
                )));
            }
            Err(fs::TryLockError::Error(e)) => return Err(e),
        }
        Ok(Claim { path, _file: file })
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

/// The directory a path's file lives in (`.` for a bare name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// One claim per directory, however the directory is spelled.
#[derive(Default)]
struct Claims {
    held: Vec<(PathBuf, Claim)>,
}

impl Claims {
    fn claim(&mut self, dir: &Path) -> io::Result<()> {
        let key = fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        if !self.held.iter().any(|(k, _)| *k == key) {
            let claim = Claim::new(dir)?;
            self.held.push((key, claim));
        }
        Ok(())
    }
}

/// Temporary files not yet renamed; removed on drop.
#[derive(Default)]
struct Pending {
    /// (temporary, final) paths.
    files: Vec<(PathBuf, PathBuf)>,
}

impl Pending {
    /// Renames every temporary to its final path, in order.
    fn commit(&mut self) -> Result<(), CliError> {
        while !self.files.is_empty() {
            let (tmp, target) = self.files.remove(0);
            if let Err(e) = fs::rename(&tmp, &target) {
                let _ = fs::remove_file(&tmp);
                return Err(CliError::new(format!(
                    "cannot write `{}`: {e}",
                    target.display()
                )));
            }
        }
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = fs::remove_file(tmp);
        }
    }
}

/// Writes `(path, contents)` pairs: all to temporaries next to their paths,
/// then all renamed. If any write fails, none of the files is created.
///
/// Each file's directory is [claimed](Claim) first (which sweeps it), so a
/// killed run's temporaries are removed by the next one.
pub fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> Result<(), CliError> {
    // Declared before `pending`, so dropped after it: the claims outlive
    // the temporaries.
    let mut claims = Claims::default();
    let mut pending = Pending::default();
    for (path, contents) in files {
        let shown = path.display();
        let name = path
            .file_name()
            .ok_or_else(|| CliError::new(format!("cannot write `{shown}`: not a file name")))?
            .to_string_lossy()
            .into_owned();
        let dir = parent_dir(path);
        if path.is_dir() {
            return Err(CliError::new(format!(
                "cannot write `{shown}`: it is a directory"
            )));
        }
        claims
            .claim(&dir)
            .map_err(|e| CliError::new(format!("cannot write `{shown}`: {e}")))?;
        let tmp = temp_name(&dir, &name);
        // Synced before the rename, so a crash after it cannot leave a
        // final name on incomplete data.
        let written = fs::File::create(&tmp).and_then(|mut f| {
            f.write_all(contents)?;
            f.sync_all()
        });
        // Registered first, so that even a partial temporary is removed.
        pending.files.push((tmp, path.clone()));
        written.map_err(|e| CliError::new(format!("cannot write `{shown}`: {e}")))?;
    }
    pending.commit()
}

/// The files of one output directory, staged in a hidden directory inside
/// it (`.orrery-staging-<pid>`, under this process's [`Claim`] on the
/// directory) and moved into place by [`Staging::commit`].
pub struct Staging {
    /// The output directory.
    out: PathBuf,
    /// The hidden staging directory inside `out`.
    tmp: PathBuf,
    /// Paths relative to `tmp` of the staged files.
    staged: Vec<PathBuf>,
    /// Directories this run created (deepest last), removed again on failure.
    created: Vec<PathBuf>,
    /// This process's claim on `out`, taken before `tmp` is made.
    claim: Option<Claim>,
    /// Files of [`Staging::create`] not yet [finished](Staging::finished).
    unfinished: usize,
    /// Set by a successful commit.
    done: bool,
}

impl Staging {
    /// Creates `out` (and its parents) if needed and a staging directory in
    /// it, and checks that none of `targets` (file names in `out`) exists as
    /// something other than a regular file. Fails with one clear message.
    /// Removes the staging directories of killed runs from `out` first
    /// (see [`sweep`]); a running one's is left alone.
    pub fn new(out: &Path, targets: &[&str]) -> Result<Staging, CliError> {
        let shown = out.display();
        if out.as_os_str().is_empty() {
            return Err(CliError::new("the output directory must not be empty"));
        }
        let mut missing = Vec::new();
        let mut p = out;
        while !p.as_os_str().is_empty() && !p.exists() {
            missing.push(p.to_path_buf());
            match p.parent() {
                Some(parent) => p = parent,
                None => break,
            }
        }
        missing.reverse();
        let mut staging = Staging {
            out: out.to_path_buf(),
            tmp: out.join(format!("{STAGING_PREFIX}{}", std::process::id())),
            staged: Vec::new(),
            created: Vec::new(),
            claim: None,
            unfinished: 0,
            done: false,
        };
        for dir in missing {
            fs::create_dir(&dir).map_err(|e| {
                CliError::new(format!("cannot create output directory `{shown}`: {e}"))
            })?;
            staging.created.push(dir);
        }
        if !out.is_dir() {
            return Err(CliError::new(format!(
                "cannot use output directory `{shown}`: it exists and is not a directory"
            )));
        }
        for name in targets {
            let target = out.join(name);
            if target.exists() && !target.is_file() {
                return Err(CliError::new(format!(
                    "cannot write `{}`: it exists and is not a regular file",
                    target.display()
                )));
            }
        }
        let cannot = |e: io::Error| {
            CliError::new(format!("cannot write to output directory `{shown}`: {e}"))
        };
        staging.claim = Some(Claim::new(out).map_err(cannot)?);
        match fs::create_dir(&staging.tmp) {
            // Ours by name but not made by this process (a killed run's
            // with the same pid, which the sweep skips): stale.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                fs::remove_dir_all(&staging.tmp).map_err(cannot)?;
                fs::create_dir(&staging.tmp).map_err(cannot)?;
            }
            other => other.map_err(cannot)?,
        }
        Ok(staging)
    }

    /// A directory (inside the staging directory) where a renderer may put
    /// files; register them with [`Staging::adopt`].
    pub fn scratch(&self) -> &Path {
        &self.tmp
    }

    /// Writes the staged file `name` with `write`, buffered.
    pub fn write(
        &mut self,
        name: &str,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    ) -> Result<(), CliError> {
        let path = self.tmp.join(name);
        let fail = |e: io::Error| {
            CliError::new(format!(
                "cannot write `{}`: {e}",
                self.out.join(name).display()
            ))
        };
        let file = fs::File::create(&path).map_err(fail)?;
        let mut w = BufWriter::new(file);
        write(&mut w).map_err(fail)?;
        let file = w.into_inner().map_err(|e| fail(e.into_error()))?;
        file.sync_all().map_err(fail)?;
        self.staged.push(PathBuf::from(name));
        Ok(())
    }

    /// Creates the staged file `name` for a writer that runs alongside the
    /// command (on another thread: `simulate` writes `results.csv` while
    /// the run goes on) and reserves its place among the staged files.
    /// [`Staging::commit`] refuses to run until the returned [`Unfinished`]
    /// is handed back through [`Staging::finished`], which the caller does
    /// only once the writer has written and synced the whole file.
    pub fn create(&mut self, name: &str) -> Result<(fs::File, Unfinished), CliError> {
        let file = fs::File::create(self.tmp.join(name)).map_err(|e| {
            CliError::new(format!(
                "cannot write `{}`: {e}",
                self.out.join(name).display()
            ))
        })?;
        self.staged.push(PathBuf::from(name));
        self.unfinished += 1;
        Ok((
            file,
            Unfinished {
                name: name.to_string(),
            },
        ))
    }

    /// Marks a file of [`Staging::create`] complete.
    pub fn finished(&mut self, file: Unfinished) {
        debug_assert!(self.staged.iter().any(|p| *p == Path::new(&file.name)));
        self.unfinished -= 1;
    }

    /// The final path of the staged file `name` (for messages).
    pub fn final_path(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    /// Registers a file a renderer wrote under [`Staging::scratch`].
    /// The path may be absolute or relative to [`Staging::scratch`]; returns
    /// it relative to the output directory.
    pub fn adopt(&mut self, file: &Path) -> Result<PathBuf, CliError> {
        let relative = match file.strip_prefix(&self.tmp) {
            Ok(r) => r.to_path_buf(),
            Err(_) if file.is_relative() && self.tmp.join(file).is_file() => file.to_path_buf(),
            Err(_) => {
                return Err(CliError::new(format!(
                    "internal error: `{}` was not written to the staging directory",
                    file.display()
                )));
            }
        };
        self.staged.push(relative.clone());
        Ok(relative)
    }

    /// Moves every staged file to its place in the output directory and
    /// returns the final paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, CliError> {
        if self.unfinished > 0 {
            return Err(CliError::new(format!(
                "internal error: {} staged file(s) in `{}` not finished; nothing was written",
                self.unfinished,
                self.out.display()
            )));
        }
        // Everything that can be checked is checked before the first rename.
        for relative in &self.staged {
            let target = self.out.join(relative);
            if target.exists() && !target.is_file() {
                return Err(CliError::new(format!(
                    "cannot write `{}`: it exists and is not a regular file",
                    target.display()
                )));
            }
        }
        let mut pending = Pending::default();
        let mut finals = Vec::new();
        for relative in std::mem::take(&mut self.staged) {
            let target = self.out.join(&relative);
            if let Some(parent) = target.parent() {
                fs::create_dir_all(parent).map_err(|e| {
                    CliError::new(format!("cannot create `{}`: {e}", parent.display()))
                })?;
            }
            finals.push(target.clone());
            pending.files.push((self.tmp.join(&relative), target));
        }
        pending.commit()?;
        self.done = true;
        let _ = fs::remove_dir_all(&self.tmp);
        Ok(finals)
    }
}

/// A staged file that [`Staging::create`] made and whose writer has not
/// finished it yet; give it back with [`Staging::finished`].
#[must_use = "a staged file must be finished before the commit"]
#[derive(Debug)]
pub struct Unfinished {
    name: String,
}

/// How many bytes [`EarlySync`] lets accumulate before it hands them to the
/// disk.
pub const EARLY_SYNC_BYTES: u64 = 4 << 20;

/// A buffered file whose data goes to the disk while it is being written:
/// every [`EARLY_SYNC_BYTES`] a background thread syncs what has been
/// written so far (`fdatasync` on a second handle of the file), so the
/// writer keeps going and the sync of [`EarlySync::finish`] — without which
/// the file must not be renamed to its final name — has only the tail left.
/// A 24 MB `results.csv` synced in one piece at the end took 0.1–0.2 s of
/// the full-throttle run's wall time.
pub struct EarlySync {
    out: BufWriter<fs::File>,
    since_sync: u64,
    /// Wakes the syncer; `None` once it has stopped or is stopping.
    wake: Option<std::sync::mpsc::Sender<()>>,
    syncer: Option<std::thread::JoinHandle<io::Result<()>>>,
}

impl EarlySync {
    /// Wraps `file` (opened for writing).
    pub fn new(file: fs::File) -> io::Result<EarlySync> {
        let second = file.try_clone()?;
        let (wake, woken) = std::sync::mpsc::channel::<()>();
        let syncer = std::thread::Builder::new()
            .name("sync".into())
            .spawn(move || {
                while woken.recv().is_ok() {
                    // Requests that came in meanwhile are served by this sync.
                    while woken.try_recv().is_ok() {}
                    second.sync_data()?;
                }
                Ok(())
            })?;
        Ok(EarlySync {
            out: BufWriter::with_capacity(1 << 18, file),
            since_sync: 0,
            wake: Some(wake),
            syncer: Some(syncer),
        })
    }

    /// Stops the syncer and returns its result.
    fn stop_syncer(&mut self) -> io::Result<()> {
        self.wake = None;
        match self.syncer.take().map(std::thread::JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(io::Error::other("the sync thread panicked")),
            None => Ok(()),
        }
    }

    /// Writes out the buffer and syncs the whole file (data and metadata):
    /// after this the file may be renamed into place.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()?;
        self.stop_syncer()?;
        self.out.get_ref().sync_all()
    }
}

impl Write for EarlySync {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.out.write(buf)?;
        self.since_sync += n as u64;
        if self.since_sync >= EARLY_SYNC_BYTES {
            self.since_sync = 0;
            self.out.flush()?;
            // A syncer that failed has ended; its error comes from `finish`.
            if let Some(wake) = &self.wake
                && wake.send(()).is_err()
            {
                self.wake = None;
            }
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

impl Drop for EarlySync {
    fn drop(&mut self) {
        // Unfinished (a failed run): the file is discarded by whoever staged
        // it; only the thread is ended.
        let _ = self.stop_syncer();
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        let _ = fs::remove_dir_all(&self.tmp);
        // The lock file goes before the directories it may be in.
        drop(self.claim.take());
        for dir in self.created.iter().rev() {
            // Only if empty: never remove anything that was not ours.
            let _ = fs::remove_dir(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of `Staging::create` is written elsewhere; the commit refuses
    /// (and nothing is left: the output directory was this run's) until it
    /// is finished, and then moves it into place with the others, in the
    /// order they were staged.
    #[test]
    fn a_created_file_must_be_finished_before_the_commit() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o");
        let mut staging = Staging::new(&out, &["a.csv", "b.json"]).unwrap();
        let (mut file, _unfinished) = staging.create("a.csv").unwrap();
        file.write_all(b"half").unwrap();
        let e = staging.commit().expect_err("refused").to_string();
        assert!(e.contains("not finished"), "{e}");
        assert!(!out.exists(), "the run's output directory is removed again");

        let mut staging = Staging::new(&out, &["a.csv", "b.json"]).unwrap();
        let (mut file, unfinished) = staging.create("a.csv").unwrap();
        staging.write("b.json", |w| w.write_all(b"{}")).unwrap();
        file.write_all(b"t,x\n").unwrap();
        file.sync_all().unwrap();
        staging.finished(unfinished);
        let written = staging.commit().unwrap();
        assert_eq!(written, [out.join("a.csv"), out.join("b.json")]);
        assert_eq!(fs::read(out.join("a.csv")).unwrap(), b"t,x\n");
        assert_eq!(fs::read(out.join("b.json")).unwrap(), b"{}");
        let mut names: Vec<String> = fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["a.csv", "b.json"], "no temporaries left");
    }

    /// Written in pieces across several early syncs, the file holds every
    /// byte in order once finished.
    #[test]
    fn early_sync_keeps_every_byte() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big");
        let mut w = EarlySync::new(fs::File::create(&path).unwrap()).unwrap();
        let total = 2 * EARLY_SYNC_BYTES as usize + 12_345;
        let piece: Vec<u8> = (0..1000u32).map(|i| (i % 251) as u8).collect();
        let mut want = Vec::with_capacity(total);
        while want.len() < total {
            let n = piece.len().min(total - want.len());
            w.write_all(&piece[..n]).unwrap();
            want.extend_from_slice(&piece[..n]);
        }
        w.finish().unwrap();
        assert_eq!(fs::read(&path).unwrap(), want);
    }

    #[test]
    fn only_this_modules_names_have_an_owner() {
        assert_eq!(owner_of(".orrery-staging-123"), Some(123));
        assert_eq!(owner_of(".orrery-77.lock"), Some(77));
        assert_eq!(owner_of(".results.csv.orrery-tmp-9"), Some(9));
        assert_eq!(owner_of(".x.fmu.orrery-tmp-4194304"), Some(4194304));
        for other in [
            ".orrery-staging-",
            ".orrery-staging-12a",
            ".orrery-staging-notes",
            ".orrery-.lock",
            ".orrery-1.lock.bak",
            "results.csv.orrery-tmp-5",
            "..orrery-tmp-5",
            ".orrery-tmp-5",
            ".a.orrery-tmp-",
            ".a.orrery-tmp-99999999999",
            "results.csv",
        ] {
            assert_eq!(owner_of(other), None, "{other}");
        }
    }
}

//! Output without half-written files.
//!
//! Everything a command writes goes to a temporary name first, next to its
//! final place (so the rename stays on one file system); only when every file
//! has been written are they all renamed. On any failure — or when the
//! command returns early — the temporaries are removed, and so is an output
//! directory this run created, so nothing is left behind.
//!
//! * [`stdout`] prints to standard output, treating a closed pipe as done;
//! * [`write_all_or_nothing`] writes a few single files (`--svg`, `--dot`);
//! * [`Staging`] collects the files of an output directory (`simulate`).

use super::CliError;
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

/// A unique temporary name in `dir` for `name`: `.name.orrery-tmp-<pid>`.
fn temp_name(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!(".{name}.orrery-tmp-{}", std::process::id()))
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
pub fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> Result<(), CliError> {
    let mut pending = Pending::default();
    for (path, contents) in files {
        let shown = path.display();
        let name = path
            .file_name()
            .ok_or_else(|| CliError::new(format!("cannot write `{shown}`: not a file name")))?
            .to_string_lossy()
            .into_owned();
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if path.is_dir() {
            return Err(CliError::new(format!(
                "cannot write `{shown}`: it is a directory"
            )));
        }
        let tmp = temp_name(&dir, &name);
        let written = fs::write(&tmp, contents);
        // Registered first, so that even a partial temporary is removed.
        pending.files.push((tmp, path.clone()));
        written.map_err(|e| CliError::new(format!("cannot write `{shown}`: {e}")))?;
    }
    pending.commit()
}

/// The files of one output directory, staged in a hidden directory inside
/// it and moved into place by [`Staging::commit`].
pub struct Staging {
    /// The output directory.
    out: PathBuf,
    /// The hidden staging directory inside `out`.
    tmp: PathBuf,
    /// Paths relative to `tmp` of the staged files.
    staged: Vec<PathBuf>,
    /// Directories this run created (deepest last), removed again on failure.
    created: Vec<PathBuf>,
    /// Set by a successful commit.
    done: bool,
}

impl Staging {
    /// Creates `out` (and its parents) if needed and a staging directory in
    /// it, and checks that none of `targets` (file names in `out`) exists as
    /// something other than a regular file. Fails with one clear message.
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
            tmp: out.join(format!(".orrery-staging-{}", std::process::id())),
            staged: Vec::new(),
            created: Vec::new(),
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
        fs::create_dir(&staging.tmp).map_err(|e| {
            CliError::new(format!("cannot write to output directory `{shown}`: {e}"))
        })?;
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

impl Drop for Staging {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        let _ = fs::remove_dir_all(&self.tmp);
        for dir in self.created.iter().rev() {
            // Only if empty: never remove anything that was not ours.
            let _ = fs::remove_dir(dir);
        }
    }
}

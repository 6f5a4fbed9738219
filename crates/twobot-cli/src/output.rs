//! Output safety: every output a command writes is declared before it computes, checked against
//! its inputs and against the other outputs, and committed together at the end.
//!
//! The promises (docs/conventions.md, "Output safety"):
//! * an output that is one of the command's inputs — by path, through a symlink or as a hard
//!   link — is refused before anything is computed (exit 2), as are two outputs on one file and
//!   an output whose folder does not exist or cannot be written;
//! * nothing is written unless the whole command succeeded; a failed run leaves every existing
//!   file as it was;
//! * regular files are replaced atomically: a temporary file next to the *real* target (symlinks
//!   resolved first, so a link is never replaced by a file), renamed into place only after every
//!   output has been staged; if a rename fails, the outputs already renamed are restored;
//! * `-`, `/dev/stdout`, `/dev/fd/1` and `/proc/self/fd/1` are standard output (`…/2`,
//!   `/dev/stderr`: standard error); other streams and devices (`/dev/null`, pipes, other
//!   `/proc/self/fd/N`) are written directly, never renamed over.

use std::io::Write;
use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result};

use crate::io::input_err;

/// Where one output goes.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Dest {
    /// The process' standard output.
    Stdout,
    /// The process' standard error.
    Stderr,
    /// A stream or device written in place (never renamed over).
    Direct(PathBuf),
    /// A regular file, replaced atomically; the path is the real target, symlinks resolved.
    File(PathBuf),
}

/// A declared output: the flag that named it, the path as the user gave it, its destination.
struct Target {
    flag: String,
    shown: String,
    dest: Dest,
    bytes: Option<Vec<u8>>,
}

/// A handle to a declared output, returned by [`Outputs::declare`].
#[derive(Clone, Copy, Debug)]
pub struct Slot(usize);

/// A file's identity: device and inode on Unix, so hard links and symlinks compare equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FileId(u64, u64);

#[cfg(unix)]
fn file_id(path: &Path) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path)
        .ok()
        .map(|m| FileId(m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_path: &Path) -> Option<FileId> {
    None
}

/// An input file: its path as given, its canonical path and identity when it exists.
struct Input {
    shown: String,
    real: Option<PathBuf>,
    id: Option<FileId>,
}

/// The outputs of one command run: declared and checked up front, filled in while it computes,
/// written together by [`Outputs::commit`].
pub struct Outputs {
    inputs: Vec<Input>,
    targets: Vec<Target>,
    /// Stale files to remove after a successful commit (`explore --force`).
    stale: Vec<PathBuf>,
    /// Folders to create before staging (`explore --out DIR`).
    dirs: Vec<PathBuf>,
}

/// Longest chain of symlinks followed when resolving an output path.
const MAX_LINKS: usize = 40;

/// The real location of `path` (which may not exist yet): symlinks followed, including a
/// dangling last one, then the parent folder made canonical.
fn resolve(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)
                    .map_err(|e| input_err(format!("{}: cannot read link: {e}", p.display())))?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => break,
        }
    }
    if let Ok(real) = std::fs::canonicalize(&p) {
        return Ok(real);
    }
    let name = p
        .file_name()
        .ok_or_else(|| input_err(format!("{}: not a file name", path.display())))?;
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let real_dir = std::fs::canonicalize(&dir).map_err(|e| {
        input_err(format!(
            "{}: the folder {} does not exist ({e})",
            path.display(),
            dir.display()
        ))
    })?;
    Ok(real_dir.join(name))
}

/// Standard streams named by path: `Some(1)` for standard output, `Some(2)` for standard error.
fn std_stream(path: &Path) -> Option<u8> {
    let s = path.to_str()?;
    match s {
        "-" | "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1" => Some(1),
        "/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2" => Some(2),
        _ => None,
    }
}

/// Paths under `/proc` or `/dev` are streams or devices: written in place.
fn is_special(path: &Path) -> bool {
    let mut c = path.components();
    matches!(c.next(), Some(Component::RootDir))
        && matches!(c.next(), Some(Component::Normal(n)) if n == "proc" || n == "dev")
}

impl Outputs {
    /// Starts a run whose inputs are `inputs` (files that exist are compared with every output
    /// by identity; a missing one is left to the command's own reading to report).
    pub fn new<P: AsRef<Path>>(inputs: &[P]) -> Self {
        let mut out = Outputs {
            inputs: Vec::new(),
            targets: Vec::new(),
            stale: Vec::new(),
            dirs: Vec::new(),
        };
        for p in inputs {
            out.add_input(p.as_ref());
        }
        out
    }

    /// Adds one more input (e.g. frames found in a folder).
    pub fn add_input(&mut self, path: &Path) {
        self.inputs.push(Input {
            shown: path.display().to_string(),
            real: std::fs::canonicalize(path).ok(),
            id: file_id(path),
        });
    }

    /// Declares the output named by `flag`: `None` or `-` is standard output. Refuses (exit 2)
    /// an output that is an input, a second output on the same file, a folder that does not
    /// exist or cannot be written, and a path that is a folder.
    pub fn declare(&mut self, flag: &str, path: Option<&Path>) -> Result<Slot> {
        let shown = path.map_or_else(|| "-".to_owned(), |p| p.display().to_string());
        let dest = match path {
            None => Dest::Stdout,
            Some(p) => match std_stream(p) {
                Some(1) => Dest::Stdout,
                Some(_) => Dest::Stderr,
                None => {
                    let real = resolve(p)?;
                    let meta = std::fs::metadata(&real).ok();
                    if meta.as_ref().is_some_and(std::fs::Metadata::is_dir) {
                        return Err(input_err(format!("{flag} {shown}: is a folder")));
                    }
                    let regular = meta.as_ref().is_none_or(std::fs::Metadata::is_file);
                    if is_special(p) || is_special(&real) || !regular {
                        Dest::Direct(p.to_path_buf())
                    } else {
                        Dest::File(real)
                    }
                }
            },
        };
        let id = match &dest {
            Dest::File(real) | Dest::Direct(real) => file_id(real),
            _ => None,
        };
        for input in &self.inputs {
            let same_path = matches!(&dest, Dest::File(r) if input.real.as_deref() == Some(r));
            let same_file = id.is_some() && id == input.id;
            if same_path || same_file {
                return Err(input_err(format!(
                    "{flag} {shown} is the input {}: refusing to overwrite an input (choose another output path)",
                    input.shown
                )));
            }
        }
        for t in &self.targets {
            let same = match (&t.dest, &dest) {
                (Dest::Stdout, Dest::Stdout) => true,
                (Dest::File(a), Dest::File(b)) => a == b,
                (Dest::Direct(a), Dest::Direct(b)) => {
                    a == b || (id.is_some() && file_id(a) == id && !is_device_sink(a))
                }
                _ => false,
            };
            if same {
                return Err(input_err(format!(
                    "{flag} {shown} and {} {} are the same output: give each output its own path",
                    t.flag, t.shown
                )));
            }
        }
        if let Dest::File(real) = &dest {
            check_writable(flag, &shown, real)?;
        }
        self.targets.push(Target {
            flag: flag.to_owned(),
            shown,
            dest,
            bytes: None,
        });
        Ok(Slot(self.targets.len() - 1))
    }

    /// Declares an optional output: `None` declares nothing.
    pub fn declare_opt(&mut self, flag: &str, path: Option<&Path>) -> Result<Option<Slot>> {
        path.map(|p| self.declare(flag, Some(p))).transpose()
    }

    /// The contents of a declared output.
    pub fn set(&mut self, slot: Slot, bytes: Vec<u8>) {
        if let Some(t) = self.targets.get_mut(slot.0) {
            t.bytes = Some(bytes);
        }
    }

    /// The contents of an optional output, when declared.
    pub fn set_opt(
        &mut self,
        slot: Option<Slot>,
        bytes: impl FnOnce() -> Result<Vec<u8>>,
    ) -> Result<()> {
        if let Some(s) = slot {
            let b = bytes()?;
            self.set(s, b);
        }
        Ok(())
    }

    /// Declares the output folder named by `flag` (see [`OutputDir::prepare`]); an input that
    /// is one of the files the command owns in it is refused (`--force` would clear it).
    pub fn declare_dir(
        &mut self,
        flag: &str,
        dir: &Path,
        force: bool,
        owned: fn(&Path) -> bool,
    ) -> Result<OutputDir> {
        let d = OutputDir::prepare(flag, dir, force, owned)?;
        for input in &self.inputs {
            let inside = input
                .real
                .as_deref()
                .and_then(|r| r.strip_prefix(&d.real).ok());
            if inside.is_some_and(owned) {
                return Err(input_err(format!(
                    "{flag} {}: the input {} is a file this command writes there; move it out of the folder first",
                    d.shown, input.shown
                )));
            }
        }
        Ok(d)
    }

    /// Declares a file inside an output folder prepared by [`OutputDir`] and sets its contents.
    pub fn add_in_dir(&mut self, dir: &OutputDir, relative: &Path, bytes: Vec<u8>) -> Result<()> {
        let path = dir.real.join(relative);
        if let Some(parent) = path.parent()
            && !self.dirs.iter().any(|d| d == parent)
        {
            self.dirs.push(parent.to_path_buf());
        }
        let id = file_id(&path);
        if let Some(input) = self
            .inputs
            .iter()
            .find(|i| i.real.as_deref() == Some(&path) || (id.is_some() && i.id == id))
        {
            return Err(input_err(format!(
                "{} {}: would overwrite the input {}",
                dir.flag, dir.shown, input.shown
            )));
        }
        self.targets.push(Target {
            flag: dir.flag.clone(),
            shown: path.display().to_string(),
            dest: Dest::File(path),
            bytes: Some(bytes),
        });
        Ok(())
    }

    /// Stale files of an earlier run in `dir` that this run does not rewrite: removed after a
    /// successful commit (only files the command owns, as `dir`'s `owned` test says).
    pub fn clear_stale(&mut self, dir: &OutputDir) {
        let written: Vec<&Path> = self
            .targets
            .iter()
            .filter_map(|t| match &t.dest {
                Dest::File(p) => Some(p.as_path()),
                _ => None,
            })
            .collect();
        let stale: Vec<PathBuf> = dir
            .owned_files()
            .into_iter()
            .filter(|p| !written.contains(&p.as_path()))
            .collect();
        self.stale.extend(stale);
    }

    /// Writes every output: regular files are staged next to their targets, streams written,
    /// then the staged files renamed into place together. Nothing is written for an output
    /// whose contents were never set.
    pub fn commit(self) -> Result<()> {
        for d in &self.dirs {
            std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
        }
        // 1. Stage every regular file.
        let mut staged = Vec::new();
        for t in &self.targets {
            if let (Dest::File(real), Some(bytes)) = (&t.dest, &t.bytes) {
                staged.push((real.clone(), stage(real, bytes)?));
            }
        }
        // 2. Streams and devices (cannot be staged).
        for t in &self.targets {
            let Some(bytes) = &t.bytes else { continue };
            match &t.dest {
                Dest::Stdout => {
                    let mut out = std::io::stdout().lock();
                    out.write_all(bytes)
                        .and_then(|()| out.flush())
                        .context("cannot write standard output")?;
                }
                Dest::Stderr => {
                    let mut err = std::io::stderr().lock();
                    err.write_all(bytes)
                        .and_then(|()| err.flush())
                        .context("cannot write standard error")?;
                }
                Dest::Direct(p) => {
                    let mut f = std::fs::OpenOptions::new()
                        .write(true)
                        .open(p)
                        .with_context(|| format!("cannot open {}", p.display()))?;
                    f.write_all(bytes)
                        .and_then(|()| f.flush())
                        .with_context(|| format!("cannot write {}", p.display()))?;
                }
                Dest::File(_) => {}
            }
        }
        // 3. Rename the staged files into place; on a failure restore those already renamed.
        let mut done: Vec<(PathBuf, Option<PathBuf>)> = Vec::new();
        for (real, tmp) in staged {
            let backup = backup_of(&real);
            if let Err(e) = tmp.persist(&real) {
                let why = e.error.to_string();
                drop(e.file);
                for (path, b) in done.into_iter().rev() {
                    restore(&path, b.as_deref());
                }
                if let Some(b) = backup {
                    let _ = std::fs::remove_file(b);
                }
                return Err(anyhow::anyhow!("cannot write {}: {why}", real.display()));
            }
            done.push((real, backup));
        }
        for (_, b) in done {
            if let Some(b) = b {
                let _ = std::fs::remove_file(b);
            }
        }
        for p in &self.stale {
            std::fs::remove_file(p).with_context(|| format!("cannot remove {}", p.display()))?;
        }
        Ok(())
    }
}

/// `/dev/null`-like sinks may be named twice without harm.
fn is_device_sink(p: &Path) -> bool {
    p == Path::new("/dev/null")
}

/// An output folder's target must be a writable folder: checked by creating (and removing) a
/// temporary file in it.
fn check_writable(flag: &str, shown: &str, real: &Path) -> Result<()> {
    let dir = real.parent().unwrap_or(Path::new("/"));
    tempfile::NamedTempFile::new_in(dir).map(drop).map_err(|e| {
        input_err(format!(
            "{flag} {shown}: cannot write in {}: {e}",
            dir.display()
        ))
    })
}

/// Writes `bytes` to a temporary file beside `real`, with the permissions `real` has (or an
/// ordinary new file's).
fn stage(real: &Path, bytes: &[u8]) -> Result<tempfile::NamedTempFile> {
    let dir = real.parent().unwrap_or(Path::new("/"));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot create a file in {}", dir.display()))?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.flush())
        .with_context(|| format!("cannot write {}", real.display()))?;
    let perms = std::fs::metadata(real)
        .map(|m| m.permissions())
        .ok()
        .or_else(default_permissions);
    if let Some(perms) = perms {
        tmp.as_file()
            .set_permissions(perms)
            .with_context(|| format!("cannot set permissions of {}", real.display()))?;
    }
    Ok(tmp)
}

/// A hard link to the file about to be replaced, so a failed commit can put it back.
fn backup_of(real: &Path) -> Option<PathBuf> {
    if !real.is_file() {
        return None;
    }
    let dir = real.parent()?;
    let name = real.file_name()?.to_string_lossy();
    (0..100).find_map(|k| {
        let b = dir.join(format!(".{name}.twobot-backup-{}-{k}", std::process::id()));
        std::fs::hard_link(real, &b).ok().map(|()| b)
    })
}

/// Undoes one rename: the backup back in place, or the new file removed when there was none.
fn restore(path: &Path, backup: Option<&Path>) {
    match backup {
        Some(b) => {
            let _ = std::fs::rename(b, path);
        }
        None => {
            let _ = std::fs::remove_file(path);
        }
    }
}

#[cfg(unix)]
fn default_permissions() -> Option<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Some(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn default_permissions() -> Option<std::fs::Permissions> {
    None
}

/// An output folder (`explore --out DIR`): refused when it holds anything unless `force`, and
/// then only files the command owns are cleared.
pub struct OutputDir {
    flag: String,
    shown: String,
    real: PathBuf,
    owned: fn(&Path) -> bool,
}

impl OutputDir {
    /// Checks `dir` before computing: it does not exist (it is created at commit, in a folder
    /// that must exist), or it is an empty folder, or `force` is given. `owned` tells the files
    /// (paths relative to `dir`) the command writes.
    fn prepare(flag: &str, dir: &Path, force: bool, owned: fn(&Path) -> bool) -> Result<Self> {
        let shown = dir.display().to_string();
        let real = resolve(dir)?;
        match std::fs::metadata(&real) {
            Ok(m) if !m.is_dir() => {
                return Err(input_err(format!(
                    "{flag} {shown}: exists and is not a folder"
                )));
            }
            Ok(_) => {
                let entries: Vec<_> = std::fs::read_dir(&real)
                    .map_err(|e| input_err(format!("{flag} {shown}: cannot read: {e}")))?
                    .flatten()
                    .collect();
                if !entries.is_empty() && !force {
                    return Err(input_err(format!(
                        "{flag} {shown}: the folder is not empty ({} entries); choose a new folder, or give --force to replace the files of an earlier run (other files are kept)",
                        entries.len()
                    )));
                }
                tempfile::NamedTempFile::new_in(&real)
                    .map(drop)
                    .map_err(|e| input_err(format!("{flag} {shown}: cannot write in it: {e}")))?;
            }
            Err(_) => {
                let parent = real.parent().unwrap_or(Path::new("/"));
                tempfile::NamedTempFile::new_in(parent)
                    .map(drop)
                    .map_err(|e| {
                        input_err(format!(
                            "{flag} {shown}: cannot create it in {}: {e}",
                            parent.display()
                        ))
                    })?;
            }
        }
        Ok(OutputDir {
            flag: flag.to_owned(),
            shown,
            real,
            owned,
        })
    }

    /// Files under the folder (one level of sub-folders) that the command owns.
    fn owned_files(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        let mut walk = |dir: &Path, rel: &Path| -> Vec<(PathBuf, PathBuf)> {
            let mut sub = Vec::new();
            for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                let (path, name) = (e.path(), e.file_name());
                let rel = rel.join(&name);
                match e.file_type() {
                    Ok(t) if t.is_dir() => sub.push((path, rel)),
                    Ok(t) if t.is_file() && (self.owned)(&rel) => found.push(path),
                    _ => {}
                }
            }
            sub
        };
        let subs = walk(&self.real, Path::new(""));
        for (path, rel) in subs {
            walk(&path, &rel);
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_streams_are_recognised_by_name() {
        for p in ["-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"] {
            assert_eq!(std_stream(Path::new(p)), Some(1), "{p}");
        }
        assert_eq!(std_stream(Path::new("/dev/stderr")), Some(2));
        assert_eq!(std_stream(Path::new("out.csv")), None);
        assert!(is_special(Path::new("/proc/self/fd/7")) && is_special(Path::new("/dev/null")));
        assert!(!is_special(Path::new("dev/null")) && !is_special(Path::new("/tmp/x")));
    }
}

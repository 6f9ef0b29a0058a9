//! Files and folders written under a temporary name beside their target and renamed into
//! place, so a failed, killed or concurrent run never leaves a partial file or a folder that
//! mixes two runs, and never clobbers an earlier result.
//!
//! - [`AtomicFile`]: one file, renamed into place by [`AtomicFile::commit`].
//! - [`StagedDir`]: a folder (a scenario's traces and indices), put in place as a whole by
//!   [`StagedDir::commit`]; until then the old folder, if any, stays as it was.
//! - Every temporary path of this process is registered until it is committed or dropped;
//!   [`remove_pending`] deletes them all (what a signal handler calls before exiting). A
//!   process killed outright leaves its temporary paths behind; [`clean_stale`] removes those
//!   of processes that no longer exist, and [`StagedDir::create`] calls it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::{Error, Result};

/// The temporary paths of this process not yet committed or removed.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The inputs of this process that no output may replace: each one's real path, device and
/// inode ([`protect_input`]).
static INPUTS: Mutex<Vec<(PathBuf, u64, u64)>> = Mutex::new(Vec::new());

/// Marks `path` as an input of this process: from now on an [`AtomicFile`] refuses to replace
/// it (through a link or another spelling too), and a [`StagedDir`] refuses to replace a
/// folder that holds it. The CLI marks every file it reads; a path that cannot be read is
/// left out (nothing to protect).
pub fn protect_input(path: &Path) {
    if let (Ok(real), Some((dev, ino))) = (
        std::fs::canonicalize(path),
        std::fs::metadata(path).ok().as_ref().and_then(file_id),
    ) && let Ok(mut inputs) = INPUTS.lock()
    {
        inputs.push((real, dev, ino));
    }
}

/// A file's identity, its device and inode: the same for every link and spelling of its path
/// (`None` where the platform has no inodes).
fn file_id(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        None
    }
}

/// The protected input that `meta` is, if it is one.
fn protected_file(meta: &std::fs::Metadata) -> Option<PathBuf> {
    let id = file_id(meta)?;
    let inputs = INPUTS.lock().ok()?;
    inputs
        .iter()
        .find(|(_, dev, ino)| (*dev, *ino) == id)
        .map(|(p, ..)| p.clone())
}

/// A protected input inside the folder `dir`, if one is.
fn protected_inside(dir: &Path) -> Option<PathBuf> {
    let real = std::fs::canonicalize(dir).ok()?;
    let inputs = INPUTS.lock().ok()?;
    inputs
        .iter()
        .find(|(p, ..)| p.starts_with(&real))
        .map(|(p, ..)| p.clone())
}

/// A counter that keeps the staging folders of one process apart.
static STAGED: AtomicUsize = AtomicUsize::new(0);

fn register(path: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.push(path.to_path_buf());
    }
}

fn unregister(path: &Path) {
    if let Ok(mut p) = PENDING.lock() {
        p.retain(|q| q != path);
    }
}

/// Removes every temporary file and folder this process has not committed yet. Safe to call
/// from a signal handler's thread (as `ctrlc` runs it); outputs already committed stay.
pub fn remove_pending() {
    let paths = match PENDING.lock() {
        Ok(mut p) => std::mem::take(&mut *p),
        Err(_) => return,
    };
    for p in paths {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(&p);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// The process id in a temporary name written by this module, if it is one:
/// `.NAME.tmpPID` (a file) or `.twip-NAME.PID.N.tmp` / `.twip-NAME.PID.N.old` (a folder).
fn temp_owner(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    if let Some(rest) = name.strip_prefix(".twip-") {
        let mut parts = rest.rsplit('.');
        let ext = parts.next()?;
        if ext != "tmp" && !ext.starts_with("old") {
            return None;
        }
        parts.next()?.parse::<usize>().ok()?;
        return parts.next()?.parse().ok();
    }
    let i = name.rfind(".tmp")?;
    name[i + 4..].parse().ok()
}

/// Removes the temporary files and folders in `dir` left by processes that no longer exist
/// (a run killed by SIGKILL or a power cut). Needs `/proc` to tell a live process from a dead
/// one; without it, nothing is removed. Returns the paths removed.
pub fn clean_stale(dir: &Path) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    if !Path::new("/proc/self").exists() {
        return removed;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = temp_owner(&name) else {
            continue;
        };
        if pid == me || Path::new(&format!("/proc/{pid}")).exists() {
            continue;
        }
        let path = e.path();
        let gone = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if gone.is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// Where an output path leads: a symbolic link is followed, so that its target is written and
/// the link kept; a link that leads nowhere is refused.
fn resolve(target: &Path) -> Result<PathBuf> {
    match std::fs::symlink_metadata(target) {
        Ok(m) if m.file_type().is_symlink() => {
            std::fs::canonicalize(target).map_err(|source| Error::Create {
                path: target.to_path_buf(),
                source: std::io::Error::new(
                    source.kind(),
                    format!("a symbolic link that leads nowhere ({source})"),
                ),
            })
        }
        _ => Ok(target.to_path_buf()),
    }
}

/// The folder a path is in (`.` for a bare name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Whether `meta` (an output's) and the file at `input` are one file: the same device and
/// inode, so a hard link, a symbolic link or another spelling of the path is caught.
fn same_file(meta: &std::fs::Metadata, input: &Path) -> bool {
    file_id(meta).is_some_and(|id| {
        std::fs::metadata(input)
            .ok()
            .as_ref()
            .and_then(file_id)
            .is_some_and(|other| other == id)
    })
}

/// Checks an output file's path before any work, so that a command refuses at once what it
/// would otherwise refuse (or destroy) at the end:
/// - the same file as one of `inputs` (compared by device and inode) is refused;
/// - a folder is refused, and so is a path whose folder does not exist;
/// - a symbolic link is followed (its target is written, the link kept); one that leads
///   nowhere is refused;
/// - a special file (a FIFO, `/dev/null`) is accepted: [`AtomicFile`] writes through it.
///
/// `flag` names the path in the message (`--out`, `--plot`, …).
///
/// # Errors
/// [`Error::Output`], naming `flag`, the path and why.
pub fn check_output(path: &Path, flag: &str, inputs: &[&Path]) -> Result<()> {
    if path.as_os_str().is_empty() {
        return Err(Error::output(flag, path, "an empty path"));
    }
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        // A FIFO or a device, perhaps behind a link (`/dev/stdout`): written through.
        return Ok(());
    }
    let real = resolve(path)
        .map_err(|_| Error::output(flag, path, "is a symbolic link that leads nowhere"))?;
    let folder = parent_of(&real);
    if !folder.is_dir() {
        return Err(Error::output(
            flag,
            path,
            format!("the folder {} does not exist", folder.display()),
        ));
    }
    if let Ok(meta) = std::fs::metadata(&real) {
        if meta.is_dir() {
            return Err(Error::output(flag, path, "is a folder, not a file"));
        }
        if let Some(input) = inputs.iter().find(|i| same_file(&meta, i)) {
            return Err(Error::output(
                flag,
                path,
                format!(
                    "is the input {}: twip never writes over its inputs; choose another path",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Whether two output paths name one file (compared as written, then as resolved), for
/// refusing two outputs of one command that would write each other's file.
#[must_use]
pub fn same_path(a: &Path, b: &Path) -> bool {
    a == b
        || matches!(
            (std::path::absolute(a), std::path::absolute(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

/// Checks an output folder's path before any work: a file there is refused (twip replaces a
/// folder it wrote, never a file), and so is a folder that is one of `inputs`.
///
/// # Errors
/// [`Error::Output`], naming `flag`.
pub fn check_output_dir(dir: &Path, flag: &str, inputs: &[&Path]) -> Result<()> {
    if dir.as_os_str().is_empty() {
        return Err(Error::output(flag, dir, "an empty path"));
    }
    if let Ok(meta) = std::fs::metadata(dir) {
        if !meta.is_dir() {
            return Err(Error::output(
                flag,
                dir,
                "is a file, not a folder: twip writes a folder there and does not replace a file",
            ));
        }
        if let Some(input) = inputs.iter().find(|i| same_file(&meta, i)) {
            return Err(Error::output(
                flag,
                dir,
                format!(
                    "is the input folder {}: choose another folder",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Whether a file of an earlier `twip sweep` (`sweep.csv`, `sweep_summary.csv`,
/// `sweep.json` and their shards) is named `name`: a run that replaces a scenario's folder
/// keeps them.
fn is_sweep_file(name: &str) -> bool {
    name.starts_with("sweep") && (name.ends_with(".csv") || name.ends_with(".json"))
}

/// A folder created for outputs, removed again when dropped if it is still empty: a command
/// refused after creating it leaves no empty folder behind.
#[derive(Debug)]
pub struct NewDir {
    created: Vec<PathBuf>,
}

impl NewDir {
    /// Creates `dir` and the folders above it that are missing.
    ///
    /// # Errors
    /// [`Error::Create`].
    pub fn create(dir: &Path) -> Result<Self> {
        let mut created = Vec::new();
        let mut p = Some(dir);
        while let Some(d) = p.filter(|d| !d.as_os_str().is_empty() && !d.exists()) {
            created.push(d.to_path_buf());
            p = d.parent();
        }
        std::fs::create_dir_all(dir).map_err(|source| Error::Create {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(NewDir { created })
    }
}

impl Drop for NewDir {
    fn drop(&mut self) {
        // `remove_dir` removes only an empty folder: one with outputs in it stays.
        for d in &self.created {
            if std::fs::remove_dir(d).is_err() {
                break;
            }
        }
    }
}

/// A folder written under a temporary name beside its target, then put in place as a whole.
/// Dropped without a commit, the temporary folder and everything in it is removed.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    temp: PathBuf,
    committed: bool,
}

impl StagedDir {
    /// Creates the temporary folder for `target` (its parent must exist), after removing the
    /// stale temporary paths of dead processes beside it. A symbolic link at `target` is
    /// followed (the folder it leads to is replaced, the link kept).
    ///
    /// # Errors
    /// [`Error::Output`] when a file (not a folder) is at `target`: it is never replaced;
    /// [`Error::Create`] when the folder cannot be created.
    pub fn create(target: &Path) -> Result<Self> {
        let real = resolve(target)?;
        if let Some(input) = protected_inside(&real) {
            return Err(Error::output(
                "--out",
                target,
                format!(
                    "holds the input {}: the folder is replaced as a whole, which would delete \
                     it; choose another --out",
                    input.display()
                ),
            ));
        }
        if real.exists() && !real.is_dir() {
            return Err(Error::output(
                "--out",
                target,
                "is a file, not a folder: twip writes the scenario's folder there and does not \
                 replace a file; move it or choose another --out",
            ));
        }
        let parent = parent_of(&real);
        clean_stale(parent);
        let name = real
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("output");
        let n = STAGED.fetch_add(1, Ordering::Relaxed);
        let temp = parent.join(format!(".twip-{name}.{}.{n}.tmp", std::process::id()));
        std::fs::create_dir(&temp).map_err(|source| Error::Create {
            path: target.to_path_buf(),
            source,
        })?;
        register(&temp);
        Ok(StagedDir {
            target: real,
            temp,
            committed: false,
        })
    }

    /// The temporary folder, where the set is written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The folder's final path.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Carries an earlier sweep's files from the folder being replaced into the new one (hard
    /// links where the file system allows, copies elsewhere): a run does not delete a sweep.
    fn keep_sweep_files(&self) {
        let Ok(entries) = std::fs::read_dir(&self.target) else {
            return;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let keep = name.to_str().is_some_and(is_sweep_file)
                && e.file_type().is_ok_and(|t| t.is_file());
            let dest = self.temp.join(&name);
            if keep && !dest.exists() && std::fs::hard_link(e.path(), &dest).is_err() {
                let _ = std::fs::copy(e.path(), &dest);
            }
        }
    }

    /// Puts the folder in place, replacing an earlier one as a whole: the old folder is moved
    /// aside, the new one renamed into its place, and the old one removed; an earlier sweep's
    /// files in the old folder are kept. Another process committing into the same place at
    /// the same moment is retried around (the last commit wins, each whole).
    ///
    /// # Errors
    /// [`Error::Io`] when a rename fails for another reason than a concurrent commit.
    pub fn commit(mut self) -> Result<()> {
        self.keep_sweep_files();
        let mut asides = Vec::new();
        let mut last_err = None;
        for attempt in 0..16 {
            if self.target.exists() {
                let aside = self.temp.with_extension(format!("old{attempt}"));
                register(&aside);
                match std::fs::rename(&self.target, &aside) {
                    Ok(()) => asides.push(aside),
                    // Someone else moved it first: try again.
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => unregister(&aside),
                    Err(source) => {
                        unregister(&aside);
                        return Err(Error::Io {
                            path: self.target.clone(),
                            source,
                        });
                    }
                }
            }
            match std::fs::rename(&self.temp, &self.target) {
                Ok(()) => {
                    self.committed = true;
                    unregister(&self.temp);
                    last_err = None;
                    break;
                }
                // Another commit put its folder there in between: move it aside and retry.
                Err(e) if self.target.exists() => last_err = Some(e),
                Err(source) => {
                    last_err = Some(source);
                    break;
                }
            }
        }
        if !self.committed
            && !self.target.exists()
            && let Some(first) = asides.first()
            && std::fs::rename(first, &self.target).is_ok()
        {
            // Failed: the old folder goes back where it was.
            unregister(first);
            asides.remove(0);
        }
        for aside in &asides {
            let _ = std::fs::remove_dir_all(aside);
            unregister(aside);
        }
        match last_err {
            None if self.committed => Ok(()),
            Some(source) => Err(Error::Io {
                path: self.target.clone(),
                source,
            }),
            None => Err(Error::Io {
                path: self.target.clone(),
                source: std::io::Error::other("the folder could not be put in place"),
            }),
        }
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.temp);
            unregister(&self.temp);
        }
    }
}

/// A file written under a temporary name and renamed to its target by [`AtomicFile::commit`].
/// Dropped without a commit, the temporary file is removed. A symbolic link at the target is
/// followed (its target replaced, the link kept); a special file there (a FIFO, a device such
/// as `/dev/null`) is written through, never replaced.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    /// The temporary file renamed onto the target; `None` for a special file written through.
    temp: Option<PathBuf>,
    file: Option<BufWriter<File>>,
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl AtomicFile {
    /// Creates the temporary file for `target` (its folder must exist).
    ///
    /// # Errors
    /// [`Error::Create`], naming `target`, when it is a folder or the temporary file cannot be
    /// created.
    pub fn create(target: &Path) -> Result<Self> {
        let cannot = |source: std::io::Error| Error::Create {
            path: target.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(target).ok();
        if let Some(input) = meta.as_ref().and_then(protected_file) {
            return Err(Error::output(
                "output",
                target,
                format!(
                    "is the input {}: twip never writes over its inputs",
                    input.display()
                ),
            ));
        }
        // A special file is opened by the path given (`/dev/stdout` leads to a pipe that has
        // no path of its own); a regular file through its links' real path.
        match meta {
            Some(m) if m.is_dir() => return Err(cannot(std::io::Error::other("is a folder"))),
            Some(m) if !m.is_file() => {
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(target)
                    .map_err(cannot)?;
                return Ok(AtomicFile {
                    target: target.to_path_buf(),
                    temp: None,
                    file: Some(BufWriter::with_capacity(1 << 16, file)),
                });
            }
            _ => {}
        }
        let real = resolve(target)?;
        let name = real
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("output");
        let temp = real.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        let file = File::create(&temp).map_err(cannot)?;
        register(&temp);
        Ok(AtomicFile {
            target: real,
            temp: Some(temp),
            file: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// Flushes and renames the file into place (a special file: flushes).
    ///
    /// # Errors
    /// [`Error::Io`] when flushing or renaming fails.
    pub fn commit(mut self) -> Result<()> {
        let Some(w) = self.file.take() else {
            return Ok(());
        };
        let Some(temp) = self.temp.take() else {
            return w
                .into_inner()
                .map(drop)
                .map_err(|e| io_err(&self.target)(e.into_error()));
        };
        let flushed = w
            .into_inner()
            .map_err(|e| io_err(&temp)(e.into_error()))
            .and_then(|file| file.sync_data().map_err(io_err(&temp)));
        let renamed = flushed
            .and_then(|()| std::fs::rename(&temp, &self.target).map_err(io_err(&self.target)));
        if renamed.is_err() {
            let _ = std::fs::remove_file(&temp);
        }
        unregister(&temp);
        renamed
    }

    /// The path the file will have once committed.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some()
            && let Some(temp) = &self.temp
        {
            let _ = std::fs::remove_file(temp);
            unregister(temp);
        }
    }
}

/// Writes `text` to `path` atomically.
///
/// # Errors
/// [`Error::Io`].
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(text.as_bytes()).map_err(io_err(path))?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn atomic_file_leaves_nothing_when_dropped() {
        let dir = std::env::temp_dir().join(format!("twip-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let target = dir.join("a.txt");
        std::fs::write(&target, "old").expect("write");
        {
            let mut f = AtomicFile::create(&target).expect("create");
            f.write_all(b"new").expect("write");
        }
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "old");
        assert_eq!(std::fs::read_dir(&dir).expect("dir").count(), 1);
        write_text(&target, "new").expect("write");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "new");
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }
}

#[cfg(test)]
mod staging_tests {
    use super::*;

    #[test]
    fn temporary_names_carry_their_owner() {
        assert_eq!(temp_owner(".trace_ismc.csv.tmp4242"), Some(4242));
        assert_eq!(temp_owner(".twip-constant.17.3.tmp"), Some(17));
        assert_eq!(temp_owner(".twip-my.scenario.v2.17.0.old"), Some(17));
        assert_eq!(temp_owner("constant"), None);
        assert_eq!(temp_owner(".twip-constant.tmp"), None);
        assert_eq!(temp_owner(".hidden"), None);
    }

    #[test]
    fn a_staged_folder_replaces_the_old_one_whole_or_not_at_all() {
        let root = std::env::temp_dir().join(format!("twip-staged-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("s")).expect("dir");
        std::fs::write(root.join("s/old_a.csv"), "old").expect("write");
        std::fs::write(root.join("s/old_b.csv"), "old").expect("write");
        // Dropped without commit: the old set is untouched and nothing is left beside it.
        {
            let staged = StagedDir::create(&root.join("s")).expect("stage");
            std::fs::write(staged.path().join("new_a.csv"), "new").expect("write");
        }
        let names = |dir: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(dir)
                .expect("read")
                .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&root.join("s")), ["old_a.csv", "old_b.csv"]);
        assert_eq!(names(&root), ["s"]);
        // Committed: the new set replaces the old one entirely.
        let staged = StagedDir::create(&root.join("s")).expect("stage");
        std::fs::write(staged.path().join("new_a.csv"), "new").expect("write");
        staged.commit().expect("commit");
        assert_eq!(names(&root.join("s")), ["new_a.csv"]);
        assert_eq!(names(&root), ["s"]);
        std::fs::remove_dir_all(&root).expect("cleanup");
    }

    #[test]
    fn concurrent_commits_into_one_place_each_succeed_and_leave_one_whole_set() {
        let root = std::env::temp_dir().join(format!("twip-race-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("dir");
        let target = root.join("s");
        for _ in 0..20 {
            std::thread::scope(|scope| {
                for w in 0..4 {
                    let target = &target;
                    scope.spawn(move || {
                        let staged = StagedDir::create(target).expect("stage");
                        for f in ["a", "b", "c"] {
                            std::fs::write(staged.path().join(f), format!("{w}")).expect("write");
                        }
                        staged.commit().expect("every commit succeeds");
                    });
                }
            });
            // One writer's whole set, nothing beside it.
            let contents: Vec<String> = ["a", "b", "c"]
                .iter()
                .map(|f| std::fs::read_to_string(target.join(f)).expect("read"))
                .collect();
            assert!(contents.iter().all(|c| *c == contents[0]), "{contents:?}");
            assert_eq!(std::fs::read_dir(&root).expect("dir").count(), 1);
            assert_eq!(std::fs::read_dir(&target).expect("dir").count(), 3);
        }
        std::fs::remove_dir_all(&root).expect("cleanup");
    }

    #[test]
    fn stale_paths_of_dead_processes_are_removed_and_live_ones_kept() {
        let root = std::env::temp_dir().join(format!("twip-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("dir");
        // A pid that cannot be alive (above the kernel's pid_max of 2^22) and our own.
        let dead = 4_194_999;
        let me = std::process::id();
        std::fs::create_dir(root.join(format!(".twip-s.{dead}.0.tmp"))).expect("dir");
        std::fs::write(root.join(format!(".x.csv.tmp{dead}")), "").expect("write");
        std::fs::create_dir(root.join(format!(".twip-s.{me}.9.tmp"))).expect("dir");
        let removed = clean_stale(&root);
        assert_eq!(removed.len(), 2, "{removed:?}");
        assert!(root.join(format!(".twip-s.{me}.9.tmp")).exists());
        std::fs::remove_dir_all(&root).expect("cleanup");
    }
}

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
//! - A file is synced to disk before it is renamed into place, so that a power cut never
//!   leaves a renamed file without its data. A file committed inside a staged folder is synced
//!   when the folder is committed instead: its write-back starts at its own commit, and the
//!   folder's files then reach the disk together, most often in one journal commit of the file
//!   system rather than one each (`twip run`'s two files: 0.8 → 0.4 ms).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::Ordering;

use crate::error::{Error, Result};

mod dir;
pub use dir::*;
mod file;
pub use file::*;

/// The temporary paths of this process not yet committed or removed.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The inputs of this process that no output may replace: each one's real path, device and
/// inode, and the [`InputScope`] it was read in ([`protect_input`]).
static INPUTS: Mutex<Vec<Protected>> = Mutex::new(Vec::new());

/// One protected input: its real path, device, inode and scope.
type Protected = (PathBuf, u64, u64, u64);

/// The scopes open now, innermost last.
static SCOPES: Mutex<Vec<u64>> = Mutex::new(Vec::new());

/// The number the next [`InputScope`] takes (0 is never a scope's).
static NEXT_SCOPE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// The span of one command, in which every file read is protected from the command's outputs.
///
/// While a scope is open, [`protect_input`] (called by every reader, [`crate::io::input`])
/// records the file, and [`AtomicFile`] and [`StagedDir`] refuse to replace it; when the scope
/// is dropped its inputs are free again, so a long-lived process (Python) that reads a trace
/// may later run again into the same folder. The CLI opens one scope for the whole process;
/// each library function that reads and then writes (figures, pages, merges) opens its own.
/// Outside any scope nothing is recorded. Scopes nest; a file read on another thread while a
/// scope is open is recorded in the innermost one open.
#[derive(Debug)]
pub struct InputScope {
    id: u64,
}

impl InputScope {
    /// Opens a scope.
    #[must_use = "the scope ends when this value is dropped"]
    pub fn open() -> Self {
        let id = NEXT_SCOPE.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut s) = SCOPES.lock() {
            s.push(id);
        }
        InputScope { id }
    }
}

impl Drop for InputScope {
    fn drop(&mut self) {
        if let Ok(mut s) = SCOPES.lock() {
            s.retain(|&i| i != self.id);
        }
        if let Ok(mut inputs) = INPUTS.lock() {
            inputs.retain(|e| e.3 != self.id);
        }
    }
}

/// Marks `path` as an input of the innermost open [`InputScope`]: until it ends, an
/// [`AtomicFile`] refuses to replace it (through a link or another spelling too), and a
/// [`StagedDir`] refuses to replace a folder that holds it. A folder may be marked too (the
/// folder a command reads its files from): no staged folder that holds it is replaced. A path
/// that cannot be read is left out (nothing to protect), and so is every path outside a scope.
pub fn protect_input(path: &Path) {
    let Some(scope) = SCOPES.lock().ok().and_then(|s| s.last().copied()) else {
        return;
    };
    if let (Ok(real), Some((dev, ino))) = (
        std::fs::canonicalize(path),
        std::fs::metadata(path).ok().as_ref().and_then(file_id),
    ) && let Ok(mut inputs) = INPUTS.lock()
        && !inputs
            .iter()
            .any(|e| (e.1, e.2, e.3) == (dev, ino, scope) && e.0 == real)
    {
        inputs.push((real, dev, ino, scope));
    }
}

/// Refuses `path` as an output when it is an input of the open [`InputScope`]s (through a
/// link, a hard link or another spelling): a command that writes several files checks them all
/// with this before it writes the first.
///
/// # Errors
/// [`Error::Output`] naming `what` (the output's name or flag), the path and the input.
pub fn refuse_input(path: &Path, what: &str) -> Result<()> {
    match std::fs::metadata(path)
        .ok()
        .as_ref()
        .and_then(protected_file)
    {
        Some(input) => Err(Error::output(
            what,
            path,
            format!(
                "is the input {}: twip never writes over its inputs",
                input.display()
            ),
        )),
        None => Ok(()),
    }
}

/// Refuses `dir` as a folder to replace when it is, or holds, an input of the open
/// [`InputScope`]s (links resolved): a command that replaces folders checks each before it
/// runs anything, and [`StagedDir::create`] again before it stages one.
///
/// # Errors
/// [`Error::Output`] naming `flag`, the folder and the input.
pub fn refuse_holding_input(dir: &Path, flag: &str) -> Result<()> {
    match protected_inside(dir) {
        Some(input) => Err(Error::output(
            flag,
            dir,
            format!(
                "holds the input {}: the folder is replaced as a whole, which would delete \
                 it; choose another folder for {flag}",
                input.display()
            ),
        )),
        None => Ok(()),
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
        .find(|(_, dev, ino, _)| (*dev, *ino) == id)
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

/// Files committed whose data is not yet synced, each with its path.
type Unsynced = Vec<(PathBuf, File)>;

/// The staged folders of this process not yet committed or dropped, each with the files
/// committed into it whose data is not yet synced ([`StagedDir::commit`] syncs them).
static UNSYNCED: Mutex<Vec<(PathBuf, Unsynced)>> = Mutex::new(Vec::new());

/// Opens `dir`'s list of files to sync (a new staged folder).
fn open_unsynced(dir: &Path) {
    if let Ok(mut u) = UNSYNCED.lock() {
        u.push((dir.to_path_buf(), Vec::new()));
    }
}

/// Takes `dir`'s list of files to sync out of the registry (committed or dropped).
fn take_unsynced(dir: &Path) -> Unsynced {
    let Ok(mut u) = UNSYNCED.lock() else {
        return Vec::new();
    };
    match u.iter().position(|(d, _)| d == dir) {
        Some(i) => u.swap_remove(i).1,
        None => Vec::new(),
    }
}

/// Hands `file`, just written at `path`, to the staged folder `path` is in, to be synced at
/// the folder's commit, after starting its write-back; gives it back when `path` is not
/// directly inside a staged folder of this process (the caller syncs it then).
fn defer_sync(path: &Path, file: File) -> Option<File> {
    let Ok(mut u) = UNSYNCED.lock() else {
        return Some(file);
    };
    let dir = parent_of(path);
    let Some((_, files)) = u.iter_mut().find(|(d, _)| d == dir) else {
        return Some(file);
    };
    start_writeback(&file);
    files.push((path.to_path_buf(), file));
    None
}

/// Starts writing `file`'s dirty pages to disk without waiting: the blocks are allocated now,
/// so that the later syncs of a folder's files share the file system's journal commits. A
/// hint only; the sync that follows reports any error.
#[cfg(target_os = "linux")]
fn start_writeback(file: &File) {
    use std::os::fd::AsRawFd;
    // SAFETY: sync_file_range takes a descriptor and three integers and touches none of this
    // process's memory; the descriptor stays open for the call (borrowed from `file`).
    let _ = unsafe { libc::sync_file_range(file.as_raw_fd(), 0, 0, libc::SYNC_FILE_RANGE_WRITE) };
}

/// Elsewhere there is no such hint: the folder's commit syncs each file in turn.
#[cfg(not(target_os = "linux"))]
fn start_writeback(_file: &File) {}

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

/// The temporary names of this module, made and read in this one place: a file or a folder
/// `.twip-NAME.PID.RANDOM.tmp` beside its target, created exclusively (`O_EXCL`, a fresh
/// random part on a collision) by `tempfile`; a folder moved aside at a commit adds
/// `.oldN` in place of `.tmp`. [`temp_owner`] reads the process id back, for [`clean_stale`].
struct TempName;

impl TempName {
    /// The builder for a temporary named after `prefix`, with the permissions a plain
    /// `File::create` / `create_dir` gives (`mode`, less the umask), not `tempfile`'s private
    /// 0600 / 0700: an output renamed into place is as readable as any file the user writes.
    fn builder(prefix: &str, mode: u32) -> tempfile::Builder<'_, '_> {
        let mut b = tempfile::Builder::new();
        b.prefix(prefix).suffix(".tmp").rand_bytes(8);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            b.permissions(std::fs::Permissions::from_mode(mode));
        }
        #[cfg(not(unix))]
        let _ = mode;
        b
    }

    /// The prefix of `target`'s temporaries.
    fn prefix(target: &Path) -> String {
        let name = target
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("output");
        format!(".twip-{name}.{}.", std::process::id())
    }

    /// A new temporary file beside `target`, open for writing.
    fn file(target: &Path) -> std::io::Result<(PathBuf, File)> {
        let prefix = Self::prefix(target);
        let (file, path) = Self::builder(&prefix, 0o666)
            .tempfile_in(parent_of(target))?
            .keep()
            .map_err(|e| e.error)?;
        Ok((path, file))
    }

    /// A new temporary folder beside `target`.
    fn dir(target: &Path) -> std::io::Result<PathBuf> {
        let prefix = Self::prefix(target);
        Ok(Self::builder(&prefix, 0o777)
            .tempdir_in(parent_of(target))?
            .keep())
    }
}

/// The process id in a temporary name written by this module, if it is one:
/// `.twip-NAME.PID.RANDOM.tmp` / `.twip-NAME.PID.RANDOM.oldN` ([`TempName`]), and the names
/// of earlier versions, `.NAME.tmpPID` and `.twip-NAME.PID.N.tmp`.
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
        let random = parts.next()?;
        if random.is_empty() || !random.chars().all(|c| c.is_ascii_alphanumeric()) {
            return None;
        }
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
        let why = if folder.exists() {
            format!("{} is a file, not a folder", folder.display())
        } else {
            format!("the folder {} does not exist", folder.display())
        };
        return Err(Error::output(flag, path, why));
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
        // The names TempName makes carry this process.
        let dir = std::env::temp_dir().join(format!("twip-tempname-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let target = dir.join("trace_ismc.csv");
        let (a, _) = TempName::file(&target).expect("file");
        let (b, _) = TempName::file(&target).expect("file");
        let d = TempName::dir(&dir.join("regulation")).expect("dir");
        assert_ne!(a, b, "two temporaries of one target are two files");
        for p in [&a, &b, &d] {
            let name = p.file_name().and_then(|n| n.to_str()).expect("name");
            assert_eq!(temp_owner(name), Some(std::process::id()), "{name}");
            assert_eq!(p.parent(), Some(dir.as_path()));
        }
        // As readable as a plain File::create / create_dir would make them (the umask aside).
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = |p: &Path| std::fs::metadata(p).expect("meta").permissions().mode();
            let plain = dir.join("plain");
            std::fs::write(&plain, "").expect("plain");
            std::fs::create_dir(dir.join("plain-dir")).expect("plain dir");
            assert_eq!(mode(&a) & 0o777, mode(&plain) & 0o777);
            assert_eq!(mode(&d) & 0o777, mode(&dir.join("plain-dir")) & 0o777);
        }
        std::fs::remove_dir_all(&dir).expect("clean");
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

    /// The files waiting in the registry for the staged folder `dir`, by name.
    fn waiting(dir: &Path) -> Vec<String> {
        let u = UNSYNCED.lock().expect("registry");
        let mut names: Vec<String> = u
            .iter()
            .filter(|(d, _)| d == dir)
            .flat_map(|(_, files)| files.iter())
            .map(|(p, _)| p.file_name().expect("name").to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_staged_folders_files_are_synced_at_its_commit_and_forgotten_when_it_is_dropped() {
        let root = std::env::temp_dir().join(format!("twip-sync-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("dir");
        // Inside a staged folder: renamed in place at once, synced when the folder commits.
        let staged = StagedDir::create(&root.join("s")).expect("stage");
        let temp = staged.path().to_path_buf();
        write_text(&temp.join("a.csv"), "a").expect("write");
        write_text(&temp.join("b.csv"), "b").expect("write");
        assert_eq!(waiting(&temp), ["a.csv", "b.csv"]);
        assert_eq!(
            std::fs::read_to_string(temp.join("b.csv")).expect("read"),
            "b"
        );
        // A folder inside the staged one is not staged itself: its file is synced at once.
        std::fs::create_dir(temp.join("sub")).expect("dir");
        write_text(&temp.join("sub/c.csv"), "c").expect("write");
        assert_eq!(waiting(&temp), ["a.csv", "b.csv"]);
        staged.commit().expect("commit");
        assert!(waiting(&temp).is_empty());
        assert_eq!(
            std::fs::read_to_string(root.join("s/a.csv")).expect("read"),
            "a"
        );
        assert_eq!(
            std::fs::read_to_string(root.join("s/sub/c.csv")).expect("read"),
            "c"
        );
        // Outside any staged folder: synced at once, never registered.
        write_text(&root.join("d.csv"), "d").expect("write");
        assert!(waiting(&root).is_empty());
        // Dropped without a commit: its files are forgotten with it.
        let staged = StagedDir::create(&root.join("t")).expect("stage");
        let temp = staged.path().to_path_buf();
        write_text(&temp.join("e.csv"), "e").expect("write");
        assert_eq!(waiting(&temp), ["e.csv"]);
        drop(staged);
        assert!(waiting(&temp).is_empty());
        assert!(!temp.exists() && !root.join("t").exists());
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

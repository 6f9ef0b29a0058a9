//! Output folders made whole or not at all: [`NewDir`] (created, removed again unless kept) and
//! [`StagedDir`] (written beside the target, swapped in when committed).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

use super::*;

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
        refuse_holding_input(target, "out")?;
        // One look at the path: between two (`exists`, then `is_dir`), another commit into
        // the same place may move the folder aside, and a folder would pass for a file.
        if std::fs::metadata(&real).is_ok_and(|m| !m.is_dir()) {
            return Err(Error::output(
                "out",
                target,
                "is a file, not a folder: twip writes the scenario's folder there and does not \
                 replace a file; move it or choose another folder",
            ));
        }
        let parent = parent_of(&real);
        clean_stale(parent);
        let temp = TempName::dir(&real).map_err(|source| Error::Create {
            path: target.to_path_buf(),
            source,
        })?;
        register(&temp);
        open_unsynced(&temp);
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
    /// [`Error::Io`] when a file committed into the folder cannot be synced (naming it), or a
    /// rename fails for another reason than a concurrent commit.
    pub fn commit(mut self) -> Result<()> {
        // The files committed into the folder reach the disk before the folder is in place.
        for (path, file) in take_unsynced(&self.temp) {
            file.sync_data().map_err(io_err(&path))?;
        }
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
                // Another commit put its folder there in between (it may be gone again by
                // now, moved aside by a third): move it aside and retry.
                Err(e)
                    if self.target.exists()
                        || matches!(
                            e.kind(),
                            std::io::ErrorKind::DirectoryNotEmpty
                                | std::io::ErrorKind::AlreadyExists
                        ) =>
                {
                    last_err = Some(e);
                }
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
            drop(take_unsynced(&self.temp));
            let _ = std::fs::remove_dir_all(&self.temp);
            unregister(&self.temp);
        }
    }
}

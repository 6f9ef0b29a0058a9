//! Output files made whole or not at all: [`AtomicFile`] (a temporary file renamed onto the
//! target) and [`write_text`].

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::*;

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
        refuse_input(target, "output")?;
        let meta = std::fs::metadata(target).ok();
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
        let (temp, file) = TempName::file(&real).map_err(cannot)?;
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
        // Inside a staged folder, the folder's commit syncs the data (the folder is not in
        // place before); elsewhere the file is synced before it is renamed into place.
        let flushed = w
            .into_inner()
            .map_err(|e| io_err(&temp)(e.into_error()))
            .and_then(|file| match defer_sync(&self.target, file) {
                Some(file) => file.sync_data().map_err(io_err(&temp)),
                None => Ok(()),
            });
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

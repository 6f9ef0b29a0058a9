//! Opening the files twip reads: the one door every reader goes through, so that each input is
//! bounded, is a file, and is protected from the outputs of the same command.
//!
//! - Only a regular file (or a link to one) is read. A device, a FIFO or a socket
//!   (`/dev/zero`, `<(…)`) is refused before a byte is read: such a file has no size, and one
//!   that never ends would grow a reader until the allocation fails.
//! - A file whose parsed form would not fit in memory is refused before anything is allocated
//!   for it, with its size in the message ([`crate::io::memory::check_fits`]). A file that
//!   grows while it is read is read up to the size it had when it was opened (a few MB more
//!   for the files of `/proc`, which report a size of 0).
//! - Every file opened is marked as an input ([`crate::io::atomic::protect_input`]): inside an
//!   [`crate::io::atomic::InputScope`], no output of the same command replaces it, through a
//!   link, a hard link or another spelling.

use std::fs::File;
use std::io::{Read, Take};
use std::path::Path;

use crate::error::{Error, Result};

/// How many bytes of memory a reader may need for one byte of its file, at most: a CSV cell of
/// two characters (`0,`) becomes an 8-byte `f64` — and a column of them, a vector.
const EXPANSION: u128 = 8;

/// What a file that reports a size of 0 (the files of `/proc`) is read up to \[bytes\].
const UNSIZED: u64 = 16 << 20;

/// An input file opened for reading, bounded at the size it had when opened.
#[derive(Debug)]
pub struct InputFile {
    reader: Take<File>,
    len: u64,
}

impl InputFile {
    /// The file's size when it was opened \[bytes\].
    #[must_use]
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether the file was empty when it was opened.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl Read for InputFile {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.reader.read(buf)
    }
}

/// The error for `path`, which cannot be read for `why`.
fn refused(path: &Path, kind: std::io::ErrorKind, why: String) -> Error {
    Error::Read {
        path: path.to_path_buf(),
        source: std::io::Error::new(kind, why),
    }
}

/// Opens the input file at `path` (a link is followed) for reading, after the checks of the
/// module's doc.
///
/// # Errors
/// [`Error::Read`] naming the file: missing or unreadable, a folder, a special file, or too
/// large for the memory available.
pub fn open(path: &Path) -> Result<InputFile> {
    let meta = std::fs::metadata(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })?;
    if meta.is_dir() {
        return Err(refused(
            path,
            std::io::ErrorKind::InvalidInput,
            "is a folder, not a file".into(),
        ));
    }
    if !meta.is_file() {
        return Err(refused(
            path,
            std::io::ErrorKind::InvalidInput,
            "is a device, a FIFO or a socket, not a file: twip reads its inputs from regular \
             files (save the stream to a file first)"
                .into(),
        ));
    }
    let len = meta.len();
    crate::io::memory::check_fits(
        &format!(
            "{} ({} on disk)",
            path.display(),
            crate::io::memory::human(len.into())
        ),
        u128::from(len) * EXPANSION,
    )
    .map_err(|e| refused(path, std::io::ErrorKind::OutOfMemory, e.to_string()))?;
    let file = File::open(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })?;
    crate::io::atomic::protect_input(path);
    let bound = if len == 0 { UNSIZED } else { len };
    Ok(InputFile {
        reader: file.take(bound),
        len,
    })
}

/// The text of the input file at `path` (see [`open`]).
///
/// # Errors
/// As [`open`]; [`Error::Read`] when the file is not UTF-8 or a read fails.
pub fn read_text(path: &Path) -> Result<String> {
    let mut f = open(path)?;
    let mut text = String::new();
    text.try_reserve(usize::try_from(f.len()).unwrap_or(usize::MAX))
        .map_err(|e| refused(path, std::io::ErrorKind::OutOfMemory, e.to_string()))?;
    f.read_to_string(&mut text).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_and_folders_are_refused_before_reading() {
        for p in ["/dev/zero", "/dev/null", "."] {
            let p = Path::new(p);
            if std::fs::metadata(p).is_err() {
                continue;
            }
            let e = read_text(p).expect_err("refused");
            let m = e.to_string();
            assert!(m.contains("not a file"), "{m}");
        }
    }

    #[test]
    fn a_file_reads_whole_and_a_missing_one_is_named() {
        let dir = std::env::temp_dir().join(format!("twip-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let f = dir.join("a.txt");
        std::fs::write(&f, "a\nb\n").expect("write");
        assert_eq!(read_text(&f).expect("read"), "a\nb\n");
        let m = read_text(&dir.join("none.txt"))
            .expect_err("missing")
            .to_string();
        assert!(m.contains("none.txt"), "{m}");
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}

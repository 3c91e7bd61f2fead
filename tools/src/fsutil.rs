//! Writing output files so that an error never leaves a partial file behind.

use std::io;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Why [`write_atomically`] could not put a file in place. Nothing is left behind: the
/// temporary file is removed and an existing file at the target path is untouched.
#[derive(Debug, Error)]
pub enum AtomicWriteError {
    /// The target path has no file name (e.g. `..` or `/`).
    #[error("`{}` has no file name", path.display())]
    NoFileName {
        /// The target path.
        path: PathBuf,
    },
    /// Syncing the temporary file or renaming it over the target failed (the cause is the
    /// error's source).
    #[error("cannot write `{}`", path.display())]
    Io {
        /// The target path.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
}

/// Replaces the file at `path` with what `write` puts into a temporary file beside it
/// (`.PID.NAME` in the same directory, so it keeps the target's extension), synced to disk and
/// then renamed over `path`. Whatever fails, `write` included, the temporary file is removed
/// and an existing file at `path` is untouched. `write`'s error type takes
/// [`AtomicWriteError`] for the failures of this function.
pub fn write_atomically<E: From<AtomicWriteError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let file_name = path
        .file_name()
        .ok_or_else(|| AtomicWriteError::NoFileName {
            path: path.to_path_buf(),
        })?;
    let mut tmp_name = std::ffi::OsString::from(format!(".{}.", std::process::id()));
    tmp_name.push(file_name);
    let tmp = path.with_file_name(tmp_name);
    let result = write(&tmp).and_then(|()| {
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&tmp, path))
            .map_err(|source| {
                AtomicWriteError::Io {
                    path: path.to_path_buf(),
                    source,
                }
                .into()
            })
    });
    if result.is_err() {
        // Best effort: `write` may have failed before creating the file.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A fresh, empty directory `dcm_PID_NAME` under the system temp dir, for one test.
#[cfg(test)]
pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dcm_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .expect("dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_through_a_temporary_file_with_the_same_extension() {
        let dir = temp_dir("fsutil_ok");
        let target = dir.join("out.csv");
        std::fs::write(&target, "old").expect("old file");
        let mut seen = None;
        write_atomically(&target, |tmp| {
            seen = Some(tmp.to_path_buf());
            std::fs::write(tmp, "new").map_err(|e| AtomicWriteError::Io {
                path: tmp.to_path_buf(),
                source: e,
            })
        })
        .expect("written");
        let tmp = seen.expect("write was called");
        assert_eq!(tmp.parent(), Some(dir.as_path()));
        assert_eq!(tmp.extension(), target.extension());
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "new");
        assert_eq!(names(&dir), ["out.csv"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failed_write_leaves_nothing_and_keeps_the_old_file() {
        #[derive(Debug)]
        enum Failed {
            Write,
            File(AtomicWriteError),
        }
        impl From<AtomicWriteError> for Failed {
            fn from(e: AtomicWriteError) -> Failed {
                Failed::File(e)
            }
        }
        let dir = temp_dir("fsutil_fail");
        let target = dir.join("plot.png");
        std::fs::write(&target, "old").expect("old file");
        let result = write_atomically(&target, |tmp| {
            std::fs::write(tmp, "partial").expect("partial file");
            Err(Failed::Write)
        });
        assert!(matches!(result, Err(Failed::Write)), "{result:?}");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "old");
        assert_eq!(names(&dir), ["plot.png"]);
        let no_name = write_atomically(Path::new("/"), |_| Ok::<(), Failed>(()));
        assert!(
            matches!(
                no_name,
                Err(Failed::File(AtomicWriteError::NoFileName { .. }))
            ),
            "{no_name:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! The `--out` directory of one run: checked before anything is solved, and written whole or
//! not at all, so that it never mixes the files of two runs.
//!
//! A command owns a fixed list of file names in its directory (every file it can write, also
//! those of stages that may not run). Its files are first written into a staging directory
//! inside the target (the same file system, so every later move is a rename). Only when all of
//! them are written are they swapped in: the previous files of every owned name are moved
//! aside, the new ones moved in, and the old ones deleted. A failure at any step puts the
//! previous files back, so the directory holds either the whole previous run or the whole new
//! one. Files the command does not own (a user's notes, the shards beside a merge) are left
//! alone.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Why `--out` cannot be used, found before the solve (exit 2), or why a finished run's files
/// could not be written (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target, or a directory on its path, is an existing file.
    #[error("--out {dir}: {file} is a file, not a directory")]
    IsAFile {
        /// The target as given.
        dir: String,
        /// The file in the way.
        file: String,
    },
    /// The directory cannot be created.
    #[error("--out {dir}: cannot create the directory: {source}")]
    Create {
        /// The target.
        dir: String,
        /// The system's reason.
        source: std::io::Error,
    },
    /// Nothing can be written into the directory.
    #[error("--out {dir}: cannot write into the directory: {source}")]
    Unwritable {
        /// The target.
        dir: String,
        /// The system's reason.
        source: std::io::Error,
    },
    /// One of the command's own file names is taken by a directory.
    #[error("--out {dir}: {name} is a directory, where this command writes a file of that name: move it away")]
    DirectoryInTheWay {
        /// The target.
        dir: String,
        /// The owned name.
        name: String,
    },
    /// The directory holds the files of another run, which the new files would be mixed
    /// with (`plot` into the `transcribe --out` directory of another solution).
    #[error("--out {dir}: it holds {file} of another run, which the figures of {solution} would be mixed with: give the solution's own directory, or one without another run's files")]
    AnotherRun {
        /// The target.
        dir: String,
        /// The other run's file found there.
        file: String,
        /// The solution to be drawn.
        solution: String,
    },
    /// A file of the finished run could not be written or moved into place; the directory
    /// was restored to the previous run's files.
    #[error("cannot write {name} into {dir}: {source}; nothing of this run was written, the directory holds the previous run's files")]
    Write {
        /// The target.
        dir: String,
        /// The file being written or moved.
        name: String,
        /// The system's reason.
        source: std::io::Error,
    },
}

/// Distinguishes the staging directories of several outputs of one process.
static STAGING: AtomicUsize = AtomicUsize::new(0);

/// A checked output directory and the names of the files its command owns there.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    owned: Vec<String>,
}

impl OutputDir {
    /// Creates `dir` if needed and checks that the command can write its files `owned` there:
    /// `dir` is a directory, writable, and none of the names is taken by a directory.
    pub fn open(dir: &Path, owned: &[&str]) -> Result<OutputDir, OutputError> {
        let shown = dir.display().to_string();
        if let Some(file) = dir
            .ancestors()
            .filter(|a| !a.as_os_str().is_empty())
            .find(|a| a.exists())
            .filter(|a| !a.is_dir())
        {
            return Err(OutputError::IsAFile {
                dir: shown,
                file: file.display().to_string(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|source| OutputError::Create {
            dir: shown.clone(),
            source,
        })?;
        let out = OutputDir {
            dir: dir.to_path_buf(),
            owned: owned.iter().map(|s| s.to_string()).collect(),
        };
        let probe = out.scratch("probe");
        std::fs::create_dir(&probe)
            .and_then(|_| std::fs::write(probe.join("probe"), ""))
            .map_err(|source| {
                let _ = std::fs::remove_dir_all(&probe);
                OutputError::Unwritable {
                    dir: shown.clone(),
                    source,
                }
            })?;
        let _ = std::fs::remove_dir_all(&probe);
        if let Some(name) = out.owned.iter().find(|n| dir.join(n).is_dir()) {
            return Err(OutputError::DirectoryInTheWay {
                dir: shown,
                name: name.clone(),
            });
        }
        Ok(out)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// A hidden scratch directory name inside the target, unique to this process and call.
    fn scratch(&self, what: &str) -> PathBuf {
        let k = STAGING.fetch_add(1, Ordering::Relaxed);
        self.dir
            .join(format!(".rigid-tmin-{}-{k}.{what}", std::process::id()))
    }

    /// Replaces the run in the directory by `files` (name, contents): every owned file not
    /// among them is removed. On an error the directory is left as it was.
    pub fn commit(&self, files: &[(String, String)]) -> Result<(), OutputError> {
        let failed = |name: &str, source: std::io::Error| OutputError::Write {
            dir: self.dir.display().to_string(),
            name: name.to_string(),
            source,
        };
        let stage = self.scratch("new");
        std::fs::create_dir(&stage).map_err(|e| failed("a staging directory", e))?;
        for (name, contents) in files {
            if let Err(e) = std::fs::write(stage.join(name), contents) {
                let _ = std::fs::remove_dir_all(&stage);
                return Err(failed(name, e));
            }
        }
        let old = self.scratch("old");
        let swapped = std::fs::create_dir(&old)
            .map_err(|e| failed("a staging directory", e))
            .and_then(|_| self.swap(&stage, &old, files));
        let _ = std::fs::remove_dir_all(&stage);
        let _ = std::fs::remove_dir_all(&old);
        swapped
    }

    /// Moves the previous owned files into `old` and the staged `files` in; on a failure moves
    /// back what was moved.
    fn swap(
        &self,
        stage: &Path,
        old: &Path,
        files: &[(String, String)],
    ) -> Result<(), OutputError> {
        let mut aside: Vec<&str> = Vec::new();
        let mut placed: Vec<&str> = Vec::new();
        let mut result = Ok(());
        for name in &self.owned {
            let path = self.dir.join(name);
            if std::fs::symlink_metadata(&path).is_err() {
                continue;
            }
            match std::fs::rename(&path, old.join(name)) {
                Ok(()) => aside.push(name),
                Err(e) => {
                    result = Err((name.as_str(), e));
                    break;
                }
            }
        }
        if result.is_ok() {
            for (name, _) in files {
                match std::fs::rename(stage.join(name), self.dir.join(name)) {
                    Ok(()) => placed.push(name),
                    Err(e) => {
                        result = Err((name.as_str(), e));
                        break;
                    }
                }
            }
        }
        result.map_err(|(name, e)| {
            for name in placed {
                let _ = std::fs::remove_file(self.dir.join(name));
            }
            for name in aside {
                let _ = std::fs::rename(old.join(name), self.dir.join(name));
            }
            OutputError::Write {
                dir: self.dir.display().to_string(),
                name: name.to_string(),
                source: e,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("rigid-tmin-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn listing(dir: &Path) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                (
                    name,
                    std::fs::read_to_string(&p).unwrap_or_else(|_| "<dir>".into()),
                )
            })
            .collect();
        v.sort();
        v
    }

    fn files(list: &[(&str, &str)]) -> Vec<(String, String)> {
        list.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn a_new_run_replaces_every_owned_file_and_keeps_the_others() {
        let dir = scratch("replace");
        std::fs::write(dir.join("a"), "old a").unwrap();
        std::fs::write(dir.join("b"), "old b").unwrap();
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let out = OutputDir::open(&dir, &["a", "b", "c"]).unwrap();
        out.commit(&files(&[("a", "new a"), ("c", "new c")]))
            .unwrap();
        assert_eq!(
            listing(&dir),
            files(&[("a", "new a"), ("c", "new c"), ("notes.txt", "mine")])
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_failed_write_leaves_the_previous_run_whole() {
        let dir = scratch("failed");
        std::fs::write(dir.join("a"), "old a").unwrap();
        std::fs::write(dir.join("b"), "old b").unwrap();
        let before = listing(&dir);
        let out = OutputDir::open(&dir, &["a", "b"]).unwrap();
        // A staged file that cannot be written (its name needs a missing directory).
        let e = out
            .commit(&files(&[("a", "new a"), ("missing/b", "new b")]))
            .unwrap_err();
        assert!(e.to_string().contains("cannot write missing/b"), "{e}");
        assert_eq!(listing(&dir), before);
        // A file that cannot be moved into place (a non-empty directory has its name): the
        // files already moved are put back.
        std::fs::create_dir(dir.join("blocked")).unwrap();
        std::fs::write(dir.join("blocked").join("x"), "").unwrap();
        let before = listing(&dir);
        let e = out
            .commit(&files(&[("a", "new a"), ("blocked", "new")]))
            .unwrap_err();
        assert!(e.to_string().contains("cannot write blocked"), "{e}");
        assert_eq!(listing(&dir), before);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn an_unusable_target_is_named_before_anything_is_written() {
        let dir = scratch("unusable");
        let file = dir.join("plain");
        std::fs::write(&file, "").unwrap();
        let e = OutputDir::open(&file, &["a"]).unwrap_err();
        assert!(
            matches!(&e, OutputError::IsAFile { file: f, .. } if f.ends_with("plain")),
            "{e}"
        );
        let e = OutputDir::open(&file.join("below"), &["a"]).unwrap_err();
        assert!(
            e.to_string().ends_with("plain is a file, not a directory"),
            "{e}"
        );
        std::fs::create_dir(dir.join("a")).unwrap();
        let e = OutputDir::open(&dir, &["a"]).unwrap_err();
        assert!(matches!(e, OutputError::DirectoryInTheWay { .. }), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

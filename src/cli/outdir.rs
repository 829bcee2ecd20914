//! All-or-nothing output folders: everything is written into a temporary
//! folder next to the destination (same parent, so the final rename stays on
//! one file system) and renamed into place at the end; on any error, or if
//! the run is abandoned, the temporary folder is removed.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// A temporary output folder that becomes `dest` on [`Staging::commit`].
#[derive(Debug)]
pub struct Staging {
    dest: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl Staging {
    /// Creates the parent of `dest` if needed and a fresh temporary folder
    /// beside `dest`. Fails, naming the path, if `dest` exists and is not a
    /// folder or if the folder cannot be created.
    pub fn new(dest: &Path) -> Result<Self> {
        let name = check(dest)?;
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).with_context(|| {
            format!(
                "--out: cannot create the folder `{}` for the output folder `{}`",
                parent.display(),
                dest.display()
            )
        })?;
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let tmp = parent.join(format!(".{name}.tmp-{}-{stamp}", std::process::id()));
        std::fs::create_dir(&tmp).with_context(|| {
            format!(
                "--out: cannot write the output folder `{}` (creating `{}`)",
                dest.display(),
                tmp.display()
            )
        })?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            committed: false,
        })
    }

    /// Path of `file` inside the temporary folder.
    pub fn path(&self, file: &str) -> PathBuf {
        self.tmp.join(file)
    }

    /// The destination folder.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Moves the temporary folder into place, replacing an existing
    /// destination folder as a whole.
    pub fn commit(mut self) -> Result<()> {
        let old = if self.dest.is_dir() {
            let mut old = self.tmp.clone().into_os_string();
            old.push(".old");
            let old = PathBuf::from(old);
            std::fs::rename(&self.dest, &old).with_context(|| {
                format!(
                    "--out: cannot replace the existing folder `{}`",
                    self.dest.display()
                )
            })?;
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&self.tmp, &self.dest) {
            if let Some(old) = &old {
                let _ = std::fs::rename(old, &self.dest);
            }
            return Err(e).with_context(|| {
                format!(
                    "--out: cannot write the output folder `{}`",
                    self.dest.display()
                )
            });
        }
        self.committed = true;
        if let Some(old) = old {
            let _ = std::fs::remove_dir_all(old);
        }
        Ok(())
    }
}

/// Checks, without touching the file system, that `dest` can name an
/// output folder: not empty, ending in a name, not an existing file, and no
/// existing file among its ancestors. Returns the folder's name.
pub fn check(dest: &Path) -> Result<String> {
    if dest.as_os_str().is_empty() {
        bail!("--out: the output folder is empty");
    }
    if dest.exists() && !dest.is_dir() {
        bail!(
            "--out: cannot write the output folder `{}`: it exists and is not a folder",
            dest.display()
        );
    }
    for a in dest.ancestors().skip(1) {
        if !a.as_os_str().is_empty() && a.exists() && !a.is_dir() {
            bail!(
                "--out: cannot create the output folder `{}`: `{}` is not a folder",
                dest.display(),
                a.display()
            );
        }
    }
    let name = dest.file_name().with_context(|| {
        format!(
            "--out: `{}` does not name a folder (give a path ending in a name)",
            dest.display()
        )
    })?;
    Ok(name.to_string_lossy().into_owned())
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("launcher-outdir-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn commit_replaces_and_drop_cleans() {
        let d = scratch("a");
        let dest = d.join("out");
        std::fs::create_dir(&dest).unwrap();
        std::fs::write(dest.join("stale.txt"), "x").unwrap();
        let s = Staging::new(&dest).unwrap();
        std::fs::write(s.path("new.txt"), "y").unwrap();
        s.commit().unwrap();
        assert!(dest.join("new.txt").exists() && !dest.join("stale.txt").exists());
        {
            let s = Staging::new(&d.join("other")).unwrap();
            std::fs::write(s.path("f"), "z").unwrap();
        }
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(left.len(), 1, "only `out` remains");
        std::fs::write(d.join("file"), "").unwrap();
        assert!(Staging::new(&d.join("file")).is_err());
        assert!(Staging::new(&d.join("file").join("sub")).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}

//! All-or-nothing output folders that never replace what they did not
//! write.
//!
//! * Everything is written into a hidden temporary folder next to the
//!   destination (`.<name>.tmp-<pid>-<stamp>`, same parent, so the final
//!   rename stays on one file system) and renamed into place at the end; on
//!   any error, on an interrupt (SIGINT, SIGTERM: see [`interrupts`]) or if
//!   the run is abandoned, the temporary folder is removed.
//! * Every output folder holds a marker file, [`MARKER`], that lists the
//!   files of the output. An existing destination is replaced only if it is
//!   empty, or if it holds a marker and nothing that the marker does not
//!   list (a previous output, untouched); anything else is refused before
//!   the run starts, naming the foreign files, unless `--force` is given.
//! * A temporary folder is marked too ([`STAGING_MARKER`], with the id of
//!   the process that made it). One left behind by a process that no longer
//!   runs (killed, or interrupted twice) is removed by the next run that
//!   writes beside it; a folder of the same shape without the marker, or of
//!   a process that still runs, is left alone.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{bail, Context, Result};

/// Name of the marker file written into every output folder.
pub const MARKER: &str = ".launcher-output";
/// First line of the marker file.
const MARKER_HEAD: &str = "launcher output folder; files:";
/// Name of the marker file of a temporary folder.
pub const STAGING_MARKER: &str = ".launcher-staging";

/// The signal that interrupted the program (0: none yet).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);
/// Set by the first signal: a second one ends the program at once.
static ARMED: AtomicBool = AtomicBool::new(false);

/// Catches SIGINT and SIGTERM: the first one is recorded (see
/// [`interrupted`]) so that the run stops and cleans up; a second one ends
/// the program at once (with 130 or 143; the next run removes what it left
/// behind).
pub fn interrupts() -> Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    for (sig, status) in [(SIGINT, 130), (SIGTERM, 143)] {
        flag::register_conditional_shutdown(sig, status, &ARMED)
            .and_then(|_| flag::register(sig, &ARMED))
            .and_then(|_| flag::register_usize(sig, &SIGNAL, sig as usize))
            .context("cannot install the handler of SIGINT and SIGTERM")?;
    }
    Ok(())
}

/// The name of the signal that interrupted the program, if one did.
pub fn interrupted() -> Option<&'static str> {
    match SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s if s == signal_hook::consts::SIGTERM as usize => Some("SIGTERM"),
        _ => Some("SIGINT"),
    }
}

/// The exit status of a program that a signal interrupted: 128 plus the
/// signal's number, as shells report it (130 for SIGINT, 143 for SIGTERM).
pub fn interrupt_status() -> Option<u8> {
    match SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => u8::try_from(128 + s).ok(),
    }
}

/// Fails if a signal interrupted the program.
pub fn check_interrupt() -> Result<()> {
    match interrupted() {
        None => Ok(()),
        Some(sig) => {
            bail!("interrupted by {sig}; nothing written (the temporary folder is removed)")
        }
    }
}

/// A temporary output folder that becomes `dest` on [`Staging::commit`].
#[derive(Debug)]
pub struct Staging {
    dest: PathBuf,
    tmp: PathBuf,
    force: bool,
    files: Vec<String>,
    committed: bool,
}

impl Staging {
    /// Creates the parent of `dest` if needed, removes stale temporary
    /// folders of earlier runs beside it, and creates a fresh temporary
    /// folder. Fails, naming the path, if `dest` cannot be replaced (see
    /// [`check`]) or if the folder cannot be created.
    pub fn new(dest: &Path, force: bool) -> Result<Self> {
        let name = check(dest, force)?;
        let parent = parent(dest);
        std::fs::create_dir_all(&parent).with_context(|| {
            format!(
                "--out: cannot create the folder `{}` for the output folder `{}`",
                parent.display(),
                dest.display()
            )
        })?;
        remove_stale(&parent, &name);
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let pid = std::process::id();
        let tmp = parent.join(format!(".{name}.tmp-{pid}-{stamp}"));
        let cannot = format!(
            "--out: cannot write the output folder `{}` (creating `{}`)",
            dest.display(),
            tmp.display()
        );
        std::fs::create_dir(&tmp).context(cannot.clone())?;
        let staging = Self {
            dest: dest.to_path_buf(),
            tmp,
            force,
            files: Vec::new(),
            committed: false,
        };
        std::fs::write(staging.tmp.join(STAGING_MARKER), format!("{pid}\n")).context(cannot)?;
        Ok(staging)
    }

    /// Path of `file` inside the temporary folder; the file becomes part of
    /// the output (listed in its marker).
    pub fn path(&mut self, file: &str) -> PathBuf {
        if !self.files.iter().any(|f| f == file) {
            self.files.push(file.to_string());
        }
        self.tmp.join(file)
    }

    /// The destination folder.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes the marker and moves the temporary folder into place,
    /// replacing an existing destination folder as a whole (checked again
    /// first: it may have changed during the run).
    pub fn commit(mut self) -> Result<()> {
        check(&self.dest, self.force)?;
        let mut marker = format!("{MARKER_HEAD}\n");
        for f in &self.files {
            marker.push_str(f);
            marker.push('\n');
        }
        std::fs::write(self.tmp.join(MARKER), marker)
            .and_then(|()| std::fs::remove_file(self.tmp.join(STAGING_MARKER)))
            .with_context(|| {
                format!(
                    "--out: cannot write the output folder `{}`",
                    self.dest.display()
                )
            })?;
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

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// The folder that holds `dest`.
fn parent(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether the process `pid` runs (without `/proc`, every process counts as
/// running: nothing is removed).
fn process_runs(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Removes the temporary folders `.<name>.tmp-<pid>-<stamp>` (and their
/// `.old` companions) in `parent` that carry [`STAGING_MARKER`] (or, for
/// the companions, are complete outputs with [`MARKER`]) of a process that
/// no longer runs. Best effort: what cannot be removed stays.
fn remove_stale(parent: &Path, name: &str) {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let (body, marker) = match rest.strip_suffix(".old") {
            Some(body) => (body, MARKER),
            None => (rest, STAGING_MARKER),
        };
        let Some((pid, stamp)) = body.split_once('-') else {
            continue;
        };
        let (Ok(pid), true) = (
            pid.parse::<u32>(),
            stamp.bytes().all(|b| b.is_ascii_digit()),
        ) else {
            continue;
        };
        let path = entry.path();
        if pid != std::process::id() && !process_runs(pid) && path.join(marker).is_file() {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// The files in `dir` that no output of this program wrote: everything
/// not listed in its marker (everything, without a marker).
fn foreign_files(dir: &Path) -> Result<Vec<String>> {
    let listed: Vec<String> = match std::fs::read_to_string(dir.join(MARKER)) {
        Ok(text) if text.starts_with(MARKER_HEAD) => {
            text.lines().skip(1).map(str::to_string).collect()
        }
        _ => Vec::new(),
    };
    let has_marker = dir.join(MARKER).is_file();
    let mut foreign = Vec::new();
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("--out: cannot read the folder `{}`", dir.display()))?;
    for e in entries {
        let e = e.with_context(|| format!("--out: cannot read the folder `{}`", dir.display()))?;
        let f = e.file_name().to_string_lossy().into_owned();
        let ours = has_marker && (f == MARKER || (listed.contains(&f) && e.path().is_file()));
        if !ours {
            foreign.push(f);
        }
    }
    foreign.sort();
    Ok(foreign)
}

/// Checks that `dest` can name an output folder: not empty, ending in a
/// name, not an existing file, no existing file among its ancestors, and,
/// if it exists, empty or a previous output of this program (unless
/// `force`). Returns the folder's name.
pub fn check(dest: &Path, force: bool) -> Result<String> {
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
    if dest.is_dir() && !force {
        let foreign = foreign_files(dest)?;
        if !foreign.is_empty() {
            let shown: Vec<String> = foreign.iter().take(5).map(|f| format!("`{f}`")).collect();
            let more = match foreign.len() {
                n if n > 5 => format!(" and {} more", n - 5),
                _ => String::new(),
            };
            bail!(
                "--out: the folder `{}` holds what this program did not write ({}{more}); an \
                 output replaces only an empty folder or an earlier output (one with its \
                 `{MARKER}` file and nothing else); choose another folder, move those files, \
                 or give --force to replace the folder and everything in it",
                dest.display(),
                shown.join(", ")
            );
        }
    }
    Ok(name.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn commit_writes_the_marker_and_drop_cleans() {
        let d = tempfile::tempdir().unwrap();
        let dest = d.path().join("out");
        let mut s = Staging::new(&dest, false).unwrap();
        std::fs::write(s.path("new.txt"), "y").unwrap();
        s.commit().unwrap();
        assert_eq!(names(&dest), [MARKER, "new.txt"]);
        let marker = std::fs::read_to_string(dest.join(MARKER)).unwrap();
        assert_eq!(marker, format!("{MARKER_HEAD}\nnew.txt\n"));
        // An earlier output is replaced as a whole.
        let mut s = Staging::new(&dest, false).unwrap();
        std::fs::write(s.path("other.txt"), "z").unwrap();
        s.commit().unwrap();
        assert_eq!(names(&dest), [MARKER, "other.txt"]);
        // Abandoned: nothing left.
        {
            let mut s = Staging::new(&d.path().join("other"), false).unwrap();
            std::fs::write(s.path("f"), "z").unwrap();
        }
        assert_eq!(names(d.path()), ["out"]);
        std::fs::write(d.path().join("file"), "").unwrap();
        assert!(Staging::new(&d.path().join("file"), false).is_err());
        assert!(Staging::new(&d.path().join("file").join("sub"), false).is_err());
    }

    #[test]
    fn foreign_files_are_refused_unless_forced() {
        let d = tempfile::tempdir().unwrap();
        let dest = d.path().join("mydata");
        std::fs::create_dir(&dest).unwrap();
        std::fs::write(dest.join("notes.txt"), "mine").unwrap();
        let e = Staging::new(&dest, false).unwrap_err().to_string();
        assert!(e.contains("`notes.txt`") && e.contains("--force"), "{e}");
        assert_eq!(names(d.path()), ["mydata"], "nothing created beside it");
        // An earlier output with a file added to it afterwards: refused too.
        let out = d.path().join("out");
        let mut s = Staging::new(&out, false).unwrap();
        std::fs::write(s.path("a.csv"), "1").unwrap();
        s.commit().unwrap();
        std::fs::write(out.join("added.txt"), "mine").unwrap();
        assert!(check(&out, false)
            .unwrap_err()
            .to_string()
            .contains("`added.txt`"));
        // A marker that does not list a file does not make it ours.
        std::fs::remove_file(out.join("added.txt")).unwrap();
        std::fs::create_dir(out.join("a_dir")).unwrap();
        assert!(check(&out, false).is_err());
        std::fs::remove_dir(out.join("a_dir")).unwrap();
        assert!(check(&out, false).is_ok());
        // --force replaces the folder with everything in it.
        let mut s = Staging::new(&dest, true).unwrap();
        std::fs::write(s.path("b.csv"), "2").unwrap();
        s.commit().unwrap();
        assert_eq!(names(&dest), [MARKER, "b.csv"]);
    }

    #[test]
    fn stale_temporary_folders_of_dead_processes_are_removed() {
        let d = tempfile::tempdir().unwrap();
        // A process id above the kernel's limit (2^22) never runs.
        let dead = d.path().join(".out.tmp-4294967295-123");
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(dead.join(STAGING_MARKER), "4294967295\n").unwrap();
        // The same shape without the marker, another name, and a live
        // process's (this one's parent: it runs).
        let unmarked = d.path().join(".out.tmp-4294967295-124");
        std::fs::create_dir(&unmarked).unwrap();
        let other = d.path().join(".other.tmp-4294967295-1");
        std::fs::create_dir(&other).unwrap();
        std::fs::write(other.join(STAGING_MARKER), "").unwrap();
        let live = d.path().join(format!(
            ".out.tmp-{}-1",
            std::os::unix::process::parent_id()
        ));
        std::fs::create_dir(&live).unwrap();
        std::fs::write(live.join(STAGING_MARKER), "").unwrap();
        let s = Staging::new(&d.path().join("out"), false).unwrap();
        let left = names(d.path());
        assert!(
            !left.contains(&".out.tmp-4294967295-123".to_string()),
            "{left:?}"
        );
        for kept in [&unmarked, &other, &live] {
            assert!(kept.exists(), "{} removed", kept.display());
        }
        drop(s);
    }
}

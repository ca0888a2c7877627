//! Where output goes, the way Unix tools do it.
//!
//! * `-o -` (or no `-o`) is standard output.
//! * A target that exists and is not a regular file — a FIFO, a character device such as
//!   `/dev/null`, `/dev/stdout` — is opened and written in place, never replaced.
//! * A regular file (or a new one) is written to a temporary file beside it and renamed over
//!   it at the end, so a failed run never leaves half a file in place of a good one. A
//!   symlink is followed: its target is replaced, the link kept.
//! * The temporary file is removed on every failure (it is a [`tempfile::NamedTempFile`])
//!   and on SIGINT / SIGTERM / SIGHUP ([`install_signal_cleanup`]).
//! * Every location is checked before any work ([`Target::plan`]), and an output that is
//!   one of the inputs, or two outputs that are one file, are refused ([`check_distinct`]).

use anyhow::{Context, Result, bail};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files alive now: removed by the signal handler.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Remove the live temporary files on SIGINT, SIGTERM or SIGHUP, then exit with
/// `128 + signal`.
pub fn install_signal_cleanup() -> Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .context("cannot install the signal handler")?;
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            if let Ok(temps) = LIVE_TEMPS.lock() {
                for t in temps.iter() {
                    let _ = std::fs::remove_file(t);
                }
            }
            std::process::exit(128 + signal);
        }
    });
    Ok(())
}

/// Remove `path` if a signal ends the run before it is dropped.
pub fn register(path: &Path) {
    if let Ok(mut temps) = LIVE_TEMPS.lock() {
        temps.push(path.to_path_buf());
    }
}

/// The temporary file `path` is no longer to be removed by the signal handler (it was
/// moved into place, or it is removed by its owner).
pub fn unregister(path: &Path) {
    if let Ok(mut temps) = LIVE_TEMPS.lock() {
        temps.retain(|t| t != path);
    }
}

/// Where an output goes, decided (and checked) before the run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Standard output (`-o -` or no `-o`).
    Stdout,
    /// An existing file that is not a regular file (FIFO, device): written in place.
    InPlace(PathBuf),
    /// A regular file, new or existing (a symlink resolved to its target): replaced
    /// atomically. `shown` is the name the user gave.
    Replace {
        /// The file written (the symlink's target, if the name was a symlink).
        path: PathBuf,
        /// The name the user gave, for messages.
        shown: PathBuf,
    },
}

impl Target {
    /// Decide and check the target for `-o PATH` (`None` or `-`: standard output): a
    /// directory, a missing parent directory or a dangling chain of links is an error now,
    /// not after the run.
    pub fn plan(path: Option<&Path>) -> Result<Self> {
        let Some(path) = path.filter(|p| p.as_os_str() != "-") else {
            return Ok(Target::Stdout);
        };
        let shown = path.to_path_buf();
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => bail!("{}: is a directory", path.display()),
            Ok(m) if !m.is_file() => Ok(Target::InPlace(path.to_path_buf())),
            Ok(_) => Ok(Target::Replace {
                path: std::fs::canonicalize(path)
                    .with_context(|| format!("{}: cannot resolve", path.display()))?,
                shown,
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                // A new file (or a symlink to one that does not exist yet).
                let resolved = resolve_links(path)?;
                let dir = parent_of(&resolved);
                match std::fs::metadata(&dir) {
                    Ok(m) if m.is_dir() => {}
                    _ => bail!(
                        "{}: the directory {} does not exist",
                        path.display(),
                        dir.display()
                    ),
                }
                let dir = std::fs::canonicalize(&dir)
                    .with_context(|| format!("{}: cannot resolve", dir.display()))?;
                let name = resolved
                    .file_name()
                    .with_context(|| format!("{}: not a file name", path.display()))?;
                Ok(Target::Replace {
                    path: dir.join(name),
                    shown,
                })
            }
            Err(e) => Err(e).with_context(|| format!("{}: cannot use as output", path.display())),
        }
    }

    /// What messages call it.
    pub fn name(&self) -> String {
        match self {
            Target::Stdout => "standard output".into(),
            Target::InPlace(p) => p.display().to_string(),
            Target::Replace { shown, .. } => shown.display().to_string(),
        }
    }

    /// The file's identity, if it exists: (device, inode).
    fn identity(&self) -> Option<(u64, u64)> {
        match self {
            Target::Stdout => None,
            Target::InPlace(p) | Target::Replace { path: p, .. } => identity(p),
        }
    }

    /// The path that will hold the output, for comparing two new outputs.
    fn destination(&self) -> Option<&Path> {
        match self {
            Target::Replace { path, .. } => Some(path),
            _ => None,
        }
    }
}

/// The mode the finished output gets: that of the file it replaces, else `0666` less the
/// umask (as `File::create` would), not the temporary file's private `0600`.
fn output_permissions(path: &Path) -> Option<std::fs::Permissions> {
    match std::fs::metadata(path) {
        Ok(m) => Some(m.permissions()),
        #[cfg(unix)]
        Err(_) => Some(std::os::unix::fs::PermissionsExt::from_mode(0o666)),
        #[cfg(not(unix))]
        Err(_) => None,
    }
}

/// Follow a chain of symlinks at `path` (which need not exist at the end).
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)
                    .with_context(|| format!("{}: cannot read the link", p.display()))?;
                p = if link.is_absolute() {
                    link
                } else {
                    parent_of(&p).join(link)
                };
            }
            _ => return Ok(p),
        }
    }
    bail!("{}: too many levels of symbolic links", path.display())
}

fn parent_of(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(unix)]
fn identity(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(p: &Path) -> Option<(u64, u64)> {
    let _ = p;
    None
}

/// Refuse, before any work, an output that is one of the `inputs` (the same file by
/// device and inode, whatever the names) or two outputs that are the same file.
/// Devices such as `/dev/null` may be given twice.
pub fn check_distinct(inputs: &[(&str, &Path)], outputs: &[(&str, &Target)]) -> Result<()> {
    for (what, out) in outputs {
        if matches!(out, Target::InPlace(_)) {
            continue;
        }
        let Some(id) = out.identity() else { continue };
        for (input_what, input) in inputs {
            if identity(input) == Some(id) {
                bail!(
                    "{what} {} is the {input_what} {}: refusing to overwrite an input",
                    out.name(),
                    input.display()
                );
            }
        }
    }
    for (i, (what_a, a)) in outputs.iter().enumerate() {
        for (what_b, b) in &outputs[i + 1..] {
            let same_file = a.destination().is_some() && a.destination() == b.destination();
            if same_file {
                bail!("{what_a} and {what_b} are the same file {}", a.name());
            }
            if matches!(a, Target::Stdout) && matches!(b, Target::Stdout) {
                bail!("{what_a} and {what_b} are both standard output: give one of them a file");
            }
        }
    }
    Ok(())
}

/// An open output: rows go through [`Output::writer`]; [`Output::finish`] completes it.
pub struct Output {
    writer: BufWriter<Box<dyn Write + Send>>,
    /// While a regular file is being written: the temporary file and the final path.
    temp: Option<(tempfile::TempPath, PathBuf)>,
    name: String,
}

impl Output {
    /// Open the target planned by [`Target::plan`].
    pub fn open(target: &Target) -> Result<Self> {
        let name = target.name();
        let (sink, temp): (Box<dyn Write + Send>, _) = match target {
            Target::Stdout => (Box::new(std::io::stdout()), None),
            Target::InPlace(p) => (
                Box::new(
                    std::fs::OpenOptions::new()
                        .write(true)
                        .open(p)
                        .with_context(|| format!("{name}: cannot open for writing"))?,
                ),
                None,
            ),
            Target::Replace { path, .. } => {
                let dir = parent_of(path);
                let file_name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "out".into());
                let prefix = format!(".{file_name}.");
                let mut builder = tempfile::Builder::new();
                builder.prefix(&prefix).suffix(".tmp");
                if let Some(mode) = output_permissions(path) {
                    builder.permissions(mode);
                }
                let temp = builder.tempfile_in(&dir).with_context(|| {
                    format!("{name}: cannot create a file in {}", dir.display())
                })?;
                let (file, temp_path): (File, _) = temp.into_parts();
                register(&temp_path);
                (Box::new(file), Some((temp_path, path.clone())))
            }
        };
        Ok(Self {
            writer: BufWriter::with_capacity(1 << 16, sink),
            temp,
            name,
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut dyn Write {
        &mut self.writer
    }

    /// Flush and, for a regular file, move it into place.
    pub fn finish(mut self) -> Result<()> {
        let name = self.name.clone();
        self.writer
            .flush()
            .with_context(|| format!("{name}: cannot write"))?;
        if let Some((temp, path)) = self.temp.take() {
            let temp_name = temp.to_path_buf();
            let result = temp
                .persist(&path)
                .with_context(|| format!("{name}: cannot move the output into place"));
            unregister(&temp_name);
            result?;
        }
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        // Reached with `temp` set only when `finish` was not: the TempPath removes the file.
        if let Some((temp, _)) = self.temp.take() {
            unregister(&temp);
            drop(temp);
        }
    }
}

/// Whether an error comes from writing to a closed pipe (the reader went away): such a
/// run ends quietly, as `head` expects.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

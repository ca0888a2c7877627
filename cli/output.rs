//! Output files are written to a temporary file in the same directory and renamed at
//! the end, so a failed run never leaves a half-written file in place of a good one.

use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where rows go: standard output, or a file that appears only when [`Output::finish`] runs.
pub struct Output {
    writer: Box<dyn Write>,
    /// `(temporary, final)` paths while a file is being written.
    paths: Option<(PathBuf, PathBuf)>,
}

impl Output {
    /// Open the sink: `None` is standard output.
    pub fn create(target: Option<&Path>) -> Result<Self> {
        let Some(target) = target else {
            return Ok(Self {
                writer: Box::new(BufWriter::new(std::io::stdout())),
                paths: None,
            });
        };
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let temp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        let file = File::create(&temp)
            .with_context(|| format!("{}: cannot create the output", target.display()))?;
        Ok(Self {
            writer: Box::new(BufWriter::new(file)),
            paths: Some((temp, target.to_path_buf())),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut dyn Write {
        &mut self.writer
    }

    /// Flush and move the file into place.
    pub fn finish(mut self) -> Result<()> {
        let what = self
            .paths
            .as_ref()
            .map_or("standard output".into(), |(_, t)| t.display().to_string());
        self.writer
            .flush()
            .with_context(|| format!("{what}: cannot write"))?;
        if let Some((temp, target)) = self.paths.take() {
            std::fs::rename(&temp, &target).with_context(|| {
                format!("{}: cannot move the output into place", target.display())
            })?;
        }
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        // Reached with paths set only when `finish` was not: remove the temporary file.
        if let Some((temp, _)) = self.paths.take() {
            let _ = std::fs::remove_file(temp);
        }
    }
}

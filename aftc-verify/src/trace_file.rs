//! A run's `trace.csv` written while the run integrates: the rows go in blocks to a thread
//! of their own, which formats and writes them, so the integration keeps its core and the
//! file is complete when the run ends. The file is byte for byte what
//! [`Trace::write_csv`](aftc_core::sim::Trace::write_csv) writes of the finished run.
//!
//! ```
//! use aftc_core::sim::{Settings, simulate};
//! use aftc_core::spec::Spec;
//! use aftc_verify::models::li2023;
//! use aftc_verify::trace_file::written_while_running;
//!
//! let spec = Spec::default_spec().unwrap();
//! let params = spec.param_table(None, &[]).unwrap();
//! let settings = Settings { t_end: 0.05, ..Settings::from_spec(&spec) };
//! let path = std::env::temp_dir().join("aftc-doc-trace.csv");
//! let run = written_while_running(&path, &mut |_| {}, |watch| {
//!     simulate(&spec, &li2023::Model, &params.values, &settings, watch)
//! })
//! .unwrap()
//! .unwrap();
//! let mut whole = Vec::new();
//! run.trace.write_csv(&mut whole).unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), whole);
//! ```

use aftc_core::sim::{Run, Watch, write_csv_header, write_csv_rows};
use std::io::Write;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

/// Values per block handed to the writer (64 KiB of `f64`).
const BLOCK: usize = 8192;

/// Blocks that may wait for the writer before the run waits for it.
const QUEUE: usize = 8;

/// What the run hands the writer: the header once, then blocks of whole rows.
enum Piece {
    Header(Vec<String>),
    Rows(Vec<f64>),
}

/// The watch of a run whose trace is written as it goes: each row's time to `progress`,
/// its values to the writer.
struct Streaming<'p> {
    progress: &'p mut dyn FnMut(f64),
    to_writer: SyncSender<Piece>,
    header_sent: bool,
    block: Vec<f64>,
}

impl Streaming<'_> {
    /// Hands `piece` to the writer; a writer that stopped on an I/O error has said why,
    /// so what it no longer takes is dropped.
    fn send(&self, piece: Piece) {
        let _ = self.to_writer.send(piece);
    }

    /// Hands the header on if it has not been yet, and the rows held back.
    fn flush(&mut self, columns: &[String]) {
        if !self.header_sent {
            self.send(Piece::Header(columns.to_vec()));
            self.header_sent = true;
        }
        if !self.block.is_empty() {
            let rows = std::mem::replace(&mut self.block, Vec::with_capacity(BLOCK));
            self.send(Piece::Rows(rows));
        }
    }
}

impl Watch for Streaming<'_> {
    fn row(&mut self, columns: &[String], row: &[f64]) {
        (self.progress)(row[0]);
        self.block.extend_from_slice(row);
        if !self.header_sent || self.block.len() >= BLOCK {
            self.flush(columns);
        }
    }
}

/// Runs `run` with a watch that writes its trace to `path` (its directory created) while
/// it integrates, and tells `progress` the time of each row. Gives `run`'s result, once
/// the file is complete.
///
/// # Errors
/// An I/O error writing `path`, with the path; the run itself still ran to its end.
pub fn written_while_running<E>(
    path: &Path,
    progress: &mut dyn FnMut(f64),
    run: impl FnOnce(&mut dyn Watch) -> Result<Run, E>,
) -> Result<Result<Run, E>, String> {
    let (to_writer, from_run) = sync_channel(QUEUE);
    std::thread::scope(|scope| {
        let writer = scope.spawn(|| write_pieces(path, from_run));
        let mut watch = Streaming {
            progress,
            to_writer,
            header_sent: false,
            block: Vec::with_capacity(BLOCK),
        };
        let result = run(&mut watch);
        if let Ok(r) = &result {
            watch.flush(&r.trace.columns);
        }
        drop(watch);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err("the writer panicked".into()));
        written.map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
        Ok(result)
    })
}

/// The writer's side: creates `path` and writes what arrives until the run is done.
fn write_pieces(path: &Path, pieces: Receiver<Piece>) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    }
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
    let mut width = 1;
    for piece in pieces {
        match piece {
            Piece::Header(columns) => {
                width = columns.len();
                write_csv_header(&mut w, &columns)
            }
            Piece::Rows(rows) => write_csv_rows(&mut w, width, &rows),
        }
        .map_err(|e| e.to_string())?;
    }
    w.flush().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::sim::{Settings, simulate};
    use aftc_core::spec::Spec;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir()
            .join(format!("aftc-trace-file-{}", std::process::id()))
            .join(name)
    }

    /// Runs the paper's spec in `mode` to `t_end`, writing the trace as it goes; gives the
    /// run, the file's bytes and the times `progress` saw.
    fn streamed(mode: Option<&str>, t_end: f64, name: &str) -> (Run, Vec<u8>, Vec<f64>) {
        let spec = Spec::default_spec().unwrap();
        let params = spec.param_table(mode, &[]).unwrap();
        let settings = Settings {
            t_end,
            ..Settings::from_spec(&spec)
        };
        let path = temp(name);
        let mut seen = Vec::new();
        let run = written_while_running(&path, &mut |t| seen.push(t), |watch| {
            simulate(&spec, &crate::models::li2023::Model, &params.values, &settings, watch)
        })
        .unwrap()
        .unwrap();
        (run, std::fs::read(&path).unwrap(), seen)
    }

    fn whole(run: &Run) -> Vec<u8> {
        let mut bytes = Vec::new();
        run.trace.write_csv(&mut bytes).unwrap();
        bytes
    }

    #[test]
    fn a_file_of_many_blocks_is_the_finished_trace() {
        let (run, file, seen) = streamed(None, 3.0, "many.csv");
        assert!(run.trace.data.len() > 4 * BLOCK, "{} values", run.trace.data.len());
        assert_eq!(file, whole(&run));
        assert_eq!(seen, run.trace.column("t").unwrap());
    }

    #[test]
    fn a_run_that_stops_early_leaves_its_whole_trace() {
        let (run, file, _) = streamed(Some("traditional"), 20.0, "stopped.csv");
        assert!(run.stop.is_some(), "the baseline stops in the first fault window");
        assert_eq!(file, whole(&run));
    }

    #[test]
    fn an_unwritable_file_is_an_error_naming_it() {
        let blocker = temp("blocker");
        std::fs::create_dir_all(blocker.parent().unwrap()).unwrap();
        std::fs::write(&blocker, b"a file, not a directory").unwrap();
        let path = blocker.join("trace.csv");
        let spec = Spec::default_spec().unwrap();
        let params = spec.param_table(None, &[]).unwrap();
        let settings = Settings {
            t_end: 0.5,
            ..Settings::from_spec(&spec)
        };
        let e = written_while_running(&path, &mut |_| {}, |watch| {
            simulate(&spec, &crate::models::li2023::Model, &params.values, &settings, watch)
        })
        .err()
        .expect("the file cannot be created");
        assert!(e.contains(&path.display().to_string()), "{e}");
    }
}

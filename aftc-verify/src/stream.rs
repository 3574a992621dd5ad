//! A run's `trace.csv` and `envelope.csv` written while the run integrates: the rows go
//! in blocks to a thread of their own, which formats and writes them, so the integration
//! keeps its core and the files are complete when the run ends. Each file is byte for byte
//! what [`Trace::write_csv`] and [`Envelope::write_csv`] write of the finished run. The
//! writer also lays the trace out by column on the way (for the figures).
//!
//! ```
//! use aftc_core::sim::{Settings, simulate};
//! use aftc_core::spec::Spec;
//! use aftc_verify::models::li2023;
//! use aftc_verify::stream::written_while_running;
//!
//! let spec = Spec::default_spec().unwrap();
//! let params = spec.param_table(None, &[]).unwrap();
//! let settings = Settings { t_end: 0.05, ..Settings::from_spec(&spec) };
//! let dir = std::env::temp_dir().join("aftc-doc-stream");
//! let (run, columns) = written_while_running(&dir, &mut |_| {}, |watch| {
//!     simulate(&spec, &li2023::Model, &params.values, &settings, watch)
//! })
//! .unwrap();
//! let run = run.unwrap();
//! let mut whole = Vec::new();
//! run.trace.write_csv(&mut whole).unwrap();
//! assert_eq!(std::fs::read(dir.join("trace.csv")).unwrap(), whole);
//! assert_eq!(columns[0], run.trace.column("t").unwrap());
//! ```

use aftc_core::sim::{Envelope, Run, Trace, Watch, write_csv_header, write_csv_rows};
use std::io::Write;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

/// Values per block handed to the writer (64 KiB of `f64`).
const BLOCK: usize = 8192;

/// Blocks that may wait for the writer before the run waits for it.
const QUEUE: usize = 8;

/// The files written, in the order of [`Piece`]'s file index.
const FILES: [&str; 2] = ["trace.csv", "envelope.csv"];

/// What the run hands the writer for file `FILES[i]`: its header once, then blocks of
/// whole rows.
enum Piece {
    Header(usize, Vec<String>),
    Rows(usize, Vec<f64>),
}

/// The watch of a run whose outputs are written as it goes: each row's time to
/// `progress`, the rows to the writer.
struct Streaming<'p> {
    progress: &'p mut dyn FnMut(f64),
    to_writer: SyncSender<Piece>,
    headers_sent: bool,
    /// Rows held back, per file.
    blocks: [Vec<f64>; 2],
}

impl Streaming<'_> {
    /// Hands `piece` to the writer; a writer that stopped on an I/O error has said why,
    /// so what it no longer takes is dropped.
    fn send(&self, piece: Piece) {
        let _ = self.to_writer.send(piece);
    }

    /// Hands the headers on if they have not been yet, and every row held back.
    fn flush(&mut self, trace: &Trace, envelope: &Envelope) {
        if !self.headers_sent {
            self.send(Piece::Header(0, trace.columns.clone()));
            self.send(Piece::Header(1, envelope.csv_columns()));
            self.headers_sent = true;
        }
        for i in 0..FILES.len() {
            if !self.blocks[i].is_empty() {
                let rows = std::mem::replace(&mut self.blocks[i], Vec::with_capacity(BLOCK));
                self.send(Piece::Rows(i, rows));
            }
        }
    }
}

impl Watch for Streaming<'_> {
    fn row(&mut self, trace: &Trace, envelope: &Envelope) {
        let row = trace.last_row();
        (self.progress)(row[0]);
        self.blocks[0].extend_from_slice(row);
        // An envelope of no signals has no rows (its file is its header alone).
        if let Some(bin) = envelope.rows().checked_sub(1) {
            envelope.csv_row(bin, row[0], &mut self.blocks[1]);
        }
        if !self.headers_sent || self.blocks.iter().any(|b| b.len() >= BLOCK) {
            self.flush(trace, envelope);
        }
    }
}

/// A trace laid out by column: the values of `columns[k]` in entry `k`.
pub type ByColumn = Vec<Vec<f64>>;

/// Runs `run` with a watch that writes its `trace.csv` and `envelope.csv` into `dir`
/// (created) while it integrates, and tells `progress` the time of each row. Gives
/// `run`'s result, once the files are complete, and its trace by column.
///
/// # Errors
/// An I/O error writing a file, with its path; the run itself still ran to its end.
pub fn written_while_running<E>(
    dir: &Path,
    progress: &mut dyn FnMut(f64),
    run: impl FnOnce(&mut dyn Watch) -> Result<Run, E>,
) -> Result<(Result<Run, E>, ByColumn), String> {
    let (to_writer, from_run) = sync_channel(QUEUE);
    std::thread::scope(|scope| {
        let writer = scope.spawn(|| write_pieces(dir, from_run));
        let mut watch = Streaming {
            progress,
            to_writer,
            headers_sent: false,
            blocks: [Vec::with_capacity(BLOCK), Vec::with_capacity(BLOCK)],
        };
        let result = run(&mut watch);
        if let Ok(r) = &result {
            watch.flush(&r.trace, &r.envelope);
        }
        drop(watch);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err("the writer panicked".into()));
        Ok((result, written?))
    })
}

/// The trace of a finished run by column, as the writer lays it out while the run goes on.
#[must_use]
pub fn by_column(trace: &Trace) -> ByColumn {
    let mut columns = ByColumn::new();
    append_rows(&mut columns, trace.columns.len(), &trace.data);
    columns
}

/// Appends whole rows (`width` values each) to a trace laid out by column.
fn append_rows(columns: &mut ByColumn, width: usize, rows: &[f64]) {
    columns.resize(width, Vec::new());
    for row in rows.chunks_exact(width.max(1)) {
        columns.iter_mut().zip(row).for_each(|(c, &v)| c.push(v));
    }
}

/// The writer's side: creates the files in `dir` and writes what arrives until the run
/// is done; gives the trace by column.
fn write_pieces(dir: &Path, pieces: Receiver<Piece>) -> Result<ByColumn, String> {
    let err =
        |name: &str, e: std::io::Error| format!("cannot write `{}`: {e}", dir.join(name).display());
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    let mut files = Vec::new();
    for name in FILES {
        let file = std::fs::File::create(dir.join(name)).map_err(|e| err(name, e))?;
        files.push((std::io::BufWriter::with_capacity(1 << 16, file), 1));
    }
    let mut by_column = ByColumn::new();
    for piece in pieces {
        if let Piece::Rows(0, rows) = &piece {
            append_rows(&mut by_column, files[0].1, rows);
        }
        let (i, written) = match piece {
            Piece::Header(i, columns) => {
                files[i].1 = columns.len();
                (i, write_csv_header(&mut files[i].0, &columns))
            }
            Piece::Rows(i, rows) => {
                let (w, width) = &mut files[i];
                (i, write_csv_rows(w, *width, &rows))
            }
        };
        written.map_err(|e| err(FILES[i], e))?;
    }
    for (i, (mut w, _)) in files.into_iter().enumerate() {
        w.flush().map_err(|e| err(FILES[i], e))?;
    }
    Ok(by_column)
}

#[cfg(test)]
mod tests {
    use super::*;
    use aftc_core::sim::{Settings, simulate};
    use aftc_core::spec::Spec;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir()
            .join(format!("aftc-stream-{}", std::process::id()))
            .join(name)
    }

    /// The paper's run in `mode`, with the spec's settings changed by `tweak`.
    fn paper_run(
        mode: Option<&str>,
        tweak: fn(&mut Settings),
        watch: &mut dyn Watch,
    ) -> Result<Run, aftc_core::sim::SimError> {
        let spec = Spec::default_spec().unwrap();
        let params = spec.param_table(mode, &[]).unwrap();
        let mut settings = Settings::from_spec(&spec);
        tweak(&mut settings);
        simulate(
            &spec,
            &crate::models::li2023::Model,
            &params.values,
            &settings,
            watch,
        )
    }

    /// Runs the paper's spec in `mode` with `tweak`, writing its files as it goes into
    /// `name`; checks they are the finished run's, and gives the run and the times
    /// `progress` saw.
    fn streamed(mode: Option<&str>, tweak: fn(&mut Settings), name: &str) -> (Run, Vec<f64>) {
        let dir = temp(name);
        let mut seen = Vec::new();
        let (run, by_column) = written_while_running(&dir, &mut |t| seen.push(t), |watch| {
            paper_run(mode, tweak, watch)
        })
        .unwrap();
        let run = run.unwrap();
        assert!(
            by_column == super::by_column(&run.trace),
            "{name}: by column"
        );
        for (k, name) in run.trace.columns.iter().enumerate() {
            assert_eq!(
                Some(&by_column[k]),
                run.trace.column(name).as_ref(),
                "{name}"
            );
        }
        let mut trace = Vec::new();
        run.trace.write_csv(&mut trace).unwrap();
        assert!(
            std::fs::read(dir.join("trace.csv")).unwrap() == trace,
            "{name}: trace.csv"
        );
        let mut envelope = Vec::new();
        let t = run.trace.column("t").unwrap();
        run.envelope.write_csv(&t, &mut envelope).unwrap();
        let file = std::fs::read(dir.join("envelope.csv")).unwrap();
        assert!(file == envelope, "{name}: envelope.csv");
        (run, seen)
    }

    #[test]
    fn files_of_many_blocks_are_the_finished_runs() {
        let (run, seen) = streamed(None, |s| s.t_end = 6.0, "many");
        let trace = run.trace.data.len();
        assert!(trace > 4 * BLOCK, "{trace} trace values");
        let envelope = run.envelope.rows() * run.envelope.csv_columns().len();
        assert!(envelope > BLOCK, "{envelope} envelope values");
        assert_eq!(seen, run.trace.column("t").unwrap());
    }

    #[test]
    fn a_run_that_stops_early_leaves_its_whole_files() {
        let (run, _) = streamed(Some("traditional"), |s| s.t_end = 20.0, "stopped");
        assert!(
            run.stop.is_some(),
            "the baseline stops in the first fault window"
        );
    }

    #[test]
    fn an_envelope_of_no_signals_is_its_header_alone() {
        let tweak = |s: &mut Settings| {
            s.t_end = 0.5;
            s.envelope.clear();
        };
        let (run, _) = streamed(None, tweak, "no-envelope");
        assert!(run.envelope.columns.is_empty());
    }

    #[test]
    fn an_unwritable_directory_is_an_error_naming_it() {
        let blocker = temp("blocker");
        std::fs::create_dir_all(blocker.parent().unwrap()).unwrap();
        std::fs::write(&blocker, b"a file, not a directory").unwrap();
        let dir = blocker.join("run");
        let e = written_while_running(&dir, &mut |_| {}, |w| paper_run(None, |s| s.t_end = 0.5, w))
            .map(|_| ())
            .expect_err("the directory cannot be created");
        assert!(e.contains(&dir.display().to_string()), "{e}");
    }
}

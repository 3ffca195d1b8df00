//! `irfront-log`: the engineers' tools over a flight's MCAP logs (FORMAT.md §3).
//!
//! ```text
//! irfront-log info LOG.mcap...
//! irfront-log summary --csv LOG.mcap...
//! irfront-log export --out DIR LOG.mcap...
//! irfront-log plot --out DIR LOG.mcap...
//! irfront-log recover IN.mcap OUT.mcap
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};
use irfront_tools::log::plot::{self, Geometry};
use irfront_tools::log::read::{Burst, LogFacts, Want, read_flight};
use irfront_tools::log::records::{SUMMARY_HEADER, Summary};
use irfront_tools::log::{LogError, export, info, progress, recover};

/// Reads irfront flight logs (one or many MCAP files; rotated files in time order).
#[derive(Debug, Parser)]
#[command(name = "irfront-log", version, about)]
struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Bursts, frames, drops, faults and the time span.
    Info {
        /// The log files.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
    /// summary.csv (one row per burst) on stdout.
    Summary {
        /// Print CSV (the only form).
        #[arg(long)]
        csv: bool,
        /// The log files.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
    /// Per burst: average TIFF, human-readable PNG, front CSV and PDF CSV.
    Export {
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// The log files.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
    /// Per burst: the image with front and dominant line, the PDF; and the timeline.
    Plot {
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// The log files.
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
    /// Copies every complete message of a log cut short into a clean, indexed MCAP.
    Recover {
        /// The damaged log.
        input: PathBuf,
        /// The clean copy.
        output: PathBuf,
    },
}

/// Reads the flight with a progress bar; `on_burst` sees every burst.
fn read(
    logs: &[PathBuf],
    want: Want,
    what: &str,
    on_burst: impl FnMut(Burst, &LogFacts) -> Result<(), LogError>,
) -> anyhow::Result<LogFacts> {
    let pb = progress::bar(0, what);
    let facts = read_flight(
        logs,
        want,
        |done, total| {
            pb.set_length(total);
            pb.set_position(done);
        },
        on_burst,
    )?;
    pb.finish_and_clear();
    for f in &facts.files {
        if let Some(why) = &f.cut {
            eprintln!(
                "irfront-log: {} is cut short ({why}); read up to its last complete chunk",
                f.path.display()
            );
        }
    }
    Ok(facts)
}

fn create_dir(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    match args.cmd {
        Cmd::Info { logs } => {
            let mut bursts = Vec::new();
            let facts = read(&logs, Want::default(), "reading", |b, _| {
                bursts.push(b.summary);
                Ok(())
            })?;
            print!("{}", info::report(&facts, &bursts));
        }
        Cmd::Summary { csv, logs } => {
            if !csv {
                bail!("summary prints CSV only: use `irfront-log summary --csv LOG.mcap...`");
            }
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            writeln!(out, "{SUMMARY_HEADER}")?;
            let mut rows = Vec::new();
            read(&logs, Want::default(), "reading", |b, _| {
                rows.push(b.summary.csv_row());
                Ok(())
            })?;
            for r in rows {
                writeln!(out, "{r}")?;
            }
            out.flush()?;
        }
        Cmd::Export { out, logs } => {
            create_dir(&out)?;
            let mut missing = Vec::new();
            let mut written = 0usize;
            let facts = read(&logs, Want { products: true }, "exporting", |b, _| {
                let e = export::export_burst(&out, &b)?;
                written += e.written.len();
                missing.extend(e.missing);
                Ok(())
            })?;
            for m in &missing {
                eprintln!("irfront-log: {m}");
            }
            println!(
                "irfront-log export: {} bursts, {written} files in {}",
                facts.bursts,
                out.display()
            );
            if facts.bursts == 0 {
                bail!("no burst summaries in the log: nothing to export");
            }
        }
        Cmd::Plot { out, logs } => {
            create_dir(&out)?;
            // The rig (metadata) comes first in every file; a log without one gets
            // the PDF and the timeline, not the image figures.
            let mut geo: Option<Result<Geometry, String>> = None;
            let mut summaries: Vec<Summary> = Vec::new();
            let mut missing = Vec::new();
            let mut written = 0usize;
            let facts = read(&logs, Want { products: true }, "plotting", |b, so_far| {
                if geo.is_none() {
                    geo = so_far.rig_toml.as_deref().map(Geometry::from_rig_toml);
                }
                let id = b.summary.burst;
                match &geo {
                    Some(Ok(g)) => {
                        let p = out.join(format!("burst_{id}.png"));
                        match plot::plot_burst_image(&p, &b, g) {
                            Ok(()) => written += 1,
                            Err(LogError::Missing { what }) => missing.push(what),
                            Err(e) => return Err(e),
                        }
                    }
                    Some(Err(e)) => missing.push(format!(
                        "burst {id}: the log's rig does not parse ({e}): no image figure"
                    )),
                    None => missing.push(format!("burst {id}: no rig in the log: no image figure")),
                }
                let p = out.join(format!("burst_{id}_pdf.png"));
                match plot::plot_burst_pdf(&p, &b) {
                    Ok(()) => written += 1,
                    Err(LogError::Missing { what }) => missing.push(what),
                    Err(e) => return Err(e),
                }
                summaries.push(b.summary);
                Ok(())
            });
            let facts = facts?;
            let p = out.join("timeline.png");
            plot::plot_timeline(&p, &summaries)?;
            written += 1;
            for m in &missing {
                eprintln!("irfront-log: {m}");
            }
            println!(
                "irfront-log plot: {} bursts, {written} figures in {}",
                facts.bursts,
                out.display()
            );
        }
        Cmd::Recover { input, output } => {
            let r = recover::recover(&input, &output)?;
            match &r.cut {
                Some(why) => println!(
                    "irfront-log recover: kept {} messages, {} metadata, {} attachments of {} (cut: {why}) in {}",
                    r.messages,
                    r.metadata,
                    r.attachments,
                    input.display(),
                    output.display()
                ),
                None => println!(
                    "irfront-log recover: kept {} messages, {} metadata, {} attachments of {} (complete) in {}",
                    r.messages,
                    r.metadata,
                    r.attachments,
                    input.display(),
                    output.display()
                ),
            }
        }
    }
    Ok(())
}

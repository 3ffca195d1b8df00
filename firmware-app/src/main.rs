//! `irfront`: the on-aircraft processor. Parses the command line and calls the library.

use clap::Parser;
use irfront::app;
use irfront::cli::{Cli, Command};
use irfront::csv_out::CsvPaths;
#[cfg(feature = "sim")]
use irfront::demo::{self, DemoOptions};
use irfront::detect::DetectOptions;

/// With `IRFRONT_REPORT_RSS` set, prints the process's peak resident set (`VmHWM`
/// of /proc/self/status) on stderr: `irfront: peak RSS N KiB (VmHWM)` (what
/// `irfront-bench --replay` and the memory test read).
fn report_peak_rss() {
    if std::env::var_os("IRFRONT_REPORT_RSS").is_none() {
        return;
    }
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    if let Some(kib) = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
    {
        eprintln!("irfront: peak RSS {kib} KiB (VmHWM)");
    }
}

fn main() {
    // Before anything large is allocated (docs/memory.md).
    irfront::malloc::pin_mmap_threshold();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Replay {
            bundle,
            output,
            summary,
            fronts,
            poses,
            pace,
            superres,
        } => app::replay_with(
            &bundle,
            &output,
            &CsvPaths {
                summary,
                fronts,
                poses,
            },
            pace,
            superres,
        )
        .map(|r| {
            let d = r.diagnostics;
            eprintln!(
                "irfront: {} frames, {} processed, {} with pose, {} skipped as corrupt, {} bursts, {:.1} s -> {}",
                d.acquired + d.corrupt,
                d.processed,
                d.with_pose,
                d.corrupt,
                d.bursts,
                r.wall_s,
                output.display()
            );
            if std::env::var_os(irfront::threads::THREADS_ENV).is_some() {
                eprintln!("irfront: {}", r.cpu.describe());
            }
            report_peak_rss();
        }),
        #[cfg(feature = "sim")]
        Command::Demo {
            serial,
            baud,
            output,
            sensor_px,
            bursts,
            frames_per_burst,
        } => demo::demo(&DemoOptions {
            serial,
            baud,
            output,
            sensor_px,
            bursts,
            frames_per_burst,
        })
        .map(|(path, r)| {
            println!(
                "irfront demo: {} frames, {} bursts in {:.1} s; MCAP log {}",
                r.diagnostics.processed,
                r.diagnostics.bursts,
                r.wall_s,
                path.display()
            );
        }),
        Command::Detect {
            images,
            xc_map,
            rows,
            angles,
            lowpass_px,
            laminar,
            summary,
            fronts,
        } => app::detect(&DetectOptions {
            images,
            xc_map,
            rows,
            angles_deg: angles,
            lowpass_sigma_px: lowpass_px,
            laminar,
            summary,
            fronts,
        })
        .map(|r| {
            println!("dominant_xc = {}", r.summary.dominant_xc);
            println!("{}", r.describe());
        }),
        Command::Run { config } => app::run_flight(&config).map(|_| ()),
        Command::Calib { what } => app::calib(&what),
    };
    if let Err(e) = result {
        eprintln!("irfront: {e}");
        std::process::exit(1);
    }
}

//! The command line (FORMAT.md §3), parsed with clap.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::source::pace::Pace;

/// `irfront`: the on-aircraft IR transition processor.
#[derive(Debug, Parser)]
#[command(name = "irfront", version, about)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Processes every frame of a bundle exactly as the aircraft would.
    Replay {
        /// The bundle directory.
        bundle: PathBuf,
        /// The MCAP log to write.
        #[arg(long)]
        output: PathBuf,
        /// Per-burst summary CSV.
        #[arg(long)]
        summary: Option<PathBuf>,
        /// Per-frame fronts CSV (long form).
        #[arg(long)]
        fronts: Option<PathBuf>,
        /// Per-frame poses CSV.
        #[arg(long)]
        poses: Option<PathBuf>,
        /// Deliver frames at their recorded times, or as fast as processed.
        #[arg(long, value_enum, default_value_t = Pace::Fast)]
        pace: Pace,
        /// Also write the super-resolved burst average, on the grid refined by this
        /// factor (2 = half the pitch; 0 = off), to `/irfront/burst/superres`
        /// (overrides the rig's `[processing] superres_factor`).
        #[arg(long, value_name = "FACTOR")]
        superres: Option<usize>,
    },
    /// Flies the built-in simulated flight through the aircraft code path.
    #[cfg(feature = "sim")]
    Demo {
        /// Send the telemetry as MAVLink to this serial device.
        #[arg(long)]
        serial: Option<PathBuf>,
        /// Baud rate of `--serial`.
        #[arg(long, default_value_t = 57600, requires = "serial")]
        baud: u32,
        /// Write the MCAP here instead of a temporary file.
        #[arg(long)]
        output: Option<PathBuf>,
        /// Sensor size of the simulated camera, px (square).
        #[arg(long, default_value_t = 256)]
        sensor_px: usize,
        /// Bursts to fly.
        #[arg(long, default_value_t = 3)]
        bursts: usize,
        /// Frames per burst.
        #[arg(long, default_value_t = 10)]
        frames_per_burst: usize,
    },
    /// Runs unattended from a flight configuration.
    Run {
        /// The flight configuration (TOML).
        #[arg(long)]
        config: PathBuf,
    },
    /// Front detection and statistics on images already on the model (a wind
    /// tunnel's perspective-corrected images); the images are one burst.
    Detect {
        /// The images: 8- or 16-bit PGM, PNG or TIFF, grey or colour; columns
        /// streamwise (flow left to right), rows spanwise.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// `px,xc` CSV: column position → x/c, piecewise linear; only columns inside
        /// its knots are searched.
        #[arg(long = "xc-map", value_name = "MAP.csv")]
        xc_map: PathBuf,
        /// Search only rows R0..R1-1.
        #[arg(long, value_name = "R0:R1", value_parser = crate::detect::parse_rows)]
        rows: Option<(usize, usize)>,
        /// Characteristic transition angles, degrees from +x toward the top row
        /// (default 10,-10).
        #[arg(
            long,
            value_name = "DEG,...",
            value_delimiter = ',',
            allow_hyphen_values = true
        )]
        angles: Option<Vec<f64>>,
        /// Front low-pass σ, image pixels (irfront extension; default 1.5).
        #[arg(long = "lowpass-px", value_name = "SIGMA")]
        lowpass_px: Option<f64>,
        /// Which side of the front is brighter (irfront extension; default bright,
        /// a heated model; dark for a cooled one).
        #[arg(long, value_enum, default_value_t = crate::detect::Laminar::Bright)]
        laminar: crate::detect::Laminar,
        /// summary.csv to write (one row, burst 1).
        #[arg(long)]
        summary: Option<PathBuf>,
        /// fronts.csv to write (`frame,row,x_px,xc`).
        #[arg(long)]
        fronts: Option<PathBuf>,
    },
    /// Ground calibrations.
    Calib {
        /// Which calibration.
        #[command(subcommand)]
        what: CalibCommand,
    },
}

/// `irfront calib …` (FORMAT.md §3).
#[derive(Debug, Subcommand)]
pub enum CalibCommand {
    /// Camera intrinsics from images of a planar chessboard; writes a `[camera]` table
    /// and prints the RMS reprojection error in pixels. The distortion model is chosen
    /// by held-out residual; warnings (stderr, report) say when the calibration cannot
    /// be trusted.
    Intrinsics {
        /// Inner corners, `COLSxROWS` (e.g. `9x6`).
        #[arg(long)]
        board: String,
        /// Square size, mm.
        #[arg(long = "square-mm")]
        square_mm: f64,
        /// The `[camera]` TOML to write.
        #[arg(long)]
        output: PathBuf,
        /// Also write OpenCV's FileStorage YAML (`cv2.FileStorage` reads it).
        #[arg(long = "opencv-yaml")]
        opencv_yaml: Option<PathBuf>,
        /// Also write a ROS `camera_info` YAML (`rational_polynomial`).
        #[arg(long = "ros-yaml")]
        ros_yaml: Option<PathBuf>,
        /// Write residual pictures (PNG) and a text report into this directory.
        #[arg(long)]
        report: Option<PathBuf>,
        /// The images (16-bit PGM/TIFF, 8-bit PGM, PNG).
        #[arg(required = true)]
        images: Vec<PathBuf>,
    },
    /// Converts a camera file among the `[camera]` TOML, OpenCV YAML and ROS
    /// `camera_info` YAML (the input's form is told from its content).
    Convert {
        /// The form to write.
        #[arg(long, value_parser = ["toml", "opencv", "ros"])]
        to: String,
        /// The camera file to read.
        input: PathBuf,
        /// The camera file to write.
        output: PathBuf,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_shapes() {
        Cli::command().debug_assert();
        let c = Cli::try_parse_from([
            "irfront",
            "replay",
            "b",
            "--output",
            "r.mcap",
            "--summary",
            "s.csv",
            "--pace",
            "recorded",
        ])
        .unwrap();
        match c.command {
            Command::Replay { pace, summary, .. } => {
                assert_eq!(pace, Pace::Recorded);
                assert_eq!(summary, Some(PathBuf::from("s.csv")));
            }
            _ => unreachable!(),
        }
        #[cfg(feature = "sim")]
        {
            assert!(Cli::try_parse_from(["irfront", "demo", "--baud", "9600"]).is_err());
            assert!(Cli::try_parse_from(["irfront", "demo", "--serial", "/dev/x"]).is_ok());
        }
        let c = Cli::try_parse_from([
            "irfront",
            "detect",
            "a.tiff",
            "b.png",
            "--xc-map",
            "m.csv",
            "--rows",
            "100:560",
            "--angles",
            "-10,10,90",
        ])
        .unwrap();
        match c.command {
            Command::Detect {
                images,
                rows,
                angles,
                ..
            } => {
                assert_eq!(images.len(), 2);
                assert_eq!(rows, Some((100, 560)));
                assert_eq!(angles, Some(vec![-10.0, 10.0, 90.0]));
            }
            _ => unreachable!(),
        }
        assert!(Cli::try_parse_from(["irfront", "detect", "--xc-map", "m.csv"]).is_err());
        assert!(
            Cli::try_parse_from(["irfront", "detect", "a", "--xc-map", "m", "--rows", "5:2"])
                .is_err()
        );
    }

    #[test]
    fn calib_shapes() {
        let c = Cli::try_parse_from([
            "irfront",
            "calib",
            "intrinsics",
            "--board",
            "9x6",
            "--square-mm",
            "40",
            "--output",
            "c.toml",
            "--ros-yaml",
            "r.yaml",
            "--report",
            "rep",
            "a.pgm",
        ])
        .unwrap();
        match c.command {
            Command::Calib {
                what:
                    CalibCommand::Intrinsics {
                        opencv_yaml,
                        ros_yaml,
                        report,
                        ..
                    },
            } => {
                assert_eq!(opencv_yaml, None);
                assert_eq!(ros_yaml, Some(PathBuf::from("r.yaml")));
                assert_eq!(report, Some(PathBuf::from("rep")));
            }
            _ => unreachable!(),
        }
        let c =
            Cli::try_parse_from(["irfront", "calib", "convert", "--to", "ros", "a", "b"]).unwrap();
        assert!(matches!(
            c.command,
            Command::Calib {
                what: CalibCommand::Convert { .. }
            }
        ));
        assert!(
            Cli::try_parse_from(["irfront", "calib", "convert", "--to", "xml", "a", "b"]).is_err()
        );
        assert!(Cli::try_parse_from(["irfront", "calib", "convert", "--to", "ros", "a"]).is_err());
    }
}

//! A flight-data bundle directory (FORMAT.md §2): opening and validating one, and
//! writing one ([`BundleWriter`]).
//!
//! ```text
//! bundle/
//!   rig.toml                  camera, model, fiducials, grid, detection
//!   frames.csv                one row per frame, in acquisition order
//!   frames/*.pgm              raw 16-bit sensor counts (file names are free)
//!   calibration/plates.csv    uniform-plate frames at known temperatures
//!   calibration/*.pgm
//! ```
//!
//! Errors name files relative to the bundle (`frames.csv line 4: ...`).

use std::ops::Range;
use std::path::{Path, PathBuf};

use irfront_core::{Image, Rig};

use crate::error::{BundleError, io_err};
use crate::frames_csv::{FrameRow, read_frames_named, write_frames_csv};
use crate::pgm::write_pgm16;
use crate::plates_csv::{PlateRow, read_plates_named, write_plates_csv};
use crate::rig_toml::{read_rig_named, write_rig};

/// `rig.toml`, relative to the bundle.
pub const RIG_FILE: &str = "rig.toml";
/// `frames.csv`, relative to the bundle.
pub const FRAMES_FILE: &str = "frames.csv";
/// `calibration/plates.csv`, relative to the bundle.
pub const PLATES_FILE: &str = "calibration/plates.csv";
/// The calibration needs at least this many distinct plate temperatures...
pub const MIN_PLATE_TEMPERATURES: usize = 3;
/// ...each with at least this many frames.
pub const MIN_FRAMES_PER_PLATE: usize = 8;

/// An opened bundle directory.
#[derive(Debug, Clone)]
pub struct Bundle {
    /// The bundle directory.
    pub root: PathBuf,
    /// Its validated rig.
    pub rig: Rig,
    /// `frames.csv`, in acquisition order.
    pub frames: Vec<FrameRow>,
    /// `calibration/plates.csv`.
    pub plates: Vec<PlateRow>,
}

/// The plate frames taken at one temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateGroup {
    /// Plate temperature, °C.
    pub temp_c: f64,
    /// Rows of `plates.csv` at that temperature, in file order.
    pub rows: Vec<usize>,
}

/// One burst: consecutive rows of `frames.csv` sharing a `burst` number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BurstSpan {
    /// The burst number.
    pub burst: i64,
    /// Its rows of `frames.csv` (contiguous, as the reader enforces).
    pub rows: Range<usize>,
}

impl Bundle {
    /// Opens and validates a bundle directory (rig, frames.csv, plates.csv; frames are
    /// read later, one by one). Checks that every listed file exists and that the plates
    /// cover at least [`MIN_PLATE_TEMPERATURES`] temperatures with at least
    /// [`MIN_FRAMES_PER_PLATE`] frames each.
    pub fn open(root: &Path) -> Result<Self, BundleError> {
        if !root.is_dir() {
            return Err(io_err(
                root,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "not a bundle directory (no such directory)",
                ),
            ));
        }
        let rig = read_rig_named(&root.join(RIG_FILE), Path::new(RIG_FILE))?;
        let frames = read_frames_named(&root.join(FRAMES_FILE), Path::new(FRAMES_FILE))?;
        let plates = read_plates_named(&root.join(PLATES_FILE), Path::new(PLATES_FILE))?;
        for (csv, line, file) in frames
            .iter()
            .map(|(l, r)| (FRAMES_FILE, *l, &r.file))
            .chain(plates.iter().map(|(l, r)| (PLATES_FILE, *l, &r.file)))
        {
            if !root.join(file).is_file() {
                return Err(BundleError::MissingFile {
                    csv: csv.into(),
                    line,
                    file: file.into(),
                });
            }
        }
        let bundle = Self {
            root: root.to_path_buf(),
            rig,
            frames: frames.into_iter().map(|(_, r)| r).collect(),
            plates: plates.into_iter().map(|(_, r)| r).collect(),
        };
        bundle.check_plates()?;
        Ok(bundle)
    }

    /// Absolute path of frame `i`.
    pub fn frame_path(&self, i: usize) -> PathBuf {
        self.root.join(&self.frames[i].file)
    }

    /// Absolute path of plate `i`.
    pub fn plate_path(&self, i: usize) -> PathBuf {
        self.root.join(&self.plates[i].file)
    }

    /// The plates grouped by (exactly equal) temperature, coldest first.
    pub fn plate_groups(&self) -> Vec<PlateGroup> {
        let mut groups: Vec<PlateGroup> = Vec::new();
        for (i, p) in self.plates.iter().enumerate() {
            match groups.iter_mut().find(|g| g.temp_c == p.temp_c) {
                Some(g) => g.rows.push(i),
                None => groups.push(PlateGroup {
                    temp_c: p.temp_c,
                    rows: vec![i],
                }),
            }
        }
        groups.sort_by(|a, b| a.temp_c.total_cmp(&b.temp_c));
        groups
    }

    /// The bursts of `frames.csv`, in acquisition order.
    pub fn bursts(&self) -> Vec<BurstSpan> {
        let mut out: Vec<BurstSpan> = Vec::new();
        for (i, f) in self.frames.iter().enumerate() {
            match out.last_mut() {
                Some(b) if b.burst == f.burst => b.rows.end = i + 1,
                _ => out.push(BurstSpan {
                    burst: f.burst,
                    rows: i..i + 1,
                }),
            }
        }
        out
    }

    fn check_plates(&self) -> Result<(), BundleError> {
        let groups = self.plate_groups();
        let usable = groups
            .iter()
            .filter(|g| g.rows.len() >= MIN_FRAMES_PER_PLATE)
            .count();
        if usable >= MIN_PLATE_TEMPERATURES {
            return Ok(());
        }
        let found: Vec<String> = groups
            .iter()
            .map(|g| {
                let short = if g.rows.len() < MIN_FRAMES_PER_PLATE {
                    " (too few)"
                } else {
                    ""
                };
                format!("{} °C: {} frames{short}", g.temp_c, g.rows.len())
            })
            .collect();
        Err(BundleError::NotEnoughPlates {
            path: PLATES_FILE.into(),
            reason: format!(
                "needs at least {MIN_PLATE_TEMPERATURES} distinct temperatures with at least {MIN_FRAMES_PER_PLATE} frames each, found {usable} ({})",
                found.join(", ")
            ),
        })
    }
}

/// Writes a bundle directory: `rig.toml` at creation, then frames and plates one by one
/// (`frames/<name>`, `calibration/<name>` as 16-bit PGM), and the two CSVs at
/// [`finish`](Self::finish).
#[derive(Debug)]
pub struct BundleWriter {
    root: PathBuf,
    width: usize,
    height: usize,
    frames: Vec<FrameRow>,
    plates: Vec<PlateRow>,
}

impl BundleWriter {
    /// Creates `root` (and `frames/`, `calibration/`) and writes the validated `rig.toml`.
    pub fn create(root: &Path, rig: &Rig) -> Result<Self, BundleError> {
        for d in [root.to_path_buf(), root.join("frames"), root.join("calibration")] {
            std::fs::create_dir_all(&d).map_err(|e| io_err(&d, e))?;
        }
        write_rig(&root.join(RIG_FILE), rig)?;
        Ok(Self {
            root: root.to_path_buf(),
            width: rig.camera.width,
            height: rig.camera.height,
            frames: Vec::new(),
            plates: Vec::new(),
        })
    }

    /// The bundle directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    fn check_size(&self, file: &str, img: &Image<u16>) -> Result<(), BundleError> {
        if img.size() != (self.width, self.height) {
            return Err(BundleError::SizeMismatch {
                path: file.into(),
                width: img.width(),
                height: img.height(),
                expected_width: self.width,
                expected_height: self.height,
            });
        }
        Ok(())
    }

    /// Writes `frames/<name>` and appends its row to `frames.csv`. Rows must come in
    /// acquisition order.
    pub fn add_frame(
        &mut self,
        name: &str,
        img: &Image<u16>,
        t_s: f64,
        burst: i64,
        freestream_c: f64,
    ) -> Result<(), BundleError> {
        let file = format!("frames/{name}");
        self.check_size(&file, img)?;
        write_pgm16(&self.root.join(&file), img)?;
        self.frames.push(FrameRow {
            file,
            t_s,
            burst,
            freestream_c,
        });
        Ok(())
    }

    /// Writes `calibration/<name>` and appends its row to `plates.csv`.
    pub fn add_plate(&mut self, name: &str, img: &Image<u16>, temp_c: f64) -> Result<(), BundleError> {
        let file = format!("calibration/{name}");
        self.check_size(&file, img)?;
        write_pgm16(&self.root.join(&file), img)?;
        self.plates.push(PlateRow { file, temp_c });
        Ok(())
    }

    /// Writes `frames.csv` and `calibration/plates.csv`; returns the bundle directory.
    pub fn finish(self) -> Result<PathBuf, BundleError> {
        write_frames_csv(&self.root.join(FRAMES_FILE), &self.frames)?;
        write_plates_csv(&self.root.join(PLATES_FILE), &self.plates)?;
        Ok(self.root)
    }
}

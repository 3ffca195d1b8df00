//! A flight-data bundle directory (FORMAT.md §2): opening and validating one. (Writing
//! one: [`crate::BundleWriter`].)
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

use irfront_core::Rig;

use crate::error::{BundleError, io_err};
use crate::frames_csv::{FrameRow, read_frames_named};
use crate::pgm::parse_pgm_header;
use crate::pgm_stream::read_head;
use crate::plates_csv::{PlateRow, read_plates_named};
use crate::rig_toml::read_rig_named;
use crate::tiff::{is_tiff, tiff16_dimensions};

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
    /// The line of `frames.csv` each of [`Self::frames`] came from (1-based).
    pub frame_lines: Vec<usize>,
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
    /// read later, one by one). Checks that every listed plate file exists and that the
    /// plates cover at least [`MIN_PLATE_TEMPERATURES`] temperatures with at least
    /// [`MIN_FRAMES_PER_PLATE`] frames each. A missing or unreadable *frame* file is a
    /// bad frame, not a bad bundle (FORMAT.md §3): it is reported and skipped when it
    /// is read ([`Bundle::missing_frames`] lists the missing ones up front).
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
        for (csv, line, file) in plates.iter().map(|(l, r)| (PLATES_FILE, *l, &r.file)) {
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
            frame_lines: frames.iter().map(|(l, _)| *l).collect(),
            frames: frames.into_iter().map(|(_, r)| r).collect(),
            plates: plates.into_iter().map(|(_, r)| r).collect(),
        };
        bundle.check_plates()?;
        Ok(bundle)
    }

    /// The rows of `frames.csv` whose file does not exist (or is not a regular file),
    /// each as the error naming its line and file; empty when every frame is there.
    pub fn missing_frames(&self) -> Vec<BundleError> {
        self.frames
            .iter()
            .zip(&self.frame_lines)
            .filter(|(r, _)| !self.root.join(&r.file).is_file())
            .map(|(r, &line)| BundleError::MissingFile {
                csv: FRAMES_FILE.into(),
                line,
                file: r.file.clone().into(),
            })
            .collect()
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

    /// Checks every listed frame and plate file without decoding its samples: the
    /// header must be a 16-bit PGM (or 16-bit grayscale TIFF) of the rig camera's size,
    /// and a PGM must hold all its samples. Returns one error per bad file (empty when
    /// all are good), each naming the file relative to the bundle. `open` does not do
    /// this, since a single bad frame must not stop a replay.
    pub fn check_frames(&self) -> Vec<BundleError> {
        let size = (self.rig.camera.width, self.rig.camera.height);
        self.frames
            .iter()
            .map(|r| &r.file)
            .chain(self.plates.iter().map(|r| &r.file))
            .filter_map(|f| check_frame_file(&self.root.join(f), Path::new(f), size).err())
            .collect()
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

/// Checks one frame file's header against the camera size (see [`Bundle::check_frames`]).
fn check_frame_file(fs: &Path, shown: &Path, size: (usize, usize)) -> Result<(), BundleError> {
    let mut f = std::fs::File::open(fs).map_err(|e| io_err(shown, e))?;
    let head = read_head(&mut f, shown)?;
    let bytes = &head.buf[..head.len];
    let (w, h, missing) = if is_tiff(bytes) {
        // A TIFF's directory may sit anywhere in the file: read it whole.
        let mut all = bytes.to_vec();
        std::io::Read::read_to_end(&mut f, &mut all).map_err(|e| io_err(shown, e))?;
        let (w, h) = tiff16_dimensions(&all, shown)?;
        (w, h, None)
    } else {
        let hd = parse_pgm_header(bytes, shown)?;
        let len = f.metadata().map_err(|e| io_err(shown, e))?.len() as usize;
        let found = len.saturating_sub(hd.data_offset);
        (
            hd.width,
            hd.height,
            (found < hd.sample_bytes()).then_some((hd.sample_bytes(), found)),
        )
    };
    if (w, h) != size {
        return Err(BundleError::SizeMismatch {
            path: shown.to_path_buf(),
            width: w,
            height: h,
            expected_width: size.0,
            expected_height: size.1,
        });
    }
    if let Some((expected, found)) = missing {
        return Err(BundleError::Truncated {
            path: shown.to_path_buf(),
            expected,
            found,
        });
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bundle_writer::BundleWriter;
    use crate::frame_reader::FrameReader;
    use crate::rig_toml::tests::example_rig;
    use crate::test_dir::TestDir;
    use irfront_core::Image;

    /// A small but valid rig (64 × 48 sensor) so test frames stay tiny.
    pub(crate) fn small_rig() -> Rig {
        let mut rig = example_rig();
        rig.camera.width = 64;
        rig.camera.height = 48;
        rig.camera.cx = 31.5;
        rig.camera.cy = 23.5;
        rig
    }

    pub(crate) fn frame(rig: &Rig, seed: u16) -> Image<u16> {
        let (w, h) = (rig.camera.width, rig.camera.height);
        let data = (0..w * h)
            .map(|i| (i as u16).wrapping_mul(7).wrapping_add(seed))
            .collect();
        Image::from_vec(w, h, data).unwrap()
    }

    /// Writes a complete bundle: 2 bursts × 3 frames, plates at three temperatures ×
    /// `plates_per_temp`.
    fn write_bundle(dir: &Path, plates_per_temp: usize) -> Rig {
        let rig = small_rig();
        let mut w = BundleWriter::create(dir, &rig).unwrap();
        for i in 0..6 {
            let img = frame(&rig, i as u16);
            w.add_frame(
                &format!("f{i:04}.pgm"),
                &img,
                0.04 * i as f64,
                i / 3,
                -20.0 - i as f64 * 0.01,
            )
            .unwrap();
        }
        for (k, t) in [-30.0, 0.0, 40.0].into_iter().enumerate() {
            for j in 0..plates_per_temp {
                let img = frame(&rig, 1000 + (k * 100 + j) as u16);
                w.add_plate(&format!("p{k}_{j:02}.pgm"), &img, t).unwrap();
            }
        }
        w.finish().unwrap();
        rig
    }

    fn open_err(dir: &Path) -> String {
        let e = Bundle::open(dir).unwrap_err().to_string();
        assert!(!e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn write_then_open_round_trip() {
        let dir = TestDir::new("bundle_round_trip");
        let rig = write_bundle(dir.path(), 8);
        let b = Bundle::open(dir.path()).unwrap();
        assert_eq!(b.rig, rig);
        assert_eq!(b.frames.len(), 6);
        assert_eq!(b.frames[4].file, "frames/f0004.pgm");
        assert_eq!(b.frames[4].burst, 1);
        assert_eq!(b.plates.len(), 24);
        assert_eq!(b.frame_path(4), dir.path().join("frames/f0004.pgm"));
        assert_eq!(
            b.bursts(),
            vec![
                BurstSpan {
                    burst: 0,
                    rows: 0..3
                },
                BurstSpan {
                    burst: 1,
                    rows: 3..6
                }
            ]
        );
        let g = b.plate_groups();
        assert_eq!(
            g.iter().map(|g| g.temp_c).collect::<Vec<_>>(),
            vec![-30.0, 0.0, 40.0]
        );
        assert_eq!(g[1].rows, (8..16).collect::<Vec<_>>());

        let mut r = FrameReader::new();
        let mut img = Image::new(64, 48, 0u16);
        for i in 0..b.frames.len() {
            r.read_frame(&b, i, &mut img).unwrap();
            assert_eq!(img, frame(&rig, i as u16));
        }
        r.read_plate(&b, 9, &mut img).unwrap();
        assert_eq!(img, frame(&rig, 1101));
        assert!(b.check_frames().is_empty());
        // A TIFF frame passes the check too.
        crate::tiff::write_tiff16(&b.frame_path(0), &frame(&rig, 0)).unwrap();
        assert!(b.check_frames().is_empty());
        r.read_frame(&b, 0, &mut img).unwrap();
        assert_eq!(img, frame(&rig, 0));
    }

    #[test]
    fn missing_frame_file_is_a_bad_frame_not_a_bad_bundle() {
        let dir = TestDir::new("bundle_missing");
        write_bundle(dir.path(), 8);
        std::fs::remove_file(dir.path().join("frames/f0003.pgm")).unwrap();
        let b = Bundle::open(dir.path()).unwrap();
        let missing: Vec<String> = b.missing_frames().iter().map(|e| e.to_string()).collect();
        assert_eq!(
            missing,
            ["frames.csv line 5: frames/f0003.pgm does not exist"]
        );
        // Reading it names it; the other frames read.
        let mut r = FrameReader::new();
        let mut img = Image::new(64, 48, 0u16);
        let e = r.read_frame(&b, 3, &mut img).unwrap_err().to_string();
        assert!(e.starts_with("frames/f0003.pgm: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
        r.read_frame(&b, 4, &mut img).unwrap();
        // A missing plate still refuses the bundle: the calibration needs every one.
        write_bundle(dir.path(), 8);
        std::fs::remove_file(dir.path().join("calibration/p2_07.pgm")).unwrap();
        assert_eq!(
            open_err(dir.path()),
            "calibration/plates.csv line 25: calibration/p2_07.pgm does not exist"
        );
    }

    #[test]
    fn too_few_plates_says_which() {
        let dir = TestDir::new("bundle_plates");
        write_bundle(dir.path(), 8);
        // Drop the last plate: 40 °C keeps only 7 frames.
        let p = dir.path().join(PLATES_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        let keep: Vec<&str> = text.lines().take(24).collect();
        std::fs::write(&p, keep.join("\n")).unwrap();
        assert_eq!(
            open_err(dir.path()),
            "calibration/plates.csv: needs at least 3 distinct temperatures with at least 8 frames each, found 2 (-30 °C: 8 frames, 0 °C: 8 frames, 40 °C: 7 frames (too few))"
        );
    }

    #[test]
    fn two_temperatures_are_not_enough() {
        let dir = TestDir::new("bundle_two_temps");
        let rig = small_rig();
        let mut w = BundleWriter::create(dir.path(), &rig).unwrap();
        w.add_frame("a.pgm", &frame(&rig, 0), 0.0, 0, -20.0)
            .unwrap();
        for j in 0..20 {
            w.add_plate(
                &format!("p{j}.pgm"),
                &frame(&rig, j),
                [10.0, 20.0][j as usize % 2],
            )
            .unwrap();
        }
        w.finish().unwrap();
        let e = open_err(dir.path());
        assert!(
            e.starts_with("calibration/plates.csv: needs at least 3 distinct"),
            "{e}"
        );
        assert!(
            e.contains("found 2 (10 °C: 10 frames, 20 °C: 10 frames)"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_files_relative_to_the_bundle() {
        let dir = TestDir::new("bundle_relative");
        write_bundle(dir.path(), 8);
        let rig_path = dir.path().join(RIG_FILE);
        let text = std::fs::read_to_string(&rig_path).unwrap();
        std::fs::write(&rig_path, text.replace("[camera]\n", "[camera]\nfoo = 1\n")).unwrap();
        let e = open_err(dir.path());
        assert!(e.starts_with("rig.toml line "), "{e}");
        assert!(e.contains("unknown field `foo`"), "{e}");

        write_bundle(dir.path(), 8);
        let fp = dir.path().join(FRAMES_FILE);
        let text = std::fs::read_to_string(&fp).unwrap();
        std::fs::write(
            &fp,
            text.replace("frames/f0002.pgm,0.08", "frames/f0002.pgm,abc"),
        )
        .unwrap();
        assert_eq!(
            open_err(dir.path()),
            "frames.csv line 4: field t_s: \"abc\" is not a number"
        );
        std::fs::write(&fp, text.replacen("file,t_s", "file,time_s", 1)).unwrap();
        assert!(open_err(dir.path()).starts_with("frames.csv line 1: header must be"));
        std::fs::remove_file(&fp).unwrap();
        assert!(open_err(dir.path()).starts_with("frames.csv: "));
    }

    #[test]
    fn bad_frames_are_reported_relative_and_do_not_poison_the_reader() {
        let dir = TestDir::new("bundle_bad_frames");
        let rig = write_bundle(dir.path(), 8);
        let b = Bundle::open(dir.path()).unwrap();
        // Truncate frame 1; make frame 2 an 8-bit PGM; frame 3 the wrong size.
        let f1 = b.frame_path(1);
        let bytes = std::fs::read(&f1).unwrap();
        std::fs::write(&f1, &bytes[..1000]).unwrap();
        std::fs::write(b.frame_path(2), b"P5\n64 48\n255\n").unwrap();
        crate::pgm::write_pgm16(&b.frame_path(3), &Image::new(32, 24, 0u16)).unwrap();
        let checked: Vec<String> = b.check_frames().iter().map(|e| e.to_string()).collect();
        assert_eq!(checked.len(), 3, "{checked:?}");
        assert!(
            checked[0].starts_with("frames/f0001.pgm: truncated"),
            "{checked:?}"
        );
        assert!(
            checked[1].starts_with("frames/f0002.pgm: 8-bit PGM"),
            "{checked:?}"
        );
        assert!(
            checked[2].starts_with("frames/f0003.pgm: size 32x24"),
            "{checked:?}"
        );
        let mut r = FrameReader::new();
        let mut img = Image::new(64, 48, 0u16);
        let e = r.read_frame(&b, 1, &mut img).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "frames/f0001.pgm: truncated: expected 6144 bytes of samples, found {}",
                1000 - "P5\n64 48\n65535\n".len()
            )
        );
        let e = r.read_frame(&b, 2, &mut img).unwrap_err().to_string();
        assert_eq!(
            e,
            "frames/f0002.pgm: 8-bit PGM (maxval 255); irfront needs 16-bit samples (maxval 65535)"
        );
        let e = r.read_frame(&b, 3, &mut img).unwrap_err().to_string();
        assert_eq!(
            e,
            "frames/f0003.pgm: size 32x24 does not match the rig's camera 64x48"
        );
        r.read_frame(&b, 4, &mut img).unwrap();
        assert_eq!(img, frame(&rig, 4));
    }
}

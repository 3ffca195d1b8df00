//! The optional CSVs of `irfront replay` (FORMAT.md §3): `summary.csv` (one row per
//! burst), `fronts.csv` (long form, valid points only) and `poses.csv` (frames with a
//! pose). Numbers are written with Rust's shortest round-trip formatting; a missing
//! value in `summary.csv` is written `NaN`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use irfront_core::grid::Grid;

use crate::RuntimeError;
use crate::records::{BurstRecord, FrameRecord};
use crate::sink::RecordSink;

/// Header of `summary.csv`.
pub const SUMMARY_HEADER: &str = "burst,n_frames,n_used,dominant_xc,uncertainty_xc,sem_xc,mean_xc,median_xc,t_start_s,t_end_s,rows_decided,contrast_k,cnr,wedges,span_lost";
/// Header of `fronts.csv`.
pub const FRONTS_HEADER: &str = "frame,burst,z_mm,x_mm,xc";
/// Header of `poses.csv`.
pub const POSES_HEADER: &str = "frame,rx,ry,rz,tx,ty,tz,reproj_rms_px";

struct CsvFile {
    path: PathBuf,
    w: BufWriter<File>,
}

impl CsvFile {
    fn create(path: &Path, header: &str) -> Result<Self, RuntimeError> {
        let f = File::create(path).map_err(|e| RuntimeError::io(path, e))?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{header}").map_err(|e| RuntimeError::io(path, e))?;
        Ok(Self {
            path: path.into(),
            w,
        })
    }

    fn err(&self, e: std::io::Error) -> RuntimeError {
        RuntimeError::io(&self.path, e)
    }
}

/// Which CSVs to write.
#[derive(Debug, Clone, Default)]
pub struct CsvPaths {
    /// `summary.csv`.
    pub summary: Option<PathBuf>,
    /// `fronts.csv`.
    pub fronts: Option<PathBuf>,
    /// `poses.csv`.
    pub poses: Option<PathBuf>,
}

/// The CSV sink.
pub struct CsvSink {
    grid: Grid,
    summary: Option<CsvFile>,
    fronts: Option<CsvFile>,
    poses: Option<CsvFile>,
}

impl std::fmt::Debug for CsvSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvSink").finish_non_exhaustive()
    }
}

impl CsvSink {
    /// Creates the requested files and writes their headers.
    pub fn create(paths: &CsvPaths, grid: Grid) -> Result<Self, RuntimeError> {
        let open = |p: &Option<PathBuf>, h| p.as_deref().map(|p| CsvFile::create(p, h)).transpose();
        Ok(Self {
            grid,
            summary: open(&paths.summary, SUMMARY_HEADER)?,
            fronts: open(&paths.fronts, FRONTS_HEADER)?,
            poses: open(&paths.poses, POSES_HEADER)?,
        })
    }
}

impl RecordSink for CsvSink {
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
        let m = &rec.meta;
        if let Some(f) = &mut self.fronts {
            for (i, (&x, &xc)) in rec.front.x_mm.iter().zip(&rec.front.xc).enumerate() {
                if x.is_finite() && xc.is_finite() {
                    writeln!(
                        f.w,
                        "{},{},{},{},{}",
                        m.index,
                        m.burst,
                        self.grid.z(i),
                        x,
                        xc
                    )
                    .map_err(|e| f.err(e))?;
                }
            }
        }
        if let (Some(f), Ok(p)) = (&mut self.poses, &rec.pose) {
            let (r, t) = (&p.pose.rvec, &p.pose.t);
            writeln!(
                f.w,
                "{},{},{},{},{},{},{},{}",
                m.index, r[0], r[1], r[2], t[0], t[1], t[2], p.reproj_rms_px
            )
            .map_err(|e| f.err(e))?;
        }
        Ok(())
    }

    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        if let Some(f) = &mut self.summary {
            let s = &rec.summary;
            writeln!(
                f.w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.burst,
                s.n_frames,
                s.n_used,
                s.dominant_xc,
                s.uncertainty_xc,
                s.sem_xc,
                s.mean_xc,
                s.median_xc,
                s.t_start_s,
                s.t_end_s,
                s.quality.rows_decided,
                s.quality.contrast_k,
                s.quality.cnr,
                s.quality.wedges,
                s.quality.span_lost
            )
            .map_err(|e| f.err(e))?;
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), RuntimeError> {
        for f in [&mut self.summary, &mut self.fronts, &mut self.poses]
            .into_iter()
            .flatten()
        {
            f.w.flush().map_err(|e| RuntimeError::io(&f.path, e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_core::pipeline::FrameMeta;

    #[test]
    fn writes_valid_points_only_and_headers() {
        let dir = std::env::temp_dir().join(format!("irfront-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let paths = CsvPaths {
            summary: Some(dir.join("s.csv")),
            fronts: Some(dir.join("f.csv")),
            poses: Some(dir.join("p.csv")),
        };
        let grid = Grid {
            x_min: 0.0,
            z_max: 10.0,
            pitch: 0.5,
            width: 8,
            height: 3,
        };
        let mut sink = CsvSink::create(&paths, grid).unwrap();
        let mut rec = FrameRecord::new(3);
        rec.meta = FrameMeta {
            index: 7,
            t_s: 1.0,
            burst: 2,
            freestream_c: 0.0,
        };
        rec.front.x_mm[1] = 3.5;
        rec.front.xc[1] = 0.25;
        sink.frame(&rec).unwrap();
        let mut b = BurstRecord::new(&grid);
        b.summary.burst = 2;
        b.summary.n_frames = 1;
        sink.burst(&b).unwrap();
        sink.finish().unwrap();
        let f = std::fs::read_to_string(dir.join("f.csv")).unwrap();
        assert_eq!(f, format!("{FRONTS_HEADER}\n7,2,9.5,3.5,0.25\n"));
        let p = std::fs::read_to_string(dir.join("p.csv")).unwrap();
        assert_eq!(p, format!("{POSES_HEADER}\n"));
        let s = std::fs::read_to_string(dir.join("s.csv")).unwrap();
        assert!(s.starts_with(SUMMARY_HEADER));
        assert!(s.contains("\n2,1,0,NaN,"), "{s}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

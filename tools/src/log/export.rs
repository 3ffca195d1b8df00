//! `irfront-log export`: per burst `burst_<ID>_average.tiff` (32-bit float on the grid,
//! NaN where no data), `burst_<ID>_image.png` (the 16-bit human-readable image, the
//! log's own PNG bytes), `burst_<ID>_front.csv` (`z_mm,x_mm,xc`, rows with a front) and
//! `burst_<ID>_pdf.csv` (`xc,density`) — FORMAT.md §3.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::LogError;
use super::read::{Burst, GridImage};

/// What one burst's export wrote, and what the log lacked for it.
#[derive(Debug, Clone, Default)]
pub struct Exported {
    /// Files written.
    pub written: Vec<PathBuf>,
    /// What could not be exported, in words.
    pub missing: Vec<String>,
}

fn create(path: &Path) -> Result<BufWriter<File>, LogError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| LogError::io(path, e))
}

/// Writes a 32-bit float greyscale TIFF.
pub fn write_tiff_f32(path: &Path, img: &GridImage) -> Result<(), LogError> {
    let mut f = create(path)?;
    let enc = |e: tiff::TiffError| LogError::Encode {
        path: path.into(),
        reason: e.to_string(),
    };
    let mut t = tiff::encoder::TiffEncoder::new(&mut f).map_err(enc)?;
    t.write_image::<tiff::encoder::colortype::Gray32Float>(
        img.width as u32,
        img.height as u32,
        &img.data,
    )
    .map_err(enc)?;
    f.flush().map_err(|e| LogError::io(path, e))
}

/// Writes every export file of `b` into `dir`.
pub fn export_burst(dir: &Path, b: &Burst) -> Result<Exported, LogError> {
    let id = b.summary.burst;
    let mut out = Exported::default();
    match &b.average {
        Some(img) => {
            let p = dir.join(format!("burst_{id}_average.tiff"));
            write_tiff_f32(&p, img)?;
            out.written.push(p);
        }
        None => out
            .missing
            .push(format!("burst {id}: no /irfront/burst/average image")),
    }
    match &b.human_png {
        Some(png) => {
            let p = dir.join(format!("burst_{id}_image.png"));
            std::fs::write(&p, png).map_err(|e| LogError::io(&p, e))?;
            out.written.push(p);
        }
        None => out
            .missing
            .push(format!("burst {id}: no /irfront/burst/image image")),
    }
    match &b.front {
        Some(front) => {
            let p = dir.join(format!("burst_{id}_front.csv"));
            let mut w = create(&p)?;
            let io = |e| LogError::io(&p, e);
            writeln!(w, "z_mm,x_mm,xc").map_err(io)?;
            for ((z, x), xc) in front.z_mm.iter().zip(&front.x_mm).zip(&front.xc) {
                if x.is_finite() && xc.is_finite() {
                    writeln!(w, "{z},{x},{xc}").map_err(io)?;
                }
            }
            w.flush().map_err(io)?;
            out.written.push(p);
        }
        None => out.missing.push(format!(
            "burst {id}: no burst front (/irfront/burst/front; logs before it was recorded lack it)"
        )),
    }
    match &b.pdf {
        Some(pdf) => {
            let p = dir.join(format!("burst_{id}_pdf.csv"));
            let mut w = create(&p)?;
            let io = |e| LogError::io(&p, e);
            writeln!(w, "xc,density").map_err(io)?;
            for (k, d) in pdf.density.iter().enumerate() {
                writeln!(w, "{},{d}", pdf.xc(k)).map_err(io)?;
            }
            w.flush().map_err(io)?;
            out.written.push(p);
        }
        None => out.missing.push(format!(
            "burst {id}: no transition PDF (/irfront/burst/pdf; logs before it was recorded lack it)"
        )),
    }
    Ok(out)
}

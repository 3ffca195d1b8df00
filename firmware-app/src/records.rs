//! Fixed-size records passed from the processing thread to the writer thread. Each is
//! allocated once (sized from the grid) and recycled; filling one copies the pipeline's
//! borrowed outputs without allocating.

use irfront_core::Image;
use irfront_core::grid::Grid;
use irfront_core::pipeline::{
    BurstProducts, FrameMeta, FrameOutput, MAX_FRAMES_PER_BURST, StageTimings,
};
use irfront_core::records::{BurstSummary, FrontLine, NoPoseReason, PoseEstimate};

/// One processed frame.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// The frame's metadata.
    pub meta: FrameMeta,
    /// The pose, or why there is none.
    pub pose: Result<PoseEstimate, NoPoseReason>,
    /// The front per grid row (preallocated, grid height).
    pub front: FrontLine,
    /// The frame's dominant x/c.
    pub dominant_xc: f64,
    /// Time per stage.
    pub timings: StageTimings,
}

impl FrameRecord {
    /// An empty record for a grid of `rows` rows.
    pub fn new(rows: usize) -> Self {
        Self {
            meta: FrameMeta {
                index: 0,
                t_s: f64::NAN,
                burst: 0,
                freestream_c: f64::NAN,
            },
            pose: Err(NoPoseReason::FiducialsNotFound),
            front: FrontLine::new(rows),
            dominant_xc: f64::NAN,
            timings: StageTimings::default(),
        }
    }

    /// Copies a pipeline output in (no allocation; rows beyond the record's are cut).
    pub fn fill(&mut self, out: &FrameOutput<'_>) {
        self.meta = out.meta;
        self.pose = out.pose;
        copy_rows(&mut self.front.x_mm, &out.front.x_mm);
        copy_rows(&mut self.front.xc, &out.front.xc);
        self.dominant_xc = out.stats.dominant_xc;
        self.timings = out.timings;
    }
}

fn copy_rows(dst: &mut [f32], src: &[f32]) {
    let n = dst.len().min(src.len());
    dst[..n].copy_from_slice(&src[..n]);
    dst[n..].fill(f32::NAN);
}

/// One finished burst.
#[derive(Debug, Clone)]
pub struct BurstRecord {
    /// The summary (its per-frame list has fixed capacity).
    pub summary: BurstSummary,
    /// Burst-averaged % variation on the grid.
    pub average: Image<f32>,
    /// Human-readable 16-bit image.
    pub human: Image<u16>,
    /// The super-resolved average and its refined grid (`[processing]
    /// superres_factor` > 0), sized once like the rest.
    pub superres: Option<(Image<f32>, Grid)>,
    /// The burst's median front on the grid rows (the one the human image was built
    /// from; preallocated, grid height).
    pub front: FrontLine,
    /// The aggregate transition PDF over x/c.
    pub pdf: BurstPdf,
}

/// Most PDF bins a [`BurstRecord`] holds (the KDE's bin is 0.0005 c: 16384 bins cover
/// 8 chords, far more than any grid spans); a longer PDF is cut.
pub const MAX_PDF_BINS: usize = 16_384;

/// The aggregate transition PDF of a burst: bin `k` is at `x/c = xc0 + k·step_xc`.
#[derive(Debug, Clone)]
pub struct BurstPdf {
    /// x/c of bin 0.
    pub xc0: f64,
    /// Bin step, x/c.
    pub step_xc: f64,
    /// Densities (integrating to 1; all zero when the burst had no front point);
    /// capacity [`MAX_PDF_BINS`], allocated once.
    pub density: Vec<f64>,
}

impl BurstRecord {
    /// An empty record for `grid`, without a super-resolved image.
    pub fn new(grid: &Grid) -> Self {
        Self::with_superres(grid, None)
    }

    /// An empty record for `grid`, with room for a super-resolved average on `fine`.
    pub fn with_superres(grid: &Grid, fine: Option<Grid>) -> Self {
        Self {
            summary: BurstSummary::empty(MAX_FRAMES_PER_BURST),
            average: Image::new(grid.width, grid.height, f32::NAN),
            human: Image::new(grid.width, grid.height, 0),
            superres: fine.map(|g| (Image::new(g.width, g.height, f32::NAN), g)),
            front: FrontLine::new(grid.height),
            pdf: BurstPdf {
                xc0: f64::NAN,
                step_xc: f64::NAN,
                density: Vec::with_capacity(MAX_PDF_BINS),
            },
        }
    }

    /// Copies a burst's products in (no allocation: the per-frame list is cut at its
    /// capacity, images of another size are left as NaN/0). Returns how many images
    /// were of another size (the caller counts them as burst faults).
    pub fn fill(&mut self, p: &BurstProducts<'_>) -> u32 {
        let s = p.summary;
        let d = &mut self.summary;
        d.burst = s.burst;
        d.n_frames = s.n_frames;
        d.n_used = s.n_used;
        d.dominant_xc = s.dominant_xc;
        d.uncertainty_xc = s.uncertainty_xc;
        d.sem_xc = s.sem_xc;
        d.mean_xc = s.mean_xc;
        d.median_xc = s.median_xc;
        d.t_start_s = s.t_start_s;
        d.t_end_s = s.t_end_s;
        d.quality = s.quality;
        d.frame_dominants_xc.clear();
        let cap = d.frame_dominants_xc.capacity();
        let n = s.frame_dominants_xc.len().min(cap);
        d.frame_dominants_xc
            .extend_from_slice(&s.frame_dominants_xc[..n]);
        let mut fallbacks = 0;
        if self.average.copy_from(p.average).is_err() {
            self.average.fill(f32::NAN);
            fallbacks += 1;
        }
        if self.human.copy_from(p.human).is_err() {
            self.human.fill(0);
            fallbacks += 1;
        }
        copy_rows(&mut self.front.x_mm, &p.front.x_mm);
        copy_rows(&mut self.front.xc, &p.front.xc);
        let (xc0, step, density) = p.pdf;
        self.pdf.xc0 = xc0;
        self.pdf.step_xc = step;
        self.pdf.density.clear();
        let n = density.len().min(self.pdf.density.capacity());
        self.pdf.density.extend_from_slice(&density[..n]);
        if let Some((img, _)) = self.superres.as_mut() {
            match p.superres.map(|(src, _)| img.copy_from(src)) {
                Some(Ok(())) => {}
                Some(Err(_)) => {
                    img.fill(f32::NAN);
                    fallbacks += 1;
                }
                None => img.fill(f32::NAN),
            }
        }
        fallbacks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn burst_fill_copies_the_front_and_the_pdf_into_preallocated_room() {
        let grid = Grid {
            x_min: 0.0,
            z_max: 10.0,
            pitch: 1.0,
            width: 4,
            height: 3,
        };
        let mut rec = BurstRecord::new(&grid);
        let cap = rec.pdf.density.capacity();
        assert!(cap >= MAX_PDF_BINS);
        let summary = BurstSummary::empty(4);
        let average = Image::new(4, 3, 1.5f32);
        let human = Image::new(4, 3, 7u16);
        let mut front = FrontLine::new(3);
        front.x_mm[1] = 2.5;
        front.xc[1] = 0.25;
        let density = [0.0, 0.5, 1.0, 0.5];
        let p = BurstProducts {
            summary: &summary,
            average: &average,
            human: &human,
            front: &front,
            pdf: (0.1, 0.01, &density),
            superres: None,
            faults: &Default::default(),
        };
        rec.fill(&p);
        assert_eq!(rec.front.x_mm[1], 2.5);
        assert!(rec.front.x_mm[0].is_nan() && rec.front.xc[2].is_nan());
        assert_eq!((rec.pdf.xc0, rec.pdf.step_xc), (0.1, 0.01));
        assert_eq!(rec.pdf.density, density);
        assert_eq!(rec.pdf.density.capacity(), cap, "no reallocation");
        // A PDF longer than the room is cut, not grown.
        let long = vec![1.0; MAX_PDF_BINS + 10];
        let p = BurstProducts {
            pdf: (0.0, 0.001, &long),
            ..p
        };
        rec.fill(&p);
        assert_eq!(rec.pdf.density.len(), MAX_PDF_BINS);
        assert_eq!(rec.pdf.density.capacity(), cap);
    }
}

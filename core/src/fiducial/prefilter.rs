//! The §5.1 pre-filter: high-pass at the fiducial scale (image minus a large-σ blur),
//! polarity flip so fiducials are bright, median, Gaussian; then Sobel gradients kept
//! for the edge refinement.

use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::dispatch::{Detected, Isa};
use crate::kernels::{GaussianBlur, median3_with, median5_with, sobel};
use crate::rig::Polarity;

use rayon::prelude::*;

use super::boxblur::BoxBlur3;
use super::config::{FiducialConfig, MedianSize};

/// Rows per rayon task of the element-wise high-pass.
const ROWS_PER_TASK: usize = 8;

/// How the high-pass removes the background.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HighPass {
    /// Image minus its [`BoxBlur3`] low-pass at the configured σ (full-frame search).
    /// (The recursive Gaussian of `kernels::GaussianBlur` was tried here: at σ ≈ 100 px
    /// its poles sit so close to 1 that f32 loses the background's shape, and the
    /// corner error of the unit tests rose from 0.02 to 0.12 px.)
    Blur,
    /// Image minus its mean (tracking windows: a window is only a few fiducial sides
    /// wide, smaller than the high-pass σ, so the low-pass over it is nearly its mean
    /// anyway; this saves the blur, whose cost per window is in docs/bench.md).
    Mean,
}

/// Buffers and filters for one image size (the full sensor, or a tracking window).
///
/// Five planes of the image's size: the two blurs hold none of their own but borrow
/// whichever of `a`, `b` is dead at their step (the high-pass's box blur runs through
/// `b` into `a`; the Gaussian through `a` once the median has read it), two planes
/// fewer than with their own scratch (docs/memory.md).
#[derive(Debug, Clone)]
pub struct Prefilter {
    sign: f32,
    highpass: HighPass,
    median: MedianSize,
    /// The compiled copy of the median that runs ([`Isa::detect`] unless set).
    isa: Detected,
    lowpass: BoxBlur3,
    smooth: GaussianBlur,
    /// The high-passed image (also the Gaussian's intermediate after the median).
    a: Image<f32>,
    /// The median of `a` (also the box blur's intermediate before it).
    b: Image<f32>,
    /// The filtered image: high-passed, fiducials bright, median and Gaussian smoothed.
    pub filtered: Image<f32>,
    /// Sobel d/du of [`Prefilter::filtered`].
    pub gx: Image<f32>,
    /// Sobel d/dv of [`Prefilter::filtered`].
    pub gy: Image<f32>,
}

impl Prefilter {
    /// Filters for `width × height` images.
    pub fn new(
        cfg: &FiducialConfig,
        highpass: HighPass,
        width: usize,
        height: usize,
    ) -> Result<Self, CoreError> {
        let img = || Image::new(width, height, 0.0f32);
        // The mean high-pass needs no low-pass buffer; keep a 1×1 stand-in.
        let (lw, lh) = match highpass {
            HighPass::Blur => (width, height),
            HighPass::Mean => (1, 1),
        };
        Ok(Self {
            highpass,
            sign: match cfg.polarity {
                Polarity::Bright => 1.0,
                Polarity::Dark => -1.0,
            },
            median: cfg.median,
            isa: Isa::detect(),
            lowpass: BoxBlur3::without_scratch(lw, lh, cfg.highpass_sigma_px)?,
            smooth: GaussianBlur::without_scratch(width, height, cfg.smooth_sigma_px)?,
            a: img(),
            b: img(),
            filtered: img(),
            gx: img(),
            gy: img(),
        })
    }

    /// Forces the instruction set of the median (tests, benches); an error if this CPU
    /// cannot run it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<(), CoreError> {
        self.isa = isa.require()?;
        Ok(())
    }

    /// The compiled copy of the median that runs.
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// `(width, height)` this filter bank works on.
    pub fn size(&self) -> (usize, usize) {
        self.filtered.size()
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.lowpass.scratch_bytes()
            + self.smooth.scratch_bytes()
            + self.a.bytes()
            + self.b.bytes()
            + self.filtered.bytes()
            + self.gx.bytes()
            + self.gy.bytes()
    }

    /// Runs the chain on `src` (°C); results in `filtered`, `gx`, `gy`.
    pub fn process(&mut self, src: &Image<f32>) -> Result<(), CoreError> {
        check_same_size("Prefilter src", &self.a, src)?;
        let sign = self.sign;
        match self.highpass {
            HighPass::Blur => {
                // `b` is not needed before the median: the box blur's intermediate.
                self.lowpass.process_using(src, &mut self.b, &mut self.a)?;
                let chunk = (src.width() * ROWS_PER_TASK).max(1);
                self.a
                    .as_mut_slice()
                    .par_chunks_mut(chunk)
                    .zip(src.as_slice().par_chunks(chunk))
                    .for_each(|(d, s)| {
                        for (d, &s) in d.iter_mut().zip(s) {
                            *d = sign * (s - *d);
                        }
                    });
            }
            HighPass::Mean => {
                let px = src.as_slice();
                let mean = (px.iter().map(|&v| v as f64).sum::<f64>() / px.len() as f64) as f32;
                for (d, &s) in self.a.as_mut_slice().iter_mut().zip(px) {
                    *d = sign * (s - mean);
                }
            }
        }
        match self.median {
            MedianSize::None => {
                self.smooth
                    .process_using(&self.a, &mut self.b, &mut self.filtered)?;
            }
            MedianSize::Three | MedianSize::Five => {
                if self.median == MedianSize::Three {
                    median3_with(self.isa, &self.a, &mut self.b)?;
                } else {
                    median5_with(self.isa, &self.a, &mut self.b)?;
                }
                // `a` is dead once the median has read it: the Gaussian's intermediate.
                self.smooth
                    .process_using(&self.b, &mut self.a, &mut self.filtered)?;
            }
        }
        sobel(&self.filtered, &mut self.gx, &mut self.gy)?;
        Ok(())
    }
}

//! Synthetic chessboard images for tests and simulation: a planar board rendered
//! through a [`CameraModel`] and [`Pose`] with area-sampled (supersampled) edges,
//! then Gaussian blur and Gaussian noise (deterministic, seeded).

use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use irfront_testkit::rng::{GOLDEN_GAMMA, Generator, XorShift64};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::filter::gaussian_blur;

/// How to render a board.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardRender {
    /// Inner corners along the board's first axis.
    pub cols: usize,
    /// Inner corners along the board's second axis.
    pub rows: usize,
    /// Square size, mm.
    pub square_mm: f64,
    /// Dark-square level.
    pub dark: f32,
    /// Light-square level (also the one-square margin around the squares).
    pub light: f32,
    /// Level outside the board.
    pub background: f32,
    /// Sub-sampling: `supersample²` samples per pixel, on an n-rooks pattern.
    pub supersample: usize,
    /// Gaussian blur sigma, pixels (0 = none).
    pub blur_sigma: f64,
    /// Gaussian noise sigma, in intensity units (0 = none).
    pub noise_sigma: f32,
    /// Noise seed.
    pub seed: u64,
    /// Uneven heating: change of the light-square level per mm along the board's
    /// x and y axes (the dark squares follow at the same fraction of contrast).
    pub light_slope: [f32; 2],
}

impl Default for BoardRender {
    fn default() -> Self {
        Self {
            cols: 9,
            rows: 6,
            square_mm: 25.0,
            dark: 0.3,
            light: 0.7,
            background: 0.45,
            supersample: 5,
            blur_sigma: 0.0,
            noise_sigma: 0.0,
            seed: 1,
            light_slope: [0.0, 0.0],
        }
    }
}

/// The true pixel positions of the inner corners, in the order of
/// [`super::object_points`].
pub fn true_corners(cam: &CameraModel, pose: &Pose, r: &BoardRender) -> Vec<[f64; 2]> {
    super::object_points(r.cols, r.rows, r.square_mm)
        .iter()
        .filter_map(|p| cam.project(pose, &Vector3::new(p[0], p[1], 0.0)))
        .collect()
}

/// The renderer's generator for `seed`: the workspace's xorshift64 ([`XorShift64`])
/// from a non-zero state spread over the bits (`seed · GOLDEN_GAMMA | 1`).
pub(crate) fn seeded(seed: u64) -> XorShift64 {
    XorShift64::new(seed.wrapping_mul(GOLDEN_GAMMA) | 1)
}

/// Renders the board seen by `cam` from `pose`.
pub fn render_board(cam: &CameraModel, pose: &Pose, r: &BoardRender) -> Image<f32> {
    let (w, h) = (cam.width, cam.height);
    // Undistorted normalised coordinates at pixel corners; sub-samples interpolate
    // them bilinearly (the distortion is smooth on the pixel scale).
    let (cw, ch) = (w + 1, h + 1);
    let mut und = vec![[f64::NAN; 2]; cw * ch];
    for y in 0..ch {
        for x in 0..cw {
            if let Some((xn, yn)) = cam.undistort_pixel(x as f64 - 0.5, y as f64 - 0.5) {
                und[y * cw + x] = [xn, yn];
            }
        }
    }
    // Normalised image point → board plane: inverse of H = [r1 r2 t].
    let rm = pose.rotation();
    let hmat = Matrix3::from_columns(&[rm.column(0).into(), rm.column(1).into(), pose.t]);
    let hinv = hmat.try_inverse().unwrap_or_else(Matrix3::zeros);
    let s = r.square_mm;
    let (x_lo, x_hi) = (-s, r.cols as f64 * s);
    let (y_lo, y_hi) = (-s, r.rows as f64 * s);
    // Dark squares of low emissivity see the plate's heating only in part.
    let dark_share = if r.light != r.background {
        ((r.dark - r.background) / (r.light - r.background)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    // (class, level): class 0 background, 1 margin, 2 dark, 3 light square.
    let level = |bx: f64, by: f64| -> (u8, f32) {
        if bx < x_lo - s || bx > x_hi + s || by < y_lo - s || by > y_hi + s {
            return (0, r.background);
        }
        let shade = r.light_slope[0] * bx as f32 + r.light_slope[1] * by as f32;
        if bx < x_lo || bx > x_hi || by < y_lo || by > y_hi {
            return (1, r.light + shade);
        }
        let (i, j) = ((bx / s).floor() as i64, (by / s).floor() as i64);
        if (i + j).rem_euclid(2) == 0 {
            (2, r.dark + shade * dark_share)
        } else {
            (3, r.light + shade)
        }
    };
    // `ss²` samples on an n-rooks pattern (every sample at a distinct x and a
    // distinct y), so that edges aligned with the pixel grid are resolved to
    // 1/ss² px rather than 1/ss.
    let ss = r.supersample.max(1);
    let n_sub = ss * ss;
    let mut img = Image::new(w, h, r.background);
    // Rows in parallel (each pixel is independent; identical to serial).
    img.as_mut_slice()
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let c00 = und[y * cw + x];
                let c10 = und[y * cw + x + 1];
                let c01 = und[(y + 1) * cw + x];
                let c11 = und[(y + 1) * cw + x + 1];
                // A pixel whose four corners see the same level holds no edge
                // (squares are much larger than a pixel, and a straight edge
                // through a pixel separates its corners): no supersampling needed.
                let at = |c: [f64; 2]| {
                    let b = hinv * Vector3::new(c[0], c[1], 1.0);
                    if c[0].is_finite() && b.z > 0.0 {
                        level(b.x / b.z, b.y / b.z)
                    } else {
                        (0, r.background)
                    }
                };
                let l = [at(c00), at(c10), at(c01), at(c11)];
                if l.iter().all(|v| v.0 == l[0].0) {
                    *out = if l.iter().all(|v| v.1 == l[0].1) {
                        l[0].1
                    } else {
                        0.25 * (l[0].1 + l[1].1 + l[2].1 + l[3].1)
                    };
                    continue;
                }
                let mut acc = 0.0f32;
                for k in 0..n_sub {
                    let fx = (k as f64 + 0.5) / n_sub as f64;
                    let fy = ((k * (ss + 1)) % n_sub) as f64 / n_sub as f64 + 0.5 / n_sub as f64;
                    let xn = (c00[0] * (1.0 - fx) + c10[0] * fx) * (1.0 - fy)
                        + (c01[0] * (1.0 - fx) + c11[0] * fx) * fy;
                    let yn = (c00[1] * (1.0 - fx) + c10[1] * fx) * (1.0 - fy)
                        + (c01[1] * (1.0 - fx) + c11[1] * fx) * fy;
                    let b = hinv * Vector3::new(xn, yn, 1.0);
                    acc += if xn.is_finite() && b.z > 0.0 {
                        level(b.x / b.z, b.y / b.z).1
                    } else {
                        r.background
                    };
                }
                *out = acc / n_sub as f32;
            }
        });
    let mut img = gaussian_blur(&img, r.blur_sigma);
    if r.noise_sigma > 0.0 {
        let mut rng = seeded(r.seed);
        for v in img.as_mut_slice() {
            *v += r.noise_sigma * rng.normal() as f32;
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inline xorshift the renderer used before (calib's own `Rng`, session 6),
    /// from the same seeding.
    struct Inline(u64);
    impl Inline {
        fn step(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn unit(&mut self) -> f64 {
            ((self.step() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u, v) = (self.unit(), self.unit());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// The renderer's generator against the inline form it replaced: the same 64-bit
    /// states draw for draw; the uniforms differ only in the mapping (the inline form
    /// took the middle of each 2⁻⁵³ step, `(s >> 11) + 0.5`, rounded to f64 above ½;
    /// [`Generator::uniform`] takes its lower end), by at most 2⁻⁵³; the Box–Muller
    /// normals agree to 1e-12.
    #[test]
    fn draws_are_the_inline_xorshift_it_replaced() {
        let step = 1.0 / (1u64 << 53) as f64;
        for seed in [1u64, 3, 6, 12, 0xdead_beef] {
            let inline = || Inline(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
            let (mut a, mut b) = (inline(), seeded(seed));
            for _ in 0..10_000 {
                assert_eq!(b.next_u64(), a.step());
            }
            let (mut a, mut b) = (inline(), seeded(seed));
            for _ in 0..10_000 {
                let d = a.unit() - b.uniform();
                assert!(d == 0.0 || d == 0.5 * step || d == step, "{d:e}");
            }
            let (mut a, mut b) = (inline(), seeded(seed));
            for _ in 0..10_000 {
                let (want, got) = (a.normal(), b.normal());
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{got} {want}"
                );
            }
        }
    }
}

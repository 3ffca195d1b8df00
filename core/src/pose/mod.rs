//! Fiducial identification and camera pose (paper §3, §5.2): from the detector's
//! candidate quads to a [`PoseEstimate`] with its covariance, or a [`NoPoseReason`].
//!
//! [`PoseSolver::solve`] takes the `MAX_CANDIDATES` best-scoring candidates, tries
//! every triple of them, identifies each triple ([`identify()`]: fiducials by a
//! rigid-triangle test over the three cyclic orders, corners by the TRIAD rotation),
//! fits each surviving identification by a closed-form start ([`homography`] for
//! coplanar corners, [`dlt`] otherwise) refined by Levenberg–Marquardt ([`pnp`]), and
//! keeps the lowest reprojection error. Any camera roll works: nothing assumes which way
//! is up in the image.
//!
//! Invariants: `solve` allocates nothing (fixed-size nalgebra matrices, `heapless`
//! lists); a pose is returned only if its RMS reprojection error is at most
//! `rig.processing.max_reproj_rms_px` *and* no other identification of the same triple
//! comes close ([`AMBIGUITY_RATIO`]).

pub mod covariance;
pub mod dlt;
pub mod homography;
pub mod identify;
pub mod pnp;
pub mod triad;

#[cfg(test)]
mod tests;

use nalgebra::Vector3;

use crate::CoreError;
use crate::camera::CameraModel;
use crate::quad::Quad;
use crate::records::{NoPoseReason, PoseEstimate};
use crate::rig::{Rig, ValidRig};
use crate::transform::Pose;
use covariance::{MappingSampler, pose_covariance};
use identify::{CandidateView, Identification, RigTarget, identify, order_ccw};
use pnp::{LmConfig, LmFit, refine_pose_lm};

/// Candidates considered per frame (the best-scoring ones): 8 give 56 triples, and the
/// rigid-triangle screen keeps the PnP runs for distractor triples rare.
pub const MAX_CANDIDATES: usize = 8;

/// A fiducial order counts as identified only if every other order of the same triple
/// has at least this many times its RMS reprojection error (and exceeds the
/// rejection threshold).
pub const AMBIGUITY_RATIO: f64 = 3.0;

/// A plane-homography start reprojecting worse than this (px RMS) is not worth
/// refining. The correct identification started at ≤ 3.5 px in every test and fixture
/// (0.5 px noise, the curved tunnel model included); the adversarial distractor triples
/// of the tests (a fiducial copy 40 px off) start at ~22 px and are refined.
pub const START_GATE_PX: f64 = 50.0;

/// ... or worse than this many times `max_reproj_rms_px`, if that is larger.
pub const START_GATE_FACTOR: f64 = 20.0;

/// Why one identification gave no fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FitError {
    /// The closed-form start is far off: the corners do not match the rig.
    Inconsistent,
    /// Levenberg–Marquardt failed from every start.
    Solver,
}

/// RMS reprojection error of `pose` (px); `None` if a point is behind the camera.
fn start_rms(
    cam: &CameraModel,
    model: &[Vector3<f64>],
    image: &[[f64; 2]],
    pose: &Pose,
) -> Option<f64> {
    let r = pose.rotation();
    let mut sse = 0.0;
    for (pm, obs) in model.iter().zip(image) {
        let uv = cam.project_camera(&(r * pm + pose.t))?;
        sse += (uv[0] - obs[0]).powi(2) + (uv[1] - obs[1]).powi(2);
    }
    Some((sse / model.len() as f64).sqrt())
}

/// What the last [`PoseSolver::solve`] did (for benches and diagnostics).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolveStats {
    /// Candidate quads used.
    pub candidates: u32,
    /// Triples tried.
    pub triples: u32,
    /// Fiducial orders that passed the rigid-triangle screen.
    pub identifications: u32,
    /// Levenberg–Marquardt runs.
    pub lm_runs: u32,
    /// Levenberg–Marquardt iterations, all runs.
    pub lm_iterations: u32,
}

/// The best fit of one identification.
#[derive(Debug, Clone, Copy)]
struct Fitted {
    fit: LmFit,
    id: Identification,
}

/// Identification and PnP for one rig; all state is sized at construction.
#[derive(Debug, Clone)]
pub struct PoseSolver {
    camera: CameraModel,
    target: RigTarget,
    sampler: MappingSampler,
    max_rms_px: f64,
    lm: LmConfig,
    stats: SolveStats,
}

impl PoseSolver {
    /// Prepares the rig's fiducials, camera and mapping samples.
    pub fn new(rig: &ValidRig) -> Result<Self, CoreError> {
        Ok(Self {
            camera: CameraModel::from(&rig.camera),
            target: RigTarget::new(rig)?,
            sampler: MappingSampler::new(rig),
            max_rms_px: rig.processing.max_reproj_rms_px,
            lm: LmConfig::default(),
            stats: SolveStats::default(),
        })
    }

    /// Heap bytes this stage owns: none, all scratch is fixed-size and inline.
    pub fn scratch_bytes(&self) -> usize {
        0
    }

    /// The camera model in use.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The prepared rig fiducials.
    pub fn target(&self) -> &RigTarget {
        &self.target
    }

    /// What the last `solve` did.
    pub fn last_stats(&self) -> SolveStats {
        self.stats
    }

    /// Identifies the fiducials among `candidates` and solves the pose.
    pub fn solve(&mut self, candidates: &[Quad]) -> Result<PoseEstimate, NoPoseReason> {
        self.stats = SolveStats::default();
        if candidates.len() < 3 {
            return Err(NoPoseReason::FiducialsNotFound);
        }
        let views = self.prepare(candidates);
        self.stats.candidates = views.len() as u32;
        if views.len() < 3 {
            return Err(NoPoseReason::FiducialsNotFound);
        }
        let (mut best, mut ambiguous, mut high, mut failed) = (None::<Fitted>, false, false, false);
        let n = views.len();
        for a in 0..n {
            for b in a + 1..n {
                for c in b + 1..n {
                    self.stats.triples += 1;
                    match self.solve_triple(&views, [a, b, c]) {
                        TripleOutcome::Pose(f) => {
                            if best.is_none_or(|b| f.fit.rms_px < b.fit.rms_px) {
                                best = Some(f);
                            }
                        }
                        TripleOutcome::Ambiguous => ambiguous = true,
                        TripleOutcome::High => high = true,
                        TripleOutcome::Failed => failed = true,
                        TripleOutcome::Unidentified => {}
                    }
                }
            }
        }
        match best {
            Some(f) => self.estimate(&views, &f),
            None if ambiguous => Err(NoPoseReason::Ambiguous),
            None if high => Err(NoPoseReason::HighReprojection),
            None if failed => Err(NoPoseReason::SolverFailed),
            // No fiducial order of any triple matched the rig's geometry.
            None => Err(NoPoseReason::Ambiguous),
        }
    }

    /// The best-scoring usable candidates as views, best first.
    fn prepare(&self, candidates: &[Quad]) -> heapless::Vec<CandidateView, MAX_CANDIDATES> {
        // Indices of the best MAX_CANDIDATES by score (insertion into a sorted list).
        let mut order: heapless::Vec<usize, MAX_CANDIDATES> = heapless::Vec::new();
        for (i, q) in candidates.iter().enumerate() {
            let usable = q.corners.iter().flatten().all(|v| v.is_finite())
                && q.signed_area_displayed().abs() > 1e-9;
            if !usable {
                continue;
            }
            let pos = order
                .iter()
                .position(|&j| candidates[j].score < q.score)
                .unwrap_or(order.len());
            if pos >= MAX_CANDIDATES {
                continue;
            }
            if order.is_full() {
                order.pop();
            }
            // Cannot fail: there is room after the pop.
            let _ = order.insert(pos, i);
        }
        let mut views = heapless::Vec::new();
        for &i in &order {
            if let Some(v) = CandidateView::new(i, &candidates[i], &self.camera, &self.target) {
                // Cannot fail: `order` holds at most MAX_CANDIDATES.
                let _ = views.push(v);
            }
        }
        views
    }

    /// Every fiducial order of one triple, fitted; the winner if it is clear.
    fn solve_triple(&mut self, views: &[CandidateView], tri: [usize; 3]) -> TripleOutcome {
        let ccw = order_ccw(views, tri);
        let mut fits: [Option<Fitted>; 3] = [None; 3];
        let mut any_id = false;
        let mut failed = false;
        let mut inconsistent = false;
        for (s, slot) in fits.iter_mut().enumerate() {
            let Some(id) = identify(&self.target, views, ccw, s) else {
                continue;
            };
            any_id = true;
            self.stats.identifications += 1;
            match self.fit(views, &id) {
                Ok(fit) => *slot = Some(Fitted { fit, id }),
                Err(FitError::Solver) => failed = true,
                Err(FitError::Inconsistent) => inconsistent = true,
            }
        }
        if !any_id {
            return TripleOutcome::Unidentified;
        }
        let mut winner: Option<Fitted> = None;
        let mut runner_up = f64::INFINITY;
        for f in fits.iter().flatten() {
            match winner {
                Some(w) if f.fit.rms_px >= w.fit.rms_px => runner_up = runner_up.min(f.fit.rms_px),
                Some(w) => {
                    runner_up = w.fit.rms_px;
                    winner = Some(*f);
                }
                None => winner = Some(*f),
            }
        }
        let Some(w) = winner else {
            return if failed {
                TripleOutcome::Failed
            } else if inconsistent {
                TripleOutcome::High
            } else {
                TripleOutcome::Unidentified
            };
        };
        if runner_up <= self.max_rms_px.max(AMBIGUITY_RATIO * w.fit.rms_px) {
            return TripleOutcome::Ambiguous;
        }
        if w.fit.rms_px > self.max_rms_px {
            return TripleOutcome::High;
        }
        TripleOutcome::Pose(w)
    }

    /// The 12 correspondences of an identification, closed-form start, then LM (and a
    /// second LM from the TRIAD start if the first fails or misses the threshold).
    ///
    /// A closed-form start whose reprojection RMS exceeds [`START_GATE_PX`] (or
    /// `START_GATE_FACTOR` × the threshold) means the 12 corners are not the rig's
    /// under any pose: that identification is rejected without running the LM (this is
    /// what keeps distractor triples cheap).
    fn fit(&mut self, views: &[CandidateView], id: &Identification) -> Result<LmFit, FitError> {
        let mut image = [[0.0; 2]; 12];
        let mut norm = [[0.0; 2]; 12];
        for j in 0..3 {
            let v = &views[id.view[j]];
            for m in 0..4 {
                image[4 * j + m] = v.corner_px(m, id.shift[j]);
                norm[4 * j + m] = v.corner_norm(m, id.shift[j]);
            }
        }
        let model = &self.target.corners;
        let gate = START_GATE_PX.max(START_GATE_FACTOR * self.max_rms_px);
        let closed = self.closed_form_start(&norm);
        // Only the plane-homography start is trusted for the gate: the DLT start of a
        // mildly non-coplanar rig can be far off for the right identification too.
        if let (Some(start), Some(_)) = (closed, self.target.plane) {
            if start_rms(&self.camera, model, &image, &start).is_some_and(|r| r > gate) {
                return Err(FitError::Inconsistent);
            }
        }
        let triad_start = Pose::from_rt(&id.r_triad, id.t_triad);
        let mut best: Option<LmFit> = None;
        for start in [closed, Some(triad_start)].into_iter().flatten() {
            self.stats.lm_runs += 1;
            if let Ok(f) = refine_pose_lm(&self.camera, model, &image, &start, &self.lm) {
                self.stats.lm_iterations += f.iterations as u32;
                if best.is_none_or(|b| f.rms_px < b.rms_px) {
                    best = Some(f);
                }
            }
            if best.is_some_and(|b| b.rms_px <= self.max_rms_px) {
                break;
            }
        }
        best.ok_or(FitError::Solver)
    }

    /// Plane homography start for coplanar corners, DLT otherwise.
    fn closed_form_start(&self, norm: &[[f64; 2]; 12]) -> Option<Pose> {
        match &self.target.plane {
            Some(pl) => {
                let h = homography::fit_dlt(&pl.coords, norm)?;
                let (r_loc, t_loc) = homography::decompose(&h)?;
                let r = r_loc * pl.basis.transpose();
                Some(Pose::from_rt(&r, t_loc - r * pl.origin))
            }
            None => {
                let (r, t) = dlt::fit_pose_dlt(&self.target.corners, norm)?;
                Some(Pose::from_rt(&r, t))
            }
        }
    }

    /// The record for a winning fit.
    fn estimate(&self, views: &[CandidateView], f: &Fitted) -> Result<PoseEstimate, NoPoseReason> {
        let cov = pose_covariance(&f.fit.jtj, f.fit.sse, 12).ok_or(NoPoseReason::SolverFailed)?;
        let mapping_sigma_mm = self
            .sampler
            .mapping_sigma_mm(&f.fit.pose, &cov)
            .ok_or(NoPoseReason::SolverFailed)?;
        let mut corners_px = [[0.0; 2]; 12];
        for j in 0..3 {
            for m in 0..4 {
                corners_px[4 * j + m] = views[f.id.view[j]].corner_px(m, f.id.shift[j]);
            }
        }
        let mut covariance = [0.0; 36];
        for r in 0..6 {
            for c in 0..6 {
                covariance[6 * r + c] = cov[(r, c)];
            }
        }
        Ok(PoseEstimate {
            pose: f.fit.pose,
            reproj_rms_px: f.fit.rms_px,
            covariance,
            mapping_sigma_mm,
            corners_px,
        })
    }
}

/// How one triple came out.
// Boxing the large variant would allocate in the frame loop; it lives on the stack.
#[allow(clippy::large_enum_variant)]
enum TripleOutcome {
    Pose(Fitted),
    Ambiguous,
    High,
    Failed,
    Unidentified,
}

/// The model-frame corners of the rig, rig order (a convenience for tests and sims).
pub fn rig_corners(rig: &Rig) -> [Vector3<f64>; 12] {
    let mut out = [Vector3::zeros(); 12];
    for (j, f) in rig.fiducial.iter().take(3).enumerate() {
        for (m, c) in f.corners_mm.iter().take(4).enumerate() {
            out[4 * j + m] = Vector3::from(*c);
        }
    }
    out
}

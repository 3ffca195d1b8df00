//! A fiducial candidate as the detector hands it to pose estimation.

/// A quadrilateral found in the image with sub-pixel corners.
///
/// Corners are ordered counterclockwise *as displayed* (u to the right, v down on the
/// screen), i.e. the signed area computed on `(u, −v)` is positive. The camera cannot
/// see the model through its back, so a model-frame counterclockwise square (+X right,
/// +Z up, as seen from the camera) keeps this orientation in the image. Which corner
/// comes first is arbitrary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quad {
    /// Sub-pixel corners, px.
    pub corners: [[f64; 2]; 4],
    /// Mean of the corners, px.
    pub centroid: [f64; 2],
    /// Detector confidence (larger is better; mean edge gradient along the sides).
    pub score: f32,
    /// RMS distance of the edge samples from their fitted lines, px.
    pub edge_rms_px: f32,
}

impl Quad {
    /// Builds a quad from its corners, computing the centroid.
    pub fn from_corners(corners: [[f64; 2]; 4], score: f32, edge_rms_px: f32) -> Self {
        let mut c = [0.0; 2];
        for p in &corners {
            c[0] += p[0] / 4.0;
            c[1] += p[1] / 4.0;
        }
        Self {
            corners,
            centroid: c,
            score,
            edge_rms_px,
        }
    }

    /// Signed area on `(u, −v)`: positive when counterclockwise as displayed.
    pub fn signed_area_displayed(&self) -> f64 {
        let mut a = 0.0;
        for i in 0..4 {
            let p = self.corners[i];
            let q = self.corners[(i + 1) % 4];
            a += p[0] * (-q[1]) - q[0] * (-p[1]);
        }
        0.5 * a
    }
}

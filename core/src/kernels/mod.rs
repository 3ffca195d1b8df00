//! Image kernels shared by every stage. Each runs on caller-owned buffers and does not
//! allocate; a stage that needs scratch owns it in a struct built once.
//!
//! Borders are handled by replicating the edge pixel unless a kernel says otherwise.
//! Every kernel has a scalar reference beside its fast path; tests compare the two.

pub mod decimated;
pub mod dispatch;
pub(crate) mod finite;
pub mod gaussian;
pub mod gaussian_fir;
pub mod gaussian_reference;
pub mod histeq;
pub mod median;
pub mod recursive;
pub mod sobel;

pub use decimated::DecimatedGaussian;
pub use dispatch::{Detected, Isa};
pub use gaussian::GaussianBlur;
pub use gaussian_reference::gaussian_reference;
pub use histeq::HistEq;
pub use median::{
    median3, median3_reference, median3_with, median5, median5_reference, median5_with,
};
pub use sobel::{sobel, sobel_reference};

//! Image kernels shared by every stage. Each runs on caller-owned buffers and does not
//! allocate; a stage that needs scratch owns it in a struct built once.
//!
//! Borders are handled by replicating the edge pixel unless a kernel says otherwise.

pub mod gaussian;
pub mod histeq;
pub mod median;
pub mod sobel;

pub use gaussian::GaussianBlur;
pub use histeq::HistEq;
pub use median::{median3, median5};
pub use sobel::sobel;

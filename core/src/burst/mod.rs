//! Burst products (paper §7): the burst-averaged grid image, an optional
//! super-resolved average on a finer grid, and the human-readable 16-bit image.

pub mod average;
pub mod human;
pub mod superres;

pub use average::BurstAverager;
pub use human::HumanImage;
pub use superres::SuperResolver;

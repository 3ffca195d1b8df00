//! Statistics (paper §8).

//! Burst products (paper §7).

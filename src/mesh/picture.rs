//! Mesh picture (to be written).

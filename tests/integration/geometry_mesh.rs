//! Integration tests: geometry_mesh.

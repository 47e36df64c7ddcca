//! Integration tests: mechanics.

//! Integration tests: fem.

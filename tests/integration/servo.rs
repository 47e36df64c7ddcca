//! Integration tests: servo.

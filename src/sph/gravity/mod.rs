//! Self-gravity.

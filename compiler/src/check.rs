//! Checker (stub; being written).

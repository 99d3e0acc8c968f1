//! Symbolic core (stub; being written).

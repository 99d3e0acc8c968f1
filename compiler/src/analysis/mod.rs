//! Analysis (stub; being written).

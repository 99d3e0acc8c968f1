//! Parser (stub; being written).

//! Committing rows in atomic batches and reading them back (resume). SKELETON.

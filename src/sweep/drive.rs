//! Running a sweep on all cores into a store, with progress. SKELETON.

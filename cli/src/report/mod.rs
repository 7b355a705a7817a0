//! Report writers: the demo's markdown, the metrics' tables, and the pictures.

pub mod markdown;
pub mod plots;
pub mod study_plots;

//! Reports made from renders, apart from rendering itself: the sweeps' tables, CSVs and plots
//! ([`sweep`] for error thresholds, [`convergence`] for counts beside the path tracer,
//! [`plot`]). `report` reads `render`'s results; `render` never imports it.

pub mod convergence;
pub mod plot;
pub mod sweep;

//! Reports made from renders, apart from rendering itself: the sweep's table, CSV and plot
//! ([`sweep`], [`plot`]). `report` reads `render`'s results; `render` never imports it.

pub mod plot;
pub mod sweep;

//! What a run shows a person: figures as SVG strings (small reusable plot
//! helpers in [`svg`], which also holds the rules every figure keeps on text
//! size, legends, aspect and ticks; the paper's figures in [`figure3`],
//! [`selection`] and [`figures`]), Table 1 as Markdown ([`table`]) and one self-contained HTML
//! page ([`html`]). Callers write the strings atomically
//! ([`crate::fsutil::write_atomic`]).
//!
//! ```
//! use tendon_ik::report::svg::{plot_xy, Series, SeriesStyle};
//! let s = Series::new("line", vec![(0.0, 0.0), (1.0, 2.0)], SeriesStyle::Line);
//! let svg = plot_xy("demo", "x", "y", &[s], (400, 300)).unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("demo"));
//! ```

pub mod dataset;
pub mod figure3;
pub mod figures;
pub mod html;
pub mod hysteresis;
pub mod replicates;
pub mod results;
pub mod selection;
pub mod svg;
pub mod table;

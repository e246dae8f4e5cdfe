//! Figures as SVG strings: small reusable plot helpers ([`svg`]) and the
//! paper's Figure 3 of a collected dataset ([`figure3`]). The caller writes
//! the string atomically ([`crate::fsutil::write_atomic`]).
//!
//! ```
//! use tendon_ik::report::svg::{plot_xy, Series, SeriesStyle};
//! let s = Series { name: "line".into(), points: vec![(0.0, 0.0), (1.0, 2.0)], style: SeriesStyle::Line };
//! let svg = plot_xy("demo", "x", "y", &[s], (400, 300)).unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("demo"));
//! ```

pub mod figure3;
pub mod svg;

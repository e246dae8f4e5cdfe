//! De-noising of the measured tip track before learning.

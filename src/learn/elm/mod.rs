//! elm

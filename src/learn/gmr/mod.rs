//! gmr

//! Forward-mode dual numbers over the four servo-end tensions: the residual
//! carries its exact Jacobian through the base-to-tip pass without a second
//! pass or finite differences.

use std::ops::{Add, Mul, Neg, Sub};

/// A value with its derivatives with respect to the four tensions.
#[derive(Debug, Clone, Copy)]
pub(crate) struct D {
    pub(crate) v: f64,
    pub(crate) d: [f64; 4],
}

impl D {
    pub(crate) fn c(v: f64) -> Self {
        Self { v, d: [0.0; 4] }
    }
    pub(crate) fn var(v: f64, i: usize) -> Self {
        let mut d = [0.0; 4];
        d[i] = 1.0;
        Self { v, d }
    }
    /// `f(self)` given `f` and `f'` at `self.v`.
    pub(crate) fn chain(self, f: f64, df: f64) -> Self {
        Self {
            v: f,
            d: self.d.map(|x| x * df),
        }
    }
    pub(crate) fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    pub(crate) fn scale(self, k: f64) -> Self {
        Self {
            v: self.v * k,
            d: self.d.map(|x| x * k),
        }
    }
}

impl Add for D {
    type Output = D;
    fn add(self, o: D) -> D {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a += b;
        }
        D { v: self.v + o.v, d }
    }
}

impl Sub for D {
    type Output = D;
    fn sub(self, o: D) -> D {
        self + (-o)
    }
}

impl Neg for D {
    type Output = D;
    fn neg(self) -> D {
        self.scale(-1.0)
    }
}

impl Mul for D {
    type Output = D;
    fn mul(self, o: D) -> D {
        let mut d = [0.0; 4];
        for (k, dk) in d.iter_mut().enumerate() {
            *dk = self.d[k] * o.v + self.v * o.d[k];
        }
        D { v: self.v * o.v, d }
    }
}

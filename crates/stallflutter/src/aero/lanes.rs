//! One strip or two side by side: the arithmetic that the strip equations (spec §4.5) are
//! written in, so that one implementation serves the single-strip API (`f64`) and the
//! right-hand side's loop over pairs of strips ([`F2`], whose element-wise operations the
//! compiler maps onto 128-bit SSE2 registers: two strips for the price of one).

use std::ops::{Add, Mul, Neg, Sub};

/// Element-wise arithmetic on one or more lanes (strips).
pub trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// Number of lanes.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane l is f(l).
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane l (l < LANES).
    fn lane(self, l: usize) -> f64;
    /// max(v, 0) per lane; 0 for NaN (the comparison is false).
    fn positive_part(self) -> Self;
    /// min(v, 0) per lane; 0 for NaN.
    fn negative_part(self) -> Self;
}

impl Lanes for f64 {
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _l: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn positive_part(self) -> Self {
        if self > 0.0 {
            self
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn negative_part(self) -> Self {
        if self < 0.0 {
            self
        } else {
            0.0
        }
    }
}

macro_rules! lanes_type {
    ($name:ident, $n:literal, $doc:literal) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct $name(pub [f64; $n]);

        impl Add for $name {
            type Output = $name;
            #[inline(always)]
            fn add(self, o: $name) -> $name {
                $name(std::array::from_fn(|l| self.0[l] + o.0[l]))
            }
        }

        impl Sub for $name {
            type Output = $name;
            #[inline(always)]
            fn sub(self, o: $name) -> $name {
                $name(std::array::from_fn(|l| self.0[l] - o.0[l]))
            }
        }

        impl Mul for $name {
            type Output = $name;
            #[inline(always)]
            fn mul(self, o: $name) -> $name {
                $name(std::array::from_fn(|l| self.0[l] * o.0[l]))
            }
        }

        impl Neg for $name {
            type Output = $name;
            #[inline(always)]
            fn neg(self) -> $name {
                $name(std::array::from_fn(|l| -self.0[l]))
            }
        }

        impl Lanes for $name {
            const LANES: usize = $n;
            #[inline(always)]
            fn splat(v: f64) -> Self {
                $name([v; $n])
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
                $name(std::array::from_fn(f))
            }
            #[inline(always)]
            fn lane(self, l: usize) -> f64 {
                self.0[l]
            }
            #[inline(always)]
            fn positive_part(self) -> Self {
                $name(std::array::from_fn(|l| self.0[l].positive_part()))
            }
            #[inline(always)]
            fn negative_part(self) -> Self {
                $name(std::array::from_fn(|l| self.0[l].negative_part()))
            }
        }
    };
}

lanes_type!(F2, 2, "Two lanes: strips i and i + 1.");

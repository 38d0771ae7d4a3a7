//! Physical units as types.
//!
//! Every value that crosses a module boundary carries its unit: a position in metres can never be
//! added to a speed, and a gap read in feet must be converted explicitly (see
//! [`Metres::from_feet`]). The wrappers are `#[repr(transparent)]` over `f64`, so slices of them cost
//! nothing over plain floats.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Metres per foot (exact, international foot), used for NGSIM's feet and ft/s.
pub const METRES_PER_FOOT: f64 = 0.3048;

macro_rules! unit {
    ($(#[$doc:meta])* $name:ident, $sym:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd, Serialize, Deserialize)]
        #[repr(transparent)]
        #[serde(transparent)]
        pub struct $name(pub f64);

        impl $name {
            /// Zero of this unit.
            pub const ZERO: Self = Self(0.0);
            /// The raw number in this unit's SI base.
            #[inline]
            pub const fn get(self) -> f64 {
                self.0
            }
            /// Absolute value.
            #[inline]
            pub fn abs(self) -> Self {
                Self(self.0.abs())
            }
            /// The larger of two values.
            #[inline]
            pub fn max(self, other: Self) -> Self {
                Self(self.0.max(other.0))
            }
            /// The smaller of two values.
            #[inline]
            pub fn min(self, other: Self) -> Self {
                Self(self.0.min(other.0))
            }
            /// True when the value is neither NaN nor infinite.
            #[inline]
            pub fn is_finite(self) -> bool {
                self.0.is_finite()
            }
        }
        impl Add for $name {
            type Output = Self;
            #[inline]
            fn add(self, o: Self) -> Self {
                Self(self.0 + o.0)
            }
        }
        impl AddAssign for $name {
            #[inline]
            fn add_assign(&mut self, o: Self) {
                self.0 += o.0;
            }
        }
        impl Sub for $name {
            type Output = Self;
            #[inline]
            fn sub(self, o: Self) -> Self {
                Self(self.0 - o.0)
            }
        }
        impl Neg for $name {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                Self(-self.0)
            }
        }
        impl Mul<f64> for $name {
            type Output = Self;
            #[inline]
            fn mul(self, k: f64) -> Self {
                Self(self.0 * k)
            }
        }
        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                if let Some(p) = f.precision() {
                    write!(f, "{:.*} {}", p, self.0, $sym)
                } else {
                    write!(f, "{} {}", self.0, $sym)
                }
            }
        }
    };
}

unit!(
    /// A length or longitudinal position, metres.
    Metres,
    "m"
);
unit!(
    /// A speed, metres per second.
    MetresPerSecond,
    "m/s"
);
unit!(
    /// An acceleration, metres per second squared.
    MetresPerSecondSquared,
    "m/s²"
);
unit!(
    /// A duration or a time stamp, seconds.
    Seconds,
    "s"
);

impl Metres {
    /// Converts feet (NGSIM's length unit) to metres.
    #[inline]
    pub fn from_feet(ft: f64) -> Self {
        Self(ft * METRES_PER_FOOT)
    }
}

impl MetresPerSecond {
    /// Converts feet per second (NGSIM's speed unit) to metres per second.
    #[inline]
    pub fn from_feet_per_second(ftps: f64) -> Self {
        Self(ftps * METRES_PER_FOOT)
    }
}

impl MetresPerSecondSquared {
    /// Converts ft/s² (NGSIM's acceleration unit) to m/s².
    #[inline]
    pub fn from_feet_per_second_squared(ftps2: f64) -> Self {
        Self(ftps2 * METRES_PER_FOOT)
    }
}

/// distance / time = speed
impl Div<Seconds> for Metres {
    type Output = MetresPerSecond;
    #[inline]
    fn div(self, t: Seconds) -> MetresPerSecond {
        MetresPerSecond(self.0 / t.0)
    }
}
/// speed × time = distance
impl Mul<Seconds> for MetresPerSecond {
    type Output = Metres;
    #[inline]
    fn mul(self, t: Seconds) -> Metres {
        Metres(self.0 * t.0)
    }
}
/// speed / time = acceleration
impl Div<Seconds> for MetresPerSecond {
    type Output = MetresPerSecondSquared;
    #[inline]
    fn div(self, t: Seconds) -> MetresPerSecondSquared {
        MetresPerSecondSquared(self.0 / t.0)
    }
}
/// acceleration × time = speed
impl Mul<Seconds> for MetresPerSecondSquared {
    type Output = MetresPerSecond;
    #[inline]
    fn mul(self, t: Seconds) -> MetresPerSecond {
        MetresPerSecond(self.0 * t.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feet_convert_exactly() {
        assert_eq!(Metres::from_feet(10.0), Metres(3.048));
        assert_eq!(MetresPerSecond::from_feet_per_second(1.0).get(), 0.3048);
    }

    #[test]
    fn dimensional_arithmetic() {
        let v = Metres(10.0) / Seconds(2.0);
        assert_eq!(v, MetresPerSecond(5.0));
        assert_eq!(v * Seconds(0.5), Metres(2.5));
        assert_eq!(
            MetresPerSecondSquared(2.0) * Seconds(0.5),
            MetresPerSecond(1.0)
        );
        assert_eq!(format!("{:.1}", Metres(1.25)), "1.2 m");
    }
}

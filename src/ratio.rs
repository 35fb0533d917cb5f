//! Exact positive rationals for speeds and frequencies as multiples of the reference shaft
//! speed: tooth counts are integers, so every shaft speed, mesh frequency and excitation order
//! is num/den with whole numbers, and the common fundamental of several meshes is their exact
//! rational gcd (no floating-point tolerance decides what is periodic).
//!
//! Its own module so that `model/` (shaft speeds) and `mesh/` (mesh frequency, eccentricity
//! frequencies) both use it without importing each other.

use serde::Serialize;

/// A positive rational number num/den (speeds and frequencies as multiples of the reference
/// shaft speed are rational because tooth counts are integers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Ratio {
    /// Numerator (reduced).
    pub num: u64,
    /// Denominator (reduced, > 0).
    pub den: u64,
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl Ratio {
    /// num/den in lowest terms.
    pub fn new(num: u64, den: u64) -> Self {
        let g = gcd(num, den).max(1);
        Ratio {
            num: num / g,
            den: den / g,
        }
    }
    /// The value as a float.
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }
    /// Product.
    pub fn times(self, other: Ratio) -> Ratio {
        Ratio::new(self.num * other.num, self.den * other.den)
    }
    /// Greatest common divisor of two rationals: the largest r with a/r and b/r integers.
    pub fn gcd(self, other: Ratio) -> Ratio {
        let den = self.den / gcd(self.den, other.den) * other.den;
        let a = self.num * (den / self.den);
        let b = other.num * (den / other.den);
        Ratio::new(gcd(a, b), den)
    }
    /// self / other when that is a whole number.
    pub fn divide_exact(self, other: Ratio) -> Option<u64> {
        let num = self.num * other.den;
        let den = self.den * other.num;
        (num % den == 0).then_some(num / den)
    }
}

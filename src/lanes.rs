//! Several samples side by side: the number type of the batched model.
//!
//! The equations of motion are written once, generic over [`Real`], and run
//! either on `f64` (one sample) or on [`Lanes`] (`LANES` samples at once, one
//! per SIMD lane). Every operation of [`Lanes`] is the same IEEE operation,
//! lane by lane, as on `f64`, and there is no fused multiply-add, so a batch
//! gives each sample exactly the bits it would get alone: batching changes
//! the speed, never a number.
//!
//! Where the scalar model stops early (a loop that cannot close), the batched
//! one carries a [`Real::Mask`] instead and lets the failed lanes compute
//! garbage that is thrown away.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Samples per batch: four `f64` fill one 256-bit vector register.
pub const LANES: usize = 4;

/// Whether this CPU can run the 256-bit builds of the batched code.
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Which build of the batched code a run uses. Both do the same IEEE
/// operations in the same order (no fused multiply-add), so the choice
/// changes the speed, never a bit; forcing [`Simd::Scalar`] is how the tests
/// prove that on a machine with AVX2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Simd {
    /// The 256-bit build where the CPU has AVX2, else the scalar one.
    #[default]
    Auto,
    /// The default-target build, whatever the CPU has.
    Scalar,
}

impl Simd {
    /// The environment's choice, read once per process: `RMUQ_SIMD=scalar`
    /// forces the scalar build, anything else (or nothing) means [`Simd::Auto`].
    pub fn from_env() -> Simd {
        static CHOICE: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *CHOICE.get_or_init(|| match std::env::var("RMUQ_SIMD").as_deref() {
            Ok("scalar") => Simd::Scalar,
            _ => Simd::Auto,
        })
    }

    /// Whether this choice runs the 256-bit build on this CPU.
    #[inline]
    pub fn wide(self) -> bool {
        self == Simd::Auto && has_avx2()
    }

    /// [`Self::run`] for a kernel of `N` coordinates: chains longer than
    /// [`WIDE_COORDINATES`] run the default-target build only (the same
    /// bits, at the scalar build's speed), so that each of their engines is
    /// compiled once instead of twice (the `if const` leaves the wide build
    /// out of their code altogether).
    #[inline(always)]
    pub fn run_for<const N: usize, R>(self, f: impl FnOnce() -> R) -> R {
        if const { N <= WIDE_COORDINATES } { self.run(f) } else { f() }
    }

    /// Runs `f`, compiled with AVX2 enabled when [`Simd::wide`]: the one
    /// place that holds the run-time dispatch and its `unsafe`, instead of a
    /// hand-copied twin per hot function. `f` should call `#[inline(always)]`
    /// code, so that the whole kernel is compiled inside the wide build.
    #[inline(always)]
    pub fn run<R>(self, f: impl FnOnce() -> R) -> R {
        if self.wide() {
            // SAFETY: `wide` checked that the CPU supports AVX2.
            unsafe { wide(f) }
        } else {
            f()
        }
    }
}

/// The most coordinates a kernel compiled for 256-bit registers has: up to
/// a 7-joint arm, the robots of the field keep their fast path; longer
/// chains (a torso under an arm, a humanoid's arm) trade it for build time.
pub const WIDE_COORDINATES: usize = 7;

/// `f` compiled for 256-bit registers (the same operations, the same bits).
#[cfg_attr(target_arch = "x86_64", target_feature(enable = "avx2"))]
unsafe fn wide<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// What the model needs of a number.
pub trait Real:
    Copy
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + Mul<f64, Output = Self>
{
    /// One flag per lane.
    type Mask: Copy + std::fmt::Debug + Send + Sync;
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `(sin, cos)`.
    fn sin_cos(self) -> (Self, Self);
    /// Whether `|self| < bound`, false for NaN.
    fn abs_below(self, bound: f64) -> Self::Mask;
    /// Whether `self != 0`.
    fn nonzero(self) -> Self::Mask;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether `mask` holds in every lane.
    fn every(mask: Self::Mask) -> bool;
    fn all() -> Self::Mask;
    fn none() -> Self::Mask;
    fn abs(self) -> Self;
    /// IEEE `maxNum` lane by lane, as [`f64::max`].
    fn max(self, other: Self) -> Self;
    /// Whether `self > other`, false for NaN.
    fn gt(self, other: Self) -> Self::Mask;
    /// Whether `self > 0`, false for NaN.
    fn positive(self) -> Self::Mask;
    /// `a` where `mask`, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;

    fn zero() -> Self {
        Self::splat(0.0)
    }
}

impl Real for f64 {
    type Mask = bool;

    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn abs_below(self, bound: f64) -> bool {
        self.abs() < bound
    }
    #[inline(always)]
    fn nonzero(self) -> bool {
        self != 0.0
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn every(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn all() -> bool {
        true
    }
    #[inline(always)]
    fn none() -> bool {
        false
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        f64::max(self, other)
    }
    #[inline(always)]
    fn gt(self, other: f64) -> bool {
        self > other
    }
    #[inline(always)]
    fn positive(self) -> bool {
        self > 0.0
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        if mask { a } else { b }
    }
}

/// `LANES` numbers, one per sample of a batch.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes(pub [f64; LANES]);

impl Lanes {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Lanes {
        Lanes(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, other: Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
        Lanes(std::array::from_fn(|i| f(self.0[i], other.0[i])))
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $method(self, rhs: Lanes) -> Lanes {
                self.zip(rhs, |a, b| a $op b)
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Mul<f64> for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn mul(self, rhs: f64) -> Lanes {
        self.map(|a| a * rhs)
    }
}

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        self.map(|a| -a)
    }
}

impl AddAssign for Lanes {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Lanes) {
        *self = *self + rhs;
    }
}

impl Real for Lanes {
    type Mask = [bool; LANES];

    #[inline(always)]
    fn splat(x: f64) -> Lanes {
        Lanes([x; LANES])
    }
    #[inline(always)]
    fn sqrt(self) -> Lanes {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Lanes, Lanes) {
        let pairs = self.0.map(f64::sin_cos);
        (Lanes(pairs.map(|p| p.0)), Lanes(pairs.map(|p| p.1)))
    }
    #[inline(always)]
    fn abs_below(self, bound: f64) -> [bool; LANES] {
        self.0.map(|x| x.abs() < bound)
    }
    #[inline(always)]
    fn nonzero(self) -> [bool; LANES] {
        self.0.map(|x| x != 0.0)
    }
    #[inline(always)]
    fn and(a: [bool; LANES], b: [bool; LANES]) -> [bool; LANES] {
        std::array::from_fn(|i| a[i] & b[i])
    }
    #[inline(always)]
    fn every(mask: [bool; LANES]) -> bool {
        mask.iter().all(|&m| m)
    }
    #[inline(always)]
    fn all() -> [bool; LANES] {
        [true; LANES]
    }
    #[inline(always)]
    fn none() -> [bool; LANES] {
        [false; LANES]
    }
    #[inline(always)]
    fn abs(self) -> Lanes {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max(self, other: Lanes) -> Lanes {
        self.zip(other, f64::max)
    }
    #[inline(always)]
    fn gt(self, other: Lanes) -> [bool; LANES] {
        std::array::from_fn(|i| self.0[i] > other.0[i])
    }
    #[inline(always)]
    fn positive(self) -> [bool; LANES] {
        self.0.map(|x| x > 0.0)
    }
    #[inline(always)]
    fn select(mask: [bool; LANES], a: Lanes, b: Lanes) -> Lanes {
        Lanes(std::array::from_fn(|i| if mask[i] { a.0[i] } else { b.0[i] }))
    }
}

/// A plane vector of [`Real`]s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V2<T> {
    pub x: T,
    pub y: T,
}

impl<T: Real> V2<T> {
    #[inline(always)]
    pub fn new(x: T, y: T) -> V2<T> {
        V2 { x, y }
    }
    #[inline(always)]
    pub fn zero() -> V2<T> {
        V2::new(T::zero(), T::zero())
    }
    #[inline(always)]
    pub fn norm_squared(self) -> T {
        self.x * self.x + self.y * self.y
    }
    /// Turned by +90 degrees.
    #[inline(always)]
    pub fn perp(self) -> V2<T> {
        V2::new(-self.y, self.x)
    }
    #[inline(always)]
    pub fn scale(self, k: T) -> V2<T> {
        V2::new(self.x * k, self.y * k)
    }
}

impl<T: Real> Add for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn add(self, rhs: V2<T>) -> V2<T> {
        V2::new(self.x + rhs.x, self.y + rhs.y)
    }
}

impl<T: Real> Sub for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn sub(self, rhs: V2<T>) -> V2<T> {
        V2::new(self.x - rhs.x, self.y - rhs.y)
    }
}

impl<T: Real> Neg for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn neg(self) -> V2<T> {
        V2::new(-self.x, -self.y)
    }
}

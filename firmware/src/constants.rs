//! [`Constants`], everything a law needs, declared once from one field table: the struct, its
//! [`Constants::FIELDS`] (the names and shapes `twip export` writes in Rust, C and JSON), and
//! the visitors that convert it and fill it lane by lane. A field added to the table reaches
//! every exporter and every engine with no list to update by hand.

use crate::law::{Law, Switching};

/// One field of [`Constants`] after `law` and `switching`: its name, and its shape (`rows` ×
/// `cols`; a scalar when `matrix` is false).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The Rust (and C, and JSON) name.
    pub name: &'static str,
    /// Rows (1 for a scalar).
    pub rows: usize,
    /// Columns (1 for a scalar).
    pub cols: usize,
    /// Whether it is a matrix (`[[T; cols]; rows]`) rather than a scalar `T`.
    pub matrix: bool,
    /// Its offset in `Constants<f64>` \[bytes\] (the C header asserts it).
    pub offset_f64: usize,
    /// Its offset in `Constants<f32>` \[bytes\].
    pub offset_f32: usize,
}

macro_rules! constants_table {
    (
        matrices { $( $(#[$mdoc:meta])* $m:ident: [$r:literal, $c:literal], )* }
        scalars { $( $(#[$sdoc:meta])* $s:ident, )* }
    ) => {
        /// Everything a law needs, for one design and one sample period. `twip export`
        /// writes it. Matrices are row-major.
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[repr(C)]
        pub struct Constants<T> {
            /// The law.
            pub law: Law,
            /// Its switching function.
            pub switching: Switching,
            $( $(#[$mdoc])* pub $m: [[T; $c]; $r], )*
            $( $(#[$sdoc])* pub $s: T, )*
        }

        impl<T> Constants<T> {
            /// The fields after `law` and `switching`, in the struct's order.
            pub const FIELDS: &'static [Field] = &[
                $( Field {
                    name: stringify!($m), rows: $r, cols: $c, matrix: true,
                    offset_f64: core::mem::offset_of!(Constants<f64>, $m),
                    offset_f32: core::mem::offset_of!(Constants<f32>, $m),
                }, )*
                $( Field {
                    name: stringify!($s), rows: 1, cols: 1, matrix: false,
                    offset_f64: core::mem::offset_of!(Constants<f64>, $s),
                    offset_f32: core::mem::offset_of!(Constants<f32>, $s),
                }, )*
            ];

            /// Calls `f` with each field of [`Constants::FIELDS`] and its values, row-major.
            pub fn for_each(&self, mut f: impl FnMut(&Field, &[T])) {
                let mut i = 0;
                $( f(&Self::FIELDS[i], self.$m.as_flattened()); i += 1; )*
                $( f(&Self::FIELDS[i], core::slice::from_ref(&self.$s)); i += 1; )*
                let _ = i;
            }

            /// Calls `f` with each value of `self` and the same value of `other`, field by
            /// field, row-major (`law` and `switching` are left alone).
            pub fn zip_mut<U>(&mut self, other: &Constants<U>, mut f: impl FnMut(&mut T, &U)) {
                $(
                    for (a, b) in self.$m.as_flattened_mut().iter_mut()
                        .zip(other.$m.as_flattened()) {
                        f(a, b);
                    }
                )*
                $( f(&mut self.$s, &other.$s); )*
            }

            /// Constants with the same law and switching, every value `v`.
            #[must_use]
            pub const fn splat(law: Law, switching: Switching, v: T) -> Self
            where
                T: Copy,
            {
                Constants {
                    law,
                    switching,
                    $( $m: [[v; $c]; $r], )*
                    $( $s: v, )*
                }
            }
        }
    };
}

constants_table! {
    matrices {
        /// K (2×6): u_c = −K·x̂.
        k: [2, 6],
        /// G (2×6), the sliding variable's map (S = Bᵀ·P for the SMC).
        g: [2, 6],
        /// (G·B)⁻¹ (2×2) ((S·B)⁻¹ for the SMC).
        gb_inv: [2, 2],
        /// Fy = F + F1·L1 (6×3): x̂ from y.
        fy: [6, 3],
        /// F1 (6×3): x̂ from q̂.
        f1: [6, 3],
        /// L1 (3×3): q̂(0) = −L1·y(0).
        l1: [3, 3],
        /// Φ (5×5): the update of (q̂, z) over one period.
        phi: [5, 5],
        /// Γ (5×7): the update's input map, from (y, u_obs, u_c).
        gamma: [5, 7],
    }
    scalars {
        /// μ, the switching gain.
        mu,
        /// k, the proportional reaching gain.
        k_s,
        /// δ, the boundary layer's width.
        delta,
        /// k1 of super-twisting.
        st_k1,
        /// k2 of super-twisting.
        st_k2,
        /// The sample period Tc \[s\].
        period,
        /// Each wheel's command is clipped to ±this \[N·m\]; infinity for no limit.
        torque_limit,
        /// States smaller than this in magnitude are set to zero after each update (so that a
        /// controller at rest does not run into subnormal numbers); 0 for none.
        flush_below,
    }
}

/// Why a call of the C API was refused (every entry point returns its code; 0 is success).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Invalid {
    /// A pointer was null.
    Null = 1,
    /// `law` is not one of [`Law::ALL`]'s codes.
    Law = 2,
    /// `switching` is not one of [`Switching::ALL`]'s codes.
    Switching = 3,
    /// A value is NaN or infinite (only `torque_limit` may be +∞), the period is not > 0, the
    /// torque limit or `flush_below` is negative, or δ is not > 0 for a law that switches
    /// with the boundary layer or tanh; at an update, a reading that is not finite; for an
    /// excitation, an amplitude that is negative or not finite, or a hold of 0 ticks.
    Value = 4,
    /// The caller's header is not this library's (its `TWIP_ABI` differs from [`crate::ABI`]):
    /// the layouts may differ, so nothing is read.
    Abi = 5,
    /// A controller or an excitation used before its init succeeded.
    NotReady = 6,
}

impl Invalid {
    /// Every reason, in the order of their codes.
    pub const ALL: [Invalid; 6] = [
        Invalid::Null,
        Invalid::Law,
        Invalid::Switching,
        Invalid::Value,
        Invalid::Abi,
        Invalid::NotReady,
    ];

    /// The C API's name of the code (`TWIP_ERROR_LAW`, …).
    #[must_use]
    pub const fn c_name(self) -> &'static str {
        match self {
            Invalid::Null => "TWIP_ERROR_NULL",
            Invalid::Law => "TWIP_ERROR_LAW",
            Invalid::Switching => "TWIP_ERROR_SWITCHING",
            Invalid::Value => "TWIP_ERROR_VALUE",
            Invalid::Abi => "TWIP_ERROR_ABI",
            Invalid::NotReady => "TWIP_ERROR_NOT_READY",
        }
    }
}

impl<T: crate::Float> Constants<T> {
    /// Checks the values a law divides by or compares with: every value finite but the torque
    /// limit (which may be +∞), the period > 0, the limit and `flush_below` ≥ 0, and δ > 0
    /// where φ divides by it (a switching law with the boundary layer or tanh).
    ///
    /// # Errors
    /// [`Invalid::Value`] otherwise.
    pub fn validate(&self) -> Result<(), Invalid> {
        let mut ok = true;
        self.for_each(|field, values| {
            for &v in values {
                let finite = v.to_f64().is_finite();
                ok &= finite || (field.name == "torque_limit" && v.to_f64() == f64::INFINITY);
            }
        });
        ok &= self.period > T::ZERO && self.torque_limit >= T::ZERO && self.flush_below >= T::ZERO;
        // φ divides by δ (s/(|s| + δ), tanh(s/δ)) in every law that switches: δ ≤ 0 would
        // send NaN (s = 0) or a switching of the wrong sign.
        let switches = !matches!(self.law, Law::StateFeedback);
        let divides = matches!(self.switching, Switching::BoundaryLayer | Switching::Tanh);
        if switches && divides {
            ok &= self.delta > T::ZERO;
        }
        if ok {
            Ok(())
        } else {
            Err(Invalid::Value)
        }
    }
}

impl Constants<f64> {
    /// The constants rounded to another precision (f32 for a Cortex-M4F's FPU).
    #[must_use]
    pub fn to<T: crate::Float>(&self) -> Constants<T> {
        let mut out = Constants::splat(self.law, self.switching, T::ZERO);
        out.zip_mut(self, |a, b| *a = T::from_f64(*b));
        out
    }
}

//! Physical parameters of the TWIP (the paper's Table 1) and the constants p1..p18 derived from
//! them (Eqs. 15–32).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Table 1, once: each parameter's name (the paper's symbol in snake case, the scenario's
/// key), its doc, its value in the paper and whether zero is physical. The macro writes the
/// struct, its `Default`, [`PARAM_NAMES`], [`PARAM_COUNT`] and the by-name and by-index
/// access from these rows; a new parameter is one row.
macro_rules! table_1 {
    ($($(#[doc = $doc:expr])+ $name:ident = $paper:expr, $zero:ident;)+) => {
        /// The physical parameters of the two-wheeled inverted pendulum, Table 1 of the paper.
        ///
        /// `Default` is Table 1. All values are SI. The names are the paper's symbols in snake
        /// case.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct Params {
            $($(#[doc = $doc])+ pub $name: f64,)+
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $($name: $paper,)+ }
            }
        }

        /// The names of the fields of [`Params`], in declaration order (the scenario file's
        /// keys).
        pub const PARAM_NAMES: [&str; PARAM_COUNT] = [$(stringify!($name),)+];

        /// The number of Table 1 parameters.
        pub const PARAM_COUNT: usize = [$(stringify!($name),)+].len();

        /// Whether a parameter of Table 1 may be zero (g: no gravity; J_v: wheels whose
        /// inertia about the vertical is left out, as Yamamoto's NXTway-GS model leaves it),
        /// in the order of [`PARAM_NAMES`]. The rest must be > 0.
        const ZERO_ALLOWED: [bool; PARAM_COUNT] = [$(table_1!(@zero $zero),)+];

        impl Params {
            /// A mutable reference to the field called `name` (one of [`PARAM_NAMES`]).
            pub fn get_mut(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $(stringify!($name) => Some(&mut self.$name),)+
                    _ => None,
                }
            }

            /// Every field as `(name, value)`, in the order of [`PARAM_NAMES`].
            #[must_use]
            pub fn fields(&self) -> [(&'static str, f64); PARAM_COUNT] {
                [$((stringify!($name), self.$name),)+]
            }

            /// Parameters from values in the order of [`PARAM_NAMES`] (not validated).
            #[must_use]
            pub fn from_array(v: [f64; PARAM_COUNT]) -> Self {
                let [$($name,)+] = v;
                Params { $($name,)+ }
            }
        }
    };
    (@zero positive) => { false };
    (@zero non_negative) => { true };
}

table_1! {
    /// d: distance between the wheels \[m\]. Table 1: 0.6.
    d = 0.6, positive;
    /// m_B: mass of the pendulum body \[kg\]. Table 1: 45.
    m_b = 45.0, positive;
    /// m_W: mass of one wheel \[kg\]. Table 1: 2.
    m_w = 2.0, positive;
    /// l: distance from the wheel axle to the body's centre of mass \[m\]. Table 1: 0.135.
    l = 0.135, positive;
    /// r: wheel radius \[m\]. Table 1: 0.2032.
    r = 0.2032, positive;
    /// I1: body moment of inertia about its roll axis b1 [kg·m²]. Table 1: 1.9.
    i1 = 1.9, positive;
    /// I2: body moment of inertia about its pitch axis b2 [kg·m²]. Table 1: 2.1.
    i2 = 2.1, positive;
    /// I3: body moment of inertia about its yaw axis b3 [kg·m²]. Table 1: 1.6.
    i3 = 1.6, positive;
    /// J: moment of inertia of one wheel about the wheel axis [kg·m²]. Table 1: 0.02.
    j = 0.02, positive;
    /// J_v: moment of inertia of one wheel about the vertical axis [kg·m²]. Table 1: 0.04.
    j_v = 0.04, non_negative;
    /// g: acceleration due to gravity [m/s²]. Table 1: 9.81.
    g = 9.81, non_negative;
}

/// A set of Table 1 parameters: which of them a variation scales or a Monte-Carlo sample
/// perturbs. Indexed in the order of [`PARAM_NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ParamMask([bool; PARAM_COUNT]);

impl ParamMask {
    /// No parameter.
    pub const NONE: ParamMask = ParamMask([false; PARAM_COUNT]);
    /// Every parameter, g included.
    pub const ALL: ParamMask = ParamMask([true; PARAM_COUNT]);

    /// Every parameter except g: the paper's parameter variation (Table 4), and the default
    /// set of a variation or a Monte-Carlo sweep.
    #[must_use]
    pub fn all_but_g() -> Self {
        let mut m = [true; PARAM_COUNT];
        m[PARAM_NAMES.len() - 1] = false;
        ParamMask(m)
    }

    /// The set of the named parameters.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`what` = "parameters") for a name that is not one of
    /// [`PARAM_NAMES`].
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Self> {
        let mut m = [false; PARAM_COUNT];
        for name in names {
            let name = name.as_ref().trim();
            let i = PARAM_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
                Error::input(
                    "parameters",
                    format!(
                        "unknown parameter `{name}`; expected one of {}",
                        PARAM_NAMES.join(", ")
                    ),
                )
            })?;
            m[i] = true;
        }
        Ok(ParamMask(m))
    }

    /// Whether parameter `i` (index into [`PARAM_NAMES`]) is in the set.
    #[must_use]
    pub fn contains(self, i: usize) -> bool {
        self.0.get(i).copied().unwrap_or(false)
    }

    /// The names in the set, in the order of [`PARAM_NAMES`].
    #[must_use]
    pub fn names(self) -> Vec<&'static str> {
        PARAM_NAMES
            .iter()
            .zip(self.0)
            .filter_map(|(n, on)| on.then_some(*n))
            .collect()
    }

    /// The membership of each parameter, in the order of [`PARAM_NAMES`].
    #[must_use]
    pub fn as_array(self) -> [bool; PARAM_COUNT] {
        self.0
    }
}

impl Params {
    /// The value of the field called `name` (one of [`PARAM_NAMES`]).
    #[must_use]
    pub fn get(&self, name: &str) -> Option<f64> {
        self.fields()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }

    /// The values in the order of [`PARAM_NAMES`].
    #[must_use]
    pub fn to_array(&self) -> [f64; PARAM_COUNT] {
        self.fields().map(|(_, v)| v)
    }

    /// Checks that every parameter is finite and physical: masses, lengths, radius and
    /// inertias strictly positive, g and J_v non-negative. Reports every bad field at once.
    ///
    /// # Errors
    /// [`Error::InvalidParameters`] listing each offending field with its value.
    pub fn validate(&self) -> Result<()> {
        let mut problems = Vec::new();
        for ((name, value), zero) in self.fields().into_iter().zip(ZERO_ALLOWED) {
            if !value.is_finite() {
                problems.push(format!("{name} = {value:?} is not finite"));
            } else if zero {
                if value < 0.0 {
                    problems.push(format!("{name} = {value:?} must be >= 0"));
                }
            } else if value <= 0.0 {
                problems.push(format!("{name} = {value:?} must be > 0"));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(Error::InvalidParameters { problems })
        }
    }

    /// The constants p1..p18 of Eqs. (15)–(32), with the typo fixes of docs/reproduction.md §1.
    #[must_use]
    pub fn derived(&self) -> Derived {
        Derived::new(self)
    }
}

/// The constants p1..p18 of Eqs. (15)–(32), computed once from [`Params`].
///
/// `p[i]` is the paper's p_i (index 0 is unused, so the numbers read as in the paper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// p_1..p_18; `p[0]` is zero and unused.
    pub p: [f64; 19],
    /// M = m_B + 2 m_W + 2 J / r², the translational mass (also p_17).
    pub mass: f64,
    /// I_p = I2 + m_B l², the body's pitch inertia about the axle.
    pub pitch_inertia: f64,
}

impl Derived {
    /// Eqs. (15)–(32). Eq. (15) reads `m_B l²` (printed `I²`); Eq. (25) as in docs/reproduction.md §1.
    #[must_use]
    pub fn new(q: &Params) -> Self {
        let jr = q.j / (q.r * q.r);
        let mbl = q.m_b * q.l;
        let ip = q.i2 + q.m_b * q.l * q.l; // I2 + m_B l²
        let mass = q.m_b + 2.0 * q.m_w + 2.0 * jr; // m_B + 2 m_W + 2 J/r²
        let yaw_diff = q.i3 - q.i1 - q.m_b * q.l * q.l; // I3 − I1 − m_B l²
        let mut p = [0.0; 19];
        p[1] = q.m_b * q.i2 + 2.0 * (q.m_w + jr) * ip; // Eq. (15)
        p[2] = mbl * mbl; // Eq. (16)
        p[3] = q.i3 + 2.0 * q.j_v + 2.0 * (q.m_w + jr) * q.d * q.d; // Eq. (17)
        p[4] = q.i1 + q.m_b * q.l * q.l - q.i3; // Eq. (18)
        p[5] = -mbl * mbl * q.g; // Eq. (19)
        p[6] = ip * mbl; // Eq. (20)
        p[7] = mbl * q.i2 + q.m_b * q.m_b * q.l * q.l * q.l; // Eq. (21)
        p[8] = mbl * yaw_diff; // Eq. (22)
        p[9] = mass * mbl * q.g; // Eq. (23)
        p[10] = -p[2]; // Eq. (24)
        p[11] = -(mbl * mbl + yaw_diff * mass); // Eq. (25)
        p[12] = 2.0 * yaw_diff; // Eq. (26)
        p[13] = -mbl; // Eq. (27)
        p[14] = -p[13]; // Eq. (28)
        p[15] = ip / q.r; // Eq. (29)
        p[16] = -p[13] / q.r; // Eq. (30)
        p[17] = mass; // Eq. (31)
        p[18] = -q.d / q.r; // Eq. (32)
        Derived {
            p,
            mass,
            pitch_inertia: ip,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_table_1_and_valid() {
        let q = Params::default();
        assert_eq!((q.d, q.m_b, q.r, q.g), (0.6, 45.0, 0.2032, 9.81));
        assert!(q.validate().is_ok());
    }

    #[test]
    fn validate_reports_every_bad_field() {
        let q = Params {
            m_b: -1.0,
            r: f64::NAN,
            j_v: -1.0,
            g: f64::INFINITY,
            ..Params::default()
        };
        let Err(Error::InvalidParameters { problems }) = q.validate() else {
            panic!("expected InvalidParameters");
        };
        assert_eq!(problems.len(), 4, "{problems:?}");
        for name in ["m_b", "r", "j_v", "g"] {
            assert!(
                problems.iter().any(|p| p.starts_with(name)),
                "{name}: {problems:?}"
            );
        }
    }

    #[test]
    fn get_and_get_mut_cover_every_name() {
        let mut q = Params::default();
        for name in PARAM_NAMES {
            let v = q.get(name).expect("known name");
            *q.get_mut(name).expect("known name") = 2.0 * v;
            assert_eq!(q.get(name), Some(2.0 * v));
        }
        assert!(q.get("mass").is_none());
    }

    #[test]
    fn p1_p3_match_hand_values() {
        // p1 = 45·2.1 + 2(2 + 0.02/0.2032²)(2.1 + 45·0.135²), p3 likewise (Eqs. 15, 17).
        let p = Params::default().derived().p;
        let jr = 0.02 / (0.2032f64 * 0.2032);
        let p1 = 45.0 * 2.1 + 2.0 * (2.0 + jr) * (2.1 + 45.0 * 0.135 * 0.135);
        let p3 = 1.6 + 0.08 + 2.0 * (2.0 + jr) * 0.36;
        assert!((p[1] - p1).abs() < 1e-12 && (p[3] - p3).abs() < 1e-12);
    }
}

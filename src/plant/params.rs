//! Physical parameters of the TWIP (the paper's Table 1) and the constants p1..p18 derived from
//! them (Eqs. 15–32).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The physical parameters of the two-wheeled inverted pendulum, Table 1 of the paper.
///
/// `Default` is Table 1. All values are SI. The names are the paper's symbols in snake case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// d: distance between the wheels \[m\]. Table 1: 0.6.
    pub d: f64,
    /// m_B: mass of the pendulum body \[kg\]. Table 1: 45.
    pub m_b: f64,
    /// m_W: mass of one wheel \[kg\]. Table 1: 2.
    pub m_w: f64,
    /// l: distance from the wheel axle to the body's centre of mass \[m\]. Table 1: 0.135.
    pub l: f64,
    /// r: wheel radius \[m\]. Table 1: 0.2032.
    pub r: f64,
    /// I1: body moment of inertia about its roll axis b1 [kg·m²]. Table 1: 1.9.
    pub i1: f64,
    /// I2: body moment of inertia about its pitch axis b2 [kg·m²]. Table 1: 2.1.
    pub i2: f64,
    /// I3: body moment of inertia about its yaw axis b3 [kg·m²]. Table 1: 1.6.
    pub i3: f64,
    /// J: moment of inertia of one wheel about the wheel axis [kg·m²]. Table 1: 0.02.
    pub j: f64,
    /// J_v: moment of inertia of one wheel about the vertical axis [kg·m²]. Table 1: 0.04.
    pub j_v: f64,
    /// g: acceleration due to gravity [m/s²]. Table 1: 9.81.
    pub g: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            d: 0.6,
            m_b: 45.0,
            m_w: 2.0,
            l: 0.135,
            r: 0.2032,
            i1: 1.9,
            i2: 2.1,
            i3: 1.6,
            j: 0.02,
            j_v: 0.04,
            g: 9.81,
        }
    }
}

/// The names of the fields of [`Params`], in declaration order (the scenario file's keys).
pub const PARAM_NAMES: [&str; 11] = [
    "d", "m_b", "m_w", "l", "r", "i1", "i2", "i3", "j", "j_v", "g",
];

/// A set of Table 1 parameters: which of them a variation scales or a Monte-Carlo sample
/// perturbs. Indexed in the order of [`PARAM_NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ParamMask([bool; 11]);

impl ParamMask {
    /// No parameter.
    pub const NONE: ParamMask = ParamMask([false; 11]);
    /// Every parameter, g included.
    pub const ALL: ParamMask = ParamMask([true; 11]);

    /// Every parameter except g: the paper's parameter variation (Table 4), and the default
    /// set of a variation or a Monte-Carlo sweep.
    #[must_use]
    pub fn all_but_g() -> Self {
        let mut m = [true; 11];
        m[PARAM_NAMES.len() - 1] = false;
        ParamMask(m)
    }

    /// The set of the named parameters.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`what` = "parameters") for a name that is not one of
    /// [`PARAM_NAMES`].
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Self> {
        let mut m = [false; 11];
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
    pub fn as_array(self) -> [bool; 11] {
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

    /// A mutable reference to the field called `name` (one of [`PARAM_NAMES`]).
    pub fn get_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "d" => &mut self.d,
            "m_b" => &mut self.m_b,
            "m_w" => &mut self.m_w,
            "l" => &mut self.l,
            "r" => &mut self.r,
            "i1" => &mut self.i1,
            "i2" => &mut self.i2,
            "i3" => &mut self.i3,
            "j" => &mut self.j,
            "j_v" => &mut self.j_v,
            "g" => &mut self.g,
            _ => return None,
        })
    }

    /// Every field as `(name, value)`, in the order of [`PARAM_NAMES`].
    #[must_use]
    pub fn fields(&self) -> [(&'static str, f64); 11] {
        [
            ("d", self.d),
            ("m_b", self.m_b),
            ("m_w", self.m_w),
            ("l", self.l),
            ("r", self.r),
            ("i1", self.i1),
            ("i2", self.i2),
            ("i3", self.i3),
            ("j", self.j),
            ("j_v", self.j_v),
            ("g", self.g),
        ]
    }

    /// The values in the order of [`PARAM_NAMES`].
    #[must_use]
    pub fn to_array(&self) -> [f64; 11] {
        self.fields().map(|(_, v)| v)
    }

    /// Parameters from values in the order of [`PARAM_NAMES`] (not validated).
    #[must_use]
    pub fn from_array(v: [f64; 11]) -> Self {
        let [d, m_b, m_w, l, r, i1, i2, i3, j, j_v, g] = v;
        Params {
            d,
            m_b,
            m_w,
            l,
            r,
            i1,
            i2,
            i3,
            j,
            j_v,
            g,
        }
    }

    /// Checks that every parameter is finite and physical: masses, lengths, radius and
    /// inertias strictly positive, g and J_v non-negative. Reports every bad field at once.
    ///
    /// # Errors
    /// [`Error::InvalidParameters`] listing each offending field with its value.
    pub fn validate(&self) -> Result<()> {
        let mut problems = Vec::new();
        for (name, value) in self.fields() {
            if !value.is_finite() {
                problems.push(format!("{name} = {value:?} is not finite"));
            } else if name == "g" || name == "j_v" {
                // No gravity, or wheels whose inertia about the vertical is left out (as
                // Yamamoto's NXTway-GS model leaves it), are still a plant.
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

//! Physical parameters of the one-link arm, with the paper's values (appendix A).

use std::fmt;

/// Which equations of motion the plant integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelVariant {
    /// The paper's equations: M independent of delta, g1 = 0, diagonal K, g2 of (A.14)-(A.15).
    Paper,
    /// The assumed-modes Lagrangian kept whole: M11 gains delta^T Mw delta, g1 its Coriolis term,
    /// and K keeps its (small) off-diagonal coupling. Conserves energy exactly.
    Full,
}

impl ModelVariant {
    /// The FMI value of the Integer parameter `model` (1 = paper, 2 = full).
    pub fn from_fmi(value: i32) -> Option<Self> {
        match value {
            1 => Some(ModelVariant::Paper),
            2 => Some(ModelVariant::Full),
            _ => None,
        }
    }

    pub fn to_fmi(self) -> i32 {
        match self {
            ModelVariant::Paper => 1,
            ModelVariant::Full => 2,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct ArmParams {
    /// Joint (hub) inertia J_h [kg m2].
    pub j_h: f64,
    /// Beam mass m [kg].
    pub m_beam: f64,
    /// Payload mass M_p [kg].
    pub m_payload: f64,
    /// Payload inertia J_p [kg m2].
    pub j_payload: f64,
    /// Beam length L [m].
    pub l: f64,
    /// Flexural rigidity EI [N m2].
    pub ei: f64,
    /// Mode eigenvalues a_j of (A.1); their number is the number of modes.
    pub a: Vec<f64>,
}

/// Physics beyond the paper's equations. The default (no stiffening, no damping, no gravity)
/// gives the paper's and the full model's equations exactly, bit for bit.
///
/// Kept apart from `ArmParams` (which the FMU state snapshot and the parameter-name table
/// describe) so that adding options changes neither; `ArmDynamics::with_options` takes them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhysicsOptions {
    /// The foreshortening terms of the axial forces (see `matrices`): the centrifugal stiffening
    /// of the rotating beam, -1/2 theta'^2 delta^T Kg delta in the kinetic energy, and with
    /// gravity the weight's, -1/2 g sin theta delta^T Gg delta in the potential.
    pub geometric_stiffening: bool,
    /// Modal damping ratio of each clamped mode, ascending frequency; empty means none, else one
    /// value per assumed mode (see `ArmMatrices::modal_damping`).
    pub zeta: Vec<f64>,
    /// Gravity [m/s2] in the plane of motion, theta measured from the horizontal, positive
    /// upward; 0 is a horizontal plane.
    pub g: f64,
}

impl PhysicsOptions {
    /// The options for an arm of `modes` modes; names the offending option.
    pub fn validate(&self, modes: usize) -> Result<(), ParamError> {
        if !self.zeta.is_empty() && self.zeta.len() != modes {
            return Err(ParamError(format!(
                "zeta has {} entries for {modes} modes: give one per mode or none",
                self.zeta.len()
            )));
        }
        for (j, &z) in self.zeta.iter().enumerate() {
            if !(z.is_finite() && z >= 0.0) {
                return Err(ParamError(format!(
                    "parameter zeta[{}] = {z} must be finite and >= 0",
                    j + 1
                )));
            }
        }
        if !self.g.is_finite() {
            return Err(ParamError(format!(
                "parameter g = {} must be finite",
                self.g
            )));
        }
        Ok(())
    }

    /// Whether any damping ratio is nonzero (all zero is the undamped model, exactly).
    pub fn damped(&self) -> bool {
        self.zeta.iter().any(|&z| z != 0.0)
    }
}

/// A parameter set that cannot describe an arm; names the parameter and the rule it breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError(pub String);

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParamError {}

impl ArmParams {
    /// The paper's arm: section 4 and appendix A.
    pub fn paper() -> Self {
        ArmParams {
            j_h: 2.0,
            m_beam: 0.2,
            m_payload: 0.1,
            j_payload: 0.001,
            l: 1.2,
            ei: 60.0,
            a: vec![1.42, 4.11],
        }
    }

    pub fn modes(&self) -> usize {
        self.a.len()
    }

    /// The parameter of this FMI name (`J_h`, `m_beam`, `m_payload`, `J_payload`, `L`, `EI`,
    /// `a[j]`): the one mapping of names to fields, shared by every FMU that carries the plant.
    pub fn named_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "J_h" => &mut self.j_h,
            "m_beam" => &mut self.m_beam,
            "m_payload" => &mut self.m_payload,
            "J_payload" => &mut self.j_payload,
            "L" => &mut self.l,
            "EI" => &mut self.ei,
            _ => match crate::interface::indexed(name)? {
                ("a", j) => self.a.get_mut(j)?,
                _ => return None,
            },
        })
    }

    /// The range of one parameter on its own, by its FMI name: the check every FMU that carries
    /// the arm applies when the parameter is set (combinations are `validate`'s).
    pub fn check_named(name: &str, v: f64) -> Result<(), ParamError> {
        let (ok, rule) = match name {
            "m_beam" | "L" | "EI" => (v > 0.0, "finite and > 0"),
            "J_h" | "m_payload" | "J_payload" => (v >= 0.0, "finite and >= 0"),
            // (A.1) loses its digits to cancellation beyond a ~ 30 (see `validate`).
            _ if name.starts_with("a[") => (v > 0.0 && v <= 30.0, "in (0, 30]"),
            _ => return Err(ParamError(format!("{name} is not an arm parameter"))),
        };
        if v.is_finite() && ok {
            Ok(())
        } else {
            Err(ParamError(format!("parameter {name} = {v} must be {rule}")))
        }
    }

    /// The FMU-state form of the parameters; `load` reads it back for `modes` modes.
    pub fn save(&self, w: &mut crate::byte_codec::Writer) {
        for v in [
            self.j_h,
            self.m_beam,
            self.m_payload,
            self.j_payload,
            self.l,
            self.ei,
        ] {
            w.f64(v);
        }
        w.f64s(&self.a);
    }

    pub fn load(
        r: &mut crate::byte_codec::Reader,
        modes: usize,
    ) -> Result<Self, crate::byte_codec::ReadError> {
        let mut p = ArmParams::paper();
        for slot in [
            &mut p.j_h,
            &mut p.m_beam,
            &mut p.m_payload,
            &mut p.j_payload,
            &mut p.l,
            &mut p.ei,
        ] {
            *slot = r.f64()?;
        }
        p.a = r.f64s_exact(modes)?;
        // The values an FMU accepted pass these checks; bytes that do not were not made by one.
        let named = [
            ("J_h", p.j_h),
            ("m_beam", p.m_beam),
            ("m_payload", p.m_payload),
        ];
        let more = [("J_payload", p.j_payload), ("L", p.l), ("EI", p.ei)];
        for (name, v) in named.into_iter().chain(more) {
            Self::check_named(name, v).map_err(|e| crate::byte_codec::ReadError(e.0))?;
        }
        for &a in &p.a {
            Self::check_named("a[j]", a).map_err(|e| crate::byte_codec::ReadError(e.0))?;
        }
        Ok(p)
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = [("m_beam", self.m_beam), ("L", self.l), ("EI", self.ei)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamError(format!(
                    "parameter {name} = {v} must be finite and > 0"
                )));
            }
        }
        let non_negative = [
            ("J_h", self.j_h),
            ("m_payload", self.m_payload),
            ("J_payload", self.j_payload),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError(format!(
                    "parameter {name} = {v} must be finite and >= 0"
                )));
            }
        }
        if self.a.is_empty() {
            return Err(ParamError(
                "the arm needs at least one mode eigenvalue a[j]".into(),
            ));
        }
        for (j, &a) in self.a.iter().enumerate() {
            // Beyond a ~ 30 the sinh/cosh terms of (A.1) cancel to round-off in double precision.
            if !(a.is_finite() && a > 0.0 && a <= 30.0) {
                return Err(ParamError(format!(
                    "parameter a[{}] = {a} must lie in (0, 30]",
                    j + 1
                )));
            }
            if self.a[..j].iter().any(|&b| (b - a).abs() <= 1e-9 * a) {
                return Err(ParamError(format!(
                    "parameter a[{}] = {a} repeats an earlier eigenvalue: the modes must be distinct",
                    j + 1
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_parameters_are_valid() {
        ArmParams::paper().validate().unwrap();
    }

    #[test]
    fn each_bad_value_is_named() {
        type Spoil = fn(&mut ArmParams);
        let cases: [(&str, Spoil); 8] = [
            ("m_beam", |p| p.m_beam = 0.0),
            ("L", |p| p.l = -1.0),
            ("EI", |p| p.ei = f64::NAN),
            ("J_h", |p| p.j_h = -0.1),
            ("m_payload", |p| p.m_payload = f64::INFINITY),
            ("J_payload", |p| p.j_payload = -1e-3),
            ("a[2]", |p| p.a[1] = 1.42),
            ("a[1]", |p| p.a[0] = 0.0),
        ];
        for (name, spoil) in cases {
            let mut p = ArmParams::paper();
            spoil(&mut p);
            let err = p.validate().unwrap_err().0;
            assert!(err.contains(name), "{name}: {err}");
        }
    }

    #[test]
    fn single_values_are_checked_by_name() {
        for (name, bad, good) in [
            ("m_beam", 0.0, 0.2),
            ("L", f64::NAN, 1.2),
            ("EI", -1.0, 60.0),
            ("J_h", -1e-9, 0.0),
            ("m_payload", f64::INFINITY, 0.0),
            ("J_payload", -1.0, 0.0),
            ("a[2]", 31.0, 30.0),
        ] {
            let err = ArmParams::check_named(name, bad).unwrap_err().0;
            assert!(err.contains(name), "{err}");
            ArmParams::check_named(name, good).unwrap();
        }
        assert!(ArmParams::check_named("k_p", 1.0).is_err());
    }

    #[test]
    fn bad_options_are_named() {
        PhysicsOptions::default().validate(2).unwrap();
        let ok = PhysicsOptions {
            geometric_stiffening: true,
            zeta: vec![0.0, 0.3],
            g: -9.81,
        };
        ok.validate(2).unwrap();
        assert!(ok.damped() && !PhysicsOptions::default().damped());
        let cases = [
            ("zeta has 1", vec![0.1], 0.0),
            ("zeta[2]", vec![0.1, -0.1], 0.0),
            ("zeta[1]", vec![f64::NAN, 0.1], 0.0),
            ("g", vec![], f64::INFINITY),
        ];
        for (name, zeta, g) in cases {
            let o = PhysicsOptions {
                zeta,
                g,
                ..PhysicsOptions::default()
            };
            let err = o.validate(2).unwrap_err().0;
            assert!(err.contains(name), "{name}: {err}");
        }
    }

    #[test]
    fn zero_joint_inertia_is_allowed() {
        let p = ArmParams {
            j_h: 0.0,
            ..ArmParams::paper()
        };
        p.validate().unwrap();
    }
}

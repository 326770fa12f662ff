//! The assumed mode shapes of the paper's appendix, eq. (A.1).
//!
//! phi_j(xi) = (sin a xi - sinh a xi) - r_j (cos a xi - cosh a xi), r_j = (sin a + sinh a)/(cos a + cosh a),
//! written in the dimensionless coordinate xi = x / L. They are the clamped-free beam functions,
//! evaluated at eigenvalues `a_j` chosen for the payload ratio (the paper's 1.42 and 4.11 rather than the
//! clamped-free 1.875 and 4.694), so they are not orthogonal and their stiffness integrals are not
//! a_j^4 times their mass integrals: every coefficient is integrated, not taken from beam tables.

/// One mode shape phi(xi) with its eigenvalue `a`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    pub a: f64,
    r: f64,
}

impl Mode {
    pub fn new(a: f64) -> Self {
        Mode {
            a,
            r: (a.sin() + a.sinh()) / (a.cos() + a.cosh()),
        }
    }

    /// phi(xi).
    pub fn phi(&self, xi: f64) -> f64 {
        let s = self.a * xi;
        (s.sin() - s.sinh()) - self.r * (s.cos() - s.cosh())
    }

    /// d phi / d xi.
    pub fn dphi(&self, xi: f64) -> f64 {
        let s = self.a * xi;
        self.a * ((s.cos() - s.cosh()) + self.r * (s.sin() + s.sinh()))
    }

    /// d2 phi / d xi2.
    pub fn d2phi(&self, xi: f64) -> f64 {
        let s = self.a * xi;
        self.a * self.a * (-(s.sin() + s.sinh()) + self.r * (s.cos() + s.cosh()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_at_the_hub() {
        for a in [1.42, 4.11, 7.0] {
            let m = Mode::new(a);
            assert!(m.phi(0.0).abs() < 1e-15);
            assert!(m.dphi(0.0).abs() < 1e-15);
        }
    }

    #[test]
    fn derivatives_agree_with_finite_differences() {
        let m = Mode::new(4.11);
        let h = 1e-5;
        for xi in [0.1, 0.5, 0.9] {
            let fd1 = (m.phi(xi + h) - m.phi(xi - h)) / (2.0 * h);
            let fd2 = (m.dphi(xi + h) - m.dphi(xi - h)) / (2.0 * h);
            assert!((fd1 - m.dphi(xi)).abs() < 1e-8, "{fd1} {}", m.dphi(xi));
            assert!((fd2 - m.d2phi(xi)).abs() < 1e-7, "{fd2} {}", m.d2phi(xi));
        }
    }

    #[test]
    fn at_the_clamped_free_eigenvalue_the_free_end_carries_no_moment_or_shear() {
        // 1 + cos a cosh a = 0 at a = 1.8751040687...: phi'' and phi''' vanish at the tip.
        let m = Mode::new(1.875_104_068_711_961);
        assert!(m.d2phi(1.0).abs() < 1e-9, "{}", m.d2phi(1.0));
    }
}

//! Dormand-Prince 5(4) with embedded error control (Hairer, Norsett, Wanner, "Solving ODEs I"),
//! and a cheaper embedded pair for calls whose whole span is far below the step the error allows.
//!
//! The integrator owns its stage buffers, so `advance` never allocates. It always lands exactly
//! on the requested end time: the last internal step is shortened to it, and the end time is
//! assigned, not summed.
//!
//! The cheap pair: when the last error estimate let the step grow to `CHEAP_SPANS` times the span
//! of the call (a co-simulation master exchanging far faster than the dynamics move), the call is
//! first tried as one step of Kutta's third-order rule with the midpoint rule embedded, 3(2): three
//! evaluations instead of Dormand-Prince's seven. Its own error estimate, scaled as Dormand-Prince's,
//! decides: at most 1 and the step is taken, else the call runs Dormand-Prince from the same start
//! and the next call goes back to the cheap pair only once Dormand-Prince's estimate has grown the
//! step to the trigger again. First-same-as-last (Bogacki-Shampine's saving) buys nothing here:
//! every call restarts from f(y0), since the inputs held over the span may have changed.

/// A first-order system y' = f(y); time does not appear (the arm is autonomous over a step,
/// its torque held).
pub trait OdeSystem {
    fn dim(&self) -> usize;
    fn rhs(&self, y: &[f64], dy: &mut [f64]);
}

/// Error-control settings: a step is accepted when the scaled RMS error is at most 1, each
/// component scaled by atol + rtol * max(|y_old|, |y_new|).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub rtol: f64,
    pub atol: f64,
}

impl Tolerance {
    /// The default relative tolerance, also the modelDescription's DefaultExperiment tolerance.
    pub const DEFAULT_RTOL: f64 = 1e-6;
    /// Absolute tolerance relative to rtol: the deflections are of order 1e-4 m, so a pure
    /// relative test near their zero crossings needs this floor.
    pub const ATOL_PER_RTOL: f64 = 1e-4;

    pub fn from_rtol(rtol: f64) -> Self {
        Tolerance {
            rtol,
            atol: rtol * Self::ATOL_PER_RTOL,
        }
    }
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance::from_rtol(Self::DEFAULT_RTOL)
    }
}

/// Why `advance` stopped short of the end time; the state is the last accepted one, at `reached`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepFailure {
    /// The step size fell below round-off of the time: the error cannot be controlled.
    StepSizeUnderflow { reached: f64 },
    /// The right-hand side produced NaN or infinity at every step size tried.
    NonFinite { reached: f64 },
    /// More internal steps than the budget for one call.
    TooManySteps { reached: f64 },
}

impl StepFailure {
    pub fn reached(&self) -> f64 {
        match *self {
            StepFailure::StepSizeUnderflow { reached }
            | StepFailure::NonFinite { reached }
            | StepFailure::TooManySteps { reached } => reached,
        }
    }
}

impl std::fmt::Display for StepFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepFailure::StepSizeUnderflow { reached } => {
                write!(
                    f,
                    "step size underflow at t = {reached}: the tolerance cannot be met"
                )
            }
            StepFailure::NonFinite { reached } => {
                write!(
                    f,
                    "the equations gave a non-finite derivative at t = {reached}"
                )
            }
            StepFailure::TooManySteps { reached } => write!(
                f,
                "more than {} internal steps in one communication step, stopped at t = {reached}",
                Dopri5::MAX_STEPS
            ),
        }
    }
}

// Dormand-Prince coefficients.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients: fifth-order minus fourth-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Errors at or below which an accepted step's growth factor 0.9 err^(-1/5) (Dormand-Prince)
/// or 0.9 err^(-1/3) (the cheap pair) is at its cap of 5, so the root is not taken: a little
/// under (0.9 / 5)^5 = 1.889568e-4 and (0.9 / 5)^3 = 5.832e-3, far enough for rounding not to
/// matter (the factor there is above 5.005), so the factor is the same bits as the root's.
/// Most steps far below the step the tolerance allows are there.
const GROWTH_CAPPED: f64 = 1.88e-4;
const CHEAP_GROWTH_CAPPED: f64 = 5.8e-3;

/// The cheap pair is tried when the proposed step is at least this many spans of the call: the
/// largest growth one accepted step allows, reached by Dormand-Prince only with an error estimate
/// below 1.9e-4 of the tolerance.
pub const CHEAP_SPANS: f64 = 5.0;
/// After the cheap pair failed, the proposal is held below the trigger (and at or above the span,
/// so the next step of a call of the same span is the one Dormand-Prince would take anyway).
const CHEAP_HOLD_SPANS: f64 = 4.0;

#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5 {
    k: [Vec<f64>; 7],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    /// Proposed size of the next internal step; carried across calls (and in FMU state).
    pub h_next: f64,
    /// Counters since construction, for diagnostics and benchmarks: Dormand-Prince trial steps
    /// accepted and rejected, steps of the cheap pair accepted and rejected, and evaluations of
    /// the right-hand side by both.
    pub accepted: u64,
    pub rejected: u64,
    pub cheap_accepted: u64,
    pub cheap_rejected: u64,
    pub evaluations: u64,
    /// Whether the cheap pair may be tried (on by default; off, Dormand-Prince takes every step,
    /// the comparison the benchmarks and tests measure it against).
    pub cheap_pair: bool,
}

impl Dopri5 {
    pub const MAX_STEPS: u64 = 1_000_000;

    pub fn new(dim: usize) -> Self {
        Dopri5 {
            k: std::array::from_fn(|_| vec![0.0; dim]),
            y_stage: vec![0.0; dim],
            y_new: vec![0.0; dim],
            h_next: 0.0,
            accepted: 0,
            rejected: 0,
            cheap_accepted: 0,
            cheap_rejected: 0,
            evaluations: 0,
            cheap_pair: true,
        }
    }

    /// Integrates `y` from `t0` to `t1` (t1 > t0). On failure `y` holds the last accepted state.
    pub fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &S,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        tol: Tolerance,
    ) -> Result<(), StepFailure> {
        self.advance_observed(sys, y, t0, t1, tol, &mut |_| {})
    }

    /// `advance`, calling `accepted(t)` after each accepted internal step, with `y` then the
    /// state at its end t (t1 exactly for the last). It only observes: the same operations in
    /// the same order as `advance`, so the same bits.
    pub fn advance_observed<S: OdeSystem + ?Sized, A: FnMut(f64)>(
        &mut self,
        sys: &S,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        tol: Tolerance,
        accepted: &mut A,
    ) -> Result<(), StepFailure> {
        // The two-mode arm's six states get a copy with the length known at compile time: the
        // same operations in the same order (so the same bits), unrolled.
        match y.len() {
            6 => self.advance_n(6, sys, y, t0, t1, tol, accepted),
            n => self.advance_n(n, sys, y, t0, t1, tol, accepted),
        }
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn advance_n<S: OdeSystem + ?Sized, A: FnMut(f64)>(
        &mut self,
        n: usize,
        sys: &S,
        y: &mut [f64],
        t0: f64,
        t1: f64,
        tol: Tolerance,
        accepted: &mut A,
    ) -> Result<(), StepFailure> {
        let y = &mut y[..n];
        let span = t1 - t0;
        let mut h = if self.h_next > 0.0 {
            self.h_next.min(span)
        } else {
            span.min(1e-3)
        };
        let mut t = t0;
        sys.rhs(y, &mut self.k[0]);
        self.evaluations += 1;
        if !all_finite(&self.k[0][..n]) {
            return Err(StepFailure::NonFinite { reached: t });
        }
        // The margin: a proposal of exactly CHEAP_SPANS spans must trigger though the next span,
        // a difference of communication points, differs from this one in its last bits.
        let tried_cheap = self.cheap_pair && self.h_next >= CHEAP_SPANS * span * (1.0 - 1e-9);
        if tried_cheap {
            let err = self.try_cheap_step(n, sys, y, span, tol);
            if err <= 1.0 {
                y.copy_from_slice(&self.y_new[..n]);
                self.cheap_accepted += 1;
                // err^(-1/3) by cbrt: a third of powf's cost, which would be a tenth of the step.
                let grow = if err <= CHEAP_GROWTH_CAPPED {
                    5.0
                } else {
                    (0.9 / err.cbrt()).clamp(0.2, 5.0)
                };
                self.h_next = span * grow;
                accepted(t1);
                return Ok(());
            }
            self.cheap_rejected += 1;
        }
        let mut steps = 0u64;
        loop {
            let remaining = t1 - t;
            let planned = h;
            // Land on t1: take the rest when it is within a hair of h, never a sliver step after.
            let last = h >= remaining * (1.0 - 1e-12);
            if last {
                h = remaining;
            }
            let err = self.try_step(n, sys, y, h, tol);
            steps += 1;
            if err <= 1.0 {
                y.copy_from_slice(&self.y_new[..n]);
                self.k.swap(0, 6); // first same as last
                self.accepted += 1;
                let grow = if err <= GROWTH_CAPPED {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                let proposal = h * grow;
                if last {
                    // A landing step shortened to t1 says little about the step the error allows.
                    self.h_next = if grow >= 1.0 {
                        proposal.max(planned)
                    } else {
                        proposal
                    };
                    if tried_cheap {
                        self.h_next = self.h_next.min(CHEAP_HOLD_SPANS * span);
                    }
                    accepted(t1);
                    return Ok(());
                }
                t += h;
                accepted(t);
                h = proposal;
            } else {
                self.rejected += 1;
                let shrink = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 1.0)
                } else {
                    0.1
                };
                h *= shrink;
                if h <= 1e-14 * t.abs().max(span).max(1e-300) {
                    self.h_next = 0.0;
                    return Err(if err.is_finite() {
                        StepFailure::StepSizeUnderflow { reached: t }
                    } else {
                        StepFailure::NonFinite { reached: t }
                    });
                }
            }
            if steps >= Self::MAX_STEPS {
                return Err(StepFailure::TooManySteps { reached: t });
            }
        }
    }

    /// One trial step of size h from y (k[0] = f(y) already); fills y_new and k[6] = f(y_new)
    /// and returns the scaled error (infinite when anything is not finite).
    ///
    /// The stage sums are written out stage by stage (as in Hairer's DOPRI5), each a zip over
    /// equal-length slices so that the loops carry no bounds checks.
    #[inline(always)]
    fn try_step<S: OdeSystem + ?Sized>(
        &mut self,
        n: usize,
        sys: &S,
        y: &[f64],
        h: f64,
        tol: Tolerance,
    ) -> f64 {
        let y = &y[..n];
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let ys = &mut self.y_stage[..n];
        let (k1, k2, k3, k4, k5, k6) = (
            &k1[..n],
            &mut k2[..n],
            &mut k3[..n],
            &mut k4[..n],
            &mut k5[..n],
            &mut k6[..n],
        );
        let k7 = &mut k7[..n];
        for ((s, &yi), &a) in ys.iter_mut().zip(y).zip(k1.iter()) {
            *s = yi + h * (A21 * a);
        }
        sys.rhs(ys, k2);
        for (((s, &yi), &a), &b) in ys.iter_mut().zip(y).zip(k1.iter()).zip(k2.iter()) {
            *s = yi + h * (A31 * a + A32 * b);
        }
        sys.rhs(ys, k3);
        for ((((s, &yi), &a), &b), &c) in ys
            .iter_mut()
            .zip(y)
            .zip(k1.iter())
            .zip(k2.iter())
            .zip(k3.iter())
        {
            *s = yi + h * (A41 * a + A42 * b + A43 * c);
        }
        sys.rhs(ys, k4);
        for (((((s, &yi), &a), &b), &c), &d) in ys
            .iter_mut()
            .zip(y)
            .zip(k1.iter())
            .zip(k2.iter())
            .zip(k3.iter())
            .zip(k4.iter())
        {
            *s = yi + h * (A51 * a + A52 * b + A53 * c + A54 * d);
        }
        sys.rhs(ys, k5);
        for ((((((s, &yi), &a), &b), &c), &d), &e) in ys
            .iter_mut()
            .zip(y)
            .zip(k1.iter())
            .zip(k2.iter())
            .zip(k3.iter())
            .zip(k4.iter())
            .zip(k5.iter())
        {
            *s = yi + h * (A61 * a + A62 * b + A63 * c + A64 * d + A65 * e);
        }
        sys.rhs(ys, k6);
        let y_new = &mut self.y_new[..n];
        for ((((((s, &yi), &a), &c), &d), &e), &f) in y_new
            .iter_mut()
            .zip(y)
            .zip(k1.iter())
            .zip(k3.iter())
            .zip(k4.iter())
            .zip(k5.iter())
            .zip(k6.iter())
        {
            *s = yi + h * (A71 * a + A73 * c + A74 * d + A75 * e + A76 * f);
        }
        sys.rhs(y_new, k7);
        self.evaluations += 6;
        let mut sum = 0.0;
        let mut finite = true;
        for i in 0..n {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let scale = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
            sum += (e / scale) * (e / scale);
            finite &= y_new[i].is_finite() & k7[i].is_finite();
        }
        let err = (sum / n as f64).sqrt();
        if err.is_finite() && finite {
            err
        } else {
            f64::INFINITY
        }
    }
}

impl Dopri5 {
    /// One step of size h of Kutta's third-order rule, the midpoint rule embedded, from y (k[0] =
    /// f(y) already): fills y_new with the third-order solution and returns the scaled RMS
    /// difference of the two (infinite when anything is not finite). Stages k[1], k[2].
    #[inline(always)]
    fn try_cheap_step<S: OdeSystem + ?Sized>(
        &mut self,
        n: usize,
        sys: &S,
        y: &[f64],
        h: f64,
        tol: Tolerance,
    ) -> f64 {
        let y = &y[..n];
        let [k1, k2, k3, ..] = &mut self.k;
        let (k1, k2, k3) = (&k1[..n], &mut k2[..n], &mut k3[..n]);
        let ys = &mut self.y_stage[..n];
        for ((s, &yi), &a) in ys.iter_mut().zip(y).zip(k1.iter()) {
            *s = yi + h * (0.5 * a);
        }
        sys.rhs(ys, k2);
        for (((s, &yi), &a), &b) in ys.iter_mut().zip(y).zip(k1.iter()).zip(k2.iter()) {
            *s = yi + h * (2.0 * b - a);
        }
        sys.rhs(ys, k3);
        self.evaluations += 2;
        let y_new = &mut self.y_new[..n];
        let mut sum = 0.0;
        let mut finite = true;
        for i in 0..n {
            let (a, b, c) = (k1[i], k2[i], k3[i]);
            // Third order: (k1 + 4 k2 + k3) / 6; the midpoint rule: k2.
            y_new[i] = y[i] + h * ((a + 4.0 * b + c) * (1.0 / 6.0));
            let e = h * ((a - 2.0 * b + c) * (1.0 / 6.0));
            let scale = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
            sum += (e / scale) * (e / scale);
            finite &= y_new[i].is_finite() & c.is_finite();
        }
        let err = (sum / n as f64).sqrt();
        if err.is_finite() && finite {
            err
        } else {
            f64::INFINITY
        }
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Up to the caps the roots' growth factors are 5.0 exactly, so skipping them changes no
    /// bit; just above they are not capped at all, so the caps are not far below the bound.
    #[test]
    fn the_growth_caps_lie_where_the_roots_give_five() {
        let mut err = GROWTH_CAPPED;
        while err > 1e-300 {
            assert_eq!((0.9 * err.powf(-0.2)).clamp(0.2, 5.0), 5.0, "err = {err:e}");
            assert_eq!((0.9 / err.cbrt()).clamp(0.2, 5.0), 5.0, "err = {err:e}");
            err *= 0.97;
        }
        let mut err = CHEAP_GROWTH_CAPPED;
        while err > GROWTH_CAPPED {
            assert_eq!((0.9 / err.cbrt()).clamp(0.2, 5.0), 5.0, "err = {err:e}");
            err *= 0.999;
        }
        assert!(0.9 * (GROWTH_CAPPED * 1.01).powf(-0.2) < 5.0);
        assert!(0.9 / (CHEAP_GROWTH_CAPPED * 1.01).cbrt() < 5.0);
    }

    /// y'' = -w^2 y as a first-order system.
    struct Oscillator(f64);
    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -self.0 * self.0 * y[0];
        }
    }

    #[test]
    fn matches_the_analytic_oscillation() {
        let w = 26.4;
        let mut solver = Dopri5::new(2);
        let mut y = [1.0, 0.0];
        let tol = Tolerance::from_rtol(1e-10);
        let mut t = 0.0;
        for i in 1..=1000 {
            let t1 = i as f64 * 1e-3;
            solver.advance(&Oscillator(w), &mut y, t, t1, tol).unwrap();
            t = t1;
        }
        assert!((y[0] - (w * 1.0f64).cos()).abs() < 1e-8, "{}", y[0]);
        assert!((y[1] + w * (w * 1.0f64).sin()).abs() < 1e-6, "{}", y[1]);
    }

    #[test]
    fn error_falls_with_the_tolerance() {
        let w = 10.0;
        let errs: Vec<f64> = [1e-4, 1e-6, 1e-8]
            .iter()
            .map(|&rtol| {
                let mut solver = Dopri5::new(2);
                let mut y = [1.0, 0.0];
                solver
                    .advance(&Oscillator(w), &mut y, 0.0, 2.0, Tolerance::from_rtol(rtol))
                    .unwrap();
                (y[0] - (w * 2.0f64).cos()).abs()
            })
            .collect();
        assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
        assert!(errs[2] < 1e-6, "{errs:?}");
    }

    /// Fifth order: at a fixed step (tolerance loose enough to never reject), halving h divides
    /// the error by about 32.
    #[test]
    fn converges_with_order_five() {
        let err_at = |steps: usize| {
            let mut solver = Dopri5::new(2);
            let mut y = [1.0, 0.0];
            let h = 1.0 / steps as f64;
            for i in 0..steps {
                solver.h_next = h;
                let loose = Tolerance {
                    rtol: 1e3,
                    atol: 1e3,
                };
                solver
                    .advance(
                        &Oscillator(3.0),
                        &mut y,
                        i as f64 * h,
                        (i + 1) as f64 * h,
                        loose,
                    )
                    .unwrap();
            }
            (y[0] - 3.0f64.cos()).abs()
        };
        let ratio = err_at(50) / err_at(100);
        assert!(
            (ratio.log2() - 5.0).abs() < 0.3,
            "observed order {}",
            ratio.log2()
        );
    }

    struct Blowup;
    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[0] * y[0];
        }
    }

    #[test]
    fn a_finite_time_blowup_stops_with_the_state_finite() {
        // y' = y^2, y(0) = 1 blows up at t = 1.
        let mut solver = Dopri5::new(1);
        let mut y = [1.0];
        let err = solver
            .advance(&Blowup, &mut y, 0.0, 2.0, Tolerance::default())
            .unwrap_err();
        assert!((err.reached() - 1.0).abs() < 1e-3, "{err:?}");
        assert!(y[0].is_finite());
    }

    #[test]
    fn lands_exactly_on_the_end_time_after_a_million_steps() {
        let mut solver = Dopri5::new(2);
        let mut y = [1.0, 0.0];
        let h = 1e-6;
        let t0 = 0.0;
        for i in 0..1_000_000u64 {
            let tc = t0 + i as f64 * h;
            solver
                .advance(
                    &Oscillator(1.0),
                    &mut y,
                    tc,
                    t0 + (i + 1) as f64 * h,
                    Tolerance::default(),
                )
                .unwrap();
        }
        assert!((y[0] - 1.0f64.cos()).abs() < 1e-9, "{}", y[0]);
    }
}

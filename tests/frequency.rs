//! The exact frequencies of the paper's arm through the public API, pinned to the digits the
//! convergence study quotes (cross-checked in `arm::frequency` against a finite-element model),
//! and the two-mode model's headline errors that study states.

use flexarm_fmu::arm::frequency::{
    clamped_free_roots, exact_clamped_frequencies, exact_free_frequencies, payload_eigenvalues,
};
use flexarm_fmu::arm::{ArmMatrices, ArmParams};

fn near(got: &[f64], want: &[f64], tol: f64) -> bool {
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() < tol)
}

#[test]
fn the_papers_arm_has_these_exact_frequencies() {
    let paper = ArmParams::paper();
    let free = exact_free_frequencies(&paper, 3);
    assert!(
        near(&free, &[27.9483, 205.1219, 537.1716], 1e-4),
        "{free:?}"
    );
    let hub0 = exact_free_frequencies(
        &ArmParams {
            j_h: 0.0,
            ..paper.clone()
        },
        3,
    );
    assert!(
        near(&hub0, &[141.4765, 447.2410, 850.6365], 1e-4),
        "{hub0:?}"
    );
    // Held hub: below the free ones, index by index.
    let held = exact_clamped_frequencies(&paper, 3);
    assert!(held.iter().zip(&free).all(|(h, f)| h < f), "{held:?}");
    // (A.1)'s eigenvalues for the paper's payload ratio, with and without its tip inertia.
    assert!(near(
        &clamped_free_roots(0.5, 0.0, 2),
        &[1.419_964, 4.111_133],
        1e-6
    ));
    assert!(near(
        &payload_eigenvalues(&paper, 2),
        &[1.416_419, 3.943_589],
        1e-6
    ));
}

#[test]
fn two_modes_miss_the_second_frequency_of_the_free_hub() {
    // The study's statement: at J_h = 0 the paper's two-mode model puts its second frequency
    // some 65 % above the arm's (between the arm's second and third); at J_h = 2 within 1 %.
    for (j_h, low, high) in [(0.0, 0.6, 0.7), (2.0, 0.0, 0.01)] {
        let p = ArmParams {
            j_h,
            ..ArmParams::paper()
        };
        let exact = exact_free_frequencies(&p, 3);
        for diagonal in [false, true] {
            let w = ArmMatrices::new(&p).free_frequencies(diagonal);
            let e1 = w[1] / exact[0] - 1.0;
            let e2 = w[2] / exact[1] - 1.0;
            assert!(e1 > 0.0 && e1 < 3e-3, "J_h {j_h}: {e1}");
            assert!(e2 > low && e2 < high, "J_h {j_h}: {e2}");
            assert!(
                w[2] > exact[1] && w[2] < exact[2],
                "J_h {j_h}: {w:?} {exact:?}"
            );
        }
    }
}

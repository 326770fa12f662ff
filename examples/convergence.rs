//! The convergence study: the first three natural frequencies of the free-hub arm from
//! the assumed-modes model with N = 1..8 modes, against the exact frequency equation
//! (`arm::frequency`), at the paper's J_h = 2 and at J_h = 0.
//!
//! Usage: cargo run --release --example convergence -- OUT_DIR
//! writes OUT_DIR/convergence.md and OUT_DIR/convergence.json.

use flexarm_fmu::arm::frequency::{clamped_free_roots, exact_free_frequencies};
use flexarm_fmu::arm::{ArmMatrices, ArmParams};
use std::fmt::Write as _;
use std::path::PathBuf;

const FREQS: usize = 3;
const MAX_MODES: usize = 8;

/// One model's first three nonzero free frequencies (fewer when N < 3), full and diagonal K.
struct Row {
    n: usize,
    a: Vec<f64>,
    full: Vec<f64>,
    diagonal: Vec<f64>,
}

fn row(p: &ArmParams, a: Vec<f64>) -> Row {
    let q = ArmParams { a, ..p.clone() };
    q.validate().expect("valid study parameters");
    let m = ArmMatrices::new(&q);
    let take = |w: Vec<f64>| w.into_iter().skip(1).take(FREQS).collect::<Vec<_>>();
    Row {
        n: q.a.len(),
        full: take(m.free_frequencies(false)),
        diagonal: take(m.free_frequencies(true)),
        a: q.a,
    }
}

struct Case {
    title: &'static str,
    params: ArmParams,
    exact: Vec<f64>,
    rows: Vec<Row>,
    paper_row: Row,
}

fn case(title: &'static str, params: ArmParams, eta_in_roots: bool) -> Case {
    let mu = params.m_payload / params.m_beam;
    let eta = if eta_in_roots {
        params.j_payload / (params.m_beam * params.l * params.l)
    } else {
        0.0
    };
    let roots = clamped_free_roots(mu, eta, MAX_MODES);
    let rows = (1..=MAX_MODES)
        .map(|n| row(&params, roots[..n].to_vec()))
        .collect();
    Case {
        title,
        exact: exact_free_frequencies(&params, FREQS),
        paper_row: row(&params, vec![1.42, 4.11]),
        params,
        rows,
    }
}

fn rel(w: f64, exact: f64) -> f64 {
    w / exact - 1.0
}

fn cell(w: Option<&f64>, exact: f64) -> String {
    match w {
        Some(&w) => format!("{w:.4} ({:+.2e})", rel(w, exact)),
        None => "-".into(),
    }
}

fn markdown_table(out: &mut String, c: &Case) {
    let p = &c.params;
    let _ = writeln!(
        out,
        "\n### {}\n\nJ_h = {} kg m2, m_beam = {} kg, M_p = {} kg, J_p = {} kg m2, L = {} m, EI = {} N m2.\n",
        c.title, p.j_h, p.m_beam, p.m_payload, p.j_payload, p.l, p.ei
    );
    let _ = writeln!(
        out,
        "Exact (frequency equation): omega_1 = {:.4}, omega_2 = {:.4}, omega_3 = {:.4} rad/s.\n",
        c.exact[0], c.exact[1], c.exact[2]
    );
    let _ = writeln!(
        out,
        "| N | a_N | omega_1 full K (rel. err.) | omega_2 full K | omega_3 full K | omega_1 diagonal K | omega_2 diagonal K | omega_3 diagonal K |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    let mut line = |label: String, a: String, r: &Row| {
        let mut s = format!("| {label} | {a} |");
        for w in [&r.full, &r.diagonal] {
            for i in 0..FREQS {
                let _ = write!(s, " {} |", cell(w.get(i), c.exact[i]));
            }
        }
        let _ = writeln!(out, "{s}");
    };
    for r in &c.rows {
        line(r.n.to_string(), format!("{:.6}", r.a[r.n - 1]), r);
    }
    line("2 (paper a)".into(), "1.42, 4.11".into(), &c.paper_row);
}

fn json_row(r: &Row) -> String {
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.12e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "{{\"n\": {}, \"a\": [{}], \"full\": [{}], \"diagonal\": [{}]}}",
        r.n,
        list(&r.a),
        list(&r.full),
        list(&r.diagonal)
    )
}

fn json_case(c: &Case) -> String {
    let p = &c.params;
    let rows: Vec<String> = c.rows.iter().map(json_row).collect();
    format!(
        "{{\"title\": \"{}\", \"params\": {{\"J_h\": {}, \"m_beam\": {}, \"m_payload\": {}, \"J_payload\": {}, \"L\": {}, \"EI\": {}}}, \"exact\": [{}], \"rows\": [\n    {}\n  ], \"paper_a\": {}}}",
        c.title,
        p.j_h,
        p.m_beam,
        p.m_payload,
        p.j_payload,
        p.l,
        p.ei,
        c.exact
            .iter()
            .map(|x| format!("{x:.12e}"))
            .collect::<Vec<_>>()
            .join(", "),
        rows.join(",\n    "),
        json_row(&c.paper_row)
    )
}

fn main() {
    let out_dir = PathBuf::from(std::env::args().nth(1).expect("usage: convergence OUT_DIR"));
    std::fs::create_dir_all(&out_dir).expect("create OUT_DIR");
    let paper = ArmParams::paper();
    let cases = [
        case("J_h = 2 (the paper's arm)", paper.clone(), false),
        case(
            "J_h = 0 (the paper's J_h = 0 case)",
            ArmParams {
                j_h: 0.0,
                ..paper.clone()
            },
            false,
        ),
        case(
            "J_h = 2, without the payload's inertia (J_p = 0)",
            ArmParams {
                j_payload: 0.0,
                ..paper.clone()
            },
            false,
        ),
        case(
            "J_h = 0, without the payload's inertia (J_p = 0)",
            ArmParams {
                j_h: 0.0,
                j_payload: 0.0,
                ..paper.clone()
            },
            false,
        ),
        case(
            "J_h = 2, a_j from the roots with the tip inertia (eta = J_p / (m L^2))",
            paper.clone(),
            true,
        ),
        case(
            "J_h = 0, a_j from the roots with the tip inertia (eta = J_p / (m L^2))",
            ArmParams {
                j_h: 0.0,
                ..paper.clone()
            },
            true,
        ),
    ];
    let mut md = findings(&cases);
    for c in &cases {
        markdown_table(&mut md, c);
    }
    let json = format!(
        "{{\"cases\": [\n  {}\n]}}\n",
        cases
            .iter()
            .map(json_case)
            .collect::<Vec<_>>()
            .join(",\n  ")
    );
    std::fs::write(out_dir.join("convergence.md"), md).expect("write convergence.md");
    std::fs::write(out_dir.join("convergence.json"), json).expect("write convergence.json");
    println!("wrote {}/convergence.{{md,json}}", out_dir.display());
}

/// Relative error of frequency i (0-based) of the N-mode model, full K; None if N <= i.
fn err(c: &Case, n: usize, i: usize) -> Option<f64> {
    c.rows[n - 1].full.get(i).map(|&w| rel(w, c.exact[i]))
}

/// How many modes frequency i needs to be within `tol`, as text.
fn modes_needed(c: &Case, i: usize, tol: f64) -> String {
    (1..=MAX_MODES)
        .find(|&n| err(c, n, i).is_some_and(|e| e < tol))
        .map_or(
            format!(
                "not even at N = {MAX_MODES} ({} there)",
                pct(err(c, MAX_MODES, i))
            ),
            |n| format!("from N = {n}"),
        )
}

fn pct(e: Option<f64>) -> String {
    match e {
        None => "-".into(),
        Some(e) if e.abs() < 1e-4 => format!("{e:+.1e} (relative)"),
        Some(e) => format!("{:+.3} %", 100.0 * e),
    }
}

/// Relative error of frequency i of the N-mode model with the paper's diagonal K.
fn err_diag(c: &Case, n: usize, i: usize) -> Option<f64> {
    c.rows[n - 1].diagonal.get(i).map(|&w| rel(w, c.exact[i]))
}

/// The prose of convergence.md, every number taken from the cases computed.
fn findings(cases: &[Case]) -> String {
    let (paper2, paper0, nojp2, nojp0, eta2, eta0) = (
        &cases[0], &cases[1], &cases[2], &cases[3], &cases[4], &cases[5],
    );
    let a = &paper2.rows[MAX_MODES - 1].a;
    let max_diag = cases[..4]
        .iter()
        .flat_map(|c| c.rows.iter())
        .flat_map(|r| {
            r.full
                .iter()
                .zip(&r.diagonal)
                .map(|(f, d)| (d / f - 1.0).abs())
        })
        .fold(0.0, f64::max);
    let paper_diag = cases
        .iter()
        .flat_map(|c| c.paper_row.full.iter().zip(&c.paper_row.diagonal))
        .map(|(f, d)| (d / f - 1.0).abs())
        .fold(0.0, f64::max);
    let w2 = |c: &Case| c.rows[1].full[1];
    let eta = paper2.params.j_payload / (paper2.params.m_beam * paper2.params.l.powi(2));
    let mut s = String::new();
    let _ = writeln!(s, "# Convergence of the assumed-modes arm\n");
    let _ = writeln!(
        s,
        "Generated by `cargo run --release --example convergence -- OUT_DIR`.\n\n\
         **Exact**: the roots of the frequency equation of the continuous arm (`arm::frequency`: \
         Euler-Bernoulli beam clamped to a hub of inertia J_h that turns freely, tip mass M_p and \
         tip inertia J_p), tested against the textbook roots (clamped-free 1.8751, 4.6941, \
         7.8548; pinned-free 3.9266, 7.0686), fixed-tip limits and a 120-element finite-element \
         model (agreement 1e-7).\n\n\
         **Model**: `ArmMatrices::free_frequencies` with N assumed modes (A.1), hub free, \
         rigid-body mode left out, full K and the paper's diagonal K. Unless a table says \
         otherwise the a_j are the first N roots of the clamped-free equation for the paper's \
         payload ratio mu = M_p/m = 0.5 without tip inertia, as the paper's 1.42 and 4.11: \
         computed {}. Relative errors in parentheses. The energies of the model are exactly \
         those of the continuous arm and the shape spaces are nested, so every full-K value is \
         a Rayleigh-Ritz upper bound falling with N (tested in `arm::frequency`). The 16 x 8 \
         Gauss rule of `matrices` is exact to 1e-15 at a_8 = {:.4}; (A.1) itself loses \
         ~1e-8 to the cancellation of sinh - r cosh there, far below every error shown.\n",
        a.iter()
            .map(|x| format!("{x:.6}"))
            .collect::<Vec<_>>()
            .join(", "),
        a[MAX_MODES - 1]
    );
    let _ = writeln!(s, "## Findings\n");
    let _ = writeln!(
        s,
        "1. **Full or diagonal K makes no difference** with a_j from the roots without tip \
         inertia (at exact roots (A.1)'s shapes are K-orthogonal, whatever J_p): largest \
         relative difference {max_diag:.1e} over the first four tables. With the paper's rounded \
         1.42, 4.11 it is {paper_diag:.1e}. Everything in 2-4 holds for both. (Not so with a_j \
         that include the tip inertia: item 5.)\n"
    );
    let _ = writeln!(
        s,
        "2. **J_h = 2 (the paper's arm)**: the first frequency is right with any N \
         (two modes: {}). The second is {} high with two modes and converges slowly ({} at \
         N = 8); the third is {} at N = 8. The cause is the payload's inertia J_p = {} kg m2 \
         (eta = J_p/(m L^2) = {eta:.5}): every (A.1) shape has phi''(1) = 0 (r_j is chosen for \
         a moment-free tip) while the exact modes carry the moment J_p omega^2 Y'(1) at the tip, \
         large for the higher modes; a boundary layer of width ~1/a_N is all the shapes can do, \
         and the error falls only like 1/N. Without J_p (third table) two modes give both \
         frequencies to {} and {}.\n",
        pct(err(paper2, 2, 0)),
        pct(err(paper2, 2, 1)),
        pct(err(paper2, 8, 1)),
        pct(err(paper2, 8, 2)),
        paper2.params.j_payload,
        pct(err(nojp2, 2, 0)),
        pct(err(nojp2, 2, 1)),
    );
    let _ = writeln!(
        s,
        "3. **J_h = 0**: the first frequency is {} high with two modes ({:.2} against \
         {:.2} rad/s). The second is not represented: two modes give {:.1} rad/s where the arm \
         has {:.1} ({}), the model's second falling between the arm's second and third \
         ({:.1} rad/s). The second frequency is within 5 % {}; within 1 %: {}. \
         Without J_p the two-mode second is still {} high (fourth table) and is within 1 % {}: \
         most of the two-mode error is the free hub's. With J_h = 0 the hub carries no moment \
         (Y''(0) = 0), while every clamped shape has a root moment; one flexible shape besides \
         the first is not enough to cancel it and form the second mode.\n",
        pct(err(paper0, 2, 0)),
        paper0.rows[1].full[0],
        paper0.exact[0],
        w2(paper0),
        paper0.exact[1],
        pct(err(paper0, 2, 1)),
        paper0.exact[2],
        modes_needed(paper0, 1, 0.05),
        modes_needed(paper0, 1, 0.01),
        pct(err(nojp0, 2, 1)),
        modes_needed(nojp0, 1, 0.01),
    );
    let _ = writeln!(
        s,
        "4. **What this means for the paper's J_h = 0 case.** The slow part (rigid motion and \
         the first flexible mode, 0.2 %) is trustworthy. The composite law's fast design and \
         the study's fast pole at ~3e5 rad/s rest on the two-mode model's second mode, which \
         at J_h = 0 is a property of the truncation, not of the beam: its frequency is {:.0} % \
         high (omega^2, the fast subsystem's stiffness-to-inertia ratio, {:.2} times the arm's), \
         nearer the arm's third mode ({:.0} rad/s) than its second. \
         Reproducing the paper's fast pole checks our code against the paper, not the physics; \
         a statement about the fast dynamics of the real arm at J_h = 0 needs more modes (5 % on \
         the second frequency {}). \
         At J_h = 2 the two-mode model's first two frequencies are within {} of the arm's, \
         so there the paper's two modes do represent the arm's first two modes.\n",
        100.0 * err(paper0, 2, 1).unwrap_or(f64::NAN),
        (w2(paper0) / paper0.exact[1]).powi(2),
        paper0.exact[2],
        modes_needed(paper0, 1, 0.05),
        pct(err(paper2, 2, 1)),
    );
    let _ = writeln!(
        s,
        "5. **Tip inertia in the a_j** (last two tables): taking a_j from the roots with \
         eta = {eta:.5} helps the full-K model only a little, because (A.1) stays the \
         moment-free family whatever a_j are: J_h = 2, N = 8: second {} (against {}), third {} \
         (against {}); J_h = 0, N = 8: second {} (against {}). And it breaks the paper's \
         diagonal K: those shapes are not K-orthogonal, and dropping the coupling puts the \
         frequencies BELOW the exact ones (no longer a Rayleigh-Ritz bound), by growing amounts \
         as N grows: J_h = 2, N = 8: first {}, second {}; J_h = 0, N = 8: second {}. For \
         `mode_shapes = payload` this means: compute the a_j of (A.1) with eta = 0 (tip mass \
         only), the only a_j for which (A.1) is the held-hub arm's eigenfunctions (exactly so \
         when J_p = 0) and for which `model = paper` and `model = full` agree; shapes that \
         converge fast with J_p > 0 need r_j from the tip-moment condition, a different shape \
         family than (A.1).\n",
        pct(err(eta2, 8, 1)),
        pct(err(paper2, 8, 1)),
        pct(err(eta2, 8, 2)),
        pct(err(paper2, 8, 2)),
        pct(err(eta0, 8, 1)),
        pct(err(paper0, 8, 1)),
        pct(err_diag(eta2, 8, 0)),
        pct(err_diag(eta2, 8, 1)),
        pct(err_diag(eta0, 8, 1)),
    );
    s
}

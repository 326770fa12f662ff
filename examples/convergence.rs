//! The convergence study of issue 8: the first three natural frequencies of the free-hub arm from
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
    ];
    let mut md = String::from(HEADER);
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

const HEADER: &str = "# Convergence of the assumed-modes arm\n";

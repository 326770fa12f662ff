//! Any number of assumed modes, from the one hand-written description of each FMU.
//!
//! `modelDescription/<Model>.xml` describes the two-mode FMU. Every variable whose name carries a
//! mode index (`delta[1]`, `der(delta_dot[2])`, `k_pf[1]`...) belongs to a family with one member
//! per mode; `expand` derives from the parsed template (`description.rs`) the same FMU with N
//! modes, which build.rs writes and checks as it checks the template: each family N members
//! in place of the two, the scalars unchanged (same names, value references, attributes, so the
//! models' scalar value references hold for every N), ModelStructure derived from the template's:
//! an unknown that depends on one member of a family depends on the same member (`der(delta[j])`
//! on `delta_dot[j]`), one that depends on both on all N. The Rust tests compare each variant's
//! dependencies with its Jacobian.

use super::description::{Description, Unknowns};
use std::collections::{BTreeMap, BTreeSet};

/// The mode counts `cargo run --bin package -- --modes N` accepts.
pub const COUNTS: std::ops::RangeInclusive<usize> = 1..=8;
/// The template's number of modes: each family has this many members there.
const TEMPLATE_MODES: usize = 2;
/// Family members' value references in a variant: BASE + STRIDE * family + (j - 1), above every
/// scalar's, so scalars keep theirs.
const BASE: u32 = 1000;
const STRIDE: u32 = 16;

/// `("delta[#]", 2)` for `delta[2]`, `("der(delta_dot[#])", 1)` for `der(delta_dot[1])`.
pub fn family(name: &str) -> Option<(String, usize)> {
    let open = name.find('[')?;
    let close = open + name[open..].find(']')?;
    let j = name[open + 1..close].parse().ok()?;
    Some((format!("{}[#]{}", &name[..open], &name[close + 1..]), j))
}

/// Dependencies the one-mode arm loses, physics the template's structure cannot show: with one
/// mode the full model's stiffness and mass at rest equal the paper's (no mode couples to
/// another), so the frequencies do not depend on `model`; and the fast subsystem is then one
/// damped oscillator, whose LQR position gain (sqrt(1 + q/r) - 1 in its own scaling) does not
/// depend on the damping. (model, unknown's name or family, known.)
const ONE_MODE_INDEPENDENT: [(&str, &str, &str); 3] = [
    ("FlexibleArm", "omega_clamped[#]", "model"),
    ("FlexibleArm", "omega_free[#]", "model"),
    ("ArmController", "k_pf[#]", "zeta[1]"),
];

/// Start values of the mode eigenvalues a[j]: the paper's 1.42 and 4.11, then the further roots
/// of the clamped-free frequency equation with the paper's payload ratio M_p / m = 0.5 (the
/// paper's two are its first two, rounded); a test checks them against `arm::frequency`.
const A_START: [&str; 8] = [
    "1.42",
    "4.11",
    "7.190335",
    "10.298445",
    "13.421002",
    "16.550279",
    "19.683265",
    "22.818506",
];

const ORDINALS: [&str; 8] = [
    "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth",
];

/// Mode 1's description made mode j's: ordinals, `delta_1`, `a_1`, `mode 1`, `[1]`.
fn describe(text: &str, j: usize) -> String {
    let ordinal = ORDINALS[j - 1];
    let capital = format!("{}{}", ordinal[..1].to_uppercase(), &ordinal[1..]);
    text.replace("First", &capital)
        .replace("first", ordinal)
        .replace("_1", &format!("_{j}"))
        .replace("mode 1", &format!("mode {j}"))
        .replace("[1]", &format!("[{j}]"))
}

/// The description of `model` with `n` modes, derived from its parsed two-mode `template`.
pub fn expand(model: &str, template: &Description, n: usize) -> Description {
    let variant = format!("{model}_{n}modes");
    let vars = &template.vars;
    let keys: Vec<Option<(String, usize)>> = vars.iter().map(|v| family(&v.name)).collect();
    let mut families: Vec<String> = Vec::new();
    for (f, j) in keys.iter().flatten() {
        assert!(
            (1..=TEMPLATE_MODES).contains(j),
            "{model}.xml: {f} with index {j}: the template has {TEMPLATE_MODES} modes"
        );
        if !families.contains(f) {
            families.push(f.clone());
        }
    }
    for f in &families {
        let members = keys.iter().flatten().filter(|(g, _)| g == f).count();
        assert_eq!(
            members, TEMPLATE_MODES,
            "{model}.xml: family {f} needs one member per mode"
        );
    }
    // The variant's variables: (template variable, mode), mode 0 for a scalar; each family in
    // its first member's place.
    let mut order: Vec<(usize, usize)> = Vec::new();
    for (i, key) in keys.iter().enumerate() {
        match key {
            None => order.push((i, 0)),
            Some((_, 1)) => order.extend((1..=n).map(|j| (i, j))),
            Some(_) => {}
        }
    }
    // New (1-based) index of each (template variable, mode).
    let index: BTreeMap<(usize, usize), usize> = order
        .iter()
        .enumerate()
        .map(|(k, slot)| (*slot, k + 1))
        .collect();
    // The template variable that is the first member of the family of template variable i.
    let first = |i: usize| match &keys[i] {
        Some((f, _)) => keys
            .iter()
            .position(|k| k.as_ref() == Some(&(f.clone(), 1)))
            .expect("first member"),
        None => i,
    };
    let new_index = |old: usize, j: usize| -> usize {
        let i = old - 1;
        match &keys[i] {
            None => index[&(i, 0)],
            Some(_) => index[&(first(i), j)],
        }
    };

    let mut d = template.clone();
    d.prolog = match template.prolog.split_once("<!--") {
        Some((before, after)) if before.trim() == r#"<?xml version="1.0" encoding="UTF-8"?>"# => {
            let (_, after) = after.split_once("-->").expect("comment end");
            format!("{before}<!-- Generated by build.rs from modelDescription/{model}.xml for {n} modes. -->{after}")
        }
        _ => template.prolog.clone(),
    };
    for (key, value) in d.root.iter_mut() {
        match key.as_str() {
            "modelName" if value == model => *value = variant.clone(),
            "description" => *value = value.replace("two modes", &format!("{n} modes")),
            _ => {}
        }
    }
    for e in d.capabilities.iter_mut() {
        for (key, value) in e.attrs.iter_mut() {
            if key == "modelIdentifier" && value == model {
                *value = variant.clone();
            }
        }
    }
    d.model_identifier = variant.clone();
    d.me_identifier = variant.clone();
    d.vars = order
        .iter()
        .map(|&(i, j)| {
            let mut v = vars[i].clone();
            if let Some((f, _)) = &keys[i] {
                let fam = families.iter().position(|g| g == f).unwrap() as u32;
                v = v.with("name", &f.replace('#', &j.to_string()));
                let vr = BASE + STRIDE * fam + (j as u32 - 1);
                v = v.with("valueReference", &vr.to_string());
                if f == "a[#]" {
                    v = v.with("start", A_START[j - 1]);
                }
                if let Some(text) = v.get("description") {
                    let text = describe(text, j);
                    v = v.with("description", &text);
                }
            }
            if let Some(state) = v.derivative {
                v = v.with("derivative", &new_index(state, j).to_string());
            }
            v
        })
        .collect();

    // The unknowns of one ModelStructure list with their dependencies, for n modes.
    let section = |list: &Unknowns| -> Unknowns {
        let mut rows = Vec::new();
        for (u, deps) in list {
            let ui = u - 1;
            let modes: Vec<usize> = match &keys[ui] {
                None => vec![0],
                Some((_, 1)) => (1..=n).collect(),
                Some(_) => continue,
            };
            for j in modes {
                let deps = deps.as_ref().map(|deps| {
                    let deps: Vec<usize> = deps
                        .split_whitespace()
                        .map(|x| x.parse().expect("dependency"))
                        .collect();
                    let mut by_family: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
                    let mut new = BTreeSet::new();
                    for &dep in &deps {
                        match &keys[dep - 1] {
                            None => {
                                new.insert(new_index(dep, 0));
                            }
                            Some((_, jd)) => {
                                by_family.entry(first(dep - 1)).or_default().insert(*jd);
                            }
                        }
                    }
                    for (f, members) in by_family {
                        let all = members.len() == TEMPLATE_MODES;
                        let own = j >= 1 && members.len() == 1 && members.contains(&1);
                        // A scalar on the first mode alone (the singular perturbation's
                        // epsilon on the softest mode) keeps to the first mode.
                        let first_mode = j == 0 && members.len() == 1 && members.contains(&1);
                        assert!(
                            all || own || first_mode,
                            "{model}.xml: unknown {u} depends on members {members:?} of a family: \
                             neither all of them, its own mode nor a scalar's first mode"
                        );
                        if all {
                            new.extend((1..=n).map(|m| new_index(f + 1, m)));
                        } else {
                            new.insert(new_index(f + 1, j.max(1)));
                        }
                    }
                    if n == 1 {
                        for (m, f, known) in ONE_MODE_INDEPENDENT {
                            let k = vars.iter().position(|v| v.name == known);
                            let unknown = keys[ui]
                                .as_ref()
                                .map_or(vars[ui].name.as_str(), |(g, _)| g.as_str());
                            if m == model && unknown == f {
                                new.remove(&new_index(k.expect("a known of the table") + 1, 1));
                            }
                        }
                    }
                    let deps: Vec<String> = new.iter().map(|x| x.to_string()).collect();
                    deps.join(" ")
                });
                rows.push((new_index(*u, j.max(1)), deps));
            }
        }
        rows.sort();
        rows
    };
    d.outputs = section(&template.outputs);
    d.derivatives = section(&template.derivatives);
    d.initial_unknowns = section(&template.initial_unknowns);
    d
}

//! Any number of assumed modes, from the one hand-written description of each FMU.
//!
//! `modelDescription/<Model>.xml` describes the two-mode FMU. Every variable whose name carries a
//! mode index (`delta[1]`, `der(delta_dot[2])`, `k_pf[1]`...) belongs to a family with one member
//! per mode; `expand` writes the description of the same FMU with N modes: each family N members
//! in place of the two, the scalars unchanged (same names, value references, attributes, so the
//! models' scalar value references hold for every N), ModelStructure derived from the template's:
//! an unknown that depends on one member of a family depends on the same member (`der(delta[j])`
//! on `delta_dot[j]`), one that depends on both on all N. build.rs then checks the result as it
//! checks the template, and the Rust tests compare each variant's dependencies with its Jacobian.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

/// The mode counts `cargo run --bin package -- --modes N` accepts.
pub const COUNTS: std::ops::RangeInclusive<usize> = 1..=8;
/// The template's number of modes: each family has this many members there.
const TEMPLATE_MODES: usize = 2;
/// Family members' value references in a variant: BASE + STRIDE * family + (j - 1), above every
/// scalar's, so scalars keep theirs.
const BASE: u32 = 1000;
const STRIDE: u32 = 16;

/// `("delta[#]", 2)` for `delta[2]`, `("der(delta_dot[#])", 1)` for `der(delta_dot[1])`.
fn family(name: &str) -> Option<(String, usize)> {
    let open = name.find('[')?;
    let close = open + name[open..].find(']')?;
    let j = name[open + 1..close].parse().ok()?;
    Some((format!("{}[#]{}", &name[..open], &name[close + 1..]), j))
}

fn attr<'a>(block: &'a str, key: &str) -> Option<&'a str> {
    let start = block.find(&format!(" {key}=\""))? + key.len() + 3;
    Some(&block[start..start + block[start..].find('"')?])
}

fn set_attr(block: &str, key: &str, value: &str) -> String {
    let old = attr(block, key).unwrap_or_else(|| panic!("no {key} in {block}"));
    block.replacen(
        &format!(" {key}=\"{old}\""),
        &format!(" {key}=\"{value}\""),
        1,
    )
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

/// The description of `model` with `n` modes, from its two-mode `template`.
pub fn expand(model: &str, template: &str, n: usize) -> String {
    let variant = format!("{model}_{n}modes");
    let (head, rest) = template
        .split_once("<ModelVariables>")
        .expect("ModelVariables");
    let (variables, _) = rest.split_once("</ModelVariables>").expect("its end");
    let mut blocks: Vec<&str> = Vec::new();
    let mut rest = variables;
    while let Some(start) = rest.find("<ScalarVariable") {
        let end = start
            + rest[start..]
                .find("</ScalarVariable>")
                .expect("closed ScalarVariable")
            + "</ScalarVariable>".len();
        blocks.push(&rest[start..end]);
        rest = &rest[end..];
    }
    let keys: Vec<Option<(String, usize)>> = blocks
        .iter()
        .map(|b| family(attr(b, "name").expect("name")))
        .collect();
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
    // New (1-based) index of each template variable, per mode for family members.
    let mut index: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    let mut order: Vec<(usize, usize)> = Vec::new();
    for (i, key) in keys.iter().enumerate() {
        match key {
            None => order.push((i, 0)),
            Some((_, 1)) => order.extend((1..=n).map(|j| (i, j))),
            Some(_) => {}
        }
    }
    for (k, slot) in order.iter().enumerate() {
        index.insert(*slot, k + 1);
    }
    // The template variable that is member j of the family of template variable i.
    let member = |i: usize, j: usize| -> usize {
        let (f, _) = keys[i].as_ref().unwrap();
        keys.iter()
            .position(|k| k.as_ref() == Some(&(f.clone(), j)))
            .unwrap()
    };
    let first = |i: usize| match &keys[i] {
        Some((_, _)) => member(i, 1),
        None => i,
    };
    let new_index = |old: usize, j: usize| -> usize {
        let i = old - 1;
        match &keys[i] {
            None => index[&(i, 0)],
            Some(_) => index[&(first(i), j)],
        }
    };

    let mut out = String::new();
    let head = head
        .replacen(
            &format!("modelName=\"{model}\""),
            &format!("modelName=\"{variant}\""),
            1,
        )
        .replace(
            &format!("modelIdentifier=\"{model}\""),
            &format!("modelIdentifier=\"{variant}\""),
        )
        .replace("two modes", &format!("{n} modes"));
    let head = match head.split_once("<!--") {
        Some((before, after)) if before.trim() == r#"<?xml version="1.0" encoding="UTF-8"?>"# => {
            let (_, after) = after.split_once("-->").expect("comment end");
            format!("{before}<!-- Generated by build.rs from modelDescription/{model}.xml for {n} modes. -->{after}")
        }
        _ => head,
    };
    out.push_str(&head);
    out.push_str("<ModelVariables>\n");
    for (k, &(i, j)) in order.iter().enumerate() {
        let mut block = blocks[i].to_string();
        if let Some((f, _)) = &keys[i] {
            let fam = families.iter().position(|g| g == f).unwrap() as u32;
            block = set_attr(&block, "name", &f.replace('#', &j.to_string()));
            let vr = BASE + STRIDE * fam + (j as u32 - 1);
            block = set_attr(&block, "valueReference", &vr.to_string());
            if f == "a[#]" {
                block = set_attr(&block, "start", A_START[j - 1]);
            }
            if let Some(d) = attr(&block, "description") {
                block = set_attr(&block, "description", &describe(d, j));
            }
        }
        if let Some(state) = attr(&block, "derivative") {
            let state: usize = state.parse().expect("derivative index");
            block = set_attr(&block, "derivative", &new_index(state, j).to_string());
        }
        writeln!(out, "    <!-- {} -->{block}", k + 1).unwrap();
    }
    out.push_str("  </ModelVariables>\n\n  <ModelStructure>\n");

    let d = super::parse(template);
    // The unknowns of one ModelStructure list with their dependencies, for n modes.
    let section = |list: &[(usize, Option<String>)]| -> Vec<(usize, Option<Vec<usize>>)> {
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
                            let k = blocks.iter().position(|b| attr(b, "name") == Some(known));
                            let unknown = keys[ui]
                                .as_ref()
                                .map_or(attr(blocks[ui], "name"), |(g, _)| Some(g));
                            if m == model && unknown == Some(f) {
                                new.remove(&new_index(k.expect("a known of the table") + 1, 1));
                            }
                        }
                    }
                    new.into_iter().collect()
                });
                rows.push((new_index(*u, j.max(1)), deps));
            }
        }
        rows.sort();
        rows
    };
    for (name, list) in [
        ("Outputs", &d.outputs),
        ("Derivatives", &d.derivatives),
        ("InitialUnknowns", &d.initial_unknowns),
    ] {
        let rows = section(list);
        if rows.is_empty() {
            continue;
        }
        writeln!(out, "    <{name}>").unwrap();
        for (u, deps) in rows {
            match deps {
                Some(deps) => {
                    let deps: Vec<String> = deps.iter().map(|x| x.to_string()).collect();
                    writeln!(
                        out,
                        "      <Unknown index=\"{u}\" dependencies=\"{}\"/>",
                        deps.join(" ")
                    )
                }
                None => writeln!(out, "      <Unknown index=\"{u}\"/>"),
            }
            .unwrap();
        }
        writeln!(out, "    </{name}>").unwrap();
    }
    out.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    out
}

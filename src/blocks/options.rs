//! The option parameters of the two FMUs as data. Each option is one row of `OPTIONS`: its
//! name, where its value lives in `Options` and the rule a value must meet. The FMU's
//! modelDescription says which options it declares, under which value reference, type and start
//! value (`with_start_values` applies those); a block asks `Options` for any value reference and
//! gets an answer only for its own options. Shared options (`g`, `zeta[j]`,
//! `geometric_stiffening`, `mode_shapes`, `model`) carry the same names, rules and defaults in
//! both FMUs: the plant integrates them, the controller's design and laws follow them.

use super::arm_controller::Law;
use crate::arm::frequency::payload_eigenvalues;
use crate::arm::{ArmMatrices, ArmParams, ModelVariant, PhysicsOptions};
use crate::block::Rejection;
use crate::byte_codec::{ReadError, Reader, Writer};
use crate::interface::{indexed, BaseType, Interface, Variable};

/// The arm both FMUs describe for one parameter set: the parameters with the mode eigenvalues in
/// use, the matrices, and the frequencies of the equations `model` selects. The plant integrates
/// these matrices and reports these frequencies; the controller designs on the same ones.
#[derive(Debug, Clone)]
pub(crate) struct ShapedArm {
    pub params: ArmParams,
    pub mats: ArmMatrices,
    /// Hub held, eig(K, Mee), and hub free about rest (the rigid-body zero dropped).
    pub omega_clamped: Vec<f64>,
    pub omega_free: Vec<f64>,
}

/// The values of every option either FMU declares; a block holds the ones it does not declare
/// at their defaults.
#[derive(Debug, Clone)]
pub(crate) struct Options {
    /// `geometric_stiffening`, `zeta[j]` and `g`: the terms of the arm's equations.
    pub physics: PhysicsOptions,
    /// `mode_shapes` = payload: the a_j from the frequency equation, not the `a[j]` set.
    pub payload_modes: bool,
    /// `hub_clamped` (the plant's): theta and theta_dot held, the beam on a clamped root.
    pub hub_clamped: bool,
    /// `model`: the equations the plant integrates and the controller designs on.
    pub model: ModelVariant,
    /// `tip_deflection_limit` (the plant's): the hard validity limit on |w(L)|, a fraction of L.
    pub tip_deflection_limit: f64,
    /// `law` (the controller's).
    pub law: Law,
}

/// Where an option's value lives and which values it takes.
enum Slot {
    /// A Real, or with `per_mode` element j of the array option `head[j]` (one per mode), with
    /// its rule: `accepts` and the words that state it.
    Real {
        get: fn(&Options, usize) -> Option<f64>,
        field: fn(&mut Options, usize) -> Option<&mut f64>,
        per_mode: bool,
        accepts: fn(f64) -> bool,
        rule: &'static str,
    },
    /// An Integer that names one of `items`: 1 the first, 2 the second, ...
    Item {
        get: fn(&Options) -> i32,
        /// Sets the item a value names (one of 1 to the number of items).
        set: fn(&mut Options, i32),
        items: &'static [&'static str],
    },
    Flag {
        get: fn(&Options) -> bool,
        field: fn(&mut Options) -> &mut bool,
    },
}

/// One option: its modelDescription name (the head `zeta` of `zeta[j]`), its slot, and whether
/// `Options::save` keeps it (else the block's state keeps it at a place of its own).
struct OptionRow {
    name: &'static str,
    slot: Slot,
    saved: bool,
}

/// Every option of both FMUs. A new option is a row here, its physics and its entry in the
/// modelDescription of each FMU that declares it. The saved rows are the options' block of the
/// FMU state, in this order: a new one goes after them, with the state format raised.
static OPTIONS: [OptionRow; 8] = [
    OptionRow {
        name: "geometric_stiffening",
        slot: Slot::Flag {
            get: |o| o.physics.geometric_stiffening,
            field: |o| &mut o.physics.geometric_stiffening,
        },
        saved: true,
    },
    OptionRow {
        name: "g",
        slot: Slot::Real {
            get: |o, _| Some(o.physics.g),
            field: |o, _| Some(&mut o.physics.g),
            per_mode: false,
            accepts: |v| v.is_finite(),
            rule: "must be finite",
        },
        saved: true,
    },
    OptionRow {
        name: "zeta",
        slot: Slot::Real {
            get: |o, j| o.physics.zeta.get(j).copied(),
            field: |o, j| o.physics.zeta.get_mut(j),
            per_mode: true,
            accepts: |v| v.is_finite() && v >= 0.0,
            rule: "must be finite and >= 0",
        },
        saved: true,
    },
    OptionRow {
        name: "mode_shapes",
        slot: Slot::Item {
            get: |o| 1 + o.payload_modes as i32,
            set: |o, v| o.payload_modes = v == 2,
            items: &["given", "payload"],
        },
        saved: true,
    },
    OptionRow {
        name: "hub_clamped",
        slot: Slot::Flag {
            get: |o| o.hub_clamped,
            field: |o| &mut o.hub_clamped,
        },
        saved: true,
    },
    OptionRow {
        name: "tip_deflection_limit",
        slot: Slot::Real {
            get: |o, _| Some(o.tip_deflection_limit),
            field: |o, _| Some(&mut o.tip_deflection_limit),
            per_mode: false,
            accepts: |v| v.is_finite() && v > 0.0,
            rule: "must be finite and > 0 (a fraction of L)",
        },
        saved: false,
    },
    OptionRow {
        name: "model",
        slot: Slot::Item {
            get: |o| o.model.to_fmi(),
            set: |o, v| o.model = ModelVariant::from_fmi(v).expect("one of the items"),
            items: &["paper", "full"],
        },
        saved: false,
    },
    OptionRow {
        name: "law",
        slot: Slot::Item {
            get: |o| o.law.to_fmi(),
            set: |o, v| o.law = Law::from_fmi(v).expect("one of the items"),
            items: &["computed_torque", "composite"],
        },
        saved: false,
    },
];

/// The option `vr` reaches through the `base` functions in `interface`: its variable, its row
/// and its element index (0 for a scalar).
fn row(
    interface: &Interface,
    base: BaseType,
    vr: u32,
) -> Option<(&'static Variable, &'static OptionRow, usize)> {
    let v = interface.find(base, vr)?;
    let (head, j) = indexed(v.name).unwrap_or((v.name, 0));
    let row = OPTIONS.iter().find(|r| r.name == head)?;
    Some((v, row, j))
}

fn not_settable(vr: u32) -> Rejection {
    Rejection::Error(format!("value reference {vr} is not settable"))
}

impl Options {
    /// Every option at its value before start values, for an arm of `modes` modes.
    pub fn new(modes: usize) -> Self {
        Options {
            physics: PhysicsOptions {
                zeta: vec![0.0; modes],
                ..PhysicsOptions::default()
            },
            payload_modes: false,
            hub_clamped: false,
            model: ModelVariant::Paper,
            tip_deflection_limit: 0.0,
            law: Law::Composite,
        }
    }

    /// Whether `vr` is a Real option of `interface`.
    pub fn declares_real(interface: &Interface, vr: u32) -> bool {
        matches!(
            row(interface, BaseType::Real, vr),
            Some((
                _,
                OptionRow {
                    slot: Slot::Real { .. },
                    ..
                },
                _
            ))
        )
    }

    /// The Real option `vr` of `interface`, None if it is not one.
    pub fn real_mut(&mut self, interface: &Interface, vr: u32) -> Option<&mut f64> {
        match row(interface, BaseType::Real, vr)? {
            (
                _,
                OptionRow {
                    slot: Slot::Real { field, .. },
                    ..
                },
                j,
            ) => field(self, j),
            _ => None,
        }
    }

    /// The rule of the Real option `vr` of `interface` for `value`, None if it is not one.
    pub fn check_real(interface: &Interface, vr: u32, value: f64) -> Option<Result<(), Rejection>> {
        match row(interface, BaseType::Real, vr)? {
            (
                v,
                OptionRow {
                    slot: Slot::Real { accepts, rule, .. },
                    ..
                },
                _,
            ) => Some(match accepts(value) {
                true => Ok(()),
                false => Err(Rejection::Error(format!(
                    "parameter {} = {value} {rule}",
                    v.name
                ))),
            }),
            _ => None,
        }
    }

    pub fn get_integer(&self, interface: &Interface, vr: u32) -> Option<i32> {
        match row(interface, BaseType::Integer, vr)? {
            (
                _,
                OptionRow {
                    slot: Slot::Item { get, .. },
                    ..
                },
                _,
            ) => Some(get(self)),
            _ => None,
        }
    }

    /// Whether `value` names one of the items of the Integer option `vr` of `interface`; else
    /// why not, with the values it takes.
    pub fn check_integer(interface: &Interface, vr: u32, value: i32) -> Result<(), Rejection> {
        let Some((
            v,
            OptionRow {
                slot: Slot::Item { items, .. },
                ..
            },
            _,
        )) = row(interface, BaseType::Integer, vr)
        else {
            return Err(not_settable(vr));
        };
        if (1..=items.len() as i32).contains(&value) {
            return Ok(());
        }
        let items: Vec<String> = (1..)
            .zip(*items)
            .map(|(i, s)| format!("{i} = {s}"))
            .collect();
        Err(Rejection::Error(format!(
            "parameter {} = {value} is not one of its values ({})",
            v.name,
            items.join(", ")
        )))
    }

    pub fn set_integer(
        &mut self,
        interface: &Interface,
        vr: u32,
        value: i32,
    ) -> Result<(), Rejection> {
        Self::check_integer(interface, vr, value)?;
        if let Some((
            _,
            OptionRow {
                slot: Slot::Item { set, .. },
                ..
            },
            _,
        )) = row(interface, BaseType::Integer, vr)
        {
            set(self, value);
        }
        Ok(())
    }

    fn flag(&mut self, interface: &Interface, vr: u32) -> Option<&mut bool> {
        match row(interface, BaseType::Boolean, vr)? {
            (
                _,
                OptionRow {
                    slot: Slot::Flag { field, .. },
                    ..
                },
                _,
            ) => Some(field(self)),
            _ => None,
        }
    }

    pub fn get_boolean(&self, interface: &Interface, vr: u32) -> Option<bool> {
        match row(interface, BaseType::Boolean, vr)? {
            (
                _,
                OptionRow {
                    slot: Slot::Flag { get, .. },
                    ..
                },
                _,
            ) => Some(get(self)),
            _ => None,
        }
    }

    pub fn set_boolean(
        &mut self,
        interface: &Interface,
        vr: u32,
        value: bool,
    ) -> Result<(), Rejection> {
        *self.flag(interface, vr).ok_or_else(|| not_settable(vr))? = value;
        Ok(())
    }

    /// The arm's parameters with the mode eigenvalues `mode_shapes` selects: `a` as set, or the
    /// clamped-free beam's roots with the tip mass and inertia set.
    pub fn shaped(&self, params: &ArmParams) -> ArmParams {
        let mut params = params.clone();
        if self.payload_modes {
            params.a = payload_eigenvalues(&params, params.a.len());
        }
        params
    }

    /// The arm of these parameters under these options (the paper's equations keep K's
    /// diagonal, the full model all of K); why not, naming the rule.
    pub fn arm(&self, params: &ArmParams) -> Result<ShapedArm, String> {
        params.validate().map_err(|e| e.0)?;
        let params = self.shaped(params);
        let mats = ArmMatrices::new(&params);
        mats.check_positive_definite().map_err(|e| e.0)?;
        let diagonal = self.model == ModelVariant::Paper;
        Ok(ShapedArm {
            omega_free: mats.free_frequencies(diagonal)[1..].to_vec(),
            omega_clamped: mats.clamped_frequencies(diagonal),
            params,
            mats,
        })
    }

    /// The saved options (the rows with `saved`), in the order of `OPTIONS`: a Flag one byte,
    /// an Item one byte (its index), a Real eight, a per-mode Real a vector.
    pub fn save(&self, w: &mut Writer) {
        for row in OPTIONS.iter().filter(|r| r.saved) {
            match row.slot {
                Slot::Flag { get, .. } => w.u8(get(self) as u8),
                Slot::Item { get, .. } => w.u8((get(self) - 1) as u8),
                Slot::Real {
                    get,
                    per_mode: false,
                    ..
                } => w.f64(get(self, 0).unwrap_or(f64::NAN)),
                Slot::Real {
                    get,
                    per_mode: true,
                    ..
                } => {
                    let n = (0..).take_while(|&j| get(self, j).is_some()).count();
                    w.u32(n as u32);
                    (0..n).for_each(|j| w.f64(get(self, j).expect("counted")));
                }
            }
        }
    }

    /// `save`'s block read into these options (of an arm of `modes` modes), checked.
    pub fn load(&mut self, r: &mut Reader, modes: usize) -> Result<(), ReadError> {
        for row in OPTIONS.iter().filter(|r| r.saved) {
            match row.slot {
                Slot::Flag { field, .. } => *field(self) = flag(r, row.name)?,
                Slot::Item { set, items, .. } => match r.u8()? {
                    i if (i as usize) < items.len() => set(self, i as i32 + 1),
                    other => return Err(ReadError(format!("{} tag {other}", row.name))),
                },
                Slot::Real {
                    field,
                    per_mode: false,
                    ..
                } => {
                    let v = r.f64()?;
                    *field(self, 0).expect("a scalar option") = v;
                }
                Slot::Real {
                    field,
                    per_mode: true,
                    ..
                } => {
                    for (j, v) in r.f64s_exact(modes)?.into_iter().enumerate() {
                        *field(self, j).ok_or_else(|| {
                            ReadError(format!("{} has {modes} entries, the arm fewer", row.name))
                        })? = v;
                    }
                }
            }
        }
        self.physics
            .validate(modes)
            .map_err(|e| ReadError(format!("options of the state: {}", e.0)))
    }
}

fn flag(r: &mut Reader, name: &str) -> Result<bool, ReadError> {
    match r.u8()? {
        0 => Ok(false),
        1 => Ok(true),
        other => Err(ReadError(format!("{name} tag {other}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blocks::all;
    use crate::interface::{Causality, VarType};

    /// Every Integer and Boolean parameter of every FMU is an option with a row, of the row's
    /// type, and every row is declared by some FMU: the XML and the table cannot drift.
    #[test]
    fn the_rows_are_the_options_the_descriptions_declare() {
        let mut declared = std::collections::BTreeSet::new();
        for r in all() {
            for v in r.interface.variables {
                let head = indexed(v.name).map_or(v.name, |(h, _)| h);
                let found = OPTIONS.iter().find(|o| o.name == head);
                let switch = matches!(v.ty, VarType::Integer | VarType::Boolean);
                if switch && v.causality == Causality::Parameter {
                    assert!(
                        found.is_some(),
                        "{}: {} has no row",
                        r.interface.model_identifier,
                        v.name
                    );
                }
                let Some(o) = found else { continue };
                declared.insert(o.name);
                let ty = match o.slot {
                    Slot::Real { .. } => VarType::Real,
                    Slot::Item { .. } => VarType::Integer,
                    Slot::Flag { .. } => VarType::Boolean,
                };
                assert_eq!(v.ty, ty, "{}: {}", r.interface.model_identifier, v.name);
                assert_eq!(v.causality, Causality::Parameter, "{}", v.name);
            }
        }
        let rows: std::collections::BTreeSet<_> = OPTIONS.iter().map(|o| o.name).collect();
        assert_eq!(declared, rows);
    }

    /// An Item option answers with the item it was set to and refuses the values next to its
    /// range, naming them; a Real option's rule refuses a NaN.
    #[test]
    fn set_get_check_follow_the_rows() {
        let interface = &crate::interface::arm_controller::INTERFACE;
        let mut o = Options::new(interface.modes);
        for v in interface.variables {
            match row(interface, v.ty.base(), v.vr).map(|(_, r, _)| &r.slot) {
                Some(Slot::Item { items, .. }) => {
                    for value in 1..=items.len() as i32 {
                        o.set_integer(interface, v.vr, value).unwrap();
                        assert_eq!(o.get_integer(interface, v.vr), Some(value));
                    }
                    for bad in [0, items.len() as i32 + 1] {
                        let Err(Rejection::Error(e)) = o.set_integer(interface, v.vr, bad) else {
                            panic!("{} = {bad} accepted", v.name);
                        };
                        assert!(e.contains(&format!("1 = {}", items[0])), "{e}");
                        assert_eq!(o.get_integer(interface, v.vr), Some(items.len() as i32));
                    }
                }
                Some(Slot::Real { .. }) => {
                    assert!(Options::check_real(interface, v.vr, f64::NAN)
                        .unwrap()
                        .is_err());
                }
                Some(Slot::Flag { .. }) => {
                    for b in [true, false] {
                        o.set_boolean(interface, v.vr, b).unwrap();
                        assert_eq!(o.get_boolean(interface, v.vr), Some(b));
                    }
                }
                None => {}
            }
        }
    }

    /// One variable as a modelDescription declares it: its name (FMI 2.0 `zeta[1]`, FMI 3.0
    /// the array `zeta`) and its type element's start, min and max as written.
    #[derive(Debug)]
    struct Declared {
        name: String,
        start: Option<String>,
        min: Option<String>,
        max: Option<String>,
    }

    /// The elements of `xml` in document order, each its tag and its attributes (the values
    /// unescaped); comments, declarations and end tags skipped. An attribute value may hold
    /// `>` (the descriptions do), so the tag ends where a `>` falls outside quotes.
    fn elements(xml: &str) -> Vec<(&str, Vec<(&str, String)>)> {
        let mut out = Vec::new();
        let mut rest = xml;
        while let Some(at) = rest.find('<') {
            rest = &rest[at + 1..];
            if let Some(comment) = rest.strip_prefix("!--") {
                rest = &comment[comment.find("-->").expect("a closed comment") + 3..];
                continue;
            }
            if rest.starts_with(['/', '?', '!']) {
                continue;
            }
            let tag_end = rest
                .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .expect("a tag name");
            let tag = &rest[..tag_end];
            rest = &rest[tag_end..];
            let mut attributes = Vec::new();
            loop {
                rest = rest.trim_start();
                if rest.starts_with('>') || rest.starts_with("/>") {
                    break;
                }
                let (key, after) = rest.split_once("=\"").expect("key=\"value\"");
                let (value, after) = after.split_once('"').expect("a closed value");
                let value = value
                    .replace("&gt;", ">")
                    .replace("&lt;", "<")
                    .replace("&quot;", "\"")
                    .replace("&amp;", "&");
                attributes.push((key.trim(), value));
                rest = after;
            }
            out.push((tag, attributes));
        }
        out
    }

    /// The variables `xml` declares: FMI 2.0's ScalarVariable with the type element inside it,
    /// or FMI 3.0's typed element.
    fn declared(xml: &str) -> Vec<Declared> {
        let attr = |a: &[(&str, String)], key: &str| {
            a.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone())
        };
        let mut out = Vec::new();
        let mut scalar: Option<String> = None;
        for (tag, a) in elements(xml) {
            let typed = |name: String| Declared {
                name,
                start: attr(&a, "start"),
                min: attr(&a, "min"),
                max: attr(&a, "max"),
            };
            const TYPES: [&str; 8] = [
                "Real",
                "Integer",
                "Boolean",
                "String",
                "Enumeration",
                "Float64",
                "Int32",
                "UInt64",
            ];
            if tag == "ScalarVariable" {
                scalar = attr(&a, "name");
            } else if TYPES.contains(&tag) {
                // FMI 3.0 names the typed element; FMI 2.0 its ScalarVariable (a type element
                // outside one is a type definition's).
                if let Some(name) = attr(&a, "name").or_else(|| scalar.take()) {
                    out.push(typed(name));
                }
            }
        }
        out
    }

    /// What an option's start and bounds must meet, from its row: whether a value is accepted
    /// and the values just outside a bound (Reals: the next float; Integers: the next integer).
    fn meets(
        d: &Declared,
        accepts: &dyn Fn(f64) -> bool,
        below: fn(f64) -> f64,
        above: fn(f64) -> f64,
    ) -> Vec<String> {
        let mut broken = Vec::new();
        let number = |s: &str| -> f64 {
            s.trim()
                .parse()
                .unwrap_or_else(|e| panic!("{}: {s}: {e}", d.name))
        };
        for s in d.start.iter().flat_map(|s| s.split_whitespace()) {
            if !accepts(number(s)) {
                broken.push(format!("{}: start {s} is refused by the rule", d.name));
            }
        }
        // FMI min and max are inclusive (value >= min, value <= max, in both standards): the
        // bound itself is a value the FMU is declared to operate at. Where the rule bounds the
        // values on that side (it refuses the most negative, or the largest, number), the
        // declared bound is the rule's: the value just outside it is refused.
        let sides = [
            ("min", &d.min, below, -f64::MAX),
            ("max", &d.max, above, f64::MAX),
        ];
        for (which, bound, outside, far) in sides {
            let Some(bound) = bound.as_deref().map(number) else {
                continue;
            };
            if !accepts(bound) {
                broken.push(format!(
                    "{}: {which} {bound} is refused by the rule",
                    d.name
                ));
            }
            if !accepts(far) && accepts(outside(bound)) {
                broken.push(format!(
                    "{}: {which} {bound} is not the rule's bound: {:e} is accepted",
                    d.name,
                    outside(bound)
                ));
            }
        }
        broken
    }

    /// Every start, min and max the descriptions declare for an option meets the rule of its
    /// row, in every description the binary serves: both FMUs, FMI 2.0 (the packaged pair and
    /// its 1-to-8-mode variants) and FMI 3.0 (at the start value of n_modes). The start is
    /// accepted and is the value a fresh block of that description holds; a declared min or
    /// max is accepted and, where the rule bounds that side, the value just outside it is
    /// refused. An option has one default everywhere: shared options carry the same defaults
    /// in both FMUs (the controller designs on the plant's), element j of `zeta` the same for
    /// every mode count, and FMI 3.0 the FMI 2.0 one.
    #[test]
    fn every_declared_start_and_bound_of_an_option_meets_its_rule() {
        use crate::blocks::{with_modes, Registered};
        use crate::fmi3::interface::ALL as FMI3;
        let mut descriptions: Vec<(String, &str, Registered)> = all()
            .map(|r| {
                let i = r.interface;
                (
                    format!("{} (FMI 2.0)", i.model_identifier),
                    i.model_description,
                    r,
                )
            })
            .collect();
        for i3 in FMI3 {
            let n = i3.n_modes_start;
            let variant = format!("{}_{n}modes", i3.model_identifier);
            let r = with_modes(n)
                .unwrap()
                .into_iter()
                .find(|r| r.interface.model_identifier == variant)
                .expect("the FMI 2.0 variant the FMI 3.0 instance serves");
            let name = format!("{} (FMI 3.0)", i3.model_identifier);
            descriptions.push((name, i3.model_description, r));
        }
        let mut broken = Vec::new();
        let mut defaults: std::collections::BTreeMap<(&str, usize), Vec<(String, String)>> =
            Default::default();
        let mut checked = std::collections::BTreeSet::new();
        for (model, xml, r) in &descriptions {
            let mut block = (r.create)(r.interface);
            let x = vec![0.0; r.interface.states.len()];
            for d in declared(xml) {
                let head = indexed(&d.name).map_or(d.name.as_str(), |(h, _)| h);
                let Some(row) = OPTIONS.iter().find(|o| o.name == head) else {
                    continue;
                };
                checked.insert((row.name, model.contains("FMI 3.0")));
                // FMI 2.0 declares one element `zeta[j]` a variable, FMI 3.0 the array `zeta`.
                let (first, per_element) = match indexed(&d.name) {
                    Some((_, j)) => (j, false),
                    None => (0, matches!(row.slot, Slot::Real { per_mode: true, .. })),
                };
                let starts: Vec<&str> = d.start.iter().flat_map(|s| s.split_whitespace()).collect();
                if starts.is_empty() {
                    broken.push(format!("{model}: {} declares no start", d.name));
                }
                if per_element && starts.len() != r.interface.modes {
                    broken.push(format!("{model}: {} has {} starts", d.name, starts.len()));
                }
                for (j, s) in (first..).zip(&starts) {
                    let fmi2 = match (per_element, indexed(&d.name)) {
                        (false, None) => d.name.clone(),
                        _ => format!("{head}[{}]", j + 1),
                    };
                    let vr = r.interface.by_name(&fmi2).expect("the FMI 2.0 element").vr;
                    let held = match row.slot {
                        Slot::Real { .. } => block.get_real(vr, &x).map(|v| v.to_string()),
                        Slot::Item { .. } => block.get_integer(vr).map(|v| v.to_string()),
                        Slot::Flag { .. } => block.get_boolean(vr).map(|v| v.to_string()),
                    };
                    let start = match row.slot {
                        Slot::Real { .. } => s.parse::<f64>().map(|v| v.to_string()).ok(),
                        Slot::Item { .. } => s.parse::<i32>().map(|v| v.to_string()).ok(),
                        Slot::Flag { .. } => match *s {
                            "true" | "1" => Some("true".into()),
                            "false" | "0" => Some("false".into()),
                            _ => None,
                        },
                    };
                    let Some(start) = start else {
                        broken.push(format!("{model}: {} start {s} is not of its type", d.name));
                        continue;
                    };
                    if held.as_deref() != Some(start.as_str()) {
                        broken.push(format!(
                            "{model}: {} declares start {start}, a fresh block holds {held:?}",
                            d.name
                        ));
                    }
                    defaults
                        .entry((row.name, j))
                        .or_default()
                        .push((model.clone(), start));
                }
                let vr = r.interface.by_name(&match indexed(&d.name) {
                    Some(_) => d.name.clone(),
                    None if per_element => format!("{head}[1]"),
                    None => d.name.clone(),
                });
                let vr = vr.expect("the FMI 2.0 variable").vr;
                let next_down: fn(f64) -> f64 = f64::next_down;
                let next_up: fn(f64) -> f64 = f64::next_up;
                let mut found = match row.slot {
                    Slot::Real { .. } => {
                        meets(&d, &|v| block.check_real(vr, v).is_ok(), next_down, next_up)
                    }
                    Slot::Item { .. } => meets(
                        &d,
                        &|v| v.fract() == 0.0 && block.check_integer(vr, v as i32).is_ok(),
                        |v| v - 1.0,
                        |v| v + 1.0,
                    ),
                    Slot::Flag { .. } => match (&d.min, &d.max) {
                        (None, None) => Vec::new(),
                        _ => vec![format!("{}: a Boolean with a min or max", d.name)],
                    },
                };
                broken.extend(found.drain(..).map(|b| format!("{model}: {b}")));
            }
        }
        for ((name, j), seen) in &defaults {
            let first = &seen[0].1;
            if let Some((other, start)) = seen.iter().find(|(_, s)| s != first) {
                broken.push(format!(
                    "{name} (element {j}): start {first} in {}, {start} in {other}",
                    seen[0].0
                ));
            }
        }
        // Every row met in some FMI 2.0 and some FMI 3.0 description: none left unchecked.
        for row in &OPTIONS {
            for fmi3 in [false, true] {
                assert!(
                    checked.contains(&(row.name, fmi3)),
                    "{} not declared",
                    row.name
                );
            }
        }
        assert!(broken.is_empty(), "{}", broken.join("\n"));
    }
}

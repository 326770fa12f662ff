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
}

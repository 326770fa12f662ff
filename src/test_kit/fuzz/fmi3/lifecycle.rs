//! Instantiation and the state machine around it: the three fmi3Instantiate* with good and bad
//! arguments, fmi3FreeInstance, Configuration Mode and n_modes, initialization, fmi3SetDebugLogging.

use super::*;
use std::ffi::CString;
use std::ptr::null;

impl World {
    pub(super) fn instantiate(&mut self, b: &mut Bytes, i: usize) {
        if let Some(old) = self.slots[i].take() {
            self.stale.extend(old.states.iter().copied());
        }
        let iface = ALL[b.below(2)];
        let token_kind = b.u8() % 16;
        let token = match token_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new(&iface.instantiation_token[1..]).unwrap()),
            // The FMI 2.0 GUID of the same model is not its instantiation token.
            3 => Some(CString::new(crate::interface::flexible_arm::INTERFACE.guid).unwrap()),
            _ => Some(CString::new(iface.instantiation_token).unwrap()),
        };
        let name_kind = b.u8() % 16;
        let name = match name_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new("   ").unwrap()),
            3 => Some(CString::new("a name with %s %d %n and \"quotes\"").unwrap()),
            _ => Some(CString::new(format!("instance{i}")).unwrap()),
        };
        let kind_byte = b.u8() % 8;
        let logging_on = b.u8() % 2;
        let with_logger = b.u8() % 8 != 0;
        let intermediate = b.u8() % 16 == 0;
        let log: Box<Log3> = Box::default();
        let env = log.environment();
        let logger: Option<x::LogMessageFn> = with_logger.then_some(crate::test_kit::fmi3::record);
        let p = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        let required = [iface.n_modes_vr];
        let (kind, c) = match kind_byte {
            0..=2 => (
                Some(Kind::ME),
                x::fmi3InstantiateModelExchange(
                    p(&name),
                    p(&token),
                    null(),
                    0,
                    logging_on,
                    env,
                    logger,
                ),
            ),
            3..=6 => {
                let event = kind_byte == 6;
                (
                    Some(if event { Kind::CSEvent } else { Kind::CS }),
                    x::fmi3InstantiateCoSimulation(
                        p(&name),
                        p(&token),
                        null(),
                        0,
                        logging_on,
                        event as u8,
                        b.u8() % 2,
                        if intermediate {
                            required.as_ptr()
                        } else {
                            null()
                        },
                        intermediate as usize,
                        env,
                        logger,
                        None,
                    ),
                )
            }
            _ => (
                None,
                x::fmi3InstantiateScheduledExecution(
                    p(&name),
                    p(&token),
                    null(),
                    0,
                    logging_on,
                    env,
                    logger,
                    None,
                    None,
                    None,
                ),
            ),
        };
        if self.trace {
            eprintln!(
                "  fmi3Instantiate {} kind {kind:?} token {token_kind} name {name_kind} -> {c:?}",
                iface.model_identifier
            );
        }
        let valid = token_kind >= 4
            && name_kind >= 3
            && kind.is_some()
            && !(intermediate && matches!(kind, Some(Kind::CS | Kind::CSEvent)));
        assert_eq!(
            !c.is_null(),
            valid,
            "FINDING: fmi3Instantiate (kind {kind:?}, token {token_kind}, name {name_kind}, \
             intermediate {intermediate}) returned {c:?}; log: {:?}",
            log.entries()
        );
        let violations = log.violations();
        assert!(violations.is_empty(), "FINDING: {violations:?}");
        if let (Some(kind), false) = (kind, c.is_null()) {
            self.slots[i] = Some(Slot {
                c,
                iface,
                kind,
                log,
                states: Vec::new(),
                time: 0.0,
            });
        }
    }

    pub(super) fn free_instance(&mut self, i: usize) {
        if let Some(slot) = self.slots[i].take() {
            self.stale.extend(slot.states.iter().copied());
            drop(slot);
        } else {
            x::fmi3FreeInstance(null_mut());
        }
    }

    /// fmi3SetUInt64 of n_modes: mostly in its range, sometimes 0, 9 or anything; in
    /// Configuration Mode or not (the FMU refuses it there).
    pub(super) fn set_n_modes(&mut self, b: &mut Bytes, i: usize) {
        let iface = self.iface_of(b, i);
        let n: u64 = match b.u8() % 8 {
            0 => 0,
            1 => 9,
            2 => b.u64(),
            _ => 1 + b.below(8) as u64,
        };
        let count = match b.u8() % 8 {
            0 => 0,
            1 => 2,
            _ => 1,
        };
        let values = [n, n];
        let c = self.component(i);
        let s = x::fmi3SetUInt64(c, &iface.n_modes_vr, 1, values.as_ptr(), count);
        self.check(i, "fmi3SetUInt64(n_modes)", s);
        if s == OK {
            assert!(
                (1..=8).contains(&n) && count == 1,
                "FINDING: fmi3SetUInt64 accepted n_modes = {n} ({count} values)"
            );
            if n > 4 {
                self.big_steps += 1;
            }
        }
    }

    /// fmi3EnterInitializationMode with a tolerance and times mostly sensible.
    pub(super) fn enter_initialization(&mut self, b: &mut Bytes, i: usize) {
        if self.big_steps >= MAX_BIG_STEPS && self.n_modes(i).is_some_and(|n| n > 4) {
            return;
        }
        let (tol_def, tol, start, stop_def, stop) = if b.u8() % 4 == 0 {
            (
                b.u8() % 2,
                b.real(1e-6),
                b.real(0.0),
                b.u8() % 2,
                b.real(10.0),
            )
        } else {
            let start = [0.0, 1.0, -5.0, 1e6][b.below(4)];
            (
                b.u8() % 2,
                [1e-4, 1e-6, 1e-8][b.below(3)],
                start,
                b.u8() % 2,
                start + [1.0, 10.0, 0.05][b.below(3)],
            )
        };
        if tol_def != 0 && tol < 1e-9 {
            if self.big_steps >= MAX_BIG_STEPS {
                return;
            }
            self.big_steps += 1;
        }
        let c = self.component(i);
        let s = x::fmi3EnterInitializationMode(c, tol_def, tol, start, stop_def, stop);
        self.check(i, "fmi3EnterInitializationMode", s);
        if s == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = start;
            }
        }
    }

    /// The whole way from Instantiated to Continuous-Time Mode (ME) or Step Mode (CS), with
    /// n_modes set on the way in one of every four.
    pub(super) fn initialize(&mut self, b: &mut Bytes, i: usize) {
        if b.u8() % 4 == 0 {
            self.simple(
                i,
                "fmi3EnterConfigurationMode",
                x::fmi3EnterConfigurationMode,
            );
            self.set_n_modes(b, i);
            self.simple(i, "fmi3ExitConfigurationMode", x::fmi3ExitConfigurationMode);
        }
        if self.n_modes(i).is_some_and(|n| n > 4) {
            if self.big_steps >= MAX_BIG_STEPS {
                return;
            }
            self.big_steps += 1;
        }
        let c = self.component(i);
        let s = x::fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
        self.check(i, "fmi3EnterInitializationMode", s);
        if s == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = 0.0;
            }
        }
        if b.u8() % 4 == 0 {
            self.set_float64(b, i);
        }
        self.simple(
            i,
            "fmi3ExitInitializationMode",
            x::fmi3ExitInitializationMode,
        );
        let kind = self.slots[i].as_ref().map(|s| s.kind);
        if matches!(kind, Some(Kind::ME)) {
            self.update_discrete_states(b, i);
            self.simple(
                i,
                "fmi3EnterContinuousTimeMode",
                x::fmi3EnterContinuousTimeMode,
            );
        } else if matches!(kind, Some(Kind::CSEvent)) {
            self.update_discrete_states(b, i);
            self.simple(i, "fmi3EnterStepMode", x::fmi3EnterStepMode);
        }
    }

    pub(super) fn debug_logging(&mut self, b: &mut Bytes, i: usize) {
        let known = [
            "logEvents",
            "logStatusWarning",
            "logStatusError",
            "logCalls",
        ];
        let names: Vec<CString> = (0..b.below(4))
            .map(|_| match b.u8() % 4 {
                0 => CString::new("noSuchCategory").unwrap(),
                _ => CString::new(known[b.below(known.len())]).unwrap(),
            })
            .collect();
        let mut ptrs: Vec<*const libc::c_char> = names.iter().map(|n| n.as_ptr()).collect();
        if b.u8() % 8 == 0 && !ptrs.is_empty() {
            ptrs[0] = null();
        }
        let categories = if b.u8() % 8 == 0 {
            null()
        } else {
            ptrs.as_ptr()
        };
        let on = b.u8() % 2;
        let s = x::fmi3SetDebugLogging(self.component(i), on, ptrs.len(), categories);
        self.check(i, "fmi3SetDebugLogging", s);
    }
}

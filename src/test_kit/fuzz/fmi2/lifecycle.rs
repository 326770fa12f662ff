//! Instantiation and the calls around it: fmi2Instantiate with every refused argument combination,
//! the whole initialization in one operation, fmi2SetDebugLogging.

use super::*;

impl World {
    pub(super) fn instantiate(&mut self, b: &mut Bytes, i: usize) {
        if let Some(old) = self.slots[i].take() {
            self.stale.extend(old.states.iter().copied());
        }
        let which = b.u8() % 16;
        // Even: the plant, odd: the controller; 8..=11 with 1, 3 or 8 modes (generated descriptions).
        let interface = match which {
            8..=11 => {
                let n = [1, 3, 8][b.below(3)];
                [FLEXIBLE_ARM_MODES[n - 1], ARM_CONTROLLER_MODES[n - 1]][(which & 1) as usize]
            }
            _ => INTERFACES[(which & 1) as usize],
        };
        let guid = match which {
            0..=11 => Some(CString::new(interface.guid).unwrap()),
            12 => Some(CString::new("{00000000-0000-0000-0000-000000000000}").unwrap()),
            13 => Some(CString::new(&interface.guid[..interface.guid.len() - 1]).unwrap()),
            14 => Some(CString::new("").unwrap()),
            _ => None,
        };
        let name_kind = b.u8() % 16;
        let name = match name_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            2 => Some(CString::new(b"\xff\xfe bad utf-8 %s%n".to_vec()).unwrap()),
            3 => Some(CString::new("a name with %s %d %n and \"quotes\"").unwrap()),
            _ => Some(CString::new(format!("instance{i}")).unwrap()),
        };
        let fmu_type = match b.u8() % 16 {
            0 => 2,
            1 => -1,
            2 => b.u32() as c_int,
            3..=9 => CS,
            _ => ME,
        };
        let known_type = fmu_type == ME || fmu_type == CS;
        let resource_kind = b.u8() % 4;
        let resource = match resource_kind {
            0 => None,
            1 => Some(CString::new("").unwrap()),
            _ => Some(CString::new("file:///tmp/flexarm-fuzz/resources").unwrap()),
        };
        let callbacks_kind = b.u8() % 16;
        let logging_on = b.u8() as c_int % 3;
        let visible = b.u8() as c_int % 2;

        let log: Box<Recorder> = Box::default();
        let cb = callbacks(&log, callbacks_kind != 1);
        let functions: *const CallbackFunctions = if callbacks_kind == 0 { null() } else { &*cb };
        let p = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
        let c = fmi2Instantiate(
            p(&name),
            fmu_type,
            p(&guid),
            p(&resource),
            functions,
            visible,
            logging_on,
        );
        // The resource location is not required (the FMUs ship none; fmpy passes NULL).
        let must_work = which <= 11 && name_kind >= 3 && known_type && callbacks_kind > 1;
        let must_fail = which > 11 || name_kind <= 1 || !known_type || callbacks_kind <= 1;
        let last = drain(&log, None, self.trace);
        if must_fail {
            assert!(c.is_null(), "FINDING: fmi2Instantiate accepted a refused argument combination (guid kind {which}, name kind {name_kind}, fmuType {fmu_type}, callbacks kind {callbacks_kind})");
            if callbacks_kind > 1 {
                assert!(
                    last.is_some(),
                    "fmi2Instantiate refused without a logged reason"
                );
            }
        }
        if must_work {
            assert!(
                !c.is_null(),
                "fmi2Instantiate refused a valid instance (fmuType {fmu_type}): {last:?}"
            );
        }
        if c.is_null() {
            return;
        }
        // The instance name is copied: the FMU must not keep our CString.
        let name = name.map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        drop(guid);
        drop(resource);
        self.slots[i] = Some(Slot {
            c,
            interface,
            kind: fmu_type,
            name,
            log,
            last: last.unwrap_or_default(),
            _callbacks: cb,
            states: Vec::new(),
            time: 0.0,
        });
    }

    /// SetupExperiment, EnterInitializationMode, ExitInitializationMode (and for ME the event
    /// iteration that leads to Continuous-Time Mode): a short way into the stepping states.
    pub(super) fn initialize(&mut self, b: &mut Bytes, i: usize) {
        let start = [0.0, 1.0, -5.0, 1e6][b.below(4)];
        let tol_def = b.bool() as c_int;
        let s = fmi2SetupExperiment(self.component(i), tol_def, 1e-6, start, 0, 0.0);
        self.check(i, "fmi2SetupExperiment", s);
        if s == OK {
            if let Some(slot) = self.slots[i].as_mut() {
                slot.time = start;
            }
        }
        self.simple(
            i,
            "fmi2EnterInitializationMode",
            fmi2EnterInitializationMode,
        );
        if b.u8() % 4 == 0 {
            self.set_real(b, i);
        }
        self.simple(i, "fmi2ExitInitializationMode", fmi2ExitInitializationMode);
        let me = self.slots[i].as_ref().is_some_and(|s| s.kind == ME);
        if me && self.new_discrete_states(b, i).is_some() {
            self.simple(
                i,
                "fmi2EnterContinuousTimeMode",
                fmi2EnterContinuousTimeMode,
            );
        }
    }

    pub(super) fn debug_logging(&mut self, b: &mut Bytes, i: usize) {
        let interface = self.interface_of(b, i);
        let n = b.below(7);
        let names: Vec<CString> = (0..n)
            .map(|_| match b.u8() % 8 {
                0..=4 => {
                    CString::new(interface.log_categories[b.below(interface.log_categories.len())])
                        .unwrap()
                }
                5 => CString::new("logAll").unwrap(),
                6 => CString::new(b"\xc3\x28".to_vec()).unwrap(),
                _ => {
                    let raw: Vec<u8> = b.take(6).iter().map(|&x| x.max(1)).collect();
                    CString::new(raw).unwrap()
                }
            })
            .collect();
        let mut ptrs: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
        if n > 0 && b.u8() % 16 == 0 {
            ptrs[0] = null();
        }
        let on = b.u8() as c_int % 3;
        let c = self.component(i);
        let s = if n == 0 && b.bool() {
            fmi2SetDebugLogging(c, on, 0, null())
        } else {
            fmi2SetDebugLogging(c, on, ptrs.len(), ptrs.as_ptr())
        };
        self.check(i, "fmi2SetDebugLogging", s);
    }
}

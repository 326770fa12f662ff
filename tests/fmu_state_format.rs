//! The serialized FMU state's format number against its layout. A state is framed with a
//! format number (`STATE_FORMAT` in `src/fmi2/instance/fmu_state.rs` and
//! `src/fmi3/instance/fmu_state.rs`) so that an FMU refuses the bytes of a layout it does not
//! read by naming both formats, instead of misreading them or failing on a field. The number is
//! raised by hand, which nothing else checks: this test pins the length and a digest of the
//! body of four known states (each FMU, each FMI version) together with the format number they
//! were written under. A change to what a state holds, or in which order, moves the pin: if the
//! layout changed, raise the format and pin the new values; if only a value changed (a start
//! value in a modelDescription, the result of initialization), pin the new values alone.
//!
//! The body pinned is what follows the GUID (FMI 3.0: the instantiation token) up to the
//! checksum: the GUID is a hash of the modelDescription text and changes with any edit of it.

use flexarm_fmu::fmi3::interface::{ARM_CONTROLLER_FMI3, FLEXIBLE_ARM_FMI3};
use flexarm_fmu::interface::{arm_controller, flexible_arm};
use flexarm_fmu::test_kit::fmi2::{self, Fmu};
use flexarm_fmu::test_kit::fmi3::{x, Fmu3, Iface};
use flexarm_fmu::test_kit::OK;
use std::ptr::null_mut;

/// What one state's bytes were when the format number was last raised or the pin moved.
struct Pin {
    what: &'static str,
    /// The file that holds the layer's `STATE_FORMAT`.
    layer: &'static str,
    magic: &'static [u8; 4],
    format: u32,
    body_len: usize,
    digest: u64,
}

/// 64-bit FNV-1a: a digest of the test's own, not the framing's checksum under test.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The state's bytes against its pin: magic, format number (little-endian u32), the GUID's
/// length and text, the body, the 8-byte checksum.
fn check(bytes: &[u8], pin: &Pin, guid: &str) -> Vec<String> {
    let magic = &bytes[..4];
    assert_eq!(magic, pin.magic, "{}: magic", pin.what);
    let format = u32::from_le_bytes(bytes[4..8].try_into().unwrap());
    let guid_len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    assert_eq!(&bytes[12..12 + guid_len], guid.as_bytes(), "{}", pin.what);
    let body = &bytes[12 + guid_len..bytes.len() - 8];
    let (body_len, digest) = (body.len(), fnv1a(body));
    let mut broken = Vec::new();
    if format != pin.format {
        broken.push(format!(
            "{}: the state format is {format}, the pin's {}: pin the layout of format \
             {format} (body_len: {body_len}, digest: {digest:#018x})",
            pin.what, pin.format
        ));
    } else if (body_len, digest) != (pin.body_len, pin.digest) {
        broken.push(format!(
            "{}: the serialized state changed under format {format} (body {} bytes, digest \
             {:#018x}; now {body_len} bytes, digest {digest:#018x}). If its layout changed \
             (a field added, removed, moved or retyped), raise STATE_FORMAT in {} so that \
             states of format {format} are refused by name, then pin the new values here; if \
             only a value changed, pin the new values alone",
            pin.what, pin.body_len, pin.digest, pin.layer
        ));
    }
    broken
}

fn fmi2_state(guid: &str) -> Vec<u8> {
    let fmu = Fmu::instantiate(guid).expect("instantiated");
    fmu.initialize();
    let mut state = null_mut();
    assert_eq!(fmi2::fmi2GetFMUstate(fmu.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(
        fmi2::fmi2SerializedFMUstateSize(fmu.c, state, &mut size),
        OK
    );
    let mut bytes = vec![0 as libc::c_char; size];
    let s = fmi2::fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr(), size);
    assert_eq!(s, OK);
    assert_eq!(fmi2::fmi2FreeFMUstate(fmu.c, &mut state), OK);
    bytes.into_iter().map(|b| b as u8).collect()
}

fn fmi3_state(fmu: &Fmu3) -> Vec<u8> {
    fmu.initialize();
    let mut state = null_mut();
    assert_eq!(x::fmi3GetFMUState(fmu.c, &mut state), OK);
    let mut size = 0;
    assert_eq!(x::fmi3SerializedFMUStateSize(fmu.c, state, &mut size), OK);
    let mut bytes = vec![0u8; size];
    let s = x::fmi3SerializeFMUState(fmu.c, state, bytes.as_mut_ptr(), size);
    assert_eq!(s, OK);
    assert_eq!(x::fmi3FreeFMUState(fmu.c, &mut state), OK);
    bytes
}

const FMI2: &str = "src/fmi2/instance/fmu_state.rs";
const FMI3: &str = "src/fmi3/instance/fmu_state.rs";

/// The default FMUs (two modes), each freshly initialized (Co-Simulation, start time 0, the
/// default tolerance), serialized.
#[test]
fn the_serialized_layout_is_the_one_its_format_number_names() {
    let pins = [
        Pin {
            what: "FlexibleArm, FMI 2.0",
            layer: FMI2,
            magic: b"FXAS",
            format: 5,
            body_len: 319,
            digest: 0x3292_f61a_7716_08b9,
        },
        Pin {
            what: "ArmController, FMI 2.0",
            layer: FMI2,
            magic: b"FXAS",
            format: 5,
            body_len: 287,
            digest: 0xf49c_2199_8872_57b5,
        },
        Pin {
            what: "FlexibleArm, FMI 3.0",
            layer: FMI3,
            magic: b"FX3S",
            format: 2,
            body_len: 322,
            digest: 0x054a_9dfc_9b72_a6c3,
        },
        Pin {
            what: "ArmController, FMI 3.0",
            layer: FMI3,
            magic: b"FX3S",
            format: 2,
            body_len: 290,
            digest: 0x6e40_8018_a5cc_66b7,
        },
    ];
    let plant = &flexible_arm::INTERFACE;
    let controller = &arm_controller::INTERFACE;
    let plant3 = Fmu3::new(&FLEXIBLE_ARM_FMI3, Iface::CS);
    let controller3 = Fmu3::new(&ARM_CONTROLLER_FMI3, Iface::CS);
    let states = [
        (fmi2_state(plant.guid), plant.guid),
        (fmi2_state(controller.guid), controller.guid),
        (fmi3_state(&plant3), FLEXIBLE_ARM_FMI3.instantiation_token),
        (
            fmi3_state(&controller3),
            ARM_CONTROLLER_FMI3.instantiation_token,
        ),
    ];
    let broken: Vec<String> = pins
        .iter()
        .zip(&states)
        .flat_map(|(pin, (bytes, guid))| check(bytes, pin, guid))
        .collect();
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

"""The binaries the FMUs ship carry the FMI functions and nothing of the test kit.

What ships is the binary inside each FMU zip (fmus/*.fmu, fmus/fmi3/*.fmu), so that is what is
read here: the packager (scripts/build-fmus.sh, packaging/src/main.rs) runs its own
`cargo build -p flexarm-fmu --lib --release`, with no feature and, being a build, no
dev-dependency (the test kit reaches the tests through the crate's dev-dependency on itself),
and copies that target/release/libflexarm_fmu.so into binaries/. Each packaged binary must export
exactly the functions of the FMI 2.0 and FMI 3.0 standards (their headers' names, listed here),
and hold no symbol or message of the test kit (src/test_kit/: loaders, recorders, harnesses) or
of the test hooks. A build with `--features test-kit,test-hooks` fails this check (it exports the
hooks' flexarm_test_panic_on_next_call and flexarm_fmi3_test_panic_on_next_call); kit code that
nothing exported reaches is dropped by the linker in any build, so the check is on what a binary
exports and keeps."""
import shutil
import subprocess
import zipfile

import pytest

from conftest import FMUS

# fmi2Functions.h of FMI 2.0.
FMI2 = """GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment
EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean
GetString SetReal SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate
SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative
EnterEventMode NewDiscreteStates EnterContinuousTimeMode CompletedIntegratorStep SetTime
SetContinuousStates GetDerivatives GetEventIndicators GetContinuousStates
GetNominalsOfContinuousStates SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep
GetStatus GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus"""

# fmi3Functions.h of FMI 3.0.
FMI3 = """GetVersion SetDebugLogging InstantiateModelExchange InstantiateCoSimulation
InstantiateScheduledExecution FreeInstance EnterInitializationMode ExitInitializationMode
EnterEventMode Terminate Reset GetFloat32 GetFloat64 GetInt8 GetUInt8 GetInt16 GetUInt16 GetInt32
GetUInt32 GetInt64 GetUInt64 GetBoolean GetString GetBinary GetClock SetFloat32 SetFloat64 SetInt8
SetUInt8 SetInt16 SetUInt16 SetInt32 SetUInt32 SetInt64 SetUInt64 SetBoolean SetString SetBinary
SetClock GetNumberOfVariableDependencies GetVariableDependencies GetFMUState SetFMUState
FreeFMUState SerializedFMUStateSize SerializeFMUState DeserializeFMUState
GetDirectionalDerivative GetAdjointDerivative EnterConfigurationMode ExitConfigurationMode
GetIntervalDecimal GetIntervalFraction GetShiftDecimal GetShiftFraction SetIntervalDecimal
SetIntervalFraction SetShiftDecimal SetShiftFraction EvaluateDiscreteStates UpdateDiscreteStates
EnterContinuousTimeMode CompletedIntegratorStep SetTime SetContinuousStates
GetContinuousStateDerivatives GetEventIndicators GetContinuousStates
GetNominalsOfContinuousStates GetNumberOfEventIndicators GetNumberOfContinuousStates EnterStepMode
GetOutputDerivatives DoStep ActivateModelPartition"""

STANDARD = {"fmi2" + f for f in FMI2.split()} | {"fmi3" + f for f in FMI3.split()}

# What only the test kit and the test hooks have: their names (in the symbol table of a binary
# that is not stripped) and messages only the kit's loggers write.
KIT_NAMES = ("test_kit", "recorder", "Recorder", "Log3", "test_panic")
KIT_MESSAGES = (b"the format has the directive", b"outside 0..=4")


def binaries():
    fmus = sorted(FMUS.glob("*.fmu")) + sorted((FMUS / "fmi3").glob("*.fmu"))
    assert fmus, f"no FMUs in {FMUS}: run scripts/build-fmus.sh first"
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as z:
            for name in z.namelist():
                if name.startswith("binaries/") and name.endswith((".so", ".dylib", ".dll")):
                    yield fmu, name, z.read(name)


def check_binary(path, data):
    """The reasons this binary is not a clean FMU binary (empty: it is)."""
    problems = []
    nm = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True,
                        text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines()
                if len(line.split()) == 3 and line.split()[1] in "TtWw"}
    if exported != STANDARD:
        problems.append(f"exports beyond the standard: {sorted(exported - STANDARD)}, "
                        f"standard functions missing: {sorted(STANDARD - exported)}")
    symtab = subprocess.run(["nm", "-C", str(path)], capture_output=True, text=True).stdout
    kit = [line for line in symtab.splitlines() if any(k in line for k in KIT_NAMES)]
    if kit:
        problems.append(f"test kit symbols: {kit[:5]}")
    for message in KIT_MESSAGES:
        if message in data:
            problems.append(f"a message of the test kit's loggers: {message!r}")
    return problems


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs nm (binutils)")
def test_packaged_binaries_export_the_standard_functions_and_no_test_kit(tmp_path):
    seen = 0
    for fmu, name, data in binaries():
        path = tmp_path / f"{fmu.stem}-{seen}.so"
        path.write_bytes(data)
        problems = check_binary(path, data)
        assert not problems, f"{fmu.name}:{name}: {problems}"
        seen += 1
    assert seen >= 4, "the FMI 2.0 and FMI 3.0 FMUs of both models"

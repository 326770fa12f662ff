//! Packages every model of the library as `fmus/<Model>.fmu`:
//! modelDescription.xml, binaries/<platform>/<Model>.<so|dll|dylib>, documentation/index.html,
//! where <platform> is the FMI 2.0 folder of the host it runs on (linux64, win64, darwin64).
//!
//! build.rs cannot do this (it runs before the cdylib exists), so this binary first has cargo
//! build the cdylib in the same profile, then zips it.
//!
//! Usage: cargo run --release --bin package [-- [OUT_DIR] [--modes N]]   (default OUT_DIR: fmus)
//!
//! Without `--modes`: the two-mode FlexibleArm.fmu and ArmController.fmu and the SSP system, and
//! the FMI 3.0 FMUs `fmus/fmi3/FlexibleArm.fmu` and `fmus/fmi3/ArmController.fmu` (any number of
//! modes: the structural parameter `n_modes`), binaries in `binaries/<arch>-<os>/` (FMI 3.0
//! platform tuple), the same documentation page, and the LICENSE in `documentation/licenses/`.
//! With `--modes N` (1 to 8): FlexibleArm_<N>modes.fmu and ArmController_<N>modes.fmu, the same
//! binary and models with N assumed modes (their variables `delta[1]` ... `delta[N]` and so on).

use flexarm_fmu::blocks::REGISTRY;
use flexarm_fmu::fmi3::interface::{Fmi3Causality, Fmi3Interface};
use flexarm_fmu::interface::{Causality, Interface, Start, Variable};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use zip::write::SimpleFileOptions;

// The SSP system of both FMUs (fmus/FlexibleArmSystem.ssp).
mod ssp;

/// The repository (the library crate's folder), which holds target/ and docs/.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn build_cdylib(release: bool) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "-p", "flexarm-fmu", "--lib"]);
    if release {
        cmd.arg("--release");
    }
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "building the cdylib failed");
    let target = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root().join("target"));
    target
        .join(if release { "release" } else { "debug" })
        .join(format!(
            "{}flexarm_fmu{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ))
}

/// The FMI 2.0 platform folder (section 2.1.1 of the standard) of the host: the cdylib is built
/// for it, so that is where the FMU carries it.
fn platform_folder() -> &'static str {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "linux64",
        ("linux", "x86") => "linux32",
        ("windows", "x86_64") => "win64",
        ("windows", "x86") => "win32",
        // FMI 2.0 has one macOS folder; importers (fmpy among them) use it on arm64 as well.
        ("macos", _) => "darwin64",
        (os, arch) => panic!("no FMI 2.0 platform folder for {os} on {arch}"),
    }
}

/// The FMI 3.0 platform tuple (2.5.1: `<arch>-<sys>`) of the host.
fn platform_tuple() -> &'static str {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "x86_64-linux",
        ("linux", "x86") => "x86-linux",
        ("linux", "aarch64") => "aarch64-linux",
        ("windows", "x86_64") => "x86_64-windows",
        ("windows", "x86") => "x86-windows",
        ("macos", "x86_64") => "x86_64-darwin",
        ("macos", "aarch64") => "aarch64-darwin",
        (os, arch) => panic!("no FMI 3.0 platform tuple for {os} on {arch}"),
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn causality(v: &Variable) -> &'static str {
    match v.causality {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculated parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

/// documentation/index.html: the model's hand-written page with the variable table appended.
fn documentation(interface: &Interface) -> String {
    // A variant (`FlexibleArm_3modes`) shares its model's page; its variable table is its own.
    let model = interface
        .model_identifier
        .split_once('_')
        .map_or(interface.model_identifier, |(model, _)| model);
    let page = root().join("docs").join(format!("{model}.html"));
    let body = std::fs::read_to_string(&page).unwrap_or_else(|e| panic!("{}: {e}", page.display()));
    let xml = interface.model_description;
    let mut rows = String::new();
    for v in interface.variables {
        // Descriptions and units come from the modelDescription itself, the one source.
        let element = xml
            .split("<ScalarVariable")
            .find(|e| e.contains(&format!("name=\"{}\"", v.name)))
            .unwrap_or("");
        let attr = |key: &str| {
            element
                .split(&format!(" {key}=\""))
                .nth(1)
                .and_then(|rest| rest.split('"').next())
                .unwrap_or("")
                .to_string()
        };
        let start = match v.start {
            Some(Start::Number(x)) => format!("{x}"),
            Some(Start::String(s)) => s.to_string(),
            None => String::new(),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(v.name),
            v.vr,
            causality(v),
            html_escape(&attr("unit")),
            start,
            html_escape(&attr("description"))
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{id}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px}}</style></head><body>\n{body}\n<h2>Variables</h2>\n<p>{id}: {modes} assumed modes. GUID <code>{guid}</code></p>\n<table><tr><th>name</th><th>value reference</th><th>causality</th><th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        id = interface.model_identifier,
        modes = interface.modes,
        guid = interface.guid,
    )
}

fn causality3(c: Fmi3Causality) -> &'static str {
    match c {
        Fmi3Causality::StructuralParameter => "structural parameter",
        Fmi3Causality::Parameter => "parameter",
        Fmi3Causality::CalculatedParameter => "calculated parameter",
        Fmi3Causality::Input => "input",
        Fmi3Causality::Output => "output",
        Fmi3Causality::Local => "local",
        Fmi3Causality::Independent => "independent",
    }
}

/// documentation/index.html of an FMI 3.0 FMU: the model's page, how n_modes sizes it, and its
/// variable table with each array's dimension.
fn documentation3(iface: &Fmi3Interface) -> String {
    let id = iface.model_identifier;
    let page = root().join("docs").join(format!("{id}.html"));
    let body = std::fs::read_to_string(&page).unwrap_or_else(|e| panic!("{}: {e}", page.display()));
    let xml = iface.model_description;
    let mut rows = String::new();
    for v in iface.variables {
        let element = xml
            .split("\n    <")
            .find(|e| {
                e.contains(&format!(
                    " name=\"{}\"",
                    html_escape(v.name).replace('"', "&quot;")
                ))
            })
            .unwrap_or("");
        let attr = |key: &str| {
            element
                .split(&format!(" {key}=\""))
                .nth(1)
                .and_then(|rest| rest.split('"').next())
                .unwrap_or("")
                .to_string()
        };
        let size = match v.pattern {
            Some(_) => "[n_modes]",
            None => "",
        };
        rows.push_str(&format!(
            "<tr><td><code>{}{size}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(v.name),
            v.vr,
            v.ty.name(),
            causality3(v.causality),
            attr("unit"),
            attr("start"),
            attr("description")
        ));
    }
    let (lo, hi) = iface.n_modes_range;
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{id} (FMI 3.0)</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px}}</style></head><body>\n{body}\n<h2>FMI 3.0: one FMU for any number of modes</h2>\n<p>This FMU is FMI 3.0, Model Exchange and Co-Simulation. Every per-mode variable is a Float64 array whose dimension is the structural parameter <code>n_modes</code> ({lo} to {hi}, default {start}): set it with <code>fmi3SetUInt64</code> between <code>fmi3EnterConfigurationMode</code> and <code>fmi3ExitConfigurationMode</code>, right after instantiation. Changing it gives every array its start values for that many modes (the scalars keep theirs). The equations are those of the FMI 2.0 FMU with the same number of modes.</p>\n<h2>Variables</h2>\n<p>instantiationToken <code>{token}</code></p>\n<table><tr><th>name</th><th>value reference</th><th>type</th><th>causality</th><th>unit</th><th>start (n_modes = {start})</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        start = iface.n_modes_start,
        token = iface.instantiation_token,
    )
}

/// Writes the archive `path` with these entries (name, bytes), deflated.
fn zip_to(path: &Path, entries: &[(String, &[u8])]) {
    let file = std::fs::File::create(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut zip = zip::ZipWriter::new(file);
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

fn package3(iface: &Fmi3Interface, library: &[u8], out_dir: &Path) -> PathBuf {
    let dir = out_dir.join("fmi3");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}.fmu", iface.model_identifier));
    let doc = documentation3(iface);
    let license = std::fs::read(root().join("LICENSE")).expect("LICENSE");
    let entries: [(String, &[u8]); 4] = [
        (
            "modelDescription.xml".into(),
            iface.model_description.as_bytes(),
        ),
        (
            format!(
                "binaries/{}/{}{}",
                platform_tuple(),
                iface.model_identifier,
                std::env::consts::DLL_SUFFIX
            ),
            library,
        ),
        ("documentation/index.html".into(), doc.as_bytes()),
        ("documentation/licenses/LICENSE.txt".into(), &license),
    ];
    zip_to(&path, &entries);
    path
}

fn package(interface: &Interface, library: &[u8], out_dir: &Path) -> PathBuf {
    let path = out_dir.join(format!("{}.fmu", interface.model_identifier));
    let doc = documentation(interface);
    let entries: [(String, &[u8]); 3] = [
        (
            "modelDescription.xml".into(),
            interface.model_description.as_bytes(),
        ),
        (
            format!(
                "binaries/{}/{}{}",
                platform_folder(),
                interface.model_identifier,
                std::env::consts::DLL_SUFFIX
            ),
            library,
        ),
        ("documentation/index.html".into(), doc.as_bytes()),
    ];
    zip_to(&path, &entries);
    path
}

/// OUT_DIR and the mode count of `--modes N`, if given.
fn arguments() -> Result<(PathBuf, Option<usize>), String> {
    let mut out_dir = None;
    let mut modes = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--modes" {
            let value = args
                .next()
                .ok_or("--modes needs a number of modes, 1 to 8")?;
            let n: usize = value
                .parse()
                .map_err(|_| format!("--modes {value}: not a number of modes (1 to 8)"))?;
            if flexarm_fmu::blocks::with_modes(n).is_none() {
                return Err(format!("--modes {n}: the FMUs are built with 1 to 8 modes"));
            }
            modes = Some(n);
        } else if out_dir.is_none() && !arg.starts_with("--") {
            out_dir = Some(PathBuf::from(arg));
        } else {
            return Err(format!(
                "unexpected argument {arg}; usage: package [OUT_DIR] [--modes N]"
            ));
        }
    }
    Ok((out_dir.unwrap_or_else(|| "fmus".into()), modes))
}

fn main() {
    let (out_dir, modes) = arguments().unwrap_or_else(|e| {
        eprintln!("package: {e}");
        std::process::exit(2)
    });
    std::fs::create_dir_all(&out_dir).unwrap();
    let library_path = build_cdylib(!cfg!(debug_assertions));
    let library =
        std::fs::read(&library_path).unwrap_or_else(|e| panic!("{}: {e}", library_path.display()));
    // Each FMU with its path, announced as it is written.
    let write = |interface: &'static Interface| {
        let path = package(interface, &library, &out_dir);
        let (id, guid) = (interface.model_identifier, interface.guid);
        println!("wrote {} ({id} {guid})", path.display());
        (interface, path)
    };
    if let Some(n) = modes {
        for model in flexarm_fmu::blocks::with_modes(n).expect("checked above") {
            write(model.interface);
        }
        return;
    }
    let packaged: Vec<_> = REGISTRY
        .iter()
        .map(|model| write(model.interface))
        .collect();
    // The SSP system of plant and controller (ssp.rs).
    let [(plant, plant_fmu), (controller, controller_fmu)] = &packaged[..] else {
        panic!("the SSP system needs exactly the plant and the controller");
    };
    match ssp::write(&out_dir, (plant, plant_fmu), (controller, controller_fmu)) {
        Ok(path) => println!("wrote {}", path.display()),
        Err(e) => panic!("{}: {e}", ssp::FILE_NAME),
    }
    for iface in flexarm_fmu::fmi3::interface::ALL {
        let path = package3(iface, &library, &out_dir);
        let (id, token) = (iface.model_identifier, iface.instantiation_token);
        println!("wrote {} ({id} FMI 3.0 {token})", path.display());
    }
}

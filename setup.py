"""Builds the two FMUs into the package while pip installs it (metadata: pyproject.toml).

Where the FMUs come from, first that applies:
  1. FLEXARM_FMUS=DIR: copied from DIR (prebuilt FlexibleArm.fmu and ArmController.fmu);
  2. cargo (on PATH or in ~/.cargo/bin): `cargo run --release --bin package` writes them
     (incremental: seconds when target/ is already built, minutes from scratch);
  3. fmus/*.fmu of this tree, if scripts/build-fmus.sh made them.
The version is Cargo.toml's, so the package and the FMUs carry the same one."""
import os
import pathlib
import re
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = pathlib.Path(__file__).resolve().parent
NAMES = ("FlexibleArm.fmu", "ArmController.fmu")


def cargo_version():
    text = (ROOT / "Cargo.toml").read_text()
    return re.search(r'^\[package\][^\[]*?^version\s*=\s*"([^"]+)"', text, re.M | re.S).group(1)


def cargo():
    found = shutil.which("cargo")
    home = pathlib.Path(os.environ.get("CARGO_HOME", pathlib.Path.home() / ".cargo")) / "bin" / "cargo"
    return found or (str(home) if home.exists() else None)


def copy_fmi3(source, target):
    """The FMI 3.0 FMUs (source/fmi3/, where present) into target/fmi3/."""
    for name in NAMES:
        if (source / "fmi3" / name).is_file():
            (target / "fmi3").mkdir(exist_ok=True)
            shutil.copyfile(source / "fmi3" / name, target / "fmi3" / name)


def build_fmus(target):
    target.mkdir(parents=True, exist_ok=True)
    given = os.environ.get("FLEXARM_FMUS")
    if given:
        for name in NAMES:
            shutil.copyfile(pathlib.Path(given) / name, target / name)
        copy_fmi3(pathlib.Path(given), target)
        return
    exe = cargo()
    if exe:
        subprocess.run([exe, "run", "--quiet", "--release", "--bin", "package", "--", str(target)], cwd=ROOT, check=True)
    elif all((ROOT / "fmus" / n).is_file() for n in NAMES):
        for name in NAMES:
            shutil.copyfile(ROOT / "fmus" / name, target / name)
        copy_fmi3(ROOT / "fmus", target)
    else:
        raise SystemExit("flexarm: cargo not found and no prebuilt FMUs: install Rust (https://rustup.rs), "
                         "or set FLEXARM_FMUS to a folder holding FlexibleArm.fmu and ArmController.fmu")
    missing = [n for n in NAMES if not (target / n).is_file()]
    if missing:
        raise SystemExit(f"flexarm: packaging did not write {missing} into {target}")


def build_sampler(target):
    """The native sampling loop (python/flexarm/_sampler.c) as target/_sampler.so, with the C
    compiler cargo links with; without one the package compiles it on first use, or samples from
    Python."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        return
    subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(target / "_sampler.so"),
                    str(ROOT / "python" / "flexarm" / "_sampler.c")], check=True)


class BuildWithFmus(build_py):
    def run(self):
        super().run()
        if not getattr(self, "editable_mode", False):
            build_sampler(pathlib.Path(self.build_lib) / "flexarm")
        # Editable installs use the tree's fmus/ (the package finds it there); others carry them.
        target = ROOT / "fmus" if getattr(self, "editable_mode", False) else pathlib.Path(self.build_lib) / "flexarm" / "fmus"
        build_fmus(target)


setup(version=cargo_version(), cmdclass={"build_py": BuildWithFmus})

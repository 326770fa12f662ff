"""The FMI 3.0 Reference FMUs (modelica/Reference-FMUs), built here from their sources as the
calibration of the FMI 3.0 importers: a model with structural-parameter arrays (StateSpace) and
two with scalars only (BouncingBall, VanDerPol).

The sources come from a clone or bare git directory of the Reference FMUs named by
FLEXARM_REFERENCE_FMUS (default: the mirror beside the repository's folder); without one the
tests that need them skip and say so. They are compiled with the flags of the project's CMake
build (FMI_VERSION=3, DISABLE_PREFIX, hidden visibility) by the C compiler directly (no CMake
needed) into target/reference-fmus/<commit>/ (the release below), which git ignores; nothing fetched is committed."""
import os
import pathlib
import shutil
import subprocess
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODELS = ("StateSpace", "BouncingBall", "VanDerPol")
# The release the checkers' fmusim is built from. Later sources (v0.0.41) count an element twice
# in StateSpace's setUInt64 and refuse every structural parameter ("Expected nValues >= 2 but was
# 1"), so the calibration builds this tag.
RELEASE = "v0.0.39"


def source():
    """The Reference FMUs' git directory or work tree, or None."""
    given = os.environ.get("FLEXARM_REFERENCE_FMUS")
    path = pathlib.Path(given) if given else ROOT.parent / ".mirror" / "modelica+Reference-FMUs" / "repo"
    return path if path.exists() else None


def _git(path, *args):
    flag = ["--git-dir", str(path)] if (path / "HEAD").is_file() and not (path / ".git").exists() else ["-C", str(path)]
    return subprocess.run(["git", *flag, *args], capture_output=True, check=True)


def build():
    """{model: path of its FMI 3.0 FMU}, built once per release; skips the test
    with the reason where the sources or a C compiler are absent."""
    src = source()
    if src is None:
        pytest.skip("the Reference FMUs' sources are not here (set FLEXARM_REFERENCE_FMUS to a clone of "
                    "modelica/Reference-FMUs): the FMI 3.0 calibration runs only where they are")
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the Reference FMUs with")
    try:
        commit = _git(src, "rev-parse", f"{RELEASE}^{{commit}}").stdout.decode().strip()
    except subprocess.CalledProcessError:
        pytest.skip(f"the Reference FMUs' sources at {src} have no tag {RELEASE}")
    out = ROOT / "target" / "reference-fmus" / commit[:12]
    fmus = {m: out / f"{m}.fmu" for m in MODELS}
    if all(p.is_file() for p in fmus.values()):
        return fmus
    tree = out / "src"
    shutil.rmtree(tree, ignore_errors=True)
    tree.mkdir(parents=True)
    archive = _git(src, "archive", commit, "include", "src", *MODELS).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    for model in MODELS:
        library = out / model / f"{model}.so"
        library.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-DFMI_VERSION=3", "-DDISABLE_PREFIX",
                        "-I", str(tree / "include"), "-I", str(tree / model), str(tree / model / "model.c"),
                        str(tree / "src" / "fmi3Functions.c"), str(tree / "src" / "cosimulation.c"), "-static-libgcc",
                        "-lm", "-o", str(library)], check=True, capture_output=True)
        part = fmus[model].with_suffix(".part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(tree / model / "FMI3.xml", "modelDescription.xml")
            z.write(library, f"binaries/x86_64-linux/{model}.so")
        part.rename(fmus[model])
    return fmus

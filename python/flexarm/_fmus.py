"""Where the FMUs are: the ones installed with the package, or those of the source tree."""
import hashlib
import os
import pathlib

_HERE = pathlib.Path(__file__).resolve().parent


def _candidates():
    env = os.environ.get("FLEXARM_FMUS")
    if env:
        yield pathlib.Path(env)
    yield _HERE / "fmus"  # installed by pip (the wheel carries them)
    yield _HERE.parents[1] / "fmus"  # the source tree (python/flexarm -> repository root)


def fmu_dir():
    """The folder holding FlexibleArm.fmu and ArmController.fmu (FLEXARM_FMUS overrides)."""
    for folder in _candidates():
        if (folder / "FlexibleArm.fmu").is_file() and (folder / "ArmController.fmu").is_file():
            return folder
    raise FileNotFoundError("FlexibleArm.fmu and ArmController.fmu not found: install the package with pip "
                            "(it builds them), run scripts/build-fmus.sh in the repository, or set FLEXARM_FMUS")


def plant_fmu():
    """Path of the packaged plant FMU, FlexibleArm.fmu."""
    return str(fmu_dir() / "FlexibleArm.fmu")


def controller_fmu():
    """Path of the packaged controller FMU, ArmController.fmu."""
    return str(fmu_dir() / "ArmController.fmu")


def remove_stale(prefix):
    """Removes the folders `<tmp>/<prefix><pid>-*` of processes that are gone (Dask workers are
    stopped without running their exit handlers). Linux only (it asks /proc)."""
    import re
    import shutil
    import tempfile
    if not os.path.isdir("/proc/self"):
        return
    pattern = re.compile(re.escape(prefix) + r"(\d+)-")
    for entry in pathlib.Path(tempfile.gettempdir()).glob(prefix + "*"):
        m = pattern.match(entry.name)
        if m and entry.is_dir() and not os.path.exists(f"/proc/{m.group(1)}"):
            shutil.rmtree(entry, ignore_errors=True)


def digest(path):
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


_EXTRACTED = {}
_DESCRIPTIONS = {}


def _file_key(path):
    """(absolute path, mtime, size): a file version, with one stat and no symlink resolution (the
    loops and instances are looked up by it for every run)."""
    absolute = os.path.abspath(os.fspath(path))
    s = os.stat(absolute)
    return absolute, s.st_mtime_ns, s.st_size


def model_description(path):
    """fmpy's model description of an FMU, read once per file version and process."""
    key = _file_key(path)
    if key not in _DESCRIPTIONS:
        import fmpy
        _DESCRIPTIONS[key] = fmpy.read_model_description(str(path))
    return _DESCRIPTIONS[key]


def extracted(path):
    """The folder an FMU is unzipped to, once per file version and process (removed at exit)."""
    key = _file_key(path)
    folder = _EXTRACTED.get(key)
    if folder is None or not os.path.isdir(folder):
        import atexit
        import shutil
        import tempfile
        import zipfile
        remove_stale("flexarm-fmu-")
        folder = tempfile.mkdtemp(prefix=f"flexarm-fmu-{os.getpid()}-")
        atexit.register(shutil.rmtree, folder, True)
        with zipfile.ZipFile(path) as archive:
            archive.extractall(folder)
        _EXTRACTED[key] = folder
    return folder
